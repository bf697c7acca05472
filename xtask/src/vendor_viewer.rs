//! `cargo xtask vendor-viewer [--downloads DIR]`: vendor three.js for the groom viewer.
//!
//! Fetches the pinned `three` tarball from the npm registry with `npm pack` (the same pinning as
//! `cargo xtask assets`: name, version and sha256; a different file is an error), and extracts
//! only what the page imports into `crates/hairgen/viewer/vendor/`:
//!
//! - `three.module.js` and `three.core.js` (`build/`: the ES-module build; the package ships no
//!   minified module build, and `three.module.js` imports `./three.core.js`),
//! - `OrbitControls.js` (`examples/jsm/controls/`; it imports `three`, which the page's import
//!   map resolves to `three.module.js`),
//! - `LICENSE` (MIT, checked against `package.json`'s `license`),
//! - `MANIFEST.json`: registry, package, version, tarball name and sha256, the command line,
//!   the licence, and each extracted file with its path in the package and its sha256.
//!
//! The hairgen binary embeds these files (`include_str!`), so `hairgen view` works offline. The
//! output is a function of the pinned tarball: running the command twice gives the same bytes.
//! `--downloads DIR` keeps the tarball there and reuses it when its sha256 matches (default: a
//! temporary directory, removed afterwards).

use std::path::{Path, PathBuf};

use crate::assets::fetch::{self, Archive, Client};

/// three.js on npm. `npm view three version` served 0.188.0 when this was pinned; 0.187.0 is the
/// version the viewer was written and checked against.
pub const THREE: Archive = Archive {
    registry: "npm",
    package: "three",
    version: "0.187.0",
    file_name: "three-0.187.0.tgz",
    sha256: "ff540832ded0cfe919764d24a3d88f3e2a05f23303f876423e4f893841e90728",
    client: Client::Npm,
};

/// (file in the package, file written under `vendor/`).
const FILES: [(&str, &str); 4] = [
    ("package/build/three.module.js", "three.module.js"),
    ("package/build/three.core.js", "three.core.js"),
    (
        "package/examples/jsm/controls/OrbitControls.js",
        "OrbitControls.js",
    ),
    ("package/LICENSE", "LICENSE"),
];

/// The folder the files go to, relative to the workspace root.
pub const VENDOR_DIR: &str = "crates/hairgen/viewer/vendor";

/// Runs the command.
pub fn run(args: &[String]) -> Result<(), String> {
    let mut downloads: Option<PathBuf> = None;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--downloads" => {
                downloads = Some(PathBuf::from(
                    it.next().ok_or("--downloads needs a directory")?,
                ));
            }
            other => {
                return Err(format!(
                    "vendor-viewer: unknown option {other:?} (use --downloads DIR)"
                ));
            }
        }
    }
    let tmp;
    let dir: &Path = match &downloads {
        Some(d) => {
            std::fs::create_dir_all(d).map_err(|e| format!("{}: {e}", d.display()))?;
            d
        }
        None => {
            tmp = tempfile_dir()?;
            &tmp
        }
    };
    let result = vendor(dir);
    if downloads.is_none() {
        let _ = std::fs::remove_dir_all(dir);
    }
    result
}

fn tempfile_dir() -> Result<PathBuf, String> {
    let d = std::env::temp_dir().join(format!("hairgen-vendor-viewer-{}", std::process::id()));
    std::fs::create_dir_all(&d).map_err(|e| format!("{}: {e}", d.display()))?;
    Ok(d)
}

fn vendor(dir: &Path) -> Result<(), String> {
    let tarball = fetch::ensure(&THREE, dir)?;
    let package: serde_json::Value =
        serde_json::from_slice(&fetch::tar_member(&tarball, "package/package.json")?)
            .map_err(|e| format!("three package.json: {e}"))?;
    let version = package["version"].as_str().unwrap_or("");
    if version != THREE.version {
        return Err(format!(
            "three package.json says version {version:?}, expected {}",
            THREE.version
        ));
    }
    let license = package["license"].as_str().unwrap_or("(none)");
    if license != "MIT" {
        return Err(format!(
            "three package.json says license {license:?}; the viewer vendors it as MIT"
        ));
    }
    let out = crate::workspace_root().join(VENDOR_DIR);
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let mut files = Vec::new();
    for (member, name) in FILES {
        let bytes = fetch::tar_member(&tarball, member)?;
        if name == "LICENSE" {
            let text = String::from_utf8_lossy(&bytes);
            if !text.contains("The MIT License") {
                return Err(format!("{member} is not the MIT licence text"));
            }
        }
        let path = out.join(name);
        std::fs::write(&path, &bytes).map_err(|e| format!("{}: {e}", path.display()))?;
        files.push(serde_json::json!({
            "file": name,
            "from": member,
            "bytes": bytes.len(),
            "sha256": fetch::sha256_hex(&bytes),
        }));
        println!(
            "vendor-viewer: {member} -> {VENDOR_DIR}/{name} ({} bytes)",
            bytes.len()
        );
    }
    let manifest = serde_json::json!({
        "registry": THREE.registry,
        "package": THREE.package,
        "version": THREE.version,
        "tarball": THREE.file_name,
        "tarball_sha256": THREE.sha256,
        "fetched_with": fetch::command_line(&THREE),
        "license": license,
        "license_file": "LICENSE",
        "homepage": package["homepage"],
        "regenerate": "cargo xtask vendor-viewer",
        "files": files,
    });
    let text = serde_json::to_string_pretty(&manifest).map_err(|e| e.to_string())? + "\n";
    let path = out.join("MANIFEST.json");
    std::fs::write(&path, text).map_err(|e| format!("{}: {e}", path.display()))?;
    println!("vendor-viewer: {VENDOR_DIR}/MANIFEST.json");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The committed files are the ones the manifest records (sha256 and size), and the manifest
    /// pins the tarball this module pins.
    #[test]
    fn vendored_files_match_the_manifest() {
        let dir = crate::workspace_root().join(VENDOR_DIR);
        let manifest: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.join("MANIFEST.json")).unwrap()).unwrap();
        assert_eq!(manifest["version"], THREE.version);
        assert_eq!(manifest["tarball_sha256"], THREE.sha256);
        assert_eq!(manifest["license"], "MIT");
        let files = manifest["files"].as_array().unwrap();
        assert_eq!(files.len(), FILES.len());
        for f in files {
            let bytes = std::fs::read(dir.join(f["file"].as_str().unwrap())).unwrap();
            assert_eq!(f["bytes"], bytes.len());
            assert_eq!(f["sha256"], fetch::sha256_hex(&bytes));
        }
    }
}

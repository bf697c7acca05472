//! `hairgen view`.

use super::*;

pub(crate) fn view_cmd(
    dir: &Path,
    port: u16,
    no_open: bool,
    head: Option<&Path>,
    no_head: bool,
    export: Option<&Path>,
) -> Result<(), CliError> {
    use hairgen::viewer;
    // Checked first: a wrong folder should not wait for the head to load.
    if export.is_none() || !dir.join(viewer::CACHED_GLB).is_file() {
        viewer::find_groom_file(dir)?;
    }
    let head_mesh = match (head, no_head) {
        (_, true) => None,
        (Some(p), false) => Some(hair_mesh_read(p)?),
        (None, false) => Some(viewer::bundled_head()?),
    };
    let t = Instant::now();
    let (site, info) = viewer::Site::from_dir(dir, head_mesh.as_ref())?;
    let counts = info
        .counts
        .map(|(s, p)| format!(", {s} strands, {p} points"))
        .unwrap_or_default();
    println!(
        "hairgen view: {}{counts} -> groom.glb {:.1} MB in {:.2} s",
        info.source.display(),
        info.glb_bytes as f64 / 1e6,
        t.elapsed().as_secs_f64()
    );
    if let Some(out) = export {
        site.export(out)?;
        println!(
            "hairgen view: wrote {} (serve it with any static HTTP server; file:// pages cannot load groom.glb)",
            out.display()
        );
        return Ok(());
    }
    let server = viewer::bind(port)?;
    let url = server.url();
    println!(
        "hairgen view: serving {} at {url} (Ctrl-C to stop)",
        dir.display()
    );
    if !no_open {
        open_browser(&url);
    }
    server.serve(&site);
    Ok(())
}

pub(crate) fn hair_mesh_read(p: &Path) -> Result<hairgen::mesh::TriMesh, CliError> {
    hairgen::mesh::io::read_mesh(p, hairgen::mesh::Validation::Clean)
        .map(|(m, _)| m)
        .map_err(|e| CliError::input(format!("--head {}", p.display()), e))
}

/// Asks the desktop to open `url`; prints a hint when that is not possible.
pub(crate) fn open_browser(url: &str) {
    let opener = if cfg!(target_os = "macos") {
        "open"
    } else if cfg!(target_os = "windows") {
        "explorer"
    } else {
        "xdg-open"
    };
    let started = std::process::Command::new(opener)
        .arg(url)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn();
    if started.is_err() {
        println!("hairgen view: could not start {opener}; open {url} in a browser");
    }
}

//! `hairgen view`: the site built from an output folder, served on an ephemeral 127.0.0.1 port,
//! and its errors.

use std::io::{Read, Write};
use std::net::TcpStream;
use std::path::Path;

use assert_cmd::Command;
use glam::vec3;
use hairgen::groom::{GroomBuilder, StrandAttributes};
use hairgen::viewer::{self, Site};

const STRANDS: usize = 40;

/// An output folder with a small `strands.hair` and `views/cameras.json`.
fn output_folder(dir: &Path) {
    let mut b = GroomBuilder::new();
    for s in 0..STRANDS {
        let a = s as f32 * 0.15;
        let root = vec3(0.08 * a.cos(), 1.68, 0.08 * a.sin());
        let pts: Vec<_> = (0..6)
            .map(|k| root - vec3(0.0, 0.02 * k as f32, 0.0))
            .collect();
        b.push_strand(&pts, StrandAttributes::default());
    }
    hairgen::groom::write_groom(dir.join("strands.hair"), &b.build().unwrap()).unwrap();
    std::fs::create_dir_all(dir.join("views")).unwrap();
    std::fs::write(
        dir.join("views/cameras.json"),
        br#"{"convention":"opencv","views":[]}"#,
    )
    .unwrap();
}

/// `GET path` over HTTP/1.0; returns (status, content type, body).
fn get(port: u16, path: &str) -> (u16, String, Vec<u8>) {
    let mut s = TcpStream::connect(("127.0.0.1", port)).unwrap();
    write!(s, "GET {path} HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n").unwrap();
    let mut bytes = Vec::new();
    s.read_to_end(&mut bytes).unwrap();
    let split = bytes.windows(4).position(|w| w == b"\r\n\r\n").unwrap();
    let head = String::from_utf8_lossy(&bytes[..split]).to_string();
    let status: u16 = head.split(' ').nth(1).unwrap().parse().unwrap();
    let mime = head
        .lines()
        .find_map(|l| {
            l.to_ascii_lowercase()
                .strip_prefix("content-type:")
                .map(|v| v.trim().to_string())
        })
        .unwrap_or_default();
    (status, mime, bytes[split + 4..].to_vec())
}

/// The `extras` of the GLB's `strands` mesh.
fn strands_extras(glb: &[u8]) -> serde_json::Value {
    assert_eq!(&glb[..4], b"glTF");
    let len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    let json: serde_json::Value = serde_json::from_slice(&glb[20..20 + len]).unwrap();
    let mesh = json["meshes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["name"] == "strands")
        .unwrap()
        .clone();
    mesh["extras"].clone()
}

#[test]
fn serves_the_page_the_scripts_and_the_glb() {
    let dir = tempfile::tempdir().unwrap();
    output_folder(dir.path());
    let head = viewer::bundled_head().unwrap();
    let (site, info) = Site::from_dir(dir.path(), Some(&head)).unwrap();
    assert_eq!(info.counts.unwrap().0, STRANDS);
    assert!(info.cameras);
    let server = viewer::bind(0).unwrap();
    let port = server.port();
    assert_ne!(port, 0);
    let stop = server.stopper();
    let t = std::thread::spawn(move || server.serve(&site));

    let (status, mime, body) = get(port, "/");
    assert_eq!(status, 200);
    assert!(mime.starts_with("text/html"), "{mime}");
    let page = String::from_utf8(body).unwrap();
    assert!(page.contains("viewer.js") && page.contains("importmap"));
    let (status, mime, body) = get(port, "/vendor/three.module.js");
    assert_eq!(status, 200);
    assert!(mime.starts_with("text/javascript"), "{mime}");
    assert!(body.len() > 100_000);
    let (status, _, body) = get(port, "/groom.glb?t=1");
    assert_eq!(status, 200);
    assert_eq!(strands_extras(&body)["strands"], STRANDS);
    assert!(String::from_utf8_lossy(&body).contains("\"head\""));
    let (status, _, _) = get(port, "/cameras.json");
    assert_eq!(status, 200);
    let (status, _, _) = get(port, "/../Cargo.toml");
    assert_eq!(status, 404);

    stop.stop();
    t.join().unwrap();
}

#[test]
fn export_writes_a_static_site_that_view_reuses() {
    let dir = tempfile::tempdir().unwrap();
    output_folder(dir.path());
    let (site, _) = Site::from_dir(dir.path(), None).unwrap();
    site.export(&dir.path().join("viewer")).unwrap();
    for f in [
        "index.html",
        "viewer.js",
        "vendor/three.core.js",
        "vendor/LICENSE",
        "groom.glb",
    ] {
        assert!(dir.path().join("viewer").join(f).is_file(), "{f}");
    }
    let (_, info) = Site::from_dir(dir.path(), None).unwrap();
    assert_eq!(info.source, dir.path().join(viewer::CACHED_GLB));
}

#[test]
fn bad_folders_and_ports_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nope");
    let e = Site::from_dir(&missing, None).unwrap_err().to_string();
    assert!(e.contains("nope") && e.contains("no such folder"), "{e}");
    let e = Site::from_dir(dir.path(), None).unwrap_err().to_string();
    assert!(e.contains("no groom file"), "{e}");

    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = taken.local_addr().unwrap().port();
    let e = viewer::bind(port).err().unwrap().to_string();
    assert!(e.contains(&format!("127.0.0.1:{port}")), "{e}");

    // The command line says the same, without a panic.
    let out = Command::cargo_bin("hairgen")
        .unwrap()
        .args(["view", "--no-open"])
        .arg(&missing)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("nope") && !err.contains("panicked"), "{err}");
    output_folder(dir.path());
    let out = Command::cargo_bin("hairgen")
        .unwrap()
        .args([
            "view",
            "--no-open",
            "--no-head",
            "--port",
            &port.to_string(),
        ])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(&port.to_string()) && !err.contains("panicked"),
        "{err}"
    );
}

#[test]
fn the_viewer_glb_does_not_depend_on_the_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    output_folder(dir.path());
    let groom = hairgen::groom::read_groom(dir.path().join("strands.hair")).unwrap();
    let head = viewer::bundled_head().unwrap();
    let with = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| viewer::viewer_glb(&groom, Some(&head)).unwrap())
    };
    assert_eq!(with(1), with(3));
}

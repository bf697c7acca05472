//! `cargo xtask browser-check`: does the groom viewer work in a real browser?
//!
//! 1. Installs headless Chromium from Debian's packages when `chromium` is not on the PATH
//!    (`apt-get update`, `apt-get install -y chromium`; needs root; about 75 s and ~300 MB the
//!    first time).
//! 2. Builds the fixture output folder `target/browser-check/out` once: `hairgen reconstruct`
//!    (the library call) of `fixtures/synth/ponytail/full.glb` with its views (six 256² cameras
//!    and the perfect LMM guidance), 4000 strands. `--dir DIR` checks an existing output folder instead (e.g. the demo's
//!    `out/demo/ponytail_gt`).
//! 3. Serves the folder with `hairgen::viewer` on an ephemeral 127.0.0.1 port (in this process).
//! 4. For the `front` and `left` cameras of the folder's `views/cameras.json`: a screenshot of
//!    `?view=NAME&mask=1` (flat white unlit strands on black, no head, the camera's exact
//!    intrinsics and size) against `hair_render::rasterize_strands` of the same groom from the
//!    same camera (1-pixel strands, no occluder): the IoU of the two hair masks must be at least
//!    0.9. Chromium runs with SwiftShader WebGL (`--use-angle=swiftshader
//!    --enable-unsafe-swiftshader`).
//! 5. Every page load is also dumped (`--dump-dom`) to read `document.title`: `ready` after the
//!    first frame, `error: …` when the page failed; Chromium's log (`--enable-logging=stderr`)
//!    must hold no console message at all (the page logs only its errors) and no `Uncaught`.
//! 6. Writes a picture of the viewer (800×600, an orbit with the head) to
//!    `target/browser-check/viewer.png`, copied to `docs/viewer.png` unless `--no-picture-copy`.
//!
//! Frame rates are not measured: Chromium's virtual time (which makes the screenshots wait for
//! the GLB) freezes `performance.now()`, and SwiftShader draws on the CPU. Open `?fps=1` in a
//! desktop browser for that.
//!
//! Prints both IoUs and the time taken. With Chromium installed and the fixture built, a run
//! takes about 40 s on 2 cores (the first run adds the install and ~60 s of reconstruction in
//! the dev profile). Not run in CI: it installs a browser.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use hairgen::render::strands::{StrandShading, StrandWidth};
use hairgen::render::{StrandOptions, Strands, rasterize_strands};

/// The IoU a view must reach.
const MIN_IOU: f64 = 0.9;
/// Views compared.
const VIEWS: [&str; 2] = ["front", "left"];
/// The camera of the picture (orbit angles in degrees).
const PICTURE_VIEW: &str = "az=110&el=10";
/// Strands of the fixture reconstruction.
const FIXTURE_STRANDS: usize = 4000;

/// Runs the command.
pub fn run(args: &[String]) -> Result<(), String> {
    let t_all = Instant::now();
    let mut dir: Option<PathBuf> = None;
    let mut copy_picture = true;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--dir" => dir = Some(PathBuf::from(it.next().ok_or("--dir needs a folder")?)),
            "--no-picture-copy" => copy_picture = false,
            other => {
                return Err(format!(
                    "browser-check: unknown option {other:?} (use --dir DIR, --no-picture-copy)"
                ));
            }
        }
    }
    let root = crate::workspace_root();
    let work = root.join("target/browser-check");
    std::fs::create_dir_all(&work).map_err(|e| format!("{}: {e}", work.display()))?;

    let t = Instant::now();
    let chromium = ensure_chromium()?;
    println!(
        "browser-check: {} ready in {:.1} s",
        chromium.display(),
        t.elapsed().as_secs_f64()
    );

    let dir = match dir {
        Some(d) => d,
        None => {
            let out = work.join("out");
            if !out.join("views/cameras.json").is_file() {
                let t = Instant::now();
                build_fixture(&root, &out)?;
                println!(
                    "browser-check: fixture reconstructed into {} in {:.1} s",
                    out.display(),
                    t.elapsed().as_secs_f64()
                );
            }
            out
        }
    };

    let groom_file = hairgen::viewer::find_groom_file(&dir).map_err(|e| e.to_string())?;
    let groom = hairgen::groom::read_groom(&groom_file)
        .map_err(|e| format!("{}: {e}", groom_file.display()))?;
    let head = hairgen::viewer::bundled_head().map_err(|e| e.to_string())?;
    let (site, info) =
        hairgen::viewer::Site::from_dir(&dir, Some(&head)).map_err(|e| e.to_string())?;
    if !info.cameras {
        return Err(format!("{}: no views/cameras.json", dir.display()));
    }
    let views = hairgen::render::read_cameras_json(&dir.join("views/cameras.json"))
        .map_err(|e| e.to_string())?;
    println!(
        "browser-check: {} ({} strands, {} points), groom.glb {:.1} MB",
        groom_file.display(),
        groom.strand_count(),
        groom.point_count(),
        info.glb_bytes as f64 / 1e6
    );

    let server = hairgen::viewer::bind(0).map_err(|e| e.to_string())?;
    let base = server.url();
    let stop = server.stopper();
    let serving = std::thread::spawn(move || server.serve(&site));
    let result = check_pages(&chromium, &base, &work, &groom, &views);
    stop.stop();
    let _ = serving.join();
    let (ious, picture) = result?;

    if copy_picture {
        let dst = root.join("docs/viewer.png");
        std::fs::copy(&picture, &dst).map_err(|e| format!("copying the picture: {e}"))?;
        println!("browser-check: picture -> docs/viewer.png");
    }
    let summary: Vec<String> = ious.iter().map(|(v, i)| format!("{v} {i:.3}")).collect();
    println!(
        "browser-check: passed in {:.1} s (IoU {})",
        t_all.elapsed().as_secs_f64(),
        summary.join(", ")
    );
    Ok(())
}

type Checked = (Vec<(String, f64)>, PathBuf);

fn check_pages(
    chromium: &Path,
    base: &str,
    work: &Path,
    groom: &hairgen::groom::Groom,
    views: &[hairgen::render::View],
) -> Result<Checked, String> {
    let strands = Strands::new(groom.points(), groom.offsets()).map_err(|e| e.to_string())?;
    let mut ious = Vec::new();
    let mut failures = Vec::new();
    for name in VIEWS {
        let view = views
            .iter()
            .find(|v| v.name == name)
            .ok_or_else(|| format!("cameras.json has no view {name:?}"))?;
        let (w, h) = (view.camera.width, view.camera.height);
        let url = format!("{base}?view={name}&mask=1");
        let shot = work.join(format!("{name}.mask.png"));
        let t = Instant::now();
        load_page(chromium, &url, (w, h), &shot)?;
        let img = image::open(&shot)
            .map_err(|e| format!("{}: {e}", shot.display()))?
            .to_rgb8();
        if img.dimensions() != (w, h) {
            return Err(format!(
                "{}: screenshot is {:?}, the camera {w}×{h}",
                shot.display(),
                img.dimensions()
            ));
        }
        let browser: Vec<bool> = img.pixels().map(|p| p.0[0] > 127).collect();
        let mut opts = StrandOptions::default();
        opts.width = StrandWidth::Pixels(1.0);
        opts.shading = StrandShading::Flat;
        let ours = rasterize_strands(&strands, &view.camera, None, &opts)
            .map_err(|e| e.to_string())?
            .mask(0.5);
        let inter = browser
            .iter()
            .zip(&ours)
            .filter(|(a, b)| **a && **b)
            .count();
        let union = browser
            .iter()
            .zip(&ours)
            .filter(|(a, b)| **a || **b)
            .count();
        let iou = if union == 0 {
            0.0
        } else {
            inter as f64 / union as f64
        };
        println!(
            "browser-check: {name}: IoU {iou:.3} (browser {} px, ours {} px, {:.1} s)",
            browser.iter().filter(|b| **b).count(),
            ours.iter().filter(|b| **b).count(),
            t.elapsed().as_secs_f64()
        );
        if iou < MIN_IOU {
            failures.push(format!("{name}: IoU {iou:.3} < {MIN_IOU}"));
        }
        ious.push((name.to_string(), iou));
    }

    let picture = work.join("viewer.png");
    let t = Instant::now();
    load_page(
        chromium,
        &format!("{base}?{PICTURE_VIEW}"),
        (800, 600),
        &picture,
    )?;
    println!(
        "browser-check: picture {} in {:.1} s",
        picture.display(),
        t.elapsed().as_secs_f64()
    );
    if !failures.is_empty() {
        return Err(format!("silhouette check failed: {}", failures.join("; ")));
    }
    Ok((ious, picture))
}

/// Flags of every Chromium run: headless, software WebGL, no first-run noise.
fn chromium_command(chromium: &Path, size: (u32, u32)) -> Command {
    let mut cmd = Command::new(chromium);
    cmd.args([
        "--headless=new",
        "--no-sandbox",
        "--use-angle=swiftshader",
        "--enable-unsafe-swiftshader",
        "--ignore-gpu-blocklist",
        "--hide-scrollbars",
        "--force-device-scale-factor=1",
        "--no-first-run",
        "--no-default-browser-check",
        "--disable-extensions",
        "--enable-logging=stderr",
        "--v=0",
        // Time for the page to fetch the GLB and draw; virtual time waits for the network.
        "--virtual-time-budget=30000",
    ])
    .arg(format!("--window-size={},{}", size.0, size.1));
    cmd
}

/// Console messages in Chromium's log (`…:CONSOLE…` lines, uncaught exceptions). The page logs
/// nothing when it works, so every message counts: Chromium tags them all `INFO`, whatever
/// their console level.
fn console_errors(log: &str) -> Vec<String> {
    log.lines()
        .filter(|l| l.contains(":CONSOLE") || l.contains("Uncaught"))
        .map(str::to_owned)
        .collect()
}

/// Runs Chromium on `url` with `mode` (`--screenshot=…` or `--dump-dom`); any console message
/// in its log is an error.
fn run_chromium(
    chromium: &Path,
    size: (u32, u32),
    mode: &str,
    url: &str,
) -> Result<std::process::Output, String> {
    let out = chromium_command(chromium, size)
        .arg(mode)
        .arg(url)
        .output()
        .map_err(|e| format!("running {}: {e}", chromium.display()))?;
    let errors = console_errors(&String::from_utf8_lossy(&out.stderr));
    if !errors.is_empty() {
        return Err(format!(
            "{url}: the page logged errors:\n{}",
            errors.join("\n")
        ));
    }
    Ok(out)
}

/// Loads `url` twice: a screenshot into `png`, and the DOM for `document.title` (`ready`).
fn load_page(chromium: &Path, url: &str, size: (u32, u32), png: &Path) -> Result<(), String> {
    let _ = std::fs::remove_file(png);
    let screenshot = format!("--screenshot={}", png.display());
    let out = run_chromium(chromium, size, &screenshot, url)?;
    let log = String::from_utf8_lossy(&out.stderr);
    if !out.status.success() || !png.is_file() {
        return Err(format!(
            "{url}: no screenshot ({}):\n{}",
            out.status,
            log.lines().rev().take(20).collect::<Vec<_>>().join("\n")
        ));
    }
    let title = dump_title(chromium, url, size)?;
    if title != "ready" {
        return Err(format!(
            "{url}: document.title is {title:?}, expected \"ready\""
        ));
    }
    Ok(())
}

/// `document.title` after the page ran (`--dump-dom`); console errors fail.
fn dump_title(chromium: &Path, url: &str, size: (u32, u32)) -> Result<String, String> {
    let out = run_chromium(chromium, size, "--dump-dom", url)?;
    let dom = String::from_utf8_lossy(&out.stdout);
    let title = dom
        .split_once("<title>")
        .and_then(|(_, rest)| rest.split_once("</title>"))
        .map(|(t, _)| t.trim().to_string())
        .ok_or_else(|| format!("{url}: no <title> in the dumped DOM ({})", out.status))?;
    if title.starts_with("error") {
        return Err(format!("{url}: the page failed: {title}"));
    }
    Ok(title)
}

/// `chromium` on the PATH, installed from Debian's packages when missing.
fn ensure_chromium() -> Result<PathBuf, String> {
    let find = || {
        ["chromium", "chromium-browser"].iter().find_map(|c| {
            Command::new("which")
                .arg(c)
                .output()
                .ok()
                .filter(|o| o.status.success())
                .map(|o| PathBuf::from(String::from_utf8_lossy(&o.stdout).trim()))
        })
    };
    if let Some(p) = find() {
        return Ok(p);
    }
    println!("browser-check: installing chromium from Debian's packages (first run: ~300 MB)");
    for args in [
        &["update"][..],
        &["install", "-y", "--no-install-recommends", "chromium"],
    ] {
        let ok = Command::new("apt-get")
            .args(args)
            .env("DEBIAN_FRONTEND", "noninteractive")
            .status()
            .map_err(|e| {
                format!(
                    "apt-get {}: {e} (browser-check needs Debian's apt-get as root)",
                    args[0]
                )
            })?
            .success();
        if !ok {
            return Err(format!("apt-get {} failed (run as root?)", args.join(" ")));
        }
    }
    find().ok_or_else(|| "apt-get installed chromium but it is not on the PATH".into())
}

/// The fixture output folder: the ponytail's reconstruction (small), written atomically.
fn build_fixture(root: &Path, out: &Path) -> Result<(), String> {
    let case = root.join("fixtures/synth/ponytail");
    let (full, _) =
        hairgen::mesh::io::read_mesh(&case.join("full.glb"), hairgen::mesh::Validation::Strict)
            .map_err(|e| format!("{}: {e}", case.join("full.glb").display()))?;
    let views = hairgen::render::ViewsDir::open(&case.join("views")).map_err(|e| e.to_string())?;
    let bust = hairgen::BustTemplate::bundled().map_err(|e| e.to_string())?;
    let mut o = hairgen::config::Overrides::default();
    o.strands = Some(FIXTURE_STRANDS);
    let cfg = o
        .apply(hairgen::Config::default())
        .map_err(|e| e.to_string())?;
    let rec = hairgen::reconstruct(
        hairgen::Input::mesh(&full, Some(&views)),
        &bust,
        &cfg,
        &hairgen::Silent,
    )
    .map_err(|e| e.to_string())?;
    hairgen::output::write_output(out, &rec, hairgen::output::Existing::Replace)
        .map_err(|e| e.to_string())?;
    Ok(())
}

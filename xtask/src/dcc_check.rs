//! `cargo xtask dcc-check`: do our grooms open in real DCC tools?
//!
//! 1. Creates (once) a venv at `target/dcc-venv` with Pixar's `usd-core` and Blender as a Python
//!    module (`bpy==5.0.1`, needs Python 3.11; ~400 MB download the first time).
//! 2. Writes a fixture groom (procedural, deterministic: strands on a scalp cap falling under
//!    gravity, tapered widths, every 25th strand a guide) as `target/dcc-check/fixture.usda`
//!    (hair-groom's USD writer) and `fixture.abc` (our Alembic writer, centimetres, +Y up),
//!    plus `expected.json` (counts, probe points, widths in metres, colours, +Y up).
//! 3. Runs `xtask/dcc/check.py` in the venv: usd-core opens the `.usda` (curve/point counts,
//!    widths, `primvars:displayColor`); Blender imports the `.usda` and the `.abc` (counts, probe
//!    points within 1e-5 m after Blender's Y-up → Z-up conversion, widths, the `.usda`'s colours)
//!    and renders `docs/dcc/blender_groom.png`
//!    (Cycles, CPU, 256², 16 samples).
//!
//! Options:
//! - `--groom FILE`: check this groom instead of the fixture (any format `read_groom` reads, e.g.
//!   the demo's `strands.usda`, `strands.abc` or `strands.hair`). When FILE is a `.usda` or an
//!   `.abc`, that very file is what usd-core / Blender open for its format; the other format is
//!   written from the groom read from FILE into `target/dcc-check/`.
//! - `--picture PATH`: where the render is copied, relative to the workspace root (default
//!   `docs/dcc/blender_groom.png` for the fixture, `docs/dcc/blender_demo_groom.png` with
//!   `--groom`).
//! - `--python PATH` (interpreter for the venv, default `python3.11` then `python3`),
//! - `--no-render-copy` (leave `docs/` untouched; the picture stays in `target/dcc-check/`).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use glam::{Vec2, Vec3};
use hair_groom::alembic::{AbcOptions, write_abc};
use hair_groom::{Groom, GroomBuilder, StrandAttributes};

/// Pinned versions of the DCC packages.
const PIP_PACKAGES: [&str; 2] = ["usd-core==26.11", "bpy==5.0.1"];
/// Probe tolerance (metres).
const TOLERANCE: f64 = 1e-5;

/// Runs the command.
pub fn run(args: &[String]) -> Result<(), String> {
    let t_all = Instant::now();
    let mut python = None;
    let mut copy_render = true;
    let mut groom_file: Option<PathBuf> = None;
    let mut picture: Option<PathBuf> = None;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--python" => python = Some(it.next().ok_or("--python needs a path")?.clone()),
            "--groom" => {
                let f = it.next().ok_or("--groom needs a file")?;
                // Absolute: the Python checks run in target/dcc-check.
                let f = std::fs::canonicalize(f).map_err(|e| format!("--groom {f}: {e}"))?;
                groom_file = Some(f);
            }
            "--picture" => {
                picture = Some(PathBuf::from(it.next().ok_or("--picture needs a path")?));
            }
            "--no-render-copy" => copy_render = false,
            other => {
                return Err(format!(
                    "dcc-check: unknown option {other:?} (use --groom FILE, --picture PATH, \
                     --python PATH, --no-render-copy)"
                ));
            }
        }
    }
    let root = crate::workspace_root();
    let out = root.join("target/dcc-check");
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;

    let t = Instant::now();
    let venv_python = ensure_venv(&root.join("target/dcc-venv"), python.as_deref())?;
    println!(
        "dcc-check: venv ready in {:.1} s",
        t.elapsed().as_secs_f64()
    );

    let (groom, label) = match &groom_file {
        Some(f) => {
            let t = Instant::now();
            let g = hair_groom::io::read_groom(f).map_err(|e| format!("--groom: {e}"))?;
            println!(
                "dcc-check: read {} in {:.2} s",
                f.display(),
                t.elapsed().as_secs_f64()
            );
            (g, "groom")
        }
        None => (fixture_groom()?, "fixture"),
    };
    let given = |ext: &str| {
        groom_file
            .as_ref()
            .filter(|f| f.extension().and_then(|e| e.to_str()) == Some(ext))
            .cloned()
    };
    let usda = match given("usda") {
        Some(f) => f,
        None => {
            let usda = out.join(format!("{label}.usda"));
            let file =
                std::fs::File::create(&usda).map_err(|e| format!("{}: {e}", usda.display()))?;
            hair_groom::io::usda::write(&groom, std::io::BufWriter::new(file))
                .map_err(|e| format!("writing {}: {e}", usda.display()))?;
            usda
        }
    };
    let abc_opts = AbcOptions::default();
    let abc = match given("abc") {
        Some(f) => f,
        None => {
            let abc = out.join(format!("{label}.abc"));
            write_abc(&abc, &groom, &abc_opts)
                .map_err(|e| format!("writing {}: {e}", abc.display()))?;
            abc
        }
    };
    let expected = out.join("expected.json");
    std::fs::write(
        &expected,
        expected_json(&groom, &usda, &abc, abc_opts.units_per_metre),
    )
    .map_err(|e| format!("{}: {e}", expected.display()))?;
    println!(
        "dcc-check: {label} {} strands, {} points -> {}, {}",
        groom.strand_count(),
        groom.point_count(),
        usda.display(),
        abc.display()
    );

    let png = out.join("blender_groom.png");
    let script = root.join("xtask/dcc/check.py");
    let t = Instant::now();
    let status = Command::new(&venv_python)
        .arg(&script)
        .arg(&expected)
        .arg(&png)
        .current_dir(&out)
        .status()
        .map_err(|e| format!("running {}: {e}", venv_python.display()))?;
    println!(
        "dcc-check: checks ran in {:.1} s",
        t.elapsed().as_secs_f64()
    );
    if !status.success() {
        return Err(format!(
            "DCC checks failed ({status}); see the CHECK lines above"
        ));
    }
    if copy_render {
        let rel = picture.unwrap_or_else(|| {
            PathBuf::from(if groom_file.is_some() {
                "docs/dcc/blender_demo_groom.png"
            } else {
                "docs/dcc/blender_groom.png"
            })
        });
        let dst = root.join(&rel);
        if let Some(dir) = dst.parent() {
            std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        }
        std::fs::copy(&png, &dst).map_err(|e| format!("copying the render: {e}"))?;
        println!("dcc-check: picture -> {}", rel.display());
    }
    println!(
        "dcc-check: passed in {:.1} s",
        t_all.elapsed().as_secs_f64()
    );
    Ok(())
}

/// Returns the venv's interpreter, creating the venv and installing the packages when
/// `import bpy, pxr` does not already work there.
fn ensure_venv(venv: &Path, python: Option<&str>) -> Result<PathBuf, String> {
    let vpy = venv.join("bin/python");
    let ready = |p: &Path| {
        Command::new(p)
            .args(["-c", "import bpy, pxr"])
            .output()
            .map(|o| o.status.success())
            .unwrap_or(false)
    };
    if vpy.exists() && ready(&vpy) {
        return Ok(vpy);
    }
    let candidates: Vec<String> = match python {
        Some(p) => vec![p.to_owned()],
        None => vec!["python3.11".into(), "python3".into()],
    };
    let base = candidates
        .iter()
        .find(|c| {
            Command::new(c)
                .args(["-c", "import sys; assert sys.version_info[:2] == (3, 11)"])
                .output()
                .map(|o| o.status.success())
                .unwrap_or(false)
        })
        .ok_or("dcc-check needs Python 3.11 (bpy 5.0.1 wheels are cp311): install it or pass --python PATH")?;
    println!(
        "dcc-check: creating {} with {base} and installing {PIP_PACKAGES:?} (first run: ~400 MB)",
        venv.display()
    );
    let ok = Command::new(base)
        .args(["-m", "venv"])
        .arg(venv)
        .status()
        .map_err(|e| format!("{base} -m venv: {e}"))?
        .success();
    if !ok {
        return Err(format!("{base} -m venv {} failed", venv.display()));
    }
    let ok = Command::new(&vpy)
        .args([
            "-m",
            "pip",
            "install",
            "--disable-pip-version-check",
            "--quiet",
        ])
        .args(PIP_PACKAGES)
        .status()
        .map_err(|e| format!("pip: {e}"))?
        .success();
    if !ok || !ready(&vpy) {
        return Err(format!(
            "installing {PIP_PACKAGES:?} into {} failed",
            venv.display()
        ));
    }
    Ok(vpy)
}

/// A deterministic groom: roots on a scalp cap (Fibonacci spiral on a sphere of radius 9 cm
/// centred at head height), strands leaving along the normal and falling under gravity, widths
/// tapering 80 → 40 µm, colours from dark brown at the root to blond at the tip, every 25th
/// strand a guide, root UVs from the spherical angles.
///
/// # Units
/// Metres, +Y up, face toward +Z.
fn fixture_groom() -> Result<Groom, String> {
    const CANDIDATES: usize = 1200;
    const POINTS: usize = 24;
    let center = Vec3::new(0.0, 1.6, 0.0);
    let radius = 0.09;
    let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
    let mut b = GroomBuilder::new();
    let mut n = 0usize;
    for i in 0..CANDIDATES {
        let y = 1.0 - 2.0 * (i as f32 + 0.5) / CANDIDATES as f32;
        let r = (1.0 - y * y).sqrt();
        let phi = golden * i as f32;
        let normal = Vec3::new(r * phi.cos(), y, r * phi.sin());
        // Scalp cap: upper head, not the face.
        if normal.y < 0.05 || (normal.z > 0.55 && normal.y < 0.6) {
            continue;
        }
        let root = center + normal * radius;
        let length = 0.16 + 0.06 * ((i * 7919) % 101) as f32 / 100.0;
        let mut pts = Vec::with_capacity(POINTS);
        let mut widths = Vec::with_capacity(POINTS);
        let mut colors = Vec::with_capacity(POINTS);
        for k in 0..POINTS {
            let t = k as f32 / (POINTS - 1) as f32;
            let out = normal * (0.035 * (1.0 - (-4.0 * t).exp()));
            let fall = Vec3::new(0.0, -length * t * t, 0.0);
            let back = Vec3::new(0.0, 0.0, -0.03 * t * t);
            let curl = Vec3::new((9.0 * t + i as f32).sin(), 0.0, (9.0 * t + i as f32).cos())
                * (0.004 * t);
            pts.push(root + out + fall + back + curl);
            widths.push(80e-6 * (1.0 - 0.5 * t));
            // Dark brown at the root, blond at the tip (linear RGB).
            colors.push(Vec3::new(0.05, 0.025, 0.01).lerp(Vec3::new(0.6, 0.45, 0.2), t));
        }
        let uv = Vec2::new(
            phi.rem_euclid(std::f32::consts::TAU) / std::f32::consts::TAU,
            0.5 + 0.5 * y,
        );
        let attrs = StrandAttributes::default()
            .with_width(80e-6)
            .with_guide(n.is_multiple_of(25))
            .with_root_uv(Some(uv));
        b.push_strand_full(&pts, attrs, Some(&widths), Some(&colors));
        n += 1;
    }
    b.build().map_err(|e| format!("fixture groom: {e}"))
}

fn expected_json(groom: &Groom, usda: &Path, abc: &Path, units_per_metre: f32) -> String {
    let p = groom.point_count();
    let mut probes: Vec<usize> = vec![0, 1, p / 3, p / 2, p - 2, p - 1];
    probes.extend((0..16).map(|k| (k * 7727 + 13) % p));
    probes.sort_unstable();
    probes.dedup();
    let points = groom.points();
    let probe_points: serde_json::Map<String, serde_json::Value> = probes
        .iter()
        .map(|&i| {
            (
                i.to_string(),
                serde_json::json!([points[i].x, points[i].y, points[i].z]),
            )
        })
        .collect();
    let widths: Vec<f32> = groom
        .strands()
        .flat_map(|s| (0..s.len()).map(move |k| s.width_at(k)))
        .collect();
    let counts: Vec<usize> = groom.strands().map(|s| s.len()).collect();
    let colors: Option<Vec<[f32; 3]>> = groom
        .point_colors()
        .map(|c| c.iter().map(|v| v.to_array()).collect());
    serde_json::json!({
        "usda": usda,
        "abc": abc,
        "abc_units_per_metre": units_per_metre,
        "curves": groom.strand_count(),
        "points": p,
        "vertex_counts": counts,
        "probe_points": probe_points,
        "widths": widths,
        "colors": colors,
        "tolerance": TOLERANCE,
    })
    .to_string()
}

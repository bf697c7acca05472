//! The written groom (`pipeline::written_groom`): colours sampled from the input's vertex colours
//! or texture match the known gradient at the root and the tip (ΔE*ab < 5), the point budget and
//! the width taper are applied, root UVs are spherical; the groom files are byte-identical
//! whatever the thread count.

use glam::{Vec2, Vec3};
use hairgen::BustTemplate;
use hairgen::config::{GroomFile, OutputOptions};
use hairgen::groom::Groom;
use hairgen::mesh::{Texture, TriMesh, Validation, VertexAttributes};
use hairgen::pipeline::{ColorSurface, written_groom};

/// Linear sRGB → CIE L*a*b* (D65).
fn lab(c: Vec3) -> Vec3 {
    let x = 0.4124 * c.x + 0.3576 * c.y + 0.1805 * c.z;
    let y = 0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z;
    let z = 0.0193 * c.x + 0.1192 * c.y + 0.9505 * c.z;
    let f = |t: f32| {
        if t > 0.008856 {
            t.cbrt()
        } else {
            7.787 * t + 16.0 / 116.0
        }
    };
    let (fx, fy, fz) = (f(x / 0.9505), f(y), f(z / 1.089));
    Vec3::new(116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz))
}

fn delta_e(a: Vec3, b: Vec3) -> f32 {
    lab(a).distance(lab(b))
}

const TOP: f32 = 1.72;
const BOTTOM: f32 = 1.28;
const ROOT: Vec3 = Vec3::new(0.0, 1.70, 0.095);
const TIP: Vec3 = Vec3::new(0.0, 1.30, 0.095);
/// Dark brown at the top of the hair, blond at the bottom (linear RGB).
const DARK: Vec3 = Vec3::new(0.04, 0.02, 0.01);
const LIGHT: Vec3 = Vec3::new(0.65, 0.45, 0.2);

fn gradient(y: f32) -> Vec3 {
    DARK.lerp(LIGHT, (TOP - y) / (TOP - BOTTOM))
}

/// A vertical sheet of "hair surface" at z = 0.1 m, 20 × 40 quads.
fn sheet(attributes: impl Fn(&[Vec3]) -> VertexAttributes) -> TriMesh {
    let (nx, ny) = (20u32, 40u32);
    let mut p = Vec::new();
    for j in 0..=ny {
        for i in 0..=nx {
            let x = -0.1 + 0.2 * i as f32 / nx as f32;
            let y = TOP - (TOP - BOTTOM) * j as f32 / ny as f32;
            p.push(Vec3::new(x, y, 0.1));
        }
    }
    let mut t = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            let a = j * (nx + 1) + i;
            t.push([a, a + 1, a + nx + 1]);
            t.push([a + 1, a + nx + 2, a + nx + 1]);
        }
    }
    let attrs = attributes(&p);
    TriMesh::with_attributes(p, t, attrs, Validation::Strict)
        .unwrap()
        .0
}

/// A straight strand from ROOT to TIP traced every 1.4 mm, and a curved one beside it.
fn traced() -> Groom {
    let n = 286;
    let straight: Vec<Vec3> = (0..n)
        .map(|k| ROOT.lerp(TIP, k as f32 / (n - 1) as f32))
        .collect();
    let wavy: Vec<Vec3> = straight
        .iter()
        .map(|p| *p + Vec3::new(0.03 + 0.004 * (p.y * 60.0).sin(), 0.0, 0.0))
        .collect();
    Groom::from_polylines([straight, wavy]).unwrap()
}

fn check_colors(surface: &ColorSurface) {
    let bust = BustTemplate::bundled().unwrap();
    let (g, report) =
        written_groom(&traced(), Ok(surface), &bust, &OutputOptions::default()).unwrap();
    let s = g.strand(0).unwrap();
    let c = s.point_color.expect("colours were sampled");
    // The strand lies 5 mm in front of the sheet: its nearest surface points are straight behind.
    let (root, tip) = (c[0], c[c.len() - 1]);
    assert!(
        delta_e(root, gradient(ROOT.y)) < 5.0,
        "root {root} vs {}: ΔE {}",
        gradient(ROOT.y),
        delta_e(root, gradient(ROOT.y))
    );
    assert!(
        delta_e(tip, gradient(TIP.y)) < 5.0,
        "tip {tip} vs {}: ΔE {}",
        gradient(TIP.y),
        delta_e(tip, gradient(TIP.y))
    );
    assert!((report.color_distance_median_m - 0.005).abs() < 1e-4);
    // The straight strand keeps the floor of 4 points; widths taper 80 → 40 µm; a spherical
    // root UV.
    assert_eq!(s.len(), 4);
    let w = s.point_width.unwrap();
    assert!(
        (w[0] - 80e-6).abs() < 1e-9 && (w[3] - 40e-6).abs() < 1e-9,
        "{w:?}"
    );
    assert!(g.root_uvs().is_some());
    assert_eq!(report.traced_points, 2 * 286);
    assert!(report.written_points < 100, "{report:?}");
    assert!(report.max_deviation_m <= 1.5e-4);
}

/// The sheet with the known colour gradient in its vertex colours.
fn gradient_sheet() -> TriMesh {
    sheet(|p| VertexAttributes {
        colors: Some(
            p.iter()
                .map(|q| {
                    let c = gradient(q.y);
                    [c.x, c.y, c.z, 1.0]
                })
                .collect(),
        ),
        ..VertexAttributes::default()
    })
}

#[test]
fn colours_come_from_the_input_vertex_colours() {
    let mesh = gradient_sheet();
    check_colors(&ColorSurface::new(&mesh, None).unwrap());
}

#[test]
fn colours_come_from_the_input_texture() {
    // A 4 × 256 texture with the gradient down its rows (8-bit sRGB); v = 1 at the top.
    let (w, h) = (4u32, 256u32);
    let srgb = |l: f32| {
        let s = if l <= 0.0031308 {
            12.92 * l
        } else {
            1.055 * l.powf(1.0 / 2.4) - 0.055
        };
        (s * 255.0).round() as u8
    };
    let mut rgba = Vec::new();
    for row in 0..h {
        let y = TOP - (TOP - BOTTOM) * (row as f32 + 0.5) / h as f32;
        let c = gradient(y);
        for _ in 0..w {
            rgba.extend([srgb(c.x), srgb(c.y), srgb(c.z), 255]);
        }
    }
    let mesh = sheet(|p| VertexAttributes {
        uvs: Some(
            p.iter()
                .map(|q| Vec2::new(0.5, (q.y - BOTTOM) / (TOP - BOTTOM)))
                .collect(),
        ),
        texture: Some(Texture {
            width: w,
            height: h,
            rgba: rgba.clone(),
        }),
        ..VertexAttributes::default()
    });
    check_colors(&ColorSurface::new(&mesh, None).unwrap());
}

/// Linear RGB → CIE L* (D65).
fn lightness(c: Vec3) -> f32 {
    lab(c).x
}

#[test]
fn the_colour_gradient_shows_in_the_preview() {
    // A curtain of straight strands in front of the gradient sheet, coloured from it, then
    // moved in front of the bundled head's face (its head spans y 0.43–0.85, nose at z 0.17).
    let bust = BustTemplate::bundled().unwrap();
    let surface = ColorSurface::new(&gradient_sheet(), None).unwrap();
    let n = 286;
    // 200 strands over 16 cm: a closed curtain (about 70 px wide at 192 px, strands 1 px apart
    // would leave gaps of partial coverage between them).
    let strands: Vec<Vec<Vec3>> = (0..200)
        .map(|i| {
            let x = -0.08 + 0.16 * i as f32 / 199.0;
            (0..n)
                .map(|k| {
                    (ROOT + Vec3::new(x, 0.0, 0.0))
                        .lerp(TIP + Vec3::new(x, 0.0, 0.0), k as f32 / (n - 1) as f32)
                })
                .collect()
        })
        .collect();
    let traced = Groom::from_polylines(strands).unwrap();
    let (g, _) = written_groom(&traced, Ok(&surface), &bust, &OutputOptions::default()).unwrap();
    let shift = Vec3::new(0.0, 0.86 - TOP, 0.19 - ROOT.z);
    let points: Vec<Vec3> = g.points().iter().map(|p| *p + shift).collect();
    let strands = hairgen::render::Strands::new(&points, g.offsets())
        .unwrap()
        .with_colors(g.point_colors().unwrap())
        .unwrap();
    let mut framed = points.clone();
    framed.extend_from_slice(bust.mesh.positions());
    let view = hairgen::render::frame_points(
        "front",
        &framed,
        Vec3::Z,
        &hairgen::render::ViewOptions::default().with_size(192),
    )
    .unwrap();
    let cam = &view.camera;
    let p = hairgen::render::render_preview(
        &strands,
        Some(&bust.mesh),
        cam,
        &hairgen::render::PreviewOptions::default(),
    )
    .unwrap();
    if let Some(dir) = std::env::var_os("HAIRGEN_TEST_IMAGES") {
        p.image
            .save(std::path::Path::new(&dir).join("gradient_preview.png"))
            .unwrap();
    }
    // Mean colour of the covered hair pixels in the curtain's top and bottom fifth (rows between
    // the projected root and tip heights).
    let (root_v, tip_v) = (
        cam.project(ROOT + shift).unwrap().0.y,
        cam.project(TIP + shift).unwrap().0.y,
    );
    let w = cam.width as usize;
    let band = |from: f32, to: f32| {
        let (mut sum, mut count) = (Vec3::ZERO, 0);
        for (i, px) in p.image.pixels().enumerate() {
            let v = (i / w) as f32 + 0.5;
            let t = (v - root_v) / (tip_v - root_v);
            if p.hair[i] > 0.99 && (from..to).contains(&t) {
                let [r, g, b] = px.0.map(|c| {
                    let s = c as f32 / 255.0;
                    if s <= 0.04045 {
                        s / 12.92
                    } else {
                        ((s + 0.055) / 1.055).powf(2.4)
                    }
                });
                sum += Vec3::new(r, g, b);
                count += 1;
            }
        }
        assert!(count > 100, "{count} hair pixels in {from}..{to}");
        sum / count as f32
    };
    let (root, tip) = (band(0.02, 0.2), band(0.8, 0.98));
    // Root dark, tip light, in the gradient's order; both in its brown-to-blond family (red
    // over green over blue).
    assert!(
        lightness(tip) > lightness(root) + 20.0,
        "root {root} (L* {}), tip {tip} (L* {})",
        lightness(root),
        lightness(tip)
    );
    for c in [root, tip] {
        assert!(c.x > c.y && c.y > c.z, "{c}");
    }
}

#[test]
fn no_colour_source_is_said_not_guessed() {
    let bust = BustTemplate::bundled().unwrap();
    let bare = sheet(|_| VertexAttributes::default());
    let why = ColorSurface::new(&bare, None).unwrap_err();
    assert!(why.contains("no vertex colours"), "{why}");
    let (g, report) =
        written_groom(&traced(), Err(&why), &bust, &OutputOptions::default()).unwrap();
    assert!(g.point_colors().is_none());
    assert!(report.color.starts_with("none: "), "{}", report.color);
}

#[test]
fn groom_files_are_identical_at_any_thread_count() {
    let bust = BustTemplate::bundled().unwrap();
    let mesh = gradient_sheet();
    let surface = ColorSurface::new(&mesh, None).unwrap();
    let (g, _) = written_groom(&traced(), Ok(&surface), &bust, &OutputOptions::default()).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let mut bytes = Vec::new();
    for threads in [1, 3] {
        let dir = tmp.path().join(format!("t{threads}"));
        std::fs::create_dir_all(&dir).unwrap();
        let files = rayon_pool(threads)
            .install(|| hairgen::output::write_groom_files(&dir, &g, &GroomFile::ALL).unwrap());
        assert_eq!(files.len(), GroomFile::ALL.len());
        bytes.push(
            GroomFile::ALL
                .iter()
                .map(|f| std::fs::read(dir.join(f.file_name())).unwrap())
                .collect::<Vec<_>>(),
        );
    }
    assert!(bytes[0] == bytes[1]);
    // Every file but the viewers' .glb (written, not read: its layout is tested in hair-groom)
    // reads back to the written groom's strands.
    for f in GroomFile::ALL.iter().filter(|f| **f != GroomFile::Glb) {
        let back = hairgen::groom::read_groom(tmp.path().join("t1").join(f.file_name())).unwrap();
        assert_eq!(back.point_count(), g.point_count(), "{f:?}");
    }
}

fn rayon_pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
}

#[test]
fn a_reconstruction_and_its_report_do_not_depend_on_the_thread_count() {
    let bust = BustTemplate::bundled().unwrap();
    let case = hairgen::bust::bundled_fixtures_dir().join("synth/ponytail");
    let (full, _) =
        hairgen::mesh::io::read_mesh(&case.join("full.glb"), hairgen::mesh::Validation::Clean)
            .unwrap();
    let views = hairgen::render::ViewsDir::open(&case.join("views")).unwrap();
    let mut cfg = hairgen::Config::default();
    cfg.view_size = 128;
    cfg.trace.strands = 400;
    cfg.nodes.target_samples = 1000;
    let run = |threads: usize| {
        let rec = rayon_pool(threads)
            .install(|| {
                hairgen::reconstruct(
                    hairgen::Input::mesh(&full, Some(&views)),
                    &bust,
                    &cfg,
                    &hairgen::Silent,
                )
            })
            .unwrap();
        let mut report = serde_json::to_value(&rec.report).unwrap();
        report["stage_seconds"] = serde_json::Value::Null;
        (rec.groom, report)
    };
    let (g1, r1) = run(1);
    let (g3, r3) = run(3);
    assert!(g1 == g3, "the groom differs between 1 and 3 threads");
    assert_eq!(
        r1, r3,
        "report.json differs between 1 and 3 threads (seconds aside)"
    );
}

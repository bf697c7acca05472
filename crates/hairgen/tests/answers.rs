//! Image-model answers as they really come back — at 2× or 4× the camera's size, the subject
//! shifted and scaled, JPEG'd, recoloured — read from a views folder: resampled, registered to
//! the render, and giving the guidance the answers in place give. Bad answers (another aspect
//! ratio, blank, unrelated) are an error or refused with the reason.
//!
//! Inputs: the committed fixture views (`fixtures/synth/{ponytail,bob}/views`, 256²).

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use hairgen::field::ImageF32;
use hairgen::pipeline::{
    GuidanceRead, SceneView, ViewGuidance, direction_field, hair_volume, read_guidance,
    render_views,
};
use hairgen::render::{AnswerOutcome, RegistrationTarget, ViewImageKind, ViewsDir};
use hairgen::semantics::SemanticsOptions;
use hairgen::semantics::overlay::{OverlayKind, OverlayMask, parse_overlay};
use hairgen::{BustTemplate, Config};
use image::{DynamicImage, GrayImage, Luma, Rgb, RgbImage};

fn case_dir(case: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/synth")
        .join(case)
}

/// Ω of a fixture case and its renders in the fixture's own cameras.
struct Case {
    omega: hairgen::mesh::TriMesh,
    views: ViewsDir,
    scene: Vec<SceneView>,
}

impl Case {
    fn hair_faces(&self) -> usize {
        self.omega.face_count()
    }

    fn read(&self, dir: &ViewsDir) -> GuidanceRead {
        read_guidance(
            dir,
            &self.scene,
            self.hair_faces(),
            &Config::default().answers,
        )
        .expect("answers of the camera's aspect ratio read")
    }
}

fn case(name: &'static str) -> &'static Case {
    static PONYTAIL: OnceLock<Case> = OnceLock::new();
    static BOB: OnceLock<Case> = OnceLock::new();
    let cell = match name {
        "ponytail" => &PONYTAIL,
        _ => &BOB,
    };
    cell.get_or_init(|| {
        let dir = case_dir(name);
        let full =
            hairgen::mesh::io::read_mesh(&dir.join("full.glb"), hairgen::mesh::Validation::Clean)
                .expect("fixture reads")
                .0;
        let bust = BustTemplate::bundled().expect("bundled bust");
        let stage1 = hair_volume(&full, &bust, &Config::default()).expect("Ω");
        let views = ViewsDir::open(&dir.join("views")).expect("fixture views");
        let scene = render_views(
            &stage1.volume.mesh,
            &bust.mesh,
            hairgen::pipeline::Shown::Mesh(&stage1.input),
            views.views(),
        )
        .expect("renders");
        Case {
            omega: stage1.volume.mesh,
            views,
            scene,
        }
    })
}

const KINDS: [ViewImageKind; 3] = [
    ViewImageKind::Gray,
    ViewImageKind::Parting,
    ViewImageKind::Constrained,
];

/// What an image model does to an answer: `k`× the size (Catmull–Rom), the subject shifted by
/// `shift` camera pixels and scaled by `scale` about the centre, optionally recoloured by
/// per-channel gains, then JPEG at quality 75 (gray answers as grayscale JPEG). Returns the
/// JPEG bytes.
fn as_a_model_answers(
    img: &DynamicImage,
    gray: bool,
    k: u32,
    shift: [f32; 2],
    scale: f32,
    gains: Option<[f32; 3]>,
) -> Vec<u8> {
    let (w, h) = (img.width() * k, img.height() * k);
    let up = img
        .resize_exact(w, h, image::imageops::FilterType::CatmullRom)
        .to_rgb8();
    let bg = if gray {
        [0; 3]
    } else {
        img.to_rgb8().get_pixel(0, 0).0
    };
    let (cx, cy) = ((w as f32 - 1.0) / 2.0, (h as f32 - 1.0) / 2.0);
    let kt = [shift[0] * k as f32, shift[1] * k as f32];
    let moved = imageproc::geometric_transformations::warp_with(
        &up,
        move |x, y| (cx + (x - cx - kt[0]) / scale, cy + (y - cy - kt[1]) / scale),
        imageproc::geometric_transformations::Interpolation::Bilinear,
        imageproc::geometric_transformations::Border::Constant(Rgb(bg)),
    );
    let toned = match gains {
        Some(g) => RgbImage::from_fn(w, h, |x, y| {
            let p = moved.get_pixel(x, y).0;
            Rgb([0, 1, 2].map(|c| (f32::from(p[c]) * g[c]).round().clamp(0.0, 255.0) as u8))
        }),
        None => moved,
    };
    let out = if gray {
        DynamicImage::ImageLuma8(DynamicImage::ImageRgb8(toned).to_luma8())
    } else {
        DynamicImage::ImageRgb8(toned)
    };
    let mut bytes = Vec::new();
    out.write_with_encoder(image::codecs::jpeg::JpegEncoder::new_with_quality(
        &mut bytes, 75,
    ))
    .expect("JPEG encodes");
    bytes
}

/// A views folder in `dir` with the fixture's cameras and, per view and kind,
/// `answer(original)` saved as `<view>.<kind>.<ext>`.
fn answered_folder(
    c: &Case,
    dir: &Path,
    ext: &str,
    answer: impl Fn(ViewImageKind, &DynamicImage) -> Vec<u8>,
) -> ViewsDir {
    std::fs::copy(c.views.dir().join("cameras.json"), dir.join("cameras.json"))
        .expect("copy cameras");
    for v in c.views.views() {
        for kind in KINDS {
            let Some(p) = c.views.find(v, kind) else {
                continue;
            };
            let img = image::open(&p).expect("fixture answer");
            std::fs::write(
                dir.join(format!("{}.{}.{ext}", v.name, kind.suffix())),
                answer(kind, &img),
            )
            .expect("write answer");
        }
    }
    ViewsDir::open(dir).expect("answered folder")
}

/// The angle between unoriented per-vertex directions of two fields, over the vertices both
/// observe: (mean, 90th percentile), degrees.
fn field_difference(
    a: &hairgen::field::VertexField,
    b: &hairgen::field::VertexField,
) -> (f32, f32) {
    let mut d: Vec<f32> = (0..a.directions.len())
        .filter(|&i| a.observed[i] && b.observed[i])
        .map(|i| {
            a.directions[i]
                .dot(b.directions[i])
                .abs()
                .min(1.0)
                .acos()
                .to_degrees()
        })
        .collect();
    assert!(!d.is_empty(), "no vertex observed by both fields");
    d.sort_by(f32::total_cmp);
    let mean = d.iter().sum::<f32>() / d.len() as f32;
    (mean, d[(d.len() - 1) * 9 / 10])
}

fn overlay_mask(c: &Case, i: usize, kind: ViewImageKind, img: &RgbImage) -> Option<OverlayMask> {
    let v = &c.views.views()[i];
    let coverage: Vec<bool> = c.scene[i].hair_mask(c.hair_faces());
    let ok = match kind {
        ViewImageKind::Parting => OverlayKind::Parting,
        _ => OverlayKind::Constrained,
    };
    let mut d = Vec::new();
    parse_overlay(
        &v.name,
        ok,
        img,
        (v.camera.width, v.camera.height),
        Some(&coverage),
        &SemanticsOptions::default(),
        &mut d,
    )
    .expect("camera size")
}

fn iou(a: &[bool], b: &[bool]) -> f32 {
    let i = a.iter().zip(b).filter(|(x, y)| **x && **y).count();
    let u = a.iter().zip(b).filter(|(x, y)| **x || **y).count();
    if u == 0 { 1.0 } else { i as f32 / u as f32 }
}

/// `mask` grown by one pixel (3 × 3): a one-pixel parting skeleton compared with ±1 px slack.
fn grown(mask: &[bool], w: u32, h: u32) -> Vec<bool> {
    let g = GrayImage::from_fn(w, h, |x, y| {
        Luma([u8::from(mask[(y * w + x) as usize]) * 255])
    });
    imageproc::morphology::dilate(&g, imageproc::distance_transform::Norm::LInf, 1)
        .pixels()
        .map(|p| p.0[0] > 0)
        .collect()
}

#[test]
fn fixture_answers_in_place_give_the_same_guidance_bit_for_bit() {
    for name in ["ponytail", "bob"] {
        let c = case(name);
        let read = c.read(&c.views);
        assert_eq!(read.answers.len(), 6 * 3, "{name}: every answer reported");
        for a in &read.answers {
            assert!(!a.resampled, "{a:?}");
            assert_eq!(a.registration.outcome, AnswerOutcome::Kept, "{name}: {a:?}");
        }
        for (i, (v, g)) in c.views.views().iter().zip(&read.guidance).enumerate() {
            let raw = |kind| image::open(c.views.find(v, kind).expect("fixture file")).unwrap();
            // The fixture overlays are pure colours on the grey render: the chroma test labels
            // exactly the pixels a plain excess test `r − max(g, b) ≥ 96` (`b − max(r, g)`)
            // labels, so the partition is the same as well.
            let coverage = c.scene[i].hair_mask(c.hair_faces());
            for (kind, ok) in [
                (ViewImageKind::Parting, OverlayKind::Parting),
                (ViewImageKind::Constrained, OverlayKind::Constrained),
            ] {
                let img = raw(kind).to_rgb8();
                let cast = hairgen::semantics::overlay::colour_cast(&img, Some(&coverage));
                let o = SemanticsOptions::default();
                for p in img.pixels() {
                    let [r, gg, b] = p.0.map(i32::from);
                    let excess = match ok {
                        OverlayKind::Parting => r - gg.max(b),
                        OverlayKind::Constrained => b - r.max(gg),
                    };
                    let (a, hue) = hairgen::semantics::overlay::mark_coverage(p.0, cast, ok);
                    let chroma = a >= o.mark_min_coverage && hue <= o.mark_max_hue_deg;
                    assert_eq!(chroma, excess >= 96, "{name} {} {kind:?} {p:?}", v.name);
                }
            }
            let gray = ImageF32::from_dynamic(&raw(ViewImageKind::Gray));
            assert_eq!(g.gray.as_ref().map(|x| &x.data), Some(&gray.data));
            assert_eq!(
                g.parting.as_ref(),
                Some(&raw(ViewImageKind::Parting).to_rgb8())
            );
            assert_eq!(
                g.constrained.as_ref(),
                Some(&raw(ViewImageKind::Constrained).to_rgb8())
            );
        }
    }
}

#[test]
fn upscaled_shifted_scaled_jpeg_answers_are_registered() {
    let cfg = Config::default();
    // Ponytail at 2×, bob at 4× with a warm recolouring of the overlays.
    for (name, k, gains) in [("ponytail", 2, None), ("bob", 4, Some([1.06, 1.0, 0.9]))] {
        let c = case(name);
        let tmp = tempfile::tempdir().unwrap();
        let dir = answered_folder(c, tmp.path(), "jpg", |kind, img| {
            let gray = kind == ViewImageKind::Gray;
            as_a_model_answers(img, gray, k, [7.0, -5.0], 1.05, gains.filter(|_| !gray))
        });
        let read = c.read(&dir);
        let original = c.read(&c.views);
        assert_eq!(read.answers.len(), 18);
        for (a, a0) in read.answers.iter().zip(&original.answers) {
            if a.kind != "gray" {
                continue;
            }
            // A gray answer fits the hair as well as in place (measured: −0.014 to +0.04).
            let in_place = a0.registration.iou_after.unwrap_or(1.0);
            assert!(
                a.registration.iou_after.unwrap_or(0.0) >= in_place - 0.02,
                "{a:?} vs in place {in_place}"
            );
        }
        for a in &read.answers {
            let r = &a.registration;
            assert!(a.resampled && a.size_in == [256 * k, 256 * k], "{a:?}");
            assert_eq!(r.outcome, AnswerOutcome::Warped, "{name}: {a:?}");
            let iou_after = r.iou_after.unwrap_or(0.0);
            let (dt, ds) = (
                (r.shift_px[0] - 7.0).hypot(r.shift_px[1] + 5.0),
                (r.scale - 1.05).abs(),
            );
            if a.kind == "gray" {
                // Line art drawn from strands does not follow the hair's outline: measured IoU
                // after ≥ 0.793 (ponytail front), pose error ≤ 2.4 px (ponytail left) and
                // 0.043 in scale (bob right, whose answer in place is itself best matched 2 px
                // off).
                assert!(iou_after >= 0.78, "{a:?}");
                assert!(dt <= 2.6 && ds <= 0.045, "{a:?}");
            } else {
                // Measured: IoU after ≥ 0.950, pose error ≤ 0.55 px, 0.0065 in scale.
                assert_eq!(r.target, RegistrationTarget::Scene);
                assert!(iou_after >= 0.94, "{a:?}");
                assert!(dt <= 0.8 && ds <= 0.01, "{a:?}");
            }
        }
        // The direction field lifted from the registered gray answers.
        let gray_only = |r: &GuidanceRead| -> Vec<ViewGuidance> {
            r.guidance
                .iter()
                .map(|g| ViewGuidance {
                    gray: g.gray.clone(),
                    ..ViewGuidance::default()
                })
                .collect()
        };
        // Baseline: the same answers at the same size and JPEG, but in place — what resampling
        // and compression alone change.
        let tmp_in_place = tempfile::tempdir().unwrap();
        let in_place = c.read(&answered_folder(
            c,
            tmp_in_place.path(),
            "jpg",
            |kind, img| {
                as_a_model_answers(img, kind == ViewImageKind::Gray, k, [0.0, 0.0], 1.0, None)
            },
        ));
        let field = |r: &GuidanceRead| {
            direction_field(&c.omega, &c.scene, &gray_only(r), &cfg)
                .unwrap()
                .field
        };
        let f0 = field(&original);
        let f1 = direction_field(&c.omega, &c.scene, &gray_only(&read), &cfg).unwrap();
        assert!(
            f1.cues.iter().all(|(_, cue)| cue == "gray.png"),
            "{:?}",
            f1.cues
        );
        let (mean, p90) = field_difference(&f0, &f1.field);
        let (base_mean, base_p90) = field_difference(&f0, &field(&in_place));
        eprintln!(
            "{name} ×{k}: field difference mean {mean:.2}°, p90 {p90:.2}° \
             (in place, resampled + JPEG: {base_mean:.2}°, {base_p90:.2}°)"
        );
        // Measured: ponytail ×2 2.84° (in place 1.5°), bob ×4 7.49° (in place 6.83°: bob's
        // field moves that much under JPEG alone). Registration adds at most 1.5°.
        assert!(
            mean < 8.0 && mean - base_mean < 1.5,
            "{name}: {mean}° vs {base_mean}°"
        );
        // The parsed overlays.
        for (i, (g0, g1)) in original.guidance.iter().zip(&read.guidance).enumerate() {
            for (kind, a, b) in [
                (ViewImageKind::Parting, &g0.parting, &g1.parting),
                (ViewImageKind::Constrained, &g0.constrained, &g1.constrained),
            ] {
                let (Some(a), Some(b)) = (a, b) else {
                    panic!("{name} view {i}: {kind:?} missing")
                };
                let (Some(m0), Some(m1)) =
                    (overlay_mask(c, i, kind, a), overlay_mask(c, i, kind, b))
                else {
                    panic!("{name} view {i}: {kind:?} dropped")
                };
                if m0.count() < 50 {
                    continue;
                }
                let (w, h) = (m0.width, m0.height);
                let overlap = match kind {
                    ViewImageKind::Parting => iou(&grown(&m0.mask, w, h), &grown(&m1.mask, w, h)),
                    _ => iou(&m0.mask, &m1.mask),
                };
                eprintln!(
                    "{name} view {i} {kind:?}: {} px, overlap {overlap:.3}",
                    m0.count()
                );
                // Measured: constrained IoU ≥ 0.934, parting (±1 px) ≥ 0.796.
                let bound = if kind == ViewImageKind::Parting {
                    0.75
                } else {
                    0.88
                };
                assert!(overlap >= bound, "{name} view {i} {kind:?}: {overlap}");
            }
        }
    }
}

#[test]
fn another_aspect_ratio_is_an_error_naming_view_file_and_sizes() {
    let c = case("ponytail");
    let tmp = tempfile::tempdir().unwrap();
    std::fs::copy(
        c.views.dir().join("cameras.json"),
        tmp.path().join("cameras.json"),
    )
    .unwrap();
    RgbImage::from_pixel(512, 384, Rgb([90, 90, 90]))
        .save(tmp.path().join("left.gray.png"))
        .unwrap();
    let dir = ViewsDir::open(tmp.path()).unwrap();
    let e = read_guidance(&dir, &c.scene, c.hair_faces(), &Config::default().answers)
        .expect_err("4:3 answer for a square camera");
    let msg = e.to_string();
    assert!(
        msg.contains("\"left\"")
            && msg.contains("left.gray.png")
            && msg.contains("512x384")
            && msg.contains("256x256"),
        "{msg}"
    );
}

#[test]
fn blank_and_unrelated_answers_are_refused_with_the_reason() {
    let c = case("ponytail");
    let bob = case("bob");
    let tmp = tempfile::tempdir().unwrap();
    std::fs::copy(
        c.views.dir().join("cameras.json"),
        tmp.path().join("cameras.json"),
    )
    .unwrap();
    let names: Vec<String> = c.views.views().iter().map(|v| v.name.clone()).collect();
    // front: blank gray (black) at 2×; every other view: bob's gray (another hairstyle);
    // left also gets noise as its parting answer.
    GrayImage::new(512, 512)
        .save(tmp.path().join("front.gray.png"))
        .unwrap();
    for (i, v) in bob.views.views().iter().enumerate().skip(1) {
        let p = bob.views.find(v, ViewImageKind::Gray).unwrap();
        std::fs::copy(p, tmp.path().join(format!("{}.gray.png", names[i]))).unwrap();
    }
    let noise = RgbImage::from_fn(256, 256, |x, y| {
        let h = (x.wrapping_mul(2_654_435_761) ^ y.wrapping_mul(40_503))
            .wrapping_mul(2_246_822_519)
            >> 24;
        Rgb([h as u8, (h * 7) as u8, (h * 13) as u8])
    });
    noise.save(tmp.path().join("left.parting.png")).unwrap();
    let dir = ViewsDir::open(tmp.path()).unwrap();
    let read = c.read(&dir);
    assert_eq!(read.answers.len(), 7);
    for a in &read.answers {
        assert_eq!(a.registration.outcome, AnswerOutcome::Refused, "{a:?}");
        let w = a.warning().expect("a refusal is a warning");
        assert!(w.contains(&a.view) && w.contains("skipped"), "{w}");
    }
    let front = &read.answers[0];
    assert!(
        front.resampled && front.registration.note.contains("blank"),
        "{front:?}"
    );
    assert!(
        read.answers[1..]
            .iter()
            .all(|a| a.registration.note.contains("cannot be registered")),
        "{:?}",
        read.answers
    );
    assert!(
        read.guidance
            .iter()
            .all(|g| g.gray.is_none() && g.parting.is_none())
    );
}

//! Per-vertex label accuracy, parting Hausdorff, constrained-region counts, degraded and
//! garbage overlays, and the geometric detector against the hair-synth ground truth (see
//! `common` for how Ω, the per-vertex GT and the visible GT parting are built).
//!
//! Cases: the committed fixtures `ponytail`, `bob`; generated small `bun`, `half_up`,
//! `long_straight` (`SynthOptions::small()`, 256² views as the fixtures).

use hair_testkit::semantics as common;
use std::collections::VecDeque;
use std::sync::OnceLock;

use common::{GtCase, Overlays, fixture_case, generated_case};
use hair_mesh::topology::vertex_neighbors;
use hair_semantics::{DiagnosticCode, Region, SemanticsError, SemanticsOptions};
use hair_synth::Style;
use image::{Rgb, RgbImage};

fn case(name: &str) -> &'static GtCase {
    static CASES: [OnceLock<GtCase>; 5] = [const { OnceLock::new() }; 5];
    let (k, make): (usize, fn() -> GtCase) = match name {
        "ponytail" => (0, || fixture_case("ponytail")),
        "bob" => (1, || fixture_case("bob")),
        "bun" => (2, || generated_case(Style::Bun)),
        "half_up" => (3, || generated_case(Style::HalfUp)),
        "long_straight" => (4, || generated_case(Style::LongStraight)),
        _ => unreachable!("unknown case {name}"),
    };
    CASES[k].get_or_init(make)
}

/// Number of connected pieces of each gathering group.
fn gathering_pieces(c: &GtCase, regions: &[Region], groups: u32) -> Vec<usize> {
    let nbr = vertex_neighbors(&c.omega);
    (0..groups)
        .map(|g| {
            let is = |v: usize| regions[v] == Region::Gathering { group: g };
            let mut seen = vec![false; regions.len()];
            let mut pieces = 0;
            for s in 0..regions.len() {
                if !is(s) || seen[s] {
                    continue;
                }
                pieces += 1;
                seen[s] = true;
                let mut q = VecDeque::from([s]);
                while let Some(u) = q.pop_front() {
                    for &v in nbr.row(u) {
                        if is(v as usize) && !seen[v as usize] {
                            seen[v as usize] = true;
                            q.push_back(v as usize);
                        }
                    }
                }
            }
            pieces
        })
        .collect()
}

fn check_perfect(name: &str, groups: u32, min_accuracy: f64) {
    let c = case(name);
    let out = c.run();
    let acc = c.accuracy(&out.regions);
    eprintln!("{name} perfect: {} group(s); {acc}", out.group_count);
    assert_eq!(out.group_count, groups, "{name}: {:?}", out.diagnostics);
    assert!(acc.all() >= min_accuracy, "{name}: {acc}");
    // Excluded vertices (no GT strand within 1 cm) stay a minority.
    assert!(
        acc.excluded * 5 < c.omega.vertex_count(),
        "{name}: {} excluded",
        acc.excluded
    );
    let pieces = gathering_pieces(c, &out.regions, out.group_count);
    eprintln!("{name}: gathering pieces per group {pieces:?}");
    assert!(pieces.iter().all(|&p| p <= 1), "{pieces:?}");
}

#[test]
fn ponytail_perfect_overlays() {
    check_perfect("ponytail", 1, 0.95);
}

#[test]
fn bob_perfect_overlays_and_parting() {
    check_perfect("bob", 0, 0.95);
    check_parting("bob", 0.01, 0.01);
}

#[test]
fn bun_perfect_overlays() {
    check_perfect("bun", 1, 0.95);
}

/// Half-up: the perfect overlays carry no evidence for the boundary between the gathered upper
/// hair and the loose lower hair; the below-the-tie rule (hair below the tie height that
/// continues into hanging hair is loose) puts it there (measured 99.05%).
#[test]
fn half_up_perfect_overlays() {
    check_perfect("half_up", 1, 0.95);
}

#[test]
fn long_straight_perfect_overlays_and_parting() {
    check_parting("long_straight", 0.01, 0.01);
    check_perfect("long_straight", 0, 0.95);
}

/// Symmetric Hausdorff over the visible part: `fitted → GT curve` must be within `one_sided`,
/// `visible GT samples → fitted` within `other`.
fn check_parting(name: &str, one_sided: f32, other: f32) {
    let c = case(name);
    let out = c.run();
    assert_eq!(out.partings.len(), 1, "{name}: {:?}", out.diagnostics);
    assert!(c.visible_parting.len() >= 10, "{name}: visible GT parting");
    let (a, b) = c.parting_hausdorff(&out);
    eprintln!(
        "{name}: parting fitted→GT {a:.4} m, visible GT→fitted {b:.4} m (symmetric {:.4} m), {} visible GT samples",
        a.max(b),
        c.visible_parting.len()
    );
    assert!(a < one_sided, "{name}: fitted→GT {a}");
    assert!(b < other, "{name}: GT→fitted {b}");
}

#[test]
fn synth_degraded_sets_keep_accuracy() {
    for name in ["bun", "half_up", "long_straight"] {
        let c = case(name);
        assert_eq!(c.degraded.len(), 3);
        for (kind, set) in &c.degraded {
            let out = c.run_with(set, &SemanticsOptions::default());
            let acc = c.accuracy(&out.regions);
            eprintln!(
                "{name} {kind}: {} group(s), {} parting(s); {acc}",
                out.group_count,
                out.partings.len()
            );
            assert!(acc.all() >= 0.90, "{name} {kind}: {acc}");
            let groups = if name == "long_straight" { 0 } else { 1 };
            assert_eq!(out.group_count, groups, "{name} {kind}");
            if name == "long_straight" {
                assert_eq!(out.partings.len(), 1, "{name} {kind}");
                let (a, _) = c.parting_hausdorff(&out);
                assert!(a < 0.015, "{name} {kind}: fitted→GT {a}");
            }
            if kind == "missing_view" {
                assert!(out.diagnostics.iter().any(
                    |d| d.view.as_deref() == Some("back") && d.message.contains("no overlays")
                ));
            }
        }
    }
}

/// Deterministic xorshift for the test's own degradations.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn range(&mut self, lo: i32, hi: i32) -> i32 {
        lo + (self.next() % (hi - lo + 1) as u64) as i32
    }
}

fn map_all(overlays: &[Overlays], f: impl Fn(&RgbImage, bool) -> RgbImage) -> Vec<Overlays> {
    overlays
        .iter()
        .map(|o| Overlays {
            parting: o.parting.as_ref().map(|i| f(i, true)),
            constrained: o.constrained.as_ref().map(|i| f(i, false)),
        })
        .collect()
}

/// JPEG-like drift: a global tint plus per-pixel noise ±20 levels.
fn colour_drift(img: &RgbImage, _: bool) -> RgbImage {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let mut out = img.clone();
    for px in out.pixels_mut() {
        let tint = [10, -8, 6];
        for (c, t) in px.0.iter_mut().zip(tint) {
            *c = (i32::from(*c) + t + rng.range(-20, 20)).clamp(0, 255) as u8;
        }
    }
    out
}

/// Red strokes dilated to 3 px.
fn thicker(img: &RgbImage, parting: bool) -> RgbImage {
    if !parting {
        return img.clone();
    }
    let mut out = img.clone();
    let (w, h) = img.dimensions();
    for y in 0..h {
        for x in 0..w {
            if img.get_pixel(x, y).0 == [255, 0, 0] {
                for (dx, dy) in [(-1i32, 0i32), (1, 0), (0, -1), (0, 1), (1, 1), (-1, -1)] {
                    let (nx, ny) = (x as i32 + dx, y as i32 + dy);
                    if nx >= 0 && ny >= 0 && (nx as u32) < w && (ny as u32) < h {
                        out.put_pixel(nx as u32, ny as u32, Rgb([255, 0, 0]));
                    }
                }
            }
        }
    }
    out
}

/// Stray 1–2 px specks of the overlay's colour on 0.2% of the pixels.
fn speckles(img: &RgbImage, parting: bool) -> RgbImage {
    let mut rng = Rng(0x2545_f491_4f6c_dd1d);
    let mut out = img.clone();
    let (w, h) = img.dimensions();
    let colour = if parting {
        Rgb([255, 0, 0])
    } else {
        Rgb([0, 0, 255])
    };
    for _ in 0..(w * h / 500) {
        let (x, y) = (
            rng.range(0, w as i32 - 2) as u32,
            rng.range(0, h as i32 - 2) as u32,
        );
        out.put_pixel(x, y, colour);
        if rng.next().is_multiple_of(2) {
            out.put_pixel(x + 1, y, colour);
        }
    }
    out
}

/// Content shifted by (2, 1) px (edge pixels repeated).
fn shifted(img: &RgbImage, _: bool) -> RgbImage {
    let (w, h) = img.dimensions();
    RgbImage::from_fn(w, h, |x, y| {
        *img.get_pixel(x.saturating_sub(2), y.saturating_sub(1))
    })
}

/// Content rescaled by 1.02 about the image centre (nearest neighbour), same canvas.
fn rescaled(img: &RgbImage, _: bool) -> RgbImage {
    let (w, h) = img.dimensions();
    let (cx, cy) = (w as f32 / 2.0, h as f32 / 2.0);
    RgbImage::from_fn(w, h, |x, y| {
        let sx = (cx + (x as f32 + 0.5 - cx) / 1.02)
            .floor()
            .clamp(0.0, w as f32 - 1.0);
        let sy = (cy + (y as f32 + 0.5 - cy) / 1.02)
            .floor()
            .clamp(0.0, h as f32 - 1.0);
        *img.get_pixel(sx as u32, sy as u32)
    })
}

#[test]
fn own_degradations_keep_accuracy() {
    type Degrade = fn(&RgbImage, bool) -> RgbImage;
    let kinds: [(&str, Degrade); 5] = [
        ("colour_drift", colour_drift),
        ("thicker_line", thicker),
        ("speckles", speckles),
        ("shifted", shifted),
        ("rescaled", rescaled),
    ];
    for name in ["ponytail", "bob"] {
        let c = case(name);
        for (kind, f) in kinds {
            let set = map_all(&c.overlays, f);
            let out = c.run_with(&set, &SemanticsOptions::default());
            let acc = c.accuracy(&out.regions);
            eprintln!(
                "{name} {kind}: {} group(s), {} parting(s); {acc}",
                out.group_count,
                out.partings.len()
            );
            assert!(acc.all() >= 0.90, "{name} {kind}: {acc}");
            assert_eq!(
                out.group_count,
                u32::from(name == "ponytail"),
                "{name} {kind}"
            );
            if name == "bob" {
                assert_eq!(
                    out.partings.len(),
                    1,
                    "{name} {kind}: {:?}",
                    out.diagnostics
                );
                let (a, _) = c.parting_hausdorff(&out);
                eprintln!("{name} {kind}: fitted→GT {a:.4} m");
                assert!(a < 0.015, "{name} {kind}: fitted→GT {a}");
            }
            if kind == "speckles" {
                assert!(
                    out.diagnostics
                        .iter()
                        .any(|d| d.code == DiagnosticCode::SpecksRemoved),
                    "{name}: {:?}",
                    out.diagnostics
                );
            }
        }
    }
}

#[test]
fn garbage_overlays_on_the_ponytail_fixture() {
    let c = case("ponytail");
    let (w, h) = c.overlays[0]
        .parting
        .as_ref()
        .expect("overlay")
        .dimensions();
    let fill = |rgb: [u8; 3]| RgbImage::from_pixel(w, h, Rgb(rgb));
    let all = |p: RgbImage, q: RgbImage| -> Vec<Overlays> {
        c.overlays
            .iter()
            .map(|_| Overlays {
                parting: Some(p.clone()),
                constrained: Some(q.clone()),
            })
            .collect()
    };
    // All red partings, all blue masks: every view's overlays dropped, nothing inferred.
    let out = c.run_with(
        &all(fill([255, 0, 0]), fill([0, 0, 255])),
        &SemanticsOptions::default(),
    );
    let count = |code| out.diagnostics.iter().filter(|d| d.code == code).count();
    assert_eq!(count(DiagnosticCode::PartingDropped), c.views.len());
    assert_eq!(count(DiagnosticCode::ConstrainedDropped), c.views.len());
    assert!(out.partings.is_empty());
    assert_eq!(out.group_count, 0);
    // Black images: blank, dropped.
    let out = c.run_with(
        &all(fill([0, 0, 0]), fill([0, 0, 0])),
        &SemanticsOptions::default(),
    );
    assert!(out.diagnostics.iter().any(|d| d.message.contains("blank")));
    assert_eq!(out.group_count, 0);
    // Wrong size: an error naming the view.
    let mut set = c.overlays.clone();
    set[2].constrained = Some(RgbImage::new(w / 2, h));
    match c.try_run_with(&set, &SemanticsOptions::default()) {
        Err(e @ SemanticsError::ImageSize { .. }) => {
            assert!(e.to_string().contains(&c.views[2].name), "{e}")
        }
        other => panic!("expected ImageSize, got {other:?}"),
    }
}

#[test]
fn detector_on_synth_cases() {
    for (name, expected) in [
        ("ponytail", 1),
        ("bun", 1),
        ("bob", 0),
        ("long_straight", 0),
    ] {
        let c = case(name);
        let out = c.run_detector();
        eprintln!(
            "{name} detector: {} group(s); detections {:?}",
            out.group_count,
            out.detections
                .iter()
                .map(|d| (d.vertices.len(), d.confidence))
                .collect::<Vec<_>>()
        );
        assert_eq!(out.group_count, expected, "{name}: {:?}", out.diagnostics);
        if expected > 0 {
            // The detected structure sits at the GT tie side of the head: its vertices are
            // mostly GT-constrained or gathering near the tie.
            let tie = c.tie.expect("tie");
            let p = c.omega.positions();
            let cons: Vec<usize> = (0..p.len())
                .filter(|&v| matches!(out.regions[v], Region::Constrained { .. }))
                .collect();
            let gt_c = cons
                .iter()
                .filter(|&&v| c.gt[v] == Some(common::Kind::Constrained))
                .count();
            let mean_tie: f32 =
                cons.iter().map(|&v| p[v].distance(tie)).sum::<f32>() / cons.len() as f32;
            eprintln!(
                "{name} detector: {} constrained, {gt_c} GT-constrained, mean distance to tie {mean_tie:.3} m",
                cons.len()
            );
            assert!(gt_c * 2 >= cons.len(), "{name}: {gt_c} of {}", cons.len());
        }
    }
}

/// G-buffers of `Ω ∪ bust` (bust faces numbered after Ω's, not filtered): face ids beyond Ω
/// are occluders, so the partition equals the one through `occluded_gbuffer`.
#[test]
fn unfiltered_union_gbuffers_treat_extra_faces_as_occluders() {
    use hair_mesh::{TriMesh, Validation};
    use hair_render::{RasterOptions, rasterize};
    let c = case("ponytail");
    let off = c.omega.vertex_count() as u32;
    let mut p = c.omega.positions().to_vec();
    p.extend_from_slice(c.bust.positions());
    let mut t = c.omega.triangles().to_vec();
    t.extend(c.bust.triangles().iter().map(|f| f.map(|i| i + off)));
    let (scene, _) = TriMesh::new(p, t, Validation::Strict).expect("union");
    let raw: Vec<_> = c
        .views
        .iter()
        .map(|v| rasterize(&scene, &v.camera, &RasterOptions::default()).expect("raster"))
        .collect();
    let nf = c.omega.face_count() as u32;
    let occluder_px: usize = raw
        .iter()
        .map(|g| {
            g.face_id
                .iter()
                .filter(|&&f| f != hair_render::NO_FACE && f >= nf)
                .count()
        })
        .sum();
    assert!(occluder_px > 1000, "{occluder_px} bust pixels");
    let input = hair_semantics::SemanticsInput {
        views: c
            .views
            .iter()
            .zip(&raw)
            .zip(&c.overlays)
            .map(|((v, g), o)| hair_semantics::ViewInput {
                view: v,
                gbuffer: Some(g),
                parting: o.parting.as_ref(),
                constrained: o.constrained.as_ref(),
            })
            .collect(),
        scalp_mesh: Some(&c.scalp_patch),
        head: Some(&c.bust),
        ..hair_semantics::SemanticsInput::default()
    };
    let out = hair_semantics::partition(
        &c.omega,
        &c.scalp_flags,
        &input,
        &SemanticsOptions::default(),
    )
    .expect("partition");
    let reference = c.run();
    assert_eq!(out.group_count, reference.group_count);
    assert_eq!(out.regions, reference.regions);
    assert_eq!(out.interfaces, reference.interfaces);
}

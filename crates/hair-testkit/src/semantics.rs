//! Ground-truth harness shared by the accuracy tests.
//!
//! A case is either a committed fixture (`fixtures/synth/<style>/`) or a generated
//! `hair_synth` case. From it the harness builds what the facade builds:
//!
//! - **Ω** = `hair_align::subtract_bust(full.glb, bust, scalp patch)` with its scalp flags;
//! - per view, the **G-buffer of Ω occluded by the bust** (`occluded_gbuffer`), through which the
//!   overlays (drawn on renders of hair ∪ bust) are projected;
//! - **per-vertex ground truth** on Ω: scalp-flagged vertices are `Scalp`; every other vertex
//!   takes the region of the nearest GT strand point (k-d tree over all points; hair-synth
//!   `Loose → Loose`, `Gathering → Gathering`, `Constrained → Constrained`) when that point lies
//!   within [`GT_MAX_DISTANCE`]; vertices farther from every strand (envelope bulges, smoothing
//!   artefacts, the bust-contact rim) are **excluded** from the accuracy and counted;
//! - the **visible GT parting**: the GT curve resampled every 2 mm, keeping the samples that
//!   some view shows (projected depth within hair-synth's `PARTING_DEPTH_TOLERANCE` of that
//!   view's depth buffer of `full`, the same test hair-synth uses to draw the red pixels).
#![allow(missing_docs)]

use std::path::Path;

use crate::fixtures::mesh;
use glam::Vec3;
use hair_mesh::TriMesh;
use hair_render::{GBuffer, RasterOptions, View, rasterize, read_cameras_json};
use hair_semantics::project::occluded_gbuffer;
use hair_semantics::{
    Region, SemanticsInput, SemanticsOptions, SurfacePartition, ViewInput, partition,
};
use hair_synth::Region as GtRegion;
use image::RgbImage;
use kiddo::{ImmutableKdTree, SquaredEuclidean};

/// Vertices farther than this from every GT strand point are excluded from the accuracy.
///
/// # Units
/// Metres.
pub const GT_MAX_DISTANCE: f32 = 0.01;
/// Voxel of the Ω subtraction in the tests (the committed cases use 9 mm envelope voxels).
///
/// # Units
/// Metres.
pub const OMEGA_VOXEL: f32 = 0.005;

/// One view's overlays (either may be missing).
#[derive(Clone)]
pub struct Overlays {
    pub parting: Option<RgbImage>,
    pub constrained: Option<RgbImage>,
}

pub struct GtCase {
    pub name: String,
    pub full: TriMesh,
    pub bust: TriMesh,
    pub scalp_patch: TriMesh,
    pub omega: TriMesh,
    pub scalp_flags: Vec<bool>,
    pub views: Vec<View>,
    pub gbuffers: Vec<GBuffer>,
    pub overlays: Vec<Overlays>,
    /// GT kind of each Ω vertex (`None` = excluded).
    pub gt: Vec<Option<Kind>>,
    pub gt_parting: Option<Vec<Vec3>>,
    pub visible_parting: Vec<Vec3>,
    pub tie: Option<Vec3>,
    /// hair-synth's degraded overlay sets `(kind, per-view overlays)` (generated cases only;
    /// a view missing from a set has no overlays).
    pub degraded: Vec<(String, Vec<Overlays>)>,
}

/// Region kind (groups ignored).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Loose = 0,
    Scalp = 1,
    Gathering = 2,
    Constrained = 3,
}

impl Kind {
    pub fn of(r: Region) -> Kind {
        match r {
            Region::Loose => Kind::Loose,
            Region::Scalp => Kind::Scalp,
            Region::Gathering { .. } => Kind::Gathering,
            Region::Constrained { .. } => Kind::Constrained,
        }
    }
}

/// The bust and its scalp patch of the fixtures.
pub use crate::fixtures::bust;

/// Loads a committed fixture case.
pub fn fixture_case(style: &str) -> GtCase {
    dir_case(&crate::fixtures::synth_case(style), style)
}

/// Loads a case written in the fixture layout (`full.glb`, `gt.hair`, `gt.json`,
/// `views/`), e.g. the full-size `target/synth/<style>/` of `cargo xtask fixtures`.
pub fn dir_case(dir: &Path, style: &str) -> GtCase {
    let full = mesh(&dir.join("full.glb"));
    let (bust, scalp_patch) = bust();
    let views = read_cameras_json(&dir.join("views/cameras.json")).expect("cameras");
    let load = |name: &str, kind: &str| -> Option<RgbImage> {
        image::open(dir.join(format!("views/{name}.{kind}.png")))
            .ok()
            .map(|i| i.to_rgb8())
    };
    let overlays = views
        .iter()
        .map(|v| Overlays {
            parting: load(&v.name, "parting"),
            constrained: load(&v.name, "constrained"),
        })
        .collect();
    let groom = hair_groom::read_groom(dir.join("gt.hair")).expect("gt.hair");
    let gt: hair_synth::GtJson =
        serde_json::from_str(&std::fs::read_to_string(dir.join("gt.json")).expect("gt.json"))
            .expect("gt.json parses");
    let mut regions = Vec::with_capacity(groom.point_count());
    for (s, w) in groom.offsets().windows(2).enumerate() {
        let tie = gt.tie_index[s];
        let before = match gt.strand_region[s] {
            GtRegion::Gathering => GtRegion::Gathering,
            _ => GtRegion::Loose,
        };
        for k in 0..(w[1] - w[0]) {
            regions.push(if tie >= 0 && k as i64 >= tie {
                GtRegion::Constrained
            } else {
                before
            });
        }
    }
    let parting = gt
        .parting
        .map(|p| p.into_iter().map(Vec3::from).collect::<Vec<_>>())
        .filter(|p| p.len() >= 2);
    let tie = gt.params.tie;
    build(
        style,
        full,
        bust,
        scalp_patch,
        views,
        overlays,
        groom.points(),
        &regions,
        parting,
        tie,
    )
}

/// Generates a small case of `style` (hair-synth `SynthOptions::small()`).
pub fn generated_case(style: hair_synth::Style) -> GtCase {
    generated_case_with(style, &hair_synth::SynthOptions::small())
}

/// Generates a case of `style` with the given hair-synth preset.
pub fn generated_case_with(style: hair_synth::Style, opts: &hair_synth::SynthOptions) -> GtCase {
    let case = hair_synth::generate(style, opts).expect("generate");
    let (bust, scalp_patch) = bust();
    let views = case.views.iter().map(|v| v.view.clone()).collect();
    let overlays = case
        .views
        .iter()
        .map(|v| Overlays {
            parting: Some(v.parting.clone()),
            constrained: Some(v.constrained.clone()),
        })
        .collect();
    let degraded: Vec<(String, Vec<Overlays>)> = hair_synth::render::degraded_sets(&case)
        .into_iter()
        .filter(|(kind, _)| matches!(*kind, "missing_view" | "parting_offset" | "mask_spill"))
        .map(|(kind, set)| {
            let per_view = views_of(&case)
                .iter()
                .map(|name| {
                    set.iter()
                        .find(|v| &v.view.name == name)
                        .map(|v| Overlays {
                            parting: Some(v.parting.clone()),
                            constrained: Some(v.constrained.clone()),
                        })
                        .unwrap_or(Overlays {
                            parting: None,
                            constrained: None,
                        })
                })
                .collect();
            (kind.to_string(), per_view)
        })
        .collect();
    let mut out = build(
        style.name(),
        case.full.clone(),
        bust,
        scalp_patch,
        views,
        overlays,
        case.groom.points(),
        &case.regions,
        case.parting.clone(),
        case.params.tie,
    );
    out.degraded = degraded;
    out
}

fn views_of(case: &hair_synth::SynthCase) -> Vec<String> {
    case.views.iter().map(|v| v.view.name.clone()).collect()
}

#[allow(clippy::too_many_arguments)]
fn build(
    name: &str,
    full: TriMesh,
    bust: TriMesh,
    scalp_patch: TriMesh,
    views: Vec<View>,
    overlays: Vec<Overlays>,
    points: &[Vec3],
    regions: &[GtRegion],
    gt_parting: Option<Vec<Vec3>>,
    tie: Option<Vec3>,
) -> GtCase {
    let vol = hair_align::subtract_bust(
        &full,
        &bust,
        &scalp_patch,
        &hair_align::SubtractOptions::default().with_voxel(OMEGA_VOXEL),
    )
    .expect("Ω = full \\ bust");
    let omega = vol.mesh;
    let scalp_flags = vol.scalp;
    let gbuffers: Vec<GBuffer> = views
        .iter()
        .map(|v| {
            occluded_gbuffer(&omega, &bust, &v.camera, &v.name, &RasterOptions::default())
                .expect("G-buffer")
        })
        .collect();
    let arr: Vec<[f32; 3]> = points.iter().map(|p| p.to_array()).collect();
    let tree = ImmutableKdTree::<f32, 3>::new_from_slice(&arr).expect("k-d tree");
    let gt: Vec<Option<Kind>> = omega
        .positions()
        .iter()
        .zip(&scalp_flags)
        .map(|(p, &s)| {
            if s {
                return Some(Kind::Scalp);
            }
            let n = tree
                .query(&p.to_array())
                .nearest_one::<SquaredEuclidean<f32>>()
                .execute();
            (n.distance <= GT_MAX_DISTANCE * GT_MAX_DISTANCE).then(|| {
                match regions[n.item as usize] {
                    GtRegion::Loose => Kind::Loose,
                    GtRegion::Gathering => Kind::Gathering,
                    GtRegion::Constrained => Kind::Constrained,
                }
            })
        })
        .collect();
    let visible_parting = match &gt_parting {
        Some(curve) => visible_samples(curve, &full, &views),
        None => Vec::new(),
    };
    GtCase {
        name: name.to_string(),
        full,
        bust,
        scalp_patch,
        omega,
        scalp_flags,
        views,
        gbuffers,
        overlays,
        gt,
        gt_parting,
        visible_parting,
        tie,
        degraded: Vec::new(),
    }
}

/// GT curve samples every 2 mm that some view shows (see the module docs).
fn visible_samples(curve: &[Vec3], full: &TriMesh, views: &[View]) -> Vec<Vec3> {
    let mut samples = Vec::new();
    for w in curve.windows(2) {
        let n = ((w[1] - w[0]).length() / 0.002).ceil().max(1.0) as usize;
        for k in 0..n {
            samples.push(w[0].lerp(w[1], k as f32 / n as f32));
        }
    }
    samples.push(*curve.last().expect("curve"));
    let depth: Vec<GBuffer> = views
        .iter()
        .map(|v| rasterize(full, &v.camera, &RasterOptions::default()).expect("raster"))
        .collect();
    samples
        .into_iter()
        .filter(|&p| {
            views.iter().zip(&depth).any(|(v, g)| {
                let Some((px, z)) = v.camera.project(p) else {
                    return false;
                };
                let (x, y) = (px.x.floor() as i64, px.y.floor() as i64);
                if x < 0 || y < 0 || x >= g.width as i64 || y >= g.height as i64 {
                    return false;
                }
                let d = g.depth[(y * g.width as i64 + x) as usize];
                d.is_finite() && z <= d + hair_synth::render::PARTING_DEPTH_TOLERANCE
            })
        })
        .collect()
}

impl GtCase {
    /// Runs the stage with this case's (possibly replaced) overlays.
    pub fn run_with(&self, overlays: &[Overlays], opts: &SemanticsOptions) -> SurfacePartition {
        self.try_run_with(overlays, opts).expect("partition")
    }

    /// [`GtCase::run_with`] returning the stage's error.
    pub fn try_run_with(
        &self,
        overlays: &[Overlays],
        opts: &SemanticsOptions,
    ) -> Result<SurfacePartition, hair_semantics::SemanticsError> {
        let input = SemanticsInput {
            views: self
                .views
                .iter()
                .zip(&self.gbuffers)
                .zip(overlays)
                .map(|((v, g), o)| ViewInput {
                    view: v,
                    gbuffer: Some(g),
                    parting: o.parting.as_ref(),
                    constrained: o.constrained.as_ref(),
                })
                .collect(),
            scalp_mesh: Some(&self.scalp_patch),
            head: Some(&self.bust),
            ..SemanticsInput::default()
        };
        partition(&self.omega, &self.scalp_flags, &input, opts)
    }

    /// Runs the stage without overlays, with the geometric detector.
    pub fn run_detector(&self) -> SurfacePartition {
        let input = SemanticsInput {
            scalp_mesh: Some(&self.scalp_patch),
            head: Some(&self.bust),
            constrained_fallback: hair_semantics::ConstrainedFallback::Detect,
            ..SemanticsInput::default()
        };
        partition(
            &self.omega,
            &self.scalp_flags,
            &input,
            &SemanticsOptions::default(),
        )
        .expect("partition")
    }

    pub fn run(&self) -> SurfacePartition {
        self.run_with(&self.overlays, &SemanticsOptions::default())
    }

    /// Accuracy over the evaluated vertices.
    pub fn accuracy(&self, regions: &[Region]) -> Accuracy {
        let mut a = Accuracy::default();
        for (g, r) in self.gt.iter().zip(regions) {
            let Some(g) = *g else {
                a.excluded += 1;
                continue;
            };
            let k = Kind::of(*r);
            a.confusion[g as usize][k as usize] += 1;
        }
        a
    }

    /// Symmetric Hausdorff distance between the fitted scalp curves and the visible GT part:
    /// max of (every fitted point → GT curve) and (every visible GT sample → fitted curves).
    ///
    /// # Units
    /// Metres.
    pub fn parting_hausdorff(&self, out: &SurfacePartition) -> (f32, f32) {
        let gt = self.gt_parting.as_ref().expect("GT parting");
        let fitted_to_gt = out
            .partings
            .iter()
            .flat_map(|p| p.scalp.iter())
            .map(|&q| point_polyline(q, gt))
            .fold(0.0f32, f32::max);
        let gt_to_fitted = self
            .visible_parting
            .iter()
            .map(|&q| {
                out.partings
                    .iter()
                    .map(|p| point_polyline(q, &p.scalp))
                    .fold(f32::INFINITY, f32::min)
            })
            .fold(0.0f32, f32::max);
        (fitted_to_gt, gt_to_fitted)
    }
}

pub fn point_polyline(p: Vec3, line: &[Vec3]) -> f32 {
    if line.len() == 1 {
        return p.distance(line[0]);
    }
    line.windows(2)
        .map(|w| {
            let d = w[1] - w[0];
            let t = ((p - w[0]).dot(d) / d.length_squared().max(1e-20)).clamp(0.0, 1.0);
            p.distance(w[0] + d * t)
        })
        .fold(f32::INFINITY, f32::min)
}

/// Confusion matrix `[gt kind][predicted kind]` (Loose, Scalp, Gathering, Constrained).
#[derive(Clone, Debug, Default)]
pub struct Accuracy {
    pub confusion: [[usize; 4]; 4],
    pub excluded: usize,
}

impl Accuracy {
    pub fn evaluated(&self) -> usize {
        self.confusion.iter().flatten().sum()
    }
    pub fn all(&self) -> f64 {
        let ok: usize = (0..4).map(|k| self.confusion[k][k]).sum();
        ok as f64 / self.evaluated().max(1) as f64
    }
    /// Accuracy over the non-scalp GT vertices (the scalp is given, not inferred).
    pub fn hair(&self) -> f64 {
        let rows = [0usize, 2, 3];
        let ok: usize = rows.iter().map(|&k| self.confusion[k][k]).sum();
        let n: usize = rows
            .iter()
            .map(|&k| self.confusion[k].iter().sum::<usize>())
            .sum();
        ok as f64 / n.max(1) as f64
    }
}

impl std::fmt::Display for Accuracy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "accuracy {:.2}% (hair {:.2}%) over {} vertices, {} excluded; confusion [gt L S G C][pred L S G C] {:?}",
            100.0 * self.all(),
            100.0 * self.hair(),
            self.evaluated(),
            self.excluded,
            self.confusion
        )
    }
}

//! A hair-synth case's ground-truth orientation field as the tracer's input, shared by the
//! trace accuracy tests (`tests/trace.rs`) and `cargo xtask lab trace-diag` / `trace-stops`.
//!
//! Per case: Ω = `full.glb \ bust` ([`omega`], [`hair_align::subtract_bust`] with the bundled
//! [`bust`]); volume samples are Poisson samples inside Ω, each carrying the GT oriented tangent
//! there (root → tip: by default [`gt_orientation`], the distance-weighted mean of the [`K`]
//! nearest GT tangents); scalp samples are Poisson samples of the bust's scalp patch carrying its
//! outward normal ([`ScalpSamples`]). [`Setup`] holds Ω, the samples, the scalp and the field;
//! [`Setup::domain`] is the tracer's domain (inside Ω, the bust as the obstacle). The tracer then
//! grows as many strands as the GT has (seed [`SEED`]) and the callers score the result against
//! the GT groom (F1 at 3 mm / 30° on both grooms resampled every 1 mm, and
//! [`Setup::coverage`]).

use std::path::Path;
use std::sync::OnceLock;

use glam::Vec3;
use hair_align::{HairVolume, SubtractOptions, subtract_bust};
use hair_eval::{OrientedPoints, volume_coverage};
use hair_mesh::sampling::{
    DEFAULT_MAX_CELLS, PoissonOptions, poisson_in_sdf, poisson_surface, radius_for_area_count,
    radius_for_volume_count, surface_area,
};
use hair_mesh::{TriMesh, Validation};
use hair_synth::reference::Reference;
use hair_synth::{Bust, Style, SynthOptions};
use hair_trace::{FnDomain, OrientationField, SampleKind, Scalp};

/// GT tangents averaged per volume sample ([`gt_orientation`]).
pub const K: usize = 8;
/// Volume samples (the paper's ~10k samples in all, with the scalp's).
pub const VOLUME_SAMPLES: usize = 8_000;
/// Scalp samples.
pub const SCALP_SAMPLES: usize = 1_000;
/// Seed of the tracer's root sampler.
pub const SEED: u64 = 11;

/// The bundled bust (`fixtures/bust`, [`hair_synth::bust::DEFAULT_COLLISION_VOXEL`]), loaded
/// once per process.
///
/// # Panics
/// When the bust cannot be loaded: it is part of the repository.
pub fn bust() -> &'static Bust {
    static BUST: OnceLock<Bust> = OnceLock::new();
    BUST.get_or_init(|| {
        Bust::load(
            &crate::fixtures::fixtures().join("bust"),
            hair_synth::bust::DEFAULT_COLLISION_VOXEL,
        )
        .expect("bundled bust")
    })
}

/// A GT case: its LRM-like surface and its GT groom.
pub struct Case {
    /// The surface (`full.glb`: envelope ∪ bust).
    pub full: TriMesh,
    /// The GT groom, queryable.
    pub reference: Reference,
}

impl Case {
    /// The committed fixture `fixtures/synth/<style>/`.
    ///
    /// # Panics
    /// When its files cannot be read.
    pub fn fixture(style: &str) -> Case {
        Case::from_dir(&crate::fixtures::synth_case(style))
    }

    /// A case folder written by `hair_synth::write_case` (`full.glb`, `gt.hair`, `gt.json`),
    /// e.g. the full-size ones under `target/synth/<style>/`.
    ///
    /// # Panics
    /// When its files cannot be read.
    pub fn from_dir(dir: &Path) -> Case {
        let full = hair_mesh::io::read_mesh(&dir.join("full.glb"), Validation::Clean)
            .unwrap_or_else(|e| panic!("{}: {e}", dir.join("full.glb").display()))
            .0;
        let reference = Reference::load(dir).expect("gt.hair + gt.json");
        Case { full, reference }
    }

    /// A case generated on the bundled [`bust`] with `opts` (its inputs are not needed:
    /// [`SynthOptions::with_build_inputs`] `false` saves the time): its GT groom and its
    /// LRM-like surface (the envelope ∪ bust of [`hair_synth::envelope::build`]).
    ///
    /// # Panics
    /// When generation fails (invalid `opts`).
    pub fn generated(style: Style, opts: &SynthOptions) -> Case {
        let case = hair_synth::generate_with_bust(style, bust(), opts).expect("GT case");
        let full = hair_synth::envelope::build(&case, bust(), opts)
            .expect("envelope")
            .mesh;
        Case {
            full,
            reference: Reference::from_case(&case),
        }
    }
}

/// The GT oriented tangent at `p` ([`Reference::orientation_at`] over the [`K`] nearest GT
/// points, any distance), the nearest GT tangent where those cancel.
///
/// # Panics
/// On an empty GT groom.
pub fn gt_orientation(reference: &Reference, p: Vec3) -> Vec3 {
    reference
        .orientation_at(p, K, f32::INFINITY)
        .or_else(|| reference.nearest(p).map(|s| s.tangent))
        .expect("a non-empty GT groom")
}

/// Ω = `full \ bust` on the bundled [`bust`] ([`hair_align::subtract_bust`]).
///
/// # Panics
/// When the subtraction fails.
pub fn omega(full: &TriMesh, options: &SubtractOptions) -> HairVolume {
    let bust = bust();
    subtract_bust(full, &bust.mesh, &bust.scalp, options).expect("Ω")
}

/// What the scalp samples carry.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ScalpSamples {
    /// The scalp's outward normal (the method's input).
    Normal,
    /// The GT tangent there (the normal where there is none).
    Gt,
    /// No scalp samples.
    None,
}

/// How the field's samples are drawn.
#[derive(Clone, Copy, Debug)]
pub struct FieldOptions {
    /// Volume samples in Ω (default [`VOLUME_SAMPLES`]).
    pub volume_samples: usize,
    /// [`PoissonOptions::max_cells`] of the volume sampler (default
    /// [`hair_mesh::sampling::DEFAULT_MAX_CELLS`]; raise it for many samples in a large Ω).
    pub max_cells: usize,
    /// What the scalp samples carry (default [`ScalpSamples::Normal`]).
    pub scalp: ScalpSamples,
}

impl Default for FieldOptions {
    fn default() -> Self {
        FieldOptions {
            volume_samples: VOLUME_SAMPLES,
            max_cells: DEFAULT_MAX_CELLS,
            scalp: ScalpSamples::Normal,
        }
    }
}

/// Ω, the samples and the GT orientation field over them.
pub struct Setup {
    /// Ω and the bust's SDF.
    pub vol: HairVolume,
    /// The volume samples (Poisson in Ω, seed 1); the field's first samples.
    pub volume: Vec<Vec3>,
    /// The bundled bust's scalp patch.
    pub scalp: Scalp,
    /// Volume samples, then (unless [`ScalpSamples::None`]) the scalp samples ([`SCALP_SAMPLES`]
    /// Poisson samples of the scalp patch, seed 2).
    pub field: OrientationField,
}

impl Setup {
    /// The field of `reference` over Ω: volume samples carry [`gt_orientation`], scalp samples
    /// (for [`ScalpSamples::Gt`]) [`Reference::orientation_at`] over the [`K`] nearest points.
    pub fn new(vol: HairVolume, reference: &Reference, options: &FieldOptions) -> Setup {
        Setup::with_orientations(
            vol,
            options,
            |p| gt_orientation(reference, p),
            |p| reference.orientation_at(p, K, f32::INFINITY),
        )
    }

    /// The field over Ω with volume samples carrying `volume_gt(p)` and, for
    /// [`ScalpSamples::Gt`], scalp samples carrying `scalp_gt(p)` (the normal where `None`).
    ///
    /// # Panics
    /// When sampling fails (e.g. more cells than [`FieldOptions::max_cells`]) or the field is
    /// invalid.
    pub fn with_orientations(
        vol: HairVolume,
        options: &FieldOptions,
        volume_gt: impl Fn(Vec3) -> Vec3,
        scalp_gt: impl Fn(Vec3) -> Option<Vec3>,
    ) -> Setup {
        let bust = bust();
        let rv = radius_for_volume_count(vol.volume_m3, options.volume_samples).expect("radius");
        let volume = poisson_in_sdf(
            &vol.sdf,
            rv,
            &PoissonOptions::default()
                .with_seed(1)
                .with_max_cells(options.max_cells),
        )
        .expect("volume samples");
        let scalp = Scalp::from_mesh(&bust.scalp).expect("scalp");
        let rs = radius_for_area_count(surface_area(&bust.scalp), SCALP_SAMPLES).expect("radius");
        let scalp_samples =
            poisson_surface(&bust.scalp, rs, &PoissonOptions::default().with_seed(2))
                .expect("scalp samples");
        let mut positions = volume.clone();
        let mut orientations: Vec<Vec3> = volume.iter().map(|&p| volume_gt(p)).collect();
        let mut kinds = vec![SampleKind::Volume; volume.len()];
        if options.scalp != ScalpSamples::None {
            for &p in &scalp_samples.points {
                let normal = || scalp.closest_point(p).0.normal;
                positions.push(p);
                orientations.push(match options.scalp {
                    ScalpSamples::Gt => scalp_gt(p).unwrap_or_else(normal),
                    _ => normal(),
                });
                kinds.push(SampleKind::Scalp);
            }
        }
        let field = OrientationField::new(positions, orientations, kinds).expect("field");
        Setup {
            vol,
            volume,
            scalp,
            field,
        }
    }

    /// The tracer's domain: inside Ω (`sdf < 0`), and the bust eroded by `bust` metres
    /// (`bust_sdf < −erosion`) as the obstacle, or no bust for `None`.
    pub fn domain(
        &self,
        bust: Option<f32>,
    ) -> FnDomain<impl Fn(Vec3) -> bool + Sync + '_, impl Fn(Vec3) -> bool + Sync + '_> {
        FnDomain {
            hair: |p: Vec3| self.vol.sdf.sample(p) < 0.0,
            bust: move |p: Vec3| bust.is_some_and(|e| self.vol.bust_sdf.sample(p) < -e),
        }
    }

    /// The fraction of the volume samples with a point of `traced` (a traced groom's points)
    /// within `r` ([`hair_eval::volume_coverage`]; `r` the tracer's radius, metres).
    ///
    /// # Panics
    /// When hair-eval rejects the inputs.
    pub fn coverage(&self, traced: &OrientedPoints, r: f32) -> f64 {
        volume_coverage(&self.volume, traced, r)
            .expect("coverage")
            .covered_fraction
    }
}

//! [`evaluate`]: every metric of docs/design.md §4 in one call, as a serialisable [`EvalReport`].

use glam::Vec3;
use hair_groom::Groom;
use hair_mesh::{MeshQuery, TriMesh};
use hair_render::strands::StrandWidth;
use hair_render::{StrandOptions, View};
use serde::{Deserialize, Serialize};

use crate::f1::rename_empty;
use crate::image::{DEFAULT_MASK_THRESHOLD, ImageMetrics, image_metrics};
use crate::oriented::{
    HairRegion, OrientedOptions, OrientedReport, check_regions, oriented_strand_error_resampled,
};
use crate::physical::{
    CoverageReport, LengthStats, PenetrationReport, RootReport, bust_penetration, length_stats,
    roots_on_scalp, volume_coverage,
};
use crate::{
    DEFAULT_RESAMPLE_SPACING, EvalError, F1Score, OrientationError, OrientedPoints, Threshold,
    default_thresholds, field_orientation_error, precision_recall_f1_points,
};

/// Default root-on-scalp tolerance: 2 mm.
///
/// # Units
/// Metres.
pub const DEFAULT_ROOT_TOLERANCE: f32 = 2e-3;
/// Default volume-coverage radius: 5 mm.
///
/// # Units
/// Metres.
pub const DEFAULT_COVERAGE_RADIUS: f32 = 5e-3;
/// Default strand width of the image metrics' renders: 2 pixels.
pub const DEFAULT_RENDER_WIDTH: StrandWidth = StrandWidth::Pixels(2.0);

/// Options of [`evaluate`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
#[serde(default)]
pub struct EvalOptions {
    /// Resampling spacing of both grooms, metres ([`DEFAULT_RESAMPLE_SPACING`]).
    pub resample_spacing: f32,
    /// F1 thresholds ([`default_thresholds`]).
    pub thresholds: Vec<Threshold>,
    /// Root tolerance, metres ([`DEFAULT_ROOT_TOLERANCE`]).
    pub root_tolerance: f32,
    /// Coverage radius, metres ([`DEFAULT_COVERAGE_RADIUS`]).
    pub coverage_radius: f32,
    /// Silhouette coverage threshold ([`DEFAULT_MASK_THRESHOLD`]).
    pub mask_threshold: f32,
    /// Strand rasterizer options of the image metrics (width [`DEFAULT_RENDER_WIDTH`]).
    pub render: StrandOptions,
    /// Spacing of the points tested for bust penetration, metres
    /// ([`DEFAULT_PENETRATION_SPACING`]; the robust inside test costs a winding-number query
    /// per point, so it runs on a coarser resampling than the F1).
    pub penetration_spacing: f32,
    /// Options of the oriented strand error (radius 3 mm, 8 neighbours; the points are those of
    /// [`EvalOptions::resample_spacing`]).
    pub oriented: OrientedOptions,
}

/// Default [`EvalOptions::penetration_spacing`].
///
/// # Units
/// Metres.
pub const DEFAULT_PENETRATION_SPACING: f32 = 0.005;

impl Default for EvalOptions {
    fn default() -> Self {
        EvalOptions {
            resample_spacing: DEFAULT_RESAMPLE_SPACING,
            thresholds: default_thresholds(),
            root_tolerance: DEFAULT_ROOT_TOLERANCE,
            coverage_radius: DEFAULT_COVERAGE_RADIUS,
            mask_threshold: DEFAULT_MASK_THRESHOLD,
            render: StrandOptions::default().with_width(DEFAULT_RENDER_WIDTH),
            penetration_spacing: DEFAULT_PENETRATION_SPACING,
            oriented: OrientedOptions::default(),
        }
    }
}

impl EvalOptions {
    /// Sets [`EvalOptions::resample_spacing`] (metres).
    pub fn with_resample_spacing(mut self, spacing: f32) -> Self {
        self.resample_spacing = spacing;
        self
    }
    /// Sets [`EvalOptions::thresholds`].
    pub fn with_thresholds(mut self, thresholds: Vec<Threshold>) -> Self {
        self.thresholds = thresholds;
        self
    }
    /// Sets [`EvalOptions::root_tolerance`] (metres).
    pub fn with_root_tolerance(mut self, tolerance: f32) -> Self {
        self.root_tolerance = tolerance;
        self
    }
    /// Sets [`EvalOptions::coverage_radius`] (metres).
    pub fn with_coverage_radius(mut self, radius: f32) -> Self {
        self.coverage_radius = radius;
        self
    }
    /// Sets [`EvalOptions::mask_threshold`].
    pub fn with_mask_threshold(mut self, threshold: f32) -> Self {
        self.mask_threshold = threshold;
        self
    }
    /// Sets [`EvalOptions::penetration_spacing`] (metres).
    pub fn with_penetration_spacing(mut self, spacing: f32) -> Self {
        self.penetration_spacing = spacing;
        self
    }
    /// Sets [`EvalOptions::oriented`].
    pub fn with_oriented(mut self, oriented: OrientedOptions) -> Self {
        self.oriented = oriented;
        self
    }
    /// Sets [`EvalOptions::render`].
    pub fn with_render(mut self, render: StrandOptions) -> Self {
        self.render = render;
        self
    }
}

/// Optional inputs of [`evaluate`]; each metric that needs a missing input is left out of the
/// report (`None` / empty), never an error.
#[derive(Clone, Copy, Debug, Default)]
#[non_exhaustive]
pub struct EvalContext<'a> {
    /// Closed bust mesh: bust penetration of the predicted groom.
    pub bust: Option<&'a TriMesh>,
    /// Scalp surface (patch or closed mesh): roots on the scalp.
    pub scalp: Option<&'a TriMesh>,
    /// Views: silhouette IoU and 2D orientation error per view.
    pub views: &'a [View],
    /// Volume samples (e.g. of Ω): coverage by the predicted strands.
    pub volume_samples: Option<&'a [Vec3]>,
    /// A predicted volume field `(positions, oriented unit vectors)`: its orientation error
    /// against the reference groom's tangents.
    pub field: Option<(&'a [Vec3], &'a [Vec3])>,
    /// Region label of every reference-groom point (`gt.point_count()` entries, before
    /// resampling): the oriented strand error per region.
    pub gt_regions: Option<&'a [HairRegion]>,
}

impl<'a> EvalContext<'a> {
    /// An empty context (only the groom-vs-groom metrics).
    pub fn new() -> Self {
        Self::default()
    }
    /// Sets [`EvalContext::bust`].
    pub fn with_bust(mut self, bust: &'a TriMesh) -> Self {
        self.bust = Some(bust);
        self
    }
    /// Sets [`EvalContext::scalp`].
    pub fn with_scalp(mut self, scalp: &'a TriMesh) -> Self {
        self.scalp = Some(scalp);
        self
    }
    /// Sets [`EvalContext::views`].
    pub fn with_views(mut self, views: &'a [View]) -> Self {
        self.views = views;
        self
    }
    /// Sets [`EvalContext::volume_samples`].
    pub fn with_volume_samples(mut self, samples: &'a [Vec3]) -> Self {
        self.volume_samples = Some(samples);
        self
    }
    /// Sets [`EvalContext::field`].
    pub fn with_field(mut self, positions: &'a [Vec3], orientations: &'a [Vec3]) -> Self {
        self.field = Some((positions, orientations));
        self
    }
    /// Sets [`EvalContext::gt_regions`].
    pub fn with_gt_regions(mut self, regions: &'a [HairRegion]) -> Self {
        self.gt_regions = Some(regions);
        self
    }
}

/// Image metrics of one named view.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ViewMetrics {
    /// View name.
    pub view: String,
    /// The metrics.
    #[serde(flatten)]
    pub metrics: ImageMetrics,
}

/// Everything [`evaluate`] measured. Millimetres and degrees (field names say so).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalReport {
    /// Strands in the predicted groom.
    pub pred_strands: usize,
    /// Strands in the reference groom.
    pub reference_strands: usize,
    /// Resampling spacing used, millimetres.
    pub resample_spacing_mm: f64,
    /// Precision / recall / F1 per threshold.
    pub f1: Vec<F1Score>,
    /// Predicted strand lengths.
    pub pred_lengths: LengthStats,
    /// Reference strand lengths.
    pub reference_lengths: LengthStats,
    /// Oriented strand error: reference points matched unoriented, then checked for predicted
    /// strands that run tip → root (per region with [`EvalContext::gt_regions`]).
    pub oriented: OrientedReport,
    /// Field orientation error (with [`EvalContext::field`]).
    pub field_orientation: Option<OrientationError>,
    /// Predicted roots on the scalp (with [`EvalContext::scalp`]).
    pub roots: Option<RootReport>,
    /// Bust penetration of the resampled predicted groom (with [`EvalContext::bust`]).
    pub penetration: Option<PenetrationReport>,
    /// Volume coverage by the predicted points (with [`EvalContext::volume_samples`]).
    pub coverage: Option<CoverageReport>,
    /// Image metrics per view (with [`EvalContext::views`]).
    pub views: Vec<ViewMetrics>,
}

impl EvalReport {
    /// Pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self)
            .expect("the report holds only finite numbers and strings")
    }
}

/// Scores `pred` against the reference `gt` (docs/design.md §4): F1 at every threshold, lengths,
/// the oriented strand error, and each context-dependent metric whose input `ctx` provides.
///
/// # Errors
/// [`EvalError::Empty`] for a groom without strands, [`EvalError::BadOption`] for a bad option,
/// [`EvalError::LengthMismatch`] for GT region labels that are not one per GT point, and the
/// errors of the individual metrics (bad field samples, invalid camera).
pub fn evaluate(
    pred: &Groom,
    gt: &Groom,
    ctx: &EvalContext<'_>,
    opts: &EvalOptions,
) -> Result<EvalReport, EvalError> {
    for t in &opts.thresholds {
        t.validate()?;
    }
    opts.oriented.validate()?;
    check_regions(gt, ctx.gt_regions)?;
    let pred_r = pred.resampled(opts.resample_spacing)?;
    let gt_r = gt.resampled(opts.resample_spacing)?;
    let pp = OrientedPoints::from_groom_points(&pred_r)
        .map_err(|e| rename_empty(e, "predicted groom"))?;
    let gp =
        OrientedPoints::from_groom_points(&gt_r).map_err(|e| rename_empty(e, "reference groom"))?;
    let f1 = precision_recall_f1_points(&pp, &gp, &opts.thresholds)?;
    let oriented =
        oriented_strand_error_resampled(&pp, gt, &gt_r, &gp, ctx.gt_regions, &opts.oriented)?;
    let field_orientation = ctx
        .field
        .map(|(x, o)| field_orientation_error(x, o, &gp))
        .transpose()?;
    let roots = ctx
        .scalp
        .map(|s| roots_on_scalp(pred, &MeshQuery::new(s), opts.root_tolerance))
        .transpose()?;
    let penetration = ctx
        .bust
        .map(|b| {
            let coarse = pred.resampled(opts.penetration_spacing)?;
            bust_penetration(&coarse, &MeshQuery::new(b))
        })
        .transpose()?;
    let coverage = ctx
        .volume_samples
        .map(|s| volume_coverage(s, &pp, opts.coverage_radius))
        .transpose()?;
    let views = ctx
        .views
        .iter()
        .map(|v| {
            Ok(ViewMetrics {
                view: v.name.clone(),
                metrics: image_metrics(pred, gt, &v.camera, &opts.render, opts.mask_threshold)?,
            })
        })
        .collect::<Result<Vec<_>, EvalError>>()?;
    Ok(EvalReport {
        pred_strands: pred.strand_count(),
        reference_strands: gt.strand_count(),
        resample_spacing_mm: f64::from(opts.resample_spacing) * 1e3,
        f1,
        pred_lengths: length_stats(pred)?,
        reference_lengths: length_stats(gt)?,
        oriented,
        field_orientation,
        roots,
        penetration,
        coverage,
        views,
    })
}

//! [`TraceOptions`] and its documented defaults.

use serde::{Deserialize, Serialize};

/// Default number of roots seeded on the scalp (the paper's 50k strands).
pub const DEFAULT_STRANDS: usize = 50_000;
/// Default seed of the root sampler.
pub const DEFAULT_SEED: u64 = 0;
/// Default blend radius as a multiple of the volume samples' mean nearest-neighbour distance
/// (the paper: `r` = that distance).
pub const DEFAULT_RADIUS_FACTOR: f32 = 1.0;
/// Default RK2 step as a fraction of `r`.
pub const DEFAULT_STEP_FACTOR: f32 = 0.25;
/// Default longest strand.
///
/// # Units
/// Metres.
pub const DEFAULT_MAX_LENGTH: f32 = 1.0;
/// Default largest turn between consecutive steps before a strand stops.
///
/// # Units
/// Degrees (user-facing).
pub const DEFAULT_MAX_TURN_DEG: f32 = 60.0;
/// Default node spacing of the baked field as a fraction of `r`.
pub const DEFAULT_BAKE_SPACING_FACTOR: f32 = 0.5;
/// Default distance (as a multiple of `r`) within which a gap-filled strand's end counts as
/// having reached the scalp.
pub const DEFAULT_SCALP_TOLERANCE_FACTOR: f32 = 1.0;
/// Default arc length from the root (as a multiple of `r`) over which a forward strand is not
/// stopped for leaving Ω: the scalp is Ω's inner boundary, and a voxelised Ω is coarse there.
/// The bust test applies from the first step.
pub const DEFAULT_ROOT_GRACE_FACTOR: f32 = 1.0;
/// Default number of bisection steps that place a strand's last point on the boundary it
/// crossed (Ω or bust): the last point is within `step / 2^n` of that boundary.
pub const DEFAULT_BOUNDARY_REFINEMENT: u32 = 6;
/// Default largest angle (degrees) between a step and Ω's boundary at which a strand about to
/// leave Ω slides along the boundary instead of stopping (needs a domain that knows Ω's signed
/// distance, [`crate::Domain::hair_distance`]; `0` = the paper's rule, stop at the boundary).
///
/// Why: the volume field blends the scalp normal (outward) with the tangential surface field,
/// and the interpolation at the boundary mixes surface nodes with interior ones, so near Ω's
/// outer surface the field keeps a small outward component: strands that should run along the
/// surface (a bob's sides, gathered hair on a cap) leave it after a few centimetres. A strand
/// leaving at a shallow angle is following the surface; one leaving steeply (tips at the
/// bottom of the hair) is ending (docs/decisions/006-trace-boundary-sliding.md).
pub const DEFAULT_SLIDE_DEG: f32 = 30.0;
/// Default depth (as a multiple of `r`) of the outer band of Ω in which strands that run along
/// the boundary are held ([`TraceOptions::slide_depth_factor`]): half a sample spacing, where
/// the interpolated field is still a blend of interior samples rather than the surface nodes
/// alone.
pub const DEFAULT_SLIDE_DEPTH_FACTOR: f32 = 0.5;
/// Default largest turn (degrees) of a sliding strand's heading over one slide
/// ([`TraceOptions::slide_turn_deg`]): a strand sliding along Ω's boundary that turns back by
/// more than this is looping on a boundary the field leaves at a shallow angle (along a hairline
/// or round a ponytail), not following the hair.
pub const DEFAULT_SLIDE_TURN_DEG: f32 = 120.0;
/// Default longest slide ([`TraceOptions::max_slide_length`]): `0`, no cap.
///
/// # Units
/// Metres.
pub const DEFAULT_MAX_SLIDE_LENGTH: f32 = 0.0;
/// Default depth (as a multiple of `r`) inward of a sliding point at which the bust means the
/// hairline ([`TraceOptions::slide_hairline_factor`]): Ω thinner than about a sample spacing
/// there is its edge against the skin.
pub const DEFAULT_SLIDE_HAIRLINE_FACTOR: f32 = 1.0;
/// Arc length (as a multiple of `r`) a strand must go without a sliding step for its slide to
/// end (the next sliding step starts a new one, with a new reference heading).
pub const SLIDE_GAP_FACTOR: f32 = 2.0;
/// Default radius (as a multiple of `r`) around the path of a dropped gap strand within which
/// later gap seeds are dropped without tracing: their streamlines follow the dropped one (which
/// reached the scalp at neither end). `0` traces every seed.
pub const DEFAULT_GAP_REJECT_FACTOR: f32 = 0.5;
/// Default strand width: [`hair_groom::DEFAULT_WIDTH`] (80 µm).
///
/// # Units
/// Metres.
pub const DEFAULT_WIDTH: f32 = hair_groom::DEFAULT_WIDTH;
/// Default stride of [`GuideSelection::Every`]: every 100th output strand (1 %).
pub const DEFAULT_GUIDE_EVERY: usize = 100;
/// Default number of guides of [`GuideSelection::Farthest`] (1 % of the default 50k strands).
pub const DEFAULT_GUIDE_COUNT: usize = 500;

/// Which output strands are flagged as guides (for Unreal's groom guides / simulation).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum GuideSelection {
    /// `count` guides by farthest-point sampling of the roots (the first one drawn from the
    /// seed), so the guides spread evenly over the scalp: every root is within about the
    /// largest guide spacing of a guide. `O(count × strands)`.
    Farthest {
        /// Number of guides (all strands when there are fewer).
        count: usize,
    },
    /// Every `guide_every`-th output strand ([`TraceOptions::guide_every`]; roots are i.i.d.
    /// uniform by area, so this is a uniform random subset, with clusters and holes).
    Every,
}

impl Default for GuideSelection {
    fn default() -> Self {
        GuideSelection::Farthest {
            count: DEFAULT_GUIDE_COUNT,
        }
    }
}

/// How the orientation is evaluated along a strand (see [`crate::field`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Interpolation {
    /// The blend baked on a grid of spacing `bake_spacing_factor · r`, trilinear lookups (fast).
    #[default]
    Baked,
    /// The exact blend over the samples within `r` at every evaluation.
    Direct,
}

/// What the field is where no sample lies within `r` of the query point.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Fallback {
    /// The nearest sample's orientation (baked: the nearest non-empty baked node's value near
    /// the samples, the nearest sample's farther out).
    #[default]
    Nearest,
    /// No field: the strand stops with [`crate::StopReason::NoField`].
    Stop,
}

/// How the samples within `r` are blended into the orientation the strand follows (see
/// [`crate::field`]).
///
/// Spelt `"aligned"` / `"oriented"` in the config file (`[trace] blend = "oriented"`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum Blend {
    /// Each sample is sign-aligned to the strand's heading `h` before the blend,
    /// `o(x, h) = normalize(Σ wᵢ σᵢ oᵢ)`, `σᵢ = sign(oᵢ · h)`, and the strand keeps the sense it
    /// started with: tracing reads the field as unoriented. A departure from the paper: where
    /// Stage II's signs are inconsistent, antiparallel neighbours reinforce instead of
    /// cancelling, but a strand can run against the oriented field (the wrong way round a bun's
    /// coil, back up a tail; docs/decisions/005-trace-aligned-blend.md).
    #[default]
    Aligned,
    /// The paper's blend, `o(x) = normalize(Σ wᵢ oᵢ / Σ wᵢ)`: every sample keeps its own sign
    /// and the strand follows the field as it is, `+o` from a root and on the tip side of a
    /// gap-filled strand, `−o` on its scalp side. Where the field reverses under the strand
    /// (the followed direction against the heading) the strand stops with
    /// [`crate::StopReason::AgainstField`].
    Oriented,
    /// [`Blend::Aligned`] with the oriented field as the sense: each sample is sign-aligned
    /// to `r = normalize(h + λ ⊥)` instead of `h`, where `⊥` is the unit vector across `h`
    /// toward which the paper's oriented blend `σ m` leans at the query point (`σ` the half's
    /// sense, `+1` root → tip; `r = h` when `σ m` is within 0.05 of `h`), and `λ` =
    /// [`TraceOptions::sense_weight`]: the boundary between the samples aligned to `h` and
    /// those flipped turns by `atan λ` toward the oriented field. Samples about along the
    /// heading are aligned to it as under `Aligned` (antiparallel ones still reinforce);
    /// samples about across it — where the field turns across a strand, as it does for a
    /// strand entering a bun's coil from the tie, whose unoriented samples split between the
    /// two senses by their slight lean under `Aligned` — take the oriented field's side, and
    /// the strand winds the way Stage II oriented the coil. A strand whose heading is more
    /// than [`TraceOptions::against_deg`] from `σ m` stops. Costs a second baked field
    /// (the oriented blend) and its lookups. Not the default: it reverses fewer strands than
    /// `Aligned` but loses F1 on the bun (docs/decisions/005-trace-aligned-blend.md).
    Guided,
}

/// Default [`TraceOptions::sense_weight`].
pub const DEFAULT_SENSE_WEIGHT: f32 = 0.5;

/// Default [`TraceOptions::against_deg`] (off).
pub const DEFAULT_AGAINST_DEG: f32 = 180.0;

/// Options of [`crate::trace`]. Lengths that depend on the input's scale are given as multiples of
/// the derived blend radius `r` (reported in [`crate::TraceReport`]).
///
/// In a config file every key is optional (missing ones take their defaults); an unknown key
/// is an error naming it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
#[non_exhaustive]
pub struct TraceOptions {
    /// Number of roots sampled uniformly by area on the scalp ([`DEFAULT_STRANDS`]).
    pub strands: usize,
    /// Seed of the root sampler; strand `i` draws from its own generator seeded from
    /// `(seed, i)` ([`DEFAULT_SEED`]).
    pub seed: u64,
    /// `r = radius_factor × mean NN distance of the volume samples` ([`DEFAULT_RADIUS_FACTOR`]).
    pub radius_factor: f32,
    /// RK2 step `= step_factor × r` ([`DEFAULT_STEP_FACTOR`]).
    pub step_factor: f32,
    /// Longest strand, metres ([`DEFAULT_MAX_LENGTH`]).
    pub max_length: f32,
    /// A strand stops when one step turns by more than this, degrees ([`DEFAULT_MAX_TURN_DEG`]).
    #[serde(alias = "max_turn_degrees")]
    pub max_turn_deg: f32,
    /// Field evaluation ([`Interpolation::Baked`]).
    pub interpolation: Interpolation,
    /// How the samples are blended: sign-aligned to the heading, or with their own signs as the
    /// paper does ([`Blend::Aligned`]).
    pub blend: Blend,
    /// Under [`Blend::Guided`]: the weight `λ` of the oriented field's side in the sign
    /// reference `h + λ ⊥`, in `(0, 1]`: the sign boundary turns by `atan λ` (0.5: 27°)
    /// ([`DEFAULT_SENSE_WEIGHT`]).
    pub sense_weight: f32,
    /// Under [`Blend::Guided`]: a strand stops ([`crate::StopReason::AgainstField`]) where the
    /// oriented field `σ m` and its heading are more than this apart (degrees): it runs back
    /// up a tail or round a coil the wrong way. `180` = off ([`DEFAULT_AGAINST_DEG`]).
    #[serde(alias = "against_degrees")]
    pub against_deg: f32,
    /// Node spacing of the baked field `= bake_spacing_factor × r`
    /// ([`DEFAULT_BAKE_SPACING_FACTOR`]).
    pub bake_spacing_factor: f32,
    /// The field where no sample is within `r` ([`Fallback::Nearest`]).
    pub fallback: Fallback,
    /// Whether uncovered volume samples seed gap-filling strands (true).
    pub gap_fill: bool,
    /// A gap-filled strand's end within `scalp_tolerance_factor × r` of the scalp reached it
    /// ([`DEFAULT_SCALP_TOLERANCE_FACTOR`]).
    pub scalp_tolerance_factor: f32,
    /// No "left Ω" stop within `root_grace_factor × r` of arc length from a forward root
    /// ([`DEFAULT_ROOT_GRACE_FACTOR`]).
    pub root_grace_factor: f32,
    /// Bisection steps placing the last point on the crossed boundary
    /// ([`DEFAULT_BOUNDARY_REFINEMENT`]).
    pub boundary_refinement: u32,
    /// Gap seeds within `gap_reject_factor × r` of a dropped gap strand's path are dropped
    /// untraced; `0` disables ([`DEFAULT_GAP_REJECT_FACTOR`]).
    pub gap_reject_factor: f32,
    /// A step leaving Ω at less than this angle (degrees) to its boundary slides along the
    /// boundary instead of stopping the strand; `0` stops at the boundary as the paper does
    /// ([`DEFAULT_SLIDE_DEG`]; only with a domain that gives
    /// [`crate::Domain::hair_distance`]).
    #[serde(alias = "slide_degrees")]
    pub slide_deg: f32,
    /// With sliding on, a shallow outward step within `slide_depth_factor × r` of Ω's boundary
    /// is turned along the level set, so strands running along the surface stay that deep
    /// under it; `0` slides on the boundary itself ([`DEFAULT_SLIDE_DEPTH_FACTOR`]).
    pub slide_depth_factor: f32,
    /// A sliding strand stops ([`crate::StopReason::TurnedBack`]) when its heading has turned by
    /// more than this (degrees) since its slide began: a slide is a run of sliding steps with
    /// gaps shorter than [`SLIDE_GAP_FACTOR`] × r. `180` = off ([`DEFAULT_SLIDE_TURN_DEG`]).
    #[serde(alias = "slide_turn_degrees")]
    pub slide_turn_deg: f32,
    /// A slide longer than this (metres, arc length from its first sliding step) stops the
    /// strand ([`crate::StopReason::SlideLimit`]); `0` = no cap ([`DEFAULT_MAX_SLIDE_LENGTH`]).
    pub max_slide_length: f32,
    /// A sliding strand stops ([`crate::StopReason::Hairline`]) where the bust lies
    /// `slide_hairline_factor × r` inward of it (along −∇φ): Ω is thinner than that there, its edge against the skin (the hairline);
    /// `0` = off ([`DEFAULT_SLIDE_HAIRLINE_FACTOR`]).
    pub slide_hairline_factor: f32,
    /// Width of every strand, metres ([`DEFAULT_WIDTH`]).
    pub width: f32,
    /// The stride of [`GuideSelection::Every`] ([`DEFAULT_GUIDE_EVERY`]).
    pub guide_every: usize,
    /// How guides are chosen ([`GuideSelection::Farthest`] with [`DEFAULT_GUIDE_COUNT`]).
    pub guides: GuideSelection,
    /// Experimental, [`Interpolation::Direct`] and [`Blend::Aligned`] only (false): forward
    /// strands (traced root → tip) blend [`crate::SampleKind::Scalp`] samples with their own
    /// sign instead of aligning them to the heading, so a scalp normal never pulls a strand into
    /// the scalp ([`Blend::Oriented`] keeps every sample's sign anyway).
    pub oriented_scalp: bool,
}

impl Default for TraceOptions {
    fn default() -> Self {
        Self {
            strands: DEFAULT_STRANDS,
            seed: DEFAULT_SEED,
            radius_factor: DEFAULT_RADIUS_FACTOR,
            step_factor: DEFAULT_STEP_FACTOR,
            max_length: DEFAULT_MAX_LENGTH,
            max_turn_deg: DEFAULT_MAX_TURN_DEG,
            interpolation: Interpolation::Baked,
            blend: Blend::Aligned,
            sense_weight: DEFAULT_SENSE_WEIGHT,
            against_deg: DEFAULT_AGAINST_DEG,
            bake_spacing_factor: DEFAULT_BAKE_SPACING_FACTOR,
            fallback: Fallback::Nearest,
            gap_fill: true,
            scalp_tolerance_factor: DEFAULT_SCALP_TOLERANCE_FACTOR,
            root_grace_factor: DEFAULT_ROOT_GRACE_FACTOR,
            boundary_refinement: DEFAULT_BOUNDARY_REFINEMENT,
            gap_reject_factor: DEFAULT_GAP_REJECT_FACTOR,
            slide_deg: DEFAULT_SLIDE_DEG,
            slide_depth_factor: DEFAULT_SLIDE_DEPTH_FACTOR,
            slide_turn_deg: DEFAULT_SLIDE_TURN_DEG,
            max_slide_length: DEFAULT_MAX_SLIDE_LENGTH,
            slide_hairline_factor: DEFAULT_SLIDE_HAIRLINE_FACTOR,
            width: DEFAULT_WIDTH,
            guide_every: DEFAULT_GUIDE_EVERY,
            guides: GuideSelection::default(),
            oriented_scalp: false,
        }
    }
}

hair_mesh::setters! {
    TraceOptions {
        with_strands: strands: usize,
        with_seed: seed: u64,
        with_radius_factor: radius_factor: f32,
        with_step_factor: step_factor: f32,
        with_max_length: max_length: f32,
        with_max_turn_deg: max_turn_deg: f32,
        with_interpolation: interpolation: Interpolation,
        with_blend: blend: Blend,
        with_sense_weight: sense_weight: f32,
        with_against_deg: against_deg: f32,
        with_bake_spacing_factor: bake_spacing_factor: f32,
        with_fallback: fallback: Fallback,
        with_gap_fill: gap_fill: bool,
        with_scalp_tolerance_factor: scalp_tolerance_factor: f32,
        with_root_grace_factor: root_grace_factor: f32,
        with_boundary_refinement: boundary_refinement: u32,
        with_gap_reject_factor: gap_reject_factor: f32,
        with_slide_deg: slide_deg: f32,
        with_slide_depth_factor: slide_depth_factor: f32,
        with_slide_turn_deg: slide_turn_deg: f32,
        with_max_slide_length: max_slide_length: f32,
        with_slide_hairline_factor: slide_hairline_factor: f32,
        with_width: width: f32,
        with_guide_every: guide_every: usize,
        with_guides: guides: GuideSelection,
        with_oriented_scalp: oriented_scalp: bool,
    }
}

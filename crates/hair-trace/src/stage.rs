//! The tracing stage: forward tracing from the scalp, gap filling, and the [`Groom`] it yields.

use glam::{Vec2, Vec3};
use hair_groom::modifiers::farthest_point_sample;
use hair_groom::{Groom, GroomError, GroomParts, StrandOrigin};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::coverage::{Cells, PointMap, StrandGrid};
use crate::field::{BakedField, DirectField, FieldError, FieldSampler, OrientationField};
use crate::integrate::{Guide, Integrator, Sense, StopCounts, StopReason};
use crate::{Blend, Domain, GuideSelection, Interpolation, Scalp, ScalpPoint, TraceOptions};

/// Most roots one call may seed.
pub const MAX_STRANDS: usize = 50_000_000;
/// Most RK2 steps one strand may take (`max_length / step`).
pub const MAX_STEPS_PER_STRAND: f32 = 1.0e6;
/// Roots traced per parallel task (fixed, so outputs do not depend on the thread count).
const ROOT_CHUNK: usize = 256;
/// Gap seeds traced per round; seeds covered by strands accepted in earlier rounds are skipped
/// before tracing (fixed, so outputs do not depend on the thread count).
const GAP_BLOCK: usize = 512;

/// Why tracing failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TraceError {
    /// The orientation field is unusable (see [`FieldError`]).
    #[error(transparent)]
    Field(#[from] FieldError),
    /// An option is out of range.
    #[error("option `{option}` = {value} is invalid: {requirement}")]
    BadOption {
        /// Name of the [`TraceOptions`] field.
        option: &'static str,
        /// The value given.
        value: f64,
        /// What it must satisfy.
        requirement: &'static str,
    },
    /// `max_length / step` is too large.
    #[error(
        "max_length / step = {steps:.0} steps per strand exceeds {max:.0}; raise step_factor or lower max_length"
    )]
    TooManySteps {
        /// Steps a strand could take.
        steps: f32,
        /// The limit ([`MAX_STEPS_PER_STRAND`]).
        max: f32,
    },
    /// More strand points than 32-bit indices can address.
    #[error("the strands have {points} points, more than {max}; trace fewer or shorter strands")]
    TooManyPoints {
        /// Points traced.
        points: usize,
        /// The limit.
        max: usize,
    },
    /// Our bug: the traced strands did not make a valid groom. Please report it.
    #[error("internal error (please report): traced strands formed an invalid groom: {0}")]
    Internal(GroomError),
}

/// Counts and derived parameters of one tracing run (for `report.json`).
///
/// # Units
/// Lengths in metres; coverages are fractions in `[0, 1]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct TraceReport {
    /// Mean nearest-neighbour distance of the volume samples (metres).
    pub mean_nn_distance: f32,
    /// Blend radius `r = radius_factor × mean_nn_distance` (metres).
    pub r: f32,
    /// RK2 step (metres).
    pub step: f32,
    /// Node spacing of the baked field (metres), `None` for direct interpolation.
    pub bake_spacing: Option<f32>,
    /// Number of volume samples.
    pub volume_samples: usize,
    /// Roots seeded on the scalp.
    pub roots: usize,
    /// Forward strands kept (≥ 2 points).
    pub traced: usize,
    /// Forward strands dropped because they stopped before their first step.
    pub dropped_short: usize,
    /// Why the forward strands stopped (one count per root).
    pub forward_stops: StopCounts,
    /// Fraction of volume samples with a forward strand point within `r`.
    pub coverage_forward: f64,
    /// Volume samples uncovered after forward tracing (gap-filling candidates).
    pub gap_seeds: usize,
    /// Gap-filled strands kept (one end reached the scalp).
    pub gap_filled: usize,
    /// Gap seeds whose strand reached the scalp at neither end (or had < 2 points), including
    /// the `gap_rejected` ones.
    pub gap_dropped: usize,
    /// Gap seeds dropped without tracing: they lay within `gap_reject_factor × r` of the path of
    /// an earlier dropped gap strand (a subset of `gap_dropped`).
    pub gap_rejected: usize,
    /// Gap seeds skipped because an earlier gap-filled strand covered them.
    pub gap_skipped: usize,
    /// Under [`Blend::Oriented`]: gap seeds dropped because only the end of their `+o` (tip)
    /// half reached the scalp (the field flows into the scalp there; rooting the strand at that
    /// end would run it against the field). A subset of `gap_dropped`.
    #[serde(default)]
    pub gap_wrong_end: usize,
    /// Why the halves of the traced gap strands stopped (two counts per traced seed).
    pub gap_stops: StopCounts,
    /// Fraction of volume samples with any output strand point within `r`.
    pub coverage: f64,
    /// Strands in the groom (`traced + gap_filled`).
    pub strands: usize,
    /// Points in the groom.
    pub points: usize,
    /// Strands flagged as guides.
    pub guides: usize,
}

/// The result of [`trace`]: the groom and its report.
#[derive(Clone, Debug)]
pub struct Traced {
    /// Strands root → tip; forward strands first (in root order), then gap-filled strands (in
    /// seed-sample order). Widths, origins, guide flags and (when the scalp has UVs) root UVs set.
    pub groom: Groom,
    /// Counts and derived parameters.
    pub report: TraceReport,
    /// Per output strand (shape `[strands]`): why its tip end stopped (forward strands: the
    /// strand's stop; gap-filled strands: the stop of the half that became the tip side).
    pub tip_stops: Vec<StopReason>,
}

fn check_options(o: &TraceOptions) -> Result<(), TraceError> {
    let bad = |option, value: f64, requirement| {
        Err(TraceError::BadOption {
            option,
            value,
            requirement,
        })
    };
    let positive = |v: f32| v.is_finite() && v > 0.0;
    let non_negative = |v: f32| v.is_finite() && v >= 0.0;
    if o.strands > MAX_STRANDS {
        return bad("strands", o.strands as f64, "at most 50 000 000");
    }
    if !positive(o.radius_factor) {
        return bad("radius_factor", o.radius_factor.into(), "positive");
    }
    if !positive(o.step_factor) {
        return bad("step_factor", o.step_factor.into(), "positive");
    }
    if !positive(o.max_length) {
        return bad("max_length", o.max_length.into(), "positive (metres)");
    }
    if !(o.max_turn_deg > 0.0 && o.max_turn_deg <= 180.0) {
        return bad("max_turn_deg", o.max_turn_deg.into(), "in (0, 180] degrees");
    }
    if !(o.against_deg > 0.0 && o.against_deg <= 180.0) {
        return bad("against_deg", o.against_deg.into(), "in (0, 180] degrees");
    }
    if !(o.sense_weight > 0.0 && o.sense_weight <= 1.0) {
        return bad("sense_weight", o.sense_weight.into(), "in (0, 1]");
    }
    if !positive(o.bake_spacing_factor) {
        return bad(
            "bake_spacing_factor",
            o.bake_spacing_factor.into(),
            "positive",
        );
    }
    if !non_negative(o.scalp_tolerance_factor) {
        return bad(
            "scalp_tolerance_factor",
            o.scalp_tolerance_factor.into(),
            "non-negative",
        );
    }
    if !non_negative(o.root_grace_factor) {
        return bad(
            "root_grace_factor",
            o.root_grace_factor.into(),
            "non-negative",
        );
    }
    if o.boundary_refinement > 30 {
        return bad(
            "boundary_refinement",
            o.boundary_refinement.into(),
            "at most 30",
        );
    }
    if !non_negative(o.gap_reject_factor) {
        return bad(
            "gap_reject_factor",
            o.gap_reject_factor.into(),
            "non-negative (0 disables)",
        );
    }
    if !(o.slide_deg >= 0.0 && o.slide_deg < 90.0) {
        return bad(
            "slide_deg",
            o.slide_deg.into(),
            "in [0, 90) degrees (0 disables sliding)",
        );
    }
    if !non_negative(o.slide_depth_factor) {
        return bad(
            "slide_depth_factor",
            o.slide_depth_factor.into(),
            "non-negative (0 slides on the boundary itself)",
        );
    }
    if !(o.slide_turn_deg > 0.0 && o.slide_turn_deg <= 180.0) {
        return bad(
            "slide_turn_deg",
            o.slide_turn_deg.into(),
            "in (0, 180] degrees (180 disables)",
        );
    }
    if !non_negative(o.max_slide_length) {
        return bad(
            "max_slide_length",
            o.max_slide_length.into(),
            "non-negative metres (0 = no cap)",
        );
    }
    if !non_negative(o.slide_hairline_factor) {
        return bad(
            "slide_hairline_factor",
            o.slide_hairline_factor.into(),
            "non-negative (0 disables)",
        );
    }
    if !non_negative(o.width) {
        return bad("width", o.width.into(), "non-negative (metres)");
    }
    if o.guide_every == 0 {
        return bad("guide_every", 0.0, "at least 1");
    }
    Ok(())
}

/// The per-strand generator: strand `i` of seed `seed`, independent of scheduling.
fn strand_rng(seed: u64, i: u64) -> Pcg64Mcg {
    Pcg64Mcg::seed_from_u64(seed ^ i.wrapping_mul(0x9E37_79B9_7F4A_7C15).rotate_left(17))
}

/// Traces strands through `field` inside `domain` from roots on `scalp` (paper §"Strand
/// Tracing", docs/design.md §3).
///
/// 1. `r = radius_factor × mean NN distance of the volume samples`; `step = step_factor × r`.
/// 2. **Forward**: `strands` roots uniform by area on the scalp (strand `i` seeded from
///    `(seed, i)`); the initial heading is the field at the root, sign-aligned to the scalp's
///    outward normal under [`Blend::Aligned`], as it is under [`Blend::Oriented`] (`+o`); RK2
///    until a stop rule fires ([`crate::integrate`]). A root lies exactly on a scalp triangle (no
///    offset) and is never tested against the domain; a strand that stops before its first step
///    is dropped (`dropped_short`).
/// 3. **Gap filling** (if enabled): each volume sample, in index order, with no strand point
///    within `r` seeds a strand traced both ways (`+o` and `−o`, no root grace). Under
///    [`Blend::Aligned`] it is kept when an end lies within `scalp_tolerance_factor × r` of the
///    scalp (both: the nearer, ties to the `+o` end); under [`Blend::Oriented`] only when the
///    end of the `−o` half does (the root is upstream; a strand whose `+o` end alone reaches
///    the scalp is dropped, `gap_wrong_end`). That end is snapped to its closest scalp point,
///    which becomes the root, and the strand is cut at `max_length` of arc length from it.
///    Otherwise the seed is dropped. A seed already covered by an earlier kept gap strand is
///    skipped, and one within `gap_reject_factor × r` of the path (seed and both halves) of an
///    earlier dropped gap strand is dropped without tracing (`gap_rejected`: its streamline
///    follows the dropped one), exactly as a sequential loop would (seeds are traced in
///    fixed-size parallel rounds and accepted in order, so the output does not depend on the
///    round size).
/// 4. Coverage = fraction of volume samples with an output strand point within `r`.
/// 5. Guides: [`GuideSelection::Farthest`] (default) flags `count` strands by farthest-point
///    sampling of the roots (first one from `seed`), [`GuideSelection::Every`] every
///    `guide_every`-th strand.
///
/// Parallel (rayon) and deterministic: the same inputs and options give identical grooms on any
/// number of threads.
pub fn trace<D: Domain + ?Sized>(
    field: &OrientationField,
    domain: &D,
    scalp: &Scalp,
    options: &TraceOptions,
) -> Result<Traced, TraceError> {
    check_options(options)?;
    let mean_nn = field.mean_nearest_neighbour_distance()?;
    let r = options.radius_factor * mean_nn;
    let step = options.step_factor * r;
    let steps = options.max_length / step;
    if steps.is_nan() || steps > MAX_STEPS_PER_STRAND {
        return Err(TraceError::TooManySteps {
            steps,
            max: MAX_STEPS_PER_STRAND,
        });
    }
    // Under `Guided` the followed field is the aligned blend and the oriented one is the guide.
    let (followed, guide) = match options.blend {
        Blend::Guided => (Blend::Aligned, Some(Blend::Oriented)),
        b => (b, None),
    };
    match options.interpolation {
        Interpolation::Baked => {
            let bake = |blend| {
                BakedField::new(
                    field,
                    r,
                    options.bake_spacing_factor * r,
                    options.fallback,
                    blend,
                )
            };
            // `Guided` bakes its followed nodes aligned to the oriented blend.
            let (baked, guide) = rayon::join(|| bake(options.blend), || guide.map(bake));
            let spacing = baked.spacing();
            let guide = guide.as_ref().map(|g| g as &dyn FieldSampler);
            let mut out = trace_with(
                &baked, guide, field, domain, scalp, options, mean_nn, r, step,
            )?;
            out.report.bake_spacing = Some(spacing);
            Ok(out)
        }
        Interpolation::Direct => {
            let direct =
                |blend| DirectField::new(field, r, options.fallback, blend, options.oriented_scalp);
            let sampler = direct(followed);
            let guide = guide.map(direct);
            let guide = guide.as_ref().map(|g| g as &dyn FieldSampler);
            trace_with(
                &sampler, guide, field, domain, scalp, options, mean_nn, r, step,
            )
        }
    }
}

/// A traced strand before assembly into the groom.
struct Batch {
    points: Vec<Vec3>,
    /// Per kept strand: root index, first point in `points`, point count, stop reason.
    strands: Vec<(u32, u32, u32, StopReason)>,
    stops: StopCounts,
    dropped_short: usize,
}

#[allow(clippy::too_many_arguments)]
fn trace_with<F: FieldSampler, D: Domain + ?Sized>(
    sampler: &F,
    guide: Option<&dyn FieldSampler>,
    field: &OrientationField,
    domain: &D,
    scalp: &Scalp,
    options: &TraceOptions,
    mean_nn: f32,
    r: f32,
    step: f32,
) -> Result<Traced, TraceError> {
    let integrator = Integrator {
        field: sampler,
        guide: guide.map(|g| Guide {
            field: g,
            weight: options.sense_weight,
            cos_against: if options.against_deg >= 180.0 {
                f32::NEG_INFINITY
            } else {
                options.against_deg.to_radians().cos()
            },
        }),
        domain,
        blend: options.blend,
        step,
        max_length: options.max_length,
        cos_max_turn: options.max_turn_deg.to_radians().cos(),
        refine: options.boundary_refinement,
        sin_slide: options.slide_deg.to_radians().sin(),
        slide_depth: options.slide_depth_factor * r,
        cos_slide_turn: if options.slide_turn_deg >= 180.0 {
            f32::NEG_INFINITY
        } else {
            options.slide_turn_deg.to_radians().cos()
        },
        max_slide_length: if options.max_slide_length > 0.0 {
            options.max_slide_length
        } else {
            f32::INFINITY
        },
        hairline_probe: options.slide_hairline_factor * r,
        slide_gap: crate::options::SLIDE_GAP_FACTOR * r,
    };
    let grace = options.root_grace_factor * r;

    // Forward tracing, in fixed chunks of roots.
    let n = options.strands;
    // Roots by index (strand i from its own generator), traced in Morton order of the roots so
    // that neighbouring strands share cache lines of the field and domain grids; results are
    // gathered back into index order.
    let roots: Vec<ScalpPoint> = (0..n)
        .into_par_iter()
        .map(|i| {
            let mut rng = strand_rng(options.seed, i as u64);
            let u0: f64 = rng.random();
            let u1: f32 = rng.random();
            let u2: f32 = rng.random();
            scalp.sample(u0, u1, u2)
        })
        .collect();
    let order = morton_order(roots.iter().map(|r| r.position));
    let batches: Vec<Batch> = order
        .par_chunks(ROOT_CHUNK)
        .map(|chunk| {
            let mut batch = Batch {
                points: Vec::new(),
                strands: Vec::with_capacity(chunk.len()),
                stops: StopCounts::default(),
                dropped_short: 0,
            };
            for &i in chunk {
                let root = &roots[i as usize];
                let mark = batch.points.len();
                batch.points.push(root.position);
                let reason = match sampler.orientation(root.position, root.normal) {
                    Some(h) => {
                        integrator
                            .run(
                                root.position,
                                h,
                                grace,
                                true,
                                Sense::Downstream,
                                &mut batch.points,
                            )
                            .0
                    }
                    None => StopReason::NoField,
                };
                batch.stops.add(reason);
                let count = batch.points.len() - mark;
                if count >= 2 {
                    batch.strands.push((i, mark as u32, count as u32, reason));
                } else {
                    batch.points.truncate(mark);
                    batch.dropped_short += 1;
                }
            }
            batch
        })
        .collect();

    // Where each kept strand's points are: (batch, start, count), by root index.
    let mut located: Vec<Option<(u32, u32, u32, StopReason)>> = vec![None; n];
    let mut forward_stops = StopCounts::default();
    let mut dropped_short = 0;
    let mut total_points = 0usize;
    for (b, batch) in batches.iter().enumerate() {
        for &(i, start, count, reason) in &batch.strands {
            located[i as usize] = Some((b as u32, start, count, reason));
        }
        forward_stops.merge(&batch.stops);
        dropped_short += batch.dropped_short;
        total_points += batch.points.len();
    }
    let mut points = Vec::with_capacity(total_points);
    let mut offsets = Vec::with_capacity(n + 1);
    offsets.push(0usize);
    let mut uvs: Vec<Option<Vec2>> = Vec::with_capacity(n);
    let mut tip_stops: Vec<StopReason> = Vec::with_capacity(n);
    for (i, loc) in located.iter().enumerate() {
        if let Some((b, start, count, reason)) = *loc {
            tip_stops.push(reason);
            let (start, count) = (start as usize, count as usize);
            points.extend_from_slice(&batches[b as usize].points[start..start + count]);
            offsets.push(points.len());
            uvs.push(roots[i].uv);
        }
    }
    drop(batches);
    let traced = uvs.len();
    if points.len() >= u32::MAX as usize {
        return Err(TraceError::TooManyPoints {
            points: points.len(),
            max: u32::MAX as usize - 1,
        });
    }

    // Coverage after forward tracing.
    let volume = field.volume_indices();
    let positions = field.positions();
    let volume_positions: Vec<Vec3> = volume.iter().map(|&i| positions[i]).collect();
    let cells = Cells::new(&volume_positions, r);
    let covered_forward: Vec<bool> = {
        let grid = StrandGrid::new(&volume_positions, r, &points, &offsets);
        volume_positions
            .par_iter()
            .map(|&p| grid.any_within(p))
            .collect()
    };
    let n_covered_forward = covered_forward.iter().filter(|&&c| c).count();
    let seeds: Vec<usize> = (0..volume.len()).filter(|&k| !covered_forward[k]).collect();

    // Gap filling.
    let mut gap = GapTally::default();
    let mut gap_map = PointMap::new(cells);
    let mut origins = vec![StrandOrigin::RootTraced; traced];
    if options.gap_fill {
        let tolerance = options.scalp_tolerance_factor * r;
        let reject_radius = options.gap_reject_factor * r;
        let mut doomed = (reject_radius > 0.0)
            .then(|| PointMap::new(Cells::new(&volume_positions, reject_radius)));
        // Skipped (covered) or rejected (next to a dropped path) before tracing, in order.
        let settle =
            |p: Vec3, gap: &mut GapTally, gap_map: &PointMap, doomed: &Option<PointMap>| {
                if gap_map.any_within(p) {
                    gap.skipped += 1;
                    true
                } else if doomed.as_ref().is_some_and(|d| d.any_within(p)) {
                    gap.dropped += 1;
                    gap.rejected += 1;
                    true
                } else {
                    false
                }
            };
        for block in seeds.chunks(GAP_BLOCK) {
            let todo: Vec<usize> = block
                .iter()
                .copied()
                .filter(|&k| !settle(volume_positions[k], &mut gap, &gap_map, &doomed))
                .collect();
            // Traced in Morton order of the seeds (cache locality), accepted in index order.
            let trace_order = morton_order(todo.iter().map(|&k| volume_positions[k]));
            let traced_in_order: Vec<GapCandidate> = trace_order
                .par_iter()
                .map(|&t| {
                    let s = volume[todo[t as usize]];
                    gap_candidate(
                        &integrator,
                        scalp,
                        positions[s],
                        field.orientations()[s],
                        tolerance,
                        options.max_length,
                    )
                })
                .collect();
            let mut slots: Vec<Option<GapCandidate>> = (0..todo.len()).map(|_| None).collect();
            for (&t, cand) in trace_order.iter().zip(traced_in_order) {
                slots[t as usize] = Some(cand);
            }
            let candidates = slots
                .into_iter()
                .map(|c| c.expect("every seed of the round was traced"));
            for (&k, cand) in todo.iter().zip(candidates) {
                // Within one round an earlier acceptance may cover a later seed (or an earlier
                // drop doom it), exactly as in a sequential loop.
                if settle(volume_positions[k], &mut gap, &gap_map, &doomed) {
                    continue;
                }
                gap.stops.merge(&cand.stops);
                match cand.strand {
                    Some((strand, uv, tip_stop)) => {
                        tip_stops.push(tip_stop);
                        gap_map.extend(&strand);
                        points.extend_from_slice(&strand);
                        offsets.push(points.len());
                        uvs.push(uv);
                        origins.push(StrandOrigin::GapFilled);
                        gap.filled += 1;
                    }
                    None => {
                        gap.dropped += 1;
                        gap.wrong_end += usize::from(cand.wrong_end);
                        if let Some(d) = doomed.as_mut() {
                            d.extend(&cand.path);
                        }
                    }
                }
            }
        }
    }
    if points.len() >= u32::MAX as usize {
        return Err(TraceError::TooManyPoints {
            points: points.len(),
            max: u32::MAX as usize - 1,
        });
    }
    let n_covered = n_covered_forward
        + seeds
            .iter()
            .filter(|&&k| gap_map.any_within(volume_positions[k]))
            .count();
    let frac = |c: usize| {
        if volume.is_empty() {
            0.0
        } else {
            c as f64 / volume.len() as f64
        }
    };

    let strands = uvs.len();
    let n_points = points.len();
    let guide: Vec<bool> = match options.guides {
        GuideSelection::Every => (0..strands).map(|i| i % options.guide_every == 0).collect(),
        GuideSelection::Farthest { count } => {
            let roots: Vec<Vec3> = offsets[..strands].iter().map(|&o| points[o]).collect();
            let mut flags = vec![false; strands];
            for i in farthest_point_sample(&roots, count, options.seed) {
                flags[i] = true;
            }
            flags
        }
    };
    let guides = guide.iter().filter(|&&g| g).count();
    let mut parts = GroomParts::from_points(points, offsets);
    parts.width = vec![options.width; strands];
    parts.guide = guide;
    parts.origin = origins;
    parts.root_uv = if scalp.has_uvs() {
        Some(uvs.into_iter().map(|uv| uv.unwrap_or(Vec2::ZERO)).collect())
    } else {
        None
    };
    let groom = Groom::new(parts).map_err(TraceError::Internal)?;

    let report = TraceReport {
        mean_nn_distance: mean_nn,
        r,
        step,
        bake_spacing: None,
        volume_samples: volume.len(),
        roots: n,
        traced,
        dropped_short,
        forward_stops,
        coverage_forward: frac(n_covered_forward),
        gap_seeds: seeds.len(),
        gap_filled: gap.filled,
        gap_dropped: gap.dropped,
        gap_rejected: gap.rejected,
        gap_skipped: gap.skipped,
        gap_wrong_end: gap.wrong_end,
        gap_stops: gap.stops,
        coverage: frac(n_covered),
        strands,
        points: n_points,
        guides,
    };
    Ok(Traced {
        groom,
        report,
        tip_stops,
    })
}

#[derive(Default)]
struct GapTally {
    filled: usize,
    dropped: usize,
    rejected: usize,
    skipped: usize,
    wrong_end: usize,
    stops: StopCounts,
}

struct GapCandidate {
    /// The strand root → tip with its root UV and the stop of its tip half, when an end
    /// reached the scalp.
    strand: Option<(Vec<Vec3>, Option<Vec2>, StopReason)>,
    /// The seed and both traced halves, when the strand was dropped (they doom later seeds).
    path: Vec<Vec3>,
    stops: StopCounts,
    /// Dropped under [`Blend::Oriented`] because only the `+o` end reached the scalp.
    wrong_end: bool,
}

/// Traces both ways from a seed sample and assembles the strand (see [`trace`], step 3).
fn gap_candidate<F: FieldSampler + ?Sized, D: Domain + ?Sized>(
    integrator: &Integrator<'_, F, D>,
    scalp: &Scalp,
    seed: Vec3,
    seed_orientation: Vec3,
    tolerance: f32,
    max_length: f32,
) -> GapCandidate {
    let mut stops = StopCounts::default();
    let o = integrator
        .field
        .orientation(seed, seed_orientation)
        .unwrap_or(seed_orientation);
    let mut forward = Vec::new();
    let mut backward = Vec::new();
    let (reason_f, _) = integrator.run(seed, o, 0.0, false, Sense::Downstream, &mut forward);
    let (reason_b, _) = integrator.run(seed, -o, 0.0, false, Sense::Upstream, &mut backward);
    stops.add(reason_f);
    stops.add(reason_b);
    let end_f = forward.last().copied().unwrap_or(seed);
    let end_b = backward.last().copied().unwrap_or(seed);
    let (root_f, dist_f) = scalp.closest_point(end_f);
    let (root_b, dist_b) = scalp.closest_point(end_b);
    let (at_f, at_b) = (dist_f <= tolerance, dist_b <= tolerance);
    // Which end becomes the root: `Some(true)` the −o half's, `Some(false)` the +o half's.
    let root_upstream = match integrator.blend {
        Blend::Aligned | Blend::Guided => match (at_f, at_b) {
            (true, true) => Some(dist_b < dist_f),
            (true, false) => Some(false),
            (false, true) => Some(true),
            (false, false) => None,
        },
        // The root is upstream: the +o end alone reaching the scalp makes no strand.
        Blend::Oriented => at_b.then_some(true),
    };
    let wrong_end = integrator.blend == Blend::Oriented && at_f && !at_b;
    let (root, root_half, tip_half, tip_stop) = match root_upstream {
        Some(true) => (root_b, &backward, &forward, reason_f),
        Some(false) => (root_f, &forward, &backward, reason_b),
        None => {
            let mut path = forward;
            path.push(seed);
            path.extend_from_slice(&backward);
            return GapCandidate {
                strand: None,
                path,
                stops,
                wrong_end,
            };
        }
    };
    // Points closer than 10⁻³ step to the previous one (the snapped root and the end it came
    // from, when that end was on the scalp already) are merged.
    let min_sep2 = (1e-3 * integrator.step).powi(2);
    let mut strand = Vec::with_capacity(root_half.len() + tip_half.len() + 2);
    strand.push(root.position);
    for &p in root_half
        .iter()
        .rev()
        .chain(std::iter::once(&seed))
        .chain(tip_half)
    {
        if p.distance_squared(*strand.last().expect("strand starts with the root")) > min_sep2 {
            strand.push(p);
        }
    }
    truncate_to_length(&mut strand, max_length);
    if strand.len() < 2 {
        return GapCandidate {
            strand: None,
            path: strand,
            stops,
            wrong_end: false,
        };
    }
    GapCandidate {
        strand: Some((strand, root.uv, tip_stop)),
        path: Vec::new(),
        stops,
        wrong_end: false,
    }
}

/// Indices `0..n` of `points` sorted by their Morton (Z-order) code in the points' bounding box
/// (10 bits per axis), ties by index: deterministic.
fn morton_order(points: impl ExactSizeIterator<Item = Vec3> + Clone) -> Vec<u32> {
    let (lo, hi) = points.clone().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(p), hi.max(p)),
    );
    let scale = 1023.0 / (hi - lo).max(Vec3::splat(f32::MIN_POSITIVE));
    let spread = |v: u32| {
        // Inserts two zero bits between each of the 10 low bits.
        let mut x = v & 0x3ff;
        x = (x | (x << 16)) & 0x0300_00ff;
        x = (x | (x << 8)) & 0x0300_f00f;
        x = (x | (x << 4)) & 0x030c_30c3;
        (x | (x << 2)) & 0x0924_9249
    };
    let mut keyed: Vec<(u32, u32)> = points
        .enumerate()
        .map(|(i, p)| {
            let q = ((p - lo) * scale).clamp(Vec3::ZERO, Vec3::splat(1023.0));
            let key = spread(q.x as u32) | (spread(q.y as u32) << 1) | (spread(q.z as u32) << 2);
            (key, i as u32)
        })
        .collect();
    keyed.sort_unstable();
    keyed.into_iter().map(|(_, i)| i).collect()
}

/// Cuts a polyline at arc length `max_length` from its first point (the last point is moved
/// onto the cut).
fn truncate_to_length(points: &mut Vec<Vec3>, max_length: f32) {
    let mut len = 0.0f32;
    for i in 1..points.len() {
        let seg = points[i].distance(points[i - 1]);
        if len + seg > max_length {
            let t = ((max_length - len) / seg).clamp(0.0, 1.0);
            points[i] = points[i - 1].lerp(points[i], t);
            points.truncate(i + 1);
            if t <= 1e-6 {
                points.truncate(i);
            }
            return;
        }
        len += seg;
    }
}

/// The field sampler [`trace`] would build, for evaluating the interpolated field elsewhere (the
/// facade's diagnostics, tests): returns it with the blend radius `r` (metres).
pub fn field_sampler(
    field: &OrientationField,
    options: &TraceOptions,
) -> Result<(Box<dyn FieldSampler>, f32), TraceError> {
    check_options(options)?;
    let r = options.radius_factor * field.mean_nearest_neighbour_distance()?;
    // `Guided` follows the aligned blend (its sign reference is the tracer's business).
    let blend = match options.blend {
        Blend::Guided => Blend::Aligned,
        b => b,
    };
    let sampler: Box<dyn FieldSampler> = match options.interpolation {
        Interpolation::Baked => Box::new(BakedField::new(
            field,
            r,
            options.bake_spacing_factor * r,
            options.fallback,
            blend,
        )),
        Interpolation::Direct => Box::new(DirectField::new(
            field,
            r,
            options.fallback,
            blend,
            options.oriented_scalp,
        )),
    };
    Ok((sampler, r))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn truncation_lands_on_the_cut() {
        let mut p = vec![Vec3::ZERO, Vec3::X, Vec3::X * 2.0, Vec3::X * 3.0];
        truncate_to_length(&mut p, 1.5);
        assert_eq!(p, vec![Vec3::ZERO, Vec3::X, Vec3::X * 1.5]);
        let mut q = vec![Vec3::ZERO, Vec3::X, Vec3::X * 2.0];
        truncate_to_length(&mut q, 5.0);
        assert_eq!(q.len(), 3);
        let mut e = vec![Vec3::ZERO, Vec3::X, Vec3::X * 2.0];
        truncate_to_length(&mut e, 1.0);
        assert_eq!(e, vec![Vec3::ZERO, Vec3::X]);
    }

    #[test]
    fn strand_rngs_differ_per_index() {
        let a: u64 = strand_rng(7, 0).random();
        let b: u64 = strand_rng(7, 1).random();
        let c: u64 = strand_rng(8, 0).random();
        assert_ne!(a, b);
        assert_ne!(a, c);
        assert_eq!(a, strand_rng(7, 0).random::<u64>());
    }
}

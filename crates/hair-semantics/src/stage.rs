//! The semantic stage: [`partition`] turns views + overlays (or hints) into a
//! [`SurfacePartition`] of the hair mesh.
//!
//! Sources, in order of precedence:
//! - partings: an explicit [`PartingHint`] (including `None` = "no parting") wins over the
//!   overlays; without a hint, the red overlays of the views; without either, no parting;
//! - constrained regions: the blue overlays' multi-view vote when at least one view has a usable
//!   constrained overlay; otherwise, with [`ConstrainedFallback::Detect`], the geometric
//!   detector ([`crate::fallback::detect_constrained`]); otherwise none.
//!
//! Each source used is reported in the diagnostics.

use std::collections::VecDeque;

use glam::Vec3;
use hair_mesh::topology::{extract_faces, vertex_neighbors};
use hair_mesh::{MeshQuery, TriMesh};
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::barrier::{BarrierSet, strip_triangles};
use crate::error::{Diagnostic, DiagnosticCode, SemanticsError};
use crate::fallback::{Detection, PartingHint, detect_constrained, fit_sphere, hint_partings};
use crate::options::SemanticsOptions;
use crate::parting::{Parting, PartingSource, fit_polylines, merge_partings};
use crate::project::{Projection, ViewInput, project_views_with_scalp};
use crate::region::Region;
use crate::regions::{constrained_groups, label_regions_within};

/// Head radius assumed by the detector when neither a scalp nor a head mesh gives one.
///
/// # Units
/// Metres.
pub const DEFAULT_HEAD_RADIUS: f32 = 0.1;

/// What to do for constrained regions when no view has a usable constrained overlay.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ConstrainedFallback {
    /// No constrained regions.
    #[default]
    Off,
    /// Run the geometric ponytail/bun detector.
    Detect,
}

/// Everything [`partition`] reads besides the mesh and its scalp flags.
#[derive(Clone, Debug, Default)]
pub struct SemanticsInput<'a> {
    /// Views with their overlays (any subset; a view without overlays gives no evidence).
    pub views: Vec<ViewInput<'a>>,
    /// A user parting hint; overrides the red overlays when set.
    pub parting_hint: Option<PartingHint>,
    /// The scalp as its own mesh (e.g. the bust's scalp patch); default: the hair mesh's faces
    /// whose three corners are scalp-flagged.
    pub scalp_mesh: Option<&'a TriMesh>,
    /// The head/bust mesh for the detector's distances; default: the scalp mesh.
    pub head: Option<&'a TriMesh>,
    /// Constrained-region fallback without overlays.
    pub constrained_fallback: ConstrainedFallback,
    /// Run the detector on this mesh instead of the hair mesh (e.g. the hair cards a thick
    /// envelope Ω was built from: a card ponytail's neck is narrow, the envelope's is not);
    /// each hair-mesh vertex within [`DETECTOR_TRANSFER_DISTANCE`] of a detected vertex joins
    /// that detection's group.
    pub detector_mesh: Option<&'a TriMesh>,
}

/// How far a hair-mesh vertex may lie from a vertex detected on
/// [`SemanticsInput::detector_mesh`] to join its group.
///
/// # Units
/// Metres.
pub const DETECTOR_TRANSFER_DISTANCE: f32 = 0.015;

/// The stage output: per-vertex regions, parting flags, parting curves, interfaces, barriers.
#[derive(Clone, Debug)]
pub struct SurfacePartition {
    /// Region of each hair-mesh vertex. Shape `[vertices]`.
    pub regions: Vec<Region>,
    /// True for vertices within [`SemanticsOptions::parting_band`] of a barrier (Stage I
    /// anchors them). Shape `[vertices]`.
    pub parting_vertices: Vec<bool>,
    /// Parting curves (scalp + outer), merged.
    pub partings: Vec<Parting>,
    /// `(group, constrained vertices on the gathering interface)`, one entry per group, in group
    /// order.
    pub interfaces: Vec<(u32, Vec<u32>)>,
    /// Barrier strips of the partings, for [`BarrierSet::crosses`].
    pub barriers: BarrierSet,
    /// Number of constrained groups (`group` ids are `0..group_count`).
    pub group_count: u32,
    /// Geometric detections (empty unless the detector ran).
    pub detections: Vec<Detection>,
    /// The merge distance used.
    ///
    /// # Units
    /// Metres.
    pub merge_distance: f32,
    /// What was dropped, cleaned, merged and which sources were used.
    pub diagnostics: Vec<Diagnostic>,
}

/// Gives `group` to every non-scalp vertex of `mesh` within [`DETECTOR_TRANSFER_DISTANCE`] of
/// one of `detected` (vertex ids of `source`).
fn transfer_detection(
    source: &TriMesh,
    detected: &[u32],
    mesh: &TriMesh,
    scalp_flags: &[bool],
    group: u32,
    groups: &mut [u32],
) {
    let arr: Vec<[f32; 3]> = detected
        .iter()
        .map(|&v| source.positions()[v as usize].to_array())
        .collect();
    let Ok(tree) = ImmutableKdTree::<f32, 3>::new_from_slice(&arr) else {
        return;
    };
    let r2 = DETECTOR_TRANSFER_DISTANCE * DETECTOR_TRANSFER_DISTANCE;
    let hit: Vec<bool> = mesh
        .positions()
        .par_iter()
        .map(|p| {
            let n = tree
                .query(&p.to_array())
                .nearest_one::<SquaredEuclidean<f32>>()
                .execute();
            n.distance <= r2
        })
        .collect();
    for (v, h) in hit.into_iter().enumerate() {
        if h && !scalp_flags[v] && groups[v] == u32::MAX {
            groups[v] = group;
        }
    }
}

/// Median edge length of `mesh` (0 for an empty mesh).
///
/// # Units
/// Metres.
pub fn median_edge_length(mesh: &TriMesh) -> f32 {
    let p = mesh.positions();
    let mut e: Vec<f32> = mesh
        .triangles()
        .iter()
        .flat_map(|t| {
            [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])]
                .map(|(a, b)| p[a as usize].distance(p[b as usize]))
        })
        .collect();
    if e.is_empty() {
        return 0.0;
    }
    let mid = e.len() / 2;
    *e.select_nth_unstable_by(mid, f32::total_cmp).1
}

/// The hair mesh's scalp faces (all three corners flagged) as a mesh, if any.
pub fn scalp_submesh(mesh: &TriMesh, scalp: &[bool]) -> Option<TriMesh> {
    let faces: Vec<usize> = mesh
        .triangles()
        .iter()
        .enumerate()
        .filter(|(_, t)| t.iter().all(|&v| scalp[v as usize]))
        .map(|(f, _)| f)
        .collect();
    extract_faces(mesh, &faces).ok().map(|(m, _)| m)
}

/// Barrier triangles of one parting: the strip between `outer` prolonged outward by
/// `extension` (along `outer − scalp`) and `scalp`.
///
/// # Units
/// `extension` in metres.
pub fn parting_barrier(parting: &Parting, extension: f32) -> Vec<[Vec3; 3]> {
    let top: Vec<Vec3> = parting
        .outer
        .iter()
        .zip(&parting.scalp)
        .map(|(&o, &s)| o + (o - s).normalize_or_zero() * extension)
        .collect();
    strip_triangles(&top, &parting.scalp)
}

/// Runs the semantic partition (see the module docs).
///
/// `scalp_flags[v]` marks the hair-mesh vertices lying on the scalp (shape `[vertices]`).
///
/// # Errors
/// Bad options, wrong per-vertex lengths, overlay/G-buffer size mismatches naming the view.
/// Implausible overlays are not errors: they are dropped with a diagnostic.
pub fn partition(
    mesh: &TriMesh,
    scalp_flags: &[bool],
    input: &SemanticsInput<'_>,
    opts: &SemanticsOptions,
) -> Result<SurfacePartition, SemanticsError> {
    opts.validate()?;
    let nv = mesh.vertex_count();
    if scalp_flags.len() != nv {
        return Err(SemanticsError::VertexCount {
            what: "scalp_flags",
            expected: nv,
            got: scalp_flags.len(),
        });
    }
    let mut diagnostics = Vec::new();
    let nbr = vertex_neighbors(mesh);
    let positions = mesh.positions();

    let own_scalp;
    let scalp_mesh = match input.scalp_mesh {
        Some(m) => Some(m),
        None => {
            own_scalp = scalp_submesh(mesh, scalp_flags);
            own_scalp.as_ref()
        }
    };
    let scalp_query = scalp_mesh.map(MeshQuery::new);
    let median_edge = scalp_mesh.map(median_edge_length).unwrap_or(0.0);
    let merge_distance = opts
        .merge_distance
        .unwrap_or(opts.merge_distance_edge_factor * median_edge);

    let projection =
        project_views_with_scalp(mesh, scalp_mesh, &input.views, opts, &mut diagnostics)?;

    // Partings.
    let mut partings: Vec<Parting> = Vec::new();
    match (&input.parting_hint, &scalp_query) {
        (Some(hint), Some(sq)) => {
            diagnostics.push(Diagnostic::global(
                DiagnosticCode::Source,
                format!("partings from the user hint {hint:?}"),
            ));
            partings = hint_partings(hint, mesh, scalp_flags, sq, opts, &mut diagnostics)?;
        }
        (None, Some(sq)) if projection.parting_views > 0 => {
            diagnostics.push(Diagnostic::global(
                DiagnosticCode::Source,
                format!(
                    "partings from the red overlays of {} view(s), {} surface points",
                    projection.parting_views,
                    projection.parting_points.len()
                ),
            ));
            let (new_partings, dropped) = overlay_partings(&projection, sq, opts);
            if dropped > 0 {
                diagnostics.push(Diagnostic::global(
                    DiagnosticCode::PartingComponentDropped,
                    format!(
                        "{dropped} parting component(s) shorter than {} m dropped",
                        opts.min_parting_length
                    ),
                ));
            }
            partings = new_partings;
        }
        (Some(_), None) | (None, None)
            if input.parting_hint.is_some() || projection.parting_views > 0 =>
        {
            diagnostics.push(Diagnostic::global(
                DiagnosticCode::NoScalp,
                "parting evidence ignored: no scalp (flag scalp vertices or pass a scalp mesh)",
            ));
        }
        _ => {}
    }
    let before = partings.len();
    let (partings, merges) = merge_partings(partings, opts.merge_max_angle_deg, merge_distance);
    if merges > 0 {
        diagnostics.push(Diagnostic::global(
            DiagnosticCode::PartingsMerged,
            format!(
                "{merges} merge(s): {before} parting pieces → {} (distance ≤ {merge_distance:.4} m, angle < {}°)",
                partings.len(),
                opts.merge_max_angle_deg
            ),
        ));
    }
    let barriers = BarrierSet::new(
        partings
            .iter()
            .flat_map(|p| parting_barrier(p, opts.barrier_extension))
            .collect(),
    );

    // Constrained flags.
    let mut detections = Vec::new();
    // Detections are one group each even when their vertices are not mesh-connected (cards).
    let mut detected_groups: Option<(Vec<u32>, u32)> = None;
    let constrained: Vec<bool> = if projection.constrained_views > 0 {
        diagnostics.push(Diagnostic::global(
            DiagnosticCode::Source,
            format!(
                "constrained regions from the blue overlays of {} view(s)",
                projection.constrained_views
            ),
        ));
        let votes = projection.constrained_votes(opts.constrained_vote_threshold);
        fill_unseen(&nbr, &votes, scalp_flags, &mut diagnostics)
    } else if input.constrained_fallback == ConstrainedFallback::Detect {
        let own_head;
        let head_query = match (input.head, scalp_mesh) {
            (Some(h), _) => Some(MeshQuery::new(h)),
            (None, Some(s)) => {
                own_head = MeshQuery::new(s);
                Some(own_head)
            }
            (None, None) => None,
        };
        match head_query {
            Some(hq) => {
                // Head radius from the scalp's sphere (a bust's sphere would be far too big).
                let head_radius = scalp_query
                    .as_ref()
                    .and_then(|q| fit_sphere(q.positions()))
                    .or_else(|| fit_sphere(hq.positions()))
                    .map(|(_, r)| r)
                    .unwrap_or(DEFAULT_HEAD_RADIUS);
                let own_flags;
                let (det_mesh, det_flags) = match input.detector_mesh {
                    Some(m) => {
                        own_flags = vec![false; m.vertex_count()];
                        (m, own_flags.as_slice())
                    }
                    None => (mesh, scalp_flags),
                };
                detections = detect_constrained(det_mesh, det_flags, &hq, head_radius, opts);
                let mut groups = vec![u32::MAX; nv];
                let mut count = 0;
                for d in &detections {
                    diagnostics.push(Diagnostic::global(
                        DiagnosticCode::Detection,
                        format!(
                            "detected a constrained structure: {} vertices, neck at {:.3} m from the head, neck radius {:.3} m, length {:.3} m, confidence {:.2}{}",
                            d.vertices.len(),
                            d.neck_distance,
                            d.neck_radius,
                            d.length,
                            d.confidence,
                            if d.confidence >= opts.detector_min_confidence { "" } else { " (below the minimum; not used)" }
                        ),
                    ));
                    if d.confidence >= opts.detector_min_confidence {
                        if input.detector_mesh.is_some() {
                            transfer_detection(
                                det_mesh,
                                &d.vertices,
                                mesh,
                                scalp_flags,
                                count,
                                &mut groups,
                            );
                        } else {
                            for &v in &d.vertices {
                                if !scalp_flags[v as usize] {
                                    groups[v as usize] = count;
                                }
                            }
                        }
                        count += 1;
                    }
                }
                detected_groups = Some((groups, count));
                vec![false; nv]
            }
            None => {
                diagnostics.push(Diagnostic::global(
                    DiagnosticCode::NoScalp,
                    "constrained detector skipped: no head or scalp mesh",
                ));
                vec![false; nv]
            }
        }
    } else {
        vec![false; nv]
    };

    let min_size = (opts.min_constrained_vertex_fraction * nv as f32).ceil() as usize;
    let max_hole = (opts.max_hole_fraction * nv as f32).floor() as usize;
    let (mut groups, mut group_count, mut removed, filled) = match detected_groups {
        Some((g, n)) => (g, n, 0, 0),
        None => constrained_groups(&nbr, &constrained, scalp_flags, min_size.max(1), max_hole),
    };
    // Groups are numbered by decreasing size: drop the tail of those far smaller than the
    // largest (mask spill, stray blobs).
    if group_count > 1 {
        let mut sizes = vec![0usize; group_count as usize];
        for &g in &groups {
            if g != u32::MAX {
                sizes[g as usize] += 1;
            }
        }
        let keep = sizes
            .iter()
            .take_while(|&&s| s as f32 >= opts.min_group_relative_size * sizes[0] as f32)
            .count() as u32;
        if keep < group_count {
            for g in groups.iter_mut() {
                if *g != u32::MAX && *g >= keep {
                    *g = u32::MAX;
                    removed += 1;
                }
            }
            diagnostics.push(Diagnostic::global(
                DiagnosticCode::RegionCleanup,
                format!(
                    "{} constrained group(s) smaller than {} × the largest dropped",
                    group_count - keep,
                    opts.min_group_relative_size
                ),
            ));
            group_count = keep;
        }
    }
    if removed + filled > 0 {
        diagnostics.push(Diagnostic::global(
            DiagnosticCode::RegionCleanup,
            format!(
                "constrained cleanup: {removed} vertices in components under {min_size} removed, {filled} hole vertices filled; {group_count} group(s)"
            ),
        ));
    }
    let (allowed, hanging) = gathering_domain(
        &nbr,
        positions,
        scalp_flags,
        &groups,
        &barriers,
        scalp_query.as_ref(),
        input.head.map(MeshQuery::new).as_ref(),
        opts,
    );
    let (regions, interfaces) = label_regions_within(
        &nbr,
        positions,
        scalp_flags,
        &groups,
        group_count,
        &barriers,
        max_hole,
        &allowed,
        &hanging,
        f32::INFINITY,
    );
    let parting_vertices: Vec<bool> = positions
        .par_iter()
        .map(|&p| barriers.distance_within(p, opts.parting_band).is_some())
        .collect();
    Ok(SurfacePartition {
        regions,
        parting_vertices,
        partings,
        interfaces,
        barriers,
        group_count,
        detections,
        merge_distance,
        diagnostics,
    })
}

/// A parting pixel whose outer point lies within this distance of the scalp shows a gap: its
/// ray's scalp hit is used (see [`partition`]'s parting step).
///
/// # Units
/// Metres.
pub const PARTING_GAP_DEPTH: f32 = 0.019;
/// Largest ratio of a parting pixel's outer-to-hit ray length to the outer point's scalp
/// distance for its scalp hit to be used (`≈ 1/cos 48°`).
pub const PARTING_RAY_SLACK: f32 = 1.5;

/// Parting curves from the projected red pixels. When at least half of the parting pixels hit
/// the scalp mesh through a gap ([`PARTING_GAP_DEPTH`]) near-frontally ([`PARTING_RAY_SLACK`]) (pixel ray → scalp, [`Projection::parting_scalp_points`]), the scalp curve is
/// fitted on those hits (the overlay marks the parting *on the scalp*; the outer surface beside
/// a parting gap is up to a hair thickness off to the side) and each fitted point's outer
/// partner is the mean outer point of its 8 nearest hits; otherwise the outer curve is fitted
/// and projected to the closest scalp points. Returns the partings and the number of dropped
/// (too short) components.
fn overlay_partings(
    projection: &Projection,
    sq: &MeshQuery,
    opts: &SemanticsOptions,
) -> (Vec<Parting>, usize) {
    // A pixel ray sees the scalp through the parting gap: its scalp hit is the parting point.
    // A hit counts where the pixel shows a gap (outer point within `PARTING_GAP_DEPTH` of the
    // scalp) and the ray ran near-frontally (outer → hit at most `PARTING_RAY_SLACK` × the
    // scalp distance + 3 mm). With hits for at least half of the pixels, the curve is fitted on
    // them alone; otherwise (closed hair, grazing rays) on the outer points' closest scalp
    // points.
    let (hits, hit_outer): (Vec<Vec3>, Vec<Vec3>) = projection
        .parting_scalp_points
        .par_iter()
        .zip(&projection.parting_scalp_outer)
        .filter(|&(h, o)| {
            let d = sq.closest_point(*o).distance;
            d <= PARTING_GAP_DEPTH && h.distance(*o) <= PARTING_RAY_SLACK * d + 0.003
        })
        .map(|(&h, &o)| (h, o))
        .unzip();
    if hits.len() * 2 >= projection.parting_points.len() && hits.len() >= 2 {
        let (lines, dropped) = fit_polylines(&hits, opts);
        let arr: Vec<[f32; 3]> = hits.iter().map(|p| p.to_array()).collect();
        if let Ok(tree) = ImmutableKdTree::<f32, 3>::new_from_slice(&arr) {
            let partings = lines
                .into_iter()
                .map(|scalp| {
                    let outer = scalp
                        .iter()
                        .map(|p| {
                            let nn = tree
                                .query(&p.to_array())
                                .nearest_n::<SquaredEuclidean<f32>>(
                                    std::num::NonZero::new(8).expect("8 > 0"),
                                )
                                .execute();
                            let sum: Vec3 = nn.iter().map(|n| hit_outer[n.item as usize]).sum();
                            sum / nn.len().max(1) as f32
                        })
                        .collect();
                    Parting {
                        scalp,
                        outer,
                        source: PartingSource::Overlay,
                    }
                })
                .collect();
            return (partings, dropped);
        }
    }
    let (lines, dropped) = fit_polylines(&projection.parting_points, opts);
    let partings = lines
        .into_iter()
        .map(|outer| Parting {
            scalp: outer.iter().map(|&p| sq.closest_point(p).point).collect(),
            outer,
            source: PartingSource::Overlay,
        })
        .collect();
    (partings, dropped)
}

/// Where gathering may lie and which vertices hang loose (see [`crate::regions`]): returns
/// `(allowed, hanging)` with `allowed[v] = !hanging[v]`.
///
/// The rule ("loose hair hangs below its tie"): let `h` be the lowest tie height, a group's tie
/// height being the median height (y) of its rim (its constrained vertices that touch free
/// hair; the median, not the minimum, so that a mask spilling down a tail does not drag it). Only
/// non-scalp, non-constrained vertices **below `h`** can hang. Among them, the hair outside the
/// scalp's footprint (farther than `gathering_max_scalp_distance` from the scalp, or — with a
/// head mesh — closer to the head than to the scalp by more than
/// `gathering_footprint_tolerance`) forms connected components; those reaching
/// `loose_seed_min_scalp_distance` from the scalp are hanging hair, and every below-`h` vertex
/// they reach over below-`h` edges that cross no barrier hangs too. So hair lying over the
/// scalp below a tie is loose when it continues into hair falling off the head (a half-up's
/// lower hair) and gathering when it does not (a ponytail's nape hair, which ends at the
/// hairline); hair above the lowest tie is never hanging: it runs up or level into its tie.
/// Without a scalp or without constrained vertices nothing hangs.
///
/// Only the below-`h` vertices get scalp/head distance queries.
#[allow(clippy::too_many_arguments)]
fn gathering_domain(
    nbr: &hair_mesh::topology::Csr,
    positions: &[Vec3],
    scalp: &[bool],
    groups: &[u32],
    barriers: &BarrierSet,
    scalp_query: Option<&MeshQuery>,
    head_query: Option<&MeshQuery>,
    opts: &SemanticsOptions,
) -> (Vec<bool>, Vec<bool>) {
    let n = positions.len();
    let none = || (vec![true; n], vec![false; n]);
    let Some(sq) = scalp_query else {
        return none();
    };
    let free = |v: usize| !scalp[v] && groups[v] == u32::MAX;
    // Rim heights per group (constrained vertices touching free hair); the tie height of a
    // group is its rim's median height (robust to a mask spilling down a tail).
    let rim: Vec<(u32, f32)> = (0..n)
        .into_par_iter()
        .filter(|&v| groups[v] != u32::MAX && nbr.row(v).iter().any(|&u| free(u as usize)))
        .map(|v| (groups[v], positions[v].y))
        .collect();
    let group_count = rim.iter().map(|r| r.0 + 1).max().unwrap_or(0) as usize;
    let mut per_group: Vec<Vec<f32>> = vec![Vec::new(); group_count];
    for (g, y) in rim {
        per_group[g as usize].push(y);
    }
    let h = per_group
        .iter_mut()
        .filter(|ys| !ys.is_empty())
        .map(|ys| {
            let mid = ys.len() / 2;
            *ys.select_nth_unstable_by(mid, f32::total_cmp).1
        })
        .min_by(f32::total_cmp);
    let Some(h) = h else {
        return none();
    };
    let below: Vec<bool> = (0..n).map(|v| free(v) && positions[v].y < h).collect();
    let gmax = opts.gathering_max_scalp_distance;
    let seed_min = opts.loose_seed_min_scalp_distance;
    // Scalp distances are bounded queries: beyond `radius` only "far" matters.
    let radius = gmax.max(seed_min);
    let bounds = ScalpDistanceBounds::new(positions, &below, sq, radius);
    let exact = |v: usize| {
        sq.closest_point_within(positions[v], radius)
            .map_or(f32::INFINITY, |c| c.distance)
    };
    // Outside the footprint (see the docs), with the scalp distance when it was needed.
    let outside = |v: usize| -> bool {
        let (lo, _) = bounds.at(v);
        if lo > gmax {
            return true;
        }
        let ds = exact(v);
        ds > gmax
            || head_query.is_some_and(|hq| {
                hq.closest_point_within(positions[v], ds)
                    .is_some_and(|c| c.distance + opts.gathering_footprint_tolerance < ds)
            })
    };
    // Seeds: below-`h` vertices at least `seed_min` from the scalp that are outside.
    let seeds: Vec<u32> = (0..n as u32)
        .into_par_iter()
        .filter(|&v| {
            let v = v as usize;
            if !below[v] {
                return false;
            }
            let (lo, hi) = bounds.at(v);
            let far = lo >= seed_min || (hi >= seed_min && exact(v) >= seed_min);
            far && outside(v)
        })
        .collect();
    // Hanging hair = the outside components holding a seed: a level-synchronous flood over
    // outside below-`h` vertices, the outside test evaluated (in parallel) only on the front.
    let mut hanging = vec![false; n];
    for &v in &seeds {
        hanging[v as usize] = true;
    }
    let mut visited = hanging.clone();
    let mut front = seeds;
    while !front.is_empty() {
        let mut next: Vec<u32> = Vec::new();
        for &u in &front {
            for &v in nbr.row(u as usize) {
                if below[v as usize] && !visited[v as usize] {
                    visited[v as usize] = true;
                    next.push(v);
                }
            }
        }
        let keep: Vec<bool> = next.par_iter().map(|&v| outside(v as usize)).collect();
        front = next
            .into_iter()
            .zip(keep)
            .filter_map(|(v, k)| k.then_some(v))
            .collect();
        for &v in &front {
            hanging[v as usize] = true;
        }
    }
    // The hanging hair's below-`h` surface: flood from it over below-`h` vertices.
    let mut queue: VecDeque<u32> = (0..n as u32).filter(|&v| hanging[v as usize]).collect();
    while let Some(u) = queue.pop_front() {
        let pu = positions[u as usize];
        for &v in nbr.row(u as usize) {
            let vi = v as usize;
            if below[vi] && !hanging[vi] && !barriers.crosses(pu, positions[vi]) {
                hanging[vi] = true;
                queue.push_back(v);
            }
        }
    }
    (hanging.iter().map(|h| !h).collect(), hanging)
}

/// Side of the cells of [`ScalpDistanceBounds`].
///
/// # Units
/// Metres.
pub const DISTANCE_BOUND_CELL: f32 = 0.005;

/// Lipschitz bounds on the scalp distance of a vertex set: one exact (bounded) query per
/// occupied [`DISTANCE_BOUND_CELL`] cube, at the cell's first vertex `r`; any vertex `v` of the
/// cell then has `d(v) ∈ [d(r) − |v − r|, d(r) + |v − r|]` (distance to a set is 1-Lipschitz).
/// A representative beyond the query radius `R' = radius + √3·cell` gives `[R' − |v − r|, ∞)`.
struct ScalpDistanceBounds<'a> {
    positions: &'a [Vec3],
    /// Per vertex: its cell's representative (`u32::MAX` outside the set).
    rep: Vec<u32>,
    /// Exact distance of each representative (`∞` beyond `R'`), indexed by vertex.
    rep_distance: std::collections::HashMap<u32, f32>,
    /// `R'`.
    ///
    /// # Units
    /// Metres.
    reach: f32,
}

impl<'a> ScalpDistanceBounds<'a> {
    fn new(positions: &'a [Vec3], set: &[bool], sq: &MeshQuery, radius: f32) -> Self {
        let mut cells: std::collections::HashMap<[i32; 3], u32> = std::collections::HashMap::new();
        let mut rep = vec![u32::MAX; positions.len()];
        for (v, p) in positions.iter().enumerate() {
            if !set[v] || !p.is_finite() {
                continue;
            }
            let key = (*p / DISTANCE_BOUND_CELL).floor().as_ivec3().to_array();
            rep[v] = *cells.entry(key).or_insert(v as u32);
        }
        let reach = radius + 3f32.sqrt() * DISTANCE_BOUND_CELL;
        let reps: Vec<u32> = cells.into_values().collect();
        let rep_distance = reps
            .par_iter()
            .map(|&r| {
                let d = sq
                    .closest_point_within(positions[r as usize], reach)
                    .map_or(f32::INFINITY, |c| c.distance);
                (r, d)
            })
            .collect();
        ScalpDistanceBounds {
            positions,
            rep,
            rep_distance,
            reach,
        }
    }

    /// `(lower, upper)` bound of vertex `v`'s scalp distance (`(0, ∞)` outside the set).
    ///
    /// # Units
    /// Metres.
    fn at(&self, v: usize) -> (f32, f32) {
        let r = self.rep[v];
        let Some(&d) = self.rep_distance.get(&r) else {
            return (0.0, f32::INFINITY);
        };
        let e = self.positions[v].distance(self.positions[r as usize]);
        if d.is_finite() {
            ((d - e).max(0.0), d + e)
        } else {
            (self.reach - e, f32::INFINITY)
        }
    }
}

/// Unseen non-scalp vertices take the vote of the nearest (in edges) seen vertex.
fn fill_unseen(
    nbr: &hair_mesh::topology::Csr,
    votes: &[Option<bool>],
    scalp: &[bool],
    diagnostics: &mut Vec<Diagnostic>,
) -> Vec<bool> {
    let n = votes.len();
    let mut out: Vec<Option<bool>> = votes.to_vec();
    let mut queue: VecDeque<u32> = (0..n as u32)
        .filter(|&v| out[v as usize].is_some())
        .collect();
    let mut filled = 0usize;
    while let Some(u) = queue.pop_front() {
        let val = out[u as usize];
        for &v in nbr.row(u as usize) {
            if out[v as usize].is_none() && !scalp[v as usize] {
                out[v as usize] = val;
                filled += 1;
                queue.push_back(v);
            }
        }
    }
    if filled > 0 {
        diagnostics.push(Diagnostic::global(
            DiagnosticCode::UnseenFilled,
            format!("{filled} vertices no constrained view saw took their nearest seen neighbour's label"),
        ));
    }
    out.into_iter().map(|v| v.unwrap_or(false)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use hair_mesh::primitives::grid;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(16))]
        /// The cell bounds contain the exact (bounded) distance of every vertex of the set.
        #[test]
        fn distance_bounds_contain_the_exact_distance(
            pts in proptest::collection::vec((-0.1f32..0.1, -0.1f32..0.1, -0.08f32..0.08), 1..200),
            radius in 0.01f32..0.06,
        ) {
            let scalp = grid(0.1, 0.1, 8, 8);
            let sq = MeshQuery::new(&scalp);
            let p: Vec<Vec3> = pts.iter().map(|&(x, y, z)| Vec3::new(x, y, z)).collect();
            let set: Vec<bool> = (0..p.len()).map(|v| v % 5 != 3).collect();
            let b = ScalpDistanceBounds::new(&p, &set, &sq, radius);
            for v in 0..p.len() {
                let (lo, hi) = b.at(v);
                if !set[v] {
                    prop_assert_eq!((lo, hi), (0.0, f32::INFINITY));
                    continue;
                }
                let exact = sq.closest_point(p[v]).distance;
                prop_assert!(lo <= exact + 1e-5 && exact <= hi + 1e-5, "{} ∉ [{}, {}]", exact, lo, hi);
                prop_assert!(lo >= radius.min(exact) - 2.0 * 3f32.sqrt() * DISTANCE_BOUND_CELL - 1e-5);
            }
        }
    }
}

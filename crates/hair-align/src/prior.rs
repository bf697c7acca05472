//! The scalp prior: which hair-coloured surface is hair.
//!
//! Colour alone cannot tell hair from a beard, eyebrows, eyelashes, a dark collar or shirt, or a
//! dark background blob: they all have the hair's colour. Hair grows from the scalp and hangs
//! from it, so on the aligned mesh (bust frame) hair is the hair-coloured surface **connected
//! to the scalp** through hair-coloured surface, and not lying flat on the skin where the bust
//! grows a beard or wears a shirt:
//!
//! 1. Every bust face gets a **zone** from its centroid `c` and the bust's landmarks (eyes `e`
//!    (midpoint), IPD `i`, chin `k`): *scalp* (within 2 mm of the scalp patch), *beard*
//!    (`c.y < e.y − ½ i`, `c.y > k.y − 0.12 m`, `c.z > e.z − i`: cheeks, lips, chin and the
//!    front of the neck), *torso* (`c.y < k.y − 0.06 m`), else *skin*.
//! 2. Each mesh vertex finds its closest bust point (zone of that face, distance `d`); below
//!    the bust's bottom (+2 cm) the bust is extended as a vertical prism: the zone is *torso*
//!    and `d` the horizontal distance to the bust's surface samples in its bottom 2 cm, or 0
//!    inside the convex hull of those samples (a waist, hips, legs). Below
//!    the neck (`k.y − 0.06 m`) and beyond the bust's sides (its lateral bounds, 5 mm in), where
//!    a bust template has cut off the shoulders and arms, the zone is *torso* with `d = 0`.
//! 3. **Blocked**: hair-coloured vertices lying on the skin in the beard zone (`d <
//!    beard_hug_m`), on the torso (`d < torso_hug_m`) or on other skin outside the scalp
//!    (`d < skin_hug_m`: shadowed or dark-painted ears and necks, eyebrows): a beard, a shirt
//!    and skin cover the bust closely; hair that falls over the shoulders or frames the face
//!    mostly stands off it. Hair can lie as close (1–9 mm on the shoulders and cheeks), so
//!    the beard and torso hugs apply only when there is something of the hair's colour to
//!    block: a **probe** on the midline — the chest (torso zone, `|x| < 6 cm`, 2–15 cm
//!    below the neck, front-facing bust faces) and the lips and chin (beard zone, `|x| < ½ i`,
//!    from `e.y − 1.1 i` to 1 cm below the chin), where hair rarely falls and a top or a
//!    beard always covers — is at least half hair-coloured ([`COVER_SHARE`]; with fewer than 20 probe vertices the hug
//!    applies; below the neck line the beard zone, over the collar, takes the torso's hug when
//!    that is larger; the arms beyond the bust's sides are torso at distance 0, blocked with a
//!    covered chest: sleeves). The torso prism's inside is blocked whatever the colour of the
//!    chest (trousers).
//! 4. **Seeds**: unblocked hair-coloured vertices whose closest bust point is in the scalp
//!    zone within `seed_distance_m`.
//! 5. **Growth**: a flood over mesh edges between unblocked hair-coloured vertices from the
//!    seeds.
//! 6. **Bridges**: the other pieces of unblocked hair-coloured surface (connected over such
//!    edges) join the hair when one of their vertices above the bust's bottom lies within
//!    `bridge_m` of a hair vertex, repeatedly (a piece that joined brings the next in reach).
//!    Image-to-3D meshes break thin locks (ringlets, strands beside the face) into floating
//!    fragments, and a lock rooted beside the face reaches the cap only across the skin it
//!    grows from; eyebrows, floaters and background blobs lie farther from the hair.
//!
//! 7. **Holes**: a piece of other vertices (connected over mesh edges; every edge leaving it
//!    ends on hair, and one does) with at most `hole_area_m2` of surface is hair: painted
//!    highlights and streaks that the 2-means put with the skin, a parting's strip of scalp.
//!    The face, the ears and the neck are larger or touch other skin.
//!
//! The reached vertices are the hair; the other hair-coloured vertices are excluded and
//! counted by reason (blocked as beard, blocked as torso/shirt, blocked on the skin, not
//! connected to the scalp: eyebrows, floaters, background blobs).

use glam::Vec3;
use hair_mesh::{MeshQuery, TriMesh};
use rayon::prelude::*;

use crate::AlignError;
use crate::align::BustRef;

/// Default distance within which a hair-coloured vertex above the scalp seeds the growth
/// (metres, bust frame).
pub const DEFAULT_SEED_DISTANCE_M: f32 = 0.12;
/// Default thickness of a beard over the skin (metres, bust frame).
pub const DEFAULT_BEARD_HUG_M: f32 = 0.02;
/// Default thickness of a shirt over the skin (metres, bust frame).
pub const DEFAULT_TORSO_HUG_M: f32 = 0.007;
/// Default thickness below which hair-coloured surface on non-scalp skin is skin (metres).
pub const DEFAULT_SKIN_HUG_M: f32 = 0.004;
/// Default distance across which a separate piece of hair-coloured surface joins the hair
/// (metres, bust frame).
pub const DEFAULT_BRIDGE_M: f32 = 0.01;
/// Default largest surface of a hole in the hair that becomes hair (square metres: 4 cm²).
pub const DEFAULT_HOLE_AREA_M2: f32 = 4e-4;
/// Inset of the bust's sides (its lateral bounding planes) beyond which, below the neck, the
/// surface is an arm or a sleeve (metres).
const SIDE_MARGIN_M: f32 = 0.005;

/// Options of [`scalp_prior`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
#[non_exhaustive]
pub struct ScalpPriorOptions {
    /// Seed distance above the scalp ([`DEFAULT_SEED_DISTANCE_M`]).
    ///
    /// # Units
    /// Metres (bust frame).
    pub seed_distance_m: f32,
    /// Beard thickness ([`DEFAULT_BEARD_HUG_M`]).
    ///
    /// # Units
    /// Metres (bust frame).
    pub beard_hug_m: f32,
    /// Shirt thickness ([`DEFAULT_TORSO_HUG_M`]).
    ///
    /// # Units
    /// Metres (bust frame).
    pub torso_hug_m: f32,
    /// Thickness below which a hair-coloured surface on the skin outside the scalp (forehead,
    /// temples, ears, neck) is skin (shadowed, or painted dark) or eyebrows
    /// ([`DEFAULT_SKIN_HUG_M`]).
    ///
    /// # Units
    /// Metres (bust frame).
    pub skin_hug_m: f32,
    /// Distance across which a separate piece of hair-coloured surface joins the hair
    /// ([`DEFAULT_BRIDGE_M`]; 0 joins nothing).
    ///
    /// # Units
    /// Metres (bust frame).
    pub bridge_m: f32,
    /// Largest surface of a hole in the hair that becomes hair ([`DEFAULT_HOLE_AREA_M2`]; 0
    /// fills nothing).
    ///
    /// # Units
    /// Square metres (bust frame).
    pub hole_area_m2: f32,
}

impl Default for ScalpPriorOptions {
    fn default() -> Self {
        ScalpPriorOptions {
            seed_distance_m: DEFAULT_SEED_DISTANCE_M,
            beard_hug_m: DEFAULT_BEARD_HUG_M,
            torso_hug_m: DEFAULT_TORSO_HUG_M,
            skin_hug_m: DEFAULT_SKIN_HUG_M,
            bridge_m: DEFAULT_BRIDGE_M,
            hole_area_m2: DEFAULT_HOLE_AREA_M2,
        }
    }
}

/// What [`scalp_prior`] kept and dropped (vertex counts of the welded, aligned mesh).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ScalpPriorReport {
    /// Hair-coloured vertices (the colour step's hair).
    pub coloured: usize,
    /// Seeds above the scalp.
    pub seeds: usize,
    /// Kept as hair.
    pub hair: usize,
    /// Excluded: on the skin of the beard zone.
    pub beard: usize,
    /// Excluded: on the torso (shirt, collar) or the arms.
    pub torso: usize,
    /// Excluded: lying on the skin of the forehead, temples, ears or neck.
    #[serde(default)]
    pub skin: usize,
    /// Excluded: not connected to the scalp (eyebrows, floaters, background).
    pub unconnected: usize,
    /// Of the hair, the vertices of pieces that joined across a bridge.
    #[serde(default)]
    pub bridged: usize,
    /// Of the hair, the vertices of holes filled (not hair-coloured).
    #[serde(default)]
    pub filled: usize,
    /// Hair-coloured share of the surface on the chest's midline (the torso probe, module
    /// docs step 3); `None` when the probe holds too few vertices (the torso hug then applies).
    #[serde(default)]
    pub torso_cover: Option<f64>,
    /// Hair-coloured share of the surface on the lips and chin (the beard probe); `None` when
    /// too few vertices (the beard hug then applies).
    #[serde(default)]
    pub beard_cover: Option<f64>,
}

/// A probe (module docs, step 3) whose hair-coloured share is at least this wears hair-coloured
/// clothes (torso) or a beard (chin): the hug of that zone applies.
pub const COVER_SHARE: f64 = 0.5;
/// Fewest probe vertices for a cover decision; with fewer the hug applies.
const MIN_PROBE_VERTICES: usize = 20;

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Zone {
    Scalp,
    Beard,
    Torso,
    Skin,
    /// Inside the torso prism below the bust (waist, hips, legs): hair-coloured surface there
    /// is never hair's to grow over.
    Body,
}

fn bust_zones(bust: &BustRef) -> Vec<Zone> {
    let scalp_q = MeshQuery::new(&bust.scalp_patch);
    let l = &bust.landmarks;
    let ipd = l.ipd();
    let eyes = 0.5 * (l.left_eye + l.right_eye);
    let chin_y = l.chin.map_or(eyes.y - 1.7 * ipd, |c| c.y);
    let m = &bust.mesh;
    (0..m.face_count())
        .into_par_iter()
        .map(|f| {
            let [a, b, c] = m.face_positions(f);
            let p = (a + b + c) / 3.0;
            if scalp_q.closest_point_within(p, 0.002).is_some() {
                Zone::Scalp
            } else if p.y < eyes.y - 0.5 * ipd && p.y > chin_y - 0.12 && p.z > eyes.z - ipd {
                Zone::Beard
            } else if p.y < chin_y - 0.06 {
                Zone::Torso
            } else {
                Zone::Skin
            }
        })
        .collect()
}

/// Hair on `aligned` (a welded mesh in the bust frame) from its hair-coloured vertices
/// `coloured` (see the module docs). Returns the hair flag per vertex and the report.
///
/// # Errors
/// [`AlignError::Mismatch`] when `coloured` is not per vertex of `aligned`.
pub fn scalp_prior(
    aligned: &TriMesh,
    coloured: &[bool],
    bust: &BustRef,
    opts: &ScalpPriorOptions,
) -> Result<(Vec<bool>, ScalpPriorReport), AlignError> {
    let nv = aligned.vertex_count();
    if coloured.len() != nv {
        return Err(AlignError::Mismatch {
            region_vertices: coloured.len(),
            mesh_vertices: nv,
        });
    }
    let zones = bust_zones(bust);
    let torso = TorsoPrism::of(bust);
    let (prism_top, band) = (torso.top_y, &torso.band);
    let q = bust.query();
    let p = aligned.positions();
    // Below the neck and beyond the bust's sides lie the shoulders and arms the template does
    // not have: hair-coloured surface there is a sleeve or an arm, not hair.
    let (blo, bhi) = bust.mesh.bounding_box();
    let (side_lo, side_hi) = (blo.x + SIDE_MARGIN_M, bhi.x - SIDE_MARGIN_M);
    let l = &bust.landmarks;
    let eyes_y = 0.5 * (l.left_eye.y + l.right_eye.y);
    let neck_y = l.chin.map_or(eyes_y - 1.7 * l.ipd(), |c| c.y) - 0.06;
    let reach = opts
        .seed_distance_m
        .max(opts.beard_hug_m)
        .max(opts.torso_hug_m);
    // Per coloured vertex: (zone, distance); others are not needed.
    let near: Vec<Option<(Zone, f32)>> = (0..nv)
        .into_par_iter()
        .map(|i| {
            if !coloured[i] {
                return None;
            }
            let v = p[i];
            if v.y < neck_y && (v.x < side_lo || v.x > side_hi) {
                return Some((Zone::Torso, 0.0));
            }
            if torso.contains(v) {
                return Some((Zone::Body, 0.0));
            }
            if v.y < prism_top && !band.is_empty() {
                let d = band
                    .iter()
                    .map(|b| ((v.x - b[0]).powi(2) + (v.z - b[1]).powi(2)).sqrt())
                    .fold(f32::MAX, f32::min);
                return Some((Zone::Torso, d));
            }
            Some(match q.closest_point_within(v, reach) {
                Some(c) => (zones[c.face as usize], c.distance),
                None => (Zone::Skin, f32::INFINITY),
            })
        })
        .collect();
    let (torso_cover, beard_cover) = covers(aligned, coloured, bust, &zones, opts);
    let hug = |cover: Option<f64>, m: f32| {
        if cover.is_none_or(|c| c >= COVER_SHARE) {
            m
        } else {
            0.0
        }
    };
    let (torso_hug, beard_hug) = (
        hug(torso_cover, opts.torso_hug_m),
        hug(beard_cover, opts.beard_hug_m),
    );
    // The beard zone reaches 12 cm below the chin, over the collar: below the neck line a top
    // of the hair's colour is blocked there as on the torso.
    let beard_hug_at = |i: usize| {
        if p[i].y < neck_y {
            beard_hug.max(torso_hug)
        } else {
            beard_hug
        }
    };
    let mut report = ScalpPriorReport {
        coloured: coloured.iter().filter(|c| **c).count(),
        torso_cover,
        beard_cover,
        ..ScalpPriorReport::default()
    };
    let blocked = |i: usize| match near[i] {
        Some((Zone::Beard, d)) => d < beard_hug_at(i),
        Some((Zone::Torso, d)) => d < torso_hug,
        Some((Zone::Skin, d)) => d < opts.skin_hug_m,
        Some((Zone::Body, _)) => true,
        _ => false,
    };
    let open: Vec<bool> = (0..nv).map(|i| coloured[i] && !blocked(i)).collect();
    let mut hair = vec![false; nv];
    let mut stack: Vec<u32> = Vec::new();
    for i in 0..nv {
        if open[i] && matches!(near[i], Some((Zone::Scalp, d)) if d <= opts.seed_distance_m) {
            hair[i] = true;
            stack.push(i as u32);
        }
    }
    report.seeds = stack.len();
    let adj = hair_mesh::topology::vertex_neighbors(aligned);
    while let Some(i) = stack.pop() {
        for &j in adj.row(i as usize) {
            let j = j as usize;
            if open[j] && !hair[j] {
                hair[j] = true;
                stack.push(j as u32);
            }
        }
    }
    report.bridged = bridge(p, &adj, &open, &mut hair, prism_top, opts.bridge_m);
    report.filled = fill_holes(aligned, &adj, &mut hair, opts.hole_area_m2);
    for i in 0..nv {
        if !coloured[i] || hair[i] {
            continue;
        }
        match near[i] {
            Some((Zone::Beard, _)) if blocked(i) => report.beard += 1,
            Some((Zone::Torso | Zone::Body, _)) if blocked(i) => report.torso += 1,
            Some((Zone::Skin, _)) if blocked(i) => report.skin += 1,
            _ => report.unconnected += 1,
        }
    }
    report.hair = hair.iter().filter(|h| **h).count();
    Ok((hair, report))
}

/// The torso and beard probes of step 3 (module docs): the hair-coloured shares of the mesh
/// vertices within the hug of the bust's chest midline (torso zone, `|x| < 6 cm`, from 2 to 15
/// cm below the neck, facing forward) and of its lips and chin (beard zone, `|x| < ½ IPD`,
/// from the mouth line `e.y − 1.1 IPD` to 1 cm below the chin), each `None` with fewer than
/// [`MIN_PROBE_VERTICES`].
fn covers(
    aligned: &TriMesh,
    coloured: &[bool],
    bust: &BustRef,
    zones: &[Zone],
    opts: &ScalpPriorOptions,
) -> (Option<f64>, Option<f64>) {
    let l = &bust.landmarks;
    let ipd = l.ipd();
    let eyes = 0.5 * (l.left_eye + l.right_eye);
    let chin_y = l.chin.map_or(eyes.y - 1.7 * ipd, |c| c.y);
    let neck_y = chin_y - 0.06;
    let q = bust.query();
    let m = &bust.mesh;
    let reach = opts.torso_hug_m.max(opts.beard_hug_m);
    // Per vertex: 0 = in no probe, 1 = chest, 2 = chin.
    let (counts, cols) = aligned
        .positions()
        .par_iter()
        .zip(coloured)
        .map(|(v, c)| {
            let chest = v.x.abs() < 0.06 && v.y < neck_y - 0.02 && v.y > neck_y - 0.15;
            let chin = v.x.abs() < 0.5 * ipd && v.y < eyes.y - 1.1 * ipd && v.y > chin_y - 0.01;
            if !(chest || chin) {
                return ([0usize; 2], [0usize; 2]);
            }
            let Some(cp) = q.closest_point_within(*v, reach) else {
                return ([0; 2], [0; 2]);
            };
            let [a, b, cc] = m.face_positions(cp.face as usize);
            let front = (b - a).cross(cc - a).normalize_or_zero().z > 0.5;
            let k = match zones[cp.face as usize] {
                Zone::Torso if chest && front && cp.distance < opts.torso_hug_m => 0,
                Zone::Beard if chin && cp.distance < opts.beard_hug_m => 1,
                _ => return ([0; 2], [0; 2]),
            };
            let mut n = [0usize; 2];
            let mut h = [0usize; 2];
            n[k] = 1;
            h[k] = usize::from(*c);
            (n, h)
        })
        .reduce(
            || ([0; 2], [0; 2]),
            |(a, b), (c, d)| ([a[0] + c[0], a[1] + c[1]], [b[0] + d[0], b[1] + d[1]]),
        );
    let share =
        |k: usize| (counts[k] >= MIN_PROBE_VERTICES).then(|| cols[k] as f64 / counts[k] as f64);
    (share(0), share(1))
}

/// Step 7 of the module docs: pieces of non-`hair` vertices next to hair with at most
/// `max_area` of surface (a third of each incident face per vertex), become
/// hair; returns the number of vertices filled.
fn fill_holes(
    mesh: &TriMesh,
    adj: &hair_mesh::topology::VertexNeighbors,
    hair: &mut [bool],
    max_area: f32,
) -> usize {
    if max_area.is_nan() || max_area <= 0.0 {
        return 0;
    }
    let nv = mesh.vertex_count();
    let mut area = vec![0f32; nv];
    for (f, t) in mesh.triangles().iter().enumerate() {
        let [a, b, c] = mesh.face_positions(f);
        let third = (b - a).cross(c - a).length() / 6.0;
        for &i in t {
            area[i as usize] += third;
        }
    }
    let mut seen = vec![false; nv];
    let mut stack: Vec<u32> = Vec::new();
    let mut piece: Vec<u32> = Vec::new();
    let mut filled = 0usize;
    for s in 0..nv {
        if hair[s] || seen[s] {
            continue;
        }
        piece.clear();
        // Every edge leaving the piece ends on hair by construction; it must have one (a
        // separate mesh piece is not a hole).
        let (mut sum, mut touches) = (0f32, false);
        seen[s] = true;
        stack.push(s as u32);
        while let Some(i) = stack.pop() {
            piece.push(i);
            sum += area[i as usize];
            for &j in adj.row(i as usize) {
                let j = j as usize;
                if hair[j] {
                    touches = true;
                } else if !seen[j] {
                    seen[j] = true;
                    stack.push(j as u32);
                }
            }
        }
        if touches && sum <= max_area {
            for &i in &piece {
                hair[i as usize] = true;
            }
            filled += piece.len();
        }
    }
    filled
}

/// Step 6 of the module docs: joins the pieces of `open` vertices not yet in `hair` that come
/// within `bridge_m` of it (from a vertex at or above `min_y`), until none does; returns the
/// number of vertices joined.
fn bridge(
    p: &[Vec3],
    adj: &hair_mesh::topology::VertexNeighbors,
    open: &[bool],
    hair: &mut [bool],
    min_y: f32,
    bridge_m: f32,
) -> usize {
    if bridge_m.is_nan() || bridge_m <= 0.0 {
        return 0;
    }
    // Pieces of open, not-yet-hair vertices.
    let nv = p.len();
    let mut piece = vec![u32::MAX; nv];
    let mut members: Vec<Vec<u32>> = Vec::new();
    let mut stack: Vec<u32> = Vec::new();
    for s in 0..nv {
        if !open[s] || hair[s] || piece[s] != u32::MAX {
            continue;
        }
        let id = members.len() as u32;
        let mut m = Vec::new();
        piece[s] = id;
        stack.push(s as u32);
        while let Some(i) = stack.pop() {
            m.push(i);
            for &j in adj.row(i as usize) {
                if open[j as usize] && !hair[j as usize] && piece[j as usize] == u32::MAX {
                    piece[j as usize] = id;
                    stack.push(j);
                }
            }
        }
        members.push(m);
    }
    if members.is_empty() {
        return 0;
    }
    let mut joined = vec![false; members.len()];
    let mut total = 0usize;
    let mut front: Vec<Vec3> = (0..nv).filter(|&i| hair[i]).map(|i| p[i]).collect();
    while !front.is_empty() {
        let pts: Vec<[f32; 3]> = front.iter().map(|v| v.to_array()).collect();
        let Ok(q) = kiddo::ImmutableKdTree::<f32, 3>::new_from_slice(&pts) else {
            break;
        };
        let r2 = bridge_m * bridge_m;
        let newly: Vec<usize> = members
            .par_iter()
            .enumerate()
            .filter(|(k, m)| {
                !joined[*k]
                    && m.iter().any(|&i| {
                        let v = p[i as usize];
                        v.y >= min_y
                            && q.query(&v.to_array())
                                .nearest_one::<kiddo::SquaredEuclidean<f32>>()
                                .execute()
                                .distance
                                <= r2
                    })
            })
            .map(|(k, _)| k)
            .collect();
        front.clear();
        for k in newly {
            joined[k] = true;
            for &i in &members[k] {
                hair[i as usize] = true;
                front.push(p[i as usize]);
            }
            total += members[k].len();
        }
    }
    total
}

/// The torso below the bust, as [`scalp_prior`] and the clean-up of Ω model it: a vertical
/// prism over the convex hull (x, z) of the bust's vertices in its bottom 2 cm, from 2 cm
/// above the bust's bottom down.
#[derive(Clone, Debug)]
pub(crate) struct TorsoPrism {
    top_y: f32,
    /// The bust's vertices in its bottom 2 cm, (x, z).
    band: Vec<[f32; 2]>,
    /// Their counter-clockwise convex hull.
    hull: Vec<[f32; 2]>,
}

impl TorsoPrism {
    pub(crate) fn of(bust: &BustRef) -> TorsoPrism {
        let top_y = bust.mesh.bounding_box().0.y + 0.02;
        let band: Vec<[f32; 2]> = bust
            .mesh
            .positions()
            .iter()
            .filter(|p| p.y < top_y)
            .map(|p| [p.x, p.z])
            .collect();
        TorsoPrism {
            top_y,
            hull: convex_hull(band.clone()),
            band,
        }
    }

    /// Whether `p` lies inside the prism.
    pub(crate) fn contains(&self, p: Vec3) -> bool {
        p.y < self.top_y
            && self.hull.len() >= 3
            && (0..self.hull.len()).all(|k| {
                let a = self.hull[k];
                let b = self.hull[(k + 1) % self.hull.len()];
                (b[0] - a[0]) * (p.z - a[1]) - (b[1] - a[1]) * (p.x - a[0]) >= 0.0
            })
    }
}

/// Counter-clockwise convex hull (Andrew's monotone chain; a few hundred points, no crate
/// needed).
fn convex_hull(mut pts: Vec<[f32; 2]>) -> Vec<[f32; 2]> {
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let cross = |o: [f32; 2], a: [f32; 2], b: [f32; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut hull: Vec<[f32; 2]> = Vec::with_capacity(2 * pts.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &[f32; 2]>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for &p in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// Whether `p` (bust frame) lies below the bust's bottom band, where [`scalp_prior`] extends
/// the bust as a vertical prism.
pub fn below_bust(bust: &BustRef, p: Vec3) -> bool {
    p.y < bust.mesh.bounding_box().0.y + 0.02
}

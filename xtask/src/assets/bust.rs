//! The bust template: hm08 group `body`, in metres, cut chest-up and capped; landmarks; the
//! scalp mask.
//!
//! Frame: hm08 is already right-handed, +Y up, face toward +Z, origin near the pelvis, in
//! decimetres; we scale by 0.1 and keep the origin (so bust, landmarks and hair proxies share
//! one frame).

use glam::DVec3;

use super::cut::{self, Closedness, HalfSpace};
use super::hm08::{self, GroupedObj};

/// hm08 file units (decimetres) to metres.
pub const DM_TO_M: f64 = 0.1;
/// Keep the body above this height: just below the armpits (the arms separate from the torso
/// at y ≈ 0.44–0.45 m).
///
/// # Units
/// Metres.
pub const CHEST_CUT_Y: f64 = 0.43;
/// Keep `|x| ≤ ARM_CUT_X`: cuts the arms through the deltoids (shoulder joints at |x| ≈ 0.168
/// m); the lowest point of the body surface on these planes is at y ≈ 0.439 m, above the chest
/// cut, so the cuts do not meet.
///
/// # Units
/// Metres.
pub const ARM_CUT_X: f64 = 0.18;
/// Vertices closer than this to a cutting plane are moved onto it.
///
/// # Units
/// Metres.
pub const SNAP: f64 = 1e-4;
/// hm08 mirror-symmetric midline vertices have `x = 0` exactly; this is the tolerance.
///
/// # Units
/// Metres.
pub const MIDLINE_TOLERANCE: f64 = 1e-4;

/// The processed bust.
pub struct Bust {
    /// Vertex positions in metres (kept body vertices in base.obj order, then cut vertices).
    pub positions: Vec<DVec3>,
    /// Triangles, outward (counter-clockwise seen from outside).
    pub triangles: Vec<[u32; 3]>,
    /// For each base.obj vertex, its index in `positions`, if kept.
    pub from_base: Vec<Option<u32>>,
    /// Closedness of the uncut `body` group (triangulated).
    pub body_closedness: Closedness,
    /// Closedness of the bust.
    pub closedness: Closedness,
    /// Triangles of the uncut body.
    pub body_triangles: usize,
    /// Triangles that came from the body surface (the rest are caps).
    pub surface_triangles: usize,
}

/// The base mesh in metres.
pub fn base_in_metres(base: &GroupedObj) -> Vec<DVec3> {
    base.positions.iter().map(|p| *p * DM_TO_M).collect()
}

/// The three half-spaces of the crop, applied in this order.
pub fn crop_planes() -> [HalfSpace; 3] {
    [
        HalfSpace {
            normal: DVec3::Y,
            offset: CHEST_CUT_Y,
        },
        HalfSpace {
            normal: DVec3::NEG_X,
            offset: -ARM_CUT_X,
        },
        HalfSpace {
            normal: DVec3::X,
            offset: -ARM_CUT_X,
        },
    ]
}

/// Builds the bust from the base mesh.
pub fn build(base: &GroupedObj) -> Result<Bust, String> {
    let base_m = base_in_metres(base);
    let mut tris: Vec<[u32; 3]> = Vec::new();
    for f in base.group("body")? {
        tris.extend(hm08::triangulate(f, &base_m));
    }
    let body_closedness = cut::closedness(&base_m, &tris);
    if !body_closedness.is_watertight() {
        return Err(format!("hm08 body is not closed: {body_closedness:?}"));
    }
    let body_triangles = tris.len();
    let mut positions = base_m.clone();
    let base_count = positions.len();
    for hs in crop_planes() {
        tris = cut::cut_and_cap(&mut positions, &tris, hs, SNAP)?;
    }
    // Triangles whose corners all lie on one cutting plane are caps.
    let on_plane = |p: DVec3| {
        crop_planes()
            .iter()
            .position(|h| (h.normal.dot(p) - h.offset).abs() < 1e-9)
    };
    let surface_triangles = tris
        .iter()
        .filter(|t| {
            let k = t.map(|i| on_plane(positions[i as usize]));
            !(k[0].is_some() && k[0] == k[1] && k[1] == k[2])
        })
        .count();
    // Compact: used vertices in index order.
    let mut used = vec![false; positions.len()];
    for t in &tris {
        for &i in t {
            used[i as usize] = true;
        }
    }
    let mut remap = vec![u32::MAX; positions.len()];
    let mut compact = Vec::new();
    for (i, p) in positions.iter().enumerate() {
        if used[i] {
            remap[i] = compact.len() as u32;
            compact.push(*p);
        }
    }
    let triangles: Vec<[u32; 3]> = tris.iter().map(|t| t.map(|i| remap[i as usize])).collect();
    let from_base = (0..base_count)
        .map(|i| used[i].then_some(remap[i]))
        .collect();
    let closedness = cut::closedness(&compact, &triangles);
    if !closedness.is_watertight() || closedness.components != 1 || closedness.volume <= 0.0 {
        return Err(format!(
            "the capped bust is not one closed piece: {closedness:?}"
        ));
    }
    Ok(Bust {
        positions: compact,
        triangles,
        from_base,
        body_closedness,
        closedness,
        body_triangles,
        surface_triangles,
    })
}

/// Face landmarks in metres, and how they were found.
pub struct Landmarks {
    /// Centroid of the `joint-l-eye` vertices (the subject's left, +X).
    pub left_eye: DVec3,
    /// Centroid of the `joint-r-eye` vertices.
    pub right_eye: DVec3,
    /// The midline body vertex with the largest z at nose height.
    pub nose_tip: DVec3,
    /// The midline body vertex below the nose maximising `z − y` (gnathion).
    pub chin: DVec3,
    /// base.obj indices of the nose-tip and chin vertices.
    pub nose_vertex: u32,
    /// See `nose_vertex`.
    pub chin_vertex: u32,
}

fn centroid(base_m: &[DVec3], idx: &[u32]) -> DVec3 {
    let s: DVec3 = idx.iter().map(|&i| base_m[i as usize]).sum();
    s / idx.len().max(1) as f64
}

/// Finds the landmarks (see [`Landmarks`]). Nose: midline (`|x| ≤ 0.1 mm`) body vertices
/// with `y_eye − 6 cm ≤ y ≤ y_eye`, largest `z`. Chin: midline body vertices with
/// `y_nose − 12 cm ≤ y ≤ y_nose − 3 cm` and `z ≥ z_eye − 5 cm` (excludes the mouth cavity and
/// the neck), largest `z − y`: the lowest-front point of the chin profile.
pub fn landmarks(base: &GroupedObj) -> Result<Landmarks, String> {
    let base_m = base_in_metres(base);
    let left_eye = centroid(&base_m, &base.group_vertices("joint-l-eye")?);
    let right_eye = centroid(&base_m, &base.group_vertices("joint-r-eye")?);
    if left_eye.x <= 0.0 || right_eye.x >= 0.0 {
        return Err(format!(
            "expected joint-l-eye at +x and joint-r-eye at −x, got {left_eye} and {right_eye}"
        ));
    }
    let eye = (left_eye + right_eye) * 0.5;
    let body = base.group_vertices("body")?;
    let midline: Vec<u32> = body
        .iter()
        .copied()
        .filter(|&i| base_m[i as usize].x.abs() <= MIDLINE_TOLERANCE)
        .collect();
    let best = |filter: &dyn Fn(DVec3) -> bool, score: &dyn Fn(DVec3) -> f64| {
        midline
            .iter()
            .copied()
            .filter(|&i| filter(base_m[i as usize]))
            .fold(None::<(f64, u32)>, |acc, i| {
                let s = score(base_m[i as usize]);
                match acc {
                    Some((bs, _)) if bs >= s => acc,
                    _ => Some((s, i)),
                }
            })
            .map(|(_, i)| i)
    };
    let nose_vertex = best(&|p| p.y <= eye.y && p.y >= eye.y - 0.06, &|p| p.z)
        .ok_or("no midline vertex at nose height")?;
    let nose_tip = base_m[nose_vertex as usize];
    let chin_vertex = best(
        &|p| p.y <= nose_tip.y - 0.03 && p.y >= nose_tip.y - 0.12 && p.z >= eye.z - 0.05,
        &|p| p.z - p.y,
    )
    .ok_or("no midline vertex at chin height")?;
    Ok(Landmarks {
        left_eye,
        right_eye,
        nose_tip,
        chin: base_m[chin_vertex as usize],
        nose_vertex,
        chin_vertex,
    })
}

/// The hairline used to trim the scalp candidates, in the side view `(z, y)`: a line from a
/// point at the front hairline (`A`, above the brow) to one just in front of the ear (`B`,
/// sideburn). Offsets from the mid-eye point, metres.
pub const HAIRLINE_FRONT: (f64, f64) = (0.005, 0.072);
/// See [`HAIRLINE_FRONT`].
pub const HAIRLINE_SIDEBURN: (f64, f64) = (-0.065, -0.028);

/// Non-scalp regions up to this many vertices, enclosed by the scalp, are filled.
pub const MAX_HOLE_VERTICES: usize = 32;

/// The scalp mask.
pub struct Scalp {
    /// Sorted bust vertex indices.
    pub vertices: Vec<u32>,
    /// Bust triangles whose three corners are scalp vertices (bust indices).
    pub triangles: Vec<[u32; 3]>,
    /// Body vertices referenced by the short proxy (candidates).
    pub candidates: usize,
    /// Candidates removed as face/forehead (in front of / below the hairline).
    pub removed_face: usize,
    /// Vertices added by hole filling.
    pub filled: usize,
    /// Vertices removed because two boundary fans of the patch met there.
    pub pinched: usize,
    /// Vertices dropped because they were in no all-scalp triangle or not in the largest piece.
    pub dropped: usize,
    /// Boundary loops of the patch (1 for a disk).
    pub boundary_loops: usize,
}

/// Scalp mask from the body vertices that a short hair proxy references.
///
/// 1. candidates: referenced vertices that are bust vertices;
/// 2. drop candidates on the face side of the hairline [`HAIRLINE_FRONT`]–[`HAIRLINE_SIDEBURN`]
///    (the short proxies' fringe cards reference forehead vertices down to the brows, and the
///    temple cards reach the outer eye corners);
/// 3. fill holes: non-scalp regions of at most [`MAX_HOLE_VERTICES`] vertices;
/// 4. keep the triangles with three scalp corners, and of those the largest connected piece;
///    the scalp vertices are that piece's vertices.
pub fn scalp(bust: &Bust, referenced: &[u32], lm: &Landmarks) -> Result<Scalp, String> {
    let n = bust.positions.len();
    let eye = (lm.left_eye + lm.right_eye) * 0.5;
    let a = (eye.z + HAIRLINE_FRONT.0, eye.y + HAIRLINE_FRONT.1);
    let b = (eye.z + HAIRLINE_SIDEBURN.0, eye.y + HAIRLINE_SIDEBURN.1);
    let d = (b.0 - a.0, b.1 - a.1);
    let face_dir = (-d.1, d.0); // (z, y) components, points to the front/bottom
    let mut inside = vec![false; n];
    let mut candidates = 0;
    let mut removed_face = 0;
    for &r in referenced {
        let Some(Some(i)) = bust.from_base.get(r as usize) else {
            continue;
        };
        candidates += 1;
        let p = bust.positions[*i as usize];
        let side = (p.z - a.0) * face_dir.0 + (p.y - a.1) * face_dir.1;
        if side > 0.0 {
            removed_face += 1;
        } else {
            inside[*i as usize] = true;
        }
    }
    // One-ring adjacency.
    let mut ring: Vec<Vec<u32>> = vec![Vec::new(); n];
    for t in &bust.triangles {
        for k in 0..3 {
            let (u, v) = (t[k], t[(k + 1) % 3]);
            ring[u as usize].push(v);
            ring[v as usize].push(u);
        }
    }
    for r in &mut ring {
        r.sort_unstable();
        r.dedup();
    }
    // Holes: connected regions of non-scalp vertices with at most MAX_HOLE_VERTICES vertices
    // (the face, ears and body form one large region that stays outside).
    let mut filled = 0;
    let mut region = vec![usize::MAX; n];
    for start in 0..n {
        if inside[start] || region[start] != usize::MAX || ring[start].is_empty() {
            continue;
        }
        let mut members = vec![start];
        region[start] = start;
        let mut k = 0;
        while k < members.len() {
            let v = members[k];
            k += 1;
            for &w in &ring[v] {
                let w = w as usize;
                if !inside[w] && region[w] == usize::MAX {
                    region[w] = start;
                    members.push(w);
                }
            }
        }
        if members.len() <= MAX_HOLE_VERTICES {
            filled += members.len();
            for v in members {
                inside[v] = true;
            }
        }
    }
    let mut pinched = 0;
    let tris = loop {
        let tris = largest_piece(bust, &inside)?;
        // Pinch vertices (two boundary fans meeting at one vertex) are removed from the mask.
        let pinches = pinch_vertices(&tris);
        if pinches.is_empty() {
            break tris;
        }
        pinched += pinches.len();
        for v in pinches {
            inside[v as usize] = false;
        }
    };
    let mut vertices: Vec<u32> = tris.iter().flatten().copied().collect();
    vertices.sort_unstable();
    vertices.dedup();
    let before = inside.iter().filter(|&&x| x).count() + pinched;
    let loops = cut::boundary_loops(&tris)?;
    Ok(Scalp {
        pinched,
        dropped: before - vertices.len() - pinched,
        vertices,
        triangles: tris,
        candidates,
        removed_face,
        filled,
        boundary_loops: loops.len(),
    })
}

/// The bust triangles with three corners in `inside`, largest vertex-connected piece.
fn largest_piece(bust: &Bust, inside: &[bool]) -> Result<Vec<[u32; 3]>, String> {
    let n = bust.positions.len();
    let tris: Vec<[u32; 3]> = bust
        .triangles
        .iter()
        .copied()
        .filter(|t| t.iter().all(|&i| inside[i as usize]))
        .collect();
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    for t in &tris {
        let r0 = find(&mut parent, t[0] as usize);
        for &i in &t[1..] {
            let r = find(&mut parent, i as usize);
            parent[r] = r0;
        }
    }
    let mut size = vec![0usize; n];
    for t in &tris {
        let r = find(&mut parent, t[0] as usize);
        size[r] += 1;
    }
    let root = (0..n)
        .max_by_key(|&r| (size[r], std::cmp::Reverse(r)))
        .filter(|&r| size[r] > 0)
        .ok_or("the scalp mask is empty")?;
    Ok(tris
        .into_iter()
        .filter(|t| find(&mut parent, t[0] as usize) == root)
        .collect())
}

/// Vertices that start two or more boundary edges of the triangle set, sorted.
fn pinch_vertices(tris: &[[u32; 3]]) -> Vec<u32> {
    let mut directed: std::collections::HashSet<(u32, u32)> = Default::default();
    for t in tris {
        for k in 0..3 {
            directed.insert((t[k], t[(k + 1) % 3]));
        }
    }
    let mut starts: std::collections::BTreeMap<u32, usize> = Default::default();
    for &(a, b) in &directed {
        if !directed.contains(&(b, a)) {
            *starts.entry(a).or_default() += 1;
        }
    }
    starts
        .into_iter()
        .filter(|&(_, c)| c > 1)
        .map(|(v, _)| v)
        .collect()
}

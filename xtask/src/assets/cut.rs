//! Cutting a closed, consistently oriented triangle mesh with a plane and capping the cut, so
//! the result is closed again; plus the closedness check used on the bust.
//!
//! The cut keeps the side `n·p ≥ d`. Vertices within `snap` of the plane are moved onto it
//! first (no slivers). Triangles that straddle the plane are clipped (one new vertex per cut
//! edge, shared by both neighbours). The boundary of what is kept is then, by construction, a
//! set of closed polylines in the plane; each is triangulated by ear clipping in 2D
//! (choosing the best-shaped ear at each step), oriented so the cap faces `−n` (out of the kept
//! solid). A boundary loop with negative area in that frame would be a hole in a cross-section
//! (nested loops); we refuse it rather than produce a wrong cap.

use std::collections::{BTreeMap, HashMap, HashSet};

use glam::{DVec2, DVec3};

/// A half-space `n·p ≥ d` (what a cut keeps).
#[derive(Clone, Copy, Debug)]
pub struct HalfSpace {
    /// Unit normal pointing into the kept side.
    pub normal: DVec3,
    /// Offset: the plane is `n·p = d`.
    ///
    /// # Units
    /// Same as the positions.
    pub offset: f64,
}

/// Cuts the mesh `(positions, triangles)` with `keep` and caps every cut loop. New vertices are
/// appended to `positions`; snapped vertices are moved in place. Returns the new triangles
/// (unused vertices are left in `positions`).
pub fn cut_and_cap(
    positions: &mut Vec<DVec3>,
    triangles: &[[u32; 3]],
    keep: HalfSpace,
    snap: f64,
) -> Result<Vec<[u32; 3]>, String> {
    let n = keep.normal;
    let mut s: Vec<f64> = positions.iter().map(|p| n.dot(*p) - keep.offset).collect();
    for (p, si) in positions.iter_mut().zip(s.iter_mut()) {
        if si.abs() < snap {
            *p -= n * *si;
            *si = 0.0;
        }
    }
    let mut edge_vertex: HashMap<(u32, u32), u32> = HashMap::new();
    let mut out = Vec::with_capacity(triangles.len());
    for (fi, t) in triangles.iter().enumerate() {
        let st = t.map(|i| s[i as usize]);
        let pos = st.iter().filter(|&&x| x > 0.0).count();
        let neg = st.iter().filter(|&&x| x < 0.0).count();
        if neg == 0 {
            if pos == 0 {
                return Err(format!(
                    "triangle {fi} lies in the cutting plane; move the plane slightly"
                ));
            }
            out.push(*t);
            continue;
        }
        if pos == 0 {
            continue;
        }
        // Sutherland–Hodgman on one triangle.
        let mut poly: Vec<u32> = Vec::with_capacity(4);
        for k in 0..3 {
            let (i, j) = (t[k], t[(k + 1) % 3]);
            let (si, sj) = (st[k], st[(k + 1) % 3]);
            if si >= 0.0 {
                poly.push(i);
            }
            if (si > 0.0 && sj < 0.0) || (si < 0.0 && sj > 0.0) {
                let key = (i.min(j), i.max(j));
                let v = *edge_vertex.entry(key).or_insert_with(|| {
                    let (a, b) = (key.0 as usize, key.1 as usize);
                    let t = s[a] / (s[a] - s[b]);
                    let p = positions[a] + (positions[b] - positions[a]) * t;
                    // Exactly on the plane (removes the rounding of the interpolation).
                    let p = p - n * (n.dot(p) - keep.offset);
                    positions.push(p);
                    s.push(0.0);
                    (positions.len() - 1) as u32
                });
                poly.push(v);
            }
        }
        match poly.as_slice() {
            [a, b, c] => out.push([*a, *b, *c]),
            [a, b, c, d] => {
                let p = |i: &u32| positions[*i as usize];
                if p(a).distance_squared(p(c)) <= p(b).distance_squared(p(d)) {
                    out.push([*a, *b, *c]);
                    out.push([*a, *c, *d]);
                } else {
                    out.push([*a, *b, *d]);
                    out.push([*b, *c, *d]);
                }
            }
            _ => {
                return Err(format!(
                    "clipping triangle {fi} gave {} corners",
                    poly.len()
                ));
            }
        }
    }
    let caps = cap_loops(positions, &out, keep)?;
    out.extend(caps);
    Ok(out)
}

/// The closed boundary loops of a triangle set, as vertex sequences oriented for capping
/// (each boundary directed edge `a→b` of the surface contributes `b→a` to its loop).
pub fn boundary_loops(triangles: &[[u32; 3]]) -> Result<Vec<Vec<u32>>, String> {
    let mut directed: HashSet<(u32, u32)> = HashSet::with_capacity(triangles.len() * 3);
    for t in triangles {
        for k in 0..3 {
            let e = (t[k], t[(k + 1) % 3]);
            if !directed.insert(e) {
                return Err(format!(
                    "directed edge {e:?} is used twice: the mesh is not consistently oriented"
                ));
            }
        }
    }
    // next[b] = a for every boundary edge a→b (cap loops run against the surface).
    let mut next: BTreeMap<u32, u32> = BTreeMap::new();
    for &(a, b) in &directed {
        if !directed.contains(&(b, a)) && next.insert(b, a).is_some() {
            return Err(format!(
                "vertex {b} starts two boundary edges: the cut touches itself there; move the plane"
            ));
        }
    }
    let mut loops = Vec::new();
    let mut visited: HashSet<u32> = HashSet::new();
    for &start in next.keys() {
        if visited.contains(&start) {
            continue;
        }
        let mut lp = vec![start];
        visited.insert(start);
        let mut v = next[&start];
        while v != start {
            if !visited.insert(v) {
                return Err(format!("boundary loop through vertex {v} does not close"));
            }
            lp.push(v);
            v = *next
                .get(&v)
                .ok_or_else(|| format!("boundary is open at vertex {v}"))?;
        }
        loops.push(lp);
    }
    Ok(loops)
}

fn cap_loops(
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    keep: HalfSpace,
) -> Result<Vec<[u32; 3]>, String> {
    let n = keep.normal;
    // 2D frame with u × v = −n: the cap (outward normal −n) is counter-clockwise in it.
    let helper = if n.x.abs() < 0.9 { DVec3::X } else { DVec3::Y };
    let u = helper.cross(n).normalize();
    let v = (-n).cross(u);
    let mut caps = Vec::new();
    for lp in boundary_loops(triangles)? {
        for &i in &lp {
            let off = n.dot(positions[i as usize]) - keep.offset;
            if off.abs() > 1e-9 {
                return Err(format!(
                    "boundary vertex {i} is {off} off the cutting plane: the input mesh was not closed"
                ));
            }
        }
        let pts: Vec<DVec2> = lp
            .iter()
            .map(|&i| {
                let p = positions[i as usize];
                DVec2::new(p.dot(u), p.dot(v))
            })
            .collect();
        if signed_area(&pts) <= 0.0 {
            return Err(format!(
                "a cut loop of {} vertices runs clockwise (a hole in the cross-section); \
                 nested loops are not supported, move the plane",
                lp.len()
            ));
        }
        for [a, b, c] in ear_clip(&pts)? {
            caps.push([lp[a], lp[b], lp[c]]);
        }
    }
    Ok(caps)
}

/// The signed area of a closed polygon (positive when counter-clockwise).
pub fn signed_area(p: &[DVec2]) -> f64 {
    let mut a = 0.0;
    for i in 0..p.len() {
        let (q, r) = (p[i], p[(i + 1) % p.len()]);
        a += q.perp_dot(r);
    }
    0.5 * a
}

/// Triangulates a simple counter-clockwise polygon by ear clipping, taking at each step the
/// valid ear with the best shape (`4√3·area / Σ edge²`, 1 for equilateral). Returns index
/// triples into `p`, counter-clockwise. O(n³); fine for cross-sections of a few hundred
/// vertices.
pub fn ear_clip(p: &[DVec2]) -> Result<Vec<[usize; 3]>, String> {
    if p.len() < 3 {
        return Err(format!(
            "cannot triangulate a polygon of {} vertices",
            p.len()
        ));
    }
    let (lo, hi) = p.iter().fold(
        (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
        |(lo, hi), q| (lo.min(*q), hi.max(*q)),
    );
    let min_area2 = 1e-14 * (hi - lo).length_squared();
    let mut idx: Vec<usize> = (0..p.len()).collect();
    let mut tris = Vec::with_capacity(p.len() - 2);
    while idx.len() > 3 {
        let m = idx.len();
        let mut best: Option<(f64, usize)> = None;
        for k in 0..m {
            let (i, j, l) = (idx[(k + m - 1) % m], idx[k], idx[(k + 1) % m]);
            let (a, b, c) = (p[i], p[j], p[l]);
            let area2 = (b - a).perp_dot(c - a);
            if area2 <= min_area2 {
                continue;
            }
            let blocked = idx
                .iter()
                .any(|&q| q != i && q != j && q != l && point_in_triangle(p[q], a, b, c));
            if blocked {
                continue;
            }
            let e2 = (b - a).length_squared() + (c - b).length_squared() + (a - c).length_squared();
            let quality = 2.0 * 3f64.sqrt() * area2 / e2;
            if best.is_none_or(|(bq, _)| quality > bq) {
                best = Some((quality, k));
            }
        }
        let (_, k) = best.ok_or_else(|| {
            format!("ear clipping found no ear with {m} vertices left: the polygon is not simple")
        })?;
        tris.push([idx[(k + m - 1) % m], idx[k], idx[(k + 1) % m]]);
        idx.remove(k);
    }
    let (a, b, c) = (p[idx[0]], p[idx[1]], p[idx[2]]);
    if (b - a).perp_dot(c - a) <= min_area2 {
        return Err("ear clipping ended on a degenerate triangle".into());
    }
    tris.push([idx[0], idx[1], idx[2]]);
    Ok(tris)
}

/// Closed-or-on-boundary test of `q` against the counter-clockwise triangle `abc`.
fn point_in_triangle(q: DVec2, a: DVec2, b: DVec2, c: DVec2) -> bool {
    (b - a).perp_dot(q - a) >= 0.0
        && (c - b).perp_dot(q - b) >= 0.0
        && (a - c).perp_dot(q - c) >= 0.0
}

/// What the closedness check found.
#[derive(Debug, Clone, PartialEq)]
pub struct Closedness {
    /// Distinct undirected edges.
    pub edges: usize,
    /// Edges used by exactly one face.
    pub boundary_edges: usize,
    /// Edges used by three or more faces.
    pub non_manifold_edges: usize,
    /// Edges whose two faces traverse them in the same direction (inconsistent winding).
    pub misoriented_edges: usize,
    /// Connected components (through shared edges).
    pub components: usize,
    /// `V − E + F` over the vertices used by faces (2 for one closed genus-0 surface).
    pub euler_characteristic: i64,
    /// Signed volume `Σ a·(b×c)/6` (positive: outward normals).
    ///
    /// # Units
    /// Cubed position units.
    pub volume: f64,
}

impl Closedness {
    /// Watertight: every edge shared by exactly two faces, consistently oriented.
    pub fn is_watertight(&self) -> bool {
        self.boundary_edges == 0 && self.non_manifold_edges == 0 && self.misoriented_edges == 0
    }
}

/// Edge-sharing statistics of a triangle mesh (see [`Closedness`]).
pub fn closedness(positions: &[DVec3], triangles: &[[u32; 3]]) -> Closedness {
    let mut uses: HashMap<(u32, u32), (u32, u32)> = HashMap::new(); // (forward, backward)
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            let e = uses.entry((a.min(b), a.max(b))).or_default();
            if a < b {
                e.0 += 1;
            } else {
                e.1 += 1;
            }
        }
    }
    let mut c = Closedness {
        edges: uses.len(),
        boundary_edges: 0,
        non_manifold_edges: 0,
        misoriented_edges: 0,
        components: 0,
        euler_characteristic: 0,
        volume: 0.0,
    };
    for &(f, b) in uses.values() {
        match f + b {
            1 => c.boundary_edges += 1,
            2 if f != 1 => c.misoriented_edges += 1,
            2 => {}
            _ => c.non_manifold_edges += 1,
        }
    }
    // Components by union-find over vertices of faces.
    let n = positions.len();
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    let mut used = vec![false; n];
    for t in triangles {
        for &i in t {
            used[i as usize] = true;
        }
        let r0 = find(&mut parent, t[0] as usize);
        for &i in &t[1..] {
            let r = find(&mut parent, i as usize);
            parent[r] = r0;
        }
    }
    let vcount = used.iter().filter(|&&u| u).count();
    c.components = (0..n)
        .filter(|&i| used[i] && find(&mut parent, i) == i)
        .count();
    c.euler_characteristic = vcount as i64 - c.edges as i64 + triangles.len() as i64;
    c.volume = triangles
        .iter()
        .map(|t| {
            let [a, b, d] = t.map(|i| positions[i as usize]);
            a.dot(b.cross(d)) / 6.0
        })
        .sum();
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A closed, outward-oriented axis-aligned box `[-1,1]³` split into 12 triangles.
    fn cube() -> (Vec<DVec3>, Vec<[u32; 3]>) {
        let p: Vec<DVec3> = (0..8)
            .map(|i| {
                DVec3::new(
                    if i & 1 == 0 { -1.0 } else { 1.0 },
                    if i & 2 == 0 { -1.0 } else { 1.0 },
                    if i & 4 == 0 { -1.0 } else { 1.0 },
                )
            })
            .collect();
        let quads = [
            [0, 2, 3, 1], // z = -1
            [4, 5, 7, 6], // z = +1
            [0, 1, 5, 4], // y = -1
            [2, 6, 7, 3], // y = +1
            [0, 4, 6, 2], // x = -1
            [1, 3, 7, 5], // x = +1
        ];
        let t = quads
            .iter()
            .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
            .collect();
        (p, t)
    }

    #[test]
    fn cube_is_closed_with_volume_8() {
        let (p, t) = cube();
        let c = closedness(&p, &t);
        assert!(c.is_watertight(), "{c:?}");
        assert_eq!(c.components, 1);
        assert_eq!(c.euler_characteristic, 2);
        assert!((c.volume - 8.0).abs() < 1e-12);
    }

    #[test]
    fn oblique_cut_of_a_cube_is_watertight_with_the_right_volume() {
        let (mut p, t) = cube();
        // Keep y ≥ 0.25 (volume 2·2·0.75 = 3), then x + z ≤ 1 (removes a corner prism).
        let t = cut_and_cap(
            &mut p,
            &t,
            HalfSpace {
                normal: DVec3::Y,
                offset: 0.25,
            },
            1e-9,
        )
        .unwrap();
        let c = closedness(&p, &t);
        assert!(c.is_watertight(), "{c:?}");
        assert!((c.volume - 3.0).abs() < 1e-12, "{}", c.volume);
        let nrm = DVec3::new(-1.0, 0.0, -1.0).normalize();
        let t = cut_and_cap(
            &mut p,
            &t,
            HalfSpace {
                normal: nrm,
                offset: -1.0 / 2f64.sqrt(),
            },
            1e-9,
        )
        .unwrap();
        let c = closedness(&p, &t);
        assert!(c.is_watertight(), "{c:?}");
        assert_eq!(c.components, 1);
        assert_eq!(c.euler_characteristic, 2);
        // Removed: the part of the slab with x + z > 1: a prism with right-triangle section
        // of legs 1 and 1 (area 0.5), height 0.75.
        assert!(
            (c.volume - (3.0 - 0.5 * 0.75)).abs() < 1e-12,
            "{}",
            c.volume
        );
    }

    #[test]
    fn cut_through_vertices_snaps_without_slivers() {
        let (mut p, t) = cube();
        // The plane z = -1 + 1e-12 passes (numerically) through four vertices.
        let t = cut_and_cap(
            &mut p,
            &t,
            HalfSpace {
                normal: DVec3::X,
                offset: 1.0 - 1e-12,
            },
            1e-9,
        );
        // Everything except the face x = 1 itself is removed: that face lies in the plane.
        assert!(t.is_err());
        let (mut p, t0) = cube();
        let t = cut_and_cap(
            &mut p,
            &t0,
            HalfSpace {
                normal: DVec3::new(1.0, 1.0, 0.0).normalize(),
                offset: 1e-12,
            },
            1e-9,
        )
        .unwrap();
        let c = closedness(&p, &t);
        assert!(c.is_watertight(), "{c:?}");
        assert!((c.volume - 4.0).abs() < 1e-9, "{}", c.volume);
    }

    #[test]
    fn ear_clipping_a_concave_polygon_covers_its_area() {
        // A "U" shape (concave), counter-clockwise.
        let p: Vec<DVec2> = [
            (0.0, 0.0),
            (3.0, 0.0),
            (3.0, 3.0),
            (2.0, 3.0),
            (2.0, 1.0),
            (1.0, 1.0),
            (1.0, 3.0),
            (0.0, 3.0),
        ]
        .iter()
        .map(|&(x, y)| DVec2::new(x, y))
        .collect();
        let tris = ear_clip(&p).unwrap();
        assert_eq!(tris.len(), p.len() - 2);
        let total: f64 = tris
            .iter()
            .map(|&[a, b, c]| 0.5 * (p[b] - p[a]).perp_dot(p[c] - p[a]))
            .inspect(|&a| assert!(a > 0.0))
            .sum();
        assert!((total - signed_area(&p)).abs() < 1e-12);
        assert!((total - 7.0).abs() < 1e-12);
    }

    #[test]
    fn clockwise_loops_and_open_meshes_are_refused() {
        let (p, t) = cube();
        // Remove one triangle: the boundary is a triangle loop, but the input is not closed,
        // so cutting leaves a boundary off the plane.
        let mut p = p;
        let open: Vec<[u32; 3]> = t[1..].to_vec();
        let r = cut_and_cap(
            &mut p,
            &open,
            HalfSpace {
                normal: DVec3::Y,
                offset: 0.5,
            },
            1e-9,
        );
        assert!(r.is_err());
        let cw: Vec<DVec2> = [(0.0, 0.0), (0.0, 1.0), (1.0, 0.0)]
            .iter()
            .map(|&(x, y)| DVec2::new(x, y))
            .collect();
        assert!(ear_clip(&cw).is_err());
    }
}

//! Region labelling on the hair mesh's vertex graph: constrained groups, gathering regions,
//! their interfaces, and flood-fill cleanup.
//!
//! Definitions (documented choices; the paper describes them in words only):
//!
//! - **Scalp**: the vertices flagged as scalp (from the aligned bust); they always win.
//! - **Constrained**: the voted (or detected) vertices, cleaned: connected components with fewer
//!   than `min_constrained_vertex_fraction · V` vertices are removed, and *holes* (connected
//!   components of non-constrained, non-scalp vertices all of whose neighbours are constrained,
//!   with at most `max_hole_fraction · V` vertices) are filled. Each remaining component is one
//!   group, numbered by decreasing size.
//! - **Gathering** of group `g`: the non-scalp, non-constrained vertices reached by a
//!   geodesic (Dijkstra) flood from all constrained groups at once over mesh edges that do **not
//!   cross a parting barrier**, through *allowed* vertices only; a vertex joins the group whose
//!   front reaches it first (geodesic distance over edges). The stage disallows *hanging* hair:
//!   hair below the lowest tie (the lowest of the groups' median rim heights) that continues,
//!   below the tie, into hair outside the scalp's footprint reaching
//!   `loose_seed_min_scalp_distance` from the scalp (see `partition`'s gathering domain).
//!   [`label_regions_within`] can also let a flood from loose seeds compete (`loose_delay`);
//!   the stage does not.
//!   So gathering is the surface between the partings / hairline / loose hair and its tie.
//!   Cleanup: only the largest connected piece of each gathering region stays gathering (the
//!   rest becomes loose), then loose islands it encloses are filled, so each gathering region
//!   is one piece without holes (bounded by its interface and its outer edge).
//! - **Loose**: everything else.
//! - **Interface** of group `g`: the constrained vertices of `g` with a neighbour in gathering
//!   `g` (or, without gathering, in any non-constrained non-scalp vertex), ascending.

use std::collections::VecDeque;

use hair_mesh::topology::Csr;

use crate::barrier::BarrierSet;
use crate::region::Region;

/// Connected components of the vertices where `mask` holds; returns per-vertex component id
/// (`u32::MAX` outside the mask) and component sizes.
pub fn masked_components(nbr: &Csr, mask: &[bool]) -> (Vec<u32>, Vec<usize>) {
    let n = mask.len();
    let mut comp = vec![u32::MAX; n];
    let mut sizes = Vec::new();
    let mut queue = VecDeque::new();
    for s in 0..n {
        if !mask[s] || comp[s] != u32::MAX {
            continue;
        }
        let id = sizes.len() as u32;
        comp[s] = id;
        queue.push_back(s as u32);
        let mut size = 0;
        while let Some(u) = queue.pop_front() {
            size += 1;
            for &v in nbr.row(u as usize) {
                if mask[v as usize] && comp[v as usize] == u32::MAX {
                    comp[v as usize] = id;
                    queue.push_back(v);
                }
            }
        }
        sizes.push(size);
    }
    (comp, sizes)
}

/// Fills holes of `inside`: components of `candidate && !inside` vertices whose every neighbour
/// outside the component is `inside`, with at most `max_size` vertices. Returns the number of
/// vertices filled.
pub fn fill_holes(nbr: &Csr, inside: &mut [bool], candidate: &[bool], max_size: usize) -> usize {
    let mask: Vec<bool> = (0..inside.len())
        .map(|v| candidate[v] && !inside[v])
        .collect();
    let (comp, sizes) = masked_components(nbr, &mask);
    // Enclosed: touches `inside` and nothing else outside itself (an isolated piece of a soup,
    // touching nothing, is not a hole).
    let mut enclosed = vec![true; sizes.len()];
    let mut touches = vec![false; sizes.len()];
    for v in 0..inside.len() {
        let c = comp[v];
        if c == u32::MAX {
            continue;
        }
        for &u in nbr.row(v) {
            if inside[u as usize] {
                touches[c as usize] = true;
            } else if comp[u as usize] != c {
                enclosed[c as usize] = false;
            }
        }
    }
    for (e, t) in enclosed.iter_mut().zip(&touches) {
        *e &= *t;
    }
    let mut filled = 0;
    for v in 0..inside.len() {
        let c = comp[v];
        if c != u32::MAX && enclosed[c as usize] && sizes[c as usize] <= max_size {
            inside[v] = true;
            filled += 1;
        }
    }
    filled
}

/// Cleans constrained flags and numbers the groups (see the module docs). Returns per-vertex
/// group (`u32::MAX` = not constrained), the group count, and (removed, filled) vertex counts.
pub fn constrained_groups(
    nbr: &Csr,
    constrained: &[bool],
    scalp: &[bool],
    min_size: usize,
    max_hole: usize,
) -> (Vec<u32>, u32, usize, usize) {
    let n = constrained.len();
    let mut flags: Vec<bool> = (0..n).map(|v| constrained[v] && !scalp[v]).collect();
    let (comp, sizes) = masked_components(nbr, &flags);
    let mut removed = 0;
    for v in 0..n {
        if comp[v] != u32::MAX && sizes[comp[v] as usize] < min_size {
            flags[v] = false;
            removed += 1;
        }
    }
    let candidate: Vec<bool> = scalp.iter().map(|s| !s).collect();
    let filled = fill_holes(nbr, &mut flags, &candidate, max_hole);
    let (comp, sizes) = masked_components(nbr, &flags);
    let mut order: Vec<usize> = (0..sizes.len()).collect();
    order.sort_by_key(|&c| std::cmp::Reverse(sizes[c]));
    let mut rank = vec![0u32; sizes.len()];
    for (r, &c) in order.iter().enumerate() {
        rank[c] = r as u32;
    }
    let groups = comp
        .iter()
        .map(|&c| {
            if c == u32::MAX {
                u32::MAX
            } else {
                rank[c as usize]
            }
        })
        .collect();
    (groups, sizes.len() as u32, removed, filled)
}

/// Owner id of the loose flood in [`label_regions_within`].
const LOOSE_OWNER: u32 = u32::MAX - 1;

/// Labels every vertex (see the module docs) and returns the regions and the interfaces.
///
/// `allowed[v]` (shape `[vertices]`): `v` may become gathering. `loose_seeds[v]` (shape
/// `[vertices]`): `v` is hanging loose hair whose flood competes with the gathering flood over
/// the allowed vertices: geodesic (Dijkstra over edge lengths) fronts from both at once, the
/// gathering front from distance 0 at the constrained vertices, the loose front from
/// `loose_delay` at the seeds, over edges that do not cross a barrier; a vertex goes to the
/// front that reaches it first. So gathering ends where a parting, the hairline (the end of
/// `allowed`) or the loose hair stops it.
///
/// # Units
/// `loose_delay` in metres.
#[allow(clippy::too_many_arguments)]
pub fn label_regions_within(
    nbr: &Csr,
    positions: &[glam::Vec3],
    scalp: &[bool],
    groups: &[u32],
    n_groups: u32,
    barriers: &BarrierSet,
    max_hole: usize,
    allowed: &[bool],
    loose_seeds: &[bool],
    loose_delay: f32,
) -> (Vec<Region>, Vec<(u32, Vec<u32>)>) {
    let n = scalp.len();
    let mut region: Vec<Region> = (0..n)
        .map(|v| {
            if scalp[v] {
                Region::Scalp
            } else if groups[v] != u32::MAX {
                Region::Constrained { group: groups[v] }
            } else {
                Region::Loose
            }
        })
        .collect();
    // Multi-source geodesic flood of gathering (and of hanging loose hair), blocked by barriers.
    // Keys: (distance bits, owner); non-negative f32 bits order like the floats.
    let mut owner = vec![u32::MAX; n];
    let mut dist = vec![f32::INFINITY; n];
    let mut heap = std::collections::BinaryHeap::new();
    for v in 0..n {
        if scalp[v] {
            continue;
        }
        let (o, d) = if groups[v] != u32::MAX {
            (groups[v], 0.0f32)
        } else if loose_seeds[v] {
            (LOOSE_OWNER, loose_delay.max(0.0))
        } else {
            continue;
        };
        dist[v] = d;
        owner[v] = o;
        heap.push(std::cmp::Reverse((d.to_bits(), o, v as u32)));
    }
    let mut done = vec![false; n];
    while let Some(std::cmp::Reverse((dbits, o, u))) = heap.pop() {
        let ui = u as usize;
        if done[ui] || f32::from_bits(dbits) > dist[ui] || owner[ui] != o {
            continue;
        }
        done[ui] = true;
        for &v in nbr.row(ui) {
            let vi = v as usize;
            if done[vi] || scalp[vi] || groups[vi] != u32::MAX || loose_seeds[vi] || !allowed[vi] {
                continue;
            }
            let nd = dist[ui] + positions[ui].distance(positions[vi]);
            if nd >= dist[vi] {
                continue;
            }
            if barriers.crosses(positions[ui], positions[vi]) {
                continue;
            }
            dist[vi] = nd;
            owner[vi] = o;
            heap.push(std::cmp::Reverse((nd.to_bits(), o, v)));
        }
    }
    for v in 0..n {
        if !scalp[v] && groups[v] == u32::MAX && owner[v] != u32::MAX && owner[v] != LOOSE_OWNER {
            region[v] = Region::Gathering { group: owner[v] };
        }
    }
    // One piece per gathering region: smaller pieces (reached only through the constrained
    // region, around a barrier's end) become loose.
    for g in 0..n_groups {
        let mask: Vec<bool> = region
            .iter()
            .map(|r| *r == Region::Gathering { group: g })
            .collect();
        let (comp, sizes) = masked_components(nbr, &mask);
        if sizes.len() > 1 {
            let keep = (0..sizes.len())
                .max_by_key(|&c| sizes[c])
                .expect("several pieces") as u32;
            for v in 0..n {
                if comp[v] != u32::MAX && comp[v] != keep {
                    region[v] = Region::Loose;
                }
            }
        }
    }
    // Fill loose islands inside each gathering region.
    for g in 0..n_groups {
        let mut inside: Vec<bool> = region.iter().map(|r| r.group() == Some(g)).collect();
        let candidate: Vec<bool> = region.iter().map(|r| *r == Region::Loose).collect();
        if fill_holes(nbr, &mut inside, &candidate, max_hole) > 0 {
            for v in 0..n {
                if inside[v] && region[v] == Region::Loose {
                    region[v] = Region::Gathering { group: g };
                }
            }
        }
    }
    let mut interfaces = Vec::with_capacity(n_groups as usize);
    for g in 0..n_groups {
        let has_gathering = region.contains(&Region::Gathering { group: g });
        let iface: Vec<u32> = (0..n as u32)
            .filter(|&v| region[v as usize] == Region::Constrained { group: g })
            .filter(|&v| {
                nbr.row(v as usize)
                    .iter()
                    .any(|&u| match region[u as usize] {
                        Region::Gathering { group } => group == g,
                        Region::Loose => !has_gathering,
                        _ => false,
                    })
            })
            .collect();
        interfaces.push((g, iface));
    }
    (region, interfaces)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;
    use hair_mesh::primitives::grid;
    use hair_mesh::topology::vertex_neighbors;

    #[test]
    fn groups_holes_gathering_and_interface_on_a_grid() {
        // 21×21 vertex grid over [-0.1, 0.1]² (z = 0); constrained square in one corner with a
        // one-vertex hole and a speck; a barrier wall x = 0.0 through the grid.
        let mesh = grid(0.2, 0.2, 20, 20);
        let nbr = vertex_neighbors(&mesh);
        let p: Vec<Vec3> = mesh
            .positions()
            .iter()
            .map(|q| *q - Vec3::new(0.1, 0.1, 0.0))
            .collect();
        let p = &p[..];
        let n = p.len();
        assert_eq!(n, 441);
        let mut c = vec![false; n];
        for (v, q) in p.iter().enumerate() {
            if q.x > 0.05 && q.y > 0.05 {
                c[v] = true;
            }
        }
        let hole = p
            .iter()
            .position(|q| (q.x - 0.08).abs() < 1e-4 && (q.y - 0.08).abs() < 1e-4)
            .unwrap();
        c[hole] = false;
        let speck = p
            .iter()
            .position(|q| (q.x + 0.08).abs() < 1e-4 && (q.y + 0.08).abs() < 1e-4)
            .unwrap();
        c[speck] = true;
        let scalp = vec![false; n];
        let (groups, ng, removed, filled) = constrained_groups(&nbr, &c, &scalp, 3, 10);
        assert_eq!((ng, removed, filled), (1, 1, 1));
        assert_eq!(groups[hole], 0);
        assert_eq!(groups[speck], u32::MAX);
        let wall = BarrierSet::new(crate::barrier::strip_triangles(
            &[Vec3::new(-0.001, -0.2, 0.05), Vec3::new(-0.001, 0.2, 0.05)],
            &[
                Vec3::new(-0.001, -0.2, -0.05),
                Vec3::new(-0.001, 0.2, -0.05),
            ],
        ));
        // Every non-scalp vertex may be gathering; no hanging hair competes.
        let (all, none) = (vec![true; p.len()], vec![false; p.len()]);
        let (region, ifaces) =
            label_regions_within(&nbr, p, &scalp, &groups, ng, &wall, 10, &all, &none, 0.0);
        for (v, q) in p.iter().enumerate() {
            let r = region[v];
            if q.x > 0.05 && q.y > 0.05 {
                assert_eq!(r, Region::Constrained { group: 0 });
            } else if q.x > -0.0005 {
                assert_eq!(r, Region::Gathering { group: 0 }, "{q}");
            } else {
                assert_eq!(r, Region::Loose, "{q}");
            }
        }
        // Interface: the constrained square's boundary vertices facing the gathering side.
        assert_eq!(ifaces.len(), 1);
        let iface = &ifaces[0].1;
        assert!(
            iface
                .iter()
                .all(|&v| p[v as usize].x < 0.065 || p[v as usize].y < 0.065)
        );
        let k = (groups.iter().filter(|&&g| g == 0).count() as f64).sqrt() as usize;
        assert!(k == 5 || k == 6, "{k}");
        assert_eq!(iface.len(), 2 * k - 1);
    }
}

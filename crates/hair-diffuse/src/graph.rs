//! The hybrid sample graph (paper §"Data Structure").
//!
//! Nodes are the surface samples `V^surface` followed by the volume samples `S^Ω`
//! (`S^total = S^Ω ∪ V^surface`); edges are the symmetrised k-nearest-neighbour relation,
//! pruned by the caller's [`EdgeFilter`]: edges that cross a parting barrier, and edges whose
//! midpoint lies outside Ω (so a ponytail does not couple to the hair behind it), are removed.
//! Stored as CSR with sorted neighbour lists.

use glam::Vec3;
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rayon::prelude::*;
use std::num::NonZero;

use crate::DiffuseError;

/// Default number of nearest neighbours per node (docs/design.md §3).
pub const DEFAULT_K: usize = 12;

/// Options of [`build_graph`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
#[non_exhaustive]
pub struct GraphOptions {
    /// Nearest neighbours per node before symmetrisation (default [`DEFAULT_K`]).
    pub k: usize,
}

impl Default for GraphOptions {
    fn default() -> Self {
        GraphOptions { k: DEFAULT_K }
    }
}

impl GraphOptions {
    /// Sets `k`.
    pub fn with_k(mut self, k: usize) -> Self {
        self.k = k;
        self
    }
}

/// Decides which candidate kNN edges survive. Both methods default to keeping the edge.
pub trait EdgeFilter: Sync {
    /// True when the segment `p–q` crosses a semantic barrier (a parting quad strip).
    fn crosses_barrier(&self, _p: Vec3, _q: Vec3) -> bool {
        false
    }
    /// True when the point lies inside the hair volume Ω.
    fn inside_volume(&self, _p: Vec3) -> bool {
        true
    }
}

/// Keeps every edge.
#[derive(Clone, Copy, Debug, Default)]
pub struct KeepAll;
impl EdgeFilter for KeepAll {}

/// What [`build_graph`] removed.
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct GraphStats {
    /// Undirected edges of the symmetrised kNN graph before pruning.
    pub candidate_edges: usize,
    /// Edges removed because they cross a barrier.
    pub cut_by_barrier: usize,
    /// Edges removed because their midpoint lies outside Ω.
    pub cut_outside: usize,
    /// Undirected edges kept.
    pub edges: usize,
}

/// The pruned kNN graph over surface nodes (first) and volume nodes (after them).
#[derive(Clone, Debug)]
pub struct SampleGraph {
    positions: Vec<Vec3>,
    surface_count: usize,
    offsets: Vec<u32>,
    neighbors: Vec<u32>,
    stats: GraphStats,
}

impl SampleGraph {
    /// All node positions (metres): `[0, surface_count)` are surface nodes, the rest volume.
    pub fn positions(&self) -> &[Vec3] {
        &self.positions
    }
    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.positions.len()
    }
    /// True when the graph has no nodes.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }
    /// Number of surface nodes (they are the first `surface_count` nodes).
    pub fn surface_count(&self) -> usize {
        self.surface_count
    }
    /// True when node `i` is a surface node.
    pub fn is_surface(&self, i: usize) -> bool {
        i < self.surface_count
    }
    /// Sorted neighbours of node `i`.
    pub fn neighbors(&self, i: usize) -> &[u32] {
        &self.neighbors[self.offsets[i] as usize..self.offsets[i + 1] as usize]
    }
    /// CSR offsets (len = nodes + 1) and neighbour indices.
    pub fn csr(&self) -> (&[u32], &[u32]) {
        (&self.offsets, &self.neighbors)
    }
    /// Number of undirected edges.
    pub fn edge_count(&self) -> usize {
        self.neighbors.len() / 2
    }
    /// What the builder pruned.
    pub fn stats(&self) -> &GraphStats {
        &self.stats
    }
    /// Iterator over undirected edges `(i, j)` with `i < j`.
    pub fn edges(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        (0..self.len()).flat_map(move |i| {
            self.neighbors(i)
                .iter()
                .filter(move |&&j| (j as usize) > i)
                .map(move |&j| (i, j as usize))
        })
    }

    /// Builds a graph from explicit undirected edges (for tests and callers with their own
    /// connectivity). Duplicate edges and self-loops are dropped.
    pub fn from_edges(
        positions: Vec<Vec3>,
        surface_count: usize,
        edges: &[(u32, u32)],
    ) -> Result<SampleGraph, DiffuseError> {
        let n = positions.len();
        if surface_count > n {
            return Err(DiffuseError::InvalidInput(format!(
                "surface_count {surface_count} exceeds the node count {n}"
            )));
        }
        let mut pairs: Vec<(u32, u32)> = Vec::with_capacity(edges.len());
        for &(a, b) in edges {
            if a as usize >= n || b as usize >= n {
                return Err(DiffuseError::InvalidInput(format!(
                    "edge ({a}, {b}) references a node outside 0..{n}"
                )));
            }
            if a != b {
                pairs.push((a.min(b), a.max(b)));
            }
        }
        pairs.sort_unstable();
        pairs.dedup();
        let edges = pairs.len();
        Ok(Self::from_sorted_pairs(
            positions,
            surface_count,
            &pairs,
            GraphStats {
                candidate_edges: edges,
                edges,
                ..Default::default()
            },
        ))
    }

    fn from_sorted_pairs(
        positions: Vec<Vec3>,
        surface_count: usize,
        pairs: &[(u32, u32)],
        stats: GraphStats,
    ) -> SampleGraph {
        let n = positions.len();
        let mut degree = vec![0u32; n + 1];
        for &(a, b) in pairs {
            degree[a as usize + 1] += 1;
            degree[b as usize + 1] += 1;
        }
        for i in 0..n {
            degree[i + 1] += degree[i];
        }
        let offsets = degree;
        let mut fill = offsets.clone();
        let mut neighbors = vec![0u32; pairs.len() * 2];
        // Pairs are sorted by (a, b), so node x first receives its smaller neighbours (from
        // the pairs (a, x), a < x, in increasing a) and then its larger ones (from the pairs
        // (x, b), in increasing b): every list comes out sorted without a sort.
        for &(a, b) in pairs {
            neighbors[fill[a as usize] as usize] = b;
            fill[a as usize] += 1;
            neighbors[fill[b as usize] as usize] = a;
            fill[b as usize] += 1;
        }
        debug_assert!((0..n).all(|i| {
            neighbors[offsets[i] as usize..offsets[i + 1] as usize].is_sorted_by(|a, b| a < b)
        }));
        SampleGraph {
            positions,
            surface_count,
            offsets,
            neighbors,
            stats,
        }
    }
}

/// Builds the symmetrised kNN graph over `surface` followed by `volume` nodes and prunes it
/// with `filter` (barrier crossings, midpoints outside Ω).
///
/// Node `i < surface.len()` is `surface[i]`; node `surface.len() + j` is `volume[j]`.
/// Deterministic for given inputs (independent of the thread count).
pub fn build_graph(
    surface: &[Vec3],
    volume: &[Vec3],
    opts: &GraphOptions,
    filter: &dyn EdgeFilter,
) -> Result<SampleGraph, DiffuseError> {
    let positions: Vec<Vec3> = surface.iter().chain(volume).copied().collect();
    let n = positions.len();
    if n < 2 {
        return Err(DiffuseError::InvalidInput(format!(
            "the sample graph needs at least 2 nodes, got {n}"
        )));
    }
    if let Some(i) = positions.iter().position(|p| !p.is_finite()) {
        return Err(DiffuseError::InvalidInput(format!(
            "sample {i} has a non-finite position"
        )));
    }
    let k = opts.k.clamp(1, n - 1);
    let points: Vec<[f32; 3]> = positions.iter().map(|p| p.to_array()).collect();
    let tree = ImmutableKdTree::<f32, 3>::new_from_slice(&points)
        .map_err(|e| DiffuseError::Internal(format!("kd-tree build failed: {e:?}")))?;
    let kk = NonZero::new(k + 1).expect("k + 1 >= 2");
    // Queries run in Morton order (neighbouring queries touch the same tree leaves, which
    // keeps them in cache); chunk c of the flat buffer holds the k neighbours of node
    // order[c]. The pairs are sorted afterwards, so the result does not depend on the order or
    // the thread count.
    let order = morton_order(&positions);
    // Unsorted results (the order within a node's list does not matter) and one reusable
    // query stack per worker; each found neighbour j of node i is written straight as the
    // undirected pair `min << 32 | max` (u64::MAX where a node has fewer than k).
    let mut keys = vec![u64::MAX; n * k];
    keys.par_chunks_mut(k)
        .zip(order.par_iter())
        .with_min_len(256)
        .for_each_init(
            || tree.create_scratch::<SquaredEuclidean<f32>>(),
            |scratch, (out, &i)| {
                let found = tree
                    .query(&points[i as usize])
                    .nearest_n::<SquaredEuclidean<f32>>(kk)
                    .unsorted()
                    .with_scratch(scratch)
                    .execute();
                let mut w = 0;
                for r in found {
                    let j = r.item;
                    if j != i && w < k {
                        out[w] = (u64::from(i.min(j)) << 32) | u64::from(i.max(j));
                        w += 1;
                    }
                }
            },
        );
    drop(order);
    keys.par_sort_unstable();
    keys.dedup();
    if keys.last() == Some(&u64::MAX) {
        keys.pop();
    }
    let pairs: Vec<(u32, u32)> = keys
        .par_iter()
        .map(|&key| ((key >> 32) as u32, key as u32))
        .collect();
    drop(keys);
    let candidate_edges = pairs.len();
    // 0 = keep, 1 = barrier, 2 = outside.
    let verdict: Vec<u8> = pairs
        .par_iter()
        .map(|&(a, b)| {
            let (p, q) = (positions[a as usize], positions[b as usize]);
            if filter.crosses_barrier(p, q) {
                1
            } else if !filter.inside_volume(0.5 * (p + q)) {
                2
            } else {
                0
            }
        })
        .collect();
    let cut_by_barrier = verdict.iter().filter(|&&v| v == 1).count();
    let cut_outside = verdict.iter().filter(|&&v| v == 2).count();
    let kept: Vec<(u32, u32)> = pairs
        .iter()
        .zip(&verdict)
        .filter(|(_, v)| **v == 0)
        .map(|(p, _)| *p)
        .collect();
    let stats = GraphStats {
        candidate_edges,
        cut_by_barrier,
        cut_outside,
        edges: kept.len(),
    };
    Ok(SampleGraph::from_sorted_pairs(
        positions,
        surface.len(),
        &kept,
        stats,
    ))
}

/// Node indices sorted by the Morton code of their position (10 bits per axis in the
/// bounding box), ties by index.
pub(crate) fn morton_order(positions: &[Vec3]) -> Vec<u32> {
    let (lo, hi) = positions.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    );
    let scale = 1023.0 / (hi - lo).max_element().max(1e-12);
    let spread = |v: u32| -> u64 {
        let mut x = u64::from(v & 0x3ff);
        x = (x | (x << 16)) & 0x0300_00ff;
        x = (x | (x << 8)) & 0x0300_f00f;
        x = (x | (x << 4)) & 0x030c_30c3;
        (x | (x << 2)) & 0x0924_9249
    };
    let mut keyed: Vec<(u64, u32)> = positions
        .par_iter()
        .enumerate()
        .map(|(i, p)| {
            let q = ((*p - lo) * scale)
                .to_array()
                .map(|c| c.clamp(0.0, 1023.0) as u32);
            (
                spread(q[0]) | (spread(q[1]) << 1) | (spread(q[2]) << 2),
                i as u32,
            )
        })
        .collect();
    keyed.par_sort_unstable();
    keyed.into_iter().map(|(_, i)| i).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn knn_graph_is_symmetric_and_prunes() {
        let pts: Vec<Vec3> = (0..200)
            .map(|i| Vec3::new((i % 10) as f32, ((i / 10) % 5) as f32, (i / 50) as f32) * 0.01)
            .collect();
        let g = build_graph(
            &pts[..50],
            &pts[50..],
            &GraphOptions::default().with_k(6),
            &KeepAll,
        )
        .unwrap();
        for i in 0..g.len() {
            for &j in g.neighbors(i) {
                assert!(g.neighbors(j as usize).contains(&(i as u32)));
                assert_ne!(j as usize, i);
            }
        }
        assert_eq!(g.stats().edges, g.edge_count());

        struct Wall;
        impl EdgeFilter for Wall {
            fn crosses_barrier(&self, p: Vec3, q: Vec3) -> bool {
                (p.x - 0.045) * (q.x - 0.045) < 0.0
            }
        }
        let g = build_graph(
            &pts[..50],
            &pts[50..],
            &GraphOptions::default().with_k(6),
            &Wall,
        )
        .unwrap();
        assert!(g.stats().cut_by_barrier > 0);
        for (i, j) in g.edges() {
            let (p, q) = (g.positions()[i], g.positions()[j]);
            assert!((p.x - 0.045) * (q.x - 0.045) >= 0.0);
        }
    }
}

//! Sparse SPD solves of anchored graph Laplacians.
//!
//! Every diffusion stage minimises an energy of the form
//!
//! `E(x) = Σ_(i,j)∈edges wᵢⱼ ‖xᵢ − xⱼ‖² + Σᵢ aᵢ ‖xᵢ − tᵢ‖²`
//!
//! whose normal equations are `(L + diag(a) + εI) x = diag(a) t` for each component of `x`
//! (`L` = the graph Laplacian with edge weights `wᵢⱼ` ([`EdgeWeights`]), `ε` =
//! [`REGULARISATION`] so that a connected component with no anchor is still SPD and goes to
//! zero). One matrix, several right-hand sides (6 tensor components in Stage I, 3 vector
//! components in Stage III), so a factorisation is reused.
//!
//! Two solvers behind [`Solver`]: a sparse Cholesky (faer, supernodal/simplicial chosen by faer)
//! and a Jacobi-preconditioned conjugate gradient written here because it advances all
//! right-hand sides in one pass over the CSR graph (faer's matrix-free CG solves one column at a
//! time through an operator trait).

use rayon::prelude::*;

use crate::DiffuseError;
use crate::graph::{SampleGraph, morton_order};

/// Diagonal regularisation added to every system (dimensionless; tiny next to the edge weights,
/// which are near 1, so it only matters for components without anchors).
pub const REGULARISATION: f64 = 1e-9;
/// The paper's CG iteration cap.
pub const DEFAULT_MAX_ITERATIONS: usize = 2000;
/// The paper's CG residual threshold (`1e-8`). See [`DEFAULT_TOLERANCE`].
pub const PAPER_TOLERANCE: f64 = 1e-8;
/// Default CG threshold ([`PAPER_TOLERANCE`]), applied here to the *relative Jacobi-scaled*
/// residual `‖D^{-1/2} r‖ / ‖D^{-1/2} b‖` (`D` = the diagonal): the plain residual is dominated
/// by the anchored rows, whose weights reach 1e6, and would stop CG while free nodes are still
/// wrong. Callers may choose a looser threshold (docs/decisions/011-cg-tolerance.md).
pub const DEFAULT_TOLERANCE: f64 = PAPER_TOLERANCE;
/// Rows per rayon task in the CG passes.
const CHUNK: usize = 2048;

/// [`EdgeWeights::InverseSquare`]: edges shorter than this fraction of the mean edge length `h`
/// weigh as if they were this long, `wᵢⱼ = h² / max(dᵢⱼ, h / 3)²` (dimensionless; weights ≤ 9;
/// docs/decisions/002-edge-weights.md).
pub const MIN_WEIGHTED_LENGTH: f64 = 1.0 / 3.0;

/// Edge weights `wᵢⱼ` of the diffusion energies (Stages I and III).
///
/// The paper's energies sum `‖xᵢ − xⱼ‖²` over the edges with unit weight. On our sample graph
/// the edge lengths vary by a factor of several (surface nodes are a 2D Poisson set beside a 3D
/// one, and kNN edges reach across gaps), so unit weights make long edges couple as strongly as
/// short ones. [`EdgeWeights::InverseSquare`] (the default) sums the squared difference quotient
/// `‖xᵢ − xⱼ‖² / dᵢⱼ²` instead — the field's squared derivative along each edge — scaled by the
/// squared mean edge length `h²` of the system so that weights stay near 1 and the anchor
/// weights (`w_p`, `w_t`, `w_n`) keep their meaning: `wᵢⱼ = h² / max(dᵢⱼ, h / 3)²` ([`MIN_WEIGHTED_LENGTH`]).
/// Jacobi-CG needs more iterations with them than with unit weights. Measurements:
/// docs/decisions/002-edge-weights.md.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum EdgeWeights {
    /// `wᵢⱼ = 1` (the paper's energies).
    Uniform,
    /// `wᵢⱼ = h² / max(dᵢⱼ, h / 3)²`, `h` the mean edge length of the system.
    #[default]
    InverseSquare,
}

/// Linear solver of the diffusion systems.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
#[non_exhaustive]
pub enum Solver {
    /// Sparse Cholesky `L Lᵀ` (faer); exact up to round-off, factor once per stage.
    Cholesky,
    /// Jacobi-preconditioned conjugate gradient, as in the paper.
    JacobiCg {
        /// Iteration cap (paper: 2000).
        max_iterations: usize,
        /// Relative residual threshold (paper: 1e-8).
        tolerance: f64,
    },
}

impl Default for Solver {
    fn default() -> Self {
        Solver::JacobiCg {
            max_iterations: DEFAULT_MAX_ITERATIONS,
            tolerance: DEFAULT_TOLERANCE,
        }
    }
}

/// What a solve did.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SolveReport {
    /// `"cholesky"` or `"jacobi_cg"`.
    pub solver: String,
    /// Number of unknowns per right-hand side.
    pub unknowns: usize,
    /// Non-zeros of the lower triangle of the system matrix.
    pub nonzeros: usize,
    /// Iterations per right-hand side (1 for Cholesky).
    pub iterations: Vec<usize>,
    /// Final relative Jacobi-scaled residual `‖D^{-1/2}(b − A x)‖ / ‖D^{-1/2} b‖` per
    /// right-hand side (see [`DEFAULT_TOLERANCE`]).
    pub relative_residuals: Vec<f64>,
}

/// Sums per-chunk partial sums in chunk order (deterministic for any thread count).
fn sum_chunks<const K: usize>(parts: Vec<[f64; K]>) -> [f64; K] {
    parts.into_iter().fold([0.0; K], |mut a, b| {
        for c in 0..K {
            a[c] += b[c];
        }
        a
    })
}

/// The system `(L + diag(a) + εI)` restricted to nodes `[0, m)` of a graph.
pub(crate) struct AnchoredLaplacian<'g> {
    graph: &'g SampleGraph,
    m: usize,
    /// Row offsets into `cols` / `weights` (the graph's CSR restricted to `[0, m)`).
    offsets: Vec<u32>,
    cols: Vec<u32>,
    /// `wᵢⱼ`, stored as `f32` (the CG passes stream them once per iteration); every solver
    /// and the diagonal use these same values.
    weights: Vec<f32>,
    diag: Vec<f64>,
}

impl<'g> AnchoredLaplacian<'g> {
    /// Edges to nodes `>= m` are ignored. `anchor.len() == m`.
    pub(crate) fn new(
        graph: &'g SampleGraph,
        m: usize,
        anchor: &[f64],
        edge_weights: EdgeWeights,
    ) -> Self {
        let mut offsets = Vec::with_capacity(m + 1);
        offsets.push(0u32);
        let mut cols = Vec::new();
        for i in 0..m {
            cols.extend(graph.neighbors(i).iter().filter(|&&j| (j as usize) < m));
            offsets.push(cols.len() as u32);
        }
        let pos = graph.positions();
        let length = |i: usize, k: usize| f64::from(pos[i].distance(pos[cols[k] as usize]));
        let row = |i: usize| offsets[i] as usize..offsets[i + 1] as usize;
        let weights: Vec<f32> = match edge_weights {
            EdgeWeights::Uniform => vec![1.0; cols.len()],
            EdgeWeights::InverseSquare => {
                // Summed in row order (a parallel sum's order, and so its last bits, would
                // depend on the thread schedule).
                let total: f64 = (0..m)
                    .map(|i| row(i).map(|k| length(i, k)).sum::<f64>())
                    .sum();
                let h = if cols.is_empty() || total <= 0.0 {
                    1.0
                } else {
                    total / cols.len() as f64
                };
                // `length(i, k)` is bitwise symmetric (|pᵢ − pⱼ| = |pⱼ − pᵢ|), so is the matrix.
                (0..m)
                    .into_par_iter()
                    .flat_map_iter(|i| {
                        row(i).map(move |k| {
                            (h / length(i, k).max(MIN_WEIGHTED_LENGTH * h)).powi(2) as f32
                        })
                    })
                    .collect()
            }
        };
        let diag = (0..m)
            .into_par_iter()
            .map(|i| {
                weights[row(i)].iter().map(|&w| f64::from(w)).sum::<f64>()
                    + anchor[i]
                    + REGULARISATION
            })
            .collect();
        AnchoredLaplacian {
            graph,
            m,
            offsets,
            cols,
            weights,
            diag,
        }
    }

    /// Row `i`'s off-diagonal entries: `(j, wᵢⱼ)` (the matrix holds `−wᵢⱼ`).
    fn row(&self, i: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let r = self.offsets[i] as usize..self.offsets[i + 1] as usize;
        self.cols[r.clone()]
            .iter()
            .zip(&self.weights[r])
            .map(|(&j, &w)| (j as usize, f64::from(w)))
    }

    fn nonzeros_lower(&self) -> usize {
        self.m
            + (0..self.m)
                .map(|i| self.row(i).filter(|&(j, _)| j < i).count())
                .sum::<usize>()
    }

    /// `y = A x` for `K` columns stored row-major.
    fn apply<const K: usize>(&self, x: &[[f64; K]], y: &mut [[f64; K]]) {
        y.par_iter_mut()
            .enumerate()
            .with_min_len(256)
            .for_each(|(i, yi)| {
                let mut acc = x[i].map(|v| v * self.diag[i]);
                for (j, w) in self.row(i) {
                    for c in 0..K {
                        acc[c] -= w * x[j][c];
                    }
                }
                *yi = acc;
            });
    }

    /// Solves `A x = b` for `K` right-hand sides (row-major `b[i][c]`). `x0` is the initial
    /// guess for CG (ignored by Cholesky).
    pub(crate) fn solve<const K: usize>(
        &self,
        b: &[[f64; K]],
        x0: Option<&[[f64; K]]>,
        solver: Solver,
    ) -> Result<(Vec<[f64; K]>, SolveReport), DiffuseError> {
        match solver {
            Solver::Cholesky => self.solve_cholesky(b),
            Solver::JacobiCg {
                max_iterations,
                tolerance,
            } => {
                if tolerance.is_nan() || tolerance <= 0.0 || max_iterations == 0 {
                    return Err(DiffuseError::InvalidInput(format!(
                        "Jacobi-CG needs max_iterations > 0 and tolerance > 0, got {max_iterations} and {tolerance}"
                    )));
                }
                Ok(self.solve_cg(b, x0, max_iterations, tolerance))
            }
        }
    }

    fn solve_cholesky<const K: usize>(
        &self,
        b: &[[f64; K]],
    ) -> Result<(Vec<[f64; K]>, SolveReport), DiffuseError> {
        use faer::prelude::Solve;
        use faer::sparse::{SparseColMat, Triplet};
        let m = self.m;
        let mut triplets = Vec::with_capacity(self.nonzeros_lower());
        for i in 0..m {
            triplets.push(Triplet::new(i, i, self.diag[i]));
            for (j, w) in self.row(i) {
                if j < i {
                    // Lower triangle: row i > column j.
                    triplets.push(Triplet::new(i, j, -w));
                }
            }
        }
        let nonzeros = triplets.len();
        let a = SparseColMat::<usize, f64>::try_new_from_triplets(m, m, &triplets)
            .map_err(|e| DiffuseError::Internal(format!("sparse matrix assembly: {e:?}")))?;
        let llt = a
            .sp_cholesky(faer::Side::Lower)
            .map_err(|e| DiffuseError::Internal(format!("Cholesky factorisation failed: {e:?}")))?;
        let mut rhs = faer::Mat::<f64>::from_fn(m, K, |i, c| b[i][c]);
        llt.solve_in_place(rhs.as_mut());
        let x: Vec<[f64; K]> = (0..m)
            .map(|i| std::array::from_fn(|c| rhs[(i, c)]))
            .collect();
        let residuals = self.relative_residuals(&x, b);
        Ok((
            x,
            SolveReport {
                solver: "cholesky".into(),
                unknowns: m,
                nonzeros,
                iterations: vec![1; K],
                relative_residuals: residuals.to_vec(),
            },
        ))
    }

    fn relative_residuals<const K: usize>(&self, x: &[[f64; K]], b: &[[f64; K]]) -> [f64; K] {
        let mut ax = vec![[0.0; K]; self.m];
        self.apply(x, &mut ax);
        let mut rr = [0.0; K];
        let mut bb = [0.0; K];
        for i in 0..self.m {
            for c in 0..K {
                rr[c] += (b[i][c] - ax[i][c]).powi(2) / self.diag[i];
                bb[c] += b[i][c].powi(2) / self.diag[i];
            }
        }
        std::array::from_fn(|c| {
            if bb[c] > 0.0 {
                (rr[c] / bb[c]).sqrt()
            } else {
                rr[c].sqrt()
            }
        })
    }

    /// Jacobi-preconditioned CG on `K` right-hand sides at once, three fused passes over the
    /// rows per iteration: (1) `q = A p` with `p·q`; (2) `x += α p`, `r −= α q` with
    /// `r·D⁻¹r`; (3) `p = D⁻¹r + β p`. The preconditioned residual `z = D⁻¹ r` is never stored.
    /// Dot products are summed per fixed chunk of rows, then in chunk order, so results do not
    /// depend on the thread count.
    fn solve_cg<const K: usize>(
        &self,
        b: &[[f64; K]],
        x0: Option<&[[f64; K]]>,
        max_iterations: usize,
        tolerance: f64,
    ) -> (Vec<[f64; K]>, SolveReport) {
        let m = self.m;
        // Rows are renumbered in Morton order of the node positions so that the neighbours a
        // row reads are close in memory (node order is the caller's, often random; at 100k
        // nodes random gathers miss the cache on every edge).
        let order = morton_order(&self.graph.positions()[..m]);
        let mut inv = vec![0u32; m];
        for (new, &old) in order.iter().enumerate() {
            inv[old as usize] = new as u32;
        }
        let mut offsets: Vec<u32> = Vec::with_capacity(m + 1);
        offsets.push(0);
        for &old in &order {
            let o = old as usize;
            let deg = self.offsets[o + 1] - self.offsets[o];
            offsets.push(offsets[offsets.len() - 1] + deg);
        }
        let inv_ref = &inv;
        let (neighbors, weights): (Vec<u32>, Vec<f32>) = order
            .par_iter()
            // `row` widens the stored f32 weights; narrowing them back is exact.
            .flat_map_iter(|&old| {
                self.row(old as usize)
                    .map(move |(j, w)| (inv_ref[j], w as f32))
            })
            .unzip();
        let diag: Vec<f64> = order.iter().map(|&o| self.diag[o as usize]).collect();
        let b: Vec<[f64; K]> = order.iter().map(|&o| b[o as usize]).collect();
        let b = &b[..];
        let mut x: Vec<[f64; K]> = match x0 {
            Some(x0) => order.iter().map(|&o| x0[o as usize]).collect(),
            None => vec![[0.0; K]; m],
        };
        let inv_d: Vec<f64> = diag.iter().map(|d| 1.0 / d).collect();
        // r = b − A x in the new numbering.
        let apply = |x: &[[f64; K]], y: &mut [[f64; K]]| {
            y.par_chunks_mut(CHUNK).enumerate().for_each(|(ci, yc)| {
                for (k, yi) in yc.iter_mut().enumerate() {
                    let i = ci * CHUNK + k;
                    let mut v = x[i].map(|e| e * diag[i]);
                    let r = offsets[i] as usize..offsets[i + 1] as usize;
                    for (&j, &w) in neighbors[r.clone()].iter().zip(&weights[r]) {
                        let w = f64::from(w);
                        for c in 0..K {
                            v[c] -= w * x[j as usize][c];
                        }
                    }
                    *yi = v;
                }
            });
        };
        let add = |mut a: [f64; K], b: [f64; K]| {
            for c in 0..K {
                a[c] += b[c];
            }
            a
        };
        // r = b − A x, p = D⁻¹ r, rz = r·D⁻¹r, bb = b·D⁻¹b.
        let mut r = vec![[0.0; K]; m];
        apply(&x, &mut r);
        let mut p = vec![[0.0; K]; m];
        let init: Vec<([f64; K], [f64; K])> = r
            .par_chunks_mut(CHUNK)
            .zip(p.par_chunks_mut(CHUNK))
            .enumerate()
            .map(|(ci, (rc, pc))| {
                let (mut rz, mut bb) = ([0.0; K], [0.0; K]);
                for (k, (ri, pi)) in rc.iter_mut().zip(pc.iter_mut()).enumerate() {
                    let i = ci * CHUNK + k;
                    for c in 0..K {
                        ri[c] = b[i][c] - ri[c];
                        pi[c] = ri[c] * inv_d[i];
                        rz[c] += ri[c] * pi[c];
                        bb[c] += b[i][c] * b[i][c] * inv_d[i];
                    }
                }
                (rz, bb)
            })
            .collect();
        let (mut rz, bb) = init
            .into_iter()
            .fold(([0.0; K], [0.0; K]), |a, b| (add(a.0, b.0), add(a.1, b.1)));
        let bnorm = bb.map(|v| if v > 0.0 { v.sqrt() } else { 1.0 });
        let mut q = vec![[0.0; K]; m];
        let mut res: [f64; K] = std::array::from_fn(|c| rz[c].max(0.0).sqrt() / bnorm[c]);
        let mut active: [bool; K] = std::array::from_fn(|c| res[c] > tolerance);
        let mut iterations = [0usize; K];
        for _ in 0..max_iterations {
            if !active.iter().any(|a| *a) {
                break;
            }
            // (1) q = A p, p·q.
            let pq = sum_chunks(
                q.par_chunks_mut(CHUNK)
                    .enumerate()
                    .map(|(ci, qc)| {
                        let mut acc = [0.0; K];
                        for (k, qi) in qc.iter_mut().enumerate() {
                            let i = ci * CHUNK + k;
                            let pi = p[i];
                            let mut v = pi.map(|e| e * diag[i]);
                            let r = offsets[i] as usize..offsets[i + 1] as usize;
                            for (&j, &w) in neighbors[r.clone()].iter().zip(&weights[r]) {
                                let (pj, w) = (&p[j as usize], f64::from(w));
                                for c in 0..K {
                                    v[c] -= w * pj[c];
                                }
                            }
                            for c in 0..K {
                                acc[c] += pi[c] * v[c];
                            }
                            *qi = v;
                        }
                        acc
                    })
                    .collect(),
            );
            let alpha: [f64; K] = std::array::from_fn(|c| {
                if active[c] && pq[c] > 0.0 {
                    rz[c] / pq[c]
                } else {
                    0.0
                }
            });
            // (2) x += α p, r −= α q, r·D⁻¹r.
            let rz_new = sum_chunks(
                x.par_chunks_mut(CHUNK)
                    .zip(r.par_chunks_mut(CHUNK))
                    .enumerate()
                    .map(|(ci, (xc, rc))| {
                        let mut acc = [0.0; K];
                        for (k, (xi, ri)) in xc.iter_mut().zip(rc.iter_mut()).enumerate() {
                            let i = ci * CHUNK + k;
                            for c in 0..K {
                                xi[c] += alpha[c] * p[i][c];
                                ri[c] -= alpha[c] * q[i][c];
                                acc[c] += ri[c] * ri[c] * inv_d[i];
                            }
                        }
                        acc
                    })
                    .collect(),
            );
            for c in 0..K {
                if active[c] {
                    iterations[c] += 1;
                    res[c] = rz_new[c].max(0.0).sqrt() / bnorm[c];
                    if res[c] <= tolerance || pq[c] <= 0.0 {
                        active[c] = false;
                    }
                }
            }
            let beta: [f64; K] = std::array::from_fn(|c| {
                if active[c] && rz[c] != 0.0 {
                    rz_new[c] / rz[c]
                } else {
                    0.0
                }
            });
            rz = rz_new;
            // (3) p = D⁻¹ r + β p (finished columns keep their p; α = 0 freezes them).
            p.par_iter_mut()
                .zip(r.par_iter())
                .zip(inv_d.par_iter())
                .for_each(|((pi, ri), d)| {
                    for c in 0..K {
                        pi[c] = ri[c] * d + beta[c] * pi[c];
                    }
                });
        }
        let x: Vec<[f64; K]> = inv.iter().map(|&n| x[n as usize]).collect();
        let report = SolveReport {
            solver: "jacobi_cg".into(),
            unknowns: m,
            nonzeros: self.nonzeros_lower(),
            iterations: iterations.to_vec(),
            relative_residuals: res.to_vec(),
        };
        (x, report)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn path(n: usize) -> SampleGraph {
        let pos = (0..n).map(|i| Vec3::new(i as f32, 0.0, 0.0)).collect();
        let edges: Vec<(u32, u32)> = (0..n as u32 - 1).map(|i| (i, i + 1)).collect();
        SampleGraph::from_edges(pos, n, &edges).unwrap()
    }

    /// Harmonic interpolation between two anchored ends of a path is linear.
    #[test]
    fn path_graph_harmonic_interpolation_is_linear() {
        let n = 11;
        let g = path(n);
        let w = 1e8;
        let mut a = vec![0.0; n];
        a[0] = w;
        a[n - 1] = w;
        let mut b = vec![[0.0; 1]; n];
        b[n - 1] = [w * 1.0];
        let sys = AnchoredLaplacian::new(&g, n, &a, EdgeWeights::Uniform);
        let cg = Solver::JacobiCg {
            max_iterations: DEFAULT_MAX_ITERATIONS,
            tolerance: PAPER_TOLERANCE,
        };
        for solver in [Solver::Cholesky, cg] {
            let (x, rep) = sys.solve(&b, None, solver).unwrap();
            for (i, xi) in x.iter().enumerate() {
                let expected = i as f64 / (n - 1) as f64;
                assert!(
                    (xi[0] - expected).abs() < 1e-6,
                    "{solver:?} node {i}: {} vs {expected}",
                    xi[0]
                );
            }
            assert!(rep.relative_residuals[0] < 1e-7, "{rep:?}");
        }
    }

    /// On a path with uneven spacing `dₖ`, the anchored minimiser has a constant flux
    /// `wₖ (xₖ − xₖ₋₁)`: with unit weights the steps are equal, with inverse-square weights
    /// they grow as `dₖ²` (`xᵢ = Σ_{k≤i} dₖ² / Σ dₖ²`). Both solvers, both weightings.
    #[test]
    fn uneven_path_follows_the_edge_weights() {
        // No step is shorter than `MIN_WEIGHTED_LENGTH` times the mean (1.54), so none is clamped.
        let steps = [1.0f32, 2.0, 0.75, 3.0, 1.0, 1.5];
        let n = steps.len() + 1;
        let mut pos = vec![Vec3::ZERO];
        for d in steps {
            pos.push(pos[pos.len() - 1] + Vec3::new(0.0, d, 0.0));
        }
        let edges: Vec<(u32, u32)> = (0..n as u32 - 1).map(|i| (i, i + 1)).collect();
        let g = SampleGraph::from_edges(pos, n, &edges).unwrap();
        let w = 1e8;
        let mut a = vec![0.0; n];
        a[0] = w;
        a[n - 1] = w;
        let mut b = vec![[0.0; 1]; n];
        b[n - 1] = [w];
        let cg = Solver::JacobiCg {
            max_iterations: DEFAULT_MAX_ITERATIONS,
            tolerance: PAPER_TOLERANCE,
        };
        for weights in [EdgeWeights::Uniform, EdgeWeights::InverseSquare] {
            let step: Vec<f64> = steps
                .iter()
                .map(|&d| match weights {
                    EdgeWeights::Uniform => 1.0,
                    EdgeWeights::InverseSquare => f64::from(d * d),
                })
                .collect();
            let total: f64 = step.iter().sum();
            let sys = AnchoredLaplacian::new(&g, n, &a, weights);
            for solver in [Solver::Cholesky, cg] {
                let (x, _) = sys.solve(&b, None, solver).unwrap();
                let mut expected = 0.0;
                for (i, xi) in x.iter().enumerate() {
                    if i > 0 {
                        expected += step[i - 1] / total;
                    }
                    assert!(
                        (xi[0] - expected).abs() < 1e-6,
                        "{weights:?} {solver:?} node {i}: {} vs {expected}",
                        xi[0]
                    );
                }
            }
        }
    }

    #[test]
    fn bad_cg_options_are_errors() {
        let g = path(3);
        let sys = AnchoredLaplacian::new(&g, 3, &[1.0, 0.0, 0.0], EdgeWeights::default());
        let b = vec![[1.0; 1]; 3];
        assert!(
            sys.solve(
                &b,
                None,
                Solver::JacobiCg {
                    max_iterations: 0,
                    tolerance: 1e-8
                }
            )
            .is_err()
        );
    }
}

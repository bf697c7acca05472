//! Three-stage orientation diffusion on a hybrid surface/volume sample graph.
//!
//! Paper §"Orientation Diffusion" (Hao et al.), with our reading of its open points in
//! DESIGN.md §5:
//!
//! 1. [`nodes`] + [`graph`]: the sample graph `S^total = V^surface ∪ S^Ω`, a symmetrised kNN graph pruned
//!    at parting barriers and where an edge's midpoint leaves Ω.
//! 2. [`stage1_surface_directions`]: diffuse the sign-invariant tensors `M = d dᵀ` over the
//!    surface subgraph, anchored at parting and observed nodes.
//! 3. [`stage2_orient_surface`]: resolve the sign with the semantic partition (gathering →
//!    toward the tie, constrained → away from it, loose → along gravity) and a priority flood.
//! 4. [`stage3_volume_orientations`]: diffuse the oriented field into the volume with the
//!    outward scalp normal as boundary condition.
//!
//! [`diffuse`] runs the three stages. Systems are solved by [`Solver::Cholesky`] (faer) or
//! [`Solver::JacobiCg`] (the paper's setting).
#![warn(missing_docs)]

pub mod debug;
pub mod graph;
pub mod nodes;
pub mod solve;
pub mod stages;

use glam::Vec3;

pub use debug::{orientation_colour, write_field_ply};
pub use graph::{EdgeFilter, GraphOptions, GraphStats, KeepAll, SampleGraph, build_graph};
pub use nodes::{NodeOptions, Nodes, VertexData, sample_nodes};
pub use solve::{SolveReport, Solver};
pub use stages::{
    OrientReport, StageOne, StageThree, StageTwo, SurfaceInputs, stage1_surface_directions,
    stage2_orient_surface, stage3_volume_orientations,
};

/// Paper's `w^p`: weight anchoring parting nodes in Stage I.
pub const DEFAULT_W_PARTING: f64 = 1e6;
/// Our `w_obs`: weight (× confidence) anchoring observed nodes in Stage I (DESIGN.md §5).
pub const DEFAULT_W_OBSERVED: f64 = 1e6;
/// Paper's `w^t`: weight of the Stage II surface orientations in Stage III.
pub const DEFAULT_W_SURFACE: f64 = 10.0;
/// Paper's `w^n`: weight of the scalp normals in Stage III.
pub const DEFAULT_W_SCALP: f64 = 1e6;
/// Minimum `|d·t̂|` for a node to seed Stage II from its region rule.
pub const DEFAULT_SEED_THRESHOLD: f32 = 0.5;
/// Minimum Stage I anisotropy for a node to seed Stage II.
pub const DEFAULT_SEED_MIN_ANISOTROPY: f32 = 0.2;
/// Graph hops along the shortest path to the interface used for the gathering/constrained rule.
pub const DEFAULT_RULE_HOPS: usize = 4;
/// Surface-graph distance from a parting within which Stage II orients hair away from the
/// parting instead of by its region rule.
///
/// # Units
/// Metres.
pub const DEFAULT_PARTING_REACH: f32 = 0.03;

/// Options of the diffusion stages. Weights are dimensionless (edge weights are 1).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
#[non_exhaustive]
pub struct DiffusionOptions {
    /// Stage I parting anchor weight (default [`DEFAULT_W_PARTING`]).
    pub w_parting: f64,
    /// Stage I observation anchor weight, multiplied by each node's confidence
    /// (default [`DEFAULT_W_OBSERVED`]).
    pub w_observed: f64,
    /// Stage III surface weight (default [`DEFAULT_W_SURFACE`]).
    pub w_surface: f64,
    /// Stage III scalp-normal weight (default [`DEFAULT_W_SCALP`]).
    pub w_scalp: f64,
    /// Direction of gravity for loose hair (unit; default −Y).
    pub gravity: Vec3,
    /// Stage II seed threshold on `|d·t̂|` (default [`DEFAULT_SEED_THRESHOLD`]).
    pub seed_threshold: f32,
    /// Stage II seed threshold on anisotropy (default [`DEFAULT_SEED_MIN_ANISOTROPY`]).
    pub seed_min_anisotropy: f32,
    /// Hops toward the interface for the gathering/constrained rule (default
    /// [`DEFAULT_RULE_HOPS`]).
    pub rule_hops: usize,
    /// Stage II: distance from a parting within which hair points away from it (metres;
    /// default [`DEFAULT_PARTING_REACH`]; 0 disables the rule).
    pub parting_reach: f32,
    /// Linear solver for Stages I and III.
    pub solver: Solver,
}

impl Default for DiffusionOptions {
    fn default() -> Self {
        DiffusionOptions {
            w_parting: DEFAULT_W_PARTING,
            w_observed: DEFAULT_W_OBSERVED,
            w_surface: DEFAULT_W_SURFACE,
            w_scalp: DEFAULT_W_SCALP,
            gravity: Vec3::NEG_Y,
            seed_threshold: DEFAULT_SEED_THRESHOLD,
            seed_min_anisotropy: DEFAULT_SEED_MIN_ANISOTROPY,
            rule_hops: DEFAULT_RULE_HOPS,
            parting_reach: DEFAULT_PARTING_REACH,
            solver: Solver::default(),
        }
    }
}

impl DiffusionOptions {
    /// Sets the solver.
    pub fn with_solver(mut self, solver: Solver) -> Self {
        self.solver = solver;
        self
    }
    /// Sets the gravity direction.
    pub fn with_gravity(mut self, gravity: Vec3) -> Self {
        self.gravity = gravity;
        self
    }
}

/// Errors of this crate.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DiffuseError {
    /// The caller's inputs are inconsistent (lengths, non-finite values, bad options).
    #[error("invalid diffusion input: {0}")]
    InvalidInput(String),
    /// A debug file could not be written.
    #[error("cannot write {path}: {message}")]
    Io {
        /// The file.
        path: String,
        /// What went wrong.
        message: String,
    },
    /// A bug of ours (please report).
    #[error("internal error in hair-diffuse (please report): {0}")]
    Internal(String),
}

/// The output of [`diffuse`].
#[derive(Clone, Debug)]
pub struct Diffusion {
    /// Stage I result (surface tensors and directions).
    pub stage1: StageOne,
    /// Stage II result (surface orientations).
    pub stage2: StageTwo,
    /// Stage III result (orientation of every node).
    pub stage3: StageThree,
}

/// Runs Stages I–III on `graph` with per-surface-node `inputs`.
pub fn diffuse(
    graph: &SampleGraph,
    inputs: &SurfaceInputs,
    opts: &DiffusionOptions,
) -> Result<Diffusion, DiffuseError> {
    let stage1 = stage1_surface_directions(graph, inputs, opts)?;
    let stage2 = stage2_orient_surface(graph, inputs, &stage1, opts)?;
    let stage3 = stage3_volume_orientations(graph, inputs, &stage2, opts)?;
    Ok(Diffusion {
        stage1,
        stage2,
        stage3,
    })
}

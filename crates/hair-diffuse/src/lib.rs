//! Three-stage orientation diffusion on a hybrid surface/volume sample graph.
//!
//! Paper §"Orientation Diffusion" (Hao et al.), with our reading of its open points in
//! docs/design.md §3:
//!
//! 1. [`nodes`] + [`graph`]: the sample graph `S^total = V^surface ∪ S^Ω`, a symmetrised kNN graph pruned
//!    at parting barriers and where an edge's midpoint leaves Ω.
//! 2. [`stage1_surface_directions`]: diffuse the sign-invariant tensors `M = d dᵀ` over the
//!    surface subgraph, anchored at parting and observed nodes.
//! 3. [`stage2_orient_surface`]: resolve the sign with the semantic partition (gathering →
//!    toward the tie, constrained → away from it, loose → along gravity) and a priority flood;
//!    constrained regions are oriented by consistency per piece, so a bun's coil gets one wrap
//!    (its sense is not observable: [`CoilWrap`]).
//! 4. [`stage3_volume_orientations`]: diffuse the oriented field into the volume with the
//!    outward scalp normal as boundary condition — except under gathering hair away from the
//!    hairline, where the scalp target lies along the gathered flow ([`ScalpBoundary`], our
//!    refinement: the paper's hard normal bends a thin gathered shell outward;
//!    docs/decisions/003-gathered-scalp-boundary.md).
//!
//! [`diffuse`] runs the three stages. Systems are solved by [`Solver::Cholesky`] (faer) or
//! [`Solver::JacobiCg`] (the paper's setting). The energies of Stages I and III weight each
//! edge by its inverse squared length ([`EdgeWeights::InverseSquare`], our refinement: the
//! paper's sums are unweighted, [`EdgeWeights::Uniform`]), so they sum the field's squared
//! difference quotients along the edges (docs/decisions/002-edge-weights.md).
#![warn(missing_docs)]

pub mod debug;
pub mod graph;
pub mod nodes;
mod region;
pub mod solve;
pub mod stages;

use glam::Vec3;

pub use debug::{orientation_colour, write_field_ply};
pub use graph::{EdgeFilter, GraphOptions, GraphStats, KeepAll, SampleGraph, build_graph};
pub use nodes::{NodeOptions, Nodes, VertexData, sample_nodes};
pub use region::Region;
pub use solve::{EdgeWeights, SolveReport, Solver};
pub use stages::{
    MIN_PIECE_NODES, OrientReport, StageOne, StageThree, StageTwo, SurfaceInputs,
    stage1_surface_directions, stage2_orient_surface, stage3_volume_orientations,
};

/// Paper's `w^p`: weight anchoring parting nodes in Stage I.
pub const DEFAULT_W_PARTING: f64 = 1e6;
/// Our `w_obs`: weight (× confidence) anchoring observed nodes in Stage I, the term
/// `w_obs Σ cᵢ τᵢ ‖Mᵢ − Mᵢ⁰‖²` (docs/design.md §3;
/// docs/decisions/010-stage1-observation-anchor.md).
pub const DEFAULT_W_OBSERVED: f64 = 1e6;
/// `w^t`: weight of the Stage II surface orientations in Stage III, the term
/// `w_t Σ_surface∖scalp ‖oᵢ − oᵢ⁰‖²` (dimensionless; edge weights are near 1). The paper uses
/// 10; 1000 holds the surface nodes at their Stage II values, so the volume follows them
/// (docs/decisions/001-stage3-surface-weight.md).
pub const DEFAULT_W_SURFACE: f64 = 1000.0;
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

/// Default `coil_coherence`: a consistently oriented piece of a constrained region whose rule
/// vote `Σ aᵢ oᵢ·tᵢ / Σ aᵢ` (`a` = anisotropy, `t` = "away from the tie"; in `[−1, 1]`) is
/// smaller than this in magnitude is a coil (see [`CoilWrap`]). Along a ponytail's tail the
/// hair points away from the tie and the vote is near 1; round a bun's coil it is
/// perpendicular to that and the vote is small. 0.6 separates the two
/// (docs/decisions/004-stage2-constrained-pieces.md).
/// Only [`CoilWrap::Reverse`] and [`crate::OrientReport::coil_pieces`] depend on it.
pub const DEFAULT_COIL_COHERENCE: f32 = 0.6;
/// Default `piece_agreement`: Stage II propagates a sign inside a constrained region only
/// across edges whose directions agree at least this well (`|dᵢ·dⱼ|`, cos 60°); weaker
/// edges separate pieces, each of which gets its own sign from its rule vote.
pub const DEFAULT_PIECE_AGREEMENT: f32 = 0.5;

/// Default `interface_trust_floor`: factor on `w_obs cᵢ` at the gathering→constrained
/// interface when `interface_trust_radius > 0` (`1e-6 × DEFAULT_W_OBSERVED` = 1, one edge's
/// weight: the observation there is a hint, its neighbours decide).
pub const DEFAULT_INTERFACE_TRUST_FLOOR: f64 = 1e-6;

/// Default `lift_deg` of [`ScalpBoundary::Gathered`]: the elevation of the target above the
/// scalp's tangent plane far from the hairline; gathered hair lies almost flat on the scalp
/// (docs/decisions/003-gathered-scalp-boundary.md).
///
/// # Units
/// Degrees.
pub const DEFAULT_GATHERED_LIFT_DEG: f32 = 5.0;
/// Default `hairline_rim` of [`ScalpBoundary::Gathered`]: Ω thinner than this is its rim.
///
/// # Units
/// Metres.
pub const DEFAULT_HAIRLINE_RIM: f32 = 0.010;
/// Default `root_length` of [`ScalpBoundary::Gathered`]: the decay length of `β`'s rise from
/// the hairline, how far from it freshly rooted, rising hair dominates (about a root lift plus
/// a bend; docs/decisions/003-gathered-scalp-boundary.md).
///
/// # Units
/// Metres.
pub const DEFAULT_ROOT_LENGTH: f32 = 0.03;

/// Options of the diffusion stages. Weights are dimensionless (edge weights are near 1, see
/// [`EdgeWeights`]).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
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
    /// Stage III boundary condition on the scalp nodes (default [`ScalpBoundary::Gathered`]
    /// with the `DEFAULT_*` parameters; [`ScalpBoundary::Normal`] is the paper's).
    pub scalp_boundary: ScalpBoundary,
    /// Linear solver for Stages I and III.
    pub solver: Solver,
    /// Edge weights of the Stage I and III energies (default [`EdgeWeights::InverseSquare`];
    /// [`EdgeWeights::Uniform`] is the paper's).
    pub edge_weights: EdgeWeights,
    /// Stage II: wrap sense of coils (default [`CoilWrap::Auto`]).
    pub coil_wrap: CoilWrap,
    /// Stage II: pieces of a constrained region with a rule-vote coherence below this are
    /// coils (default [`DEFAULT_COIL_COHERENCE`]).
    pub coil_coherence: f32,
    /// Stage II: minimum `|dᵢ·dⱼ|` for a sign to propagate inside a constrained region
    /// (default [`DEFAULT_PIECE_AGREEMENT`]).
    pub piece_agreement: f32,
    /// Stage I: observations of gathering and constrained nodes within this surface-graph
    /// distance `d` of their group's gathering→constrained interface (the tie) are trusted
    /// less: their weight is `w_obs cᵢ · floor^(1 − (d/R)²)` (`R` this radius, `floor` =
    /// `interface_trust_floor`), a geometric ramp from `floor` at the interface to 1 at `R` that stays near `floor` over
    /// the inner half (`w_obs floor^0.75` at `R/2`; with the defaults 1 at the interface, 31 at `R/2`).
    /// Estimated surface fields are least reliable at a tie. 0 (the default) disables it.
    ///
    /// # Units
    /// Metres.
    pub interface_trust_radius: f32,
    /// Stage I: factor on `w_obs cᵢ` at the interface when `interface_trust_radius > 0`
    /// (in `(0, 1]`; default [`DEFAULT_INTERFACE_TRUST_FLOOR`]).
    pub interface_trust_floor: f64,
    /// Stage II: how loose hair gets its sign (default [`LooseSigns::Seeds`]).
    pub loose_signs: LooseSigns,
}

/// How Stage II signs loose hair.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum LooseSigns {
    /// The paper's rule node by node: loose nodes with `|d·g| ≥ seed_threshold` are seeds
    /// taking `sign(d·g)`, the rest follow by the priority flood.
    #[default]
    Seeds,
    /// By consistency, as constrained regions: loose nodes are split into pieces whose
    /// directions agree (`|dᵢ·dⱼ| ≥ piece_agreement`), each oriented by one flood and given
    /// the sign of its anisotropy-weighted gravity vote `Σ aᵢ oᵢ·g` (robust where the flow
    /// leans far from gravity, e.g. curls whose arcs are ~60° off vertical).
    PieceVote,
}

/// Wrap sense of a coil (a bun): which way round its hair goes.
///
/// Stage II orients each constrained region by consistency (one sign propagated along its
/// flow, so a closed coil gets one wrap with no seam) and then picks the piece's sign by the
/// region rule "away from the interface with the gathering hair". Along a ponytail's tail
/// that vote is decisive; round a coil the flow is perpendicular to it, and the unoriented
/// inputs (tensors `d dᵀ`, labels) are identical for both wrap senses: **the sense of a
/// coil is not observable** and must come from elsewhere (a user, a model, a prior).
/// [`CoilWrap::Auto`] keeps the sign of the weak vote (deterministic, but no better than a
/// guess: the vote's coherence is in [`OrientReport::piece_coherence`]);
/// [`CoilWrap::Reverse`] flips every coil piece relative to `Auto`.
///
/// [`OrientReport::piece_coherence`]: crate::OrientReport::piece_coherence
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum CoilWrap {
    /// The sign of the piece's (weak) rule vote.
    #[default]
    Auto,
    /// The opposite of [`CoilWrap::Auto`] on every coil piece.
    Reverse,
}

/// Stage III boundary condition on the scalp nodes.
///
/// The paper anchors every scalp node to its outward normal (`w_n Σ_scalp ‖oᵢ − nᵢ‖²`), a
/// boundary condition for strands that rise off the scalp. Hair pulled toward a tie lies on
/// the scalp instead: in the ~1–2 cm gathered shell of a ponytail the hard normal bends the
/// whole shell outward. [`ScalpBoundary::Gathered`] (the default) keeps the paper's normal
/// under loose and constrained hair and at the hairline, and lays the target into the scalp's
/// tangent plane under gathering hair away from it; see `stage3_volume_orientations`
/// (docs/decisions/003-gathered-scalp-boundary.md).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
#[non_exhaustive]
pub enum ScalpBoundary {
    /// The paper: every scalp node is anchored to its outward normal with weight `w_n`.
    Normal,
    /// Under gathering hair, the target leans from the normal to the tangential flow above the
    /// scalp node, by its distance `d` from the hairline:
    /// `β = lift + (90° − lift) exp(−d / root_length)`, target `sin β n + cos β t̂`.
    Gathered {
        /// Elevation of the target above the scalp's tangent plane far from the hairline
        /// (default [`DEFAULT_GATHERED_LIFT_DEG`]).
        ///
        /// # Units
        /// Degrees.
        lift_deg: f32,
        /// Scalp nodes whose nearest non-scalp surface node is this close lie on Ω's rim, the
        /// hairline (default [`DEFAULT_HAIRLINE_RIM`]).
        ///
        /// # Units
        /// Metres.
        hairline_rim: f32,
        /// Decay length of the rise from the hairline (default [`DEFAULT_ROOT_LENGTH`]).
        ///
        /// # Units
        /// Metres.
        root_length: f32,
    },
}

impl Default for ScalpBoundary {
    fn default() -> Self {
        ScalpBoundary::Gathered {
            lift_deg: DEFAULT_GATHERED_LIFT_DEG,
            hairline_rim: DEFAULT_HAIRLINE_RIM,
            root_length: DEFAULT_ROOT_LENGTH,
        }
    }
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
            scalp_boundary: ScalpBoundary::default(),
            solver: Solver::default(),
            edge_weights: EdgeWeights::default(),
            coil_wrap: CoilWrap::Auto,
            coil_coherence: DEFAULT_COIL_COHERENCE,
            piece_agreement: DEFAULT_PIECE_AGREEMENT,
            interface_trust_radius: 0.0,
            interface_trust_floor: DEFAULT_INTERFACE_TRUST_FLOOR,
            loose_signs: LooseSigns::Seeds,
        }
    }
}

impl DiffusionOptions {
    /// Sets the solver.
    pub fn with_solver(mut self, solver: Solver) -> Self {
        self.solver = solver;
        self
    }
    /// Sets the edge weights of the Stage I and III energies.
    pub fn with_edge_weights(mut self, edge_weights: EdgeWeights) -> Self {
        self.edge_weights = edge_weights;
        self
    }
    /// Sets the Stage III scalp boundary condition.
    pub fn with_scalp_boundary(mut self, scalp_boundary: ScalpBoundary) -> Self {
        self.scalp_boundary = scalp_boundary;
        self
    }
    /// Sets the wrap sense of coils (Stage II).
    pub fn with_coil_wrap(mut self, coil_wrap: CoilWrap) -> Self {
        self.coil_wrap = coil_wrap;
        self
    }
    /// Sets the Stage I interface trust radius (metres; 0 disables it; see
    /// [`DiffusionOptions::interface_trust_radius`]).
    pub fn with_interface_trust_radius(mut self, radius: f32) -> Self {
        self.interface_trust_radius = radius;
        self
    }
    /// Sets how Stage II signs loose hair.
    pub fn with_loose_signs(mut self, loose_signs: LooseSigns) -> Self {
        self.loose_signs = loose_signs;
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
    /// The caller's inputs are inconsistent (lengths, non-finite values).
    #[error("invalid diffusion input: {0}")]
    InvalidInput(String),
    /// An option is out of range.
    #[error("option `{name}` = {value} is invalid: expected {expected}")]
    InvalidOption {
        /// The option (as the config names it).
        name: &'static str,
        /// Its value.
        value: String,
        /// What it must be.
        expected: &'static str,
    },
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

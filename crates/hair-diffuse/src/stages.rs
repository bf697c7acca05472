//! The three stages of the paper's §"Orientation Diffusion": diffusion (I), correction (II),
//! diffusion (III).

use crate::Region;
use glam::Vec3;
use hair_mesh::Sym3;
use hair_mesh::tensor::canonical_sign;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

use crate::graph::SampleGraph;
use crate::solve::{AnchoredLaplacian, SolveReport};
use crate::{CoilWrap, DiffuseError, DiffusionOptions, LooseSigns, ScalpBoundary};

/// Per-surface-node inputs, one entry per surface node of the [`SampleGraph`] (the first
/// `graph.surface_count()` nodes).
#[derive(Clone, Debug, Default)]
pub struct SurfaceInputs {
    /// Observed direction tensors `M⁰ = Σ w d dᵀ / Σ w` (zero where nothing was observed).
    pub tensors: Vec<Sym3>,
    /// Observation confidence in `[0, 1]` (anisotropy × coverage; 0 where unobserved).
    pub confidence: Vec<f32>,
    /// True for nodes near a parting line (anchored with `w_parting` in Stage I).
    pub parting: Vec<bool>,
    /// Semantic region of each node.
    pub regions: Vec<Region>,
    /// Unit normals: for scalp nodes the outward *scalp* normal, pointing from the head into Ω
    /// (the Stage III target there); for other nodes Ω's outward normal (unused by the stages).
    pub normals: Vec<Vec3>,
}

impl SurfaceInputs {
    pub(crate) fn validate(&self, surface_count: usize) -> Result<(), DiffuseError> {
        let lens = [
            ("tensors", self.tensors.len()),
            ("confidence", self.confidence.len()),
            ("parting", self.parting.len()),
            ("regions", self.regions.len()),
            ("normals", self.normals.len()),
        ];
        for (name, len) in lens {
            if len != surface_count {
                return Err(DiffuseError::InvalidInput(format!(
                    "surface input `{name}` has {len} entries, the graph has {surface_count} surface nodes"
                )));
            }
        }
        if let Some(i) = self
            .tensors
            .iter()
            .position(|t| t.0.iter().any(|v| !v.is_finite()))
        {
            return Err(DiffuseError::InvalidInput(format!(
                "surface tensor {i} is not finite"
            )));
        }
        Ok(())
    }
}

/// Result of Stage I.
#[derive(Clone, Debug)]
pub struct StageOne {
    /// Diffused tensors, one per surface node.
    pub tensors: Vec<Sym3>,
    /// Principal directions (canonical sign; zero where the tensor is zero).
    pub directions: Vec<Vec3>,
    /// Anisotropy `(λ₁−λ₂)/(λ₁+λ₂)` of the diffused tensor.
    pub anisotropy: Vec<f32>,
    /// Solver report.
    pub solve: SolveReport,
}

/// Stage I: surface direction diffusion.
///
/// Minimises over the surface subgraph (edges between surface nodes)
///
/// `Σ_(i,j) wᵢⱼ ‖Mᵢ − Mⱼ‖²_F + w_p Σ_parting ‖Mᵢ − Mᵢ⁰‖²_F + w_obs Σ_observed cᵢ ‖Mᵢ − Mᵢ⁰‖²_F`
///
/// (paper Eq. 5 plus the observation term of docs/design.md §3, without which the evidence
/// would be smoothed away; each edge counted once). The edge weights `wᵢⱼ` follow
/// `opts.edge_weights`: by default ([`crate::EdgeWeights::InverseSquare`])
/// `wᵢⱼ = h² / max(dᵢⱼ, h/3)²`, `dᵢⱼ` the edge's length and `h` the mean length of the
/// surface subgraph's edges; [`crate::EdgeWeights::Uniform`] (`wᵢⱼ = 1`) is the paper's sum.
/// Parting nodes are anchored only where they were observed (`Mᵢ⁰ ≠ 0`). The six tensor
/// components are independent scalar problems sharing one matrix. The direction of each node
/// is the principal eigenvector of its tensor. With `opts.interface_trust_radius = R > 0` the
/// observation weight of gathering and constrained nodes at surface-graph distance `d < R`
/// from their tie is `w_obs cᵢ · floor^(1 − (d/R)²)` (see
/// [`DiffusionOptions::interface_trust_radius`]).
pub fn stage1_surface_directions(
    graph: &SampleGraph,
    inputs: &SurfaceInputs,
    opts: &DiffusionOptions,
) -> Result<StageOne, DiffuseError> {
    let m = graph.surface_count();
    inputs.validate(m)?;
    let trust = interface_trust(graph, inputs, opts)?;
    let anchor: Vec<f64> = (0..m)
        .map(|i| {
            let mut a = 0.0;
            if inputs.parting[i] && inputs.tensors[i] != Sym3::ZERO {
                a += opts.w_parting;
            }
            a += opts.w_observed * f64::from(inputs.confidence[i].clamp(0.0, 1.0)) * trust[i];
            a
        })
        .collect();
    let b: Vec<[f64; 6]> = (0..m)
        .map(|i| inputs.tensors[i].0.map(|v| anchor[i] * f64::from(v)))
        .collect();
    let sys = AnchoredLaplacian::new(graph, m, &anchor, opts.edge_weights);
    let x0: Vec<[f64; 6]> = inputs.tensors.iter().map(|t| t.0.map(f64::from)).collect();
    let (x, solve) = sys.solve(&b, Some(&x0), opts.solver)?;
    let tensors: Vec<Sym3> = x.iter().map(|v| Sym3(v.map(|c| c as f32))).collect();
    let (directions, anisotropy): (Vec<Vec3>, Vec<f32>) = tensors
        .iter()
        .map(|t| {
            if t.trace() <= 1e-12 {
                (Vec3::ZERO, 0.0)
            } else {
                t.principal()
            }
        })
        .unzip();
    Ok(StageOne {
        tensors,
        directions,
        anisotropy,
        solve,
    })
}

/// Stage I factor on each surface node's observation weight: `floor^(1 − (d/R)²)` for gathering
/// and constrained nodes within surface-graph distance `d ≤ R` of their group's
/// gathering→constrained interface (`R = opts.interface_trust_radius`), 1 elsewhere and when
/// `R = 0`.
fn interface_trust(
    graph: &SampleGraph,
    inputs: &SurfaceInputs,
    opts: &DiffusionOptions,
) -> Result<Vec<f64>, DiffuseError> {
    let m = graph.surface_count();
    let radius = opts.interface_trust_radius;
    let floor = opts.interface_trust_floor;
    let mut trust = vec![1.0f64; m];
    if radius == 0.0 {
        return Ok(trust);
    }
    if !(radius.is_finite() && radius > 0.0 && floor > 0.0 && floor <= 1.0) {
        return Err(if radius.is_finite() && radius > 0.0 {
            DiffuseError::InvalidOption {
                name: "diffusion.interface_trust_floor",
                value: floor.to_string(),
                expected: "(0, 1]",
            }
        } else {
            DiffuseError::InvalidOption {
                name: "diffusion.interface_trust_radius",
                value: radius.to_string(),
                expected: "a finite length ≥ 0 metres",
            }
        });
    }
    let regions = &inputs.regions;
    let interface = (0..m).filter(|&i| on_tie_interface(graph, regions, i));
    let (dist, _) = surface_dijkstra(graph, graph.positions(), m, interface, radius, |i, j| {
        regions[j].group().is_some() && regions[j].group() == regions[i].group()
    });
    let ln_floor = floor.ln();
    for (t, d) in trust.iter_mut().zip(&dist) {
        if d.is_finite() {
            let frac = (f64::from(*d) / f64::from(radius)).clamp(0.0, 1.0);
            *t = (ln_floor * (1.0 - frac * frac)).exp();
        }
    }
    Ok(trust)
}

/// Whether surface node `i` lies on its tie's interface: it belongs to a gathering/constrained
/// group and has a surface neighbour of the same group on the other side of the tie.
fn on_tie_interface(graph: &SampleGraph, regions: &[Region], i: usize) -> bool {
    let m = graph.surface_count();
    let gathering = |k: usize| matches!(regions[k], Region::Gathering { .. });
    regions[i].group().is_some_and(|g| {
        graph.neighbors(i).iter().any(|&j| {
            let j = j as usize;
            j < m && regions[j].group() == Some(g) && gathering(j) != gathering(i)
        })
    })
}

/// Result of Stage II.
#[derive(Clone, Debug)]
pub struct StageTwo {
    /// Oriented unit vectors per surface node (scalp nodes: their outward normal; nodes without
    /// a direction: zero).
    pub orientations: Vec<Vec3>,
    /// Statistics.
    pub report: OrientReport,
}

/// Counts of Stage II.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct OrientReport {
    /// Nodes whose sign came straight from their region's rule (seeds).
    pub seeds: usize,
    /// Nodes oriented by propagation from an oriented neighbour.
    pub propagated: usize,
    /// Nodes in components with no seed, oriented by their (weak) rule.
    pub fallback: usize,
    /// Propagated nodes whose sign disagrees with their own region rule.
    pub disagree_with_rule: usize,
    /// Constrained groups without a gathering interface (oriented by gravity instead).
    pub groups_without_interface: usize,
    /// Constrained nodes (and, with [`crate::LooseSigns::PieceVote`], loose nodes) oriented by
    /// consistency within their piece (see [`stage2_orient_surface`]); counted in none of the
    /// fields above.
    pub constrained_by_piece: usize,
    /// Consistently oriented pieces of the constrained regions.
    pub constrained_pieces: usize,
    /// Pieces of at least [`MIN_PIECE_NODES`] nodes whose rule vote is indecisive
    /// (coherence `< opts.coil_coherence`): closed coils (a bun), whose wrap sense the
    /// unoriented inputs do not tell ([`crate::CoilWrap`]).
    pub coil_pieces: usize,
    /// Rule-vote coherence `|Σ aᵢ oᵢ·tᵢ| / Σ aᵢ ∈ [0, 1]` of each piece with at least
    /// [`MIN_PIECE_NODES`] nodes (`a` = anisotropy, `t` = the rule direction "away from the
    /// interface"): ~0.9 along a ponytail's tail, ~0.15 round a bun's coil.
    pub piece_coherence: Vec<f32>,
    /// Loose pieces signed by their gravity vote ([`crate::LooseSigns::PieceVote`]; 0
    /// otherwise).
    pub loose_pieces: usize,
}

/// Pieces smaller than this are never coils and are not listed in
/// [`OrientReport::piece_coherence`].
pub const MIN_PIECE_NODES: usize = 10;

/// Why a node is in a flood's heap (Stage II reports each node by the candidate that oriented it).
#[derive(Clone, Copy, PartialEq)]
enum Kind {
    /// Oriented with its constrained piece.
    Piece,
    /// A seed: its direction agrees clearly with its region's rule.
    Seed,
    /// Reached from an oriented neighbour (or any other flood).
    Flood,
}

#[derive(PartialEq)]
struct Candidate {
    priority: f32,
    node: u32,
    sign: f32,
    kind: Kind,
}
impl Eq for Candidate {}
impl PartialOrd for Candidate {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Candidate {
    fn cmp(&self, other: &Self) -> Ordering {
        self.priority
            .total_cmp(&other.priority)
            .then_with(|| other.node.cmp(&self.node))
    }
}

/// Multi-source Dijkstra over the surface nodes (`< m`) of `graph` from `sources` (distance 0),
/// edge length = Euclidean distance; an edge `i → j` is relaxed when `j < m`, `allow(i, j)` and
/// the new distance is ≤ `reach`. Returns the distances (∞ = unreached) and each reached node's
/// predecessor (`u32::MAX` for sources and unreached nodes).
fn surface_dijkstra(
    graph: &SampleGraph,
    pos: &[Vec3],
    m: usize,
    sources: impl IntoIterator<Item = usize>,
    reach: f32,
    allow: impl Fn(usize, usize) -> bool,
) -> (Vec<f32>, Vec<u32>) {
    let mut dist = vec![f32::INFINITY; m];
    let mut pred = vec![u32::MAX; m];
    let mut heap = BinaryHeap::new();
    for i in sources {
        dist[i] = 0.0;
        heap.push(Candidate {
            priority: 0.0,
            node: i as u32,
            sign: 0.0,
            kind: Kind::Flood,
        });
    }
    while let Some(c) = heap.pop() {
        let i = c.node as usize;
        let d = -c.priority;
        if d > dist[i] {
            continue;
        }
        for &j in graph.neighbors(i) {
            let j = j as usize;
            if j >= m || !allow(i, j) {
                continue;
            }
            let nd = d + pos[i].distance(pos[j]);
            if nd < dist[j] && nd <= reach {
                dist[j] = nd;
                pred[j] = i as u32;
                heap.push(Candidate {
                    priority: -nd,
                    node: j as u32,
                    sign: 0.0,
                    kind: Kind::Flood,
                });
            }
        }
    }
    (dist, pred)
}

/// Stage II: surface orientation assignment.
///
/// Each non-scalp surface node gets a *rule direction* `t` from its region: loose → gravity
/// (`opts.gravity`, −Y); gathering → toward the interface with its constrained region (along
/// the shortest surface-graph path to the interface); constrained → away from that interface.
/// Parting nodes use the boundary-curve rule instead: along Ω's outward normal (hair rises off
/// the scalp at a parting before it turns away from it); nodes within `opts.parting_reach`
/// (surface-graph distance) of a parting node point away from the parting (along the shortest
/// path from it). Nodes where the rule is clear
/// (`|d·t̂| ≥ opts.seed_threshold` and the Stage I direction is anisotropic) are seeds and take
/// `sign(d·t)`. Signs then propagate in confidence order (a
/// priority flood, i.e. a maximum spanning tree of `|dᵢ·oⱼ|·anisotropyᵢ`): a node takes the sign
/// that agrees best with the neighbour that reaches it first. Scalp nodes are excluded (they get
/// their outward normal, Stage III's boundary condition). Edges cut by barriers are absent from
/// the graph, so signs never propagate across a parting.
///
/// **Constrained regions** (groups with a gathering interface) are oriented first and by
/// consistency, not node by node: "away from the interface" is decisive along a ponytail's
/// tail but perpendicular to a bun's coil, where per-node seeds would take arbitrary signs and
/// break the coil into opposing pieces. The region is split into pieces along which the
/// directions agree (`|dᵢ·dⱼ| ≥ opts.piece_agreement`), each piece is oriented by one flood
/// and takes the sign of its anisotropy-weighted rule vote; a large piece whose vote is
/// indecisive is a coil and `opts.coil_wrap` chooses its sense (see [`crate::CoilWrap`];
/// docs/decisions/004-stage2-constrained-pieces.md).
/// These nodes then act as sources of the flood above.
pub fn stage2_orient_surface(
    graph: &SampleGraph,
    inputs: &SurfaceInputs,
    stage1: &StageOne,
    opts: &DiffusionOptions,
) -> Result<StageTwo, DiffuseError> {
    let m = graph.surface_count();
    inputs.validate(m)?;
    let pos = graph.positions();
    let regions = &inputs.regions;
    let dirs = &stage1.directions;
    let gravity = opts.gravity.normalize_or_zero();
    let mut report = OrientReport::default();

    // Rule directions for gathering/constrained nodes: multi-source Dijkstra from the interface
    // within each group, then t = position of an ancestor a few hops closer to the interface.
    let mut rule = vec![Vec3::ZERO; m];
    for i in 0..m {
        if regions[i] == Region::Loose {
            rule[i] = gravity;
        }
    }
    let mut groups: Vec<u32> = regions.iter().filter_map(Region::group).collect();
    groups.sort_unstable();
    groups.dedup();
    let mut with_interface = Vec::new();
    for g in groups {
        let in_group = |i: usize| regions[i].group() == Some(g);
        let is_gathering =
            |i: usize| matches!(regions[i], Region::Gathering { group } if group == g);
        let interface: Vec<usize> = (0..m)
            .filter(|&i| in_group(i) && on_tie_interface(graph, regions, i))
            .collect();
        if interface.is_empty() {
            report.groups_without_interface += 1;
            for i in (0..m).filter(|&i| in_group(i)) {
                rule[i] = gravity;
            }
            continue;
        }
        with_interface.push(g);
        let (_, pred) = surface_dijkstra(graph, pos, m, interface, f32::INFINITY, |i, j| {
            in_group(j) && is_gathering(j) == is_gathering(i)
        });
        for i in (0..m).filter(|&i| in_group(i)) {
            let mut a = i;
            for _ in 0..opts.rule_hops {
                if pred[a] == u32::MAX {
                    break;
                }
                a = pred[a] as usize;
            }
            let toward = (pos[a] - pos[i]).normalize_or_zero();
            rule[i] = if is_gathering(i) { toward } else { -toward };
        }
    }

    // Near a parting, hair flows away from it (the boundary-curve rule): multi-source Dijkstra
    // from the parting nodes over non-scalp surface edges (barrier-cut edges are absent), and
    // for nodes within `opts.parting_reach` the rule points away from an ancestor a few hops
    // closer to the parting.
    if opts.parting_reach > 0.0 && inputs.parting.iter().any(|&p| p) {
        let reach = opts.parting_reach;
        let sources = (0..m).filter(|&i| inputs.parting[i] && regions[i] != Region::Scalp);
        let (_, pred) = surface_dijkstra(graph, pos, m, sources, reach, |_, j| {
            regions[j] != Region::Scalp
        });
        for i in 0..m {
            if inputs.parting[i] || pred[i] == u32::MAX {
                continue;
            }
            let mut a = i;
            for _ in 0..opts.rule_hops {
                if pred[a] == u32::MAX {
                    break;
                }
                a = pred[a] as usize;
            }
            let away = (pos[i] - pos[a]).normalize_or_zero();
            if away != Vec3::ZERO {
                rule[i] = away;
            }
        }
    }

    let mut piece_sign = orient_constrained_pieces(
        graph,
        inputs,
        stage1,
        &rule,
        &with_interface,
        opts,
        &mut report,
    );
    if opts.loose_signs == LooseSigns::PieceVote {
        orient_loose_pieces(
            graph,
            inputs,
            stage1,
            &rule,
            opts,
            &mut piece_sign,
            &mut report,
        );
    }

    // Priority flood.
    let mut orient = vec![Vec3::ZERO; m];
    let mut done = vec![false; m];
    let mut heap = BinaryHeap::new();
    for i in 0..m {
        if regions[i] == Region::Scalp {
            orient[i] = inputs.normals[i].normalize_or_zero();
            done[i] = true;
            continue;
        }
        if dirs[i] == Vec3::ZERO {
            done[i] = true; // no direction to orient
            continue;
        }
        if piece_sign[i] != 0.0 {
            // Oriented with its piece: first out of the heap, a source for its neighbours.
            heap.push(Candidate {
                priority: PIECE_PRIORITY,
                node: i as u32,
                sign: piece_sign[i],
                kind: Kind::Piece,
            });
            continue;
        }
        // Parting nodes follow the boundary-curve rule instead of their region's: hair rises off
        // the scalp at a parting before it turns away from it, so it points along Ω's outward
        // normal there (gravity would give the wrong sign).
        let t = if inputs.parting[i] {
            inputs.normals[i]
        } else {
            rule[i]
        };
        let s = dirs[i].dot(t);
        if s.abs() >= opts.seed_threshold && stage1.anisotropy[i] >= opts.seed_min_anisotropy {
            heap.push(Candidate {
                priority: 2.0 + s.abs() * stage1.anisotropy[i],
                node: i as u32,
                sign: s.signum(),
                kind: Kind::Seed,
            });
        }
    }
    while let Some(c) = heap.pop() {
        let i = c.node as usize;
        if done[i] {
            continue;
        }
        done[i] = true;
        orient[i] = dirs[i] * c.sign;
        if c.kind == Kind::Piece {
            report.constrained_by_piece += 1;
        } else if c.kind == Kind::Seed {
            report.seeds += 1;
        } else {
            report.propagated += 1;
            if dirs[i].dot(rule[i]) * c.sign < 0.0 {
                report.disagree_with_rule += 1;
            }
        }
        for &j in graph.neighbors(i) {
            let j = j as usize;
            if j >= m || done[j] {
                continue;
            }
            let s = dirs[j].dot(orient[i]);
            heap.push(Candidate {
                priority: s.abs() * stage1.anisotropy[j].max(1e-3),
                node: j as u32,
                sign: if s >= 0.0 { 1.0 } else { -1.0 },
                kind: Kind::Flood,
            });
        }
    }
    for i in 0..m {
        if !done[i] {
            // A component without seeds: orient by the rule however weak, else canonically.
            let s = dirs[i].dot(rule[i]);
            orient[i] = if s != 0.0 {
                dirs[i] * s.signum()
            } else {
                canonical_sign(dirs[i])
            };
            report.fallback += 1;
        }
    }
    Ok(StageTwo {
        orientations: orient,
        report,
    })
}

/// Heap priority of nodes oriented with their constrained piece (above every seed's `2 + …`).
const PIECE_PRIORITY: f32 = 4.0;

/// Grows one piece from `root` (sign +1) by a priority flood over the graph: a neighbour `j`
/// of an oriented node `i` joins when `joins(i, j)`, it is unsigned (`sign[j] == 0`) and the
/// directions agree (`|dⱼ·oᵢ| ≥ agreement`), with the sign that makes it agree and priority
/// `|dⱼ·oᵢ|·aⱼ`. The piece's nodes get their signs in `sign` and are listed in `piece`.
#[allow(clippy::too_many_arguments)]
fn grow_piece(
    graph: &SampleGraph,
    dirs: &[Vec3],
    anis: &impl Fn(usize) -> f32,
    joins: impl Fn(usize, usize) -> bool,
    root: usize,
    agreement: f32,
    sign: &mut [f32],
    piece: &mut Vec<usize>,
    heap: &mut BinaryHeap<Candidate>,
) {
    piece.clear();
    heap.clear();
    heap.push(Candidate {
        priority: f32::INFINITY,
        node: root as u32,
        sign: 1.0,
        kind: Kind::Flood,
    });
    while let Some(c) = heap.pop() {
        let i = c.node as usize;
        if sign[i] != 0.0 {
            continue;
        }
        sign[i] = c.sign;
        piece.push(i);
        let oi = dirs[i] * c.sign;
        for &j in graph.neighbors(i) {
            let j = j as usize;
            if !joins(i, j) || sign[j] != 0.0 {
                continue;
            }
            let s = dirs[j].dot(oi);
            if s.abs() < agreement {
                continue;
            }
            heap.push(Candidate {
                priority: s.abs() * anis(j),
                node: j as u32,
                sign: if s >= 0.0 { 1.0 } else { -1.0 },
                kind: Kind::Flood,
            });
        }
    }
}

/// The pieces of a set of surface nodes (see [`orient_constrained_pieces`]): grown by
/// [`grow_piece`] over the edges `joins` allows, each started at the most decisive member not
/// yet signed (largest `|dᵢ·tᵢ|·aᵢ`, `t` = `rule`; ties by index).
struct Pieces<'a> {
    graph: &'a SampleGraph,
    dirs: &'a [Vec3],
    rule: &'a [Vec3],
    agreement: f32,
}

impl Pieces<'_> {
    /// Grows every piece of the `member` nodes in turn and hands it to `each` with the signs
    /// (consistent inside the piece) for it to vote on.
    fn each(
        &self,
        anis: &impl Fn(usize) -> f32,
        member: &impl Fn(usize) -> bool,
        joins: impl Fn(usize, usize) -> bool,
        sign: &mut [f32],
        mut each: impl FnMut(&[usize], &mut [f32]),
    ) {
        let decisive = |i: usize| self.dirs[i].dot(self.rule[i]).abs() * anis(i);
        let mut order: Vec<usize> = (0..self.graph.surface_count())
            .filter(|&i| member(i))
            .collect();
        order.sort_by(|&a, &b| decisive(b).total_cmp(&decisive(a)).then(a.cmp(&b)));
        let (mut piece, mut heap) = (Vec::new(), BinaryHeap::new());
        for &root in &order {
            if sign[root] != 0.0 {
                continue;
            }
            grow_piece(
                self.graph,
                self.dirs,
                anis,
                &joins,
                root,
                self.agreement,
                sign,
                &mut piece,
                &mut heap,
            );
            each(&piece, sign);
        }
    }
}

/// Orients the constrained nodes of every group with a gathering interface by consistency:
/// returns per surface node `±1` (orientation = sign × Stage I direction) or 0 (not oriented
/// here).
///
/// The members (constrained, with a direction, not a parting node) are split into *pieces*
/// by a priority flood (maximum spanning forest of `|dᵢ·oⱼ|·aᵢ`, `a` = anisotropy) that only
/// crosses edges with `|dᵢ·oⱼ| ≥ opts.piece_agreement`, each piece started at its most
/// decisive remaining node (largest `|dᵢ·tᵢ|·aᵢ`, `t` = rule). Inside a piece the signs are
/// consistent along the flow, so a closed coil gets one wrap and no seam. Each piece then
/// takes the sign of its rule vote `V = Σ aᵢ oᵢ·tᵢ`; pieces of at least [`MIN_PIECE_NODES`]
/// nodes with `|V| / Σ aᵢ < opts.coil_coherence` are coils, flipped again under
/// [`CoilWrap::Reverse`].
fn orient_constrained_pieces(
    graph: &SampleGraph,
    inputs: &SurfaceInputs,
    stage1: &StageOne,
    rule: &[Vec3],
    groups: &[u32],
    opts: &DiffusionOptions,
    report: &mut OrientReport,
) -> Vec<f32> {
    let m = graph.surface_count();
    let dirs = &stage1.directions;
    let anis = |i: usize| stage1.anisotropy[i].max(1e-3);
    let group_of = |i: usize| match inputs.regions[i] {
        Region::Constrained { group } => Some(group),
        _ => None,
    };
    let member = |i: usize| {
        group_of(i).is_some_and(|g| groups.binary_search(&g).is_ok())
            && dirs[i] != Vec3::ZERO
            && !inputs.parting[i]
    };
    let mut sign = vec![0.0f32; m];
    let joins = |i: usize, j: usize| j < m && member(j) && group_of(j) == group_of(i);
    let pieces = Pieces {
        graph,
        dirs,
        rule,
        agreement: opts.piece_agreement,
    };
    pieces.each(&anis, &member, joins, &mut sign, |piece, sign| {
        let (vote, total) = piece.iter().fold((0.0f64, 0.0f64), |(v, t), &i| {
            let a = f64::from(anis(i));
            (v + a * f64::from(sign[i] * dirs[i].dot(rule[i])), t + a)
        });
        let coherence = if total > 0.0 { vote.abs() / total } else { 0.0 } as f32;
        let coil = piece.len() >= MIN_PIECE_NODES && coherence < opts.coil_coherence;
        let flip = (vote < 0.0) != (coil && opts.coil_wrap == CoilWrap::Reverse);
        if flip {
            for &i in piece {
                sign[i] = -sign[i];
            }
        }
        report.constrained_pieces += 1;
        if coil {
            report.coil_pieces += 1;
        }
        if piece.len() >= MIN_PIECE_NODES {
            report.piece_coherence.push(coherence);
        }
    });
    sign
}

/// [`LooseSigns::PieceVote`]: splits the loose nodes not yet signed (with a direction, not
/// parting nodes) into pieces as [`orient_constrained_pieces`] does and gives each piece of at
/// least [`MIN_PIECE_NODES`] nodes the sign of its vote `Σ aᵢ oᵢ·tᵢ` (`t` = the loose rule:
/// gravity, or away from a parting within its reach); smaller pieces are left to the flood.
fn orient_loose_pieces(
    graph: &SampleGraph,
    inputs: &SurfaceInputs,
    stage1: &StageOne,
    rule: &[Vec3],
    opts: &DiffusionOptions,
    sign: &mut [f32],
    report: &mut OrientReport,
) {
    let m = graph.surface_count();
    let dirs = &stage1.directions;
    let anis = |i: usize| stage1.anisotropy[i].max(1e-3);
    let fresh: Vec<bool> = (0..m).map(|i| sign[i] == 0.0).collect();
    let member = |i: usize| {
        fresh[i]
            && inputs.regions[i] == Region::Loose
            && dirs[i] != Vec3::ZERO
            && !inputs.parting[i]
    };
    let pieces = Pieces {
        graph,
        dirs,
        rule,
        agreement: opts.piece_agreement,
    };
    pieces.each(
        &anis,
        &member,
        |_, j| j < m && member(j),
        sign,
        |piece, sign| {
            let vote: f64 = piece
                .iter()
                .map(|&i| f64::from(anis(i) * sign[i] * dirs[i].dot(rule[i])))
                .sum();
            if piece.len() < MIN_PIECE_NODES || vote == 0.0 {
                // Too small to vote: left to the flood (marked as visited with NaN, cleared below).
                for &i in piece {
                    sign[i] = f32::NAN;
                }
                return;
            }
            report.loose_pieces += 1;
            if vote < 0.0 {
                for &i in piece {
                    sign[i] = -sign[i];
                }
            }
        },
    );
    for s in sign.iter_mut() {
        if s.is_nan() {
            *s = 0.0;
        }
    }
}

/// Result of Stage III.
#[derive(Clone, Debug)]
pub struct StageThree {
    /// Unit orientation per graph node (surface nodes first, then volume nodes); zero only for
    /// nodes in components that carry no anchor at all.
    pub orientations: Vec<Vec3>,
    /// Solver report.
    pub solve: SolveReport,
}

/// Stage III: volume orientation diffusion.
///
/// Minimises over the whole graph
///
/// `Σ_(i,j) wᵢⱼ ‖oᵢ − oⱼ‖² + w_t Σ_surface∖scalp ‖oᵢ − oᵢ⁰‖² + w_n Σ_scalp ‖oᵢ − nᵢ‖²`
///
/// (paper Eq. 6; `oᵢ⁰` from Stage II, `nᵢ` the outward scalp normal; `wᵢⱼ` as in
/// [`stage1_surface_directions`], with `h` the mean length of all the graph's edges), three
/// scalar systems with one matrix, then normalises. Surface nodes without a Stage II
/// orientation are free.
///
/// With `opts.scalp_boundary` = [`ScalpBoundary::Gathered`] (the default) the scalp target
/// `nᵢ` of a scalp node under gathering hair is replaced by a direction leaning into the scalp's
/// tangent plane, along the gathered flow above it, except near the hairline (where hair rises
/// off the scalp as in the paper): our refinement for thin gathered shells, see
/// [`ScalpBoundary`].
pub fn stage3_volume_orientations(
    graph: &SampleGraph,
    inputs: &SurfaceInputs,
    stage2: &StageTwo,
    opts: &DiffusionOptions,
) -> Result<StageThree, DiffuseError> {
    let n = graph.len();
    let m = graph.surface_count();
    inputs.validate(m)?;
    let mut anchor = vec![0.0f64; n];
    let mut b = vec![[0.0f64; 3]; n];
    let scalp_targets = scalp_targets(graph, inputs, stage2, opts)?;
    for i in 0..m {
        let (o, w) = if inputs.regions[i] == Region::Scalp {
            scalp_targets[i]
        } else {
            (stage2.orientations[i], opts.w_surface)
        };
        if o == Vec3::ZERO {
            continue;
        }
        anchor[i] = w;
        b[i] = [w * f64::from(o.x), w * f64::from(o.y), w * f64::from(o.z)];
    }
    // Warm start: every node starts at the anchored surface value of its graph neighbourhood
    // (a breadth-first flood from the anchors), which cuts CG iterations several-fold.
    let x0 = flood_initial_guess(graph, &stage2.orientations);
    let sys = AnchoredLaplacian::new(graph, n, &anchor, opts.edge_weights);
    let (x, solve) = sys.solve(&b, Some(&x0), opts.solver)?;
    let orientations = x
        .iter()
        .map(|v| Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32).normalize_or_zero())
        .collect();
    Ok(StageThree {
        orientations,
        solve,
    })
}

/// Stage III target and weight of every scalp node (entries of other nodes are unused).
///
/// [`ScalpBoundary::Normal`] (the paper): `(nᵢ, w_n)`.
///
/// [`ScalpBoundary::Gathered`]: hair pulled toward a tie lies on the scalp, so where the
/// nearest oriented non-scalp surface node `j` of scalp node `i` is gathering, the target
/// leans from `nᵢ` into the scalp's tangent plane:
///
/// `targetᵢ = sin βᵢ nᵢ + cos βᵢ t̂ᵢ`, `βᵢ = lift + (90° − lift) exp(−dᵢ / root_length)`,
///
/// with `t̂ᵢ` the unit projection of `oⱼ` (Stage II) onto the tangent plane and `dᵢ` the
/// distance from the hairline over scalp–scalp graph edges (hairline = scalp nodes whose nearest
/// non-scalp surface node is within `hairline_rim`, where Ω thins out to its rim). At the
/// hairline every hair is rooted nearby and rises (β → 90°, the normal); farther in, hair
/// rooted upstream passes over the scalp and dominates. Weight stays `w_n`. Scalp nodes under
/// loose or constrained hair keep the normal.
fn scalp_targets(
    graph: &SampleGraph,
    inputs: &SurfaceInputs,
    stage2: &StageTwo,
    opts: &DiffusionOptions,
) -> Result<Vec<(Vec3, f64)>, DiffuseError> {
    let m = graph.surface_count();
    let pos = graph.positions();
    let mut out: Vec<(Vec3, f64)> = (0..m)
        .map(|i| (stage2.orientations[i], opts.w_scalp))
        .collect();
    let ScalpBoundary::Gathered {
        lift_deg,
        hairline_rim,
        root_length,
    } = opts.scalp_boundary
    else {
        return Ok(out);
    };
    let valid = (0.0..=90.0).contains(&lift_deg)
        && hairline_rim.is_finite()
        && hairline_rim >= 0.0
        && root_length.is_finite()
        && root_length > 0.0;
    if !valid {
        let (name, value, expected) = if !(0.0..=90.0).contains(&lift_deg) {
            (
                "diffusion.scalp_boundary.lift_deg",
                lift_deg,
                "[0, 90] degrees",
            )
        } else if !(hairline_rim.is_finite() && hairline_rim >= 0.0) {
            (
                "diffusion.scalp_boundary.hairline_rim",
                hairline_rim,
                "a finite length ≥ 0 metres",
            )
        } else {
            (
                "diffusion.scalp_boundary.root_length",
                root_length,
                "a finite length > 0 metres",
            )
        };
        return Err(DiffuseError::InvalidOption {
            name,
            value: value.to_string(),
            expected,
        });
    }
    let is_scalp = |i: usize| i < m && inputs.regions[i] == Region::Scalp;
    let outer: Vec<usize> = (0..m)
        .filter(|&i| !is_scalp(i) && stage2.orientations[i] != Vec3::ZERO)
        .collect();
    let any_gathering = outer
        .iter()
        .any(|&i| matches!(inputs.regions[i], Region::Gathering { .. }));
    if !any_gathering || !(0..m).any(is_scalp) {
        return Ok(out);
    }
    let pts: Vec<[f32; 3]> = outer.iter().map(|&i| pos[i].to_array()).collect();
    let tree = kiddo::ImmutableKdTree::<f32, 3>::new_from_slice(&pts)
        .map_err(|e| DiffuseError::Internal(format!("kd-tree of the surface nodes: {e:?}")))?;
    let one = std::num::NonZero::new(1).expect("1 > 0");
    // Nearest oriented non-scalp surface node of every scalp node and its distance.
    let mut nearest = vec![(usize::MAX, f32::INFINITY); m];
    for i in (0..m).filter(|&i| is_scalp(i)) {
        let found = tree
            .query(&pos[i].to_array())
            .nearest_n::<kiddo::SquaredEuclidean<f32>>(one)
            .execute();
        if let Some(nb) = found.first() {
            nearest[i] = (outer[nb.item as usize], nb.distance.sqrt());
        }
    }
    // Distance from the hairline over scalp–scalp edges (multi-source Dijkstra).
    let hairline = (0..m).filter(|&i| is_scalp(i) && nearest[i].1 <= hairline_rim);
    let (dist, _) = surface_dijkstra(graph, pos, m, hairline, f32::INFINITY, |_, j| is_scalp(j));
    let lift = lift_deg.to_radians();
    for i in 0..m {
        let (j, _) = nearest[i];
        if !is_scalp(i) || out[i].0 == Vec3::ZERO || j == usize::MAX {
            continue;
        }
        if !matches!(inputs.regions[j], Region::Gathering { .. }) {
            continue;
        }
        let n = out[i].0;
        let o = stage2.orientations[j];
        let Some(t) = (o - n * o.dot(n)).try_normalize() else {
            continue;
        };
        let rooted = (-dist[i] / root_length).exp(); // 0 where no hairline was found (d = ∞)
        let beta = lift + (std::f32::consts::FRAC_PI_2 - lift) * rooted;
        out[i].0 = (n * beta.sin() + t * beta.cos()).normalize_or(n);
    }
    Ok(out)
}

fn flood_initial_guess(graph: &SampleGraph, surface: &[Vec3]) -> Vec<[f64; 3]> {
    let n = graph.len();
    let mut x = vec![[0.0f64; 3]; n];
    let mut seen = vec![false; n];
    let mut queue = std::collections::VecDeque::new();
    for (i, o) in surface.iter().enumerate() {
        if *o != Vec3::ZERO {
            x[i] = [f64::from(o.x), f64::from(o.y), f64::from(o.z)];
            seen[i] = true;
            queue.push_back(i);
        }
    }
    while let Some(i) = queue.pop_front() {
        for &j in graph.neighbors(i) {
            let j = j as usize;
            if !seen[j] {
                seen[j] = true;
                x[j] = x[i];
                queue.push_back(j);
            }
        }
    }
    x
}

//! Shared by `tests/diffuse.rs` and `cargo xtask lab diffuse-*`: a hair-synth case turned into
//! perfect surface inputs for the diffusion, and the oriented error of the volume field against
//! the GT strands, by two metrics ([`Score`]): **knn** (GT at a node = normalised mean tangent of
//! the [`GT_K`] nearest GT points, nearest within [`GT_MAX_DISTANCE`]) and **coarse** (GT =
//! `hair_synth::Reference::coarse(p, GT_FIELD_RADIUS).orientation`, the tangents averaged over
//! a 5 mm ball — what a direction field can represent where strands interleave, e.g. curls
//! with a random phase per strand).

use std::sync::Arc;

use glam::Vec3;
use hair_align::{HairVolume, SubtractOptions, subtract_bust};
use hair_diffuse::Region;
use hair_diffuse::{
    Diffusion, DiffusionOptions, EdgeFilter, GraphOptions, NodeOptions, Nodes, SampleGraph,
    StageTwo, VertexData, build_graph, diffuse, sample_nodes, stage1_surface_directions,
    stage3_volume_orientations,
};
use hair_mesh::io::read_mesh;
use hair_mesh::{Sym3, TriMesh, Validation};
use hair_semantics::BarrierSet;
use hair_synth::Region as GtRegion;
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use std::num::NonZero;

/// Ω vertices within this distance of the GT parting barrier strip are parting nodes.
///
/// # Units
/// Metres.
pub const PARTING_BAND: f32 = 0.01;
/// GT orientation at a point: mean tangent of this many nearest GT points.
pub const GT_K: usize = 8;
/// Volume nodes farther than this from every GT point are not scored.
///
/// # Units
/// Metres.
pub const GT_MAX_DISTANCE: f32 = 0.01;
/// Node count of the sample graph in these tests.
pub const TARGET_SAMPLES: usize = 10_000;

/// A GT case: the LRM-like surface and the GT strand points.
pub struct Case {
    /// Style name.
    pub name: String,
    /// `full.glb` (envelope ∪ bust).
    pub full: TriMesh,
    /// GT strand points.
    pub points: Vec<Vec3>,
    /// GT unit tangents (root → tip), per point.
    pub tangents: Vec<Vec3>,
    /// GT region per point.
    pub regions: Vec<GtRegion>,
    /// GT parting curve on the scalp.
    pub parting: Option<Vec<Vec3>>,
    /// The GT as hair-synth's queryable reference (coarse-grained field).
    pub reference: Arc<hair_synth::Reference>,
}

impl Case {
    /// A committed fixture `fixtures/synth/<style>/`.
    pub fn fixture(style: &str) -> Case {
        Case::from_dir(style, &crate::fixtures::synth_case(style))
    }

    /// A case written by `hair_synth::write_case` in `dir` (`full.glb`, `gt.hair`, `gt.json`),
    /// e.g. the full-size ones under `target/synth/<style>/`.
    pub fn from_dir(style: &str, dir: &std::path::Path) -> Case {
        let full = read_mesh(&dir.join("full.glb"), Validation::Clean)
            .expect("full.glb")
            .0;
        let groom = hair_groom::read_groom(dir.join("gt.hair")).expect("gt.hair");
        let gt: hair_synth::GtJson =
            serde_json::from_str(&std::fs::read_to_string(dir.join("gt.json")).expect("gt.json"))
                .expect("gt.json parses");
        let pts = groom.points().to_vec();
        let offs = groom.offsets();
        let mut tangents = Vec::with_capacity(pts.len());
        let mut regions = Vec::with_capacity(pts.len());
        for (s, w) in offs.windows(2).enumerate() {
            tangents.extend(hair_synth::polyline_tangents(&pts[w[0]..w[1]]));
            for k in 0..w[1] - w[0] {
                let tied = gt.tie_index[s] >= 0 && k as i64 >= gt.tie_index[s];
                regions.push(if tied {
                    GtRegion::Constrained
                } else {
                    gt.strand_region[s]
                });
            }
        }
        Case {
            name: style.into(),
            full,
            points: pts,
            tangents,
            regions,
            parting: gt
                .parting
                .map(|p| p.into_iter().map(Vec3::from_array).collect()),
            reference: Arc::new(hair_synth::Reference::load(dir).expect("GT reference")),
        }
    }

    /// A generated case at [`hair_synth::SynthOptions::small`].
    pub fn generated(style: hair_synth::Style) -> Case {
        Case::generated_with(style, &hair_synth::SynthOptions::small())
    }

    /// A generated case with explicit options (e.g. [`hair_synth::SynthOptions::medium`]).
    pub fn generated_with(style: hair_synth::Style, opts: &hair_synth::SynthOptions) -> Case {
        let c = hair_synth::generate(style, opts).expect("generate");
        Case {
            name: style.name().into(),
            tangents: c.tangents(),
            points: c.groom.points().to_vec(),
            regions: c.regions.clone(),
            parting: c.parting.clone(),
            reference: Arc::new(hair_synth::Reference::from_case(&c)),
            full: c.full,
        }
    }
}

/// Which part of the method to switch off.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ablation {
    /// The full method.
    None,
    /// No Stage II: Stage III takes the Stage I principal directions with their arbitrary
    /// (canonical eigenvector) signs.
    NoStageTwo,
    /// No Stage II: Stage I directions with signs made consistent by a BFS over the surface
    /// graph, each component's global sign chosen by majority agreement with gravity (the
    /// kindest sign-only variant).
    NoStageTwoBfs,
    /// No barriers: neither the parting barrier nor the inside-Ω edge pruning.
    NoBarriers,
    /// Only the parting barrier removed (inside-Ω pruning kept).
    NoPartingBarrier,
}

struct Filter<'a> {
    vol: &'a HairVolume,
    barrier: Option<&'a BarrierSet>,
    inside: bool,
}

impl EdgeFilter for Filter<'_> {
    fn crosses_barrier(&self, p: Vec3, q: Vec3) -> bool {
        self.barrier.is_some_and(|b| b.crosses(p, q))
    }
    fn inside_volume(&self, p: Vec3) -> bool {
        !self.inside || self.vol.sdf.sample(p) < 0.5 * self.vol.sdf.grid().voxel
    }
}

/// GT orientation lookup.
pub struct Gt {
    tree: ImmutableKdTree<f32, 3>,
    tangents: Vec<Vec3>,
    regions: Vec<GtRegion>,
    /// The GT reference (coarse-grained queries at any radius).
    pub reference: Arc<hair_synth::Reference>,
}

impl Gt {
    fn new(case: &Case) -> Gt {
        let pts: Vec<[f32; 3]> = case.points.iter().map(|p| p.to_array()).collect();
        Gt {
            tree: ImmutableKdTree::new_from_slice(&pts).expect("kd-tree"),
            tangents: case.tangents.clone(),
            regions: case.regions.clone(),
            reference: case.reference.clone(),
        }
    }
    /// Coarse-grained GT orientation at `p`
    /// (`Reference::coarse(p, GT_FIELD_RADIUS).orientation`), if GT points lie within
    /// [`hair_synth::GT_FIELD_RADIUS`] and their tangents do not cancel.
    pub fn coarse_at(&self, p: Vec3) -> Option<Vec3> {
        let c = self.reference.coarse(p, hair_synth::GT_FIELD_RADIUS)?;
        (c.orientation != Vec3::ZERO).then_some(c.orientation)
    }
    /// The full coarse-grained GT at `p` (coherence, anisotropy, count).
    pub fn coarse(&self, p: Vec3) -> Option<hair_synth::CoarseGt> {
        self.reference.coarse(p, hair_synth::GT_FIELD_RADIUS)
    }
    /// Nearest GT point and its distance (metres).
    pub fn nearest(&self, p: Vec3) -> (usize, f32) {
        let found = self
            .tree
            .query(&p.to_array())
            .nearest_n::<SquaredEuclidean<f32>>(NonZero::new(1).expect("1 > 0"))
            .execute();
        let r = &found[0];
        (r.item as usize, r.distance.sqrt())
    }
    /// GT tangent of point `j`.
    pub fn tangents_of(&self, j: usize) -> Vec3 {
        self.tangents[j]
    }
    /// GT orientation at `p` (mean of the [`GT_K`] nearest tangents) if the nearest GT point is
    /// within [`GT_MAX_DISTANCE`].
    pub fn orientation_at(&self, p: Vec3) -> Option<Vec3> {
        let found = self
            .tree
            .query(&p.to_array())
            .nearest_n::<SquaredEuclidean<f32>>(NonZero::new(GT_K).expect("k > 0"))
            .execute();
        let first = found.first()?;
        if first.distance.sqrt() > GT_MAX_DISTANCE {
            return None;
        }
        let s: Vec3 = found.iter().map(|r| self.tangents[r.item as usize]).sum();
        s.try_normalize()
    }
}

/// Mean and p90 oriented error (degrees) over the scored nodes.
#[derive(Clone, Copy, Debug)]
pub struct Errors {
    /// Nodes scored.
    pub samples: usize,
    /// Mean error, degrees.
    pub mean: f64,
    /// 90th percentile (nearest rank), degrees.
    pub p90: f64,
    /// Share of the scored nodes more than 90° off: the field's sign is wrong there (a strand
    /// following it as it is runs tip → root).
    pub reversed: f64,
}

impl std::fmt::Display for Errors {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "mean {:.2}°, p90 {:.2}° over {} volume nodes",
            self.mean, self.p90, self.samples
        )
    }
}

/// Everything computed once per case.
pub struct Setup {
    /// Ω.
    pub vol: HairVolume,
    /// Graph nodes and perfect inputs.
    pub nodes: Nodes,
    /// GT lookup.
    pub gt: Gt,
    /// Parting barrier (empty without a parting).
    pub barrier: BarrierSet,
    /// Options of the sample graph (default: [`GraphOptions::default`]).
    pub graph_options: GraphOptions,
}

fn segment_distance(p: Vec3, a: Vec3, b: Vec3) -> f32 {
    let ab = b - a;
    let t = ((p - a).dot(ab) / ab.length_squared().max(1e-12)).clamp(0.0, 1.0);
    p.distance(a + ab * t)
}

impl Setup {
    /// Ω, nodes with perfect inputs, GT lookup and barrier of `case`.
    pub fn new(case: &Case) -> Setup {
        Setup::with_samples(case, TARGET_SAMPLES)
    }

    /// [`Setup::new`] with `target_samples` graph nodes.
    pub fn with_samples(case: &Case, target_samples: usize) -> Setup {
        Setup::with_node_options(
            case,
            &NodeOptions::default().with_target_samples(target_samples),
        )
    }

    /// [`Setup::new`] with explicit node options (count, sampler seed).
    pub fn with_node_options(case: &Case, node_options: &NodeOptions) -> Setup {
        let (bust, scalp) = crate::fixtures::bust();
        let vol = subtract_bust(&case.full, &bust, &scalp, &SubtractOptions::default()).expect("Ω");
        let gt = Gt::new(case);
        let barrier = match &case.parting {
            Some(curve) => BarrierSet::new(parting_strip(curve, &scalp)),
            None => BarrierSet::empty(),
        };
        let omega = &vol.mesh;
        let nv = omega.vertex_count();
        let mut tensors = Vec::with_capacity(nv);
        let mut regions = Vec::with_capacity(nv);
        let mut parting = Vec::with_capacity(nv);
        for (v, &p) in omega.positions().iter().enumerate() {
            let (j, _) = gt.nearest(p);
            tensors.push(Sym3::from_direction(gt.tangents[j]));
            regions.push(if vol.scalp[v] {
                Region::Scalp
            } else {
                match gt.regions[j] {
                    GtRegion::Loose => Region::Loose,
                    GtRegion::Gathering => Region::Gathering { group: 0 },
                    GtRegion::Constrained => Region::Constrained { group: 0 },
                }
            });
            parting.push(barrier.distance_within(p, PARTING_BAND).is_some());
        }
        let confidence = vec![1.0f32; nv];
        let nodes = sample_nodes(
            omega,
            &vol.sdf,
            VertexData {
                tensors: &tensors,
                confidence: &confidence,
                parting: &parting,
                regions: &regions,
            },
            node_options,
        )
        .expect("nodes");
        Setup {
            vol,
            nodes,
            gt,
            barrier,
            graph_options: GraphOptions::default(),
        }
    }

    /// The sample graph with or without barriers / inside-Ω pruning.
    pub fn graph(&self, barrier: bool, inside: bool) -> SampleGraph {
        let filter = Filter {
            vol: &self.vol,
            barrier: barrier.then_some(&self.barrier),
            inside,
        };
        build_graph(
            &self.nodes.surface,
            &self.nodes.volume,
            &self.graph_options,
            &filter,
        )
        .expect("graph")
    }

    /// Runs the method with `ablation`; returns the graph and every node's orientation.
    pub fn run(&self, ablation: Ablation) -> (SampleGraph, Vec<Vec3>) {
        self.run_with(ablation, &DiffusionOptions::default())
    }

    /// [`Self::run`] with explicit options.
    pub fn run_with(
        &self,
        ablation: Ablation,
        opts: &DiffusionOptions,
    ) -> (SampleGraph, Vec<Vec3>) {
        let opts = opts.clone();
        let graph = match ablation {
            Ablation::NoBarriers => self.graph(false, false),
            Ablation::NoPartingBarrier => self.graph(false, true),
            _ => self.graph(true, true),
        };
        let inputs = &self.nodes.inputs;
        let o = match ablation {
            Ablation::NoStageTwo | Ablation::NoStageTwoBfs => {
                let s1 = stage1_surface_directions(&graph, inputs, &opts).expect("stage I");
                let mut orient: Vec<Vec3> = (0..graph.surface_count())
                    .map(|i| {
                        if inputs.regions[i] == Region::Scalp {
                            inputs.normals[i]
                        } else {
                            s1.directions[i]
                        }
                    })
                    .collect();
                if ablation == Ablation::NoStageTwoBfs {
                    bfs_consistent(&graph, inputs, &mut orient, opts.gravity);
                }
                let s2 = StageTwo {
                    orientations: orient,
                    report: Default::default(),
                };
                stage3_volume_orientations(&graph, inputs, &s2, &opts)
                    .expect("stage III")
                    .orientations
            }
            _ => {
                let d: Diffusion = diffuse(&graph, inputs, &opts).expect("diffuse");
                d.stage3.orientations
            }
        };
        (graph, o)
    }

    /// Oriented error of the volume nodes of `ablation`'s field against the GT.
    pub fn errors(&self, ablation: Ablation) -> Errors {
        self.errors_with(ablation, &DiffusionOptions::default())
    }

    /// [`Self::errors`] with explicit options.
    pub fn errors_with(&self, ablation: Ablation, opts: &DiffusionOptions) -> Errors {
        self.errors_near(ablation, opts, None)
    }

    /// [`Self::errors_with`] over the volume nodes within `zone.1` metres of the polyline
    /// `zone.0` only (e.g. the parting neighbourhood).
    pub fn errors_near(
        &self,
        ablation: Ablation,
        opts: &DiffusionOptions,
        zone: Option<(&[Vec3], f32)>,
    ) -> Errors {
        self.scored(ablation, opts, zone).knn()
    }

    /// Both metrics of `ablation` with `opts`: `(knn, coarse)`.
    pub fn scores(&self, ablation: Ablation, opts: &DiffusionOptions) -> Scores {
        self.scored(ablation, opts, None)
    }

    /// Errors split by the GT region of the nearest GT point: `[loose, gathering,
    /// constrained]`, and over all scored nodes.
    pub fn errors_by_region(
        &self,
        ablation: Ablation,
        opts: &DiffusionOptions,
    ) -> (Errors, [Errors; 3]) {
        self.scored(ablation, opts, None).by_region(Metric::Knn)
    }

    /// Both metrics' errors of every scored volume node of `ablation` with `opts`, within
    /// `zone.1` metres of the polyline `zone.0` if given.
    pub fn scored(
        &self,
        ablation: Ablation,
        opts: &DiffusionOptions,
        zone: Option<(&[Vec3], f32)>,
    ) -> Scores {
        let (graph, o) = self.run_with(ablation, opts);
        self.score_field(&graph, &o, zone)
    }

    /// Both metrics' errors of the volume nodes of `graph` for the field `o` (one orientation
    /// per graph node).
    pub fn score_field(
        &self,
        graph: &SampleGraph,
        o: &[Vec3],
        zone: Option<(&[Vec3], f32)>,
    ) -> Scores {
        let mut e = Vec::new();
        let m = graph.surface_count();
        for (&p, oi) in graph.positions()[m..].iter().zip(&o[m..]) {
            if let Some((curve, d)) = zone
                && !curve
                    .windows(2)
                    .any(|w| segment_distance(p, w[0], w[1]) <= d)
            {
                continue;
            }
            let angle = |t: Vec3| f64::from(oi.dot(t)).clamp(-1.0, 1.0).acos().to_degrees();
            let knn = self.gt.orientation_at(p).map(angle);
            let coarse = self.gt.coarse_at(p).map(angle);
            if knn.is_none() && coarse.is_none() {
                continue;
            }
            let (j, _) = self.gt.nearest(p);
            e.push(Score {
                knn,
                coarse,
                region: self.gt.regions[j],
            });
        }
        Scores(e)
    }
}

/// Which GT a node's error is measured against.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Metric {
    /// Normalised mean tangent of the [`GT_K`] nearest GT points (nearest within
    /// [`GT_MAX_DISTANCE`]).
    Knn,
    /// `Reference::coarse(p, GT_FIELD_RADIUS).orientation` (GT points within 5 mm).
    Coarse,
}

/// Oriented errors (degrees) of one volume node by both metrics (`None` where that GT is
/// undefined) and the GT region of its nearest GT point.
#[derive(Clone, Copy, Debug)]
pub struct Score {
    /// Against the k-nearest GT.
    pub knn: Option<f64>,
    /// Against the coarse-grained GT.
    pub coarse: Option<f64>,
    /// GT region of the nearest GT point.
    pub region: GtRegion,
}

/// The scores of a field's volume nodes.
#[derive(Clone, Debug)]
pub struct Scores(pub Vec<Score>);

impl Scores {
    /// Errors by `metric` over the nodes where it is defined.
    pub fn errors(&self, metric: Metric) -> Errors {
        self.0
            .iter()
            .filter_map(|s| match metric {
                Metric::Knn => s.knn,
                Metric::Coarse => s.coarse,
            })
            .collect()
    }
    /// [`Self::errors`] with [`Metric::Knn`].
    pub fn knn(&self) -> Errors {
        self.errors(Metric::Knn)
    }
    /// [`Self::errors`] with [`Metric::Coarse`].
    pub fn coarse(&self) -> Errors {
        self.errors(Metric::Coarse)
    }
    /// All nodes and per GT region `[loose, gathering, constrained]`.
    pub fn by_region(&self, metric: Metric) -> (Errors, [Errors; 3]) {
        let part = |r: GtRegion| {
            Scores(self.0.iter().filter(|s| s.region == r).copied().collect()).errors(metric)
        };
        (
            self.errors(metric),
            [
                part(GtRegion::Loose),
                part(GtRegion::Gathering),
                part(GtRegion::Constrained),
            ],
        )
    }
}

impl FromIterator<f64> for Errors {
    fn from_iter<I: IntoIterator<Item = f64>>(iter: I) -> Self {
        let mut e: Vec<f64> = iter.into_iter().collect();
        e.sort_by(f64::total_cmp);
        let n = e.len();
        Errors {
            samples: n,
            mean: e.iter().sum::<f64>() / n.max(1) as f64,
            p90: if n == 0 {
                f64::NAN
            } else {
                e[((0.9 * n as f64).ceil() as usize).clamp(1, n) - 1]
            },
            reversed: e.iter().filter(|&&x| x > 90.0).count() as f64 / n.max(1) as f64,
        }
    }
}

/// BFS over the non-scalp surface subgraph: each node's sign agrees with its BFS parent; each
/// component's global sign is then chosen so that most of it agrees with `gravity`.
fn bfs_consistent(
    graph: &SampleGraph,
    inputs: &hair_diffuse::SurfaceInputs,
    orient: &mut [Vec3],
    gravity: Vec3,
) {
    let m = graph.surface_count();
    let mut seen = vec![false; m];
    for s in 0..m {
        if seen[s] || inputs.regions[s] == Region::Scalp || orient[s] == Vec3::ZERO {
            continue;
        }
        let mut comp = vec![s];
        seen[s] = true;
        let mut head = 0;
        while head < comp.len() {
            let i = comp[head];
            head += 1;
            for &j in graph.neighbors(i) {
                let j = j as usize;
                if j >= m
                    || seen[j]
                    || inputs.regions[j] == Region::Scalp
                    || orient[j] == Vec3::ZERO
                {
                    continue;
                }
                seen[j] = true;
                if orient[j].dot(orient[i]) < 0.0 {
                    orient[j] = -orient[j];
                }
                comp.push(j);
            }
        }
        let g: f32 = comp.iter().map(|&i| orient[i].dot(gravity)).sum();
        if g < 0.0 {
            for &i in &comp {
                orient[i] = -orient[i];
            }
        }
    }
}

/// A barrier strip above the GT parting curve: from 5 mm under the scalp to 8 cm above it
/// along the scalp normal (nearest scalp vertex's normal).
pub fn parting_strip(curve: &[Vec3], scalp: &TriMesh) -> Vec<[Vec3; 3]> {
    let normals = hair_mesh::differential::vertex_normals(scalp);
    let sp = scalp.positions();
    let normal_at = |p: Vec3| -> Vec3 {
        let (k, _) = sp
            .iter()
            .enumerate()
            .map(|(k, q)| (k, q.distance_squared(p)))
            .fold((0, f32::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
        normals[k]
    };
    let bottom: Vec<Vec3> = curve.iter().map(|&p| p - normal_at(p) * 0.005).collect();
    let top: Vec<Vec3> = curve.iter().map(|&p| p + normal_at(p) * 0.08).collect();
    hair_semantics::barrier::strip_triangles(&top, &bottom)
}

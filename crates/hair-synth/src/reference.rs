//! The ground truth of a case as a queryable reference: GT strand points with their oriented
//! tangents (root → tip), region labels and strand ids in a k-d tree (kiddo).
//!
//! Built from a generated [`SynthCase`] ([`Reference::from_case`]) or from a case folder written
//! by [`crate::write_case`] ([`Reference::load`]: `gt.hair` + `gt.json`). Accuracy tests of the
//! later stages ask it "what is the GT at this point": [`Reference::nearest`],
//! [`Reference::orientation_at`] (distance-weighted mean of the k nearest oriented tangents),
//! [`Reference::coarse`] (the coarse-grained GT field: tangents averaged over a ball of
//! [`GT_FIELD_RADIUS`]), [`Reference::vertex_regions`] (GT region per mesh vertex) and
//! [`Reference::constrained_structures`] (number of tied structures).
//!
//! # Which GT a direction field is compared with
//! The nearest strand's tangent is the GT of a *strand*; where strands interleave (helical curls
//! with a random phase per strand, a twisted bun coil) the tangents of strands a millimetre
//! apart differ by up to ~130°, so it is not a field at all. Orientation-field GT is usually
//! defined on a voxel scale instead: strands are voxelised and their tangents averaged per
//! voxel. [`Reference::coarse`] is that average over a ball (smooth weights, no grid), and
//! [`GT_FIELD_RADIUS`] its default scale. Accuracy tests report both.

use std::num::NonZeroUsize;
use std::path::Path;

use glam::Vec3;
use hair_groom::Groom;
use hair_mesh::Sym3;
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rayon::prelude::*;

use crate::{GtJson, Region, SynthCase, SynthError, polyline_tangents};

/// Tie points closer than this are one constrained structure (single linkage).
///
/// # Units
/// Metres.
pub const TIE_CLUSTER_RADIUS: f32 = 0.03;

/// Default radius of the coarse-grained GT field ([`Reference::coarse`]): 5 mm, the voxel scale of
/// the orientation volumes strand-based methods are trained and evaluated on (a 128-voxel grid
/// over a ~0.6 m hair box), and about the spacing of 10k diffusion nodes in a head of hair.
///
/// # Units
/// Metres.
pub const GT_FIELD_RADIUS: f32 = 0.005;

/// The coarse-grained GT around a point ([`Reference::coarse`]): GT tangents within a radius,
/// weighted `wᵢ = (1 − dᵢ²/radius²)²`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CoarseGt {
    /// Oriented mean `normalize(Σ wᵢ tᵢ)` (root → tip; zero when the tangents cancel exactly).
    pub orientation: Vec3,
    /// Unoriented mean direction: principal eigenvector of [`CoarseGt::tensor`] (sign as
    /// [`Sym3::principal`] gives it).
    ///
    /// Not the flow where tangents spread far about it: over a helix of pitch angle α
    /// (tangent `cos α` along the axis) the axis eigenvalue is `cos² α` and the two across it
    /// `sin² α / 2`, so past α ≈ 54.7° the principal direction lies *across* the curl. GT
    /// strands are oriented: compare fields with [`CoarseGt::orientation`] (sign-folded for an
    /// unoriented field) unless the tangents' own spread is the question.
    pub direction: Vec3,
    /// `Σ wᵢ tᵢ tᵢᵀ / Σ wᵢ` (trace 1).
    pub tensor: Sym3,
    /// `|Σ wᵢ tᵢ| / Σ wᵢ` in `[0, 1]`: 1 when every tangent agrees in sign and direction.
    pub coherence: f32,
    /// `(λ₁ − λ₂) / (λ₁ + λ₂)` of [`CoarseGt::tensor`] in `[0, 1]`: 1 when the directions agree
    /// up to sign.
    pub anisotropy: f32,
    /// Number of GT points with positive weight.
    pub count: usize,
}

/// The GT at one strand point, as returned by [`Reference::nearest`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GtSample {
    /// The GT point (metres).
    pub point: Vec3,
    /// Its unit tangent, oriented root → tip (central differences of its strand).
    pub tangent: Vec3,
    /// Its region label.
    pub region: Region,
    /// Distance from the query to [`GtSample::point`].
    ///
    /// # Units
    /// Metres.
    pub distance: f32,
    /// Index of its strand in [`Reference::groom`].
    pub strand: u32,
}

/// GT points, tangents, labels and a k-d tree over the points.
///
/// Arrays are parallel, shape `[P]` with `P = groom.point_count()`.
pub struct Reference {
    groom: Groom,
    tangents: Vec<Vec3>,
    regions: Vec<Region>,
    strand_of: Vec<u32>,
    tie_index: Vec<Option<usize>>,
    parting: Option<Vec<Vec3>>,
    tree: ImmutableKdTree<f32, 3>,
}

impl std::fmt::Debug for Reference {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Reference")
            .field("strands", &self.groom.strand_count())
            .field("points", &self.groom.point_count())
            .field("parting", &self.parting.as_ref().map(Vec::len))
            .finish_non_exhaustive()
    }
}

impl Reference {
    /// The reference of a generated case (its groom, labels, ties and parting).
    pub fn from_case(case: &SynthCase) -> Reference {
        Self::build(
            case.groom.clone(),
            case.regions.clone(),
            case.tie_index.clone(),
            case.parting.clone(),
        )
    }

    /// The reference of a bare groom: every point [`Region::Loose`], no ties, no parting (e.g. a
    /// groom from another tool, to compare fields with [`Reference::coarse`]).
    pub fn from_groom(groom: Groom) -> Reference {
        let regions = vec![Region::Loose; groom.point_count()];
        let ties = vec![None; groom.strand_count()];
        Self::build(groom, regions, ties, None)
    }

    /// The reference of a case folder: `dir/gt.hair` (the GT groom) and `dir/gt.json` (per-strand
    /// region and tie index, parting curve; see [`GtJson`]).
    ///
    /// # Errors
    /// [`SynthError::Read`] when a file is missing or unreadable, or when `gt.json` does not
    /// match `gt.hair` (strand/point counts, a tie index beyond its strand).
    pub fn load(dir: &Path) -> Result<Reference, SynthError> {
        let rerr = |path: &Path, message: String| SynthError::Read {
            path: path.to_path_buf(),
            message,
        };
        let hair = dir.join("gt.hair");
        let groom = hair_groom::read_groom(&hair).map_err(|e| rerr(&hair, e.to_string()))?;
        let json = dir.join("gt.json");
        let text = std::fs::read_to_string(&json).map_err(|e| rerr(&json, e.to_string()))?;
        let gt: GtJson = serde_json::from_str(&text).map_err(|e| rerr(&json, e.to_string()))?;
        let n = groom.strand_count();
        if gt.strands != n
            || gt.points != groom.point_count()
            || gt.tie_index.len() != n
            || gt.strand_region.len() != n
        {
            return Err(rerr(
                &json,
                format!(
                    "gt.json describes {} strands / {} points ({} tie indices, {} strand regions) \
                     but gt.hair has {} strands / {} points: regenerate the case \
                     (`cargo xtask fixtures`)",
                    gt.strands,
                    gt.points,
                    gt.tie_index.len(),
                    gt.strand_region.len(),
                    n,
                    groom.point_count()
                ),
            ));
        }
        let mut regions = Vec::with_capacity(groom.point_count());
        let mut ties = Vec::with_capacity(n);
        for (i, w) in groom.offsets().windows(2).enumerate() {
            let len = w[1] - w[0];
            let tie = usize::try_from(gt.tie_index[i]).ok();
            if tie.is_some_and(|t| t > len) {
                return Err(rerr(
                    &json,
                    format!(
                        "strand {i}: tie index {} beyond its {len} points",
                        gt.tie_index[i]
                    ),
                ));
            }
            let before = tie.unwrap_or(len);
            regions.extend(std::iter::repeat_n(gt.strand_region[i], before));
            regions.extend(std::iter::repeat_n(Region::Constrained, len - before));
            ties.push(tie);
        }
        let parting = gt
            .parting
            .map(|p| p.into_iter().map(Vec3::from_array).collect());
        Ok(Self::build(groom, regions, ties, parting))
    }

    fn build(
        groom: Groom,
        regions: Vec<Region>,
        tie_index: Vec<Option<usize>>,
        parting: Option<Vec<Vec3>>,
    ) -> Reference {
        let pts = groom.points();
        let mut tangents = Vec::with_capacity(pts.len());
        let mut strand_of = Vec::with_capacity(pts.len());
        for (i, w) in groom.offsets().windows(2).enumerate() {
            tangents.extend(polyline_tangents(&pts[w[0]..w[1]]));
            strand_of.extend(std::iter::repeat_n(i as u32, w[1] - w[0]));
        }
        let arr: Vec<[f32; 3]> = pts.iter().map(|p| p.to_array()).collect();
        // An empty slice builds an empty tree; construction only fails on sizes beyond u32.
        let tree = ImmutableKdTree::new_from_slice(&arr)
            .expect("a groom's point count fits the k-d tree's index type");
        Reference {
            groom,
            tangents,
            regions,
            strand_of,
            tie_index,
            parting,
            tree,
        }
    }

    /// The GT groom (roots on the scalp, points root first).
    pub fn groom(&self) -> &Groom {
        &self.groom
    }

    /// The GT parting curve on the scalp (front to back), if the style has one.
    pub fn parting(&self) -> Option<&[Vec3]> {
        self.parting.as_deref()
    }

    /// GT tangents per point (unit, root → tip), shape `[P]`.
    pub fn tangents(&self) -> &[Vec3] {
        &self.tangents
    }

    /// GT region per point, shape `[P]`.
    pub fn regions(&self) -> &[Region] {
        &self.regions
    }

    /// Per strand: index within the strand of its first constrained point, if tied.
    pub fn tie_index(&self) -> &[Option<usize>] {
        &self.tie_index
    }

    fn sample(&self, i: usize, distance: f32) -> GtSample {
        GtSample {
            point: self.groom.points()[i],
            tangent: self.tangents[i],
            region: self.regions[i],
            distance,
            strand: self.strand_of[i],
        }
    }

    /// The GT point nearest to `p` (`None` for an empty groom or a non-finite `p`).
    pub fn nearest(&self, p: Vec3) -> Option<GtSample> {
        if self.groom.point_count() == 0 || !p.is_finite() {
            return None;
        }
        let r = self
            .tree
            .query(&p.to_array())
            .nearest_one::<SquaredEuclidean<f32>>()
            .execute();
        Some(self.sample(r.item as usize, r.distance.max(0.0).sqrt()))
    }

    /// Oriented GT orientation at `p`: `normalize(Σ wᵢ tᵢ)` over the `k` nearest GT points
    /// within `max_distance`, `wᵢ = 1 / (dᵢ + 0.1 mm)`, tangents `tᵢ` as they are (root → tip,
    /// no sign alignment). `None` when no GT point lies within `max_distance`, `k = 0`, or the
    /// tangents cancel.
    ///
    /// # Units
    /// `max_distance` in metres.
    pub fn orientation_at(&self, p: Vec3, k: usize, max_distance: f32) -> Option<Vec3> {
        let k = NonZeroUsize::new(k)?;
        if self.groom.point_count() == 0
            || !p.is_finite()
            || max_distance.is_nan()
            || max_distance < 0.0
        {
            return None;
        }
        let found = self
            .tree
            .query(&p.to_array())
            .nearest_n::<SquaredEuclidean<f32>>(k)
            .execute();
        let mut sum = glam::DVec3::ZERO;
        let mut any = false;
        for r in found {
            let d = r.distance.max(0.0).sqrt();
            if d > max_distance {
                continue;
            }
            any = true;
            sum += self.tangents[r.item as usize].as_dvec3() / (d as f64 + 1e-4);
        }
        if !any {
            return None;
        }
        sum.try_normalize().map(|v| v.as_vec3())
    }

    /// Coarse-grained GT at `p`: the GT tangents of the points within `radius`, weighted
    /// `wᵢ = (1 − dᵢ²/radius²)²`, averaged oriented (`Σ wᵢ tᵢ`) and unoriented
    /// (`Σ wᵢ tᵢ tᵢᵀ`); see [`CoarseGt`] and the module docs for why fields are compared with
    /// it. `None` when no GT point has positive weight, or for a non-finite `p` or a radius that
    /// is not positive and finite.
    ///
    /// # Units
    /// `radius` in metres ([`GT_FIELD_RADIUS`] by default).
    pub fn coarse(&self, p: Vec3, radius: f32) -> Option<CoarseGt> {
        if self.groom.point_count() == 0 || !p.is_finite() || !(radius > 0.0 && radius.is_finite())
        {
            return None;
        }
        let r2 = radius * radius;
        let found = self
            .tree
            .query(&p.to_array())
            .within::<SquaredEuclidean<f32>>(r2)
            .execute();
        let mut sum = glam::DVec3::ZERO;
        let mut tensor = Sym3::ZERO;
        let mut wsum = 0.0f64;
        let mut count = 0usize;
        for r in found {
            let u = 1.0 - f64::from(r.distance.max(0.0)) / f64::from(r2);
            if u <= 0.0 {
                continue;
            }
            let w = u * u;
            let t = self.tangents[r.item as usize];
            sum += t.as_dvec3() * w;
            tensor = tensor.add_scaled(&Sym3::from_direction(t), w as f32);
            wsum += w;
            count += 1;
        }
        if count == 0 || wsum <= 0.0 {
            return None;
        }
        let tensor = tensor.normalized_trace();
        let (direction, anisotropy) = tensor.principal();
        Some(CoarseGt {
            orientation: sum.try_normalize().map_or(Vec3::ZERO, |v| v.as_vec3()),
            direction,
            tensor,
            coherence: ((sum.length() / wsum) as f32).clamp(0.0, 1.0),
            anisotropy,
            count,
        })
    }

    /// GT region per mesh vertex: the region of the nearest GT point (in parallel).
    /// [`Region::Loose`] for a non-finite position or an empty groom.
    pub fn vertex_regions(&self, positions: &[Vec3]) -> Vec<Region> {
        positions
            .par_iter()
            .map(|&p| self.nearest(p).map_or(Region::Loose, |s| s.region))
            .collect()
    }

    /// Number of distinct constrained (tied) structures: the tie points (first constrained
    /// point of every tied strand) clustered by single linkage at [`TIE_CLUSTER_RADIUS`]
    /// (1 for ponytail, bun and half-up; 0 for untied styles).
    pub fn constrained_structures(&self) -> usize {
        let offs = self.groom.offsets();
        let pts = self.groom.points();
        let ties: Vec<Vec3> = self
            .tie_index
            .iter()
            .enumerate()
            .filter_map(|(i, t)| {
                let t = (*t)?;
                (offs[i] + t < offs[i + 1]).then(|| pts[offs[i] + t])
            })
            .collect();
        if ties.is_empty() {
            return 0;
        }
        // Union–find over the pairs within the radius.
        let arr: Vec<[f32; 3]> = ties.iter().map(|p| p.to_array()).collect();
        let tree: ImmutableKdTree<f32, 3> = ImmutableKdTree::new_from_slice(&arr)
            .expect("tie count fits the k-d tree's index type");
        let mut parent: Vec<usize> = (0..ties.len()).collect();
        fn find(parent: &mut [usize], mut i: usize) -> usize {
            while parent[i] != i {
                parent[i] = parent[parent[i]];
                i = parent[i];
            }
            i
        }
        let r2 = TIE_CLUSTER_RADIUS * TIE_CLUSTER_RADIUS;
        for (i, q) in arr.iter().enumerate() {
            for r in tree.query(q).within::<SquaredEuclidean<f32>>(r2).execute() {
                let (a, b) = (find(&mut parent, i), find(&mut parent, r.item as usize));
                if a != b {
                    parent[a] = b;
                }
            }
        }
        (0..ties.len())
            .filter(|&i| find(&mut parent, i) == i)
            .count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Style, SynthOptions, generate};

    fn groom_case(style: Style) -> SynthCase {
        generate(
            style,
            &SynthOptions::small()
                .with_strands(300)
                .with_build_inputs(false),
        )
        .expect("generate")
    }

    #[test]
    fn nearest_of_a_gt_point_is_itself() {
        let case = groom_case(Style::Ponytail);
        let r = Reference::from_case(&case);
        let tangents = case.tangents();
        let pts = case.groom.points();
        let mut checked = 0;
        for i in (0..pts.len()).step_by(37) {
            let s = r.nearest(pts[i]).expect("non-empty");
            assert_eq!(s.distance, 0.0);
            assert_eq!(s.point, pts[i]);
            // Duplicate points (none expected) would make the item ambiguous: compare by value.
            assert!((s.tangent - tangents[i]).length() < 1e-6, "point {i}");
            assert_eq!(s.region, case.regions[i]);
            let off = case.groom.offsets();
            assert!(off[s.strand as usize] <= i && i < off[s.strand as usize + 1]);
            checked += 1;
        }
        assert!(checked > 100);
        // A query 1 mm off a point is at most 1 mm from the GT.
        let s = r.nearest(pts[5] + Vec3::X * 0.001).expect("non-empty");
        assert!(s.distance <= 0.001 + 1e-6);
        assert!(r.nearest(Vec3::NAN).is_none());
    }

    #[test]
    fn vertex_regions_of_gt_points_are_their_labels_and_structures_count() {
        for (style, structures) in [(Style::Ponytail, 1), (Style::Bob, 0), (Style::Bun, 1)] {
            let case = groom_case(style);
            let r = Reference::from_case(&case);
            assert_eq!(r.vertex_regions(case.groom.points()), case.regions);
            assert_eq!(r.constrained_structures(), structures, "{style:?}");
            assert_eq!(r.parting().is_some(), style == Style::Bob);
        }
    }

    #[test]
    fn coarse_gt_of_parallel_strands_is_their_direction_and_of_crossing_ones_their_mean() {
        // Straight strands through (0, 0, z), 1 mm apart in Z, points every 0.5 mm.
        let line = |z: f32, dir: Vec3| -> Vec<Vec3> {
            (0..81)
                .map(|i| Vec3::new(0.0, 0.0, z) + dir * (i as f32 * 0.0005 - 0.02))
                .collect()
        };
        let groom = |strands: Vec<Vec<Vec3>>| Groom::from_polylines(strands).expect("valid groom");
        let parallel = Reference::from_groom(groom(
            (-3..=3).map(|k| line(k as f32 * 0.001, Vec3::X)).collect(),
        ));
        let c = parallel
            .coarse(Vec3::ZERO, GT_FIELD_RADIUS)
            .expect("points nearby");
        assert!((c.orientation - Vec3::X).length() < 1e-5, "{c:?}");
        assert!(c.direction.abs().dot(Vec3::X) > 1.0 - 1e-5);
        assert!(c.coherence > 0.9999 && c.anisotropy > 0.9999);
        assert!((c.tensor.trace() - 1.0).abs() < 1e-5);
        // Half the strands reversed: the oriented mean cancels, the unoriented one does not.
        let mixed = Reference::from_groom(groom(
            (-3..=3)
                .map(|k| {
                    line(
                        k as f32 * 0.001,
                        if k % 2 == 0 { Vec3::X } else { Vec3::NEG_X },
                    )
                })
                .collect(),
        ));
        let c = mixed
            .coarse(Vec3::ZERO, GT_FIELD_RADIUS)
            .expect("points nearby");
        assert!(c.coherence < 0.2, "{c:?}");
        assert!(c.direction.abs().dot(Vec3::X) > 1.0 - 1e-5 && c.anisotropy > 0.9999);
        // Helix-like crossing at ±60° about +X averages to +X with a weaker anisotropy.
        let a = 60f32.to_radians();
        let cross = Reference::from_groom(groom(vec![
            line(0.0, Vec3::new(a.cos(), a.sin(), 0.0)),
            line(0.0005, Vec3::new(a.cos(), -a.sin(), 0.0)),
        ]));
        let c = cross
            .coarse(Vec3::ZERO, GT_FIELD_RADIUS)
            .expect("points nearby");
        assert!(c.orientation.dot(Vec3::X) > 0.999, "{c:?}");
        assert!(
            c.direction.abs().dot(Vec3::Y) > 0.999,
            "λ: cos² 60° < sin² 60°: {c:?}"
        );
        // Nothing within the radius, bad inputs.
        assert!(
            parallel
                .coarse(Vec3::new(0.0, 0.1, 0.0), GT_FIELD_RADIUS)
                .is_none()
        );
        assert!(parallel.coarse(Vec3::NAN, GT_FIELD_RADIUS).is_none());
        assert!(parallel.coarse(Vec3::ZERO, 0.0).is_none());
        assert!(parallel.coarse(Vec3::ZERO, f32::NAN).is_none());
    }

    #[test]
    fn orientation_at_follows_the_strands_root_to_tip() {
        let case = groom_case(Style::LongStraight);
        let r = Reference::from_case(&case);
        let pts = case.groom.points();
        let tangents = case.tangents();
        let mut agree = 0usize;
        let mut n = 0usize;
        for i in (0..pts.len()).step_by(23) {
            let o = r.orientation_at(pts[i], 8, 0.01).expect("GT point itself");
            n += 1;
            if o.dot(tangents[i]) > 0.9 {
                agree += 1;
            }
        }
        // Oriented (no sign folding): nearly every point agrees with its own tangent.
        assert!(agree as f32 / n as f32 > 0.95, "{agree}/{n}");
        assert!(
            r.orientation_at(Vec3::new(0.0, 5.0, 0.0), 8, 0.01)
                .is_none()
        );
        assert!(r.orientation_at(pts[0], 0, 0.01).is_none());
    }
}

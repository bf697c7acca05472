//! The [`Groom`] type: strands stored as a struct of arrays.
//!
//! Layout (CSR):
//! - `points: [Vec3; P]` — every strand's points, root first, strands one after another;
//! - `offsets: [usize; S + 1]` — strand `i` owns `points[offsets[i]..offsets[i + 1]]`;
//! - per-strand arrays of length `S`: `width`, `guide`, `origin`, and optionally `root_uv`;
//! - optional per-point arrays of length `P`: `point_width`, `point_color`.
//!
//! The root of strand `i` is its first point `points[offsets[i]]`: by contract it lies on the scalp.
//!
//! # Units
//! Positions and widths in metres; the frame is right-handed, +Y up, the face toward +Z.

use glam::{Affine3A, Vec2, Vec3};
use serde::{Deserialize, Serialize};

/// Largest number of strands a groom may hold (offsets and file formats use 32-bit counts).
pub const MAX_STRANDS: usize = u32::MAX as usize;

/// Default strand width (diameter) when none is given: 80 µm, a typical human hair.
///
/// # Units
/// Metres.
pub const DEFAULT_WIDTH: f32 = 80e-6;

/// How a strand came to be.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[repr(u8)]
pub enum StrandOrigin {
    /// Traced forward from a root seeded on the scalp.
    #[default]
    RootTraced = 0,
    /// Traced both ways from an uncovered volume sample (gap filling), kept because one end reached
    /// the scalp (that end is stored first, as the root).
    GapFilled = 1,
    /// Made by a modifier or generator (densify children, procedural grooms, imported files).
    Synthetic = 2,
}

impl StrandOrigin {
    /// The integer code stored in files (`0` root-traced, `1` gap-filled, `2` synthetic).
    pub fn code(self) -> u8 {
        self as u8
    }

    /// Inverse of [`StrandOrigin::code`]; `None` for an unknown code.
    pub fn from_code(code: i64) -> Option<Self> {
        match code {
            0 => Some(Self::RootTraced),
            1 => Some(Self::GapFilled),
            2 => Some(Self::Synthetic),
            _ => None,
        }
    }
}

/// Per-strand attributes, as passed to [`GroomBuilder::push_strand`] and returned by a [`Strand`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct StrandAttributes {
    /// Strand width (diameter), used where no per-point width is stored.
    ///
    /// # Units
    /// Metres.
    pub width: f32,
    /// Whether the strand is a guide (clumping and densify interpolate from guides).
    pub guide: bool,
    /// How the strand was made.
    pub origin: StrandOrigin,
    /// Root UV on the scalp parameterisation, if known. Within one groom either every strand has a
    /// root UV or none has.
    pub root_uv: Option<Vec2>,
}

impl Default for StrandAttributes {
    fn default() -> Self {
        Self {
            width: DEFAULT_WIDTH,
            guide: false,
            origin: StrandOrigin::RootTraced,
            root_uv: None,
        }
    }
}

impl StrandAttributes {
    /// Sets the width (metres).
    pub fn with_width(mut self, width: f32) -> Self {
        self.width = width;
        self
    }
    /// Sets the guide flag.
    pub fn with_guide(mut self, guide: bool) -> Self {
        self.guide = guide;
        self
    }
    /// Sets the origin.
    pub fn with_origin(mut self, origin: StrandOrigin) -> Self {
        self.origin = origin;
        self
    }
    /// Sets the root UV.
    pub fn with_root_uv(mut self, root_uv: Option<Vec2>) -> Self {
        self.root_uv = root_uv;
        self
    }
}

/// Why a groom is invalid. Each variant names the offending strand/point and how to fix it.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GroomError {
    /// `offsets` must start at 0, be non-decreasing and end at `points.len()`.
    #[error(
        "offsets are not a valid CSR index: {reason} (offsets must start at 0, increase, and end at the point count {points})"
    )]
    BadOffsets {
        /// What is wrong.
        reason: &'static str,
        /// Number of points.
        points: usize,
    },
    /// A strand has fewer than two points (a polyline needs at least one segment).
    #[error(
        "strand {strand} has {count} point(s); every strand needs at least 2 — drop or extend it"
    )]
    TooFewPoints {
        /// Strand index.
        strand: usize,
        /// Its point count.
        count: usize,
    },
    /// A point coordinate is NaN or infinite.
    #[error("point {point} (strand {strand}) is not finite: {value:?}")]
    NonFinitePoint {
        /// Strand index.
        strand: usize,
        /// Global point index.
        point: usize,
        /// The offending value.
        value: [f32; 3],
    },
    /// A width is negative, NaN or infinite.
    #[error("{attribute} {index} is {value}; widths must be finite and >= 0 (metres)")]
    BadWidth {
        /// `"strand width"` or `"point width"`.
        attribute: &'static str,
        /// Strand or point index.
        index: usize,
        /// The offending value.
        value: f32,
    },
    /// A root UV or colour component is NaN or infinite.
    #[error("{attribute} {index} is not finite")]
    NonFiniteAttribute {
        /// `"root uv"` or `"point color"`.
        attribute: &'static str,
        /// Strand or point index.
        index: usize,
    },
    /// An attribute array has the wrong length.
    #[error("attribute {attribute} has {found} entries, expected {expected}")]
    AttributeLength {
        /// Attribute name.
        attribute: &'static str,
        /// Expected length (strand or point count).
        expected: usize,
        /// Length found.
        found: usize,
    },
    /// Some strands carry a root UV and others do not (builder or concat).
    #[error(
        "strand {strand} {has} a root UV but earlier strands do not agree; give every strand a root UV or none"
    )]
    MixedRootUv {
        /// First disagreeing strand.
        strand: usize,
        /// `"has"` or `"lacks"`.
        has: &'static str,
    },
    /// Some strands carry per-point widths or colours and others do not.
    #[error(
        "strand {strand} disagrees with earlier strands on per-point {attribute}; give every strand one or none"
    )]
    MixedPointAttribute {
        /// First disagreeing strand.
        strand: usize,
        /// `"widths"` or `"colors"`.
        attribute: &'static str,
    },
    /// More strands than the 32-bit counts of the file formats allow.
    #[error("{count} strands exceed the maximum {max}")]
    TooManyStrands {
        /// Strand count.
        count: usize,
        /// [`MAX_STRANDS`].
        max: usize,
    },
    /// An operation parameter is out of range.
    #[error("parameter {name} = {value} is invalid: {expected}")]
    BadParameter {
        /// Parameter name.
        name: &'static str,
        /// Value given.
        value: f64,
        /// What is allowed.
        expected: &'static str,
    },
}

/// Axis-aligned bounding box.
///
/// # Units
/// Metres.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Aabb {
    /// Componentwise minimum.
    pub min: Vec3,
    /// Componentwise maximum.
    pub max: Vec3,
}

impl Aabb {
    /// `max - min`.
    pub fn size(&self) -> Vec3 {
        self.max - self.min
    }
    /// `(min + max) / 2`.
    pub fn center(&self) -> Vec3 {
        (self.min + self.max) * 0.5
    }
}

/// A strand groom: polylines rooted on a scalp, stored as a struct of arrays (see the module docs).
///
/// Invariants (checked by [`Groom::new`] and kept by every method): every strand has ≥ 2 points, every
/// point and attribute is finite, widths are ≥ 0, attribute arrays have the right lengths.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Groom {
    points: Vec<Vec3>,
    offsets: Vec<usize>,
    width: Vec<f32>,
    guide: Vec<bool>,
    origin: Vec<StrandOrigin>,
    root_uv: Option<Vec<Vec2>>,
    point_width: Option<Vec<f32>>,
    point_color: Option<Vec<Vec3>>,
}

/// Every array of a groom, by value: the input of [`Groom::new`] and the output of
/// [`Groom::into_parts`].
#[derive(Clone, Debug, Default, PartialEq)]
#[non_exhaustive]
pub struct GroomParts {
    /// All points, shape `[P]`.
    pub points: Vec<Vec3>,
    /// CSR offsets, shape `[S + 1]`.
    pub offsets: Vec<usize>,
    /// Strand widths (metres), shape `[S]`.
    pub width: Vec<f32>,
    /// Guide flags, shape `[S]`.
    pub guide: Vec<bool>,
    /// Origins, shape `[S]`.
    pub origin: Vec<StrandOrigin>,
    /// Root UVs, shape `[S]`, if any.
    pub root_uv: Option<Vec<Vec2>>,
    /// Per-point widths (metres), shape `[P]`, if any.
    pub point_width: Option<Vec<f32>>,
    /// Per-point linear RGB colours, shape `[P]`, if any.
    pub point_color: Option<Vec<Vec3>>,
}

impl GroomParts {
    /// Parts for the given points and offsets with default attributes
    /// ([`DEFAULT_WIDTH`], not guides, [`StrandOrigin::Synthetic`], no UVs, no per-point arrays).
    /// A malformed `offsets` yields empty per-strand arrays sized `offsets.len() - 1`; [`Groom::new`]
    /// reports the problem.
    pub fn from_points(points: Vec<Vec3>, offsets: Vec<usize>) -> Self {
        let strands = offsets.len().saturating_sub(1);
        Self {
            points,
            offsets,
            width: vec![DEFAULT_WIDTH; strands],
            guide: vec![false; strands],
            origin: vec![StrandOrigin::Synthetic; strands],
            root_uv: None,
            point_width: None,
            point_color: None,
        }
    }
}

/// A borrowed view of one strand.
#[derive(Clone, Copy, Debug)]
pub struct Strand<'a> {
    /// Strand index within its groom.
    pub index: usize,
    /// Points, root first.
    pub points: &'a [Vec3],
    /// Per-strand attributes.
    pub attributes: StrandAttributes,
    /// Per-point widths (metres), same length as `points`, if the groom has them.
    pub point_width: Option<&'a [f32]>,
    /// Per-point colours, same length as `points`, if the groom has them.
    pub point_color: Option<&'a [Vec3]>,
}

impl Strand<'_> {
    /// The root (first point).
    pub fn root(&self) -> Vec3 {
        self.points[0]
    }
    /// The tip (last point).
    pub fn tip(&self) -> Vec3 {
        self.points[self.points.len() - 1]
    }
    /// Number of points (≥ 2).
    pub fn len(&self) -> usize {
        self.points.len()
    }
    /// Always false: a strand has ≥ 2 points.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
    /// Polyline length `Σ ‖p_{k+1} − p_k‖`, summed in f64.
    ///
    /// # Units
    /// Metres.
    pub fn length(&self) -> f32 {
        polyline_length(self.points) as f32
    }
    /// Width at point `k`: the per-point width if stored, else the strand width.
    ///
    /// # Units
    /// Metres.
    pub fn width_at(&self, k: usize) -> f32 {
        match self.point_width {
            Some(w) => w[k],
            None => self.attributes.width,
        }
    }
}

/// `Σ ‖p_{k+1} − p_k‖` in f64.
pub(crate) fn polyline_length(points: &[Vec3]) -> f64 {
    points
        .windows(2)
        .map(|w| f64::from(w[1].distance(w[0])))
        .sum()
}

/// Cumulative arc length `s_k` at each point (`s_0 = 0`), in f64.
pub(crate) fn arc_lengths(points: &[Vec3]) -> Vec<f64> {
    let mut s = Vec::with_capacity(points.len());
    let mut acc = 0.0f64;
    s.push(0.0);
    for w in points.windows(2) {
        acc += f64::from(w[1].distance(w[0]));
        s.push(acc);
    }
    s
}

/// Incremental groom construction, one strand at a time.
#[derive(Clone, Debug, Default)]
pub struct GroomBuilder {
    parts: GroomParts,
    error: Option<GroomError>,
}

impl GroomBuilder {
    /// An empty builder.
    pub fn new() -> Self {
        Self {
            parts: GroomParts {
                offsets: vec![0],
                ..GroomParts::default()
            },
            error: None,
        }
    }

    /// An empty builder with room for `strands` strands and `points` points.
    pub fn with_capacity(strands: usize, points: usize) -> Self {
        let mut b = Self::new();
        b.parts.points.reserve(points);
        b.parts.offsets.reserve(strands);
        b.parts.width.reserve(strands);
        b.parts.guide.reserve(strands);
        b.parts.origin.reserve(strands);
        b
    }

    /// Number of strands pushed so far.
    pub fn strand_count(&self) -> usize {
        self.parts.width.len()
    }

    /// Appends a strand (points root first). Errors are reported by [`GroomBuilder::build`].
    pub fn push_strand(&mut self, points: &[Vec3], attributes: StrandAttributes) -> &mut Self {
        self.push_strand_full(points, attributes, None, None)
    }

    /// Appends a strand with optional per-point widths and colours (each the length of `points`).
    /// Either every strand of a groom has per-point widths (colours) or none has.
    pub fn push_strand_full(
        &mut self,
        points: &[Vec3],
        attributes: StrandAttributes,
        point_width: Option<&[f32]>,
        point_color: Option<&[Vec3]>,
    ) -> &mut Self {
        if self.error.is_some() {
            return self;
        }
        let strand = self.strand_count();
        let first = strand == 0;
        let root_uv = attributes.root_uv.map(|uv| [uv]);
        let pushed = push_optional(
            &mut self.parts.root_uv,
            root_uv.as_ref().map(|a| &a[..]),
            first,
            strand,
            |strand, has| GroomError::MixedRootUv { strand, has },
        )
        .and_then(|()| {
            push_optional(
                &mut self.parts.point_width,
                point_width,
                first,
                strand,
                |strand, _| GroomError::MixedPointAttribute {
                    strand,
                    attribute: "widths",
                },
            )
        })
        .and_then(|()| {
            push_optional(
                &mut self.parts.point_color,
                point_color,
                first,
                strand,
                |strand, _| GroomError::MixedPointAttribute {
                    strand,
                    attribute: "colors",
                },
            )
        });
        if let Err(e) = pushed {
            self.error = Some(e);
            return self;
        }
        self.parts.points.extend_from_slice(points);
        self.parts.offsets.push(self.parts.points.len());
        self.parts.width.push(attributes.width);
        self.parts.guide.push(attributes.guide);
        self.parts.origin.push(attributes.origin);
        self
    }

    /// Validates and returns the groom.
    pub fn build(self) -> Result<Groom, GroomError> {
        if let Some(e) = self.error {
            return Err(e);
        }
        Groom::new(self.parts)
    }
}

fn push_optional<T: Copy>(
    store: &mut Option<Vec<T>>,
    value: Option<&[T]>,
    first: bool,
    strand: usize,
    err: impl Fn(usize, &'static str) -> GroomError,
) -> Result<(), GroomError> {
    match (store.as_mut(), value) {
        (Some(s), Some(v)) => {
            s.extend_from_slice(v);
            Ok(())
        }
        (None, None) => Ok(()),
        (None, Some(v)) if first => {
            *store = Some(v.to_vec());
            Ok(())
        }
        (None, Some(_)) => Err(err(strand, "has")),
        (Some(_), None) => Err(err(strand, "lacks")),
    }
}

impl Groom {
    /// Validates `parts` and makes a groom.
    ///
    /// Checks: offsets start at 0, increase by ≥ 2 per strand and end at `points.len()`; per-strand
    /// arrays have `offsets.len() − 1` entries, per-point arrays `points.len()`; every point, UV and
    /// colour is finite; widths are finite and ≥ 0; at most [`MAX_STRANDS`] strands.
    pub fn new(parts: GroomParts) -> Result<Groom, GroomError> {
        let GroomParts {
            points,
            offsets,
            width,
            guide,
            origin,
            root_uv,
            point_width,
            point_color,
        } = parts;
        let n_points = points.len();
        if offsets.first() != Some(&0) {
            return Err(GroomError::BadOffsets {
                reason: "offsets must be non-empty and start at 0",
                points: n_points,
            });
        }
        if offsets.last() != Some(&n_points) {
            return Err(GroomError::BadOffsets {
                reason: "the last offset is not the point count",
                points: n_points,
            });
        }
        let strands = offsets.len() - 1;
        if strands > MAX_STRANDS {
            return Err(GroomError::TooManyStrands {
                count: strands,
                max: MAX_STRANDS,
            });
        }
        for (strand, w) in offsets.windows(2).enumerate() {
            if w[1] < w[0] {
                return Err(GroomError::BadOffsets {
                    reason: "offsets decrease",
                    points: n_points,
                });
            }
            if w[1] - w[0] < 2 {
                return Err(GroomError::TooFewPoints {
                    strand,
                    count: w[1] - w[0],
                });
            }
        }
        check_len("width", strands, width.len())?;
        check_len("guide", strands, guide.len())?;
        check_len("origin", strands, origin.len())?;
        if let Some(uv) = &root_uv {
            check_len("root_uv", strands, uv.len())?;
        }
        if let Some(pw) = &point_width {
            check_len("point_width", n_points, pw.len())?;
        }
        if let Some(pc) = &point_color {
            check_len("point_color", n_points, pc.len())?;
        }
        if let Some(point) = points.iter().position(|p| !p.is_finite()) {
            let strand = offsets.partition_point(|&o| o <= point) - 1;
            return Err(GroomError::NonFinitePoint {
                strand,
                point,
                value: points[point].to_array(),
            });
        }
        let bad_width = |w: &f32| !(w.is_finite() && *w >= 0.0);
        if let Some(index) = width.iter().position(bad_width) {
            return Err(GroomError::BadWidth {
                attribute: "strand width",
                index,
                value: width[index],
            });
        }
        if let Some(pw) = &point_width
            && let Some(index) = pw.iter().position(bad_width)
        {
            return Err(GroomError::BadWidth {
                attribute: "point width",
                index,
                value: pw[index],
            });
        }
        if let Some(uv) = &root_uv {
            check_finite("root uv", uv, |v| v.is_finite())?;
        }
        if let Some(pc) = &point_color {
            check_finite("point color", pc, |v| v.is_finite())?;
        }
        Ok(Groom {
            points,
            offsets,
            width,
            guide,
            origin,
            root_uv,
            point_width,
            point_color,
        })
    }

    /// Convenience: a groom from polylines with default attributes for every strand
    /// (see [`StrandAttributes::default`]).
    pub fn from_polylines<P: AsRef<[Vec3]>>(
        polylines: impl IntoIterator<Item = P>,
    ) -> Result<Groom, GroomError> {
        let mut b = GroomBuilder::new();
        for p in polylines {
            b.push_strand(p.as_ref(), StrandAttributes::default());
        }
        b.build()
    }

    /// An empty groom (0 strands).
    pub fn empty() -> Groom {
        Groom {
            offsets: vec![0],
            ..Groom::default()
        }
    }

    /// Gives back every array.
    pub fn into_parts(self) -> GroomParts {
        GroomParts {
            points: self.points,
            offsets: self.offsets,
            width: self.width,
            guide: self.guide,
            origin: self.origin,
            root_uv: self.root_uv,
            point_width: self.point_width,
            point_color: self.point_color,
        }
    }

    /// Number of strands `S`.
    pub fn strand_count(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }
    /// Number of points `P` over all strands.
    pub fn point_count(&self) -> usize {
        self.points.len()
    }
    /// True when there are no strands.
    pub fn is_empty(&self) -> bool {
        self.strand_count() == 0
    }
    /// All points, shape `[P]`.
    pub fn points(&self) -> &[Vec3] {
        &self.points
    }
    /// CSR offsets, shape `[S + 1]`.
    pub fn offsets(&self) -> &[usize] {
        &self.offsets
    }
    /// Strand widths (metres), shape `[S]`.
    pub fn widths(&self) -> &[f32] {
        &self.width
    }
    /// Guide flags, shape `[S]`.
    pub fn guides(&self) -> &[bool] {
        &self.guide
    }
    /// Origins, shape `[S]`.
    pub fn origins(&self) -> &[StrandOrigin] {
        &self.origin
    }
    /// Root UVs, shape `[S]`, if stored.
    pub fn root_uvs(&self) -> Option<&[Vec2]> {
        self.root_uv.as_deref()
    }
    /// Per-point widths (metres), shape `[P]`, if stored.
    pub fn point_widths(&self) -> Option<&[f32]> {
        self.point_width.as_deref()
    }
    /// Per-point colours, shape `[P]`, if stored.
    pub fn point_colors(&self) -> Option<&[Vec3]> {
        self.point_color.as_deref()
    }
    /// Point count of strand `i`. Panics if `i >= strand_count()`.
    pub fn strand_len(&self, i: usize) -> usize {
        self.offsets[i + 1] - self.offsets[i]
    }
    /// Root (first point) of strand `i`. Panics if `i >= strand_count()`.
    pub fn root(&self, i: usize) -> Vec3 {
        self.points[self.offsets[i]]
    }
    /// Roots of all strands, shape `[S]`.
    pub fn roots(&self) -> Vec<Vec3> {
        (0..self.strand_count()).map(|i| self.root(i)).collect()
    }

    /// Sets every guide flag (`flags.len()` must be the strand count).
    pub fn set_guides(&mut self, flags: Vec<bool>) -> Result<(), GroomError> {
        check_len("guide", self.strand_count(), flags.len())?;
        self.guide = flags;
        Ok(())
    }

    /// Sets every strand width (metres; finite, ≥ 0).
    pub fn set_widths(&mut self, widths: Vec<f32>) -> Result<(), GroomError> {
        check_len("width", self.strand_count(), widths.len())?;
        if let Some(index) = widths.iter().position(|w| !(w.is_finite() && *w >= 0.0)) {
            return Err(GroomError::BadWidth {
                attribute: "strand width",
                index,
                value: widths[index],
            });
        }
        self.width = widths;
        Ok(())
    }

    /// Sets every origin.
    pub fn set_origins(&mut self, origins: Vec<StrandOrigin>) -> Result<(), GroomError> {
        check_len("origin", self.strand_count(), origins.len())?;
        self.origin = origins;
        Ok(())
    }

    /// Sets (or with `None` removes) root UVs.
    pub fn set_root_uvs(&mut self, uvs: Option<Vec<Vec2>>) -> Result<(), GroomError> {
        if let Some(uv) = &uvs {
            check_len("root_uv", self.strand_count(), uv.len())?;
            check_finite("root uv", uv, |v| v.is_finite())?;
        }
        self.root_uv = uvs;
        Ok(())
    }

    /// Sets (or with `None` removes) per-point colours (linear RGB, finite; shape `[P]`).
    pub fn set_point_colors(&mut self, colors: Option<Vec<Vec3>>) -> Result<(), GroomError> {
        if let Some(c) = &colors {
            check_len("point_color", self.point_count(), c.len())?;
            check_finite("point color", c, |v| v.is_finite())?;
        }
        self.point_color = colors;
        Ok(())
    }

    /// Root-to-tip width taper: per-point widths `w(s) = w_root + (w_tip − w_root) · s / L`, with
    /// `s` the arc length from the root and `L` the strand's length (a zero-length strand keeps
    /// `w_root`); every strand width becomes `w_root`. Replaces any per-point widths.
    ///
    /// # Units
    /// Metres (finite, ≥ 0).
    pub fn with_width_taper(&self, root_width: f32, tip_width: f32) -> Result<Groom, GroomError> {
        for (name, w) in [("root_width", root_width), ("tip_width", tip_width)] {
            if !(w.is_finite() && w >= 0.0) {
                return Err(GroomError::BadParameter {
                    name,
                    value: f64::from(w),
                    expected: "a finite width >= 0 (metres)",
                });
            }
        }
        let mut widths = Vec::with_capacity(self.point_count());
        for s in self.strands() {
            let arc = arc_lengths(s.points);
            let len = *arc.last().expect("strand has >= 2 points");
            widths.extend(arc.iter().map(|&a| {
                let t = if len > 0.0 { (a / len) as f32 } else { 0.0 };
                root_width + (tip_width - root_width) * t
            }));
        }
        let mut parts = self.clone().into_parts();
        parts.width = vec![root_width; self.strand_count()];
        parts.point_width = Some(widths);
        Groom::new(parts)
    }

    /// Root UVs from a spherical (equirectangular) parameterisation of the roots about `center`:
    /// with `d = root − center`,
    ///
    /// ```text
    /// u = 1/2 + atan2(d.x, d.z) / 2π      (the face, +Z, at u = 1/2; the seam at the back, −Z)
    /// v = 1 − acos(d.y / |d|) / π         (the crown, +Y, at v = 1; the equator at v = 1/2)
    /// ```
    ///
    /// so `(u, v)` ∈ [0, 1]²; a root at `center` gets `(1/2, 1)`. Replaces any root UVs.
    ///
    /// # Units
    /// `center` in metres, in the groom's frame (+Y up, the face toward +Z).
    pub fn with_spherical_root_uvs(&self, center: Vec3) -> Result<Groom, GroomError> {
        if !center.is_finite() {
            return Err(GroomError::BadParameter {
                name: "center",
                value: f64::NAN,
                expected: "a finite centre (metres)",
            });
        }
        let uvs = (0..self.strand_count())
            .map(|i| {
                let d = (self.root(i) - center).as_dvec3();
                let r = d.length();
                if r <= 0.0 {
                    return Vec2::new(0.5, 1.0);
                }
                let u = 0.5 + d.x.atan2(d.z) / std::f64::consts::TAU;
                let v = 1.0 - (d.y / r).clamp(-1.0, 1.0).acos() / std::f64::consts::PI;
                Vec2::new(u as f32, v as f32)
            })
            .collect();
        let mut out = self.clone();
        out.set_root_uvs(Some(uvs))?;
        Ok(out)
    }

    /// Attributes of strand `i`. Panics if `i >= strand_count()`.
    pub fn attributes(&self, i: usize) -> StrandAttributes {
        StrandAttributes {
            width: self.width[i],
            guide: self.guide[i],
            origin: self.origin[i],
            root_uv: self.root_uv.as_ref().map(|uv| uv[i]),
        }
    }

    /// View of strand `i`, or `None` if out of range.
    pub fn strand(&self, i: usize) -> Option<Strand<'_>> {
        if i >= self.strand_count() {
            return None;
        }
        let r = self.offsets[i]..self.offsets[i + 1];
        Some(Strand {
            index: i,
            points: &self.points[r.clone()],
            attributes: self.attributes(i),
            point_width: self.point_width.as_ref().map(|w| &w[r.clone()]),
            point_color: self.point_color.as_ref().map(|c| &c[r]),
        })
    }

    /// Iterator over every strand in order.
    pub fn strands(&self) -> impl ExactSizeIterator<Item = Strand<'_>> + '_ {
        (0..self.strand_count()).map(|i| self.strand(i).expect("index < strand_count"))
    }

    /// Bounding box of all points, `None` for an empty groom.
    pub fn bounding_box(&self) -> Option<Aabb> {
        let first = *self.points.first()?;
        let (min, max) = self
            .points
            .iter()
            .fold((first, first), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
        Some(Aabb { min, max })
    }

    /// Total polyline length over all strands (metres).
    pub fn total_length(&self) -> f64 {
        self.strands().map(|s| polyline_length(s.points)).sum()
    }

    /// Applies `p ↦ A p` to every point. Widths are multiplied by `|det A|^{1/3}` (exact for
    /// similarities: the uniform scale factor). Fails if the transform is not finite or produces
    /// non-finite points.
    pub fn transformed(&self, transform: &Affine3A) -> Result<Groom, GroomError> {
        let det = transform.matrix3.determinant();
        let width_scale = det.abs().cbrt();
        if !width_scale.is_finite() || !transform.translation.is_finite() {
            return Err(GroomError::BadParameter {
                name: "transform",
                value: f64::from(det),
                expected: "a finite affine transform",
            });
        }
        let mut parts = self.clone().into_parts();
        for p in &mut parts.points {
            *p = transform.transform_point3(*p);
        }
        for w in &mut parts.width {
            *w *= width_scale;
        }
        if let Some(pw) = &mut parts.point_width {
            for w in pw {
                *w *= width_scale;
            }
        }
        Groom::new(parts)
    }

    /// Uniform scale about the origin by `factor` (> 0): positions and widths are multiplied.
    pub fn scaled(&self, factor: f32) -> Result<Groom, GroomError> {
        if !(factor.is_finite() && factor > 0.0) {
            return Err(GroomError::BadParameter {
                name: "factor",
                value: f64::from(factor),
                expected: "a finite scale > 0",
            });
        }
        self.transformed(&Affine3A::from_scale(Vec3::splat(factor)))
    }

    /// Resamples every strand to uniform arc-length spacing.
    ///
    /// A strand of length `L` gets `n = max(2, round(L / spacing) + 1)` points at arc lengths
    /// `s_k = k L / (n − 1)` along the original polyline (root and tip kept exactly); per-point
    /// attributes are interpolated linearly in arc length.
    ///
    /// # Units
    /// `spacing` in metres (> 0).
    pub fn resampled(&self, spacing: f32) -> Result<Groom, GroomError> {
        if !(spacing.is_finite() && spacing > 0.0) {
            return Err(GroomError::BadParameter {
                name: "spacing",
                value: f64::from(spacing),
                expected: "a finite spacing > 0 (metres)",
            });
        }
        self.map_strands_resample(|len| {
            let n = (len / f64::from(spacing)).round() + 1.0;
            // Cap to keep a degenerate call from allocating without bound.
            n.clamp(2.0, 1e7) as usize
        })
    }

    /// Resamples every strand to exactly `n` (≥ 2) points at uniform arc-length spacing.
    pub fn resampled_to_count(&self, n: usize) -> Result<Groom, GroomError> {
        if n < 2 {
            return Err(GroomError::BadParameter {
                name: "n",
                value: n as f64,
                expected: "at least 2 points per strand",
            });
        }
        self.map_strands_resample(|_| n)
    }

    fn map_strands_resample(&self, count: impl Fn(f64) -> usize) -> Result<Groom, GroomError> {
        let mut b = GroomBuilder::with_capacity(self.strand_count(), self.point_count());
        let mut pts = Vec::new();
        let mut pw = Vec::new();
        let mut pc = Vec::new();
        for s in self.strands() {
            let arc = arc_lengths(s.points);
            let len = *arc.last().expect("strand has >= 2 points");
            let n = count(len);
            pts.clear();
            pw.clear();
            pc.clear();
            let last = s.points.len() - 1;
            let mut seg = 0usize;
            for k in 0..n {
                if k + 1 == n {
                    // The tip is kept exactly.
                    pts.push(s.points[last]);
                    if let Some(w) = s.point_width {
                        pw.push(w[last]);
                    }
                    if let Some(c) = s.point_color {
                        pc.push(c[last]);
                    }
                    break;
                }
                let target = len * k as f64 / (n - 1) as f64;
                while seg + 1 < last && arc[seg + 1] < target {
                    seg += 1;
                }
                let d = arc[seg + 1] - arc[seg];
                let t = if d > 0.0 {
                    ((target - arc[seg]) / d).clamp(0.0, 1.0) as f32
                } else {
                    0.0
                };
                pts.push(s.points[seg].lerp(s.points[seg + 1], t));
                if let Some(w) = s.point_width {
                    pw.push(w[seg] + (w[seg + 1] - w[seg]) * t);
                }
                if let Some(c) = s.point_color {
                    pc.push(c[seg].lerp(c[seg + 1], t));
                }
            }
            b.push_strand_full(
                &pts,
                s.attributes,
                s.point_width.map(|_| &pw[..]),
                s.point_color.map(|_| &pc[..]),
            );
        }
        b.build()
    }

    /// Light Laplacian smoothing with the root fixed.
    ///
    /// Each iteration moves every interior point `p_k ← p_k + λ ((p_{k−1} + p_{k+1})/2 − p_k)`
    /// (Jacobi: all neighbours from the previous iteration). The root and the tip stay fixed, so the
    /// strand keeps its anchor and its extent. `λ` in `[0, 1]`; `λ = 0` or 0 iterations is the identity.
    pub fn smoothed(&self, iterations: usize, lambda: f32) -> Result<Groom, GroomError> {
        if !(0.0..=1.0).contains(&lambda) {
            return Err(GroomError::BadParameter {
                name: "lambda",
                value: f64::from(lambda),
                expected: "a smoothing weight in [0, 1]",
            });
        }
        let mut parts = self.clone().into_parts();
        let mut prev = Vec::new();
        for w in self.offsets.windows(2) {
            let strand = &mut parts.points[w[0]..w[1]];
            for _ in 0..iterations {
                prev.clear();
                prev.extend_from_slice(strand);
                for k in 1..strand.len() - 1 {
                    let mid = (prev[k - 1] + prev[k + 1]) * 0.5;
                    strand[k] = prev[k] + (mid - prev[k]) * lambda;
                }
            }
        }
        Groom::new(parts)
    }

    /// Concatenates grooms. They must agree on which optional arrays they carry (root UVs, per-point
    /// widths, colours); an empty groom agrees with anything.
    pub fn concat(grooms: &[&Groom]) -> Result<Groom, GroomError> {
        let strands: usize = grooms.iter().map(|g| g.strand_count()).sum();
        let points: usize = grooms.iter().map(|g| g.point_count()).sum();
        let mut b = GroomBuilder::with_capacity(strands, points);
        for g in grooms {
            for s in g.strands() {
                b.push_strand_full(s.points, s.attributes, s.point_width, s.point_color);
            }
        }
        b.build()
    }

    /// Keeps the strands for which `keep` returns true, in order.
    pub fn filter(&self, mut keep: impl FnMut(&Strand<'_>) -> bool) -> Groom {
        let mut b = GroomBuilder::new();
        for s in self.strands() {
            if keep(&s) {
                b.push_strand_full(s.points, s.attributes, s.point_width, s.point_color);
            }
        }
        b.build()
            .expect("a subset of a valid groom's strands is a valid groom")
    }

    /// Strands whose index is in `indices` (in that order; repeats allowed). Out-of-range indices
    /// are an error.
    pub fn select(&self, indices: &[usize]) -> Result<Groom, GroomError> {
        let mut b = GroomBuilder::new();
        for &i in indices {
            let s = self.strand(i).ok_or(GroomError::BadParameter {
                name: "index",
                value: i as f64,
                expected: "a strand index < strand_count",
            })?;
            b.push_strand_full(s.points, s.attributes, s.point_width, s.point_color);
        }
        b.build()
    }

    /// Drops per-point widths (keeping strand widths).
    pub fn without_point_widths(mut self) -> Groom {
        self.point_width = None;
        self
    }

    /// Drops per-point colours.
    pub fn without_point_colors(mut self) -> Groom {
        self.point_color = None;
        self
    }

    /// Replaces the points of every strand, keeping all attributes. `points` must have the same
    /// length as before (one position per point, CSR unchanged).
    pub fn with_points(&self, points: Vec<Vec3>) -> Result<Groom, GroomError> {
        let mut parts = self.clone().into_parts();
        if points.len() != parts.points.len() {
            return Err(GroomError::AttributeLength {
                attribute: "points",
                expected: parts.points.len(),
                found: points.len(),
            });
        }
        parts.points = points;
        Groom::new(parts)
    }
}

/// [`GroomError::AttributeLength`] unless an attribute of `found` values has the `expected`
/// length.
/// [`GroomError::NonFiniteAttribute`] at the first value that is not `finite`.
fn check_finite<T>(
    attribute: &'static str,
    values: &[T],
    finite: impl Fn(&T) -> bool,
) -> Result<(), GroomError> {
    match values.iter().position(|v| !finite(v)) {
        Some(index) => Err(GroomError::NonFiniteAttribute { attribute, index }),
        None => Ok(()),
    }
}

fn check_len(attribute: &'static str, expected: usize, found: usize) -> Result<(), GroomError> {
    if found == expected {
        Ok(())
    } else {
        Err(GroomError::AttributeLength {
            attribute,
            expected,
            found,
        })
    }
}

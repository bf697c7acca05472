//! Alembic (Ogawa) curves writer and reader, pure Rust, with Unreal Engine's groom attributes.
//!
//! - [`write_curves`] / [`to_abc_bytes`]: plain strand data ([`CurvesSample`]) → a static Ogawa
//!   archive `/groom` (`Xform`, groom-wide attributes) → `/groom/strands` (`AbcGeom_Curve_v2`:
//!   `P`, `nVertices`, `curveBasisAndType` = linear/non-periodic, `.selfBnds`, `width`, `uv`,
//!   `.arbGeomParams` with the `groom_*` attributes of [`unreal`]).
//! - [`read_curves`]: any Ogawa archive → [`OwnedCurves`] (every `Curves` object's first sample,
//!   concatenated; transforms of parent `Xform`s are not applied).
//! - [`write_abc`] / [`read_abc`] and [`groom_to_abc_bytes`] / [`groom_from_abc_bytes`]: the same
//!   for a [`Groom`].
//!
//! Layers: [`ogawa`] (container), [`core`] (objects, properties, headers, metadata, hashes),
//! [`hash`] (MurmurHash3 sample digests, SpookyHash V2 object/property hashes), [`unreal`]
//! (attribute table). The byte layout follows the reference Alembic library (1.8) so that files
//! open in Blender, Houdini, Maya and Unreal; `cargo xtask dcc-check` checks it with Blender.
//!
//! # Units
//! Our grooms are in metres, +Y up. Alembic has no unit field; DCC tools assume one:
//! Unreal's groom importer treats one file unit as one centimetre (its *Scale* option, default
//! 1.0, "converts file units to centimetres") and its default *Rotation* (90°, 0°, 0°) turns a
//! Y-up file into Unreal's Z-up. So by default we write **centimetres, +Y up**
//! ([`DEFAULT_UNITS_PER_METRE`] = 100): positions and widths × 100, axes unchanged. Unreal then
//! imports at true size with its default settings. Blender and Houdini assume metres: import with
//! scale 0.01 there, or write with [`AbcOptions::with_units_per_metre`]`(1.0)`. The scale is also
//! recorded in the archive metadata (`hairgen_units_per_metre`), which [`read_curves`] uses to
//! return metres again.

pub mod core;
pub mod hash;
pub mod ogawa;
pub mod unreal;

use std::path::Path;

use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};

use self::core::{MetaData, Object, Pod, Property};
use self::unreal::{GeomScope, GroomAttribute};
use crate::{Groom, GroomParts, StrandOrigin};

/// Why an Alembic file could not be written or read.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum AlembicError {
    /// Reading or writing the file failed.
    #[error("Alembic I/O on {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// The bytes are not an Ogawa archive.
    #[error("not an Ogawa Alembic file: {reason}")]
    NotOgawa {
        /// What was checked.
        reason: &'static str,
    },
    /// An offset or size points past the end of the file.
    #[error("truncated Alembic file: {what} at byte {offset} runs past the end")]
    Truncated {
        /// Where.
        offset: u64,
        /// What was being read.
        what: &'static str,
    },
    /// The archive's structure is not what Alembic writes.
    #[error("malformed Alembic file: {what}")]
    Malformed {
        /// What is wrong.
        what: String,
    },
    /// The archive holds no `AbcGeom_Curve_v2` object.
    #[error("the Alembic file has no curves object (schema AbcGeom_Curve_v2)")]
    NoCurves,
    /// An object or property name is empty, contains `/`, or repeats a sibling's.
    #[error(
        "invalid Alembic name {name:?}: names must be non-empty, unique among siblings and without '/'"
    )]
    InvalidName {
        /// The name.
        name: String,
    },
    /// An input array has the wrong length.
    #[error("{field} has {found} values but {expected} are needed (one per {per})")]
    LengthMismatch {
        /// Which array.
        field: &'static str,
        /// Needed length.
        expected: usize,
        /// Given length.
        found: usize,
        /// "point" or "curve".
        per: &'static str,
    },
    /// A curve has fewer than one point, or counts do not fit Alembic's 32-bit integers.
    #[error("curve {curve} has {count} points; each curve needs at least 1 and at most 2^31 - 1")]
    BadVertexCount {
        /// Curve index.
        curve: usize,
        /// Its count.
        count: u64,
    },
    /// A value is NaN or infinite.
    #[error("{field}[{index}] is not finite; remove or repair that point")]
    NonFinite {
        /// Which array.
        field: &'static str,
        /// Where.
        index: usize,
    },
    /// The option `units_per_metre` is not a positive finite number.
    #[error("units_per_metre = {value} must be finite and > 0 (100 = centimetres, 1 = metres)")]
    BadUnits {
        /// The value given.
        value: f32,
    },
    /// The curves read back do not make a valid groom.
    #[error("the Alembic curves do not make a valid groom: {0}")]
    Groom(#[from] crate::GroomError),
}

/// Metadata key recording the units of the file: file units per metre.
pub const UNITS_METADATA_KEY: &str = "hairgen_units_per_metre";

/// Default file units per metre: 100, i.e. centimetres (Unreal's and Maya's Alembic unit).
pub const DEFAULT_UNITS_PER_METRE: f32 = 100.0;
/// Default name of the top `Xform` object.
pub const DEFAULT_XFORM_NAME: &str = "groom";
/// Default name of the `Curves` object under it.
pub const DEFAULT_CURVES_NAME: &str = "strands";

/// Which attributes beyond the curve schema to write.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum AbcAttributes {
    /// Unreal's `groom_*` attributes (version, tool, guide, id, group id, root UV, width, colour,
    /// closest guides, guide weights — those that the sample has).
    #[default]
    UnrealGroom,
    /// Only the standard curve schema (`P`, `nVertices`, basis, bounds, `width`, `uv`).
    CurvesOnly,
}

/// Options of [`write_curves`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
#[serde(default)]
pub struct AbcOptions {
    /// File units per metre: positions and widths are multiplied by it (default 100: centimetres).
    pub units_per_metre: f32,
    /// Name of the top `Xform` object.
    pub xform_name: String,
    /// Name of the `Curves` object.
    pub curves_name: String,
    /// Which extra attributes to write.
    pub attributes: AbcAttributes,
    /// Written as `_ai_Application` and `groom_tool`.
    pub application: String,
}

impl Default for AbcOptions {
    fn default() -> Self {
        Self {
            units_per_metre: DEFAULT_UNITS_PER_METRE,
            xform_name: DEFAULT_XFORM_NAME.into(),
            curves_name: DEFAULT_CURVES_NAME.into(),
            attributes: AbcAttributes::UnrealGroom,
            application: concat!("hairgen ", env!("CARGO_PKG_VERSION")).into(),
        }
    }
}

impl AbcOptions {
    /// Sets file units per metre (100 = centimetres for Unreal, 1 = metres for Blender/Houdini).
    pub fn with_units_per_metre(mut self, units_per_metre: f32) -> Self {
        self.units_per_metre = units_per_metre;
        self
    }
    /// Sets the `Xform` object's name.
    pub fn with_xform_name(mut self, name: impl Into<String>) -> Self {
        self.xform_name = name.into();
        self
    }
    /// Sets the `Curves` object's name.
    pub fn with_curves_name(mut self, name: impl Into<String>) -> Self {
        self.curves_name = name.into();
        self
    }
    /// Sets which extra attributes to write.
    pub fn with_attributes(mut self, attributes: AbcAttributes) -> Self {
        self.attributes = attributes;
        self
    }
    /// Sets the application string.
    pub fn with_application(mut self, application: impl Into<String>) -> Self {
        self.application = application.into();
        self
    }
}

/// Options of [`read_curves_with`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
#[serde(default)]
pub struct AbcReadOptions {
    /// File units per metre assumed when the file does not record them (default 100: Alembic
    /// files from Maya and for Unreal are in centimetres; use 1 for Blender/Houdini files).
    pub assumed_units_per_metre: f32,
}

impl Default for AbcReadOptions {
    fn default() -> Self {
        Self {
            assumed_units_per_metre: DEFAULT_UNITS_PER_METRE,
        }
    }
}

impl AbcReadOptions {
    /// Sets the assumed units per metre.
    pub fn with_assumed_units_per_metre(mut self, v: f32) -> Self {
        self.assumed_units_per_metre = v;
        self
    }
}

/// Strand data to write, borrowed. Lengths: `P` points, `C` curves.
///
/// # Units
/// Metres (positions, widths), +Y up.
#[derive(Clone, Copy, Debug)]
#[non_exhaustive]
pub struct CurvesSample<'a> {
    /// All points, curve after curve, root first; shape `[P]`.
    pub points: &'a [Vec3],
    /// Points per curve; shape `[C]`, sum `P`.
    pub vertex_counts: &'a [u32],
    /// Width (diameter) per point, metres; shape `[P]`.
    pub widths: Option<&'a [f32]>,
    /// Root UV per curve; shape `[C]`.
    pub root_uvs: Option<&'a [Vec2]>,
    /// Guide flag per curve; shape `[C]`.
    pub guides: Option<&'a [bool]>,
    /// Group id per curve; shape `[C]`.
    pub group_ids: Option<&'a [i32]>,
    /// Strand id per curve; shape `[C]` (default: the curve index).
    pub strand_ids: Option<&'a [i32]>,
    /// Linear RGB colour per point; shape `[P]`.
    pub colors: Option<&'a [Vec3]>,
    /// Ids of the three closest guides per curve; shape `[C]`.
    pub closest_guides: Option<&'a [[i32; 3]]>,
    /// Weights of those guides per curve; shape `[C]`.
    pub guide_weights: Option<&'a [[f32; 3]]>,
}

impl<'a> CurvesSample<'a> {
    /// Points and counts only.
    pub fn new(points: &'a [Vec3], vertex_counts: &'a [u32]) -> Self {
        Self {
            points,
            vertex_counts,
            widths: None,
            root_uvs: None,
            guides: None,
            group_ids: None,
            strand_ids: None,
            colors: None,
            closest_guides: None,
            guide_weights: None,
        }
    }
    /// Per-point widths (metres).
    pub fn with_widths(mut self, v: &'a [f32]) -> Self {
        self.widths = Some(v);
        self
    }
    /// Per-curve root UVs.
    pub fn with_root_uvs(mut self, v: &'a [Vec2]) -> Self {
        self.root_uvs = Some(v);
        self
    }
    /// Per-curve guide flags.
    pub fn with_guides(mut self, v: &'a [bool]) -> Self {
        self.guides = Some(v);
        self
    }
    /// Per-curve group ids.
    pub fn with_group_ids(mut self, v: &'a [i32]) -> Self {
        self.group_ids = Some(v);
        self
    }
    /// Per-curve strand ids.
    pub fn with_strand_ids(mut self, v: &'a [i32]) -> Self {
        self.strand_ids = Some(v);
        self
    }
    /// Per-point colours.
    pub fn with_colors(mut self, v: &'a [Vec3]) -> Self {
        self.colors = Some(v);
        self
    }
    /// Per-curve closest guide ids.
    pub fn with_closest_guides(mut self, v: &'a [[i32; 3]]) -> Self {
        self.closest_guides = Some(v);
        self
    }
    /// Per-curve guide weights.
    pub fn with_guide_weights(mut self, v: &'a [[f32; 3]]) -> Self {
        self.guide_weights = Some(v);
        self
    }

    fn validate(&self) -> Result<(), AlembicError> {
        let c = self.vertex_counts.len();
        if c > i32::MAX as usize {
            return Err(AlembicError::BadVertexCount {
                curve: c,
                count: c as u64,
            });
        }
        let mut total: u64 = 0;
        for (i, &n) in self.vertex_counts.iter().enumerate() {
            if n == 0 || n > i32::MAX as u32 {
                return Err(AlembicError::BadVertexCount {
                    curve: i,
                    count: u64::from(n),
                });
            }
            total += u64::from(n);
        }
        let p = self.points.len();
        if total != p as u64 {
            return Err(AlembicError::LengthMismatch {
                field: "points",
                expected: total as usize,
                found: p,
                per: "vertex count",
            });
        }
        if let Some(i) = self.points.iter().position(|v| !v.is_finite()) {
            return Err(AlembicError::NonFinite {
                field: "points",
                index: i,
            });
        }
        fn len_check<T>(
            field: &'static str,
            v: Option<&[T]>,
            expected: usize,
            per: &'static str,
        ) -> Result<(), AlembicError> {
            match v {
                Some(v) if v.len() != expected => Err(AlembicError::LengthMismatch {
                    field,
                    expected,
                    found: v.len(),
                    per,
                }),
                _ => Ok(()),
            }
        }
        len_check("widths", self.widths, p, "point")?;
        len_check("colors", self.colors, p, "point")?;
        len_check("root_uvs", self.root_uvs, c, "curve")?;
        len_check("guides", self.guides, c, "curve")?;
        len_check("group_ids", self.group_ids, c, "curve")?;
        len_check("strand_ids", self.strand_ids, c, "curve")?;
        len_check("closest_guides", self.closest_guides, c, "curve")?;
        len_check("guide_weights", self.guide_weights, c, "curve")?;
        if let Some(i) = self
            .widths
            .and_then(|w| w.iter().position(|x| !x.is_finite()))
        {
            return Err(AlembicError::NonFinite {
                field: "widths",
                index: i,
            });
        }
        if let Some(i) = self
            .root_uvs
            .and_then(|w| w.iter().position(|x| !x.is_finite()))
        {
            return Err(AlembicError::NonFinite {
                field: "root_uvs",
                index: i,
            });
        }
        if let Some(i) = self
            .colors
            .and_then(|w| w.iter().position(|x| !x.is_finite()))
        {
            return Err(AlembicError::NonFinite {
                field: "colors",
                index: i,
            });
        }
        if let Some(i) = self
            .guide_weights
            .and_then(|w| w.iter().position(|x| x.iter().any(|v| !v.is_finite())))
        {
            return Err(AlembicError::NonFinite {
                field: "guide_weights",
                index: i,
            });
        }
        Ok(())
    }
}

/// Curves read from a file, owned. Lengths: `P` points, `C` curves.
///
/// # Units
/// Metres (positions, widths), +Y up (file units divided by [`OwnedCurves::units_per_metre`]).
#[derive(Clone, Debug, Default, PartialEq)]
#[non_exhaustive]
pub struct OwnedCurves {
    /// All points; shape `[P]`.
    pub points: Vec<Vec3>,
    /// Points per curve; shape `[C]`.
    pub vertex_counts: Vec<u32>,
    /// Width per point (metres), from `groom_width` or else the schema's `width`; shape `[P]`.
    pub widths: Option<Vec<f32>>,
    /// Root UV per curve (`groom_root_uv`, else a uniform `uv`); shape `[C]`.
    pub root_uvs: Option<Vec<Vec2>>,
    /// Guide flag per curve; shape `[C]`.
    pub guides: Option<Vec<bool>>,
    /// Group id per curve; shape `[C]`.
    pub group_ids: Option<Vec<i32>>,
    /// Strand id per curve; shape `[C]`.
    pub strand_ids: Option<Vec<i32>>,
    /// Colour per point; shape `[P]`.
    pub colors: Option<Vec<Vec3>>,
    /// Closest guide ids per curve; shape `[C]`.
    pub closest_guides: Option<Vec<[i32; 3]>>,
    /// Guide weights per curve; shape `[C]`.
    pub guide_weights: Option<Vec<[f32; 3]>>,
    /// `(major, minor)` of Epic's groom schema, if the file declares it.
    pub groom_version: Option<(i16, i16)>,
    /// `groom_tool`, if present.
    pub tool: Option<String>,
    /// The file units per metre used to convert (from the file's metadata, or assumed).
    pub units_per_metre: f32,
    /// Whether `units_per_metre` came from the file (`true`) or from the read options.
    pub units_from_file: bool,
}

impl OwnedCurves {
    /// Borrows the data as a [`CurvesSample`] (to write it again).
    pub fn as_sample(&self) -> CurvesSample<'_> {
        CurvesSample {
            points: &self.points,
            vertex_counts: &self.vertex_counts,
            widths: self.widths.as_deref(),
            root_uvs: self.root_uvs.as_deref(),
            guides: self.guides.as_deref(),
            group_ids: self.group_ids.as_deref(),
            strand_ids: self.strand_ids.as_deref(),
            colors: self.colors.as_deref(),
            closest_guides: self.closest_guides.as_deref(),
            guide_weights: self.guide_weights.as_deref(),
        }
    }
}

// ----------------------------------------------------------------------------------------------
// Writing

fn f32_bytes(v: impl IntoIterator<Item = f32>) -> Vec<u8> {
    v.into_iter().flat_map(f32::to_le_bytes).collect()
}

fn i32_bytes(v: impl IntoIterator<Item = i32>) -> Vec<u8> {
    v.into_iter().flat_map(i32::to_le_bytes).collect()
}

/// Metadata of a non-indexed `GeomParam` (what `OTypedGeomParam` writes).
fn geom_param_meta(pod: Pod, extent: u8, scope: GeomScope, interpretation: &str) -> MetaData {
    MetaData::new()
        .with("arrayExtent", "1")
        .with("geoScope", scope.token())
        .with("interpretation", interpretation)
        .with("isGeomParam", "true")
        .with("podExtent", &extent.to_string())
        .with("podName", pod.name())
}

fn geom_param(a: &GroomAttribute, bytes: Vec<u8>, len: usize) -> Property {
    Property::Array {
        name: a.name.into(),
        meta: geom_param_meta(a.pod, a.extent, a.scope, a.interpretation),
        pod: a.pod,
        extent: a.extent,
        bytes,
        len: len as u64,
    }
}

/// Writes `sample` as an Alembic (Ogawa) archive to `writer` (see the module docs for the layout).
pub fn write_curves<W: std::io::Write>(
    mut writer: W,
    sample: &CurvesSample<'_>,
    opts: &AbcOptions,
) -> Result<(), AlembicError> {
    let bytes = to_abc_bytes(sample, opts)?;
    writer.write_all(&bytes).map_err(|source| AlembicError::Io {
        path: "<writer>".into(),
        source,
    })
}

/// Serialises `sample` to the bytes of an Alembic (Ogawa) archive.
pub fn to_abc_bytes(sample: &CurvesSample<'_>, opts: &AbcOptions) -> Result<Vec<u8>, AlembicError> {
    sample.validate()?;
    let s = opts.units_per_metre;
    if !(s.is_finite() && s > 0.0) {
        return Err(AlembicError::BadUnits { value: s });
    }
    let unreal = opts.attributes == AbcAttributes::UnrealGroom;
    let n_curves = sample.vertex_counts.len();
    let n_points = sample.points.len();

    // --- The curves schema (.geom)
    let mut geom = Vec::new();
    geom.push(Property::Array {
        name: "P".into(),
        meta: MetaData::new()
            .with("geoScope", "vtx")
            .with("interpretation", "point"),
        pod: Pod::F32,
        extent: 3,
        bytes: f32_bytes(sample.points.iter().flat_map(|p| (*p * s).to_array())),
        len: n_points as u64,
    });
    let (mut lo, mut hi) = (glam::DVec3::splat(f64::MAX), glam::DVec3::splat(-f64::MAX));
    for p in sample.points {
        let q = (*p * s).as_dvec3();
        lo = lo.min(q);
        hi = hi.max(q);
    }
    geom.push(Property::Scalar {
        name: ".selfBnds".into(),
        meta: MetaData::new().with("interpretation", "box"),
        pod: Pod::F64,
        extent: 6,
        bytes: [lo.x, lo.y, lo.z, hi.x, hi.y, hi.z]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect(),
    });
    geom.push(Property::Array {
        name: "nVertices".into(),
        meta: MetaData::new(),
        pod: Pod::I32,
        extent: 1,
        bytes: i32_bytes(sample.vertex_counts.iter().map(|&n| n as i32)),
        len: n_curves as u64,
    });
    // type kLinear (1), wrap kNonPeriodic (0), basis kNoBasis (0), twice.
    geom.push(Property::Scalar {
        name: "curveBasisAndType".into(),
        meta: MetaData::new(),
        pod: Pod::U8,
        extent: 4,
        bytes: vec![1, 0, 0, 0],
    });
    if let Some(uv) = sample.root_uvs {
        geom.push(Property::Array {
            name: "uv".into(),
            meta: geom_param_meta(Pod::F32, 2, GeomScope::Uniform, "vector"),
            pod: Pod::F32,
            extent: 2,
            bytes: f32_bytes(uv.iter().flat_map(|v| v.to_array())),
            len: n_curves as u64,
        });
    }
    if let Some(w) = sample.widths {
        geom.push(Property::Array {
            name: "width".into(),
            meta: geom_param_meta(Pod::F32, 1, GeomScope::Vertex, ""),
            pod: Pod::F32,
            extent: 1,
            bytes: f32_bytes(w.iter().map(|x| x * s)),
            len: n_points as u64,
        });
    }

    // --- Unreal's per-strand / per-point attributes
    if unreal {
        let mut arb = Vec::new();
        if let Some(g) = sample.guides {
            arb.push(geom_param(
                &unreal::GUIDE,
                i32_bytes(g.iter().map(|&b| i32::from(b))),
                n_curves,
            ));
        }
        if let Some(g) = sample.group_ids {
            arb.push(geom_param(
                &unreal::GROUP_ID,
                i32_bytes(g.iter().copied()),
                n_curves,
            ));
        }
        let ids = match sample.strand_ids {
            Some(ids) => i32_bytes(ids.iter().copied()),
            None => i32_bytes(0..n_curves as i32),
        };
        arb.push(geom_param(&unreal::ID, ids, n_curves));
        if let Some(uv) = sample.root_uvs {
            arb.push(geom_param(
                &unreal::ROOT_UV,
                f32_bytes(uv.iter().flat_map(|v| v.to_array())),
                n_curves,
            ));
        }
        if let Some(w) = sample.widths {
            arb.push(geom_param(
                &unreal::WIDTH,
                f32_bytes(w.iter().map(|x| x * s)),
                n_points,
            ));
        }
        if let Some(c) = sample.colors {
            arb.push(geom_param(
                &unreal::COLOR,
                f32_bytes(c.iter().flat_map(|v| v.to_array())),
                n_points,
            ));
        }
        if let Some(cg) = sample.closest_guides {
            arb.push(geom_param(
                &unreal::CLOSEST_GUIDES,
                i32_bytes(cg.iter().flatten().copied()),
                n_curves,
            ));
        }
        if let Some(gw) = sample.guide_weights {
            arb.push(geom_param(
                &unreal::GUIDE_WEIGHTS,
                f32_bytes(gw.iter().flatten().copied()),
                n_curves,
            ));
        }
        geom.push(Property::Compound {
            name: ".arbGeomParams".into(),
            meta: MetaData::new(),
            children: arb,
        });
    }

    let curves = Object {
        name: opts.curves_name.clone(),
        meta: MetaData::new()
            .with("schema", "AbcGeom_Curve_v2")
            .with("schemaBaseType", "AbcGeom_GeomBase_v1")
            .with("schemaObjTitle", "AbcGeom_Curve_v2:.geom"),
        properties: vec![Property::Compound {
            name: ".geom".into(),
            meta: MetaData::new()
                .with("schema", "AbcGeom_Curve_v2")
                .with("schemaBaseType", "AbcGeom_GeomBase_v1"),
            children: geom,
        }],
        children: Vec::new(),
    };

    // --- The top Xform: identity (no ops), groom-wide attributes
    let mut xform_props = vec![Property::Scalar {
        name: ".inherits".into(),
        meta: MetaData::new(),
        pod: Pod::Bool,
        extent: 1,
        bytes: vec![1],
    }];
    if unreal {
        let mut tool = opts.application.replace('\0', "").into_bytes();
        tool.push(0);
        xform_props.push(Property::Compound {
            name: ".arbGeomParams".into(),
            meta: MetaData::new(),
            children: vec![
                geom_param(
                    &unreal::VERSION_MAJOR,
                    unreal::GROOM_VERSION_MAJOR.to_le_bytes().to_vec(),
                    1,
                ),
                geom_param(
                    &unreal::VERSION_MINOR,
                    unreal::GROOM_VERSION_MINOR.to_le_bytes().to_vec(),
                    1,
                ),
                geom_param(&unreal::TOOL, tool, 1),
            ],
        });
    }
    let xform = Object {
        name: opts.xform_name.clone(),
        meta: MetaData::new()
            .with("schema", "AbcGeom_Xform_v3")
            .with("schemaObjTitle", "AbcGeom_Xform_v3:.xform"),
        properties: vec![Property::Compound {
            name: ".xform".into(),
            meta: MetaData::new().with("schema", "AbcGeom_Xform_v3"),
            children: xform_props,
        }],
        children: vec![curves],
    };

    let sanitize = |v: &str| v.replace([';', '='], " ");
    let archive_meta = MetaData::new()
        .with(
            "_ai_AlembicVersion",
            "Alembic 1.8.12 (layout; written by the hairgen pure-Rust Ogawa writer)",
        )
        .with("_ai_Application", &sanitize(&opts.application))
        .with(
            "_ai_Description",
            "strand groom: metres x units_per_metre, +Y up",
        )
        .with(UNITS_METADATA_KEY, &format!("{s}"));
    self::core::write_archive(&[xform], &archive_meta)
}

// ----------------------------------------------------------------------------------------------
// Reading

/// Reads every `Curves` object of an Ogawa archive, assuming centimetres when the file does not
/// record its units (see [`read_curves_with`]).
pub fn read_curves(bytes: &[u8]) -> Result<OwnedCurves, AlembicError> {
    read_curves_with(bytes, &AbcReadOptions::default())
}

/// A typed view of an array property's values.
fn values_f32(p: &Property) -> Option<(Vec<f32>, u8)> {
    match p {
        Property::Array {
            pod: Pod::F32,
            extent,
            bytes,
            ..
        } => Some((
            bytes
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes")))
                .collect(),
            *extent,
        )),
        Property::Array {
            pod: Pod::F64,
            extent,
            bytes,
            ..
        } => Some((
            bytes
                .chunks_exact(8)
                .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")) as f32)
                .collect(),
            *extent,
        )),
        _ => None,
    }
}

fn values_i32(p: &Property) -> Option<(Vec<i32>, u8)> {
    let Property::Array {
        pod, extent, bytes, ..
    } = p
    else {
        return None;
    };
    let v: Vec<i32> = match pod {
        Pod::Bool | Pod::U8 => bytes.iter().map(|&b| i32::from(b)).collect(),
        Pod::I8 => bytes.iter().map(|&b| i32::from(b as i8)).collect(),
        Pod::I16 => bytes
            .chunks_exact(2)
            .map(|c| i32::from(i16::from_le_bytes([c[0], c[1]])))
            .collect(),
        Pod::U16 => bytes
            .chunks_exact(2)
            .map(|c| i32::from(u16::from_le_bytes([c[0], c[1]])))
            .collect(),
        Pod::I32 | Pod::U32 => bytes
            .chunks_exact(4)
            .map(|c| i32::from_le_bytes(c.try_into().expect("4 bytes")))
            .collect(),
        _ => return None,
    };
    Some((v, *extent))
}

/// A geometry parameter expanded to plain values: handles indexed params (`.vals` + `.indices`).
fn expand_param<T: Clone>(
    p: &Property,
    get: impl Fn(&Property) -> Option<(Vec<T>, u8)>,
) -> Option<(Vec<T>, u8, GeomScope)> {
    let scope = GeomScope::from_token(p.meta().get("geoScope")).unwrap_or(GeomScope::Constant);
    match p {
        Property::Compound { .. } => {
            let (vals, extent) = get(p.child(".vals")?)?;
            let (idx, _) = values_i32(p.child(".indices")?)?;
            let e = usize::from(extent.max(1));
            let mut out = Vec::with_capacity(idx.len() * e);
            for i in idx {
                let i = usize::try_from(i).ok()?;
                out.extend_from_slice(vals.get(i * e..(i + 1) * e)?);
            }
            Some((out, extent, scope))
        }
        _ => {
            let (v, e) = get(p)?;
            Some((v, e, scope))
        }
    }
}

/// Spreads a parameter of `extent` values per element to one per point (`per_point = true`) or
/// one per curve, from constant, uniform or vertex scope. `None` if the sizes do not fit.
fn spread<T: Clone>(vals: &[T], extent: usize, counts: &[u32], per_point: bool) -> Option<Vec<T>> {
    let n_curves = counts.len();
    let n_points: usize = counts.iter().map(|&c| c as usize).sum();
    let n = vals.len() / extent.max(1);
    if vals.len() != n * extent {
        return None;
    }
    let target = if per_point { n_points } else { n_curves };
    if n == target {
        return Some(vals.to_vec());
    }
    if n == 1 {
        return Some(vals.iter().cloned().cycle().take(target * extent).collect());
    }
    if per_point && n == n_curves {
        let mut out = Vec::with_capacity(n_points * extent);
        for (c, &k) in counts.iter().enumerate() {
            for _ in 0..k {
                out.extend_from_slice(&vals[c * extent..(c + 1) * extent]);
            }
        }
        return Some(out);
    }
    None
}

/// Like [`read_curves`], with the assumed units configurable.
pub fn read_curves_with(bytes: &[u8], opts: &AbcReadOptions) -> Result<OwnedCurves, AlembicError> {
    let archive = self::core::read_archive(bytes)?;
    let (units, from_file) = match archive.meta.get(UNITS_METADATA_KEY).parse::<f32>() {
        Ok(u) if u.is_finite() && u > 0.0 => (u, true),
        _ => (opts.assumed_units_per_metre, false),
    };
    if !(units.is_finite() && units > 0.0) {
        return Err(AlembicError::BadUnits { value: units });
    }
    let mut found = Vec::new();
    let mut xform_arb = None;
    collect_curves(&archive.top, &mut found, &mut xform_arb, 0);
    if found.is_empty() {
        return Err(AlembicError::NoCurves);
    }
    let parts: Vec<OwnedCurves> = found
        .iter()
        .map(|obj| read_one_curves(obj, units))
        .collect::<Result<_, _>>()?;
    let mut out = concat_curves(parts);
    out.units_per_metre = units;
    out.units_from_file = from_file;
    // Groom-wide attributes: from the first Xform carrying them, else from the curves.
    let mut version = (None, None);
    let mut tool = None;
    let arb_sources: Vec<&Property> = xform_arb
        .into_iter()
        .chain(
            found
                .iter()
                .filter_map(|o| o.property(".geom").and_then(|g| g.child(".arbGeomParams"))),
        )
        .collect();
    for arb in arb_sources {
        if version.0.is_none() {
            version.0 = arb
                .child("groom_version_major")
                .and_then(values_i32)
                .and_then(|(v, _)| v.first().copied());
        }
        if version.1.is_none() {
            version.1 = arb
                .child("groom_version_minor")
                .and_then(values_i32)
                .and_then(|(v, _)| v.first().copied());
        }
        if tool.is_none()
            && let Some(Property::Array {
                pod: Pod::String,
                bytes,
                ..
            }) = arb.child("groom_tool")
        {
            let end = bytes.iter().position(|&b| b == 0).unwrap_or(bytes.len());
            tool = Some(String::from_utf8_lossy(&bytes[..end]).into_owned());
        }
    }
    if let (Some(a), Some(b)) = version {
        out.groom_version = Some((a as i16, b as i16));
    }
    out.tool = tool;
    Ok(out)
}

fn collect_curves<'a>(
    obj: &'a Object,
    out: &mut Vec<&'a Object>,
    xform_arb: &mut Option<&'a Property>,
    depth: usize,
) {
    for child in &obj.children {
        let schema = child.meta.get("schema");
        if schema == "AbcGeom_Curve_v2"
            || child.meta.get("schemaObjTitle") == "AbcGeom_Curve_v2:.geom"
        {
            out.push(child);
        } else if schema == "AbcGeom_Xform_v3"
            && xform_arb.is_none()
            && let Some(arb) = child
                .property(".xform")
                .and_then(|x| x.child(".arbGeomParams"))
            && matches!(arb, Property::Compound { children, .. } if !children.is_empty())
        {
            *xform_arb = Some(arb);
        }
        if depth < 256 {
            collect_curves(child, out, xform_arb, depth + 1);
        }
    }
}

fn read_one_curves(obj: &Object, units: f32) -> Result<OwnedCurves, AlembicError> {
    let bad = |what: &str| AlembicError::Malformed {
        what: format!("curves object {:?}: {what}", obj.name),
    };
    let geom = obj
        .property(".geom")
        .ok_or_else(|| bad("no .geom schema compound"))?;
    let (p, pe) = geom
        .child("P")
        .and_then(values_f32)
        .ok_or_else(|| bad("no float P array"))?;
    if pe != 3 || p.len() % 3 != 0 {
        return Err(bad("P is not an array of 3-vectors"));
    }
    let inv = 1.0 / units;
    let points: Vec<Vec3> = p
        .chunks_exact(3)
        .map(|c| Vec3::new(c[0], c[1], c[2]) * inv)
        .collect();
    let (counts, _) = geom
        .child("nVertices")
        .and_then(values_i32)
        .ok_or_else(|| bad("no int nVertices array"))?;
    let mut vertex_counts = Vec::with_capacity(counts.len());
    for (i, &c) in counts.iter().enumerate() {
        if c < 1 {
            return Err(AlembicError::BadVertexCount {
                curve: i,
                count: c.max(0) as u64,
            });
        }
        vertex_counts.push(c as u32);
    }
    let total: u64 = vertex_counts.iter().map(|&c| u64::from(c)).sum();
    if total != points.len() as u64 {
        return Err(bad(&format!(
            "nVertices sums to {total} but P has {} points",
            points.len()
        )));
    }
    let arb = geom.child(".arbGeomParams");
    let attr = |name: &str| arb.and_then(|a| a.child(name));
    let per_point_f32 = |p: Option<&Property>, extent: usize| -> Option<Vec<f32>> {
        let (v, e, _) = expand_param(p?, values_f32)?;
        if usize::from(e) != extent {
            return None;
        }
        spread(&v, extent, &vertex_counts, true)
    };
    let per_curve_f32 = |p: Option<&Property>, extent: usize| -> Option<Vec<f32>> {
        let (v, e, _) = expand_param(p?, values_f32)?;
        if usize::from(e) != extent {
            return None;
        }
        spread(&v, extent, &vertex_counts, false)
    };
    let per_curve_i32 = |p: Option<&Property>, extent: usize| -> Option<Vec<i32>> {
        let (v, e, _) = expand_param(p?, values_i32)?;
        if usize::from(e) != extent {
            return None;
        }
        spread(&v, extent, &vertex_counts, false)
    };
    let widths = per_point_f32(attr("groom_width"), 1)
        .or_else(|| per_point_f32(geom.child("width"), 1))
        .map(|w| w.into_iter().map(|x| x * inv).collect());
    let root_uvs = per_curve_f32(attr("groom_root_uv"), 2)
        .or_else(|| per_curve_f32(geom.child("uv"), 2))
        .map(|v| v.chunks_exact(2).map(|c| Vec2::new(c[0], c[1])).collect());
    let colors = per_point_f32(attr("groom_color"), 3).map(|v| {
        v.chunks_exact(3)
            .map(|c| Vec3::new(c[0], c[1], c[2]))
            .collect()
    });
    let guides =
        per_curve_i32(attr("groom_guide"), 1).map(|v| v.into_iter().map(|g| g != 0).collect());
    let group_ids = per_curve_i32(attr("groom_group_id"), 1);
    let strand_ids = per_curve_i32(attr("groom_id"), 1);
    let closest_guides = per_curve_i32(attr("groom_closest_guides"), 3)
        .map(|v| v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect());
    let guide_weights = per_curve_f32(attr("groom_guide_weights"), 3)
        .map(|v| v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect());
    Ok(OwnedCurves {
        points,
        vertex_counts,
        widths,
        root_uvs,
        guides,
        group_ids,
        strand_ids,
        colors,
        closest_guides,
        guide_weights,
        ..OwnedCurves::default()
    })
}

fn concat_curves(mut parts: Vec<OwnedCurves>) -> OwnedCurves {
    if parts.len() == 1 {
        return parts.pop().expect("one part");
    }
    fn cat<T: Clone>(
        parts: &[OwnedCurves],
        f: impl Fn(&OwnedCurves) -> &Option<Vec<T>>,
    ) -> Option<Vec<T>> {
        let mut out = Vec::new();
        for p in parts {
            out.extend_from_slice(f(p).as_ref()?);
        }
        Some(out)
    }
    OwnedCurves {
        points: parts
            .iter()
            .flat_map(|p| p.points.iter().copied())
            .collect(),
        vertex_counts: parts
            .iter()
            .flat_map(|p| p.vertex_counts.iter().copied())
            .collect(),
        widths: cat(&parts, |p| &p.widths),
        root_uvs: cat(&parts, |p| &p.root_uvs),
        guides: cat(&parts, |p| &p.guides),
        group_ids: cat(&parts, |p| &p.group_ids),
        strand_ids: cat(&parts, |p| &p.strand_ids),
        colors: cat(&parts, |p| &p.colors),
        closest_guides: cat(&parts, |p| &p.closest_guides),
        guide_weights: cat(&parts, |p| &p.guide_weights),
        ..OwnedCurves::default()
    }
}

// ----------------------------------------------------------------------------------------------
// Groom adaptors

/// Serialises a groom: per-point widths (the strand width where no per-point width is stored),
/// guide flags, root UVs, colours; `groom_group_id` = the strand origin code
/// (0 root-traced, 1 gap-filled, 2 synthetic), so Unreal shows them as separate groups.
pub fn groom_to_abc_bytes(groom: &Groom, opts: &AbcOptions) -> Result<Vec<u8>, AlembicError> {
    let offsets = groom.offsets();
    let mut counts = Vec::with_capacity(groom.strand_count());
    for (i, w) in offsets.windows(2).enumerate() {
        let n = w[1] - w[0];
        let n = u32::try_from(n).map_err(|_| AlembicError::BadVertexCount {
            curve: i,
            count: n as u64,
        })?;
        counts.push(n);
    }
    let widths: Vec<f32> = match groom.point_widths() {
        Some(w) => w.to_vec(),
        None => offsets
            .windows(2)
            .zip(groom.widths())
            .flat_map(|(o, &w)| std::iter::repeat_n(w, o[1] - o[0]))
            .collect(),
    };
    let groups: Vec<i32> = groom
        .origins()
        .iter()
        .map(|o| i32::from(o.code()))
        .collect();
    let mut sample = CurvesSample::new(groom.points(), &counts)
        .with_widths(&widths)
        .with_guides(groom.guides())
        .with_group_ids(&groups);
    if let Some(uv) = groom.root_uvs() {
        sample = sample.with_root_uvs(uv);
    }
    if let Some(c) = groom.point_colors() {
        sample = sample.with_colors(c);
    }
    to_abc_bytes(&sample, opts)
}

/// Reads a groom from Alembic bytes (see [`groom_from_curves`]).
pub fn groom_from_abc_bytes(bytes: &[u8]) -> Result<Groom, AlembicError> {
    groom_from_curves(read_curves(bytes)?)
}

/// Builds a groom from read curves: per-point widths are kept as per-point widths, and each
/// strand's width is its root width; `groom_group_id` 0/1/2 become strand origins (other ids and
/// files without them: [`StrandOrigin::Synthetic`]).
pub fn groom_from_curves(c: OwnedCurves) -> Result<Groom, AlembicError> {
    let n = c.vertex_counts.len();
    let mut offsets = Vec::with_capacity(n + 1);
    offsets.push(0usize);
    for &k in &c.vertex_counts {
        offsets.push(offsets.last().copied().unwrap_or(0) + k as usize);
    }
    let mut parts = GroomParts::from_points(c.points, offsets);
    if let Some(w) = &c.widths {
        parts.width = parts.offsets.windows(2).map(|o| w[o[0]]).collect();
    }
    parts.point_width = c.widths;
    if let Some(g) = c.guides {
        parts.guide = g;
    }
    if let Some(ids) = &c.group_ids {
        parts.origin = ids
            .iter()
            .map(|&i| StrandOrigin::from_code(i64::from(i)).unwrap_or(StrandOrigin::Synthetic))
            .collect();
    }
    parts.root_uv = c.root_uvs;
    parts.point_color = c.colors;
    Ok(Groom::new(parts)?)
}

/// Writes a groom to an `.abc` file (written to a temporary file, then renamed).
pub fn write_abc(
    path: impl AsRef<Path>,
    groom: &Groom,
    opts: &AbcOptions,
) -> Result<(), AlembicError> {
    let path = path.as_ref();
    let bytes = groom_to_abc_bytes(groom, opts)?;
    let io = |source| AlembicError::Io {
        path: path.display().to_string(),
        source,
    };
    let tmp = path.with_extension("abc.tmp");
    std::fs::write(&tmp, &bytes).map_err(io)?;
    std::fs::rename(&tmp, path).map_err(io)
}

/// Reads a groom from an `.abc` file.
pub fn read_abc(path: impl AsRef<Path>) -> Result<Groom, AlembicError> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|source| AlembicError::Io {
        path: path.display().to_string(),
        source,
    })?;
    groom_from_abc_bytes(&bytes)
}

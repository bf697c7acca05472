//! Unreal Engine's groom attributes ("Alembic for Grooms Specification", Epic Games,
//! <https://dev.epicgames.com/documentation/en-us/unreal-engine/using-alembic-for-grooms-in-unreal-engine>,
//! schema version 1.5), as this writer stores them.
//!
//! Every attribute is a non-indexed `GeomParam` (an array property with `isGeomParam=true`,
//! `geoScope`, `podName`, `podExtent`, `arrayExtent=1` and, for vectors, `interpretation=vector`
//! metadata) in a `.arbGeomParams` compound:
//! - the groom-wide ones (`groom_version_major`, `groom_version_minor`, `groom_tool`) on the
//!   top `Xform` — the importer reads groom attributes from the first `IXform` under the top;
//! - the per-strand (uniform) and per-point (vertex) ones on the `Curves` object.
//!
//! The importer wraps each attribute in a typed `GeomParam` reader (`IInt32GeomParam`,
//! `IV2fGeomParam`, …), and those match POD, extent *and* `interpretation` exactly, so vectors
//! carry `interpretation=vector` (not `rgb` for colours).

use super::core::Pod;

/// Major version of Epic's groom schema this writer follows.
pub const GROOM_VERSION_MAJOR: i16 = 1;
/// Minor version of Epic's groom schema this writer follows.
pub const GROOM_VERSION_MINOR: i16 = 5;

/// Alembic geometry scope: how many values a geometry parameter has.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum GeomScope {
    /// One value for the whole object (`geoScope=con`).
    Constant,
    /// One value per curve (`geoScope=uni`).
    Uniform,
    /// One value per point, interpolated linearly (`geoScope=var`).
    Varying,
    /// One value per control point (`geoScope=vtx`).
    Vertex,
    /// One value per face corner (`geoScope=fvr`, meshes only).
    FaceVarying,
}

impl GeomScope {
    /// The `geoScope` metadata token.
    pub fn token(self) -> &'static str {
        match self {
            GeomScope::Constant => "con",
            GeomScope::Uniform => "uni",
            GeomScope::Varying => "var",
            GeomScope::Vertex => "vtx",
            GeomScope::FaceVarying => "fvr",
        }
    }

    /// Parses a `geoScope` token; a missing token means constant (as Alembic reads it).
    pub fn from_token(token: &str) -> Option<Self> {
        Some(match token {
            "" | "con" => GeomScope::Constant,
            "uni" => GeomScope::Uniform,
            "var" => GeomScope::Varying,
            "vtx" => GeomScope::Vertex,
            "fvr" => GeomScope::FaceVarying,
            _ => return None,
        })
    }
}

/// Which object of the written hierarchy holds an attribute.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Holder {
    /// The top `Xform` (groom-wide attributes).
    Xform,
    /// The `Curves` object.
    Curves,
}

/// One Unreal groom attribute as written: name, element type, scope and holder.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GroomAttribute {
    /// Property name in `.arbGeomParams`.
    pub name: &'static str,
    /// Element type.
    pub pod: Pod,
    /// PODs per value.
    pub extent: u8,
    /// Geometry scope.
    pub scope: GeomScope,
    /// `interpretation` metadata ("" for plain numbers).
    pub interpretation: &'static str,
    /// Object it lives on.
    pub holder: Holder,
}

const fn attr(
    name: &'static str,
    pod: Pod,
    extent: u8,
    scope: GeomScope,
    interpretation: &'static str,
    holder: Holder,
) -> GroomAttribute {
    GroomAttribute {
        name,
        pod,
        extent,
        scope,
        interpretation,
        holder,
    }
}

/// `groom_version_major`: int16, constant, 1.
pub const VERSION_MAJOR: GroomAttribute = attr(
    "groom_version_major",
    Pod::I16,
    1,
    GeomScope::Constant,
    "",
    Holder::Xform,
);
/// `groom_version_minor`: int16, constant, 5.
pub const VERSION_MINOR: GroomAttribute = attr(
    "groom_version_minor",
    Pod::I16,
    1,
    GeomScope::Constant,
    "",
    Holder::Xform,
);
/// `groom_tool`: string, constant: name and version of the writer.
pub const TOOL: GroomAttribute = attr(
    "groom_tool",
    Pod::String,
    1,
    GeomScope::Constant,
    "",
    Holder::Xform,
);
/// `groom_guide`: int32 per strand, 1 = guide (simulation) strand, 0 = render strand.
pub const GUIDE: GroomAttribute = attr(
    "groom_guide",
    Pod::I32,
    1,
    GeomScope::Uniform,
    "",
    Holder::Curves,
);
/// `groom_group_id`: int32 per strand.
pub const GROUP_ID: GroomAttribute = attr(
    "groom_group_id",
    Pod::I32,
    1,
    GeomScope::Uniform,
    "",
    Holder::Curves,
);
/// `groom_id`: int32 per strand (what `groom_closest_guides` refers to).
pub const ID: GroomAttribute = attr(
    "groom_id",
    Pod::I32,
    1,
    GeomScope::Uniform,
    "",
    Holder::Curves,
);
/// `groom_root_uv`: float32\[2\] per strand.
pub const ROOT_UV: GroomAttribute = attr(
    "groom_root_uv",
    Pod::F32,
    2,
    GeomScope::Uniform,
    "vector",
    Holder::Curves,
);
/// `groom_width`: float32 per point, in file units (centimetres by default).
pub const WIDTH: GroomAttribute = attr(
    "groom_width",
    Pod::F32,
    1,
    GeomScope::Vertex,
    "",
    Holder::Curves,
);
/// `groom_color`: float32\[3\] per point, linear RGB.
pub const COLOR: GroomAttribute = attr(
    "groom_color",
    Pod::F32,
    3,
    GeomScope::Vertex,
    "vector",
    Holder::Curves,
);
/// `groom_closest_guides`: int32\[3\] per strand, `groom_id`s of the three guides it follows.
pub const CLOSEST_GUIDES: GroomAttribute = attr(
    "groom_closest_guides",
    Pod::I32,
    3,
    GeomScope::Uniform,
    "vector",
    Holder::Curves,
);
/// `groom_guide_weights`: float32\[3\] per strand, weights of those guides.
pub const GUIDE_WEIGHTS: GroomAttribute = attr(
    "groom_guide_weights",
    Pod::F32,
    3,
    GeomScope::Uniform,
    "vector",
    Holder::Curves,
);

/// Every attribute this writer can emit.
pub const ALL: [GroomAttribute; 11] = [
    VERSION_MAJOR,
    VERSION_MINOR,
    TOOL,
    GUIDE,
    GROUP_ID,
    ID,
    ROOT_UV,
    WIDTH,
    COLOR,
    CLOSEST_GUIDES,
    GUIDE_WEIGHTS,
];

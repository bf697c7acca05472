//! LRM-like test inputs with known ground truth: what an image-to-3D model (Tripo, Hunyuan3D,
//! TRELLIS, Stable Fast 3D, …) returns for a portrait, built from the bundled hm08 body and
//! hair, in a known frame.
//!
//! A case is built in the **bust frame** (hm08's frame in metres: +Y up, the face toward +Z,
//! the subject's left at +X; the bust template `fixtures/bust/bust.obj` is cropped from the same
//! body, so this frame *is* the template's) and then moved into an input frame:
//!
//! `p_input = s·R·p_bust + t`, `R = R_convention · R_tilt` ([`FrameTruth`]).
//!
//! # What a case contains
//! - **Body** (`fixtures/body/body.glb`, skin texture on hm08's UVs), cropped to the
//!   [`Extent`] by a horizontal plane (closed at the cut); the crop heights come from hm08's
//!   joints ([`Extent::cut_y`]).
//! - **Hair solid H** ([`HairSource`]): a fitted MakeHuman proxy thickened,
//!   `H = {p : |p − c(p)| < t(p)}` with `c(p)` the closest card point and `t` the card
//!   thickness modulated by a fixed clump noise ([`hair_solid_sdf`]); or the strand envelope
//!   of a hair-synth [`crate::Style`]; or procedural spikes (a mohawk crest).
//! - Thin solids over the skin (offsets of the body surface along its normal, weighted by
//!   masks on the surface): a beard, a shirt; eyebrow cards thickened; floaters (small blobs,
//!   some dark like hair, some near the head) and optionally a background slab.
//! - **Fused soup** ([`Layout::FusedSoup`]): the union of all of them as one SDF on a grid of
//!   `voxel_m`, marching tetrahedra (hair-mesh), two Taubin steps, then vertex jitter
//!   (`noise_m`), ~2 % flipped faces, a few non-manifold fins and duplicated faces, vertices
//!   split along chart seams. **Nodes** ([`Layout::Nodes`]): body, hair, eyebrows, beard,
//!   floaters extracted separately, each its own mesh under a node hierarchy that carries the
//!   frame conversion (TRS and matrix nodes).
//! - Colour ([`ColourStorage`]): per vertex (`COLOR_0`), or a baked per-triangle atlas
//!   (JPEG or PNG) with per-corner UVs, or both. Each output vertex takes the [`Part`] and the
//!   colour of the nearest source surface (skin texture through hm08's UVs, the proxy textures
//!   through theirs; beard, eyebrows and the shirt take the hair's colour).
//!
//! # Ground truth ([`LrmCase`])
//! - `mesh`: exactly what [`hair_mesh::io::read_gltf`] returns for the written `mesh.glb`
//!   (input frame, input units).
//! - `parts`: one [`Part`] per vertex of `mesh`, in its order.
//! - `input_from_bust`: the similarity above.
//! - `hair_volume_m3`: `vol(H \ B)` in the bust frame, `B` the bust template's inside, on a
//!   grid of [`LrmSpec::truth_voxel_m`] (≤ the mesh voxel): `Σ clamp(½ − d/h, 0, 1)·h³` over the nodes of
//!   `d = max(d_H, −d_B)` (a smoothed inside indicator; second-order accurate on smooth
//!   surfaces), summed in a fixed order.
//!
//! [`write_lrm_case`] writes `mesh.glb` and `truth.json` ([`LrmTruth`], read back with
//! [`read_lrm_truth`]).

mod assets;
mod glb;
mod shapes;
mod soup;
mod truth;

use std::path::Path;

use glam::{DMat3, DMat4, DQuat, DVec3};
use hair_mesh::TriMesh;
use serde::{Deserialize, Serialize};

use crate::{Style, SynthError};

pub use assets::{BodyJoints, FaceLandmarks, LrmAssets};
pub use shapes::{CARD_THICKNESS_M, EYE_RADIUS_M, hair_solid_sdf};
pub use truth::{HairVolumes, LrmTruth, TRUTH_FORMAT, TRUTH_VOXEL_M, read_lrm_truth, truth_voxel};

/// Where the hair solid comes from.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HairSource {
    /// A fitted MakeHuman proxy under `fixtures/hair/<name>/` (`short02`, `bob01`, `long01`,
    /// `ponytail01`, `afro01`), thickened by [`CARD_THICKNESS_M`].
    Proxy(String),
    /// The strand envelope of a hair-synth groom of this style (grown with the spec's seed,
    /// 6000 strands, 3 mm envelope voxel), smoothed into a blob (σ ≈ 6 mm).
    Synth(Style),
    /// A procedural mohawk: a crest along the scalp's midline with tall spikes.
    Spikes,
    /// Procedural ringlets: a cap over the scalp and 14 helical locks hanging around the
    /// head, two each side beside the cheeks framing the face.
    Ringlets,
}

impl HairSource {
    /// A short name for ids and reports (`short02`, `synth_bob`, `spikes`).
    pub fn name(&self) -> String {
        match self {
            HairSource::Proxy(n) => n.clone(),
            HairSource::Synth(s) => format!("synth_{}", s.name()),
            HairSource::Spikes => "spikes".into(),
            HairSource::Ringlets => "ringlets".into(),
        }
    }
}

/// How much of the person the mesh shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Extent {
    /// Head and neck: cut at the neck joint's height.
    Head,
    /// Bust with shoulders: cut at the bust template's chest plane (the arms are kept).
    Bust,
    /// Half body: cut at the waist (hm08 `joint-spine-2`); the hands hang below and are cut.
    HalfBody,
    /// The whole body.
    FullBody,
}

impl Extent {
    /// Every extent.
    pub const ALL: [Extent; 4] = [
        Extent::Head,
        Extent::Bust,
        Extent::HalfBody,
        Extent::FullBody,
    ];

    /// The snake_case name.
    pub fn name(self) -> &'static str {
        match self {
            Extent::Head => "head",
            Extent::Bust => "bust",
            Extent::HalfBody => "half_body",
            Extent::FullBody => "full_body",
        }
    }

    /// The height of the cut plane in the bust frame (keep `y ≥ cut`), `None` for the full
    /// body: head = hm08 `joint-neck`'s height (the base of the neck, ≈ 0.589 m); bust = the
    /// bust template's chest cut (0.43 m, [`assets::BUST_CHEST_CUT_Y`]); half body = hm08
    /// `joint-spine-2`'s height (the waist, ≈ 0.280 m).
    ///
    /// # Units
    /// Metres.
    pub fn cut_y(self, joints: &BodyJoints) -> Option<f32> {
        match self {
            Extent::Head => Some(joints.neck.y),
            Extent::Bust => Some(assets::BUST_CHEST_CUT_Y),
            Extent::HalfBody => Some(joints.spine_2.y),
            Extent::FullBody => None,
        }
    }

    /// The default voxel for this extent: keeps a fused soup at roughly 150k–400k faces
    /// (marching tetrahedra give about 8–9 faces per voxel² of surface; a head with hair has
    /// 0.1–0.2 m² of it, a whole body about 2 m²).
    ///
    /// # Units
    /// Metres.
    pub fn default_voxel_m(self) -> f32 {
        match self {
            Extent::Head => 0.0035,
            Extent::Bust => 0.0045,
            Extent::HalfBody => 0.0055,
            Extent::FullBody => 0.008,
        }
    }

    /// The coarse voxel of CI cases ([`LrmSpec::small`]): 6 mm for a head, coarser for larger
    /// extents so that every small case has about 60k–100k faces.
    ///
    /// # Units
    /// Metres.
    pub fn small_voxel_m(self) -> f32 {
        match self {
            Extent::Head => 0.006,
            Extent::Bust => 0.008,
            Extent::HalfBody => 0.010,
            Extent::FullBody => 0.013,
        }
    }
}

/// A coordinate axis with a sign.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Axis {
    /// +X.
    PosX,
    /// −X.
    NegX,
    /// +Y.
    PosY,
    /// −Y.
    NegY,
    /// +Z.
    PosZ,
    /// −Z.
    NegZ,
}

impl Axis {
    /// The unit vector.
    pub fn vector(self) -> DVec3 {
        match self {
            Axis::PosX => DVec3::X,
            Axis::NegX => DVec3::NEG_X,
            Axis::PosY => DVec3::Y,
            Axis::NegY => DVec3::NEG_Y,
            Axis::PosZ => DVec3::Z,
            Axis::NegZ => DVec3::NEG_Z,
        }
    }

    /// `px`, `nx`, `py`, … .
    pub fn short_name(self) -> &'static str {
        match self {
            Axis::PosX => "px",
            Axis::NegX => "nx",
            Axis::PosY => "py",
            Axis::NegY => "ny",
            Axis::PosZ => "pz",
            Axis::NegZ => "nz",
        }
    }
}

/// The input frame's axes: which way is up and which way the face looks. The frame is
/// right-handed; the subject's left is `up × facing`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct FrameConvention {
    /// The up axis of the input frame.
    pub up: Axis,
    /// The direction the face looks in the input frame.
    pub facing: Axis,
}

impl FrameConvention {
    /// The convention with `up` and `facing`.
    pub const fn new(up: Axis, facing: Axis) -> FrameConvention {
        FrameConvention { up, facing }
    }

    /// +Y up, face toward +Z (glTF's frame; our own).
    pub const Y_UP_FACE_PZ: FrameConvention = FrameConvention::new(Axis::PosY, Axis::PosZ);
    /// +Y up, face toward −Z.
    pub const Y_UP_FACE_NZ: FrameConvention = FrameConvention::new(Axis::PosY, Axis::NegZ);
    /// +Z up, face toward −Y (Blender's front view looks along +Y).
    pub const Z_UP_FACE_NY: FrameConvention = FrameConvention::new(Axis::PosZ, Axis::NegY);
    /// +Z up, face toward +Y.
    pub const Z_UP_FACE_PY: FrameConvention = FrameConvention::new(Axis::PosZ, Axis::PosY);
    /// +Z up, face toward +X (TripoSR's own `run.py` export).
    pub const Z_UP_FACE_PX: FrameConvention = FrameConvention::new(Axis::PosZ, Axis::PosX);
    /// +Y up, face toward +X.
    pub const Y_UP_FACE_PX: FrameConvention = FrameConvention::new(Axis::PosY, Axis::PosX);
    /// +Y up, face toward −X.
    pub const Y_UP_FACE_NX: FrameConvention = FrameConvention::new(Axis::PosY, Axis::NegX);
    /// The named presets.
    pub const PRESETS: [FrameConvention; 7] = [
        Self::Y_UP_FACE_PZ,
        Self::Y_UP_FACE_NZ,
        Self::Z_UP_FACE_NY,
        Self::Z_UP_FACE_PY,
        Self::Z_UP_FACE_PX,
        Self::Y_UP_FACE_PX,
        Self::Y_UP_FACE_NX,
    ];

    /// `y_up_face_pz` etc.
    pub fn name(self) -> String {
        let up = match self.up {
            Axis::PosX => "x_up",
            Axis::NegX => "nx_up",
            Axis::PosY => "y_up",
            Axis::NegY => "ny_up",
            Axis::PosZ => "z_up",
            Axis::NegZ => "nz_up",
        };
        format!("{up}_face_{}", self.facing.short_name())
    }

    /// The preset named `name` ([`FrameConvention::name`]).
    pub fn from_name(name: &str) -> Option<FrameConvention> {
        Self::PRESETS.into_iter().find(|f| f.name() == name)
    }

    /// The rotation taking bust-frame axes to input axes: `R·Y = up`, `R·Z = facing`,
    /// `R·X = up × facing`. Errors when the axes are parallel.
    pub fn rotation(self) -> Result<DMat3, SynthError> {
        let (u, f) = (self.up.vector(), self.facing.vector());
        if u.dot(f).abs() > 0.5 {
            return Err(SynthError::InvalidFrame {
                up: self.up,
                facing: self.facing,
            });
        }
        Ok(DMat3::from_cols(u.cross(f), u, f))
    }
}

/// Units of the input frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Units {
    /// Metres (`s = 1`).
    Metres,
    /// Decimetres (`s = 10`).
    Decimetres,
    /// Centimetres (`s = 100`).
    Centimetres,
    /// Normalised: the longest side of the mesh's bounding box (in the input axes) is 1 and
    /// its centre is the origin.
    UnitCube,
}

impl Units {
    /// `m`, `dm`, `cm`, `unit`.
    pub fn short_name(self) -> &'static str {
        match self {
            Units::Metres => "m",
            Units::Decimetres => "dm",
            Units::Centimetres => "cm",
            Units::UnitCube => "unit",
        }
    }
}

/// Where the colour is stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ColourStorage {
    /// `COLOR_0` (normalised u8 RGBA).
    VertexColours,
    /// A base-colour texture (baked per-triangle atlas) and `TEXCOORD_0`.
    Texture,
    /// Both.
    Both,
}

/// Encoding of the baked texture.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ImageFormat {
    /// JPEG, quality 90.
    Jpeg,
    /// PNG.
    Png,
}

/// How the surfaces are packed into the file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Layout {
    /// One fused triangle soup, one primitive, the frame conversion baked into the vertices.
    FusedSoup,
    /// Body, hair, eyebrows, beard and floaters as separate meshes under a node hierarchy whose
    /// transforms (a matrix node, a rotation node, per-mesh translation nodes) carry the frame
    /// conversion.
    Nodes,
}

/// What a vertex of the output shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[repr(u8)]
pub enum Part {
    /// Skin (the body surface).
    Skin = 0,
    /// Scalp hair (the solid H).
    Hair = 1,
    /// Eyebrows.
    Eyebrow = 2,
    /// Beard.
    Beard = 3,
    /// The shirt.
    Shirt = 4,
    /// A floating blob.
    Floater = 5,
    /// The background slab.
    Background = 6,
}

impl Part {
    /// Every part, by code.
    pub const ALL: [Part; 7] = [
        Part::Skin,
        Part::Hair,
        Part::Eyebrow,
        Part::Beard,
        Part::Shirt,
        Part::Floater,
        Part::Background,
    ];

    /// The part of a code (`part as u8`).
    pub fn from_code(code: u8) -> Option<Part> {
        Part::ALL.get(code as usize).copied()
    }

    /// The snake_case name.
    pub fn name(self) -> &'static str {
        match self {
            Part::Skin => "skin",
            Part::Hair => "hair",
            Part::Eyebrow => "eyebrow",
            Part::Beard => "beard",
            Part::Shirt => "shirt",
            Part::Floater => "floater",
            Part::Background => "background",
        }
    }
}

/// Default [`LrmSpec::noise_m`].
///
/// # Units
/// Metres.
pub const DEFAULT_NOISE_M: f32 = 0.0002;
/// Default [`LrmSpec::floaters`].
pub const DEFAULT_FLOATERS: usize = 3;
/// Truth voxel of [`LrmSpec::small`].
///
/// # Units
/// Metres.
pub const SMALL_TRUTH_VOXEL_M: f32 = 0.004;
/// Default [`LrmSpec::seed`].
pub const DEFAULT_LRM_SEED: u64 = 11;

/// What to generate.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct LrmSpec {
    /// The hair.
    pub hair: HairSource,
    /// How much of the body.
    pub extent: Extent,
    /// The input frame's axes.
    pub frame: FrameConvention,
    /// The input frame's units.
    pub units: Units,
    /// Magnitude of the tilt away from upright (the axis is drawn from the seed, uniform on
    /// the sphere), in `[0, 45]`.
    ///
    /// # Units
    /// Degrees.
    pub tilt_deg: f32,
    /// Where the colour is stored.
    pub colour: ColourStorage,
    /// The baked texture's encoding (with [`ColourStorage::Texture`] or `Both`).
    pub image: ImageFormat,
    /// How the surfaces are packed.
    pub layout: Layout,
    /// A full beard.
    pub beard: bool,
    /// Eyebrows (`fixtures/eyebrows/eyebrow001`).
    pub eyebrows: bool,
    /// A shirt (short sleeves, neck to hips; only visible below the neck).
    pub shirt: bool,
    /// A thin slab behind the head (a background blob).
    pub background: bool,
    /// Floating blobs (1–3 cm; about a third near the head, about half dark like the hair).
    pub floaters: usize,
    /// Vertex jitter: each vertex moves by a uniform random vector in a ball of this radius
    /// (bust frame, before the frame conversion), `[0, 0.005]`.
    ///
    /// # Units
    /// Metres.
    pub noise_m: f32,
    /// Voxel of the fused SDF grid, `[0.001, 0.02]`.
    ///
    /// # Units
    /// Metres.
    pub voxel_m: f32,
    /// Voxel of the grid the truth volumes are computed on, `(0, voxel_m]` (see
    /// [`HairVolumes`]; [`truth_voxel`] by default).
    ///
    /// # Units
    /// Metres.
    pub truth_voxel_m: f32,
    /// Seed of every random choice.
    pub seed: u64,
}

impl LrmSpec {
    /// A spec with defaults: glTF frame, metres, upright, vertex colours (JPEG when baked),
    /// fused soup, eyebrows, a shirt unless the extent is [`Extent::Head`], no beard, no
    /// background, [`DEFAULT_FLOATERS`] floaters, [`DEFAULT_NOISE_M`] jitter, the extent's
    /// [`Extent::default_voxel_m`], seed [`DEFAULT_LRM_SEED`].
    pub fn new(hair: HairSource, extent: Extent) -> LrmSpec {
        LrmSpec {
            hair,
            extent,
            frame: FrameConvention::Y_UP_FACE_PZ,
            units: Units::Metres,
            tilt_deg: 0.0,
            colour: ColourStorage::VertexColours,
            image: ImageFormat::Jpeg,
            layout: Layout::FusedSoup,
            beard: false,
            eyebrows: true,
            shirt: extent != Extent::Head,
            background: false,
            floaters: DEFAULT_FLOATERS,
            noise_m: DEFAULT_NOISE_M,
            voxel_m: extent.default_voxel_m(),
            truth_voxel_m: truth_voxel(extent.default_voxel_m()),
            seed: DEFAULT_LRM_SEED,
        }
    }

    /// [`LrmSpec::new`] at the coarse CI voxel [`Extent::small_voxel_m`] (6–13 mm, about
    /// 60k–110k faces), truth volumes on [`SMALL_TRUTH_VOXEL_M`] (within 0.15 % of the
    /// converged value for card hair, 2 % for spikes; see [`TRUTH_VOXEL_M`]). See
    /// [`small_specs`].
    pub fn small(hair: HairSource, extent: Extent) -> LrmSpec {
        let v = extent.small_voxel_m();
        LrmSpec::new(hair, extent)
            .with_voxel_m(v)
            .with_truth_voxel_m(SMALL_TRUTH_VOXEL_M.min(v))
    }

    /// Sets [`LrmSpec::frame`].
    pub fn with_frame(mut self, frame: FrameConvention) -> Self {
        self.frame = frame;
        self
    }
    /// Sets [`LrmSpec::units`].
    pub fn with_units(mut self, units: Units) -> Self {
        self.units = units;
        self
    }
    /// Sets [`LrmSpec::tilt_deg`] (degrees).
    pub fn with_tilt_deg(mut self, tilt_deg: f32) -> Self {
        self.tilt_deg = tilt_deg;
        self
    }
    /// Sets [`LrmSpec::colour`].
    pub fn with_colour(mut self, colour: ColourStorage) -> Self {
        self.colour = colour;
        self
    }
    /// Sets [`LrmSpec::image`].
    pub fn with_image(mut self, image: ImageFormat) -> Self {
        self.image = image;
        self
    }
    /// Sets [`LrmSpec::layout`].
    pub fn with_layout(mut self, layout: Layout) -> Self {
        self.layout = layout;
        self
    }
    /// Sets [`LrmSpec::beard`].
    pub fn with_beard(mut self, beard: bool) -> Self {
        self.beard = beard;
        self
    }
    /// Sets [`LrmSpec::eyebrows`].
    pub fn with_eyebrows(mut self, eyebrows: bool) -> Self {
        self.eyebrows = eyebrows;
        self
    }
    /// Sets [`LrmSpec::shirt`].
    pub fn with_shirt(mut self, shirt: bool) -> Self {
        self.shirt = shirt;
        self
    }
    /// Sets [`LrmSpec::background`].
    pub fn with_background(mut self, background: bool) -> Self {
        self.background = background;
        self
    }
    /// Sets [`LrmSpec::floaters`].
    pub fn with_floaters(mut self, floaters: usize) -> Self {
        self.floaters = floaters;
        self
    }
    /// Sets [`LrmSpec::noise_m`] (metres).
    pub fn with_noise_m(mut self, noise_m: f32) -> Self {
        self.noise_m = noise_m;
        self
    }
    /// Sets [`LrmSpec::voxel_m`] (metres) and [`LrmSpec::truth_voxel_m`] to
    /// [`truth_voxel`]`(voxel_m)`.
    pub fn with_voxel_m(mut self, voxel_m: f32) -> Self {
        self.voxel_m = voxel_m;
        self.truth_voxel_m = truth_voxel(voxel_m);
        self
    }
    /// Sets [`LrmSpec::truth_voxel_m`] (metres).
    pub fn with_truth_voxel_m(mut self, truth_voxel_m: f32) -> Self {
        self.truth_voxel_m = truth_voxel_m;
        self
    }
    /// Sets [`LrmSpec::seed`].
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// A short id: `<frame>-<units>-<extent>-<hair>`.
    pub fn id(&self) -> String {
        format!(
            "{}-{}-{}-{}",
            self.frame.name(),
            self.units.short_name(),
            self.extent.name(),
            self.hair.name()
        )
    }

    /// Checks the ranges (the proxy name is checked against the assets by [`lrm_case`]).
    pub fn validate(&self) -> Result<(), SynthError> {
        let bad = |name, value: f64, hint| Err(SynthError::InvalidOption { name, value, hint });
        if !(self.voxel_m.is_finite() && (0.001..=0.02).contains(&self.voxel_m)) {
            return bad("voxel_m", self.voxel_m as f64, "0.001 ..= 0.02 m");
        }
        if !(self.truth_voxel_m.is_finite()
            && self.truth_voxel_m >= 0.0005
            && self.truth_voxel_m <= self.voxel_m)
        {
            return bad(
                "truth_voxel_m",
                self.truth_voxel_m as f64,
                "0.0005 m ..= voxel_m",
            );
        }
        if !(self.noise_m.is_finite() && (0.0..=0.005).contains(&self.noise_m)) {
            return bad("noise_m", self.noise_m as f64, "0 ..= 0.005 m");
        }
        if !(self.tilt_deg.is_finite() && (0.0..=45.0).contains(&self.tilt_deg)) {
            return bad("tilt_deg", self.tilt_deg as f64, "0 ..= 45 degrees");
        }
        if self.floaters > 64 {
            return bad("floaters", self.floaters as f64, "0 ..= 64");
        }
        self.frame.rotation()?;
        Ok(())
    }
}

/// The similarity from the bust frame to the input frame: `p_input = s·R·p_bust + t`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameTruth {
    /// `s`: input units per metre.
    pub scale: f64,
    /// `R` (unit quaternion).
    pub rotation: DQuat,
    /// `t`.
    ///
    /// # Units
    /// Input units.
    pub translation: DVec3,
}

impl FrameTruth {
    /// `s·R·p + t`.
    pub fn apply(&self, p_bust: DVec3) -> DVec3 {
        self.rotation * p_bust * self.scale + self.translation
    }

    /// `Rᵀ·(p − t)/s`.
    pub fn apply_inverse(&self, p_input: DVec3) -> DVec3 {
        self.rotation.inverse() * ((p_input - self.translation) / self.scale)
    }

    /// The 4×4 matrix of the similarity.
    pub fn matrix(&self) -> DMat4 {
        DMat4::from_scale_rotation_translation(
            DVec3::splat(self.scale),
            self.rotation,
            self.translation,
        )
    }

    /// The inverse similarity (input → bust).
    pub fn inverse(&self) -> FrameTruth {
        let r = self.rotation.inverse();
        FrameTruth {
            scale: 1.0 / self.scale,
            rotation: r,
            translation: -(r * self.translation) / self.scale,
        }
    }
}

/// Numbers about a generated case (not part of the truth; for reports).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct LrmStats {
    /// Grid nodes of the fused SDF.
    pub grid_nodes: usize,
    /// Faces of the extracted surfaces before damage.
    pub surface_faces: usize,
    /// Faces whose winding was flipped.
    pub flipped_faces: usize,
    /// Non-manifold fins added (each one triangle on an existing edge).
    pub fins: usize,
    /// Faces duplicated.
    pub duplicated_faces: usize,
    /// Faces dropped as degenerate after the jitter.
    pub dropped_faces: usize,
    /// Size of the baked texture, when there is one.
    pub texture_size: Option<[u32; 2]>,
    /// Vertices per part (by [`Part`] code).
    pub part_vertices: Vec<usize>,
}

/// A generated case.
#[derive(Clone, Debug)]
pub struct LrmCase {
    /// The mesh in the input frame: exactly what [`hair_mesh::io::read_gltf`] returns for the
    /// GLB that [`write_lrm_case`] writes ([`LrmCase::glb`]).
    pub mesh: TriMesh,
    /// Per vertex of `mesh`, in its order: what it shows.
    pub parts: Vec<Part>,
    /// The frame conversion.
    pub input_from_bust: FrameTruth,
    /// `vol(H \ B)` (see the module docs).
    ///
    /// # Units
    /// Cubic metres.
    pub hair_volume_m3: f64,
    /// All the volumes of the hair solid.
    pub volumes: HairVolumes,
    /// The crop plane's height in the bust frame (`None`: full body).
    ///
    /// # Units
    /// Metres.
    pub cut_y_m: Option<f32>,
    /// The bust's face landmarks in the bust frame.
    pub landmarks: FaceLandmarks,
    /// The spec it was made from.
    pub spec: LrmSpec,
    /// The encoded `mesh.glb`.
    pub glb: Vec<u8>,
    /// Report numbers.
    pub stats: LrmStats,
}

/// Generates a case (see the module docs).
///
/// # Errors
/// [`SynthError::InvalidOption`] / [`SynthError::InvalidFrame`] for a bad spec,
/// [`SynthError::UnknownProxy`] naming an unknown proxy, [`SynthError::Volume`] when a grid is
/// too large (raise `voxel_m`).
pub fn lrm_case(assets: &LrmAssets, spec: &LrmSpec) -> Result<LrmCase, SynthError> {
    spec.validate()?;
    let scene = shapes::Scene::new(assets, spec)?;
    let built = soup::build(assets, &scene, spec)?;
    let volumes = truth::hair_volumes(assets, &scene, spec)?;
    Ok(LrmCase {
        mesh: built.mesh,
        parts: built.parts,
        input_from_bust: built.input_from_bust,
        hair_volume_m3: volumes.hair_minus_bust_m3,
        volumes,
        cut_y_m: scene.cut_y,
        landmarks: assets.landmarks,
        spec: spec.clone(),
        glb: built.glb,
        stats: built.stats,
    })
}

/// The hair solid's function `f_H` (negative inside H; see [`hair_solid_sdf`]) of `spec` at
/// bust-frame points, clamped to a few voxels away from H.
///
/// # Units
/// Metres.
pub fn hair_sdf_at(
    assets: &LrmAssets,
    spec: &LrmSpec,
    points_bust: &[glam::Vec3],
) -> Result<Vec<f32>, SynthError> {
    use rayon::prelude::*;
    spec.validate()?;
    let scene = shapes::Scene::new(assets, spec)?;
    Ok(points_bust
        .par_iter()
        .map(|&p| scene.hair_value(p))
        .collect())
}

/// The hair volumes of `spec`'s hair solid on a grid of `voxel_m` (see [`HairVolumes`];
/// [`lrm_case`] uses [`LrmSpec::truth_voxel_m`]).
///
/// # Units
/// `voxel_m` in metres.
pub fn hair_volumes(
    assets: &LrmAssets,
    spec: &LrmSpec,
    voxel_m: f32,
) -> Result<HairVolumes, SynthError> {
    spec.validate()?;
    if !(voxel_m.is_finite() && (0.0005..=0.02).contains(&voxel_m)) {
        return Err(SynthError::InvalidOption {
            name: "voxel_m",
            value: voxel_m as f64,
            hint: "0.0005 ..= 0.02 m",
        });
    }
    let scene = shapes::Scene::new(assets, spec)?;
    truth::hair_volumes_on(assets, &scene, spec, voxel_m)
}

/// Writes `dir/mesh.glb` and `dir/truth.json` (creating `dir`).
pub fn write_lrm_case(dir: &Path, case: &LrmCase) -> Result<(), SynthError> {
    truth::write(dir, case)
}

/// Six small CI variants ([`LrmSpec::small`]): different frames, units, extents,
/// layouts and colour storage, with their ids.
pub fn small_specs() -> Vec<(String, LrmSpec)> {
    let p = |n: &str| HairSource::Proxy(n.into());
    let specs = [
        LrmSpec::small(p("short02"), Extent::Head)
            .with_frame(FrameConvention::Y_UP_FACE_NZ)
            .with_units(Units::Centimetres)
            .with_tilt_deg(8.0),
        LrmSpec::small(p("bob01"), Extent::HalfBody)
            .with_frame(FrameConvention::Z_UP_FACE_NY)
            .with_units(Units::UnitCube)
            .with_colour(ColourStorage::Texture)
            .with_tilt_deg(12.0),
        LrmSpec::small(p("long01"), Extent::Bust)
            .with_frame(FrameConvention::Y_UP_FACE_PX)
            .with_tilt_deg(6.0)
            .with_beard(true),
        LrmSpec::small(p("ponytail01"), Extent::FullBody)
            .with_frame(FrameConvention::Z_UP_FACE_PY)
            .with_units(Units::Decimetres)
            .with_tilt_deg(10.0),
        LrmSpec::small(p("afro01"), Extent::HalfBody)
            .with_frame(FrameConvention::Y_UP_FACE_NX)
            .with_units(Units::Metres)
            .with_layout(Layout::Nodes)
            .with_colour(ColourStorage::Both)
            .with_tilt_deg(14.0),
        LrmSpec::small(HairSource::Spikes, Extent::Head)
            .with_frame(FrameConvention::Y_UP_FACE_PZ)
            .with_units(Units::UnitCube)
            .with_tilt_deg(5.0)
            .with_background(true),
    ];
    specs
        .into_iter()
        .enumerate()
        .map(|(k, s)| {
            let s = s.with_seed(100 + k as u64);
            (format!("small-{}", s.id()), s)
        })
        .collect()
}

/// A textured half body (long01, +Z up facing −Y, centimetres, 8° tilt) at 3 mm voxels:
/// about 1.07M faces, the size of the paper's LRM meshes; for benchmarks.
pub fn million_face_spec() -> (String, LrmSpec) {
    (
        "1m-half_body".into(),
        LrmSpec::new(HairSource::Proxy("long01".into()), Extent::HalfBody)
            .with_frame(FrameConvention::Z_UP_FACE_NY)
            .with_units(Units::Centimetres)
            .with_tilt_deg(8.0)
            .with_colour(ColourStorage::Texture)
            .with_voxel_m(0.003)
            .with_seed(3000),
    )
}

/// The variants committed under `fixtures/lrm/` (regenerate byte for byte with
/// `cargo xtask lrm --fixtures`), coarse enough to stay under 1.5 MB together: a head in
/// centimetres facing −Z with vertex colours (15 mm voxel), a half body in a unit cube, z up,
/// as a node hierarchy with vertex colours and a beard (20 mm), and a head with a baked JPEG
/// atlas, +X facing (18 mm).
pub fn fixture_specs() -> Vec<(String, LrmSpec)> {
    let p = |n: &str| HairSource::Proxy(n.into());
    let specs = [
        LrmSpec::new(p("bob01"), Extent::Head)
            .with_frame(FrameConvention::Y_UP_FACE_NZ)
            .with_units(Units::Centimetres)
            .with_tilt_deg(8.0)
            .with_voxel_m(0.015)
            .with_truth_voxel_m(SMALL_TRUTH_VOXEL_M),
        LrmSpec::new(p("afro01"), Extent::HalfBody)
            .with_frame(FrameConvention::Z_UP_FACE_NY)
            .with_units(Units::UnitCube)
            .with_layout(Layout::Nodes)
            .with_beard(true)
            .with_tilt_deg(12.0)
            .with_voxel_m(0.02)
            .with_truth_voxel_m(SMALL_TRUTH_VOXEL_M),
        LrmSpec::new(p("short02"), Extent::Head)
            .with_frame(FrameConvention::Y_UP_FACE_PX)
            .with_units(Units::Metres)
            .with_colour(ColourStorage::Texture)
            .with_tilt_deg(10.0)
            .with_voxel_m(0.018)
            .with_truth_voxel_m(SMALL_TRUTH_VOXEL_M),
    ];
    specs
        .into_iter()
        .enumerate()
        .map(|(k, s)| {
            let s = s.with_seed(200 + k as u64);
            (format!("fixture-{}", s.id()), s)
        })
        .collect()
}

/// A unit quaternion for a rotation of `angle_deg` about a unit axis drawn from `seed`
/// (uniform on the sphere).
pub(crate) fn tilt_rotation(angle_deg: f64, seed: u64) -> DQuat {
    if angle_deg == 0.0 {
        return DQuat::IDENTITY;
    }
    let a = shapes::hash01(seed, 0x7117, 0) as f64;
    let b = shapes::hash01(seed, 0x7117, 1) as f64;
    let z = 2.0 * a - 1.0;
    let phi = std::f64::consts::TAU * b;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let axis = DVec3::new(r * phi.cos(), z, r * phi.sin()).normalize();
    DQuat::from_axis_angle(axis, angle_deg.to_radians())
}

/// How well a first stage (frame, alignment, hair region, Ω) did on a case.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FirstStageScore {
    /// RMS over the given face points `v` (bust frame) of `|A(T(v)) − v|`, `T` the truth
    /// (`input_from_bust`) and `A` the found input → bust similarity.
    ///
    /// # Units
    /// Metres.
    pub face_rms_m: f64,
    /// IoU of the found hair vertices with the [`Part::Hair`] vertices. Skin within 5 mm of
    /// the scalp patch is left out of both: the skin texture paints stubble there, and a
    /// hair-coloured surface lying on the scalp is short hair to any observer (it adds no
    /// volume to Ω either way).
    pub hair_iou: f64,
    /// Found Ω volume over the true Ω inside the crop
    /// ([`HairVolumes::hair_minus_bust_in_extent_m3`]).
    pub omega_ratio: f64,
    /// Found hair vertices that are a beard, a shirt or eyebrows.
    pub kept_beard_shirt_brows: usize,
}

/// What [`score_first_stage`] compares against: a case's parts, frame and volumes (from an
/// [`LrmCase`], or from `truth.json` via [`LrmTruth`]).
#[derive(Clone, Copy, Debug)]
pub struct CaseTruth<'a> {
    /// Per vertex of the case's mesh.
    pub parts: &'a [Part],
    /// The frame conversion.
    pub input_from_bust: &'a FrameTruth,
    /// The hair volumes.
    pub volumes: &'a HairVolumes,
}

impl LrmCase {
    /// The case's truth for [`score_first_stage`].
    pub fn truth(&self) -> CaseTruth<'_> {
        CaseTruth {
            parts: &self.parts,
            input_from_bust: &self.input_from_bust,
            volumes: &self.volumes,
        }
    }
}

/// Scores a first-stage result: `positions` the case mesh's vertices (input frame),
/// `found_bust_from_input` the similarity found (input → bust frame), `found_hair` per vertex,
/// `omega_m3` the found Ω volume; `face_points` the bust's face vertices and `scalp` the scalp
/// patch (bust frame).
///
/// # Errors
/// [`SynthError::InvalidOption`] when `positions` or `found_hair` is not one entry per part.
#[allow(clippy::too_many_arguments)] // the truth, the result, and the bust's two references
pub fn score_first_stage(
    truth: CaseTruth<'_>,
    positions: &[glam::Vec3],
    found_bust_from_input: &FrameTruth,
    found_hair: &[bool],
    omega_m3: f64,
    face_points: &[glam::Vec3],
    scalp: &hair_mesh::MeshQuery,
) -> Result<FirstStageScore, SynthError> {
    if found_hair.len() != truth.parts.len() || positions.len() != truth.parts.len() {
        return Err(SynthError::InvalidOption {
            name: "found_hair",
            value: found_hair.len() as f64,
            hint: "one flag and one position per vertex of the case's mesh",
        });
    }
    let t = truth.input_from_bust;
    let sq: f64 = face_points
        .iter()
        .map(|v| {
            let v = v.as_dvec3();
            (found_bust_from_input.apply(t.apply(v)) - v).length_squared()
        })
        .sum();
    let face_rms_m = (sq / face_points.len().max(1) as f64).sqrt();
    let (mut inter, mut union, mut kept) = (0usize, 0usize, 0usize);
    for ((f, p), v) in found_hair.iter().zip(truth.parts).zip(positions) {
        if *p == Part::Skin {
            let b = t.apply_inverse(v.as_dvec3()).as_vec3();
            if scalp.closest_point_within(b, 0.005).is_some() {
                continue;
            }
        }
        let is_hair = *p == Part::Hair;
        inter += (*f && is_hair) as usize;
        union += (*f || is_hair) as usize;
        kept += (*f && matches!(p, Part::Beard | Part::Shirt | Part::Eyebrow)) as usize;
    }
    Ok(FirstStageScore {
        face_rms_m,
        hair_iou: inter as f64 / union.max(1) as f64,
        omega_ratio: omega_m3 / truth.volumes.hair_minus_bust_in_extent_m3.max(1e-300),
        kept_beard_shirt_brows: kept,
    })
}

//! Mesh file IO: OBJ (+MTL texture), glTF/GLB (+embedded textures, vertex colours, Draco and
//! meshopt compression), PLY
//! (ascii, binary little/big endian).
//!
//! [`read_mesh`] and [`write_mesh`] dispatch on the file extension. Every format also has
//! functions that work on readers or byte slices, so tests and fuzzers need no files.
//!
//! Conventions of the loaded [`TriMesh`]: positions as stored in the file (no unit
//! conversion; glTF node transforms applied), UVs with **v up** (OBJ/OpenGL convention; glTF's
//! v-down UVs are converted as `v ← 1 − v` on read and back on write), colours as the stored
//! values mapped to `[0, 1]` (8-bit `/255`, 16-bit `/65535`, floats as is; no gamma
//! conversion), missing alpha = 1.
//!
//! Readers never panic on malformed input: truncated files, garbage and unsupported features
//! are [`IoError`]s that name the file and, where the format has them, the line (OBJ, MTL,
//! PLY ascii) or the byte offset (PLY binary, GLB).
//!
//! Which crate does what: OBJ is parsed by `tobj` after a fast validating pre-pass of our own
//! (it gives line numbers, which `tobj`'s errors lack, and rejects inputs on which `tobj` would
//! overflow); glTF JSON/GLB containers by `gltf`, with accessor decoding and bounds checks of our
//! own (the crate's readers index buffers without checks); PLY by hand, because no maintained
//! crate reads and writes binary and ascii PLY with list faces (the `ply-rs` family is
//! unmaintained and slow); GLB writing by hand (GLB is a 12-byte header plus two chunks).

use std::fmt;
use std::path::{Path, PathBuf};

use crate::mesh::{MeshDiagnostics, MeshError, Texture, TriMesh, Validation};

pub(crate) mod atlas;
mod gltf;
mod obj;
mod ply;

pub use self::gltf::{read_gltf, read_gltf_from_slice, write_glb, write_glb_to_vec};
pub use obj::{ObjGroup, read_obj, read_obj_from, read_obj_groups, write_obj, write_obj_to};
pub use ply::{PlyEncoding, read_ply, read_ply_from, write_ply, write_ply_ascii, write_ply_to};

/// Alias kept for symmetry with the writer: a GLB is read by [`read_gltf_from_slice`].
pub use self::gltf::read_gltf_from_slice as read_glb_from_slice;

/// A mesh file format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum Format {
    /// Wavefront OBJ.
    Obj,
    /// Wavefront material library (referenced by an OBJ).
    Mtl,
    /// Stanford PLY (ascii or binary).
    Ply,
    /// glTF 2.0 JSON (`.gltf`).
    Gltf,
    /// Binary glTF 2.0 (`.glb`).
    Glb,
    /// An image referenced as a texture.
    Image,
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Format::Obj => "OBJ",
            Format::Mtl => "MTL",
            Format::Ply => "PLY",
            Format::Gltf => "glTF",
            Format::Glb => "GLB",
            Format::Image => "image",
        })
    }
}

impl Format {
    /// The format of `path`, from its extension (case-insensitive): `.obj`, `.mtl`, `.ply`,
    /// `.gltf`, `.glb`. `None` for anything else.
    pub fn from_path(path: &Path) -> Option<Format> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        Some(match ext.as_str() {
            "obj" => Format::Obj,
            "mtl" => Format::Mtl,
            "ply" => Format::Ply,
            "gltf" => Format::Gltf,
            "glb" => Format::Glb,
            _ => return None,
        })
    }
}

/// Where in a file an error was found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Location {
    /// Nowhere in particular (the file as a whole).
    File,
    /// A 1-based line number (text formats).
    Line(usize),
    /// A 0-based byte offset (binary formats).
    Byte(u64),
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::File => Ok(()),
            Location::Line(l) => write!(f, ":{l}"),
            Location::Byte(b) => write!(f, " @ byte {b}"),
        }
    }
}

/// The path reported for data that was read from memory rather than a file.
pub const MEMORY_PATH: &str = "<memory>";

/// An error while reading or writing a mesh file. Every variant names the file; text formats
/// add the 1-based line, binary formats the byte offset ([`Location`]).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum IoError {
    /// The operating system failed to open, read or write the file.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The extension is not one of the supported formats.
    #[error(
        "{}: unknown mesh file extension {extension:?}; use .obj, .ply, .gltf or .glb",
        path.display()
    )]
    UnknownExtension {
        /// The file.
        path: PathBuf,
        /// Its extension (empty when it has none).
        extension: String,
    },
    /// The file is not well-formed (garbage, a bad number, an index out of range, ...).
    #[error("{}{location}: malformed {format} file: {message}", path.display())]
    Malformed {
        /// The file.
        path: PathBuf,
        /// Its format.
        format: Format,
        /// Where the problem was found.
        location: Location,
        /// What is wrong.
        message: String,
    },
    /// The file ends before the data its header announces.
    #[error(
        "{}{location}: truncated {format} file: expected {expected}; re-export or re-download it",
        path.display()
    )]
    Truncated {
        /// The file.
        path: PathBuf,
        /// Its format.
        format: Format,
        /// Where the data ran out.
        location: Location,
        /// What was still expected.
        expected: String,
    },
    /// The file is valid but uses a feature this reader does not support.
    #[error("{}{location}: unsupported {format} feature: {feature}", path.display())]
    Unsupported {
        /// The file.
        path: PathBuf,
        /// Its format.
        format: Format,
        /// Where the feature is used.
        location: Location,
        /// What is not supported, and how to work around it.
        feature: String,
    },
    /// A file referenced by the mesh (MTL library, texture image, external buffer) is missing
    /// or unreadable.
    #[error(
        "{}: cannot read {} referenced by it: {reason}; put it next to the mesh or remove the reference",
        path.display(), resource.display()
    )]
    MissingResource {
        /// The mesh file that references it.
        path: PathBuf,
        /// The referenced file as resolved.
        resource: PathBuf,
        /// Why it could not be read.
        reason: String,
    },
    /// A texture image could not be decoded or encoded.
    #[error("{}: texture image error: {source}", path.display())]
    Image {
        /// The image file (or the mesh file, for embedded images).
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: image::ImageError,
    },
    /// An image of a glTF file (embedded or referenced) could not be decoded.
    #[error(
        "{}: cannot decode glTF {image}: {source}; re-encode it as PNG, JPEG or WebP",
        path.display()
    )]
    GltfImage {
        /// The glTF file.
        path: PathBuf,
        /// The image: its index, MIME type and where its bytes are, e.g.
        /// `image 2 (image/webp, buffer view 5)`.
        image: String,
        /// The underlying error.
        #[source]
        source: image::ImageError,
    },
    /// The data parsed but does not make a valid mesh (see [`MeshError`]).
    #[error("{}: {source}", path.display())]
    Mesh {
        /// The file.
        path: PathBuf,
        /// The validation error.
        #[source]
        source: MeshError,
    },
}

/// The `path` field of every [`IoError`] variant (by reference or by mutable reference).
macro_rules! file_path {
    ($e:expr) => {
        match $e {
            IoError::Io { path, .. }
            | IoError::UnknownExtension { path, .. }
            | IoError::Malformed { path, .. }
            | IoError::Truncated { path, .. }
            | IoError::Unsupported { path, .. }
            | IoError::MissingResource { path, .. }
            | IoError::Image { path, .. }
            | IoError::GltfImage { path, .. }
            | IoError::Mesh { path, .. } => path,
        }
    };
}

impl IoError {
    /// The file the error is about.
    pub fn path(&self) -> &Path {
        file_path!(self)
    }

    /// Where in the file the error is, when known.
    pub fn location(&self) -> Location {
        match self {
            IoError::Malformed { location, .. }
            | IoError::Truncated { location, .. }
            | IoError::Unsupported { location, .. } => *location,
            _ => Location::File,
        }
    }

    /// Replaces the path of an error produced by an in-memory reader (which reports
    /// [`MEMORY_PATH`]) with the real file name. Paths of referenced resources are kept.
    pub(crate) fn at_path(mut self, file: &Path) -> IoError {
        let p = file_path!(&mut self);
        if p.as_os_str() == MEMORY_PATH {
            *p = file.to_path_buf();
        }
        self
    }
}

pub(crate) fn memory_path() -> PathBuf {
    PathBuf::from(MEMORY_PATH)
}

/// Everything `reader` holds (an in-memory reader's error: [`MEMORY_PATH`]).
pub(crate) fn read_all(reader: &mut impl std::io::Read) -> Result<Vec<u8>, IoError> {
    let mut bytes = Vec::new();
    reader
        .read_to_end(&mut bytes)
        .map_err(|e| io_error(&memory_path(), e))?;
    Ok(bytes)
}

pub(crate) fn malformed(format: Format, location: Location, message: impl Into<String>) -> IoError {
    IoError::Malformed {
        path: memory_path(),
        format,
        location,
        message: message.into(),
    }
}

pub(crate) fn truncated(
    format: Format,
    location: Location,
    expected: impl Into<String>,
) -> IoError {
    IoError::Truncated {
        path: memory_path(),
        format,
        location,
        expected: expected.into(),
    }
}

pub(crate) fn unsupported(
    format: Format,
    location: Location,
    feature: impl Into<String>,
) -> IoError {
    IoError::Unsupported {
        path: memory_path(),
        format,
        location,
        feature: feature.into(),
    }
}

pub(crate) fn io_error(path: &Path, source: std::io::Error) -> IoError {
    IoError::Io {
        path: path.to_path_buf(),
        source,
    }
}

pub(crate) fn mesh_error(source: MeshError) -> IoError {
    IoError::Mesh {
        path: memory_path(),
        source,
    }
}

/// Reads a whole file into memory (one allocation, sized from the metadata).
pub(crate) fn read_file(path: &Path) -> Result<Vec<u8>, IoError> {
    std::fs::read(path).map_err(|e| io_error(path, e))
}

/// Decodes an encoded image (PNG, JPEG or WebP, detected from its bytes) into a [`Texture`].
/// `path` names the image (or the file embedding it) in errors.
pub(crate) fn decode_texture(bytes: &[u8], path: &Path) -> Result<Texture, IoError> {
    let img = image::load_from_memory(bytes).map_err(|source| IoError::Image {
        path: path.to_path_buf(),
        source,
    })?;
    let rgba = img.into_rgba8();
    Ok(Texture {
        width: rgba.width(),
        height: rgba.height(),
        rgba: rgba.into_raw(),
    })
}

/// Reads and decodes the texture image at `image_path`; errors name `mesh_path` as the file
/// that references it.
pub(crate) fn load_texture_file(image_path: &Path, mesh_path: &Path) -> Result<Texture, IoError> {
    let bytes = std::fs::read(image_path).map_err(|e| IoError::MissingResource {
        path: mesh_path.to_path_buf(),
        resource: image_path.to_path_buf(),
        reason: e.to_string(),
    })?;
    decode_texture(&bytes, image_path)
}

/// Encodes a texture as PNG bytes.
pub(crate) fn encode_png(texture: &Texture, path: &Path) -> Result<Vec<u8>, IoError> {
    use image::ImageEncoder;
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(
            &texture.rgba,
            texture.width,
            texture.height,
            image::ExtendedColorType::Rgba8,
        )
        .map_err(|source| IoError::Image {
            path: path.to_path_buf(),
            source,
        })?;
    Ok(out)
}

/// Writes `bytes` to `path` through a temporary file in the same directory and a rename, so a
/// reader never sees a half-written file.
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty());
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "mesh".into());
    let tmp = match dir {
        Some(d) => d.join(format!(".{name}.tmp{}", std::process::id())),
        None => PathBuf::from(format!(".{name}.tmp{}", std::process::id())),
    };
    std::fs::write(&tmp, bytes).map_err(|e| io_error(path, e))?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        io_error(path, e)
    })
}

fn unknown_extension(path: &Path) -> IoError {
    IoError::UnknownExtension {
        path: path.to_path_buf(),
        extension: path
            .extension()
            .map(|e| e.to_string_lossy().into_owned())
            .unwrap_or_default(),
    }
}

/// Reads a mesh, choosing the format from the extension (`.obj`, `.gltf`, `.glb`, `.ply`,
/// case-insensitive). Textures referenced by the file (MTL `map_Kd`, glTF base colour, PLY
/// `comment TextureFile`) are loaded relative to the file's directory.
///
/// `validation` is passed to [`TriMesh::with_attributes`]; its repairs are returned.
pub fn read_mesh(
    path: &Path,
    validation: Validation,
) -> Result<(TriMesh, MeshDiagnostics), IoError> {
    match Format::from_path(path) {
        Some(Format::Obj) => read_obj(path, validation),
        Some(Format::Ply) => read_ply(path, validation),
        Some(Format::Gltf | Format::Glb) => read_gltf(path, validation),
        _ => Err(unknown_extension(path)),
    }
}

/// Writes a mesh, choosing the format from the extension: `.obj` (plus `<stem>.mtl` and
/// `<stem>.png` when the mesh has a texture), `.ply` (binary little endian, plus `<stem>.png`
/// for a texture) or `.glb` (texture embedded). `.gltf` is not written (use `.glb`).
pub fn write_mesh(path: &Path, mesh: &TriMesh) -> Result<(), IoError> {
    match Format::from_path(path) {
        Some(Format::Obj) => write_obj(path, mesh),
        Some(Format::Ply) => write_ply(path, mesh),
        Some(Format::Glb) => write_glb(path, mesh),
        Some(Format::Gltf) => Err(IoError::Unsupported {
            path: path.to_path_buf(),
            format: Format::Gltf,
            location: Location::File,
            feature: "writing .gltf JSON; write a .glb instead".into(),
        }),
        _ => Err(unknown_extension(path)),
    }
}

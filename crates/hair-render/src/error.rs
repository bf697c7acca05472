//! The crate's error type.

use std::path::PathBuf;

/// Everything that can go wrong in `hair-render`. Bad input (a malformed camera file, a buffer of
/// the wrong size) is kept apart from our own bugs ([`RenderError::Internal`]).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RenderError {
    /// A camera (or a view in `cameras.json`) has an invalid field.
    #[error("view {view:?}: field `{field}` {reason}")]
    InvalidCamera {
        /// Name of the view (or `"#<index>"` when it has no usable name).
        view: String,
        /// The JSON field that is wrong (`fx`, `width`, `world_from_camera`, ...).
        field: &'static str,
        /// What is wrong and how to fix it.
        reason: String,
    },
    /// `cameras.json` names a convention other than `"opencv"`.
    #[error(
        "field `convention` is {found:?}; only \"opencv\" (x right, y down, z forward) is supported"
    )]
    UnknownConvention {
        /// The convention found in the file.
        found: String,
    },
    /// Two views in `cameras.json` share a name.
    #[error(
        "field `name`: views #{first} and #{second} are both called {name:?}; names must be unique"
    )]
    DuplicateViewName {
        /// The repeated name.
        name: String,
        /// Index of the first view with that name.
        first: usize,
        /// Index of the second one.
        second: usize,
    },
    /// `cameras.json` is not valid JSON or lacks a field (serde's message names the field,
    /// line and column).
    #[error("cameras.json: {source}")]
    CamerasJson {
        /// The parser's error.
        #[from]
        source: serde_json::Error,
    },
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The PNG encoder or decoder failed.
    #[error("{}: {source}", path.display())]
    Image {
        /// The file.
        path: PathBuf,
        /// The image crate's error.
        source: image::ImageError,
    },
    /// The EXR writer or reader failed.
    #[error("{}: {message}", path.display())]
    Exr {
        /// The file.
        path: PathBuf,
        /// The exr crate's message.
        message: String,
    },
    /// A pixel or per-element buffer does not have the expected length.
    #[error("buffer `{what}` has {got} elements, expected {expected}")]
    BufferSize {
        /// Which buffer.
        what: &'static str,
        /// Expected element count.
        expected: usize,
        /// Actual element count.
        got: usize,
    },
    /// An image's size does not match its camera's.
    #[error(
        "view {view:?}: image is {got:?} but the camera is {expected:?} (width, height); resize it or fix cameras.json"
    )]
    ImageSize {
        /// Name of the view.
        view: String,
        /// Camera size `(width, height)`.
        expected: (u32, u32),
        /// Image size `(width, height)`.
        got: (u32, u32),
    },
    /// An answer image's aspect ratio is not its camera's (an answer of another size with the
    /// camera's aspect ratio is resampled; this one cannot be without distorting it).
    #[error(
        "view {view:?}: {} is {}x{} but the camera is {}x{}: another aspect ratio ({:.3} vs {:.3}); \
         crop or pad the answer to the camera's aspect ratio (any size), or fix cameras.json",
        file.display(),
        got.0,
        got.1,
        expected.0,
        expected.1,
        f64::from(got.0) / f64::from(got.1.max(1)),
        f64::from(expected.0) / f64::from(expected.1.max(1))
    )]
    AspectRatio {
        /// Name of the view.
        view: String,
        /// The answer's file.
        file: PathBuf,
        /// Camera size `(width, height)`.
        expected: (u32, u32),
        /// Answer size `(width, height)`.
        got: (u32, u32),
    },
    /// Strand input is malformed (offsets not a CSR index, non-finite points).
    #[error("strands: {reason}")]
    InvalidStrands {
        /// What is wrong.
        reason: String,
    },
    /// A bounding box is empty or not finite.
    #[error("bounding box min {min:?} max {max:?} is empty or not finite")]
    InvalidBoundingBox {
        /// Lower corner.
        min: [f32; 3],
        /// Upper corner.
        max: [f32; 3],
    },
    /// An option has a value outside its valid range.
    #[error("option `{option}` {reason}")]
    InvalidOption {
        /// The option's name.
        option: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// Nothing to put on a contact sheet.
    #[error("a contact sheet needs at least one image")]
    EmptyContactSheet,
}

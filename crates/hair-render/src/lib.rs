//! Cameras, the six standard views, CPU triangle and strand rasterizers, PNG/EXR output.
//!
//! Part of the hairgen workspace; see `docs/ARCHITECTURE.md`. Everything that turns geometry
//! into pixels, or pixels back into surface points, goes through here:
//!
//! - [`camera`]: [`Camera`] (pinhole, OpenCV axes, `world_from_camera`, pixel centres at
//!   `+0.5`), [`View`], `cameras.json` read/write with validation (docs/design.md §2).
//! - [`views`]: the paper's six standard views framing a bounding box, and user views.
//! - [`views_dir`]: the views folder (`cameras.json` + per-view render/guidance images).
//! - [`answer`]: image-model answers of another size or slightly off position, resampled to
//!   the camera and registered to the render.
//! - [`raster`]: the triangle rasterizer → [`GBuffer`] (depth, face id, barycentrics, normals).
//! - [`shade`]: the untextured grey render for the LMM (headlight + soft key + screen-space
//!   AO) and the textured / vertex-colour render.
//! - [`strands`]: the anti-aliased strand (polyline) rasterizer with Kajiya–Kay shading, the
//!   previews' hair model (highlights, depth darkening, per-point colours),
//!   orientation colouring, silhouettes and 2D orientation maps.
//! - [`preview`]: groom previews: the head in skin grey under strands lit with the hair model,
//!   turntable cameras.
//! - [`io`]: PNG 8/16-bit, animated PNG and EXR writers/readers, contact sheets.
//! - [`procedural`]: deterministic test geometry (a grooved head, strands on it) for tests and
//!   benchmarks.
//!
//! Conventions (docs/design.md §1): metres, +Y up, the face looks toward +Z; images are row-major
//! with row 0 at the top.
#![warn(missing_docs)]

pub mod answer;
pub mod camera;
pub mod error;
pub mod io;
pub mod preview;
pub mod procedural;
pub mod raster;
pub mod shade;
pub mod strands;
pub mod views;
pub mod views_dir;

pub use answer::{
    AnswerOptions, AnswerOutcome, AnswerReport, Registered, Registration, RegistrationMode,
    RegistrationTarget, RenderSilhouettes, check_answer_size, register_answer, resample_answer,
};
pub use camera::{
    Camera, View, parse_cameras_json, read_cameras_json, to_cameras_json, write_cameras_json,
};
pub use error::RenderError;
pub use preview::{GroomPreview, PreviewOptions, render_preview, turntable_views};
pub use raster::{GBuffer, NO_FACE, RasterOptions, rasterize};
pub use shade::{ShadeOptions, TextureOptions, render_grey, shade_grey, shade_textured};
pub use strands::{
    HairLighting, StrandImage, StrandOptions, StrandShading, StrandWidth, Strands,
    rasterize_strands,
};
pub use views::{
    STANDARD_VIEW_NAMES, ViewOptions, frame_points, frame_view, standard_views,
    standard_views_for_points,
};
pub use views_dir::{ViewAnswer, ViewImageKind, ViewsDir, write_views_dir};

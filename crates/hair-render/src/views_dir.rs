//! The views folder (docs/design.md §2): `cameras.json` plus, per view, optional images.
//!
//! ```text
//! views/cameras.json            the cameras (see [`crate::camera`])
//! views/<name>.render.png       untextured shaded render sent to the LMM
//! views/<name>.gray.png         grayscale guidance (LMM prompt 1)        — optional
//! views/<name>.parting.png      render + red #FF0000 parting line        — optional
//! views/<name>.constrained.png  render + blue #0000FF bound-hair mask    — optional
//! ```
//!
//! Any subset of views and images works: a missing image means "no evidence from that view",
//! never an error. An image of another size with its camera's aspect ratio is resampled to the
//! camera's size ([`crate::answer::resample_answer`]); another aspect ratio is an error naming
//! the view and the file. Image models often answer with JPEG, so `<name>.<kind>.jpg` / `.jpeg`
//! are accepted when the `.png` is absent.

use std::path::{Path, PathBuf};

use image::{DynamicImage, RgbImage};

use crate::answer::{
    AnswerOptions, AnswerReport, RenderSilhouettes, check_answer_size, register_answer,
    resample_answer,
};
use crate::camera::{View, read_cameras_json, write_cameras_json};
use crate::error::RenderError;
use crate::io::{read_image, write_png_rgb8};

/// File name of the cameras inside a views folder.
pub const CAMERAS_FILE: &str = "cameras.json";

/// The kinds of per-view image a views folder may hold.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ViewImageKind {
    /// `<name>.render.png`: the untextured render.
    Render,
    /// `<name>.gray.png`: grayscale strand-flow guidance.
    Gray,
    /// `<name>.parting.png`: render with a red parting line.
    Parting,
    /// `<name>.constrained.png`: render with blue over tied hair.
    Constrained,
}

impl ViewImageKind {
    /// Every kind, in file-listing order.
    pub const ALL: [ViewImageKind; 4] = [
        ViewImageKind::Render,
        ViewImageKind::Gray,
        ViewImageKind::Parting,
        ViewImageKind::Constrained,
    ];

    /// The middle part of the file name (`render`, `gray`, `parting`, `constrained`).
    pub fn suffix(self) -> &'static str {
        match self {
            ViewImageKind::Render => "render",
            ViewImageKind::Gray => "gray",
            ViewImageKind::Parting => "parting",
            ViewImageKind::Constrained => "constrained",
        }
    }
}

/// An opened views folder: its location and cameras.
#[derive(Clone, Debug)]
pub struct ViewsDir {
    dir: PathBuf,
    views: Vec<View>,
}

impl ViewsDir {
    /// Opens `dir`, reading and validating `dir/cameras.json`.
    ///
    /// # Errors
    /// A missing folder or `cameras.json` ([`RenderError::Io`] naming the file), or a malformed
    /// one (errors naming the view and field), or a folder with no views.
    pub fn open(dir: &Path) -> Result<ViewsDir, RenderError> {
        let cams = dir.join(CAMERAS_FILE);
        let views = read_cameras_json(&cams)?;
        if views.is_empty() {
            return Err(RenderError::InvalidOption {
                option: "views",
                reason: format!("{} lists no views", cams.display()),
            });
        }
        Ok(ViewsDir {
            dir: dir.to_path_buf(),
            views,
        })
    }

    /// The folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The views, in `cameras.json` order.
    pub fn views(&self) -> &[View] {
        &self.views
    }

    /// The path `<dir>/<name>.<kind>.png` (whether or not it exists).
    pub fn png_path(&self, view: &View, kind: ViewImageKind) -> PathBuf {
        self.dir
            .join(format!("{}.{}.png", view.name, kind.suffix()))
    }

    /// The existing file of `kind` for `view`: `.png`, else `.jpg`, else `.jpeg`.
    pub fn find(&self, view: &View, kind: ViewImageKind) -> Option<PathBuf> {
        ["png", "jpg", "jpeg"]
            .iter()
            .map(|ext| {
                self.dir
                    .join(format!("{}.{}.{ext}", view.name, kind.suffix()))
            })
            .find(|p| p.is_file())
    }

    /// Reads the image of `kind` for view `index`, resampled to the camera's size with the
    /// default [`AnswerOptions`]: `Ok(None)` when the file is absent.
    ///
    /// # Errors
    /// As [`ViewsDir::read_answer`].
    pub fn read(
        &self,
        index: usize,
        kind: ViewImageKind,
    ) -> Result<Option<DynamicImage>, RenderError> {
        Ok(self
            .read_answer(index, kind, &AnswerOptions::default())?
            .map(|a| a.image))
    }

    /// Reads the image of `kind` for view `index` and brings it to the camera's size
    /// ([`resample_answer`]): `Ok(None)` when the file is absent.
    ///
    /// # Errors
    /// An unreadable/undecodable file ([`RenderError::Image`] naming it), an image whose aspect
    /// ratio is not the camera's ([`RenderError::AspectRatio`] naming the view, the file and
    /// both sizes), an out-of-range `index`.
    pub fn read_answer(
        &self,
        index: usize,
        kind: ViewImageKind,
        opts: &AnswerOptions,
    ) -> Result<Option<ViewAnswer>, RenderError> {
        let Some(view) = self.views.get(index) else {
            return Err(RenderError::InvalidOption {
                option: "view index",
                reason: format!("{index} is out of range ({} views)", self.views.len()),
            });
        };
        let Some(path) = self.find(view, kind) else {
            return Ok(None);
        };
        let img = read_image(&path)?;
        let size_in = (img.width(), img.height());
        let resampled = check_answer_size(view, &path, size_in, opts.aspect_tolerance)?;
        let image = if resampled {
            resample_answer(&img, kind, view.camera.width, view.camera.height, opts)
        } else {
            img
        };
        Ok(Some(ViewAnswer {
            image,
            path,
            size_in,
            resampled,
        }))
    }

    /// Reads the answer of `kind` for view `index`, resamples it to the camera's size and
    /// registers it to the render's silhouettes `target` ([`register_answer`]): `Ok(None)` when
    /// the file is absent; otherwise the image on the camera's pixels (`None` when refused:
    /// blank, or it cannot be registered) and the report of what was done.
    ///
    /// # Errors
    /// As [`ViewsDir::read_answer`].
    pub fn read_registered(
        &self,
        index: usize,
        kind: ViewImageKind,
        target: &RenderSilhouettes,
        opts: &AnswerOptions,
    ) -> Result<Option<(Option<DynamicImage>, AnswerReport)>, RenderError> {
        let Some(answer) = self.read_answer(index, kind, opts)? else {
            return Ok(None);
        };
        let reg = register_answer(&answer.image, kind, target, opts);
        let report = AnswerReport {
            view: self.views[index].name.clone(),
            kind: kind.suffix().to_string(),
            file: answer.path.display().to_string(),
            size_in: [answer.size_in.0, answer.size_in.1],
            resampled: answer.resampled,
            registration: reg.registration,
        };
        Ok(Some((reg.image, report)))
    }

    /// Which kinds exist for each view (for reports): `[views][kinds]` in
    /// [`ViewImageKind::ALL`] order.
    pub fn inventory(&self) -> Vec<[bool; 4]> {
        self.views
            .iter()
            .map(|v| ViewImageKind::ALL.map(|k| self.find(v, k).is_some()))
            .collect()
    }
}

/// One image of a views folder, on its camera's pixels.
#[derive(Clone, Debug)]
pub struct ViewAnswer {
    /// The image at the camera's size (the file's pixels when its size was the camera's).
    pub image: DynamicImage,
    /// The file it came from.
    pub path: PathBuf,
    /// The file's size `(width, height)` in pixels.
    pub size_in: (u32, u32),
    /// Whether it was resampled (its size was not the camera's).
    pub resampled: bool,
}

/// Writes a views folder: `cameras.json` and `<name>.render.png` per view (`renders[i]` belongs
/// to `views[i]`). Creates `dir` if needed.
///
/// # Errors
/// Mismatched counts or sizes (naming the view), invalid cameras, IO errors naming the file.
pub fn write_views_dir(
    dir: &Path,
    views: &[View],
    renders: &[RgbImage],
) -> Result<(), RenderError> {
    if views.len() != renders.len() {
        return Err(RenderError::BufferSize {
            what: "renders",
            expected: views.len(),
            got: renders.len(),
        });
    }
    for (v, r) in views.iter().zip(renders) {
        v.check_image_size(r.width(), r.height())?;
    }
    std::fs::create_dir_all(dir).map_err(|source| RenderError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    write_cameras_json(&dir.join(CAMERAS_FILE), views)?;
    for (v, r) in views.iter().zip(renders) {
        write_png_rgb8(
            &dir.join(format!("{}.{}.png", v.name, ViewImageKind::Render.suffix())),
            r,
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::views::{ViewOptions, standard_views};
    use glam::Vec3;

    fn views(size: u32) -> Vec<View> {
        standard_views(
            Vec3::splat(-0.1),
            Vec3::splat(0.1),
            &ViewOptions::default().with_size(size),
        )
        .expect("valid box")
    }

    #[test]
    fn write_then_open_lists_renders_and_missing_guidance_is_none() {
        let tmp = tempfile::tempdir().expect("tempdir");
        let vs = views(32);
        let renders: Vec<RgbImage> = vs.iter().map(|_| RgbImage::new(32, 32)).collect();
        write_views_dir(tmp.path(), &vs, &renders).expect("write");
        let d = ViewsDir::open(tmp.path()).expect("open");
        assert_eq!(d.views().len(), 6);
        assert_eq!(d.views()[0].name, vs[0].name);
        let inv = d.inventory();
        assert!(inv.iter().all(|k| k == &[true, false, false, false]));
        assert!(d.read(0, ViewImageKind::Render).expect("read").is_some());
        assert!(d.read(0, ViewImageKind::Gray).expect("read").is_none());
        assert!(d.read(99, ViewImageKind::Gray).is_err());
    }

    #[test]
    fn wrong_size_names_the_view_and_jpeg_is_found() {
        let tmp = tempfile::tempdir().expect("tempdir");
        let vs = views(32);
        let renders: Vec<RgbImage> = vs.iter().map(|_| RgbImage::new(32, 32)).collect();
        write_views_dir(tmp.path(), &vs, &renders).expect("write");
        let d = ViewsDir::open(tmp.path()).expect("open");
        let name = &d.views()[1].name;
        image::DynamicImage::ImageRgb8(RgbImage::new(16, 32))
            .save(tmp.path().join(format!("{name}.gray.jpg")))
            .expect("save jpg");
        let e = d.read(1, ViewImageKind::Gray).expect_err("size mismatch");
        let msg = e.to_string();
        assert!(msg.contains(name.as_str()) && msg.contains("16"), "{msg}");
    }

    #[test]
    fn missing_folder_and_empty_cameras_are_errors() {
        let tmp = tempfile::tempdir().expect("tempdir");
        let e = ViewsDir::open(&tmp.path().join("nope")).expect_err("missing");
        assert!(e.to_string().contains("cameras.json"), "{e}");
        std::fs::write(
            tmp.path().join(CAMERAS_FILE),
            r#"{"convention":"opencv","views":[]}"#,
        )
        .expect("write");
        assert!(ViewsDir::open(tmp.path()).is_err());
    }
}

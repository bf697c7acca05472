//! Guidance images from a views folder (docs/design.md §2), built on [`hair_render::ViewsDir`].
//!
//! `views/<name>.gray.png` (an LMM's grayscale guidance) or `views/<name>.render.png` (the
//! untextured render, for [`crate::classical_guidance`]) as an [`ImageF32`] in `[0, 1]` (8-bit
//! luma / 255). A missing file is `Ok(None)`: no evidence from that view. An image of another
//! size with its camera's aspect ratio is resampled to the camera's size
//! ([`hair_render::answer`]); another aspect ratio is [`FieldError::ViewSize`] naming the view
//! and both sizes.

use hair_render::{RenderError, ViewImageKind, ViewsDir};

use crate::FieldError;
use crate::orient2d::ImageF32;

/// Reads the image of `kind` for view `index` of `views` as luma in `[0, 1]`; `Ok(None)` when
/// the file is absent.
///
/// # Errors
/// [`FieldError::ViewSize`] when the image's aspect ratio is not the camera's;
/// [`FieldError::ReadImage`] when the file cannot be read or decoded, or `index` is out of range.
pub fn read_guidance(
    views: &ViewsDir,
    index: usize,
    kind: ViewImageKind,
) -> Result<Option<ImageF32>, FieldError> {
    let name = views
        .views()
        .get(index)
        .map_or_else(|| format!("#{index}"), |v| v.name.clone());
    match views.read(index, kind) {
        Ok(Some(img)) => Ok(Some(ImageF32::from_dynamic(&img))),
        Ok(None) => Ok(None),
        Err(
            RenderError::ImageSize {
                view,
                expected,
                got,
            }
            | RenderError::AspectRatio {
                view,
                expected,
                got,
                ..
            },
        ) => Err(FieldError::ViewSize {
            view,
            expected,
            got,
        }),
        Err(e) => Err(FieldError::ReadImage {
            view: name,
            message: e.to_string(),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;
    use hair_render::{Camera, View, write_cameras_json};

    fn folder() -> (tempfile::TempDir, ViewsDir) {
        let tmp = tempfile::tempdir().unwrap();
        let cam =
            Camera::look_at(Vec3::new(0.0, 0.0, 1.0), Vec3::ZERO, Vec3::Y, 8, 6, 0.8).unwrap();
        let views = vec![View::new("front", cam), View::new("side", cam)];
        write_cameras_json(&tmp.path().join("cameras.json"), &views).unwrap();
        let dir = ViewsDir::open(tmp.path()).unwrap();
        (tmp, dir)
    }

    #[test]
    fn present_missing_wrong_size_and_garbage() {
        let (tmp, dir) = folder();
        let mut img = image::GrayImage::new(8, 6);
        img.put_pixel(3, 2, image::Luma([255]));
        img.save(tmp.path().join("front.gray.png")).unwrap();
        let g = read_guidance(&dir, 0, ViewImageKind::Gray)
            .unwrap()
            .unwrap();
        assert_eq!((g.width, g.height), (8, 6));
        assert_eq!(g.data[2 * 8 + 3], 1.0);
        assert_eq!(g.data.iter().filter(|v| **v > 0.0).count(), 1);
        // Missing file: no evidence, no error.
        assert_eq!(read_guidance(&dir, 1, ViewImageKind::Gray).unwrap(), None);
        assert_eq!(read_guidance(&dir, 0, ViewImageKind::Render).unwrap(), None);
        // Twice the size: resampled to the camera's (the lit pixel spreads over its footprint).
        let mut big = image::GrayImage::new(16, 12);
        big.put_pixel(7, 5, image::Luma([255]));
        big.save(tmp.path().join("side.gray.png")).unwrap();
        let g = read_guidance(&dir, 1, ViewImageKind::Gray)
            .unwrap()
            .unwrap();
        assert_eq!((g.width, g.height), (8, 6));
        assert!(g.data[2 * 8 + 3] > 0.0);
        // Another aspect ratio: an error naming the view and both sizes.
        image::GrayImage::new(5, 5)
            .save(tmp.path().join("side.gray.png"))
            .unwrap();
        let e = read_guidance(&dir, 1, ViewImageKind::Gray).unwrap_err();
        assert_eq!(
            e,
            FieldError::ViewSize {
                view: "side".into(),
                expected: (8, 6),
                got: (5, 5)
            }
        );
        let msg = e.to_string();
        assert!(
            msg.contains("side") && msg.contains("5x5") && msg.contains("8x6"),
            "{msg}"
        );
        // Garbage bytes: a read error naming the view.
        std::fs::write(tmp.path().join("front.render.png"), b"not a png").unwrap();
        match read_guidance(&dir, 0, ViewImageKind::Render) {
            Err(FieldError::ReadImage { view, .. }) => assert_eq!(view, "front"),
            other => panic!("expected ReadImage, got {other:?}"),
        }
        assert!(matches!(
            read_guidance(&dir, 7, ViewImageKind::Gray),
            Err(FieldError::ReadImage { .. })
        ));
    }
}

//! The six standard views of the paper and bounding-box framing for user views.
//!
//! The subject faces +Z with +Y up (docs/design.md §1), so the subject's left side is +X.
//!
//! | name | camera looks from | image right is |
//! | --- | --- | --- |
//! | `front` | +Z (toward −Z) | +X |
//! | `left` | +X, the subject's left | −Z |
//! | `back` | −Z | −X |
//! | `right` | −X, the subject's right | +Z |
//! | `top_left` | front-left-above: azimuth 45° toward +X, elevation 45° | |
//! | `top_right` | front-right-above: azimuth 45° toward −X, elevation 45° | |
//!
//! Every camera looks at the bounding-box centre with image "up" as close to world +Y as
//! possible, has square pixels, the principal point at the image centre and the vertical field
//! of view of [`ViewOptions::fov_y_deg`]; its distance is the smallest at which all eight box
//! corners project inside the image with a margin of [`ViewOptions::margin`] on each side.
//! [`standard_views_for_points`] / [`frame_points`] frame actual points (e.g. the mesh's vertices)
//! instead, which makes the diagonal top views of round subjects much larger.

use glam::{Affine3A, Vec3};
use serde::{Deserialize, Serialize};

use crate::camera::{Camera, View, rotation_from_forward_up};
use crate::error::RenderError;

/// Default image size of the standard views (the paper's 1024²).
///
/// # Units
/// Pixels.
pub const DEFAULT_VIEW_SIZE: u32 = 1024;
/// Default vertical field of view.
///
/// # Units
/// Degrees.
pub const DEFAULT_FOV_Y_DEG: f32 = 30.0;
/// Default margin on each side of the image, as a fraction of the image size.
pub const DEFAULT_MARGIN: f32 = 0.06;
/// Default elevation of the two top views.
///
/// # Units
/// Degrees.
pub const DEFAULT_TOP_ELEVATION_DEG: f32 = 45.0;
/// Default azimuth of the two top views from the front, toward the subject's left (+X) or
/// right (−X).
///
/// # Units
/// Degrees.
pub const DEFAULT_TOP_AZIMUTH_DEG: f32 = 45.0;

/// The names of the standard views, in order.
pub const STANDARD_VIEW_NAMES: [&str; 6] =
    ["front", "left", "back", "right", "top_left", "top_right"];

/// Options of [`standard_views`] and [`frame_view`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
#[serde(default)]
pub struct ViewOptions {
    /// Image width and height in pixels (see [`DEFAULT_VIEW_SIZE`]).
    pub size: u32,
    /// Vertical field of view in degrees (see [`DEFAULT_FOV_Y_DEG`]).
    pub fov_y_deg: f32,
    /// Margin per side as a fraction of the image size, in `[0, 0.45]` (see [`DEFAULT_MARGIN`]).
    pub margin: f32,
    /// Elevation of the top views in degrees (see [`DEFAULT_TOP_ELEVATION_DEG`]).
    pub top_elevation_deg: f32,
    /// Azimuth of the top views in degrees (see [`DEFAULT_TOP_AZIMUTH_DEG`]).
    pub top_azimuth_deg: f32,
}

impl Default for ViewOptions {
    fn default() -> Self {
        ViewOptions {
            size: DEFAULT_VIEW_SIZE,
            fov_y_deg: DEFAULT_FOV_Y_DEG,
            margin: DEFAULT_MARGIN,
            top_elevation_deg: DEFAULT_TOP_ELEVATION_DEG,
            top_azimuth_deg: DEFAULT_TOP_AZIMUTH_DEG,
        }
    }
}

impl ViewOptions {
    /// Sets [`ViewOptions::size`].
    pub fn with_size(mut self, size: u32) -> Self {
        self.size = size;
        self
    }
    /// Sets [`ViewOptions::fov_y_deg`].
    pub fn with_fov_y_deg(mut self, fov_y_deg: f32) -> Self {
        self.fov_y_deg = fov_y_deg;
        self
    }
    /// Sets [`ViewOptions::margin`].
    pub fn with_margin(mut self, margin: f32) -> Self {
        self.margin = margin;
        self
    }
    /// Sets [`ViewOptions::top_elevation_deg`].
    pub fn with_top_elevation_deg(mut self, deg: f32) -> Self {
        self.top_elevation_deg = deg;
        self
    }
    /// Sets [`ViewOptions::top_azimuth_deg`].
    pub fn with_top_azimuth_deg(mut self, deg: f32) -> Self {
        self.top_azimuth_deg = deg;
        self
    }

    fn validate(&self) -> Result<(), RenderError> {
        if self.size == 0 {
            return Err(RenderError::InvalidOption {
                option: "size",
                reason: "must be at least 1 pixel".into(),
            });
        }
        if !(self.fov_y_deg > 0.5 && self.fov_y_deg < 170.0) {
            return Err(RenderError::InvalidOption {
                option: "fov_y_deg",
                reason: format!("must be in (0.5, 170) degrees, got {}", self.fov_y_deg),
            });
        }
        if !(0.0..=0.45).contains(&self.margin) {
            return Err(RenderError::InvalidOption {
                option: "margin",
                reason: format!("must be in [0, 0.45], got {}", self.margin),
            });
        }
        for (option, v) in [
            ("top_elevation_deg", self.top_elevation_deg),
            ("top_azimuth_deg", self.top_azimuth_deg),
        ] {
            if !(v.is_finite() && v.abs() < 89.0) {
                return Err(RenderError::InvalidOption {
                    option,
                    reason: format!("must be in (−89, 89) degrees, got {v}"),
                });
            }
        }
        Ok(())
    }
}

/// Unit direction from the subject toward the camera for azimuth `az` (from +Z toward +X) and
/// elevation `el` (toward +Y).
///
/// # Units
/// Radians.
pub fn direction_from_angles(azimuth: f32, elevation: f32) -> Vec3 {
    Vec3::new(
        azimuth.sin() * elevation.cos(),
        elevation.sin(),
        azimuth.cos() * elevation.cos(),
    )
}

/// The six standard views framing the box `[bbox_min, bbox_max]`, named
/// [`STANDARD_VIEW_NAMES`]. See the module docs.
///
/// # Units
/// Box corners in metres.
pub fn standard_views(
    bbox_min: Vec3,
    bbox_max: Vec3,
    opts: &ViewOptions,
) -> Result<Vec<View>, RenderError> {
    opts.validate()?;
    let dirs = standard_directions(opts);
    STANDARD_VIEW_NAMES
        .iter()
        .zip(dirs)
        .map(|(name, d)| frame_view(name, bbox_min, bbox_max, d, opts))
        .collect()
}

/// A view named `name` looking at the box centre from direction `toward_camera` (from the
/// subject to the camera; need not be unit length), framed as described in the module docs.
/// The image "up" is world +Y, or +Z when looking straight up or down.
///
/// # Units
/// Box corners in metres.
pub fn frame_view(
    name: &str,
    bbox_min: Vec3,
    bbox_max: Vec3,
    toward_camera: Vec3,
    opts: &ViewOptions,
) -> Result<View, RenderError> {
    if !(bbox_min.is_finite() && bbox_max.is_finite() && bbox_min.cmple(bbox_max).all()) {
        return Err(RenderError::InvalidBoundingBox {
            min: bbox_min.to_array(),
            max: bbox_max.to_array(),
        });
    }
    let corners: Vec<Vec3> = (0..8)
        .map(|k| {
            Vec3::new(
                if k & 1 == 0 { bbox_min.x } else { bbox_max.x },
                if k & 2 == 0 { bbox_min.y } else { bbox_max.y },
                if k & 4 == 0 { bbox_min.z } else { bbox_max.z },
            )
        })
        .collect();
    frame_points_impl(name, &corners, toward_camera, opts)
}

/// Like [`frame_view`], but tight around `points` (e.g. a mesh's vertices) instead of their
/// bounding box's corners: the camera looks at the points' bounding-box centre and the nearest
/// point to the image border sits exactly at the margin. Diagonal views of round subjects come
/// out much larger than with box framing. At most 65 536 points are used (an even stride).
///
/// # Units
/// Points in metres.
pub fn frame_points(
    name: &str,
    points: &[Vec3],
    toward_camera: Vec3,
    opts: &ViewOptions,
) -> Result<View, RenderError> {
    let stride = points.len().div_ceil(1 << 16).max(1);
    let sample: Vec<Vec3> = points.iter().step_by(stride).copied().collect();
    frame_points_impl(name, &sample, toward_camera, opts)
}

/// The six standard views (names and directions of [`standard_views`]) framed tightly around
/// `points` with [`frame_points`].
pub fn standard_views_for_points(
    points: &[Vec3],
    opts: &ViewOptions,
) -> Result<Vec<View>, RenderError> {
    opts.validate()?;
    STANDARD_VIEW_NAMES
        .iter()
        .zip(standard_directions(opts))
        .map(|(name, d)| frame_points(name, points, d, opts))
        .collect()
}

fn standard_directions(opts: &ViewOptions) -> [Vec3; 6] {
    let az = opts.top_azimuth_deg.to_radians();
    let el = opts.top_elevation_deg.to_radians();
    [
        Vec3::Z,
        Vec3::X,
        Vec3::NEG_Z,
        Vec3::NEG_X,
        direction_from_angles(az, el),
        direction_from_angles(-az, el),
    ]
}

/// The bounding box of `points`; [`RenderError::InvalidBoundingBox`] when it is not finite
/// (no points, or a NaN or infinite coordinate).
pub(crate) fn finite_bounds(points: &[Vec3]) -> Result<(Vec3, Vec3), RenderError> {
    let (lo, hi) = points.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    );
    if !(lo.is_finite() && hi.is_finite()) {
        return Err(RenderError::InvalidBoundingBox {
            min: lo.to_array(),
            max: hi.to_array(),
        });
    }
    Ok((lo, hi))
}

fn frame_points_impl(
    name: &str,
    points: &[Vec3],
    toward_camera: Vec3,
    opts: &ViewOptions,
) -> Result<View, RenderError> {
    opts.validate()?;
    let (lo, hi) = finite_bounds(points)?;
    let back = toward_camera.normalize_or_zero();
    if back == Vec3::ZERO {
        return Err(RenderError::InvalidOption {
            option: "toward_camera",
            reason: format!("must be a non-zero finite direction, got {toward_camera:?}"),
        });
    }
    let forward = -back;
    let rot = rotation_from_forward_up(forward, Vec3::Y)
        .or_else(|| rotation_from_forward_up(forward, Vec3::Z))
        .expect("forward is unit and cannot be parallel to both +Y and +Z");
    let centre = 0.5 * (lo + hi);
    let size = opts.size;
    let f = 0.5 * size as f32 / (0.5 * opts.fov_y_deg.to_radians()).tan();
    // Usable half-extent of the image in normalised coordinates (x/z) after the margin.
    let half = (0.5 - opts.margin) * size as f32 / f;
    let (right, down) = (rot.x_axis, rot.y_axis);
    let extent = (hi - lo).length().max(1e-6);
    let mut distance = 0.0f32;
    for p in points {
        let q = *p - centre;
        let along = q.dot(forward);
        // Camera z of the point is distance + along; need |x|/(distance + along) ≤ half.
        for lateral in [q.dot(right), q.dot(down)] {
            distance = distance.max(lateral.abs() / half - along);
        }
        // Keep every point in front of the camera.
        distance = distance.max(0.01 * extent - along);
    }
    let eye = centre + back * distance;
    let camera = Camera::new(
        size,
        size,
        f,
        f,
        0.5 * size as f32,
        0.5 * size as f32,
        Affine3A::from_mat3_translation(rot, eye),
    )?;
    Ok(View::new(name, camera))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bbox() -> (Vec3, Vec3) {
        (Vec3::new(-0.12, 1.45, -0.14), Vec3::new(0.11, 1.75, 0.12))
    }

    #[test]
    fn six_views_with_expected_names_and_axes() {
        let (lo, hi) = bbox();
        let views = standard_views(lo, hi, &ViewOptions::default()).unwrap();
        let names: Vec<&str> = views.iter().map(|v| v.name.as_str()).collect();
        assert_eq!(names, STANDARD_VIEW_NAMES);
        let c = 0.5 * (lo + hi);
        let expect_back = [
            Vec3::Z,
            Vec3::X,
            Vec3::NEG_Z,
            Vec3::NEG_X,
            Vec3::new(0.5, std::f32::consts::FRAC_1_SQRT_2, 0.5),
            Vec3::new(-0.5, std::f32::consts::FRAC_1_SQRT_2, 0.5),
        ];
        let expect_right = [Vec3::X, Vec3::NEG_Z, Vec3::NEG_X, Vec3::Z];
        for (k, v) in views.iter().enumerate() {
            let cam = &v.camera;
            assert_eq!((cam.width, cam.height), (1024, 1024));
            let to_cam = (cam.position() - c).normalize();
            assert!(
                (to_cam - expect_back[k]).length() < 1e-3,
                "{}: {to_cam:?}",
                v.name
            );
            let (px, _) = cam.project(c).unwrap();
            assert!((px - glam::Vec2::splat(512.0)).length() < 0.05, "{px:?}");
            // World up projects upward.
            let (up, _) = cam.project(c + Vec3::Y * 0.01).unwrap();
            assert!(up.y < px.y - 1.0);
            if k < 4 {
                let (r, _) = cam.project(c + expect_right[k] * 0.01).unwrap();
                assert!(r.x > px.x + 1.0, "{}", v.name);
            }
        }
        // The subject's left (+X) appears on the right of the front image.
        let (l, _) = views[0].camera.project(c + Vec3::X * 0.05).unwrap();
        assert!(l.x > 512.0);
        // top_left sits on the subject's left side (+X).
        assert!(views[4].camera.position().x > c.x && views[5].camera.position().x < c.x);
    }

    #[test]
    fn framing_keeps_corners_inside_with_margin_and_is_tight() {
        let (lo, hi) = bbox();
        let opts = ViewOptions::default().with_size(512);
        for v in standard_views(lo, hi, &opts).unwrap() {
            let mut min_border = f32::MAX;
            for k in 0..8 {
                let p = Vec3::new(
                    if k & 1 == 0 { lo.x } else { hi.x },
                    if k & 2 == 0 { lo.y } else { hi.y },
                    if k & 4 == 0 { lo.z } else { hi.z },
                );
                let (px, z) = v.camera.project(p).unwrap();
                assert!(z > 0.0);
                let border = px.x.min(px.y).min(512.0 - px.x).min(512.0 - px.y);
                min_border = min_border.min(border);
            }
            let m = 0.06 * 512.0;
            assert!(
                (min_border - m).abs() < 0.5,
                "{}: closest corner {min_border} px from the border, margin {m}",
                v.name
            );
        }
    }

    #[test]
    fn bad_inputs_are_errors() {
        let (lo, hi) = bbox();
        assert!(standard_views(hi, lo, &ViewOptions::default()).is_err());
        assert!(standard_views(lo, Vec3::splat(f32::NAN), &ViewOptions::default()).is_err());
        assert!(standard_views(lo, hi, &ViewOptions::default().with_size(0)).is_err());
        assert!(standard_views(lo, hi, &ViewOptions::default().with_margin(0.6)).is_err());
        assert!(frame_view("x", lo, hi, Vec3::ZERO, &ViewOptions::default()).is_err());
        // Looking straight down works (up falls back to +Z).
        let top = frame_view("top", lo, hi, Vec3::Y, &ViewOptions::default()).unwrap();
        assert!((top.camera.forward() - Vec3::NEG_Y).length() < 1e-6);
        // A degenerate (flat) box still frames.
        assert!(frame_view("flat", lo, lo, Vec3::Z, &ViewOptions::default()).is_ok());
        assert!(frame_points("none", &[], Vec3::Z, &ViewOptions::default()).is_err());
    }

    #[test]
    fn point_framing_is_tight_and_inside() {
        // Points on a sphere: the diagonal views frame them larger than the box corners would.
        let pts: Vec<Vec3> = (0..2000)
            .map(|i| {
                let a = i as f32 * 2.399_963;
                let z = 1.0 - 2.0 * (i as f32 + 0.5) / 2000.0;
                let r = (1.0 - z * z).sqrt();
                Vec3::new(r * a.cos(), z, r * a.sin()) * 0.1 + Vec3::Y
            })
            .collect();
        let opts = ViewOptions::default().with_size(400);
        let tight = standard_views_for_points(&pts, &opts).unwrap();
        let boxed =
            standard_views(Vec3::new(-0.1, 0.9, -0.1), Vec3::new(0.1, 1.1, 0.1), &opts).unwrap();
        for (t, b) in tight.iter().zip(&boxed) {
            assert_eq!(t.name, b.name);
            let mut border = f32::MAX;
            for p in &pts {
                let (px, _) = t.camera.project(*p).unwrap();
                border = border.min(px.x.min(px.y).min(400.0 - px.x).min(400.0 - px.y));
            }
            assert!((border - 24.0).abs() < 0.5, "{}: {border}", t.name);
            let dt = (t.camera.position() - Vec3::Y).length();
            let db = (b.camera.position() - Vec3::Y).length();
            assert!(dt < db, "{}: tight framing is closer", t.name);
        }
    }
}

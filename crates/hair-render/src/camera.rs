//! Pinhole cameras in the OpenCV convention, and the `cameras.json` file (docs/design.md §2).
//!
//! # Conventions
//! - Camera frame: x right, y **down**, z **forward** (the viewing direction), right-handed.
//! - `world_from_camera` maps camera coordinates to world coordinates (metres, +Y up) and must be
//!   rigid (rotation with determinant +1, plus translation).
//! - Continuous pixel coordinates: pixel `(i, j)` (column `i`, row `j`, row 0 at the top) covers
//!   `[i, i+1) × [j, j+1)`; its **centre is `(i + 0.5, j + 0.5)`**. A camera point `(x, y, z)` with
//!   `z > 0` projects to `u = fx·x/z + cx`, `v = fy·y/z + cy`. A principal point in the middle of
//!   a `w × h` image is therefore `(w/2, h/2)`. (OpenCV proper puts pixel centres at integers, so
//!   OpenCV's `cx` is ours minus 0.5; `cameras.json` stores *our* values.)
//! - Depth is the camera-space `z` (metres along the optical axis), not the distance along the ray.
//!
//! All projection arithmetic runs in `f64`; the `f32` entry points convert at the boundary.

use std::path::Path;

use glam::{Affine3A, DAffine3, DVec2, DVec3, Mat3A, Vec2, Vec3, Vec3A};
use serde::{Deserialize, Serialize};

use crate::error::RenderError;

/// Tolerance on `‖RᵀR − I‖∞` and on the bottom row for a `world_from_camera` to count as rigid.
pub const RIGID_TOLERANCE: f32 = 1e-4;

/// A pinhole camera. See the module docs for the conventions.
///
/// # Units
/// `fx, fy, cx, cy` in pixels; the translation of `world_from_camera` in metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Image width in pixels (> 0).
    pub width: u32,
    /// Image height in pixels (> 0).
    pub height: u32,
    /// Focal length along x, pixels (> 0).
    pub fx: f32,
    /// Focal length along y, pixels (> 0).
    pub fy: f32,
    /// Principal point x, continuous pixel coordinates (centre of pixel 0 is 0.5).
    pub cx: f32,
    /// Principal point y, continuous pixel coordinates.
    pub cy: f32,
    /// Rigid transform from camera coordinates (x right, y down, z forward) to world.
    pub world_from_camera: Affine3A,
}

/// A named camera: one of the standard views or a user view.
#[derive(Clone, Debug, PartialEq)]
pub struct View {
    /// Unique name (`front`, `left`, ... or the user's); used in file names `<name>.render.png`.
    pub name: String,
    /// The camera.
    pub camera: Camera,
}

impl View {
    /// A view from a name and a camera.
    pub fn new(name: impl Into<String>, camera: Camera) -> View {
        View {
            name: name.into(),
            camera,
        }
    }

    /// Checks that an image of size `(width, height)` fits this view's camera.
    pub fn check_image_size(&self, width: u32, height: u32) -> Result<(), RenderError> {
        if (width, height) != (self.camera.width, self.camera.height) {
            return Err(RenderError::ImageSize {
                view: self.name.clone(),
                expected: (self.camera.width, self.camera.height),
                got: (width, height),
            });
        }
        Ok(())
    }
}

fn invalid(view: &str, field: &'static str, reason: String) -> RenderError {
    RenderError::InvalidCamera {
        view: view.to_string(),
        field,
        reason,
    }
}

impl Camera {
    /// Builds and validates a camera (see [`Camera::validate`]).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        width: u32,
        height: u32,
        fx: f32,
        fy: f32,
        cx: f32,
        cy: f32,
        world_from_camera: Affine3A,
    ) -> Result<Camera, RenderError> {
        let c = Camera {
            width,
            height,
            fx,
            fy,
            cx,
            cy,
            world_from_camera,
        };
        c.validate("camera")?;
        Ok(c)
    }

    /// A camera at `eye` looking at `target`, with image "up" as close to `up` as possible, a
    /// vertical field of view `fov_y` and square pixels; principal point at the image centre.
    ///
    /// # Units
    /// `eye`, `target` in metres; `fov_y` in radians, in `(0, π)`.
    pub fn look_at(
        eye: Vec3,
        target: Vec3,
        up: Vec3,
        width: u32,
        height: u32,
        fov_y: f32,
    ) -> Result<Camera, RenderError> {
        if !(fov_y > 0.0 && fov_y < std::f32::consts::PI) {
            return Err(invalid(
                "camera",
                "fov_y",
                format!("must be in (0, π) radians, got {fov_y}"),
            ));
        }
        let forward = (target - eye).normalize_or_zero();
        if forward == Vec3::ZERO || !forward.is_finite() {
            return Err(invalid(
                "camera",
                "world_from_camera",
                format!("eye {eye:?} and target {target:?} must differ and be finite"),
            ));
        }
        let rotation = rotation_from_forward_up(forward, up).ok_or_else(|| {
            invalid(
                "camera",
                "world_from_camera",
                format!("up {up:?} is parallel to the viewing direction {forward:?}"),
            )
        })?;
        let f = 0.5 * height as f32 / (0.5 * fov_y).tan();
        Camera::new(
            width,
            height,
            f,
            f,
            0.5 * width as f32,
            0.5 * height as f32,
            Affine3A::from_mat3_translation(rotation, eye),
        )
    }

    /// Checks every field: positive size, positive finite focal lengths, finite principal point,
    /// rigid finite `world_from_camera`. `view` names the camera in the error.
    pub fn validate(&self, view: &str) -> Result<(), RenderError> {
        if self.width == 0 {
            return Err(invalid(
                view,
                "width",
                "must be at least 1 pixel, got 0".into(),
            ));
        }
        if self.height == 0 {
            return Err(invalid(
                view,
                "height",
                "must be at least 1 pixel, got 0".into(),
            ));
        }
        for (field, v) in [("fx", self.fx), ("fy", self.fy)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(
                    view,
                    field,
                    format!("must be a positive finite focal length in pixels, got {v}"),
                ));
            }
        }
        for (field, v) in [("cx", self.cx), ("cy", self.cy)] {
            if !v.is_finite() {
                return Err(invalid(view, field, format!("must be finite, got {v}")));
            }
        }
        check_rigid(view, &self.world_from_camera)
    }

    /// The inverse transform, world → camera (exact rigid inverse).
    pub fn camera_from_world(&self) -> Affine3A {
        let r = self.world_from_camera.matrix3;
        let rt = r.transpose();
        Affine3A {
            matrix3: rt,
            translation: -(rt * self.world_from_camera.translation),
        }
    }

    /// The camera centre in world coordinates.
    ///
    /// # Units
    /// Metres.
    pub fn position(&self) -> Vec3 {
        self.world_from_camera.translation.into()
    }

    /// The viewing direction (camera +z) in world coordinates, unit length.
    pub fn forward(&self) -> Vec3 {
        Vec3::from(self.world_from_camera.matrix3.z_axis).normalize()
    }

    /// The same camera with an image at most `max_side` pixels on its longer side: width,
    /// height and the intrinsics scaled by one factor `s = max_side / max(width, height)` (pixel
    /// edges at integer coordinates, so `cx, cy, fx, fy` scale by `s` exactly; sizes rounded,
    /// at least 1). A camera already that small is returned unchanged.
    pub fn downscaled(&self, max_side: u32) -> Camera {
        let side = self.width.max(self.height);
        if max_side == 0 || side <= max_side {
            return *self;
        }
        let s = max_side as f32 / side as f32;
        let size = |v: u32| ((v as f32 * s).round() as u32).max(1);
        Camera {
            width: size(self.width),
            height: size(self.height),
            fx: self.fx * s,
            fy: self.fy * s,
            cx: self.cx * s,
            cy: self.cy * s,
            world_from_camera: self.world_from_camera,
        }
    }

    /// The continuous coordinates of the centre of pixel `(x, y)`: `(x + 0.5, y + 0.5)`.
    pub fn pixel_center(x: u32, y: u32) -> Vec2 {
        Vec2::new(x as f32 + 0.5, y as f32 + 0.5)
    }

    /// Number of pixels, `width · height`.
    pub fn pixel_count(&self) -> usize {
        self.width as usize * self.height as usize
    }

    pub(crate) fn world_from_camera_f64(&self) -> DAffine3 {
        self.world_from_camera.as_daffine3()
    }

    /// The exact `f64` inverse of `world_from_camera` (not the transpose: the `f32` rotation is
    /// orthonormal only to ~1e-7, which would cost ~1e-4 px in round trips).
    pub(crate) fn camera_from_world_f64(&self) -> DAffine3 {
        self.world_from_camera_f64().inverse()
    }

    /// Projects a world point: `Some((pixel, depth))` when it lies in front of the camera
    /// (`z > 0`), `None` otherwise. The pixel may be outside the image.
    ///
    /// # Units
    /// `p_in_world` in metres; pixel in continuous pixel coordinates; depth = camera z, metres.
    pub fn project(&self, p_in_world: Vec3) -> Option<(Vec2, f32)> {
        self.project_f64(p_in_world.as_dvec3())
            .map(|(px, z)| (px.as_vec2(), z as f32))
    }

    /// [`Camera::project`] in `f64` (the same formula; use it where sub-1e-4-pixel round trips
    /// matter).
    pub fn project_f64(&self, p_in_world: DVec3) -> Option<(DVec2, f64)> {
        let p = self.camera_from_world_f64().transform_point3(p_in_world);
        self.project_camera_f64(p)
    }

    /// Projects a point given in camera coordinates (`None` when `z ≤ 0`).
    pub fn project_camera_f64(&self, p_in_camera: DVec3) -> Option<(DVec2, f64)> {
        let z = p_in_camera.z;
        if z.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) || !p_in_camera.is_finite() {
            return None;
        }
        let u = self.fx as f64 * p_in_camera.x / z + self.cx as f64;
        let v = self.fy as f64 * p_in_camera.y / z + self.cy as f64;
        Some((DVec2::new(u, v), z))
    }

    /// The world point at continuous pixel `px` and camera depth `depth` (inverse of
    /// [`Camera::project`]).
    ///
    /// # Units
    /// `depth` in metres (camera z); result in metres.
    pub fn unproject(&self, px: Vec2, depth: f32) -> Vec3 {
        self.unproject_f64(px.as_dvec2(), depth as f64).as_vec3()
    }

    /// [`Camera::unproject`] in `f64`.
    pub fn unproject_f64(&self, px: DVec2, depth: f64) -> DVec3 {
        let p = self.unproject_camera_f64(px, depth);
        self.world_from_camera_f64().transform_point3(p)
    }

    /// The camera-space point at pixel `px` and depth `depth`.
    pub fn unproject_camera_f64(&self, px: DVec2, depth: f64) -> DVec3 {
        DVec3::new(
            (px.x - self.cx as f64) / self.fx as f64 * depth,
            (px.y - self.cy as f64) / self.fy as f64 * depth,
            depth,
        )
    }

    /// The ray through continuous pixel `px`: `(origin, unit direction)` in world coordinates.
    /// A point at depth `z` on it is `origin + dir · z / (dir · forward)`.
    pub fn ray(&self, px: Vec2) -> (Vec3, Vec3) {
        let d = self.unproject_camera_f64(px.as_dvec2(), 1.0);
        let dir = self
            .world_from_camera_f64()
            .transform_vector3(d)
            .normalize();
        (self.position(), dir.as_vec3())
    }
}

/// The camera rotation (columns: right, down, forward) for a unit `forward` and an `up` hint.
/// `None` when `up` is (nearly) parallel to `forward`.
pub(crate) fn rotation_from_forward_up(forward: Vec3, up: Vec3) -> Option<glam::Mat3> {
    let down_hint = -up;
    let right = down_hint.cross(forward);
    if right.length_squared() < 1e-12 || !right.is_finite() {
        return None;
    }
    let right = right.normalize();
    let down = forward.cross(right).normalize();
    Some(glam::Mat3::from_cols(right, down, forward))
}

fn check_rigid(view: &str, m: &Affine3A) -> Result<(), RenderError> {
    let r: Mat3A = m.matrix3;
    let t: Vec3A = m.translation;
    let cols = [r.x_axis, r.y_axis, r.z_axis];
    if !(cols.iter().all(|c| c.is_finite()) && t.is_finite()) {
        return Err(invalid(
            view,
            "world_from_camera",
            "has a non-finite entry".into(),
        ));
    }
    let rtr = r.transpose() * r;
    let id = Mat3A::IDENTITY;
    let mut worst = 0.0f32;
    for (a, b) in [
        (rtr.x_axis, id.x_axis),
        (rtr.y_axis, id.y_axis),
        (rtr.z_axis, id.z_axis),
    ] {
        worst = worst.max((a - b).abs().max_element());
    }
    if worst > RIGID_TOLERANCE {
        return Err(invalid(
            view,
            "world_from_camera",
            format!(
                "is not rigid: its 3×3 block is not orthonormal (max |RᵀR − I| = {worst:.3e} > {RIGID_TOLERANCE:.0e}); scale and shear are not allowed"
            ),
        ));
    }
    if r.determinant() < 0.0 {
        return Err(invalid(
            view,
            "world_from_camera",
            "is a reflection (determinant −1); the camera frame must be right-handed (x right, y down, z forward)".into(),
        ));
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// cameras.json

/// The only supported value of the `convention` field.
pub const CONVENTION_OPENCV: &str = "opencv";

#[derive(Serialize, Deserialize)]
struct CamerasFile {
    convention: String,
    views: Vec<ViewRecord>,
}

#[derive(Serialize, Deserialize)]
struct ViewRecord {
    name: String,
    width: u32,
    height: u32,
    fx: f32,
    fy: f32,
    cx: f32,
    cy: f32,
    world_from_camera: Vec<f32>,
}

/// Row-major 4×4 entries of an affine transform (`m[4·r + c]`, bottom row `0 0 0 1`).
pub fn affine_to_row_major(m: &Affine3A) -> [f32; 16] {
    let c = [
        m.matrix3.x_axis,
        m.matrix3.y_axis,
        m.matrix3.z_axis,
        m.translation,
    ];
    let mut out = [0.0; 16];
    for r in 0..3 {
        for (k, col) in c.iter().enumerate() {
            out[4 * r + k] = col[r];
        }
    }
    out[15] = 1.0;
    out
}

fn affine_from_row_major(view: &str, m: &[f32]) -> Result<Affine3A, RenderError> {
    if m.len() != 16 {
        return Err(invalid(
            view,
            "world_from_camera",
            format!(
                "must have 16 numbers (a row-major 4×4 matrix), got {}",
                m.len()
            ),
        ));
    }
    let bottom = [m[12], m[13], m[14], m[15]];
    let expected = [0.0, 0.0, 0.0, 1.0];
    if bottom
        .iter()
        .zip(expected)
        .any(|(a, b)| (a - b).abs().is_nan() || (a - b).abs() > RIGID_TOLERANCE)
    {
        return Err(invalid(
            view,
            "world_from_camera",
            format!("bottom row must be [0, 0, 0, 1] (row-major 4×4), got {bottom:?}"),
        ));
    }
    let col = |k: usize| Vec3A::new(m[k], m[4 + k], m[8 + k]);
    Ok(Affine3A {
        matrix3: Mat3A::from_cols(col(0), col(1), col(2)),
        translation: col(3),
    })
}

/// Parses and validates `cameras.json` text. Errors name the view and the field: unknown
/// convention, missing/mistyped fields (serde), zero sizes, non-positive focal lengths,
/// non-rigid matrices, duplicate names, an empty view list.
pub fn parse_cameras_json(text: &str) -> Result<Vec<View>, RenderError> {
    let file: CamerasFile = serde_json::from_str(text)?;
    if file.convention != CONVENTION_OPENCV {
        return Err(RenderError::UnknownConvention {
            found: file.convention,
        });
    }
    if file.views.is_empty() {
        return Err(invalid(
            "-",
            "views",
            "is empty; list at least one view".into(),
        ));
    }
    let mut views: Vec<View> = Vec::with_capacity(file.views.len());
    for (i, rec) in file.views.into_iter().enumerate() {
        let label = if rec.name.trim().is_empty() {
            format!("#{i}")
        } else {
            rec.name.clone()
        };
        if rec.name.trim().is_empty() {
            return Err(invalid(&label, "name", "must be a non-empty string".into()));
        }
        if rec
            .name
            .chars()
            .any(|c| matches!(c, '/' | '\\' | '\0') || c.is_control())
        {
            return Err(invalid(
                &label,
                "name",
                "must not contain path separators or control characters (it becomes a file name)"
                    .into(),
            ));
        }
        if let Some(first) = views.iter().position(|v| v.name == rec.name) {
            return Err(RenderError::DuplicateViewName {
                name: rec.name,
                first,
                second: i,
            });
        }
        let camera = Camera {
            width: rec.width,
            height: rec.height,
            fx: rec.fx,
            fy: rec.fy,
            cx: rec.cx,
            cy: rec.cy,
            world_from_camera: affine_from_row_major(&label, &rec.world_from_camera)?,
        };
        camera.validate(&label)?;
        views.push(View {
            name: rec.name,
            camera,
        });
    }
    Ok(views)
}

/// Serialises views as `cameras.json` text (pretty-printed; `f32` values are written with the
/// shortest representation that reads back bit-identically).
pub fn to_cameras_json(views: &[View]) -> String {
    let file = CamerasFile {
        convention: CONVENTION_OPENCV.to_string(),
        views: views
            .iter()
            .map(|v| ViewRecord {
                name: v.name.clone(),
                width: v.camera.width,
                height: v.camera.height,
                fx: v.camera.fx,
                fy: v.camera.fy,
                cx: v.camera.cx,
                cy: v.camera.cy,
                world_from_camera: affine_to_row_major(&v.camera.world_from_camera).to_vec(),
            })
            .collect(),
    };
    serde_json::to_string_pretty(&file).expect("plain structs of numbers and strings serialise")
}

/// Reads and validates a `cameras.json` file (see [`parse_cameras_json`]).
pub fn read_cameras_json(path: &Path) -> Result<Vec<View>, RenderError> {
    let text = std::fs::read_to_string(path).map_err(|source| RenderError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_cameras_json(&text)
}

/// Writes `cameras.json` atomically (temporary file + rename). Every camera is validated first.
pub fn write_cameras_json(path: &Path, views: &[View]) -> Result<(), RenderError> {
    for (i, v) in views.iter().enumerate() {
        v.camera.validate(&v.name)?;
        if let Some(first) = views[..i].iter().position(|w| w.name == v.name) {
            return Err(RenderError::DuplicateViewName {
                name: v.name.clone(),
                first,
                second: i,
            });
        }
    }
    crate::io::write_atomic(path, to_cameras_json(views).as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn cam() -> Camera {
        Camera::look_at(Vec3::new(0.3, 0.2, 1.0), Vec3::ZERO, Vec3::Y, 640, 480, 0.6).unwrap()
    }

    #[test]
    fn look_at_frames_target_at_principal_point() {
        let c = cam();
        let (px, z) = c.project(Vec3::ZERO).unwrap();
        assert!((px - Vec2::new(320.0, 240.0)).length() < 1e-3, "{px:?}");
        assert!((z - Vec3::new(0.3, 0.2, 1.0).length()).abs() < 1e-5);
        // world up projects upward (smaller v) in the image.
        let (up, _) = c.project(Vec3::new(0.0, 0.05, 0.0)).unwrap();
        assert!(up.y < px.y);
    }

    #[test]
    fn a_downscaled_camera_projects_to_the_scaled_pixel() {
        let c = cam();
        let half = c.downscaled(320);
        assert_eq!((half.width, half.height), (320, 240));
        for p in [
            Vec3::ZERO,
            Vec3::new(0.1, -0.05, 0.02),
            Vec3::new(-0.2, 0.1, 0.0),
        ] {
            let (a, za) = c.project(p).unwrap();
            let (b, zb) = half.project(p).unwrap();
            assert!((a * 0.5 - b).length() < 1e-3, "{a} {b}");
            assert_eq!(za, zb);
        }
        assert_eq!(c.downscaled(640), c);
        assert_eq!(c.downscaled(4096), c);
    }

    #[test]
    fn front_camera_axes_follow_opencv() {
        // Camera at +Z looking toward -Z: image right = +X, image down = -Y.
        let c =
            Camera::look_at(Vec3::new(0.0, 0.0, 2.0), Vec3::ZERO, Vec3::Y, 100, 100, 0.5).unwrap();
        let (o, _) = c.project(Vec3::ZERO).unwrap();
        let (r, _) = c.project(Vec3::new(0.1, 0.0, 0.0)).unwrap();
        let (d, _) = c.project(Vec3::new(0.0, -0.1, 0.0)).unwrap();
        assert!(r.x > o.x + 1.0 && (r.y - o.y).abs() < 1e-4);
        assert!(d.y > o.y + 1.0 && (d.x - o.x).abs() < 1e-4);
        assert!(
            c.project(Vec3::new(0.0, 0.0, 3.0)).is_none(),
            "behind the camera"
        );
    }

    #[test]
    fn ray_passes_through_unprojected_points() {
        let c = cam();
        let px = Vec2::new(100.25, 400.75);
        let (o, d) = c.ray(px);
        assert!((d.length() - 1.0).abs() < 1e-6);
        let p = c.unproject(px, 1.7);
        let along = (p - o).dot(d);
        assert!(((o + d * along) - p).length() < 1e-5);
        assert!((along * d.dot(c.forward()) - 1.7).abs() < 1e-5);
    }

    fn arb_camera() -> impl Strategy<Value = Camera> {
        (
            (-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0),
            (0.3f32..3.0),
            (100.0f32..4000.0),
            (0.5f32..2.0),
            (-50.0f32..50.0, -50.0f32..50.0),
            (16u32..2048, 16u32..2048),
        )
            .prop_map(|((ax, ay, az), dist, f, aspect, (dx, dy), (w, h))| {
                let dir = Vec3::new(ax, ay, az + 1e-3).normalize_or(Vec3::Z);
                let eye = dir * dist;
                let rot = rotation_from_forward_up(-dir, Vec3::Y)
                    .or_else(|| rotation_from_forward_up(-dir, Vec3::X))
                    .unwrap();
                Camera::new(
                    w,
                    h,
                    f,
                    f * aspect,
                    0.5 * w as f32 + dx,
                    0.5 * h as f32 + dy,
                    Affine3A::from_mat3_translation(rot, eye),
                )
                .unwrap()
            })
    }

    proptest! {
        #[test]
        fn project_unproject_round_trip_f64(c in arb_camera(), u in 0.0f64..1.0, v in 0.0f64..1.0, depth in 0.05f64..20.0) {
            let px = DVec2::new(u * c.width as f64, v * c.height as f64);
            let p = c.unproject_f64(px, depth);
            let (back, z) = c.project_f64(p).unwrap();
            prop_assert!((back - px).length() < 1e-4, "{px:?} -> {back:?}");
            prop_assert!((z - depth).abs() < 1e-12 * depth.max(1.0));
        }

        /// The f32 API: the world point is rounded to f32, which limits the round trip to
        /// about fx·ulp(|p|)/z pixels; for subjects within 0.3 m of the origin seen from ≥ 0.3 m
        /// (every standard view) that is below 1e-4 px.
        #[test]
        fn project_unproject_round_trip_f32(c in arb_camera(), u in 0.0f32..1.0, v in 0.0f32..1.0, t in 0.0f32..1.0) {
            let px = Vec2::new(u * c.width as f32, v * c.height as f32);
            // A depth that puts the point within 0.3 m of the origin along this pixel's ray.
            let (o, d) = c.ray(px);
            let closest = -o.dot(d);
            let along = (closest + (t - 0.5) * 0.2).max(0.05);
            let depth = along * d.dot(c.forward());
            let p = c.unproject(px, depth);
            prop_assume!(p.length() < 0.3);
            let (back, z) = c.project(p).unwrap();
            // 1e-4 px, plus the f32 rounding of the pixel itself and of the world point.
            let ulp_px = px.abs().max_element().max(1.0) * f32::EPSILON;
            let tol = 1e-4 + 2.0 * ulp_px + c.fx.max(c.fy) * 2.0 * f32::EPSILON * 0.3 / depth;
            prop_assert!((back - px).length() < tol, "{px:?} -> {back:?} (tol {tol})");
            prop_assert!((z - depth).abs() < 1e-5);
        }

        #[test]
        fn cameras_json_round_trips_bit_exactly(cs in proptest::collection::vec(arb_camera(), 1..5)) {
            let views: Vec<View> = cs.into_iter().enumerate().map(|(i, c)| View::new(format!("v{i}"), c)).collect();
            let text = to_cameras_json(&views);
            let back = parse_cameras_json(&text).unwrap();
            prop_assert_eq!(back, views);
        }
    }

    #[test]
    fn file_round_trip_and_format() {
        let views = vec![View::new("front", cam())];
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("cameras.json");
        write_cameras_json(&path, &views).unwrap();
        assert_eq!(read_cameras_json(&path).unwrap(), views);
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        assert_eq!(v["convention"], "opencv");
        assert_eq!(v["views"][0]["name"], "front");
        assert_eq!(v["views"][0]["width"], 640);
        let m = v["views"][0]["world_from_camera"].as_array().unwrap();
        assert_eq!(m.len(), 16);
        // Row-major: element 3 is the x translation, the last row is 0 0 0 1.
        assert!((m[3].as_f64().unwrap() - 0.3).abs() < 1e-6);
        assert_eq!(m[15].as_f64().unwrap(), 1.0);
        assert_eq!(m[12].as_f64().unwrap(), 0.0);
    }

    fn good_json() -> serde_json::Value {
        serde_json::json!({"convention": "opencv", "views": [
            {"name": "front", "width": 64, "height": 48, "fx": 100.0, "fy": 100.0, "cx": 32.0, "cy": 24.0,
             "world_from_camera": [1,0,0,0, 0,-1,0,0, 0,0,-1,2, 0,0,0,1]},
            {"name": "side", "width": 64, "height": 48, "fx": 100.0, "fy": 100.0, "cx": 32.0, "cy": 24.0,
             "world_from_camera": [0,0,-1,2, 0,-1,0,0, -1,0,0,0, 0,0,0,1]}
        ]})
    }

    fn err_of(v: serde_json::Value) -> String {
        parse_cameras_json(&v.to_string()).unwrap_err().to_string()
    }

    #[test]
    fn good_file_parses_and_matches_geometry() {
        let views = parse_cameras_json(&good_json().to_string()).unwrap();
        assert_eq!(views.len(), 2);
        let front = &views[0].camera;
        assert_eq!(front.position(), Vec3::new(0.0, 0.0, 2.0));
        assert!((front.forward() - Vec3::NEG_Z).length() < 1e-6);
        let (px, z) = front.project(Vec3::ZERO).unwrap();
        assert_eq!((px, z), (Vec2::new(32.0, 24.0), 2.0));
    }

    #[test]
    fn malformed_files_name_the_field() {
        type Edit = fn(&mut serde_json::Value);
        // Each edit of the good file and the words its error must contain.
        let cases: [(Edit, &[&str]); 14] = [
            (
                |v| v["views"][1]["fx"] = serde_json::json!(-5.0),
                &["\"side\"", "`fx`"],
            ),
            (
                |v| v["views"][0]["fy"] = serde_json::json!(0.0),
                &["\"front\"", "`fy`"],
            ),
            (
                |v| v["views"][0]["width"] = serde_json::json!(0),
                &["`width`"],
            ),
            (
                |v| v["views"][0]["height"] = serde_json::json!(0),
                &["`height`"],
            ),
            // a scale
            (
                |v| v["views"][0]["world_from_camera"][0] = serde_json::json!(2.0),
                &["`world_from_camera`", "not rigid"],
            ),
            // a reflection
            (
                |v| v["views"][0]["world_from_camera"][5] = serde_json::json!(1.0),
                &["`world_from_camera`", "reflection"],
            ),
            (
                |v| v["views"][0]["world_from_camera"][14] = serde_json::json!(0.5),
                &["bottom row"],
            ),
            (
                |v| v["views"][0]["world_from_camera"] = serde_json::json!([1, 0, 0]),
                &["16 numbers"],
            ),
            (
                |v| v["convention"] = serde_json::json!("opengl"),
                &["`convention`", "opengl"],
            ),
            (
                |v| v["views"][1]["name"] = serde_json::json!("front"),
                &["`name`", "front"],
            ),
            (
                |v| {
                    v["views"][0].as_object_mut().unwrap().remove("cx");
                },
                &["`cx`"],
            ),
            (
                |v| v["views"][0]["fx"] = serde_json::json!("wide"),
                &["line", "string"],
            ),
            (
                |v| v["views"][0]["name"] = serde_json::json!("../etc"),
                &["`name`"],
            ),
            (|v| v["views"] = serde_json::json!([]), &["`views`"]),
        ];
        for (k, (edit, words)) in cases.into_iter().enumerate() {
            let mut v = good_json();
            edit(&mut v);
            let e = err_of(v);
            assert!(words.iter().all(|w| e.contains(w)), "case {k}: {e}");
        }

        assert!(parse_cameras_json("{not json").is_err());
        assert!(parse_cameras_json("").is_err());
    }

    #[test]
    fn image_size_check() {
        let v = View::new("front", cam());
        assert!(v.check_image_size(640, 480).is_ok());
        let e = v.check_image_size(512, 512).unwrap_err().to_string();
        assert!(e.contains("front") && e.contains("512"), "{e}");
    }
}

//! Groom previews people can read: the head shaded in a neutral skin grey under strands lit
//! with the hair model ([`StrandShading::Hair`]), composited with correct occlusion, and the
//! cameras of a turntable orbiting the head.
//!
//! # Method
//! 1. The head mesh (when given) is rasterized ([`rasterize`]) and shaded half-Lambert with
//!    interpolated vertex normals `N`, the hair model's key light `L` and a fill at the camera
//!    `V`: `skin · (ambient + key · ((N·L + 1)/2)² + fill · max(0, N·V))`, linear RGB.
//! 2. The strands are rasterized with the head's depth as the occluder, so strands behind the
//!    head are hidden and strands in front of it are drawn over it, shaded with the hair model
//!    in the strands' own colours (or [`StrandOptions::color`]).
//! 3. Per pixel, `alpha · hair + (1 − alpha) · under` in linear light (`under` the head or the
//!    background; `alpha` the strand coverage, so thin strands antialias over the head), then
//!    sRGB-encoded.
//!
//! Every step is deterministic; the image does not depend on the number of threads.

use glam::Vec3;
use hair_mesh::TriMesh;
use image::RgbImage;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::camera::{Camera, View};
use crate::error::RenderError;
use crate::raster::{NO_FACE, RasterOptions, rasterize};
use crate::shade::{NormalSource, linear_to_srgb8, shading_normals};
use crate::strands::{StrandOptions, StrandShading, StrandWidth, Strands, rasterize_strands};
use crate::views::{ViewOptions, direction_from_angles, frame_points};

/// Default skin albedo of the preview's head: a neutral, slightly warm grey (linear RGB).
pub const DEFAULT_SKIN: [f32; 3] = [0.50, 0.46, 0.42];
/// Default background of the preview (linear RGB; sRGB ≈ 222).
pub const DEFAULT_PREVIEW_BACKGROUND: [f32; 3] = [0.73, 0.73, 0.74];
/// Default elevation of the turntable's cameras above the head's centre.
///
/// # Units
/// Degrees.
pub const DEFAULT_TURNTABLE_ELEVATION_DEG: f32 = 15.0;

/// Options of [`render_preview`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
#[serde(default)]
pub struct PreviewOptions {
    /// The strands' rasterization and hair lighting (shading [`StrandShading::Hair`] by
    /// default; its key light also lights the head).
    pub strands: StrandOptions,
    /// Skin albedo of the head, linear RGB (see [`DEFAULT_SKIN`]).
    pub skin: [f32; 3],
    /// Ambient weight of the head.
    pub head_ambient: f32,
    /// Half-Lambert key weight of the head.
    pub head_key: f32,
    /// Fill (headlight) weight of the head.
    pub head_fill: f32,
    /// Background, linear RGB (see [`DEFAULT_PREVIEW_BACKGROUND`]).
    pub background: [f32; 3],
}

impl Default for PreviewOptions {
    fn default() -> Self {
        PreviewOptions {
            strands: StrandOptions::default()
                .with_shading(StrandShading::Hair)
                .with_width(StrandWidth::Pixels(1.0)),
            skin: DEFAULT_SKIN,
            head_ambient: 0.18,
            head_key: 0.62,
            head_fill: 0.3,
            background: DEFAULT_PREVIEW_BACKGROUND,
        }
    }
}

impl PreviewOptions {
    /// Sets [`PreviewOptions::strands`].
    pub fn with_strands(mut self, strands: StrandOptions) -> Self {
        self.strands = strands;
        self
    }
    /// Sets [`PreviewOptions::background`].
    pub fn with_background(mut self, background: [f32; 3]) -> Self {
        self.background = background;
        self
    }
}

/// What [`render_preview`] drew, row-major `[width · height]` layers beside the image.
#[derive(Clone, Debug, PartialEq)]
pub struct GroomPreview {
    /// The composite, 8-bit sRGB.
    pub image: RgbImage,
    /// `true` where the head is the visible surface under the hair.
    pub head: Vec<bool>,
    /// Strand coverage in `[0, 1]` (0 where no visible strand).
    pub hair: Vec<f32>,
}

/// Renders `strands` over `head` (optional) as `camera` sees them. See the module docs.
///
/// Errors: an invalid camera or strand options.
pub fn render_preview(
    strands: &Strands<'_>,
    head: Option<&TriMesh>,
    camera: &Camera,
    opts: &PreviewOptions,
) -> Result<GroomPreview, RenderError> {
    camera.validate("camera")?;
    let (w, h) = (camera.width as usize, camera.height as usize);
    let mut under = vec![Vec3::from(opts.background); w * h];
    let mut head_mask = vec![false; w * h];
    let mut occluder = None;
    if let Some(mesh) = head {
        let g = rasterize(mesh, camera, &RasterOptions::default())?;
        let normals = shading_normals(mesh, &g, NormalSource::Vertex);
        let r_cw = camera.camera_from_world().matrix3;
        let key = opts.strands.lighting.key_light();
        let skin = Vec3::from(opts.skin);
        let (fx, fy, cx, cy) = (camera.fx, camera.fy, camera.cx, camera.cy);
        under
            .par_chunks_mut(w)
            .zip(head_mask.par_chunks_mut(w))
            .enumerate()
            .for_each(|(y, (row, mask))| {
                for x in 0..w {
                    let i = y * w + x;
                    if g.face_id[i] == NO_FACE {
                        continue;
                    }
                    let n: Vec3 = r_cw.mul_vec3(normals[i]);
                    let v = -Vec3::new((x as f32 + 0.5 - cx) / fx, (y as f32 + 0.5 - cy) / fy, 1.0)
                        .normalize();
                    let half = 0.5 * (n.dot(key) + 1.0);
                    let light = opts.head_ambient
                        + opts.head_key * half * half
                        + opts.head_fill * n.dot(v).max(0.0);
                    row[x] = skin * light;
                    mask[x] = true;
                }
            });
        occluder = Some(g.depth);
    }
    let hair = rasterize_strands(strands, camera, occluder.as_deref(), &opts.strands)?;
    let mut buf = vec![0u8; w * h * 3];
    buf.par_chunks_mut(w * 3).enumerate().for_each(|(y, row)| {
        for x in 0..w {
            let i = y * w + x;
            let a = hair.alpha[i];
            let c = Vec3::from(hair.color[i]) * a + under[i] * (1.0 - a);
            row[3 * x..3 * x + 3].copy_from_slice(&c.to_array().map(linear_to_srgb8));
        }
    });
    let image = RgbImage::from_raw(w as u32, h as u32, buf).expect("buffer has w·h·3 bytes");
    Ok(GroomPreview {
        image,
        head: head_mask,
        hair: hair.alpha,
    })
}

/// Cameras of a turntable: `frames` views orbiting `points` (the head and the hair) about the
/// vertical axis through their bounding-box centre, frame `k` at azimuth `360°·k/frames` from
/// the front (toward the subject's left, +X), all at `elevation_deg` and one distance, framed
/// so that the points stay inside the image's margin from every azimuth (they are framed as
/// the cylinder around that axis that holds them). Named `turntable_000`, ….
///
/// Errors: no or non-finite points, `frames == 0`, invalid view options.
pub fn turntable_views(
    points: &[Vec3],
    frames: usize,
    elevation_deg: f32,
    opts: &ViewOptions,
) -> Result<Vec<View>, RenderError> {
    if frames == 0 {
        return Err(RenderError::InvalidOption {
            option: "frames",
            reason: "a turntable needs at least one frame".into(),
        });
    }
    if !(elevation_deg.is_finite() && elevation_deg.abs() < 89.0) {
        return Err(RenderError::InvalidOption {
            option: "elevation_deg",
            reason: format!("must be in (−89, 89) degrees, got {elevation_deg}"),
        });
    }
    let (lo, hi) = crate::views::finite_bounds(points)?;
    let centre = 0.5 * (lo + hi);
    let radius = points
        .iter()
        .map(|p| Vec3::new(p.x - centre.x, 0.0, p.z - centre.z).length())
        .fold(0.0f32, f32::max)
        .max(1e-6);
    // The cylinder as two rings whose point count is a multiple of `frames`: every frame's
    // rotation maps the rings onto themselves, so every frame gets the same distance.
    let ring = frames * 64usize.div_ceil(frames);
    let mut cylinder = Vec::with_capacity(2 * ring);
    for y in [lo.y, hi.y] {
        for j in 0..ring {
            let a = std::f32::consts::TAU * j as f32 / ring as f32;
            cylinder.push(Vec3::new(
                centre.x + radius * a.sin(),
                y,
                centre.z + radius * a.cos(),
            ));
        }
    }
    let el = elevation_deg.to_radians();
    (0..frames)
        .map(|k| {
            let az = std::f32::consts::TAU * k as f32 / frames as f32;
            frame_points(
                &format!("turntable_{k:03}"),
                &cylinder,
                direction_from_angles(az, el),
                opts,
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::procedural::{HEAD_RADII, unit_hash};
    use hair_mesh::Validation;

    /// A UV sphere of radius `r` at `c`.
    fn sphere(c: Vec3, r: f32) -> TriMesh {
        let (nu, nv) = (48u32, 24u32);
        let mut p = Vec::new();
        for j in 0..=nv {
            let th = std::f32::consts::PI * j as f32 / nv as f32;
            for i in 0..nu {
                let ph = std::f32::consts::TAU * i as f32 / nu as f32;
                p.push(c + r * Vec3::new(th.sin() * ph.sin(), th.cos(), th.sin() * ph.cos()));
            }
        }
        let mut t = Vec::new();
        for j in 0..nv {
            for i in 0..nu {
                let a = j * nu + i;
                let b = j * nu + (i + 1) % nu;
                t.push([a, a + nu, b]);
                t.push([b, a + nu, b + nu]);
            }
        }
        TriMesh::new(p, t, Validation::Clean).unwrap().0
    }

    fn front_camera(size: u32) -> Camera {
        let views = crate::views::standard_views(
            Vec3::splat(-0.15),
            Vec3::splat(0.15),
            &ViewOptions::default().with_size(size),
        )
        .unwrap();
        views[0].camera
    }

    #[test]
    fn head_is_shaded_and_occludes_strands_behind_it() {
        let head = sphere(Vec3::ZERO, HEAD_RADII.x);
        let cam = front_camera(96);
        // One strand in front of the head (z = +0.12) and one behind it (z = −0.12), both
        // vertical through the image centre's column, offset in x.
        let points = [
            Vec3::new(-0.02, 0.06, 0.12),
            Vec3::new(-0.02, -0.06, 0.12),
            Vec3::new(0.02, 0.06, -0.12),
            Vec3::new(0.02, -0.06, -0.12),
        ];
        let offsets = [0, 2, 4];
        let colors = [Vec3::new(0.5, 0.1, 0.02); 4];
        let s = Strands::new(&points, &offsets)
            .unwrap()
            .with_colors(&colors)
            .unwrap();
        let opts = PreviewOptions::default();
        let p = render_preview(&s, Some(&head), &cam, &opts).unwrap();
        let bg = opts.background.map(linear_to_srgb8);
        let w = cam.width as usize;
        let at = |x: usize, y: usize| p.image.get_pixel(x as u32, y as u32).0;
        // The head covers the centre; it is skin grey, not background.
        let head_px = p.head.iter().filter(|&&m| m).count();
        assert!(head_px > 1000, "{head_px}");
        let skin = at(56, 48);
        assert!(p.head[48 * w + 56] && skin != bg, "{skin:?}");
        // The front strand shows (reddish), the back one is hidden by the head.
        let (xf, xb) = (
            cam.project(points[0]).unwrap().0.x as usize,
            cam.project(points[2]).unwrap().0.x as usize,
        );
        let front_hits = (30..66).filter(|&y| p.hair[y * w + xf] > 0.5).count();
        let back_hits = (30..66).filter(|&y| p.hair[y * w + xb] > 0.0).count();
        assert!(front_hits > 15, "{front_hits}");
        assert_eq!(back_hits, 0);
        let c = at(xf, 48);
        assert!(c[0] > c[1] + 40 && c[1] >= c[2], "{c:?}");
        // Without the head the back strand shows.
        let bare = render_preview(&s, None, &cam, &opts).unwrap();
        assert!((30..66).any(|y| bare.hair[y * w + xb] > 0.5));
        assert!(bare.head.iter().all(|&m| !m));
        assert_eq!(bare.image.get_pixel(2, 2).0, bg);
    }

    #[test]
    fn preview_is_identical_at_any_thread_count() {
        let head = sphere(Vec3::ZERO, 0.09);
        let mut points = Vec::new();
        let mut offsets = vec![0];
        for s in 0..400u64 {
            let a = std::f32::consts::TAU * unit_hash(7, s);
            let y = 0.09 * unit_hash(8, s);
            let root = Vec3::new(a.sin() * 0.09, y, a.cos() * 0.09);
            for k in 0..12 {
                points.push(root * (1.0 + 0.01 * k as f32) - Vec3::Y * 0.01 * k as f32);
            }
            offsets.push(points.len());
        }
        let s = Strands::new(&points, &offsets).unwrap();
        let cam = front_camera(128);
        let run = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| render_preview(&s, Some(&head), &cam, &PreviewOptions::default()))
                .unwrap()
        };
        assert!(run(1) == run(3));
    }

    #[test]
    fn turntable_frames_share_one_distance() {
        let head = sphere(Vec3::new(0.01, 1.6, 0.02), 0.1);
        let views = turntable_views(
            head.positions(),
            12,
            15.0,
            &ViewOptions::default().with_size(64),
        )
        .unwrap();
        assert_eq!(views.len(), 12);
        assert_eq!(views[3].name, "turntable_003");
        let centre = Vec3::new(0.01, 1.6, 0.02);
        let d0 = views[0].camera.position().distance(centre);
        for v in &views {
            let d = v.camera.position().distance(centre);
            assert!((d - d0).abs() < 1e-3 * d0, "{} vs {d0}", d);
            assert_eq!((v.camera.width, v.camera.height), (64, 64));
        }
        // Frame 3 of 12 looks from the subject's left (+X), above the centre.
        let p = views[3].camera.position() - centre;
        assert!(p.x > 0.9 * p.length() * 15f32.to_radians().cos() && p.y > 0.0);
        assert!(turntable_views(head.positions(), 0, 15.0, &ViewOptions::default()).is_err());
        assert!(turntable_views(&[], 4, 15.0, &ViewOptions::default()).is_err());
    }
}

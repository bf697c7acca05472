//! `gray.png` is the "perfect LMM" guidance: thin bright ridges with dark gaps, whose 2D
//! structure-tensor orientation agrees with the GT strands' projected tangents.

use hair_field::{ImageF32, StructureTensorOptions, structure_tensor_orientation};
use hair_render::{RasterOptions, StrandOptions, Strands, rasterize, rasterize_strands};
use hair_synth::{Style, SynthOptions, generate};

/// Per view: the mean unoriented angle error (degrees) between the structure tensor of `gray`
/// and the nearest GT strand's projected tangent (raw), the mean and p90 against that GT map
/// smoothed at the tensor's scale, over hair pixels covered by GT strands; and the lit fraction
/// of the hair pixels.
fn gray_errors(style: Style) -> Vec<(String, f32, f32, f32, f32)> {
    let opts = SynthOptions::small().with_strands(1500).with_step(0.008);
    let case = generate(style, &opts).expect("generate");
    let strands = Strands::new(case.groom.points(), case.groom.offsets()).expect("strands");
    let mut out = Vec::new();
    for v in &case.views {
        let cam = &v.view.camera;
        let g = rasterize(&case.full, cam, &RasterOptions::default()).expect("raster");
        let occ: Vec<f32> = g.depth.iter().map(|d| d + 0.012).collect();
        let gt = rasterize_strands(
            &strands,
            cam,
            Some(&occ),
            &StrandOptions::default().with_depth_bias(0.0),
        )
        .expect("strands");
        let gray = ImageF32::from_dynamic(&image::DynamicImage::ImageRgb8(v.gray.clone()));
        let st = structure_tensor_orientation(
            &gray,
            Some(&v.hair_mask),
            &StructureTensorOptions::default(),
        )
        .expect("structure tensor");
        // The GT at the estimator's scale: doubled-angle vectors of the GT map blurred by the
        // structure tensor's own Gaussian (size 19, σ = 19/6).
        let smooth = smooth_doubled(&gt.orientation, cam.width as usize, cam.height as usize);
        let mut errs = Vec::new();
        let mut raw = Vec::new();
        let mut lit = 0usize;
        let mut hair = 0usize;
        for (i, _) in v.hair_mask.iter().enumerate().filter(|(_, m)| **m) {
            hair += 1;
            if gray.data[i] > 0.5 {
                lit += 1;
            }
            let d = gt.orientation[i];
            let s = st.direction[i];
            if d == glam::Vec2::ZERO || (s[0] == 0.0 && s[1] == 0.0) {
                continue;
            }
            let c = (d.x * s[0] + d.y * s[1]).abs().min(1.0);
            raw.push(c.acos().to_degrees());
            let m = smooth[i];
            let c = (m.x * s[0] + m.y * s[1]).abs().min(1.0);
            errs.push(c.acos().to_degrees());
        }
        if errs.len() < 200 {
            continue;
        }
        errs.sort_by(f32::total_cmp);
        let mean = errs.iter().sum::<f32>() / errs.len() as f32;
        let p90 = errs[errs.len() * 9 / 10];
        let raw_mean = raw.iter().sum::<f32>() / raw.len() as f32;
        out.push((
            v.view.name.clone(),
            raw_mean,
            mean,
            p90,
            lit as f32 / hair.max(1) as f32,
        ));
    }
    out
}

/// Unit direction of the Gaussian-blurred doubled-angle field of `d` (zero vectors = no data).
fn smooth_doubled(d: &[glam::Vec2], w: usize, h: usize) -> Vec<glam::Vec2> {
    let sigma = 19.0f32 / 6.0;
    let k: Vec<f32> = (-9i32..=9)
        .map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp())
        .collect();
    let dbl: Vec<glam::Vec2> = d
        .iter()
        .map(|v| glam::Vec2::new(v.x * v.x - v.y * v.y, 2.0 * v.x * v.y))
        .collect();
    let pass = |src: &[glam::Vec2], horizontal: bool| -> Vec<glam::Vec2> {
        let mut out = vec![glam::Vec2::ZERO; w * h];
        for y in 0..h {
            for x in 0..w {
                let mut acc = glam::Vec2::ZERO;
                for (t, kv) in k.iter().enumerate() {
                    let o = t as i64 - 9;
                    let (xx, yy) = if horizontal {
                        (x as i64 + o, y as i64)
                    } else {
                        (x as i64, y as i64 + o)
                    };
                    if xx >= 0 && yy >= 0 && (xx as usize) < w && (yy as usize) < h {
                        acc += src[yy as usize * w + xx as usize] * *kv;
                    }
                }
                out[y * w + x] = acc;
            }
        }
        out
    };
    let b = pass(&pass(&dbl, true), false);
    b.iter()
        .map(|v| {
            let a = 0.5 * v.y.atan2(v.x);
            if v.length_squared() > 0.0 {
                glam::Vec2::new(a.cos(), a.sin())
            } else {
                glam::Vec2::ZERO
            }
        })
        .collect()
}

#[test]
fn gray_orientation_agrees_with_gt_strands() {
    for style in [Style::Bob, Style::Ponytail] {
        let errs = gray_errors(style);
        assert!(errs.len() >= 4, "{style:?}: {errs:?}");
        for (view, raw, mean, p90, lit) in &errs {
            eprintln!(
                "{style:?} {view}: raw {raw:.2}°, vs smoothed GT mean {mean:.2}° p90 {p90:.2}°, lit {lit:.2}"
            );
        }
        let n = errs.len() as f32;
        let raw = errs.iter().map(|e| e.1).sum::<f32>() / n;
        let mean = errs.iter().map(|e| e.2).sum::<f32>() / n;
        eprintln!("{style:?}: over views raw {raw:.2}°, vs smoothed GT {mean:.2}°");
        assert!(mean <= 8.0, "{style:?}: mean 2D angle error {mean:.2}°");
        assert!(raw <= 12.0, "{style:?}: raw mean 2D angle error {raw:.2}°");
        for (view, _, _, _, lit) in &errs {
            // Ridges with dark gaps, not a solid white silhouette.
            assert!((0.05..=0.6).contains(lit), "{style:?} {view}: lit {lit}");
        }
    }
}

/// Camera, G-buffer, hair mask and strands `(points, offsets)` of [`two_layer_scene`].
type TwoLayerScene = (
    hair_render::Camera,
    hair_render::GBuffer,
    Vec<bool>,
    (Vec<glam::Vec3>, Vec<usize>),
);

/// A flat patch of hair at 1 m in front of a camera on the +z axis: the envelope plane
/// (`z = 1`), a front layer of horizontal strands `front` metres below it (every 2 mm) and a
/// back layer of vertical strands `back` metres below it (every 2 mm); the plane tilted by
/// `tilt` radians about the y axis (depth grows with x); `focal` pixels per metre at 1 m.
/// Returns the camera, the G-buffer of
/// the plane, the hair mask and the strands `(points, offsets)`.
fn two_layer_scene(front: f32, back: Option<f32>, tilt: f32, focal: f32) -> TwoLayerScene {
    use glam::{Affine3A, Vec3};
    let cam = hair_render::Camera {
        width: 128,
        height: 128,
        fx: focal,
        fy: focal,
        cx: 64.0,
        cy: 64.0,
        world_from_camera: Affine3A::IDENTITY,
    };
    // Surface point at (u, v) and depth `below` under the tilted plane through (0, 0, 1).
    let (c, s) = (tilt.cos(), tilt.sin());
    let at = |u: f32, v: f32, below: f32| Vec3::new(u * c - below * s, v, 1.0 + u * s + below * c);
    let half = 0.09f32;
    let pos = vec![
        at(-half, -half, 0.0),
        at(half, -half, 0.0),
        at(half, half, 0.0),
        at(-half, half, 0.0),
    ];
    let (mesh, _) = hair_mesh::TriMesh::new(
        pos,
        vec![[0, 1, 2], [0, 2, 3]],
        hair_mesh::Validation::Strict,
    )
    .expect("plane");
    let g = rasterize(&mesh, &cam, &RasterOptions::default()).expect("raster");
    let mask: Vec<bool> = g.depth.iter().map(|d| d.is_finite()).collect();
    let (mut pts, mut offs) = (Vec::new(), vec![0usize]);
    let mut line = |a: (f32, f32), b: (f32, f32), below: f32| {
        for k in 0..=36 {
            let t = k as f32 / 36.0;
            pts.push(at(a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t, below));
        }
        offs.push(pts.len());
    };
    let n = (2.0 * half / 0.002) as i32;
    for i in 0..n {
        let q = -half + 0.001 + 0.002 * i as f32;
        line((-half, q), (half, q), front);
        if let Some(b) = back {
            line((q, -half), (q, half), b);
        }
    }
    (cam, g, mask, (pts, offs))
}

/// Mean unoriented angle (degrees) of the gray image's structure-tensor orientation to the
/// horizontal over the hair pixels, and the lit fraction.
fn horizontal_error(img: &image::RgbImage, mask: &[bool]) -> (f32, f32) {
    let gray = ImageF32::from_dynamic(&image::DynamicImage::ImageRgb8(img.clone()));
    let st = structure_tensor_orientation(
        &gray,
        Some(mask),
        &StructureTensorOptions::default().with_kernel_size(9),
    )
    .expect("structure tensor");
    let (mut s, mut n, mut lit, mut hair) = (0.0f32, 0usize, 0usize, 0usize);
    for (i, m) in mask.iter().enumerate() {
        if !*m {
            continue;
        }
        hair += 1;
        if gray.data[i] > 0.5 {
            lit += 1;
        }
        let [dx, dy] = st.direction[i];
        if dx == 0.0 && dy == 0.0 {
            continue;
        }
        s += dx.abs().min(1.0).acos().to_degrees();
        debug_assert!(dy.is_finite());
        n += 1;
    }
    (s / n.max(1) as f32, lit as f32 / hair.max(1) as f32)
}

/// Two crossing layers under the envelope, 2.5 mm (horizontal strands) and 8 mm (vertical
/// strands) deep: the top-layer gray shows only the front layer's direction, while every
/// strand within `GRAY_DEPTH_TOLERANCE` (the gray before the top-layer test, `top = ∞`) mixes
/// in the back layer through the gaps.
#[test]
fn gray_shows_only_the_top_layer_of_crossing_strands() {
    use hair_synth::render::{GRAY_TOP_TOLERANCE, GRAY_TOP_WINDOW, gray_image, gray_image_top};
    let (cam, g, mask, (pts, offs)) = two_layer_scene(0.0025, Some(0.008), 0.0, 500.0);
    assert!(
        mask.iter().filter(|m| **m).count() > 8000,
        "the plane fills the view"
    );
    let strands = (pts.as_slice(), offs.as_slice());
    let top = gray_image(&strands, &cam, &g, &mask, 5).expect("gray");
    let (e_top, lit_top) = horizontal_error(&top, &mask);
    let all =
        gray_image_top(&strands, &cam, &g, &mask, 5, f32::INFINITY, GRAY_TOP_WINDOW).expect("gray");
    let (e_all, lit_all) = horizontal_error(&all, &mask);
    eprintln!(
        "top layer: {e_top:.2}° lit {lit_top:.3}; all within 12 mm: {e_all:.2}° lit {lit_all:.3}"
    );
    assert!(e_top < 3.0, "top layer only: {e_top:.2}°");
    assert!(
        e_all > 15.0,
        "the back layer shows without the top-layer test: {e_all:.2}°"
    );
    assert!((0.05..=0.45).contains(&lit_top), "lit {lit_top}");
    // Deterministic.
    assert_eq!(top, gray_image(&strands, &cam, &g, &mask, 5).expect("gray"));
    // A second layer within the tolerance is still the top layer.
    let (cam, g, mask, (pts, offs)) =
        two_layer_scene(0.0025, Some(0.0025 + 0.5 * GRAY_TOP_TOLERANCE), 0.0, 500.0);
    let near = gray_image(&(pts.as_slice(), offs.as_slice()), &cam, &g, &mask, 5).expect("gray");
    let (e_near, _) = horizontal_error(&near, &mask);
    assert!(
        e_near > 15.0,
        "layers {:.1} mm apart both show: {e_near:.2}°",
        0.5 * GRAY_TOP_TOLERANCE * 1e3
    );
    // Bad tolerance.
    assert!(gray_image_top(&strands, &cam, &g, &mask, 5, -1.0, 1).is_err());
    assert!(gray_image_top(&strands, &cam, &g, &mask, 5, f32::NAN, 1).is_err());
}

/// One layer on a plane tilted 55° away from the camera, 1 mm pixels: the top-layer test works
/// on the depth below the envelope, so the slope across the window (1.4 mm per pixel) hides
/// nothing (lit as with `top = ∞`). Where the depth along a strand changes by more than
/// `GRAY_TOP_TOLERANCE` per pixel (2 mm pixels at 60°), the rasteriser's round segment caps
/// give a pixel the nearer depth of the neighbouring segment's end and the top layer thins out
/// there: a limit of the test at grazing incidence, stated in `gray_image_top`.
#[test]
fn gray_keeps_a_single_layer_on_an_oblique_surface() {
    use hair_synth::render::{GRAY_TOP_WINDOW, gray_image, gray_image_top};
    let (cam, g, mask, (pts, offs)) = two_layer_scene(0.0025, None, 55f32.to_radians(), 1000.0);
    let strands = (pts.as_slice(), offs.as_slice());
    let top = gray_image(&strands, &cam, &g, &mask, 3).expect("gray");
    let all =
        gray_image_top(&strands, &cam, &g, &mask, 3, f32::INFINITY, GRAY_TOP_WINDOW).expect("gray");
    let (e_top, lit_top) = horizontal_error(&top, &mask);
    let (e_all, lit_all) = horizontal_error(&all, &mask);
    let differ = top
        .pixels()
        .zip(all.pixels())
        .filter(|(a, b)| a[0].abs_diff(b[0]) > 32)
        .count();
    let hair = mask.iter().filter(|m| **m).count();
    eprintln!(
        "oblique: {e_top:.2}° lit {lit_top:.3} (∞: {e_all:.2}°, lit {lit_all:.3}); {differ} of {hair} pixels differ"
    );
    assert!(
        lit_top > 0.95 * lit_all && lit_top > 0.1,
        "lit {lit_top} vs {lit_all}"
    );
    assert!(
        differ * 100 <= hair,
        "{differ} of {hair} pixels differ from top = ∞"
    );
    assert!(e_top <= e_all + 0.5, "{e_top:.2}° vs {e_all:.2}°");
}

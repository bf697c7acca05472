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

//! Diagnostics of the field accuracy on one generated style (`small` or `medium` data): the
//! oracle (GT tangents projected into the views) lifted and aggregated; the 2D error of the
//! gray guidance's structure tensor against the oracle's 2D field per view, and binned by the
//! pixel's distance to a depth edge (an occluding contour inside the hair: a coil over the
//! gathered hair, the silhouette), by incidence `|l·n|` and by GT region; and the vertex error
//! (coarse metric) by region and by the number of views that see the vertex.
//!
//! `--gray-tol MM`: re-draws the gray guidance with only the strands within MM millimetres
//! below the visible surface (hair-synth's `GRAY_DEPTH_TOLERANCE` is 12 mm), to tell the
//! guidance's share of an error from the estimator's.
//!
//! Run: `cargo run --release -p hair-field --example field_diag -- [style] [small|medium]
//! [--kernel K] [--gray-tol MM]`.

#[path = "../tests/common/mod.rs"]
mod common;

use common::*;
use glam::Vec3;
use hair_field::{OrientationOptions, StructureTensorOptions, estimate_orientation};
use hair_synth::{Region, Style, SynthOptions};

/// Per pixel: distance (pixels, 4-connected BFS, capped) to the nearest depth edge: a hair
/// pixel next to a non-hair pixel or to a pixel whose depth differs by more than `jump` metres.
fn edge_distance(r: &Rendered, jump: f32, cap: u32) -> Vec<u32> {
    let (w, h) = (r.g.width as usize, r.g.height as usize);
    let mut d = vec![u32::MAX; w * h];
    let mut queue = std::collections::VecDeque::new();
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            if !r.mask[i] {
                continue;
            }
            let mut edge = x == 0 || y == 0 || x + 1 == w || y + 1 == h;
            for (xx, yy) in [
                (x.wrapping_sub(1), y),
                (x + 1, y),
                (x, y.wrapping_sub(1)),
                (x, y + 1),
            ] {
                if xx >= w || yy >= h {
                    continue;
                }
                let j = yy * w + xx;
                if !r.mask[j] || (r.g.depth[j] - r.g.depth[i]).abs() > jump {
                    edge = true;
                }
            }
            if edge {
                d[i] = 0;
                queue.push_back(i);
            }
        }
    }
    while let Some(i) = queue.pop_front() {
        let (x, y) = (i % w, i / w);
        if d[i] >= cap {
            continue;
        }
        for (xx, yy) in [
            (x.wrapping_sub(1), y),
            (x + 1, y),
            (x, y.wrapping_sub(1)),
            (x, y + 1),
        ] {
            if xx >= w || yy >= h {
                continue;
            }
            let j = yy * w + xx;
            if r.mask[j] && d[j] == u32::MAX {
                d[j] = d[i] + 1;
                queue.push_back(j);
            }
        }
    }
    d
}

/// hair-synth's `gray_image` with another depth tolerance (metres): strands drawn as 1-px
/// white lines where within `tol` of the visible surface, a strand subset thinned until about
/// 35 % of the hair pixels are lit (deterministic stride order instead of a seeded shuffle).
fn gray_with_tolerance(
    case: &hair_synth::SynthCase,
    r: &Rendered,
    hair_mask: &[bool],
    tol: f32,
) -> hair_field::ImageF32 {
    use hair_render::strands::{StrandShading, StrandWidth};
    let (points, offsets) = (case.groom.points(), case.groom.offsets());
    let n = offsets.len() - 1;
    let order: Vec<usize> = (0..n).map(|i| (i * 7919) % n).collect();
    let occluder: Vec<f32> = r.g.depth.iter().map(|d| d + tol).collect();
    let opts = hair_render::StrandOptions::default()
        .with_shading(StrandShading::Flat)
        .with_color([1.0, 1.0, 1.0])
        .with_width(StrandWidth::Pixels(1.0))
        .with_depth_bias(0.0);
    let hair_n = hair_mask.iter().filter(|m| **m).count().max(1);
    let mut m = n;
    let mut last = None;
    for _ in 0..6 {
        let mut pts = Vec::new();
        let mut offs = vec![0usize];
        for &i in &order[..m] {
            pts.extend_from_slice(&points[offsets[i]..offsets[i + 1]]);
            offs.push(pts.len());
        }
        let sub = hair_render::Strands::new(&pts, &offs).expect("strands");
        let si = hair_render::rasterize_strands(&sub, &r.view.camera, Some(&occluder), &opts)
            .expect("strands");
        let lit = si
            .alpha
            .iter()
            .zip(hair_mask)
            .filter(|(a, h)| **h && **a > 0.5)
            .count() as f32
            / hair_n as f32;
        last = Some(si);
        if lit <= 0.40 || m <= 1 {
            break;
        }
        let factor = if lit >= 0.995 {
            0.125
        } else {
            ((1.0f32 - 0.35).ln() / (1.0 - lit).ln()).clamp(0.05, 0.95)
        };
        m = ((m as f32 * factor) as usize).max(1);
    }
    let si = last.expect("one pass");
    let mut img = hair_field::ImageF32::zeros(r.g.width, r.g.height);
    for (i, v) in img.data.iter_mut().enumerate() {
        if hair_mask[i] {
            *v = si.alpha[i].clamp(0.0, 1.0);
        }
    }
    img
}

fn main() {
    let mut style = Style::Bun;
    let mut gray_tol: Option<f32> = None;
    let mut data = "medium".to_string();
    let mut st = OrientationOptions::default();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "small" | "medium" => data = a,
            "--gray-tol" => {
                gray_tol = Some(args.next().expect("mm").parse::<f32>().expect("mm") / 1000.0)
            }
            "--kernel" => {
                st = st.with_structure_tensor(
                    StructureTensorOptions::default()
                        .with_kernel_size(args.next().expect("k").parse().expect("k")),
                )
            }
            s => style = Style::from_name(s).unwrap_or_else(|| panic!("unknown style {s}")),
        }
    }
    let opts = if data == "small" {
        SynthOptions::small()
    } else {
        SynthOptions::medium()
    };
    let case = hair_synth::generate(style, &opts).expect("generate");
    let mut c = generated_inputs(&case);
    if let Some(tol) = gray_tol {
        let redrawn: Images = c
            .rendered
            .iter()
            .zip(&case.views)
            .map(|(r, v)| Some(gray_with_tolerance(&case, r, &v.hair_mask, tol)))
            .collect();
        c.gray = redrawn;
    }
    let oracle: Vec<_> = c
        .rendered
        .iter()
        .map(|r| oracle_orientation(&c.scene, r, &c.reference))
        .collect();
    let fo = field_from_orientations(&c.scene, &c.rendered, &oracle);
    let fg = field_from_images(&c.scene, &c.rendered, &c.gray, Prep::Direct, &st);
    for (k, f) in [("oracle", &fo), ("gray", &fg)] {
        let s = score(&c.scene.omega, f, &c.reference);
        println!(
            "{} {data} {k}: plane {:.2}° coarse {:.2}° raw {:.2}°",
            style.name(),
            s.outer_plane_deg,
            s.coarse_deg,
            s.mean_deg
        );
    }
    // 2D: per view, and pooled bins.
    let region_name = |r: Region| match r {
        Region::Loose => "loose",
        Region::Gathering => "gathering",
        Region::Constrained => "constrained",
    };
    let edge_bins = [0u32, 2, 4, 8, 16, 1000];
    let cos_bins = [0.0f32, 0.3, 0.5, 0.7, 0.9, 1.01];
    let mut by_edge = vec![(0.0f64, 0usize); edge_bins.len() - 1];
    let mut by_cos = vec![(0.0f64, 0usize); cos_bins.len() - 1];
    let mut by_region = [(0.0f64, 0usize); 3];
    // Per region: (lit pixels (gray > 0.5), coherence sum, pixels).
    let mut lit_region = [(0usize, 0.0f64, 0usize); 3];
    for ((r, o), img) in c.rendered.iter().zip(&oracle).zip(&c.gray) {
        let Some(img) = img else { continue };
        let g = estimate_orientation(img, Some(&r.mask), &st).expect("st");
        let (e, n) = angle_2d(&g, o, 0.0);
        println!("  view {:>8}: 2D err {e:.1}° over {n} px", r.view.name);
        let dist = edge_distance(r, 0.01, 1000);
        let eye = r.view.camera.position();
        for (i, &dist_i) in dist.iter().enumerate() {
            if !r.mask[i] || o.coherence[i] <= 0.0 || g.coherence[i] <= 0.0 {
                continue;
            }
            let [ax, ay] = g.direction[i];
            let [bx, by] = o.direction[i];
            let err = f64::from((ax * bx + ay * by).abs().min(1.0))
                .acos()
                .to_degrees();
            let b = edge_bins
                .windows(2)
                .position(|w| dist_i >= w[0] && dist_i < w[1]);
            if let Some(b) = b {
                by_edge[b].0 += err;
                by_edge[b].1 += 1;
            }
            let Some(x) = r.g.surface_point(&c.scene.scene, i) else {
                continue;
            };
            let l = (x - eye).normalize_or_zero();
            let cs = l.dot(r.g.normal[i].normalize_or_zero()).abs();
            if let Some(b) = cos_bins.windows(2).position(|w| cs >= w[0] && cs < w[1]) {
                by_cos[b].0 += err;
                by_cos[b].1 += 1;
            }
            if let Some(s) = c.reference.nearest(x) {
                let k = s.region as usize;
                by_region[k].0 += err;
                by_region[k].1 += 1;
                lit_region[k].0 += usize::from(img.data[i] > 0.5);
                lit_region[k].1 += f64::from(g.coherence[i]);
                lit_region[k].2 += 1;
            }
        }
    }
    let show = |label: String, (s, n): (f64, usize)| {
        if n > 0 {
            println!("  {label}: {:.1}° over {n} px", s / n as f64);
        }
    };
    println!("2D error (gray vs oracle) by distance to a depth edge (> 1 cm jump or mask border):");
    for (b, v) in by_edge.iter().enumerate() {
        show(format!("[{}, {}) px", edge_bins[b], edge_bins[b + 1]), *v);
    }
    println!("2D error by |l·n|:");
    for (b, v) in by_cos.iter().enumerate() {
        show(format!("[{:.1}, {:.1})", cos_bins[b], cos_bins[b + 1]), *v);
    }
    println!("2D error by GT region:");
    for (k, v) in by_region.iter().enumerate() {
        let r = [Region::Loose, Region::Gathering, Region::Constrained][k];
        show(region_name(r).to_string(), *v);
        let (lit, coh, n) = lit_region[k];
        if n > 0 {
            println!(
                "    lit (gray > 0.5) {:.1} %, mean coherence {:.2}",
                100.0 * lit as f64 / n as f64,
                coh / n as f64
            );
        }
    }
    // 3D: coarse error by region and by views seeing the vertex.
    let nrm = hair_mesh::differential::vertex_normals(&c.scene.omega);
    let mut seen = vec![0u8; c.scene.omega.vertex_count()];
    for (r, o) in c.rendered.iter().zip(&oracle) {
        let f = field_from_orientations(&c.scene, std::slice::from_ref(r), std::slice::from_ref(o));
        for (s, ob) in seen.iter_mut().zip(&f.observed) {
            *s += u8::from(*ob);
        }
    }
    let mut by = std::collections::BTreeMap::<(String, u8), [(f64, usize); 2]>::new();
    for (i, p) in c.scene.omega.positions().iter().enumerate() {
        if !fg.observed[i] {
            continue;
        }
        let Some(s) = c.reference.nearest(*p) else {
            continue;
        };
        if s.distance > OUTER_DISTANCE {
            continue;
        }
        let Some(cg) = c.reference.coarse(*p, hair_synth::GT_FIELD_RADIUS) else {
            continue;
        };
        let t = cg.orientation - cg.orientation.dot(nrm[i]) * nrm[i];
        let ang = |d: Vec3| {
            f64::from(d.dot(t.normalize_or_zero()).abs().min(1.0))
                .acos()
                .to_degrees()
        };
        let e = by
            .entry((region_name(s.region).to_string(), seen[i]))
            .or_default();
        e[0].0 += ang(fo.directions[i]);
        e[0].1 += 1;
        e[1].0 += ang(fg.directions[i]);
        e[1].1 += 1;
    }
    println!("3D coarse error by (GT region, views seeing the vertex): oracle / gray");
    for ((reg, k), [o, g]) in &by {
        println!(
            "  {reg:>11} {k} views: {:.1}° / {:.1}° over {} vertices",
            o.0 / o.1 as f64,
            g.0 / g.1.max(1) as f64,
            o.1
        );
    }
}

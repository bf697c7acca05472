//! `cargo xtask lab field-diag`: where the surface direction field's error comes from, on one
//! generated style (`small` or `medium` data).
//!
//! Prints the oracle (GT tangents projected into the views, lifted and aggregated) and the gray
//! guidance's field scores; the 2D error of the gray guidance's structure tensor against the
//! oracle's 2D field per view, and binned by the pixel's distance to a depth edge (an occluding
//! contour inside the hair: a coil over the gathered hair, the silhouette), by incidence `|l·n|`
//! and by GT region (with the lit share and coherence of the gray there); and the vertex error
//! (coarse metric, oracle / gray) by GT region and by the number of views that see the vertex.
//!
//! `--gray-tol MM` re-draws the gray guidance with only the strands within MM millimetres below
//! the visible surface (hair-synth's `GRAY_DEPTH_TOLERANCE` is 12 mm; stride-ordered strand
//! subset, no top-layer test), to tell the guidance's share of an error from the estimator's.
//!
//! Run (`cargo xtask lab field-diag --help` lists the flags):
//!
//! ```text
//! cargo xtask lab field-diag --style bun --data medium --gray-tol 4
//! ```

use std::collections::{BTreeMap, VecDeque};

use glam::Vec3;
use hair_field::{OrientationOptions, StructureTensorOptions, estimate_orientation};
use hair_synth::{Region, Style, SynthOptions};
use hair_testkit::field::*;

/// The size of the generated case.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Data {
    /// `SynthOptions::small()` (256² views).
    Small,
    /// `SynthOptions::medium()` (384² views).
    Medium,
}

/// Flags of `cargo xtask lab field-diag`.
#[derive(clap::Args)]
pub struct Args {
    /// The hair-synth style to diagnose.
    #[arg(long, default_value = "bun", value_parser = super::field_table::parse_style)]
    style: Style,
    /// Size of the generated case.
    #[arg(long, value_enum, default_value = "medium")]
    data: Data,
    /// A fixed structure tensor kernel of K pixels at every view size (default: 19 px at 256²,
    /// scaled with the view width).
    #[arg(long, value_name = "K")]
    kernel: Option<usize>,
    /// Re-draw the gray guidance with the strands within MM millimetres below the visible surface
    /// (default: the case's own gray images).
    #[arg(long, value_name = "MM")]
    gray_tol: Option<f32>,
}

/// The 4-neighbours of pixel `(x, y)` inside a `w × h` image, as pixel indices.
fn neighbours(x: usize, y: usize, w: usize, h: usize) -> impl Iterator<Item = usize> {
    [
        (x.wrapping_sub(1), y),
        (x + 1, y),
        (x, y.wrapping_sub(1)),
        (x, y + 1),
    ]
    .into_iter()
    .filter(move |&(xx, yy)| xx < w && yy < h)
    .map(move |(xx, yy)| yy * w + xx)
}

/// Per pixel: distance (pixels, 4-connected BFS, capped) to the nearest depth edge: a hair
/// pixel next to a non-hair pixel or to a pixel whose depth differs by more than `jump` metres.
fn edge_distance(r: &Rendered, jump: f32, cap: u32) -> Vec<u32> {
    let (w, h) = (r.g.width as usize, r.g.height as usize);
    let mut d = vec![u32::MAX; w * h];
    let mut queue = VecDeque::new();
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            if !r.mask[i] {
                continue;
            }
            let mut edge = x == 0 || y == 0 || x + 1 == w || y + 1 == h;
            for j in neighbours(x, y, w, h) {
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
        if d[i] >= cap {
            continue;
        }
        for j in neighbours(i % w, i / w, w, h) {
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
) -> Result<hair_field::ImageF32, String> {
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
        let sub = hair_render::Strands::new(&pts, &offs).map_err(|e| format!("strands: {e}"))?;
        let si = hair_render::rasterize_strands(&sub, &r.view.camera, Some(&occluder), &opts)
            .map_err(|e| format!("strands: {e}"))?;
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
    let si = last.ok_or("gray: no strand pass")?;
    let mut img = hair_field::ImageF32::zeros(r.g.width, r.g.height);
    for (i, v) in img.data.iter_mut().enumerate() {
        if hair_mask[i] {
            *v = si.alpha[i].clamp(0.0, 1.0);
        }
    }
    Ok(img)
}

/// Runs the experiment.
pub fn run(a: Args) -> Result<(), String> {
    let style = a.style;
    let (data, opts) = match a.data {
        Data::Small => ("small", SynthOptions::small()),
        Data::Medium => ("medium", SynthOptions::medium()),
    };
    let mut st = OrientationOptions::default();
    if let Some(k) = a.kernel {
        st = st.with_structure_tensor(StructureTensorOptions::default().with_kernel_size(k));
    }
    let case = hair_synth::generate(style, &opts)
        .map_err(|e| format!("generate {}: {e}", style.name()))?;
    let mut c = generated_inputs(&case);
    if let Some(mm) = a.gray_tol {
        let tol = mm / 1000.0;
        let redrawn: Images = c
            .rendered
            .iter()
            .zip(&case.views)
            .map(|(r, v)| gray_with_tolerance(&case, r, &v.hair_mask, tol).map(Some))
            .collect::<Result<_, _>>()?;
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
        let g = estimate_orientation(img, Some(&r.mask), &st)
            .map_err(|e| format!("structure tensor, view {}: {e}", r.view.name))?;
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
    let mut by = BTreeMap::<(String, u8), [(f64, usize); 2]>::new();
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
    Ok(())
}

//! A mid-sagittal slice of the diffused orientation field of the ponytail fixture (perfect
//! surface inputs, the setup of the kit's diffusion accuracy tests, `hair_testkit::diffuse`)
//! next to the GT orientation, as a picture, and the whole field as a coloured PLY.
//!
//! ```text
//! cargo xtask lab diffuse-slice --help
//! cargo xtask lab diffuse-slice --png docs/diffuse/slice.png --ply target/diffuse_field.ply
//! ```
//!
//! Picture: side view (+Z, the face, to the right; +Y up) of the slab `|x| < r` (`r` the node
//! spacing). Head section dark brown, Ω section grey. Each node is an arrow of its orientation
//! projected onto the slice, coloured by [`hair_diffuse::orientation_colour`]. Panels: GT
//! orientation | the paper's Stage III (scalp normal, `w_t 10, w_n 1e6`) | the defaults (same
//! weights, [`hair_diffuse::ScalpBoundary::Gathered`]). The PLY holds the defaults' field.

use std::path::PathBuf;

use glam::{Vec2, Vec3};
use hair_diffuse::{DiffusionOptions, ScalpBoundary, orientation_colour, write_field_ply};
use hair_testkit::diffuse::{Ablation, Case, Setup};
use image::{Rgb, RgbImage};

const PANEL_W: u32 = 560;
const PANEL_H: u32 = 620;

/// Flags.
#[derive(clap::Args)]
pub struct Args {
    /// The picture to write (PNG) [default: `docs/diffuse/slice.png` in the workspace].
    #[arg(long)]
    png: Option<PathBuf>,
    /// The field to write (PLY, the defaults' orientations) [default: `target/diffuse_field.ply`
    /// in the workspace].
    #[arg(long)]
    ply: Option<PathBuf>,
}

/// Runs the experiment.
pub fn run(a: Args) -> Result<(), String> {
    let root = crate::workspace_root();
    let png = a.png.unwrap_or_else(|| root.join("docs/diffuse/slice.png"));
    let ply = a
        .ply
        .unwrap_or_else(|| root.join("target/diffuse_field.ply"));

    let setup = Setup::new(&Case::fixture("ponytail"));
    let paper_opts = DiffusionOptions::default().with_scalp_boundary(ScalpBoundary::Normal);
    let (graph, paper) = setup.run_with(Ablation::None, &paper_opts);
    let (_, tuned) = setup.run(Ablation::None);
    let pos = graph.positions();
    write_field_ply(&ply, pos, &tuned).map_err(|e| format!("{}: {e}", ply.display()))?;
    let gt: Vec<Vec3> = pos
        .iter()
        .map(|&p| setup.gt.orientation_at(p).unwrap_or(Vec3::ZERO))
        .collect();

    // Frame: (z, y) bounds of the GT hair in the slab.
    let r = setup.nodes.radius;
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for p in pos
        .iter()
        .zip(&gt)
        .filter(|(p, o)| p.x.abs() < r && **o != Vec3::ZERO)
    {
        lo = lo.min(*p.0);
        hi = hi.max(*p.0);
    }
    let margin = 0.015;
    let (z0, z1, y0, y1) = (lo.z - margin, hi.z + margin, lo.y - margin, hi.y + margin);
    let scale = ((PANEL_W as f32) / (z1 - z0)).min((PANEL_H as f32) / (y1 - y0));
    let to_px = |z: f32, y: f32| Vec2::new((z - z0) * scale, (y1 - y) * scale);
    let mut img = RgbImage::from_pixel(PANEL_W * 3, PANEL_H, Rgb([16, 16, 20]));
    for (k, field) in [&gt, &paper, &tuned].into_iter().enumerate() {
        let ox = k as u32 * PANEL_W;
        for py in 0..PANEL_H {
            for px in 0..PANEL_W {
                let z = z0 + (px as f32 + 0.5) / scale;
                let y = y1 - (py as f32 + 0.5) / scale;
                let p = Vec3::new(0.0, y, z);
                let c = if setup.vol.sdf.sample(p) < 0.0 {
                    Rgb([70, 70, 78])
                } else if setup.vol.bust_sdf.sample(p) < 0.0 {
                    Rgb([48, 40, 40])
                } else {
                    continue;
                };
                img.put_pixel(ox + px, py, c);
            }
        }
        for (i, &p) in pos.iter().enumerate() {
            let o = field[i];
            if p.x.abs() >= r || o == Vec3::ZERO {
                continue;
            }
            let colour = Rgb(orientation_colour(o));
            let a = to_px(p.z, p.y);
            let d = Vec2::new(o.z, -o.y) * (1.6 * r * scale);
            line(&mut img, ox, a - 0.5 * d, a + 0.5 * d, colour);
            // Arrow head: a 2×2 dot at the tip.
            let tip = a + 0.5 * d;
            for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                put(
                    &mut img,
                    ox,
                    tip.x as i64 + dx,
                    tip.y as i64 + dy,
                    Rgb([255, 255, 255]),
                );
            }
        }
        // Panel separator.
        for py in 0..PANEL_H {
            put(&mut img, ox, 0, py as i64, Rgb([200, 200, 200]));
        }
    }
    if let Some(dir) = png.parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    img.save(&png)
        .map_err(|e| format!("{}: {e}", png.display()))?;
    println!(
        "wrote {} ({} nodes in the slab |x| < {:.1} mm) and {}",
        png.display(),
        pos.iter().filter(|p| p.x.abs() < r).count(),
        r * 1e3,
        ply.display()
    );
    Ok(())
}

fn put(img: &mut RgbImage, ox: u32, x: i64, y: i64, c: Rgb<u8>) {
    if x >= 0 && y >= 0 && (x as u32) < PANEL_W && (y as u32) < PANEL_H {
        img.put_pixel(ox + x as u32, y as u32, c);
    }
}

fn line(img: &mut RgbImage, ox: u32, a: Vec2, b: Vec2, c: Rgb<u8>) {
    let n = (b - a).abs().max_element().ceil().max(1.0) as usize;
    for s in 0..=n {
        let p = a.lerp(b, s as f32 / n as f32);
        put(img, ox, p.x.round() as i64, p.y.round() as i64, c);
    }
}

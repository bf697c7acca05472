//! Runs one workload `N` times (for `perf stat`-style CPU-time measurement on a busy machine):
//! `cpu_time strands|raster|shade N`.

use hair_render::procedural::{grooved_head, strands_on_head};
use hair_render::{
    RasterOptions, ShadeOptions, StrandOptions, Strands, ViewOptions, rasterize, rasterize_strands,
    shade_grey, standard_views,
};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let what = args.get(1).map(String::as_str).unwrap_or("strands");
    let n: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1);
    let raster = RasterOptions::default();
    match what {
        "strands" => {
            let head = grooved_head(200, 400, 0, 0.0);
            let (lo, hi) = head.bounding_box();
            let front = standard_views(lo, hi, &ViewOptions::default()).unwrap()[0].clone();
            let occ = rasterize(&head, &front.camera, &raster).unwrap().depth;
            let (p, o) = strands_on_head(50_000, 100, 7);
            let s = Strands::new(&p, &o).unwrap();
            let t = std::time::Instant::now();
            for _ in 0..n {
                std::hint::black_box(
                    rasterize_strands(&s, &front.camera, Some(&occ), &StrandOptions::default())
                        .unwrap(),
                );
            }
            eprintln!(
                "strands: {:.3} s wall per run",
                t.elapsed().as_secs_f64() / n.max(1) as f64
            );
        }
        _ => {
            let mesh = grooved_head(501, 1000, 36, 0.04);
            let (lo, hi) = mesh.bounding_box();
            let views = standard_views(lo, hi, &ViewOptions::default()).unwrap();
            let t = std::time::Instant::now();
            for _ in 0..n {
                for v in &views {
                    let g = rasterize(&mesh, &v.camera, &raster).unwrap();
                    if what == "shade" {
                        std::hint::black_box(
                            shade_grey(&mesh, &v.camera, &g, &ShadeOptions::default()).unwrap(),
                        );
                    }
                    std::hint::black_box(g);
                }
            }
            eprintln!(
                "six views {what}: {:.3} s wall per run",
                t.elapsed().as_secs_f64() / n.max(1) as f64
            );
        }
    }
}

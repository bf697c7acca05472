//! Wall time of each hair-eval metric on real grooms (e.g. a reconstruction against a GT case):
//!
//! ```text
//! cargo run --release -p hair-eval --example time_metrics -- PRED.hair GT.hair [BUST.obj]
//! ```
//!
//! Prints one line per stage (resampling, point sets, F1 at each default threshold, oriented
//! strand error, field orientation error and volume coverage on 10k of the GT points, bust
//! penetration) with its seconds and result.

use std::path::Path;
use std::time::Instant;

use hair_eval::{
    DEFAULT_COVERAGE_RADIUS, DEFAULT_RESAMPLE_SPACING, OrientedOptions, OrientedPoints,
    bust_penetration, default_thresholds, field_orientation_error, oriented_strand_error,
    precision_recall_f1_points, volume_coverage,
};
use hair_mesh::{MeshQuery, Validation};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [pred, gt, rest @ ..] = args.as_slice() else {
        return Err("usage: time_metrics PRED.hair GT.hair [BUST.obj]".into());
    };
    let pred = hair_groom::read_groom(pred)?;
    let gt = hair_groom::read_groom(gt)?;
    let clock = Instant::now();
    let t = Instant::now();
    let pr = pred.resampled(DEFAULT_RESAMPLE_SPACING)?;
    let gr = gt.resampled(DEFAULT_RESAMPLE_SPACING)?;
    let pp = OrientedPoints::from_groom_points(&pr)?;
    let gp = OrientedPoints::from_groom_points(&gr)?;
    println!(
        "resample + point sets: {:.2} s ({} pred / {} GT strands, {} / {} points)",
        t.elapsed().as_secs_f64(),
        pred.strand_count(),
        gt.strand_count(),
        pp.len(),
        gp.len()
    );
    for th in default_thresholds() {
        let t = Instant::now();
        let s = precision_recall_f1_points(&pp, &gp, &[th])?[0];
        println!(
            "F1@{:.0}mm/{:.0}°: {:.2} s (precision {:.4}, recall {:.4}, F1 {:.4})",
            s.radius_mm,
            s.angle_deg,
            t.elapsed().as_secs_f64(),
            s.precision,
            s.recall,
            s.f1
        );
    }
    let t = Instant::now();
    let o = oriented_strand_error(
        &pred,
        &gt,
        None,
        DEFAULT_RESAMPLE_SPACING,
        &OrientedOptions::default(),
    )?;
    println!(
        "oriented strand error (resampling included): {:.2} s (matched {:.4}, reversed {:.2} %, \
         last third {:.2} %, oriented mean {:.1}°)",
        t.elapsed().as_secs_f64(),
        o.overall.matched_fraction,
        100.0 * o.overall.reversed_fraction.unwrap_or(f64::NAN),
        100.0 * o.by_arc_length.last.reversed_fraction.unwrap_or(f64::NAN),
        o.overall.oriented_deg.map_or(f64::NAN, |d| d.mean)
    );
    // A stand-in field: every 500th GT point with its own tangent (nonzero ones).
    let (x, o): (Vec<_>, Vec<_>) = gp
        .positions()
        .iter()
        .zip(gp.tangents())
        .step_by(500)
        .filter(|(_, t)| t.length_squared() > 0.0)
        .map(|(p, t)| (*p, *t))
        .unzip();
    let t = Instant::now();
    let e = field_orientation_error(&x, &o, &pp)?;
    println!(
        "field orientation ({} samples vs pred): {:.2} s (oriented mean {:.1}°)",
        x.len(),
        t.elapsed().as_secs_f64(),
        e.oriented_deg.mean
    );
    let t = Instant::now();
    let c = volume_coverage(&x, &pp, DEFAULT_COVERAGE_RADIUS)?;
    println!(
        "volume coverage: {:.2} s ({:?})",
        t.elapsed().as_secs_f64(),
        c
    );
    if let Some(bust) = rest.first() {
        let (mesh, _) = hair_mesh::io::read_mesh(Path::new(bust), Validation::Clean)?;
        let t = Instant::now();
        let coarse = pred.resampled(hair_eval::evaluate::DEFAULT_PENETRATION_SPACING)?;
        let p = bust_penetration(&coarse, &MeshQuery::new(&mesh))?;
        println!(
            "bust penetration: {:.2} s (inside {:.2} %)",
            t.elapsed().as_secs_f64(),
            100.0 * p.inside_fraction
        );
    }
    println!("total: {:.2} s", clock.elapsed().as_secs_f64());
    Ok(())
}

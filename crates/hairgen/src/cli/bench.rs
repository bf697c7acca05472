//! `hairgen bench`.

use super::*;

pub(crate) fn bench_cmd(
    runs: usize,
    quick: bool,
    sizes: &[(usize, usize)],
) -> Result<(), CliError> {
    if runs == 0 {
        return Err(CliError::usage("--runs", "must be at least 1"));
    }
    let fixtures = hairgen::bust::bundled_fixtures_dir();
    let case = fixtures.join("synth").join("ponytail");
    let full = read_mesh(&case.join("full.glb"))?;
    let views = hairgen::render::ViewsDir::open(&case.join("views"))?;
    let bust = BustTemplate::bundled()?;
    let configs: &[(usize, usize)] = if !sizes.is_empty() {
        sizes
    } else if quick {
        &[(10_000, 10_000)]
    } else {
        &[
            (10_000, 10_000),
            (10_000, 50_000),
            (100_000, 10_000),
            (100_000, 50_000),
        ]
    };
    println!(
        "hairgen bench: fixture synth/ponytail ({} faces), {} view(s) of {}², {} core(s), median of {runs} run(s)",
        full.face_count(),
        views.views().len(),
        views.views()[0].camera.width,
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    );
    let mut header = false;
    for &(samples, strands) in configs {
        let mut cfg = Config::default();
        cfg.nodes.target_samples = samples;
        cfg.trace.strands = strands;
        cfg.validate().map_err(PipelineError::Config)?;
        let mut all: Vec<Vec<(String, f64)>> = Vec::new();
        for _ in 0..runs {
            let rec = hairgen::reconstruct(Input::mesh(&full, Some(&views)), &bust, &cfg, &Silent)?;
            all.push(rec.report.stage_seconds.clone());
        }
        let names: Vec<String> = all[0].iter().map(|(n, _)| n.clone()).collect();
        if !header {
            print!("{:>8} {:>8}", "samples", "strands");
            for n in &names {
                print!(" {n:>10}");
            }
            println!(" {:>10}", "total");
            header = true;
        }
        print!("{samples:>8} {strands:>8}");
        let mut total = 0.0;
        for (i, _) in names.iter().enumerate() {
            let mut v: Vec<f64> = all.iter().map(|r| r[i].1).collect();
            v.sort_by(f64::total_cmp);
            let med = v[v.len() / 2];
            total += med;
            print!(" {med:>10.3}");
        }
        println!(" {total:>10.3}");
    }
    Ok(())
}

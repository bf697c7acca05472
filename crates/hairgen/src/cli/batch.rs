//! `hairgen batch`.

use super::*;

#[allow(clippy::too_many_arguments)]
pub(crate) fn batch_cmd(
    manifest: &Path,
    out: &Path,
    shard: Option<hairgen::batch::Shard>,
    shard_from_env: bool,
    jobs: usize,
    lrm: &str,
    cache: Option<PathBuf>,
    common: &Common,
) -> Result<(), CliError> {
    use hairgen::batch::{BatchOptions, Finished, ItemStatus, ManifestOptions, Shard};
    if jobs == 0 {
        return Err(CliError::usage("--jobs", "must be at least 1"));
    }
    let shard = match (shard, shard_from_env) {
        (Some(s), _) => s,
        (None, true) => {
            let vars: std::collections::BTreeMap<String, String> = std::env::vars().collect();
            Shard::from_env(&vars).map_err(|e| CliError::usage("--shard-from-env", e))?
        }
        (None, false) => Shard::ALL,
    };
    let mut batch_common = common.clone();
    batch_common.force = false;
    let base = config_from(&batch_common, Config::default())?;
    let m = hairgen::batch::read_manifest(
        manifest,
        &ManifestOptions::default().with_base(base).with_lrm(lrm),
    )?;
    let mut opts = BatchOptions::new(out).with_shard(shard).with_jobs(jobs);
    if common.force {
        opts = opts.with_finished(Finished::Redo);
    }
    if let Some(c) = cache {
        opts = opts.with_cache(hairgen::clients::CacheOptions::default().with_dir(c));
    }
    let mine = m.items.iter().filter(|i| shard.owns(i.index)).count();
    println!(
        "hairgen batch: {} item(s) in {}, shard {shard} runs {mine}, {jobs} at a time",
        m.items.len(),
        manifest.display()
    );
    let t = Instant::now();
    let outcomes = hairgen::batch::run_batch(&m, &opts, &|o: &hairgen::batch::ItemOutcome| match o
        .status
    {
        ItemStatus::Done => println!("  done    {} ({:.1} s)", o.id, o.seconds),
        ItemStatus::Skipped => {
            println!("  skipped {} (finished, same inputs and config)", o.id)
        }
        ItemStatus::Failed => println!(
            "  FAILED  {} (line {}): {}",
            o.id,
            o.line,
            o.error.as_deref().unwrap_or_default()
        ),
    })
    .map_err(|e| PipelineError::write(out, e))?;
    let count = |s: ItemStatus| outcomes.iter().filter(|o| o.status == s).count();
    let failed = count(ItemStatus::Failed);
    println!(
        "hairgen batch: shard {shard}: {} done, {} skipped, {failed} failed in {:.1} s; \
         `hairgen batch-report {}` tabulates the root",
        count(ItemStatus::Done),
        count(ItemStatus::Skipped),
        t.elapsed().as_secs_f64(),
        out.display()
    );
    if failed > 0 {
        return Err(CliError::BatchFailed {
            failed,
            total: mine,
            root: out.display().to_string(),
        });
    }
    Ok(())
}

pub(crate) fn batch_report_cmd(root: &Path) -> Result<(), CliError> {
    let report =
        hairgen::batch::batch_report(root).map_err(|e| CliError::input(root.display(), e))?;
    report
        .write(root)
        .map_err(|e| PipelineError::write(root, e))?;
    print!("{}", report.to_markdown());
    Ok(())
}

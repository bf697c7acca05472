//! Shared helpers for the criterion benches (fixtures and ground-truth cases come from the test
//! kit, `hair-testkit`).

/// This process's user + system CPU time (seconds) from `/proc/self/stat` (clock ticks of
/// 10 ms), or `None` where that file is missing. On a shared, loaded machine the wall-clock
/// medians of criterion grow with the other load; CPU time divided by the core count is a
/// steadier estimate of the wall time on an idle machine.
pub fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the parenthesised command name; utime and stime are fields 14 and 15.
    let rest = stat.rsplit_once(')')?.1;
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

/// Mean CPU seconds per call over `reps` calls of `run`.
pub fn cpu_per_call(reps: usize, mut run: impl FnMut()) -> Option<f64> {
    let t0 = cpu_seconds()?;
    for _ in 0..reps {
        run();
    }
    Some((cpu_seconds()? - t0) / reps as f64)
}

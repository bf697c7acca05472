//! `cargo xtask slurm-check`: does `hairgen batch --shard-from-env` run as a real Slurm array job?
//!
//! 1. Installs Slurm and munge from Debian's packages when `sbatch` is missing
//!    (`apt-get install -y --no-install-recommends slurm-wlm munge`; needs root).
//! 2. Builds `hairgen` (release) and writes a fixture manifest under `target/slurm-check/`:
//!    eight items of the bundled ponytail mesh (different seeds, one with the fixture's views).
//! 3. Writes a one-node `slurm.conf` for this machine (its hostname and CPU count,
//!    `select/cons_tres` on CPUs, `proctrack/linuxproc`, no cgroups, no accounting; state, spool,
//!    logs and pid files under `target/slurm-check/`), creates a munge key when there is none,
//!    and starts `munged`, `slurmctld` and `slurmd`.
//! 4. Submits `sbatch --array=0-3` of `hairgen batch --shard-from-env` over the manifest, waits
//!    for the array to leave the queue, and checks that every item ran once (in the shard that
//!    owns it), has its groom and report, and that `hairgen batch-report` counts them all done.
//! 5. Stops the daemons it started (by their pids) and prints the time of each step.
//!
//! Options: `--keep-running` (leave the daemons up), `--timeout SECONDS` for the job (default
//! 900).

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Items of the fixture manifest (two per array task).
const ITEMS: usize = 8;
/// Array tasks.
const TASKS: usize = 4;

/// Runs the command.
pub fn run(args: &[String]) -> Result<(), String> {
    let t_all = Instant::now();
    let mut keep = false;
    let mut timeout = Duration::from_secs(900);
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--keep-running" => keep = true,
            "--timeout" => {
                let s = it.next().ok_or("--timeout needs seconds")?;
                timeout = Duration::from_secs(
                    s.parse()
                        .map_err(|_| format!("--timeout {s:?}: not a number of seconds"))?,
                );
            }
            other => {
                return Err(format!(
                    "slurm-check: unknown option {other:?} (use --keep-running, --timeout SECONDS)"
                ));
            }
        }
    }
    let root = crate::workspace_root();
    let work = root.join("target/slurm-check");
    if work.exists() {
        std::fs::remove_dir_all(&work).map_err(|e| format!("{}: {e}", work.display()))?;
    }
    for d in ["state", "spool", "logs"] {
        std::fs::create_dir_all(work.join(d)).map_err(|e| format!("{}: {e}", work.display()))?;
    }

    let t = Instant::now();
    install()?;
    let t_install = t.elapsed().as_secs_f64();
    println!("slurm-check: Slurm + munge present ({t_install:.1} s)");

    let t = Instant::now();
    let hairgen = build_hairgen(&root)?;
    let t_build = t.elapsed().as_secs_f64();
    println!("slurm-check: {} built ({t_build:.1} s)", hairgen.display());

    let manifest = write_manifest(&root, &work)?;
    let conf = write_conf(&work)?;

    let mut daemons = Daemons::default();
    let result = cluster_run(&mut daemons, &work, &conf, &hairgen, &manifest, timeout);
    if keep {
        println!(
            "slurm-check: daemons left running (SLURM_CONF={})",
            conf.display()
        );
    } else {
        daemons.stop();
    }
    let (t_up, t_job) = result?;
    println!(
        "slurm-check: ok in {:.1} s (install {t_install:.1} s, build {t_build:.1} s, cluster \
         {t_up:.1} s, {TASKS}-task array of {ITEMS} items {t_job:.1} s)",
        t_all.elapsed().as_secs_f64()
    );
    Ok(())
}

/// Starts the cluster, runs the array job and checks it; returns the seconds of the cluster's
/// start and of the job.
fn cluster_run(
    daemons: &mut Daemons,
    work: &Path,
    conf: &Path,
    hairgen: &Path,
    manifest: &Path,
    timeout: Duration,
) -> Result<(f64, f64), String> {
    let t = Instant::now();
    daemons.start(work, conf)?;
    wait_idle(conf, Duration::from_secs(90))?;
    let t_up = t.elapsed().as_secs_f64();
    println!("slurm-check: one-node cluster up ({t_up:.1} s)");
    let t = Instant::now();
    let out = work.join("out");
    let job = submit(work, conf, hairgen, manifest, &out)?;
    wait_job(conf, &job, timeout)?;
    let t_job = t.elapsed().as_secs_f64();
    println!("slurm-check: array job {job} finished ({t_job:.1} s)");
    check(work, hairgen, &out, &job)?;
    Ok((t_up, t_job))
}

fn have(program: &str) -> bool {
    Command::new("sh")
        .arg("-c")
        .arg(format!("command -v {program}"))
        .stdout(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

fn sh(cmd: &mut Command, what: &str) -> Result<String, String> {
    let out = cmd.output().map_err(|e| format!("{what}: {e}"))?;
    if !out.status.success() {
        return Err(format!(
            "{what} failed ({}):\n{}{}",
            out.status,
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

fn install() -> Result<(), String> {
    if have("sbatch") && have("slurmctld") && have("slurmd") && have("munged") {
        return Ok(());
    }
    println!("slurm-check: installing slurm-wlm and munge from Debian's packages…");
    let apt = |args: &[&str]| {
        sh(
            Command::new("apt-get")
                .args(args)
                .env("DEBIAN_FRONTEND", "noninteractive"),
            &format!("apt-get {}", args.join(" ")),
        )
        .map_err(|e| format!("{e}\n(slurm-check needs root and Debian's package archive)"))
    };
    apt(&["update"])?;
    apt(&[
        "install",
        "-y",
        "--no-install-recommends",
        "slurm-wlm",
        "munge",
    ])?;
    Ok(())
}

fn build_hairgen(root: &Path) -> Result<PathBuf, String> {
    sh(
        Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
            .args(["build", "--release", "-p", "hairgen", "--bin", "hairgen"])
            .current_dir(root)
            .stdout(Stdio::inherit())
            .stderr(Stdio::inherit()),
        "cargo build --release -p hairgen",
    )?;
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("target"));
    let target = if target.is_absolute() {
        target
    } else {
        root.join(target)
    };
    let bin = target.join("release/hairgen");
    if !bin.is_file() {
        return Err(format!("{}: not built", bin.display()));
    }
    Ok(bin)
}

fn write_manifest(root: &Path, work: &Path) -> Result<PathBuf, String> {
    let case = root.join("fixtures/synth/ponytail");
    let mesh = case.join("full.glb");
    let views = case.join("views");
    let mut lines = Vec::new();
    for k in 0..ITEMS {
        let views = if k == ITEMS - 1 {
            format!(r#", "views": "{}""#, views.display())
        } else {
            String::new()
        };
        lines.push(format!(
            r#"{{"id": "item{k}", "mesh": "{}", "seed": {k}, "strands": 5000, "samples": 4000, "view_size": 256{views}}}"#,
            mesh.display()
        ));
    }
    let path = work.join("jobs.jsonl");
    std::fs::write(&path, lines.join("\n") + "\n")
        .map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(path)
}

fn write_conf(work: &Path) -> Result<PathBuf, String> {
    let host = sh(Command::new("hostname").arg("-s"), "hostname -s")?
        .trim()
        .to_string();
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    let w = work.display();
    let conf = format!(
        "# One-node cluster for `cargo xtask slurm-check` (generated).
ClusterName=hairgen-check
SlurmctldHost={host}(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation={w}/state
SlurmdSpoolDir={w}/spool
SlurmctldPidFile={w}/slurmctld.pid
SlurmdPidFile={w}/slurmd.pid
SlurmctldLogFile={w}/logs/slurmctld.log
SlurmdLogFile={w}/logs/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
MpiDefault=none
ReturnToService=2
SlurmctldTimeout=30
SlurmdTimeout=30
NodeName={host} NodeAddr=127.0.0.1 CPUs={cpus} State=UNKNOWN
PartitionName=check Nodes={host} Default=YES MaxTime=INFINITE State=UP
"
    );
    let path = work.join("slurm.conf");
    std::fs::write(&path, conf).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(path)
}

/// The daemons this check started.
#[derive(Default)]
struct Daemons {
    children: Vec<(String, Child)>,
    munged_pid: Option<PathBuf>,
}

impl Daemons {
    fn start(&mut self, work: &Path, conf: &Path) -> Result<(), String> {
        let key = Path::new("/etc/munge/munge.key");
        if !key.is_file() {
            sh(
                Command::new("mungekey")
                    .args(["--create", "--keyfile"])
                    .arg(key),
                "mungekey --create",
            )?;
            sh(
                Command::new("chown").args(["munge:munge"]).arg(key),
                "chown munge.key",
            )?;
        }
        // munged runs as the munge user and daemonises (default socket and pid file under
        // /run/munge); one that already answers is used as it is and left running.
        let running = Command::new("sh")
            .args(["-c", "munge -n | unmunge"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        if !running {
            std::fs::create_dir_all("/run/munge").map_err(|e| format!("/run/munge: {e}"))?;
            sh(
                Command::new("chown").args(["munge:munge", "/run/munge"]),
                "chown /run/munge",
            )?;
            sh(
                Command::new("runuser").args(["-u", "munge", "--", "munged"]),
                "munged",
            )?;
            self.munged_pid = Some(PathBuf::from("/run/munge/munged.pid"));
            println!("slurm-check: started munged");
        }
        for (name, log) in [("slurmctld", "slurmctld.out"), ("slurmd", "slurmd.out")] {
            let out =
                std::fs::File::create(work.join("logs").join(log)).map_err(|e| e.to_string())?;
            let err = out.try_clone().map_err(|e| e.to_string())?;
            let child = Command::new(name)
                .arg("-D")
                .arg("-f")
                .arg(conf)
                .env("SLURM_CONF", conf)
                .stdout(out)
                .stderr(err)
                .spawn()
                .map_err(|e| format!("{name}: {e}"))?;
            self.children.push((name.to_string(), child));
            std::thread::sleep(Duration::from_millis(500));
        }
        Ok(())
    }

    fn stop(&mut self) {
        for (name, mut child) in self.children.drain(..).rev() {
            // SIGTERM first (a clean shutdown), then SIGKILL if it lingers.
            let _ = Command::new("kill").arg(child.id().to_string()).status();
            let t = Instant::now();
            while t.elapsed() < Duration::from_secs(10) {
                if let Ok(Some(_)) = child.try_wait() {
                    break;
                }
                std::thread::sleep(Duration::from_millis(100));
            }
            if let Ok(None) = child.try_wait() {
                let _ = child.kill();
                let _ = child.wait();
            }
            println!("slurm-check: stopped {name}");
        }
        if let Some(pid_file) = self.munged_pid.take()
            && let Ok(pid) = std::fs::read_to_string(&pid_file)
        {
            let _ = Command::new("kill").arg(pid.trim()).status();
            println!("slurm-check: stopped munged");
        }
    }
}

fn slurm(conf: &Path, program: &str) -> Command {
    let mut c = Command::new(program);
    c.env("SLURM_CONF", conf);
    c
}

fn wait_idle(conf: &Path, limit: Duration) -> Result<(), String> {
    let t = Instant::now();
    let mut last = String::new();
    while t.elapsed() < limit {
        if let Ok(out) = slurm(conf, "sinfo").args(["-h", "-o", "%T"]).output() {
            last = String::from_utf8_lossy(&out.stdout).trim().to_string()
                + &String::from_utf8_lossy(&out.stderr);
            if last.starts_with("idle") {
                return Ok(());
            }
        }
        std::thread::sleep(Duration::from_millis(500));
    }
    Err(format!(
        "the node did not become idle in {} s (sinfo: {last:?}); see target/slurm-check/logs/",
        limit.as_secs()
    ))
}

fn submit(
    work: &Path,
    conf: &Path,
    hairgen: &Path,
    manifest: &Path,
    out: &Path,
) -> Result<String, String> {
    let script = format!(
        "#!/bin/bash
#SBATCH --job-name=hairgen-batch
#SBATCH --array=0-{last}
#SBATCH --cpus-per-task=1
#SBATCH --output={logs}/task_%A_%a.out
set -euo pipefail
echo \"task $SLURM_ARRAY_TASK_ID of $SLURM_ARRAY_TASK_COUNT (min $SLURM_ARRAY_TASK_MIN) on $(hostname)\"
exec {hairgen} batch --manifest {manifest} --out {out} --shard-from-env
",
        last = TASKS - 1,
        logs = work.join("logs").display(),
        hairgen = hairgen.display(),
        manifest = manifest.display(),
        out = out.display(),
    );
    let path = work.join("hairgen-array.sbatch");
    std::fs::write(&path, script).map_err(|e| format!("{}: {e}", path.display()))?;
    let job = sh(
        slurm(conf, "sbatch")
            .arg("--parsable")
            .arg(&path)
            .current_dir(work),
        "sbatch",
    )?;
    let job = job.trim().split(';').next().unwrap_or_default().to_string();
    println!("slurm-check: submitted array job {job} ({TASKS} tasks)");
    Ok(job)
}

fn wait_job(conf: &Path, job: &str, limit: Duration) -> Result<(), String> {
    let t = Instant::now();
    while t.elapsed() < limit {
        let out = sh(
            slurm(conf, "squeue").args(["-h", "-j", job, "-o", "%i %T"]),
            "squeue",
        )
        .unwrap_or_default();
        if out.trim().is_empty() {
            return Ok(());
        }
        std::thread::sleep(Duration::from_secs(1));
    }
    Err(format!(
        "array job {job} still queued or running after {} s",
        limit.as_secs()
    ))
}

fn check(work: &Path, hairgen: &Path, out: &Path, job: &str) -> Result<(), String> {
    let mut runs = [0usize; ITEMS];
    for task in 0..TASKS {
        let log = work.join(format!("logs/task_{job}_{task}.out"));
        let text = std::fs::read_to_string(&log).map_err(|e| format!("{}: {e}", log.display()))?;
        if !text.contains(&format!("shard {task}/{TASKS}")) || !text.contains(" 0 failed") {
            return Err(format!(
                "task {task}: unexpected log {}:\n{text}",
                log.display()
            ));
        }
        for (k, n) in runs.iter_mut().enumerate() {
            if text.contains(&format!("done    item{k} ")) {
                *n += 1;
                if k % TASKS != task {
                    return Err(format!("item{k} ran in task {task}, not {}", k % TASKS));
                }
            }
        }
    }
    if let Some(k) = runs.iter().position(|&n| n != 1) {
        return Err(format!("item{k} ran {} times, not once", runs[k]));
    }
    for k in 0..ITEMS {
        for f in ["strands.abc", "report.json"] {
            let p = out.join(format!("item{k}/{f}"));
            if !p.is_file() {
                return Err(format!("{}: missing", p.display()));
            }
        }
    }
    let report = sh(
        Command::new(hairgen).arg("batch-report").arg(out),
        "hairgen batch-report",
    )?;
    let want = format!("{ITEMS} items: {ITEMS} done, 0 failed, 0 missing, 0 partial");
    if !report.contains(&want) {
        return Err(format!("batch report lacks {want:?}:\n{report}"));
    }
    print!("{report}");
    Ok(())
}

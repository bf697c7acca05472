//! `hairgen batch` end to end: shards in concurrent processes give the same grooms as one
//! unsharded run; a killed shard resumes without redoing finished items and leaves no
//! half-written item folder; a bad manifest is refused with every bad line listed; processes
//! sharing the foundation-model cache never corrupt it.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

fn hairgen() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hairgen"))
}

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures")
}

fn mesh() -> PathBuf {
    fixtures().join("synth/ponytail/full.glb")
}

/// Tiny items so a debug build stays quick (the property under test does not depend on size).
const SMALL: &str = r#""strands": 400, "samples": 1000, "view_size": 96"#;

/// Nine items: the fixture mesh (already in the bust frame, so `no_align` where alignment is
/// not the point) with different seeds and overrides, two with the fixture's views (perfect
/// guidance, aligned) and one portrait through a replay LRM (aligned).
fn write_manifest(dir: &Path) -> PathBuf {
    let m = mesh();
    let views = fixtures().join("synth/ponytail/views");
    let portrait = fixtures().join("portrait/astronaut.png");
    std::fs::write(dir.join("small.toml"), "seed = 5\n[trace]\nstrands = 300\n").unwrap();
    let mut lines = Vec::new();
    for s in 0..5 {
        lines.push(format!(
            r#"{{"id": "seed{s}", "mesh": "{}", "seed": {s}, "no_align": true, {SMALL}}}"#,
            m.display()
        ));
    }
    lines.push(format!(
        r#"{{"id": "views0", "mesh": "{}", "views": "{}", {SMALL}}}"#,
        m.display(),
        views.display()
    ));
    lines.push(format!(
        r#"{{"id": "views1", "mesh": "{}", "views": "{}", "seed": 1, "guidance": "classical", {SMALL}}}"#,
        m.display(),
        views.display()
    ));
    // A TOML file (relative to the manifest) then inline overrides on it.
    lines.push(format!(
        r#"{{"id": "toml", "mesh": "{}", "no_align": true, "config": "small.toml", "set": "nodes.target_samples=900; trace.strands=350", {SMALL}}}"#,
        m.display()
    ));
    lines.push(format!(
        r#"{{"id": "portrait", "image": "{}", "lrm": "replay:{}", {SMALL}}}"#,
        portrait.display(),
        m.display()
    ));
    let text = lines.join("\n");
    let path = dir.join("jobs.jsonl");
    std::fs::write(&path, text + "\n").unwrap();
    path
}

const IDS: [&str; 9] = [
    "seed0", "seed1", "seed2", "seed3", "seed4", "views0", "views1", "toml", "portrait",
];

const GROOM_FILES: [&str; 4] = [
    "strands.abc",
    "hair_mesh.ply",
    "preview/strands.png",
    "views/front.render.png",
];

fn batch(manifest: &Path, root: &Path, extra: &[&str]) -> Command {
    let mut c = hairgen();
    c.arg("batch")
        .arg("--manifest")
        .arg(manifest)
        .arg("--out")
        .arg(root)
        .args(extra);
    c
}

fn spawn(mut c: Command) -> Child {
    c.stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn ok(out: Output) -> String {
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "failed: {stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

/// No item folder without its report.json (what a reader of ROOT could take for a result).
fn no_half_written(root: &Path) {
    for e in std::fs::read_dir(root).unwrap().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if e.path().is_dir() && !name.starts_with('.') {
            assert!(
                e.path().join("report.json").is_file(),
                "{name}/ has no report.json"
            );
        }
    }
}

#[test]
fn shards_match_one_run_and_a_killed_shard_resumes() {
    let tmp = tempfile::tempdir().unwrap();
    let manifest = write_manifest(tmp.path());
    let one = tmp.path().join("one");
    let sharded = tmp.path().join("sharded");

    // The reference: every item in one process, two at a time.
    let stdout = ok(batch(&manifest, &one, &["--jobs", "2"]).output().unwrap());
    assert!(stdout.contains("9 done, 0 skipped, 0 failed"), "{stdout}");

    // Shard 0 of 3 (seed0, seed3, views1) is killed once its first item is finished.
    let mut child = spawn(batch(&manifest, &sharded, &["--shard", "0/3"]));
    let first = sharded.join("seed0/report.json");
    let t = Instant::now();
    while !first.is_file() {
        assert!(
            t.elapsed() < Duration::from_secs(120),
            "seed0 never finished"
        );
        assert!(child.try_wait().unwrap().is_none(), "shard 0 ended early");
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    no_half_written(&sharded);
    assert!(!sharded.join("seed3").exists() || sharded.join("seed3/report.json").is_file());
    let mtime = |p: &Path| std::fs::metadata(p).unwrap().modified().unwrap();
    let seed0_time = mtime(&sharded.join("seed0/strands.abc"));

    // The three shards at once, in three processes; shard 0 resumes.
    let children: Vec<Child> = (0..3)
        .map(|i| spawn(batch(&manifest, &sharded, &["--shard", &format!("{i}/3")])))
        .collect();
    let outs: Vec<String> = children
        .into_iter()
        .map(|c| ok(c.wait_with_output().unwrap()))
        .collect();
    assert!(
        outs[0].contains("skipped seed0") && outs[0].contains("1 skipped"),
        "{}",
        outs[0]
    );
    assert_eq!(mtime(&sharded.join("seed0/strands.abc")), seed0_time);
    for (i, o) in outs.iter().enumerate() {
        assert!(o.contains("0 failed"), "shard {i}: {o}");
    }

    // Byte-identical grooms, whatever the layout.
    for id in IDS {
        for f in GROOM_FILES {
            let a = std::fs::read(one.join(id).join(f)).unwrap();
            let b = std::fs::read(sharded.join(id).join(f)).unwrap();
            assert!(
                a == b,
                "{id}/{f} differs between the unsharded and sharded runs"
            );
        }
    }
    // The overrides took: inline over the TOML file over the defaults.
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(sharded.join("toml/report.json")).unwrap()).unwrap();
    assert_eq!(report["config"]["seed"], 5);
    assert_eq!(report["config"]["trace"]["strands"], 350);
    assert_eq!(report["config"]["nodes"]["target_samples"], 900);
    // No temporary folders left anywhere.
    for root in [&one, &sharded] {
        let tmps: Vec<_> = std::fs::read_dir(root)
            .unwrap()
            .flatten()
            .filter(|e| e.file_name().to_string_lossy().starts_with(".tmp-"))
            .collect();
        assert!(tmps.is_empty(), "{tmps:?}");
        no_half_written(root);
    }

    // A rerun of everything skips everything.
    let stdout = ok(batch(&manifest, &sharded, &[]).output().unwrap());
    assert!(stdout.contains("0 done, 9 skipped"), "{stdout}");

    // The report: every item done, with stages, strands and throughput.
    let stdout = ok(hairgen()
        .arg("batch-report")
        .arg(&sharded)
        .output()
        .unwrap());
    assert!(
        stdout.contains("9 items: 9 done, 0 failed, 0 missing, 0 partial"),
        "{stdout}"
    );
    let r: serde_json::Value =
        serde_json::from_slice(&std::fs::read(sharded.join("batch-report.json")).unwrap()).unwrap();
    assert_eq!(r["items"].as_array().unwrap().len(), 9);
    assert!(r["items"][0]["strands"].as_u64().unwrap() > 100);
    assert!(
        !r["items"][0]["stage_seconds"]
            .as_array()
            .unwrap()
            .is_empty()
    );
    assert!(r["totals"]["items_per_hour_per_worker"].as_f64().unwrap() > 0.0);
    assert!(sharded.join("batch-report.md").is_file());
}

#[test]
fn a_failed_item_leaves_an_error_record_and_the_others_go_on() {
    let tmp = tempfile::tempdir().unwrap();
    // Valid at validation time (the file exists), unreadable as a mesh at run time.
    std::fs::write(tmp.path().join("broken.obj"), "v 0 0 0\nf 1 2 3\n").unwrap();
    let manifest = tmp.path().join("jobs.csv");
    std::fs::write(
        &manifest,
        format!(
            "id,mesh,seed,strands,samples,view_size\nbroken,broken.obj,,,,\ngood,{},3,300,800,96\n",
            mesh().display()
        ),
    )
    .unwrap();
    let root = tmp.path().join("out");
    let out = batch(&manifest, &root, &[]).output().unwrap();
    // Exit code 6: the batch ran and some of its items failed.
    assert_eq!(out.status.code(), Some(6));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("FAILED  broken (line 2)"), "{stdout}");
    assert!(stdout.contains("done    good"), "{stdout}");
    let err: serde_json::Value =
        serde_json::from_slice(&std::fs::read(root.join("broken.error.json")).unwrap()).unwrap();
    assert_eq!(err["line"], 2);
    assert!(err["inputs"][0][1].as_str().unwrap().len() == 64);
    assert!(!root.join("broken").exists());
    assert!(root.join("good/report.json").is_file());
    let stdout = ok(hairgen().arg("batch-report").arg(&root).output().unwrap());
    assert!(stdout.contains("2 items: 1 done, 1 failed"), "{stdout}");
    assert!(stdout.contains("| broken | failed |"), "{stdout}");
}

#[test]
fn a_bad_manifest_is_refused_with_every_bad_line_and_nothing_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let m = mesh();
    let lines = [
        format!(r#"{{"id": "ok", "mesh": "{}"}}"#, m.display()),
        r#"{"id": "nofile", "mesh": "missing.glb"}"#.to_string(),
        format!(r#"{{"id": "ok", "mesh": "{}"}}"#, m.display()),
        format!(r#"{{"id": "a/b", "mesh": "{}"}}"#, m.display()),
        format!(
            r#"{{"id": "both", "mesh": "{}", "image": "{}"}}"#,
            m.display(),
            m.display()
        ),
        r#"{"id": "neither"}"#.to_string(),
        format!(
            r#"{{"id": "typo", "mesh": "{}", "strandz": 5}}"#,
            m.display()
        ),
        format!(
            r#"{{"id": "badkey", "mesh": "{}", "set": "trace.nope=1"}}"#,
            m.display()
        ),
        format!(
            r#"{{"id": "range", "mesh": "{}", "view_size": 3}}"#,
            m.display()
        ),
        "{not json".to_string(),
    ];
    let manifest = tmp.path().join("jobs.jsonl");
    std::fs::write(&manifest, lines.join("\n")).unwrap();
    let root = tmp.path().join("out");
    let out = batch(&manifest, &root, &[]).output().unwrap();
    assert_eq!(out.status.code(), Some(3), "a bad manifest is bad input");
    let stderr = String::from_utf8_lossy(&out.stderr);
    let name = manifest.display().to_string();
    for (line, what) in [
        (2, "no such file"),
        (3, "duplicate id \"ok\" (first on line 1)"),
        (4, "bad id \"a/b\""),
        (5, "not both"),
        (6, "give `mesh`"),
        (7, "unknown field `strandz`"),
        (8, "trace.nope"),
        (9, "view_size"),
        (10, ""),
    ] {
        let needle = format!("{name}:{line}: ");
        let at = stderr
            .find(&needle)
            .unwrap_or_else(|| panic!("line {line} not listed:\n{stderr}"));
        let rest = &stderr[at..];
        let row = rest.lines().next().unwrap();
        assert!(row.contains(what), "line {line}: {row:?} lacks {what:?}");
    }
    assert!(!stderr.contains(&format!("{name}:1: ")), "{stderr}");
    assert!(stderr.contains("9 problem(s), nothing was run"), "{stderr}");
    assert!(!root.exists(), "nothing may be written");

    // CSV: an unknown column is named once, on the header line.
    let csv = tmp.path().join("jobs.csv");
    std::fs::write(&csv, "id,mesh,colour\na,x.glb,red\n").unwrap();
    let out = batch(&csv, &root, &[]).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && stderr.contains(&format!("{}:1: unknown column", csv.display())),
        "{stderr}"
    );
    // CSV rows: missing file and a bad number, each with its line.
    std::fs::write(&csv, "id,mesh,seed\na,x.glb,1\nb,x.glb,minus\n").unwrap();
    let out = batch(&csv, &root, &[]).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains(&format!("{}:2: `mesh`", csv.display())),
        "{stderr}"
    );
    assert!(
        stderr.contains(&format!("{}:3: column \"seed\"", csv.display())),
        "{stderr}"
    );
    assert!(!root.exists());

    // Bad shard flags name the flag.
    let good = tmp.path().join("good.jsonl");
    std::fs::write(&good, format!("{}\n", lines[0])).unwrap();
    let out = batch(&good, &root, &["--shard", "3/3"]).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && stderr.contains("--shard"),
        "{stderr}"
    );
    let out = batch(&good, &root, &["--shard-from-env"])
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("JOB_COMPLETION_INDEX")
        .env_remove("CUE_IFRAME")
        .env_remove("HAIRGEN_SHARD_INDEX")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && stderr.contains("--shard-from-env"),
        "{stderr}"
    );
    assert!(!root.exists());
}

#[test]
fn processes_sharing_the_cache_never_corrupt_it() {
    use hairgen::clients::{Cache, CacheOptions};
    let tmp = tempfile::tempdir().unwrap();
    let m = mesh();
    // Image items whose LRM answer (the fixture mesh, through a replay backend) goes to the
    // shared cache, then stop at once at a views folder that cannot be opened: the test is
    // about the cache, not the pipeline.
    let views = tmp.path().join("bad_views");
    std::fs::create_dir_all(&views).unwrap();
    std::fs::write(views.join("cameras.json"), "not json").unwrap();
    // Four portraits (two distinct keys), each asked by every process.
    let portrait = fixtures().join("portrait/astronaut.png");
    let other = tmp.path().join("other.png");
    image::open(&portrait)
        .unwrap()
        .resize(64, 64, image::imageops::FilterType::Triangle)
        .save(&other)
        .unwrap();
    let mut lines = Vec::new();
    for k in 0..6 {
        let p = if k % 2 == 0 { &portrait } else { &other };
        lines.push(format!(
            r#"{{"id": "p{k}", "image": "{}", "lrm": "replay:{}", "views": "{}"}}"#,
            p.display(),
            m.display(),
            views.display()
        ));
    }
    let manifest = tmp.path().join("jobs.jsonl");
    std::fs::write(&manifest, lines.join("\n")).unwrap();
    let cache_dir = tmp.path().join("cache");
    let children: Vec<Child> = (0..4)
        .map(|i| {
            let mut c = batch(
                &manifest,
                &tmp.path().join(format!("root{i}")),
                &["--jobs", "2", "--force"],
            );
            c.arg("--cache").arg(&cache_dir);
            spawn(c)
        })
        .collect();
    for c in children {
        let out = c.wait_with_output().unwrap();
        // Every item fails at the views folder, after the LRM: never at the cache.
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert_eq!(stdout.matches("FAILED").count(), 6, "{stdout}");
        assert!(!stdout.contains("cache"), "{stdout}");
    }
    // Every entry is whole: its bytes are the replayed mesh and match their recorded hash.
    let cache = Cache::new(CacheOptions::default().with_dir(&cache_dir));
    let want = std::fs::read(&m).unwrap();
    let mut entries = 0;
    for sub in std::fs::read_dir(&cache_dir).unwrap().flatten() {
        for f in std::fs::read_dir(sub.path()).unwrap().flatten() {
            let name = f.file_name().to_string_lossy().into_owned();
            assert!(
                name.ends_with(".bin") || name.ends_with(".json"),
                "temporary file left: {name}"
            );
            if let Some(key) = name.strip_suffix(".json") {
                let (bytes, meta) = cache.get(key).expect("a whole entry");
                assert_eq!(bytes, want);
                assert_eq!(meta.len, want.len() as u64);
                entries += 1;
            }
        }
    }
    assert_eq!(entries, 2, "one entry per distinct portrait");
    // And the error records say where each item stopped.
    let err: serde_json::Value =
        serde_json::from_slice(&std::fs::read(tmp.path().join("root0/p0.error.json")).unwrap())
            .unwrap();
    assert_eq!(err["stage"], "views");
}

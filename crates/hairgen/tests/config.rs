//! The configuration file: the `[trace]` table's keys and their spelling.

use hairgen::Config;
use hairgen::trace::{Blend, TraceOptions};

#[test]
fn the_trace_blend_is_read_from_the_config_file() {
    assert_eq!(Config::default().trace.blend, Blend::Aligned);
    let cfg = Config::from_toml("[trace]\nblend = \"oriented\"\n").unwrap();
    assert_eq!(
        cfg.trace,
        TraceOptions::default().with_blend(Blend::Oriented)
    );
    assert_eq!(cfg, {
        let mut want = Config::default();
        want.trace = want.trace.with_blend(Blend::Oriented);
        want
    });
    let cfg = Config::from_toml("[trace]\nblend = \"aligned\"\nstrands = 10\n").unwrap();
    assert_eq!(cfg.trace, TraceOptions::default().with_strands(10));
}

#[test]
fn a_misspelt_trace_value_or_key_is_an_error_naming_it() {
    let err = Config::from_toml("[trace]\nblend = \"orientd\"\n")
        .unwrap_err()
        .to_string();
    assert!(err.contains("blend"), "{err}");
    assert!(
        err.contains("`aligned`") && err.contains("`oriented`"),
        "{err}"
    );
    let err = Config::from_toml("[trace]\nblnd = \"oriented\"\n")
        .unwrap_err()
        .to_string();
    assert!(err.contains("blnd"), "{err}");
}

/// Every table of the default configuration, as dotted paths (`""` is the top level).
fn tables(t: &toml::Table, path: &str, out: &mut Vec<String>) {
    out.push(path.to_string());
    for (k, v) in t {
        if let toml::Value::Table(sub) = v {
            let p = if path.is_empty() {
                k.clone()
            } else {
                format!("{path}.{k}")
            };
            tables(sub, &p, out);
        }
    }
}

fn table_at<'a>(root: &'a mut toml::Table, path: &str) -> &'a mut toml::Table {
    path.split('.')
        .filter(|s| !s.is_empty())
        .fold(root, |t, k| {
            t.get_mut(k).and_then(toml::Value::as_table_mut).unwrap()
        })
}

#[test]
fn a_misspelt_key_in_any_table_is_an_error_naming_it_and_the_closest_key() {
    let defaults: toml::Table = toml::from_str(&Config::defaults_toml()).unwrap();
    let mut paths = Vec::new();
    tables(&defaults, "", &mut paths);
    assert!(paths.len() >= 15, "{paths:?}");
    for path in &paths {
        // An unknown key.
        let mut doc = defaults.clone();
        table_at(&mut doc, path).insert("zzq_unknown".into(), toml::Value::Integer(1));
        let Err(err) = Config::from_toml(&toml::to_string(&doc).unwrap()) else {
            panic!("[{path}] accepts an unknown key");
        };
        let err = err.to_string();
        // A table holding one table is an enum's variant (`[scaling.view_width]`): a second
        // key is an error, which the TOML parser words without the key.
        let variant = {
            let t = table_at(&mut defaults.clone(), path).clone();
            t.len() == 1 && t.values().all(toml::Value::is_table)
        };
        assert!(variant || err.contains("zzq_unknown"), "[{path}] {err}");
        // A real key with one letter dropped: the error suggests the real key.
        let mut doc = defaults.clone();
        let t = table_at(&mut doc, path);
        let Some(key) = t.keys().find(|k| k.len() > 4).cloned() else {
            continue;
        };
        let v = t.remove(&key).unwrap();
        let typo = format!("{}{}", &key[..2], &key[3..]);
        t.insert(typo.clone(), v);
        let Err(err) = Config::from_toml(&toml::to_string(&doc).unwrap()) else {
            panic!("[{path}] accepts the misspelt key {typo}");
        };
        let err = err.to_string();
        assert!(
            err.contains(&typo) && err.contains(&format!("did you mean `{key}`")),
            "[{path}] {typo}: {err}"
        );
    }
}

#[test]
fn the_printed_defaults_read_back_as_the_default_config() {
    let text = Config::defaults_toml();
    assert!(
        text.contains("[trace]") && text.contains("strands = 50000"),
        "{text}"
    );
    assert!(
        text.lines().any(|l| l.starts_with("# ")),
        "commented: {text}"
    );
    assert_eq!(Config::from_toml(&text).unwrap(), Config::default());
}

#[test]
fn the_output_table_is_read_and_checked() {
    use hairgen::config::{GroomFile, OutputOptions, StrandColor};
    let cfg = Config::from_toml(
        "[output]\nformats = [\"abc\", \"ply\"]\npoints_per_strand = 16\ntip_width_m = 2e-5\ncolor = \"none\"\n",
    )
    .unwrap();
    assert_eq!(cfg.output.formats, [GroomFile::Abc, GroomFile::Ply]);
    assert_eq!(cfg.output.points_per_strand, Some(16));
    assert_eq!(cfg.output.tip_width_m, 2e-5);
    assert_eq!(cfg.output.color, StrandColor::None);
    assert_eq!(cfg.output.tolerance_m, OutputOptions::default().tolerance_m);
    cfg.validate().unwrap();
    // Unknown keys and format names are errors naming them; out-of-range values name the key.
    let err = Config::from_toml("[output]\ntolerance = 1e-4\n")
        .unwrap_err()
        .to_string();
    assert!(err.contains("tolerance"), "{err}");
    let err = Config::from_toml("[output]\nformats = [\"fbx\"]\n")
        .unwrap_err()
        .to_string();
    assert!(err.contains("fbx") && err.contains("usda"), "{err}");
    for (toml, key) in [
        (
            "[output]\npoints_per_strand = 1\n",
            "output.points_per_strand",
        ),
        ("[output]\nformats = []\n", "output.formats"),
        ("[output]\nformats = [\"abc\", \"abc\"]\n", "output.formats"),
        (
            "[output]\nmin_points = 8\nmax_points = 4\n",
            "output.max_points",
        ),
        ("[output]\ntolerance_m = -1.0\n", "output.tolerance_m"),
        ("[output]\nturntable = 1\n", "output.turntable"),
        ("[output]\nturntable = 361\n", "output.turntable"),
    ] {
        let err = Config::from_toml(toml)
            .unwrap()
            .validate()
            .unwrap_err()
            .to_string();
        assert!(err.contains(key), "{toml}: {err}");
    }
    // A turntable: 0 (none, the default) or 2..=360 frames, from the file or the flag.
    assert_eq!(OutputOptions::default().turntable, 0);
    let cfg = Config::from_toml("[output]\nturntable = 36\n").unwrap();
    assert_eq!(cfg.output.turntable, 36);
    cfg.validate().unwrap();
    let mut o = hairgen::config::Overrides::default();
    o.turntable = Some(1);
    let err = o.apply(Config::default()).unwrap_err().to_string();
    assert!(err.contains("--turntable 1"), "{err}");
    o.turntable = Some(24);
    assert_eq!(o.apply(Config::default()).unwrap().output.turntable, 24);
    assert_eq!(
        GroomFile::parse("USDA").unwrap(),
        GroomFile::Usda,
        "names are case-insensitive"
    );
}

#[test]
fn the_curl_table_is_read_and_checked() {
    let d = Config::default();
    assert!(d.curl.enabled && !d.curl.classical_cues);
    assert_eq!((d.curl.period_m, d.curl.amplitude_m), (None, None));
    let cfg = Config::from_toml(
        "[curl]\nperiod_m = 0.018\namplitude_m = 0.006\n[curl.layer]\nsamples_per_turn = 16.0\n",
    )
    .unwrap();
    cfg.validate().unwrap();
    assert_eq!(cfg.curl.period_m, Some(0.018));
    assert_eq!(cfg.curl.layer.samples_per_turn, 16.0);
    for (text, key) in [
        ("[curl]\nperiod_m = 0.0\n", "curl.period_m"),
        ("[curl]\namplitude_m = 0.5\n", "curl.amplitude_m"),
        ("[curl.layer]\nsamples_per_turn = 1.0\n", "samples_per_turn"),
        ("[curl.estimate]\nmax_period_m = 0.001\n", "max_period_m"),
    ] {
        let e = Config::from_toml(text)
            .unwrap()
            .validate()
            .unwrap_err()
            .to_string();
        assert!(e.contains(key), "{text}: {e}");
    }
    let e = Config::from_toml("[curl]\nperiod = 0.01\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("period_m"), "{e}");
}

#[test]
fn angle_keys_end_in_deg_and_the_old_degrees_spelling_still_reads() {
    let cfg = Config::from_toml("[trace]\nmax_turn_deg = 50.0\nslide_deg = 20.0\n").unwrap();
    assert_eq!(cfg.trace.max_turn_deg, 50.0);
    assert_eq!(cfg.trace.slide_deg, 20.0);
    let old =
        Config::from_toml("[trace]\nmax_turn_degrees = 50.0\nslide_turn_degrees = 90.0\n").unwrap();
    assert_eq!(old.trace.max_turn_deg, 50.0);
    assert_eq!(old.trace.slide_turn_deg, 90.0);
    let defaults = Config::defaults_toml();
    assert!(defaults.contains("max_turn_deg ="), "{defaults}");
    assert!(!defaults.contains("_degrees ="), "{defaults}");
}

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
    let err = Config::from_toml("[trace]\nblend = \"orientd\"\n").unwrap_err();
    assert!(err.contains("blend"), "{err}");
    assert!(
        err.contains("`aligned`") && err.contains("`oriented`"),
        "{err}"
    );
    let err = Config::from_toml("[trace]\nblnd = \"oriented\"\n").unwrap_err();
    assert!(err.contains("blnd"), "{err}");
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
    let err = Config::from_toml("[output]\ntolerance = 1e-4\n").unwrap_err();
    assert!(err.contains("tolerance"), "{err}");
    let err = Config::from_toml("[output]\nformats = [\"fbx\"]\n").unwrap_err();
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
    ] {
        let err = Config::from_toml(toml).unwrap().validate().unwrap_err();
        assert!(err.contains(key), "{toml}: {err}");
    }
    assert_eq!(
        GroomFile::parse("USDA").unwrap(),
        GroomFile::Usda,
        "names are case-insensitive"
    );
}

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

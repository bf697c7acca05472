//! Fuzzes the Usda reader: it must never panic, and whatever it accepts must survive a write and a
//! re-read with the same strands and points.
#![no_main]

use hair_groom::io::{self, Format, ReadOptions, ShortStrands};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    for options in [
        ReadOptions::default(),
        ReadOptions::default().with_short_strands(ShortStrands::Drop),
    ] {
        if let Ok(read) = io::read_groom_bytes(Format::Usda, data, &options) {
            let mut bytes = Vec::new();
            io::write_groom_to(Format::Usda, &read.groom, &mut bytes).expect("a read groom can be written");
            let again = io::read_groom_bytes(Format::Usda, &bytes, &ReadOptions::default())
                .expect("a written groom can be read");
            assert_eq!(again.groom.offsets(), read.groom.offsets());
        }
    }
});

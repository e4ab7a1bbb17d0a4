//! The raw file-name parser (`NAME_XxYxZ_TYPE.raw`) must never panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(name) = std::str::from_utf8(data) {
        let _ = isocast::volume::raw::parse_name(std::path::Path::new(name));
    }
});

//! NRRD header parsing and payload decoding must never panic, whatever the bytes.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(header) = isocast::volume::nrrd::parse_header(data) {
        // Cap the claimed size so the fuzzer explores parsing, not allocation.
        let samples: u64 = header.dims.iter().map(|&d| u64::from(d)).product();
        if samples <= 1 << 20 {
            let _ = isocast::volume::nrrd::decode_payload("fuzz", &header, &data[header.data_offset.min(data.len())..]);
        }
    }
});

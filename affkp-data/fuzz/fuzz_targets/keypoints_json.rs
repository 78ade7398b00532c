//! Our `<id>_keypoints.json`: any input gives regions or a typed error.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(regions) = affkp_data::parse_keypoints_json(text, std::path::Path::new("fuzz.json")) {
        for r in regions {
            assert!(r.keypoints.is_finite(), "a parsed region has finite keypoints");
            assert!(r.instance > 0);
        }
    }
});

//! AffKp's `*_keypoint.txt`, `*_func_sym_flag.txt` and split files, and
//! lifting the parsed keypoints with a small depth image: any input gives
//! a value or a typed error, never a panic.
#![no_main]

use std::path::Path;

use affkp_core::{CameraIntrinsics, DepthImage};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let path = Path::new("fuzz.txt");
    let _ = affkp_data::parse_sym_flags(text, path);
    let _ = affkp_data::parse_affkp_split(text, path);
    let _ = affkp_data::parse_umd_split(text, path);
    let _ = affkp_data::parse_split(text, path);
    if let Ok(regions) = affkp_data::parse_keypoint_txt(text, path) {
        let cam = CameraIntrinsics::new(20.0, 20.0, 8.0, 6.0, 16, 12).expect("valid camera");
        let depth = DepthImage::from_vec(16, 12, (0..192).map(|i| (i % 5) as u16 * 300).collect()).expect("size");
        let _ = affkp_data::lift_keypoints(&regions, &depth, &cam, &[], 2, path);
    }
});

//! The label readers: UMD's `label.mat` (MAT-file level 5, compressed or
//! not) and 8-bit label PNGs. Any input gives a label image or a typed error.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = std::path::Path::new("fuzz.mat");
    let _ = affkp_data::parse_mat(data, path);
    if let Ok(label) = affkp_data::umd_label_from_mat(data, path) {
        assert!(label.as_array().iter().all(|&id| id <= 6), "UMD ids map to 0..=6");
    }
    // The PNG path goes through a file, as the readers take paths.
    if data.starts_with(b"\x89PNG") {
        let dir = std::env::temp_dir().join(format!("affkp-fuzz-{}", std::process::id()));
        let _ = std::fs::create_dir_all(&dir);
        let f = dir.join("label.png");
        if std::fs::write(&f, data).is_ok() {
            let _ = affkp_core::LabelImage::read_png(&f);
        }
    }
});

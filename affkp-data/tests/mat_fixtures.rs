//! MAT-files written by an independent implementation (SciPy 1.17's
//! `scipy.io.savemat`, level 5, with and without compression, with other
//! variables of non-numeric classes beside `gt_label`).

use std::path::Path;

use affkp_data::{parse_mat, read_umd_label};

/// UMD ids [[0 1 2 3] [4 5 6 7] [7 6 5 4]] in our ids (support 6 -> 0, 7 -> 6).
const OURS: [[u8; 4]; 3] = [[0, 1, 2, 3], [4, 5, 0, 6], [6, 0, 5, 4]];

fn fixture(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

#[test]
fn reads_scipy_files() {
    for name in ["scipy_uint8_compressed.mat", "scipy_mixed.mat"] {
        let label = read_umd_label(fixture(name)).unwrap();
        assert_eq!(label.as_array(), &ndarray::arr2(&OURS), "{name}");
    }
    let label = read_umd_label(fixture("scipy_double_plain.mat")).unwrap();
    assert_eq!(label.as_array(), &ndarray::arr2(&[[0u8, 1, 2], [4, 5, 0]]));
    // The mixed file's string, struct and cell are skipped, not errors.
    let bytes = std::fs::read(fixture("scipy_mixed.mat")).unwrap();
    let arrays = parse_mat(&bytes, Path::new("scipy_mixed.mat")).unwrap();
    let names: Vec<&str> = arrays.iter().map(|a| a.name.as_str()).collect();
    assert_eq!(names, ["gt_label"]);
    assert_eq!((arrays[0].class, &arrays[0].dims), (9, &vec![3, 4]));
}

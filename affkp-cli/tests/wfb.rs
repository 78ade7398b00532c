//! `affkp wfb` on .npy files written to a temporary directory.

use std::path::Path;
use std::process::{Command, Output};

use ndarray::{Array2, Array3, s};
use ndarray_npy::write_npy;

fn affkp(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_affkp"))
        .args(args)
        .output()
        .unwrap()
}

fn wfb(pred: &Path, gt: &Path) -> Output {
    affkp(&[
        "wfb",
        "--pred",
        pred.to_str().unwrap(),
        "--gt",
        gt.to_str().unwrap(),
    ])
}

fn stdout(o: &Output) -> String {
    assert!(
        o.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout.clone()).unwrap()
}

fn square(rows: usize, cols: usize) -> Array2<bool> {
    let mut gt = Array2::from_elem((rows, cols), false);
    gt.slice_mut(s![4..12, 5..15]).fill(true);
    gt
}

#[test]
fn prints_bare_numbers_for_every_accepted_dtype() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let gt = square(16, 20);
    write_npy(d.join("gt.npy"), &gt).unwrap();
    write_npy(d.join("gt_u8.npy"), &gt.mapv(|g| if g { 7u8 } else { 0 })).unwrap();
    write_npy(d.join("perfect.npy"), &gt.mapv(|g| g as u8 as f64)).unwrap();
    write_npy(d.join("perfect_f32.npy"), &gt.mapv(|g| g as u8 as f32)).unwrap();
    write_npy(
        d.join("perfect_u8.npy"),
        &gt.mapv(|g| if g { 255u8 } else { 0 }),
    )
    .unwrap();
    // Zero map, GT away from the border: the hand-computed score is 0.
    write_npy(d.join("zero.npy"), &Array2::<f64>::zeros((16, 20))).unwrap();
    for pred in ["perfect.npy", "perfect_f32.npy", "perfect_u8.npy"] {
        for g in ["gt.npy", "gt_u8.npy"] {
            assert_eq!(
                stdout(&wfb(&d.join(pred), &d.join(g))),
                "1\n",
                "{pred} vs {g}"
            );
        }
    }
    assert_eq!(stdout(&wfb(&d.join("zero.npy"), &d.join("gt.npy"))), "0\n");
    // A partial map gives a number strictly between 0 and 1, on one line.
    let half = Array2::from_shape_fn(
        (16, 20),
        |(r, c)| if gt[[r, c]] && c < 10 { 0.9 } else { 0.05 },
    );
    write_npy(d.join("half.npy"), &half).unwrap();
    let out = stdout(&wfb(&d.join("half.npy"), &d.join("gt.npy")));
    let q: f64 = out.trim().parse().unwrap();
    assert!(q > 0.1 && q < 0.9, "{q}");
    assert_eq!(out.lines().count(), 1);
}

#[test]
fn empty_gt_prints_none() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_npy(d.join("gt.npy"), &Array2::<u8>::zeros((8, 8))).unwrap();
    write_npy(d.join("p.npy"), &Array2::<f32>::from_elem((8, 8), 0.2)).unwrap();
    assert_eq!(stdout(&wfb(&d.join("p.npy"), &d.join("gt.npy"))), "none\n");
}

fn fails_with(o: &Output, needle: &str) {
    assert!(
        !o.status.success(),
        "expected failure, got {}",
        String::from_utf8_lossy(&o.stdout)
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains(needle), "stderr {err:?} lacks {needle:?}");
}

#[test]
fn bad_files_exit_non_zero_with_a_message() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_npy(d.join("gt.npy"), &square(16, 20)).unwrap();
    write_npy(d.join("small.npy"), &Array2::<f64>::zeros((16, 19))).unwrap();
    fails_with(
        &wfb(&d.join("small.npy"), &d.join("gt.npy")),
        "ground truth is (16, 20)",
    );
    write_npy(d.join("big.npy"), &Array2::<f64>::from_elem((16, 20), 1.5)).unwrap();
    fails_with(&wfb(&d.join("big.npy"), &d.join("gt.npy")), "not in [0, 1]");
    write_npy(d.join("i64.npy"), &Array2::<i64>::zeros((16, 20))).unwrap();
    fails_with(
        &wfb(&d.join("i64.npy"), &d.join("gt.npy")),
        "unsupported dtype",
    );
    fails_with(
        &wfb(&d.join("gt.npy"), &d.join("i64.npy")),
        "unsupported dtype",
    );
    write_npy(d.join("cube.npy"), &Array3::<f64>::zeros((2, 16, 20))).unwrap();
    fails_with(&wfb(&d.join("cube.npy"), &d.join("gt.npy")), "2-D");
    std::fs::write(d.join("junk.npy"), b"not an npy file").unwrap();
    fails_with(&wfb(&d.join("junk.npy"), &d.join("gt.npy")), "junk.npy");
    fails_with(
        &wfb(&d.join("missing.npy"), &d.join("gt.npy")),
        "cannot read",
    );
}

//! The `.npy` reader and the atomic writer on hostile and ordinary input.

use std::path::Path;

use affkp_core::{CoreError, NpyData, parse_npy, write_atomic};

fn npy(major: u8, dict: &str, data: &[u8]) -> Vec<u8> {
    let pre = if major == 1 { 10 } else { 12 };
    let mut h = dict.to_owned();
    while !(pre + h.len() + 1).is_multiple_of(64) {
        h.push(' ');
    }
    h.push('\n');
    let mut out = b"\x93NUMPY".to_vec();
    out.extend_from_slice(&[major, 0]);
    if major == 1 {
        out.extend_from_slice(&(h.len() as u16).to_le_bytes());
    } else {
        out.extend_from_slice(&(h.len() as u32).to_le_bytes());
    }
    out.extend_from_slice(h.as_bytes());
    out.extend_from_slice(data);
    out
}

fn reason(bytes: &[u8]) -> String {
    match parse_npy(bytes, Path::new("x.npy")) {
        Err(CoreError::Npy { reason, .. }) => reason,
        other => panic!("expected an Npy error, got {other:?}"),
    }
}

#[test]
fn reads_every_version_dtype_and_fortran_order() {
    let data: Vec<u8> = (0..6).flat_map(|i| (i as f32).to_le_bytes()).collect();
    for major in [1, 2, 3] {
        let f = npy(
            major,
            "{'descr': '<f4', 'fortran_order': True, 'shape': (2, 3), }",
            &data,
        );
        let a = parse_npy(&f, Path::new("x.npy")).unwrap();
        assert_eq!(a.shape, vec![2, 3]);
        // Column-major 0..6 read back in C order.
        assert_eq!(a.data, NpyData::F32(vec![0.0, 2.0, 4.0, 1.0, 3.0, 5.0]));
    }
    let f = npy(
        1,
        "{\"descr\": \"|b1\", \"shape\": (3,), \"fortran_order\": False}",
        &[0, 1, 2],
    );
    let a = parse_npy(&f, Path::new("x.npy")).unwrap();
    assert_eq!(a.data, NpyData::Bool(vec![false, true, true]));
    assert_eq!(a.to_i64().unwrap().as_slice().unwrap(), &[0, 1, 1]);
    let scalar = npy(
        1,
        "{'descr': '<i8', 'fortran_order': False, 'shape': (), }",
        &7i64.to_le_bytes(),
    );
    assert_eq!(
        parse_npy(&scalar, Path::new("x.npy")).unwrap().data,
        NpyData::I64(vec![7])
    );
}

#[test]
fn declared_sizes_are_checked_against_the_file() {
    let d = "{'descr': '<f8', 'fortran_order': False, 'shape': (1000000000000, 3), }";
    assert!(reason(&npy(1, d, &[0; 48])).contains("needs 24000000000000 bytes"));
    let d = "{'descr': '<f8', 'fortran_order': False, 'shape': (4294967296, 4294967296, 2), }";
    assert!(reason(&npy(1, d, &[0; 8])).contains("more than 2^64"));
    let mut v2 = b"\x93NUMPY\x02\x00\xff\xff\xff\xff{".to_vec();
    v2.extend_from_slice(&[b' '; 100]);
    assert!(reason(&v2).contains("exceeds the limit"));
    let mut short = npy(
        1,
        "{'descr': '<f8', 'fortran_order': False, 'shape': (1,), }",
        &[0; 8],
    );
    short.truncate(40);
    assert!(reason(&short).contains("only"));
    let d = "{'descr': '>f8', 'fortran_order': False, 'shape': (1,), }";
    assert!(reason(&npy(1, d, &[0; 8])).contains("not supported"));
    // A long malformed header is quoted briefly.
    let d = format!("{{'descr': '<f8', 'shape': ({}), }}", "1, ".repeat(5000));
    let r = reason(&npy(1, &d, &[]));
    assert!(r.len() < 200, "{r}");
    assert!(reason(b"not an npy file").contains("magic"));
}

#[test]
fn atomic_write_keeps_the_old_file_on_failure() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("out.bin");
    write_atomic(&p, |w| w.write_all(b"good")).unwrap();
    let e = write_atomic(&p, |w| {
        w.write_all(&[0; 100_000])?;
        Err(std::io::Error::other("disk full"))
    })
    .unwrap_err();
    assert!(e.to_string().contains("cannot write") && e.to_string().contains("out.bin"));
    assert_eq!(std::fs::read(&p).unwrap(), b"good");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    // A missing folder is a write error naming the file.
    let e = write_atomic(dir.path().join("no/such.bin"), |w| w.write_all(b"x")).unwrap_err();
    assert!(matches!(e, CoreError::Write { .. }), "{e}");
}

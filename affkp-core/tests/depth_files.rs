//! `DepthImage::read_scaled`: a D405-style 0.1 mm PNG, float metres and
//! integer units in `.npy` files all read as their millimetre twin.

use affkp_core::{CoreError, DepthImage};

/// A version-1 `.npy` file: `descr`, shape `[h, w]`, little-endian data.
fn npy(descr: &str, h: usize, w: usize, data: &[u8]) -> Vec<u8> {
    let mut head = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': ({h}, {w}), }}");
    while !(10 + head.len() + 1).is_multiple_of(64) {
        head.push(' ');
    }
    head.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend_from_slice(&(head.len() as u16).to_le_bytes());
    out.extend_from_slice(head.as_bytes());
    out.extend_from_slice(data);
    out
}

/// 4 x 3 millimetres with two holes.
fn twin() -> DepthImage {
    DepthImage::from_vec(
        4,
        3,
        vec![500, 0, 512, 730, 731, 0, 1000, 1999, 2500, 650, 651, 652],
    )
    .unwrap()
}

#[test]
fn every_depth_form_reads_as_its_millimetre_twin() {
    let dir = tempfile::tempdir().unwrap();
    let mm = twin();
    // 16-bit PNG, millimetres (default scale) and D405 tenths of a millimetre.
    let png = dir.path().join("mm.png");
    mm.write_png(&png).unwrap();
    assert_eq!(DepthImage::read_scaled(&png, None).unwrap(), mm);
    let tenths: Vec<u16> = mm.as_slice().iter().map(|&z| z * 10).collect();
    let d405 = dir.path().join("d405.png");
    DepthImage::from_vec(4, 3, tenths)
        .unwrap()
        .write_png(&d405)
        .unwrap();
    assert_eq!(DepthImage::read_scaled(&d405, Some(1e-4)).unwrap(), mm);
    // float32 metres (NaN = no depth), float64 metres, int32 millimetres.
    let f32s: Vec<u8> = mm
        .as_slice()
        .iter()
        .flat_map(|&z| {
            let m = if z == 0 {
                f32::NAN
            } else {
                f32::from(z) / 1000.0
            };
            m.to_le_bytes()
        })
        .collect();
    let f64s: Vec<u8> = mm
        .as_slice()
        .iter()
        .flat_map(|&z| (f64::from(z) / 1000.0).to_le_bytes())
        .collect();
    let i32s: Vec<u8> = mm
        .as_slice()
        .iter()
        .flat_map(|&z| i32::from(z).to_le_bytes())
        .collect();
    for (name, descr, data) in [
        ("f.npy", "<f4", f32s),
        ("d.npy", "<f8", f64s),
        ("i.npy", "<i4", i32s),
    ] {
        let p = dir.path().join(name);
        std::fs::write(&p, npy(descr, 3, 4, &data)).unwrap();
        assert_eq!(DepthImage::read_scaled(&p, None).unwrap(), mm, "{name}");
    }
    // Float millimetres with an explicit scale.
    let f_mm: Vec<u8> = mm
        .as_slice()
        .iter()
        .flat_map(|&z| f32::from(z).to_le_bytes())
        .collect();
    let p = dir.path().join("fmm.npy");
    std::fs::write(&p, npy("<f4", 3, 4, &f_mm)).unwrap();
    assert_eq!(DepthImage::read_scaled(&p, Some(1e-3)).unwrap(), mm);
}

#[test]
fn bad_depth_files_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("flat.npy");
    let mut head = "{'descr': '<f4', 'fortran_order': False, 'shape': (12,), }".to_owned();
    while !(10 + head.len() + 1).is_multiple_of(64) {
        head.push(' ');
    }
    head.push('\n');
    let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
    bytes.extend_from_slice(&(head.len() as u16).to_le_bytes());
    bytes.extend_from_slice(head.as_bytes());
    bytes.extend_from_slice(&[0u8; 48]);
    std::fs::write(&p, bytes).unwrap();
    match DepthImage::read_scaled(&p, None) {
        Err(CoreError::Npy { reason, .. }) => assert!(reason.contains("2-D"), "{reason}"),
        other => panic!("{other:?}"),
    }
    let b = dir.path().join("bytes.npy");
    std::fs::write(&b, npy("|u1", 1, 2, &[1, 2])).unwrap();
    match DepthImage::read_scaled(&b, None) {
        Err(CoreError::Npy { reason, .. }) => assert!(reason.contains("uint8"), "{reason}"),
        other => panic!("{other:?}"),
    }
    let f = dir.path().join("ok.npy");
    std::fs::write(&f, npy("<f4", 1, 1, &1.0f32.to_le_bytes())).unwrap();
    for s in [0.0, -1.0, f64::NAN, 2.0] {
        assert!(matches!(
            DepthImage::read_scaled(&f, Some(s)),
            Err(CoreError::OutOfRange { .. })
        ));
    }
    // Beyond 65.535 m is out of range, not a silent wrap.
    std::fs::write(&f, npy("<f4", 1, 1, &70.0f32.to_le_bytes())).unwrap();
    assert!(DepthImage::read_scaled(&f, None).is_err());
    assert!(DepthImage::read_scaled(dir.path().join("missing.png"), None).is_err());
}

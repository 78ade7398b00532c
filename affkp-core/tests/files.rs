//! File input and output: PLY round trips (checked with an independent
//! reader written here), PNG / JPEG images, camera JSON, and bad files.

use affkp_core::{
    CameraIntrinsics, CloudConfig, CoreError, DepthImage, LabelImage, PlyFormat, PointCloud,
    RgbImage,
};
use nalgebra::{Point3, Vector3};

fn sample_cloud() -> PointCloud {
    let pts: Vec<_> = (0..57)
        .map(|i| Point3::new(i as f64 * 0.01, -(i as f64) * 0.002, 0.5 + i as f64 * 1e-3))
        .collect();
    let normals: Vec<_> = (0..57)
        .map(|i| Vector3::new((i as f64).sin(), (i as f64).cos(), -1.0).normalize())
        .collect();
    let colors: Vec<_> = (0..57)
        .map(|i| [i as u8, (255 - i) as u8, (i * 3) as u8])
        .collect();
    PointCloud::new(pts)
        .with_normals(normals)
        .unwrap()
        .with_colors(colors)
        .unwrap()
}

/// A minimal independent PLY parser for our own files: header words, then
/// 6 f32 + 3 u8 per vertex in binary, or whitespace-separated text.
fn parse_independently(bytes: &[u8]) -> (Vec<[f32; 6]>, Vec<[u8; 3]>) {
    let end = bytes
        .windows(11)
        .position(|w| w == b"end_header\n")
        .unwrap()
        + 11;
    let header = std::str::from_utf8(&bytes[..end]).unwrap();
    let n: usize = header
        .lines()
        .find_map(|l| l.strip_prefix("element vertex "))
        .unwrap()
        .parse()
        .unwrap();
    let props: Vec<&str> = header
        .lines()
        .filter(|l| l.starts_with("property"))
        .collect();
    assert_eq!(
        props,
        [
            "property float x",
            "property float y",
            "property float z",
            "property float nx",
            "property float ny",
            "property float nz",
            "property uchar red",
            "property uchar green",
            "property uchar blue"
        ]
    );
    let body = &bytes[end..];
    let mut f = Vec::new();
    let mut c = Vec::new();
    if header.contains("format ascii 1.0") {
        for line in std::str::from_utf8(body).unwrap().lines() {
            let w: Vec<&str> = line.split(' ').collect();
            let mut v = [0f32; 6];
            for k in 0..6 {
                v[k] = w[k].parse().unwrap();
            }
            f.push(v);
            c.push([
                w[6].parse().unwrap(),
                w[7].parse().unwrap(),
                w[8].parse().unwrap(),
            ]);
        }
    } else {
        assert!(header.contains("format binary_little_endian 1.0"));
        assert_eq!(body.len(), n * 27);
        for rec in body.chunks(27) {
            let mut v = [0f32; 6];
            for k in 0..6 {
                v[k] = f32::from_le_bytes(rec[4 * k..4 * k + 4].try_into().unwrap());
            }
            f.push(v);
            c.push([rec[24], rec[25], rec[26]]);
        }
    }
    assert_eq!(f.len(), n);
    (f, c)
}

#[test]
fn ply_round_trips_in_both_formats() {
    let dir = tempfile::tempdir().unwrap();
    let cloud = sample_cloud();
    for format in [PlyFormat::Ascii, PlyFormat::BinaryLittleEndian] {
        let path = dir.path().join(format!("{format:?}.ply"));
        cloud.write_ply(&path, format).unwrap();
        let (vals, cols) = parse_independently(&std::fs::read(&path).unwrap());
        for (i, v) in vals.iter().enumerate() {
            let p = cloud.points()[i];
            let n = cloud.normals().unwrap()[i];
            let expected = [p.x, p.y, p.z, n.x, n.y, n.z].map(|x| x as f32);
            assert_eq!(*v, expected, "vertex {i}");
            assert_eq!(cols[i], cloud.colors().unwrap()[i]);
        }
        let back = PointCloud::read_ply(&path).unwrap();
        assert_eq!(back.len(), cloud.len());
        for i in 0..cloud.len() {
            assert!((back.points()[i] - cloud.points()[i]).norm() < 1e-6);
            assert!((back.normals().unwrap()[i] - cloud.normals().unwrap()[i]).norm() < 1e-6);
        }
        assert_eq!(back.colors(), cloud.colors());
    }
}

#[test]
fn bad_ply_files_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cut.ply");
    sample_cloud()
        .write_ply(&path, PlyFormat::BinaryLittleEndian)
        .unwrap();
    let bytes = std::fs::read(&path).unwrap();
    std::fs::write(&path, &bytes[..bytes.len() - 10]).unwrap();
    let err = PointCloud::read_ply(&path).unwrap_err();
    assert!(
        matches!(&err, CoreError::Ply(m) if m.contains("truncated")),
        "{err}"
    );
    std::fs::write(&path, b"not a ply file\n").unwrap();
    assert!(matches!(
        PointCloud::read_ply(&path),
        Err(CoreError::Ply(_))
    ));
    std::fs::write(
        &path,
        b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1\n",
    )
    .unwrap();
    assert!(matches!(PointCloud::read_ply(&path), Err(CoreError::Ply(m)) if m.contains("x, y, z")));
    assert!(matches!(
        PointCloud::read_ply(dir.path().join("missing.ply")),
        Err(CoreError::Io { .. })
    ));
}

#[test]
fn images_round_trip_and_bad_files_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let depth = DepthImage::from_vec(5, 3, (0..15).map(|i| i * 4000).collect()).unwrap();
    let p = dir.path().join("d.png");
    depth.write_png(&p).unwrap();
    assert_eq!(DepthImage::read_png(&p).unwrap(), depth);

    let rgb = RgbImage::from_vec(5, 3, (0..45).map(|i| (i * 5) as u8).collect()).unwrap();
    let p_rgb = dir.path().join("c.png");
    rgb.write(&p_rgb).unwrap();
    assert_eq!(RgbImage::read(&p_rgb).unwrap(), rgb);
    let p_jpg = dir.path().join("c.jpg");
    rgb.write(&p_jpg).unwrap();
    assert_eq!(RgbImage::read(&p_jpg).unwrap().size(), (5, 3));

    let labels = LabelImage::from_array(ndarray::Array2::from_shape_fn((3, 4), |(r, c)| {
        (r + c) as u8
    }));
    let p_lab = dir.path().join("l.png");
    labels.write_png(&p_lab).unwrap();
    assert_eq!(LabelImage::read_png(&p_lab).unwrap(), labels);
    assert!(labels.check_affordance_ids().is_ok());
    let bad = LabelImage::from_array(ndarray::Array2::from_elem((2, 2), 9u8));
    assert!(matches!(
        bad.check_affordance_ids(),
        Err(CoreError::UnknownAffordanceId(9))
    ));

    // An 8-bit image is not a depth image.
    let err = DepthImage::read_png(&p_rgb).unwrap_err();
    assert!(
        matches!(&err, CoreError::Image { path, .. } if path == &p_rgb),
        "{err}"
    );
    // Missing and corrupt files name the file.
    let missing = dir.path().join("nope.png");
    assert!(
        matches!(DepthImage::read_png(&missing), Err(CoreError::Io { path, .. }) if path == missing)
    );
    let corrupt = dir.path().join("corrupt.png");
    std::fs::write(&corrupt, b"\x89PNG\r\n\x1a\nbroken").unwrap();
    assert!(matches!(
        RgbImage::read(&corrupt),
        Err(CoreError::Image { .. })
    ));
}

#[test]
fn camera_json_files() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("camera.json");
    let cam = CameraIntrinsics::umd_kinect();
    cam.write_json_file(&p).unwrap();
    assert_eq!(CameraIntrinsics::from_json_file(&p).unwrap(), cam);
    std::fs::write(&p, r#"{"fx": 570.3, "fy": 570.3, "cx": 320.0}"#).unwrap();
    assert!(matches!(
        CameraIntrinsics::from_json_file(&p),
        Err(CoreError::Json { .. })
    ));
    std::fs::write(
        &p,
        r#"{"fx": -1, "fy": 570.3, "cx": 320.0, "cy": 240, "width": 640, "height": 480}"#,
    )
    .unwrap();
    let err = CameraIntrinsics::from_json_file(&p).unwrap_err();
    assert!(err.to_string().contains("fx"), "{err}");
}

#[test]
fn cloud_from_files_end_to_end() {
    let dir = tempfile::tempdir().unwrap();
    let cam = CameraIntrinsics::new(50.0, 50.0, 16.0, 12.0, 32, 24).unwrap();
    let depth = DepthImage::from_vec(32, 24, vec![750; 32 * 24]).unwrap();
    depth.write_png(dir.path().join("depth.png")).unwrap();
    let depth = DepthImage::read_png(dir.path().join("depth.png")).unwrap();
    let cfg = CloudConfig {
        num_points: Some(450),
        ..CloudConfig::default()
    };
    let cloud = PointCloud::from_depth(&depth, None, &cam, &cfg).unwrap();
    let p = dir.path().join("cloud.ply");
    cloud.write_ply(&p, PlyFormat::Ascii).unwrap();
    assert_eq!(PointCloud::read_ply(&p).unwrap().len(), 450);
}

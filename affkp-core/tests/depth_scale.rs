//! A depth image in other units than millimetres gives the same cloud as
//! its millimetre twin.

use affkp_core::{CameraIntrinsics, CloudConfig, DepthImage, PointCloud};

#[test]
fn a_d405_depth_image_gives_the_same_cloud_as_its_millimetre_twin() {
    let (w, h) = (64, 48);
    let camera = CameraIntrinsics::new(60.0, 61.0, 31.5, 24.2, w as u32, h as u32).unwrap();
    // A slanted plane with holes, in millimetres.
    let mm: Vec<u16> = (0..w * h)
        .map(|i| {
            let (u, v) = (i % w, i / w);
            if (u * 7 + v * 3) % 11 == 0 {
                0
            } else {
                (400 + 3 * u + 2 * v) as u16
            }
        })
        .collect();
    // The D405 writes 0.1 mm units; a float tool writes metres.
    let d405: Vec<u16> = mm.iter().map(|&z| z * 10).collect();
    let metres: Vec<f32> = mm
        .iter()
        .map(|&z| {
            if z == 0 {
                f32::NAN
            } else {
                f32::from(z) / 1000.0
            }
        })
        .collect();
    let twin = DepthImage::from_vec(w, h, mm).unwrap();
    let config = CloudConfig {
        num_points: Some(1000),
        seed: 3,
        ..CloudConfig::default()
    };
    let expected = PointCloud::from_depth(&twin, None, &camera, &config).unwrap();
    for depth in [
        DepthImage::from_scaled(w, h, &d405, 1e-4).unwrap(),
        DepthImage::from_scaled(w, h, twin.as_slice(), 1e-3).unwrap(),
        DepthImage::from_metres(w, h, &metres).unwrap(),
    ] {
        assert_eq!(depth, twin);
        let cloud = PointCloud::from_depth(&depth, None, &camera, &config).unwrap();
        assert_eq!(cloud.points(), expected.points());
        assert_eq!(cloud.pixels(), expected.pixels());
    }
    // Bad scales and depths beyond the millimetre range are errors.
    assert!(DepthImage::from_scaled(w, h, &d405, 0.0).is_err());
    assert!(DepthImage::from_scaled(w, h, &d405, f64::NAN).is_err());
    assert!(DepthImage::from_scaled(1, 1, &[65535], 0.01).is_err());
    assert!(DepthImage::from_scaled(2, 2, &[1, 2, 3], 1e-3).is_err());
}

//! Point-cloud sampling from depth images, and its error cases.

use std::collections::HashSet;

use affkp_core::{
    CameraIntrinsics, CloudConfig, CoreError, DepthImage, NormalConfig, PointCloud, RgbImage,
};

fn small_cam() -> CameraIntrinsics {
    CameraIntrinsics::new(80.0, 80.0, 20.0, 15.0, 40, 30).unwrap()
}

/// A 40x30 depth image whose valid pixels form a known set: depth 0 on a
/// checkerboard of holes and 3000 mm (beyond the 2 m maximum) in one row.
fn holey_depth() -> (DepthImage, HashSet<(u32, u32)>) {
    let (w, h) = (40usize, 30usize);
    let mut d = vec![0u16; w * h];
    let mut valid = HashSet::new();
    for v in 0..h {
        for u in 0..w {
            let z = if (u + v) % 3 == 0 {
                0
            } else if v == 10 {
                3000
            } else {
                600 + (u + 2 * v) as u16
            };
            d[v * w + u] = z;
            if z != 0 && z <= 2000 {
                valid.insert((u as u32, v as u32));
            }
        }
    }
    (DepthImage::from_vec(w, h, d).unwrap(), valid)
}

fn config(n: Option<usize>, seed: u64) -> CloudConfig {
    CloudConfig {
        num_points: n,
        min_valid: 10,
        seed,
        ..CloudConfig::default()
    }
}

#[test]
fn sampling_is_deterministic_per_seed_and_picks_valid_pixels_only() {
    let cam = small_cam();
    let (depth, valid) = holey_depth();
    let a = PointCloud::from_depth(&depth, None, &cam, &config(Some(300), 42)).unwrap();
    let b = PointCloud::from_depth(&depth, None, &cam, &config(Some(300), 42)).unwrap();
    let c = PointCloud::from_depth(&depth, None, &cam, &config(Some(300), 43)).unwrap();
    assert_eq!(a, b);
    assert_ne!(a.pixels(), c.pixels());

    let px = a.pixels().unwrap();
    assert_eq!(px.len(), 300);
    let unique: HashSet<_> = px.iter().map(|p| (p[0], p[1])).collect();
    assert_eq!(unique.len(), 300, "sampling must be without replacement");
    for (i, p) in px.iter().enumerate() {
        assert!(valid.contains(&(p[0], p[1])), "invalid pixel {p:?} sampled");
        // The point is the back-projection of its pixel at its depth.
        let z = f64::from(depth.get(p[0] as usize, p[1] as usize).unwrap()) / 1000.0;
        let expected = cam.backproject(f64::from(p[0]), f64::from(p[1]), z);
        assert!((a.points()[i] - expected).norm() < 1e-12);
    }
    // Raster order, as PVN3D keeps its chosen pixels.
    assert!(
        px.windows(2)
            .all(|w| (w[0][1], w[0][0]) < (w[1][1], w[1][0]))
    );
}

#[test]
fn all_valid_pixels_when_no_count_is_given() {
    let cam = small_cam();
    let (depth, valid) = holey_depth();
    let cloud = PointCloud::from_depth(&depth, None, &cam, &config(None, 0)).unwrap();
    assert_eq!(cloud.len(), valid.len());
}

#[test]
fn too_few_valid_pixels_wrap_pad() {
    let cam = small_cam();
    let (depth, valid) = holey_depth();
    let n = valid.len() * 2 + 7;
    let cloud = PointCloud::from_depth(&depth, None, &cam, &config(Some(n), 0)).unwrap();
    assert_eq!(cloud.len(), n);
    let px = cloud.pixels().unwrap();
    let m = valid.len();
    for i in m..n {
        assert_eq!(px[i], px[i - m], "wrap padding repeats in order");
    }
    let first: HashSet<_> = px[..m].iter().map(|p| (p[0], p[1])).collect();
    assert_eq!(first, valid);
}

#[test]
fn below_minimum_is_an_error() {
    let cam = small_cam();
    let mut d = vec![0u16; 40 * 30];
    for z in d.iter_mut().take(399) {
        *z = 700;
    }
    let depth = DepthImage::from_vec(40, 30, d).unwrap();
    let err = PointCloud::from_depth(&depth, None, &cam, &CloudConfig::default()).unwrap_err();
    assert!(matches!(
        err,
        CoreError::TooFewValidPixels {
            valid: 399,
            required: 400
        }
    ));
    let empty = DepthImage::from_vec(40, 30, vec![0; 1200]).unwrap();
    let cfg = CloudConfig {
        min_valid: 0,
        ..CloudConfig::default()
    };
    let err = PointCloud::from_depth(&empty, None, &cam, &cfg).unwrap_err();
    assert!(matches!(err, CoreError::EmptyCloud));
}

#[test]
fn size_and_config_errors() {
    let cam = small_cam();
    let depth = DepthImage::from_vec(41, 30, vec![500; 41 * 30]).unwrap();
    let err = PointCloud::from_depth(&depth, None, &cam, &CloudConfig::default()).unwrap_err();
    assert!(matches!(
        err,
        CoreError::SizeMismatch {
            what: "depth image",
            actual: (41, 30),
            expected: (40, 30)
        }
    ));
    let depth = DepthImage::from_vec(40, 30, vec![500; 1200]).unwrap();
    let rgb = RgbImage::from_vec(40, 29, vec![0; 40 * 29 * 3]).unwrap();
    let err =
        PointCloud::from_depth(&depth, Some(&rgb), &cam, &CloudConfig::default()).unwrap_err();
    assert!(matches!(
        err,
        CoreError::SizeMismatch {
            what: "RGB image",
            ..
        }
    ));

    let mut bad_cam = cam;
    bad_cam.fy = f64::NAN;
    let err = PointCloud::from_depth(&depth, None, &bad_cam, &CloudConfig::default()).unwrap_err();
    assert!(matches!(
        err,
        CoreError::InvalidIntrinsic { name: "fy", .. }
    ));

    let cfg = CloudConfig {
        num_points: Some(0),
        ..CloudConfig::default()
    };
    assert!(matches!(
        PointCloud::from_depth(&depth, None, &cam, &cfg),
        Err(CoreError::InvalidConfig(_))
    ));
    let cfg = CloudConfig {
        normals: Some(NormalConfig {
            kernel_px: 0,
            ..NormalConfig::default()
        }),
        ..CloudConfig::default()
    };
    assert!(matches!(
        PointCloud::from_depth(&depth, None, &cam, &cfg),
        Err(CoreError::InvalidConfig(_))
    ));

    assert!(matches!(
        DepthImage::from_vec(4, 4, vec![0; 15]),
        Err(CoreError::LengthMismatch {
            actual: 15,
            expected: 16,
            ..
        })
    ));
    assert!(matches!(
        RgbImage::from_vec(2, 2, vec![0; 11]),
        Err(CoreError::LengthMismatch { .. })
    ));
    let cloud = PointCloud::new(vec![nalgebra::Point3::origin(); 3]);
    assert!(matches!(
        cloud.with_colors(vec![[0; 3]; 2]),
        Err(CoreError::LengthMismatch {
            what: "colours",
            actual: 2,
            expected: 3
        })
    ));
}

#[test]
fn colours_follow_pixels() {
    let cam = small_cam();
    let (depth, _) = holey_depth();
    let mut rgb = vec![0u8; 40 * 30 * 3];
    for v in 0..30 {
        for u in 0..40 {
            let i = (v * 40 + u) * 3;
            rgb[i] = u as u8;
            rgb[i + 1] = v as u8;
            rgb[i + 2] = 200;
        }
    }
    let rgb = RgbImage::from_vec(40, 30, rgb).unwrap();
    let cloud = PointCloud::from_depth(&depth, Some(&rgb), &cam, &config(Some(100), 1)).unwrap();
    for (c, p) in cloud.colors().unwrap().iter().zip(cloud.pixels().unwrap()) {
        assert_eq!(*c, [p[0] as u8, p[1] as u8, 200]);
    }
    let arr = cloud.points_array();
    assert_eq!(arr.shape(), &[100, 3]);
    assert_eq!(arr[[5, 2]], cloud.points()[5].z);
}

#[test]
fn chosen_pixels_give_the_same_points_normals_and_colours_as_sampling_them() {
    let cam = small_cam();
    let (depth, valid) = holey_depth();
    let rgb =
        RgbImage::from_vec(40, 30, (0..40 * 30 * 3).map(|i| (i % 251) as u8).collect()).unwrap();
    let cfg = config(Some(200), 7);
    let sampled = PointCloud::from_depth(&depth, Some(&rgb), &cam, &cfg).unwrap();
    let raster: Vec<u32> = sampled
        .pixels()
        .unwrap()
        .iter()
        .map(|p| p[1] * 40 + p[0])
        .collect();
    let chosen = PointCloud::from_depth_pixels(&depth, Some(&rgb), &cam, &cfg, &raster).unwrap();
    assert_eq!(chosen, sampled);
    // Any order, with repeats: each point is its own pixel's back-projection.
    let (u, v) = *valid.iter().next().unwrap();
    let k = v * 40 + u;
    let twice =
        PointCloud::from_depth_pixels(&depth, None, &cam, &cfg, &[k, raster[3], k]).unwrap();
    assert_eq!(
        twice.pixels().unwrap(),
        &[[u, v], sampled.pixels().unwrap()[3], [u, v]]
    );
    let z = f64::from(depth.as_slice()[k as usize]) / 1000.0;
    let want = cam.backproject(f64::from(u), f64::from(v), z);
    assert!((twice.points()[0] - want).norm() < 1e-12);
    assert_eq!(twice.points()[1], sampled.points()[3]);
}

#[test]
fn chosen_pixels_outside_the_image_or_without_depth_are_named() {
    let cam = small_cam();
    let (depth, _) = holey_depth();
    let cfg = config(None, 0);
    let hole = 0u32; // (0, 0): (u + v) % 3 == 0, depth 0
    let far = 10 * 40 + 1; // row 10: 3000 mm, beyond the 2 m maximum
    for (pixels, needle) in [
        (
            vec![41, 40 * 30],
            "pixel 1 (raster index 1200) lies outside",
        ),
        (
            vec![hole],
            "pixel 0 (raster index 0) has no valid depth (0 mm)",
        ),
        (vec![41, far], "has no valid depth (3000 mm)"),
    ] {
        let e = PointCloud::from_depth_pixels(&depth, None, &cam, &cfg, &pixels).unwrap_err();
        assert!(matches!(e, CoreError::InvalidConfig(_)), "{e}");
        assert!(e.to_string().contains(needle), "{e}");
    }
    assert!(matches!(
        PointCloud::from_depth_pixels(&depth, None, &cam, &cfg, &[]),
        Err(CoreError::EmptyCloud)
    ));
}

//! `width_across_axis`: a handle's width from its visible surface points,
//! against handles of known diameter sampled as a camera sees them, and
//! its refusals.

use affkp_frames::{MIN_WIDTH_POINTS, width_across_axis};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use proptest::prelude::*;

/// The half of a cylinder (axis x, `diameter` across, `length` long) that a
/// camera looking down -z sees, sampled on a regular grid of the image
/// plane (as depth pixels are): `nx` x `ny` points, then moved by `pose`.
fn seen_handle(
    diameter: f64,
    length: f64,
    nx: usize,
    ny: usize,
    pose: &Isometry3<f64>,
) -> Vec<Point3<f64>> {
    let r = diameter / 2.0;
    let mut points = Vec::new();
    for i in 0..nx {
        for j in 0..ny {
            let x = length * (i as f64 + 0.5) / nx as f64;
            let y = -r + diameter * (j as f64 + 0.5) / ny as f64;
            let z = (r * r - y * y).max(0.0).sqrt();
            points.push(pose * Point3::new(x, y, z));
        }
    }
    points
}

#[test]
fn a_handle_seen_from_above_measures_its_diameter() {
    for (d, len) in [(0.008, 0.12), (0.01, 0.1), (0.02, 0.11), (0.032, 0.13)] {
        let w = width_across_axis(&seen_handle(d, len, 40, 8, &Isometry3::identity())).unwrap();
        assert!((w - d).abs() < 0.05 * d, "diameter {d}: measured {w}");
    }
}

#[test]
fn points_the_segmentation_bled_onto_do_not_widen_it() {
    // 5 % of the points scattered 3 cm to one side (the table beside the
    // handle): the 5th..95th percentile range ignores them.
    let mut points = seen_handle(0.01, 0.12, 40, 8, &Isometry3::identity());
    let n = points.len() / 20;
    for k in 0..n {
        points.push(Point3::new(0.12 * k as f64 / n as f64, 0.03, 0.0));
    }
    let w = width_across_axis(&points).unwrap();
    assert!((w - 0.01).abs() < 0.0015, "{w}");
}

#[test]
fn too_few_or_round_points_have_no_width() {
    let handle = seen_handle(0.01, 0.12, 40, 8, &Isometry3::identity());
    assert!(width_across_axis(&handle[..MIN_WIDTH_POINTS - 1]).is_none());
    assert!(width_across_axis(&[]).is_none());
    // A disc of points (a mug's loop from above, a blob): no axis.
    let disc: Vec<Point3<f64>> = (0..200)
        .map(|k| {
            let (a, r) = (
                k as f64 * 2.399_963,
                0.03 * ((k as f64 + 0.5) / 200.0).sqrt(),
            );
            Point3::new(r * a.cos(), r * a.sin(), 0.0)
        })
        .collect();
    assert!(width_across_axis(&disc).is_none());
    // Non-finite points are ignored, not propagated.
    let mut with_nan = handle.clone();
    with_nan.push(Point3::new(f64::NAN, 0.0, 0.0));
    with_nan.push(Point3::new(0.0, f64::INFINITY, 0.0));
    assert_eq!(width_across_axis(&with_nan), width_across_axis(&handle));
    // All points in one place: no spread, no axis.
    assert!(width_across_axis(&vec![Point3::new(0.1, 0.2, 0.3); 50]).is_none());
}

proptest! {
    #[test]
    fn a_rigid_motion_does_not_change_the_width(
        d in 0.006f64..0.033, len in 0.1f64..0.2,
        axis in (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0), angle in -3.1f64..3.1,
        t in (-1.0f64..1.0, -1.0f64..1.0, 0.2f64..2.0),
    ) {
        let axis = Vector3::new(axis.0, axis.1, axis.2);
        prop_assume!(axis.norm() > 0.1);
        let pose = Isometry3::from_parts(
            Translation3::new(t.0, t.1, t.2),
            UnitQuaternion::from_scaled_axis(axis.normalize() * angle),
        );
        let here = width_across_axis(&seen_handle(d, len, 30, 8, &Isometry3::identity())).unwrap();
        let there = width_across_axis(&seen_handle(d, len, 30, 8, &pose)).unwrap();
        prop_assert!((here - there).abs() < 1e-9 + 1e-6 * here, "{here} vs {there}");
        prop_assert!((here - d).abs() < 0.05 * d, "diameter {d}: measured {here}");
    }
}

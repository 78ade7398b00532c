//! Every degenerate case returns its typed error, naming the keypoints;
//! the tolerance is configurable.

use affkp_core::Symmetry;
use affkp_core::{Affordance, Keypoints};
use affkp_frames::{
    Axis, FrameError, FrameTolerance, MAX_COORDINATE_M, Preference, frame_from, frame_from_with,
    preferred_frame,
};
use nalgebra::{Point3, Vector3};

/// A well-formed quadruplet: both pairs long and mutually orthogonal.
fn good() -> [Point3<f64>; 4] {
    [
        Point3::new(-0.05, 0.0, 0.5),
        Point3::new(0.05, 0.0, 0.5),
        Point3::new(0.0, -0.02, 0.5),
        Point3::new(0.0, 0.02, 0.5),
    ]
}

/// A keypoint pair, 1-based.
type Pair = (usize, usize);

/// (affordance, task-axis pair, Gram-Schmidt pair), from the rules.
const RULES: [(Affordance, Pair, Pair); 6] = [
    (Affordance::Grasp, (3, 4), (1, 2)),
    (Affordance::Cut, (1, 2), (3, 4)),
    (Affordance::Scoop, (3, 4), (1, 2)),
    (Affordance::Contain, (3, 4), (1, 2)),
    (Affordance::Pound, (1, 2), (3, 4)),
    (Affordance::WrapGrasp, (1, 2), (3, 4)),
];

#[test]
fn the_well_formed_quadruplet_has_every_frame() {
    for (a, _, _) in RULES {
        frame_from(a, &Keypoints::new(good())).unwrap();
    }
}

#[test]
fn background_has_no_frame() {
    assert_eq!(
        frame_from(Affordance::Background, &Keypoints::new(good())),
        Err(FrameError::NoFrameRule {
            affordance: Affordance::Background
        })
    );
}

#[test]
fn coincident_task_pair() {
    for (a, (i, j), _) in RULES {
        let mut p = good();
        p[j - 1] = p[i - 1] + Vector3::new(0.0, 0.0, 0.0004);
        match frame_from(a, &Keypoints::new(p)) {
            Err(FrameError::CoincidentKeypoints {
                first,
                second,
                distance_m,
                min_m,
            }) => {
                assert_eq!((first, second), (i, j), "{a}");
                assert!((distance_m - 0.0004).abs() < 1e-12);
                assert_eq!(min_m, 1e-3);
            }
            other => panic!("{a}: expected CoincidentKeypoints, got {other:?}"),
        }
    }
}

#[test]
fn coincident_gram_schmidt_pair() {
    for (a, _, (i, j)) in RULES {
        let mut p = good();
        p[j - 1] = p[i - 1];
        match frame_from(a, &Keypoints::new(p)) {
            Err(FrameError::CoincidentKeypoints {
                first,
                second,
                distance_m,
                ..
            }) => {
                assert_eq!((first, second), (i, j), "{a}");
                assert_eq!(distance_m, 0.0);
            }
            other => panic!("{a}: expected CoincidentKeypoints, got {other:?}"),
        }
    }
}

#[test]
fn all_four_coincident_names_the_task_pair() {
    for (a, (i, j), _) in RULES {
        let p = [Point3::new(0.1, 0.2, 0.7); 4];
        assert!(matches!(
            frame_from(a, &Keypoints::new(p)),
            Err(FrameError::CoincidentKeypoints { first, second, .. }) if (first, second) == (i, j)
        ));
    }
}

#[test]
fn gram_schmidt_pair_parallel_or_antiparallel_to_the_task_axis() {
    for (a, (ti, tj), (i, j)) in RULES {
        for sign in [1.0, -1.0] {
            let mut p = good();
            let task = p[tj - 1] - p[ti - 1];
            // Put the second pair on a line parallel to the task axis,
            // 2.5 times as long, 0.3 degrees off.
            let off = task.cross(&Vector3::z()).normalize()
                * task.norm()
                * 2.5
                * 0.3f64.to_radians().tan();
            p[j - 1] = p[i - 1] + sign * task * 2.5 + off;
            match frame_from(a, &Keypoints::new(p)) {
                Err(FrameError::ParallelToAxis {
                    first,
                    second,
                    axis,
                    angle_rad,
                    min_rad,
                }) => {
                    assert_eq!((first, second, axis), (i, j, Axis::Y), "{a}");
                    assert!(
                        (angle_rad - 0.3f64.to_radians()).abs() < 1e-9,
                        "{a}: {angle_rad}"
                    );
                    assert!((min_rad - 1f64.to_radians()).abs() < 1e-15);
                }
                other => panic!("{a} sign {sign}: expected ParallelToAxis, got {other:?}"),
            }
        }
    }
}

#[test]
fn non_finite_coordinates_are_named() {
    for (a, _, _) in RULES {
        for j in 0..4 {
            for (c, name) in ['x', 'y', 'z'].into_iter().enumerate() {
                for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                    let mut p = good();
                    p[j][c] = bad;
                    match frame_from(a, &Keypoints::new(p)) {
                        Err(FrameError::NonFiniteKeypoint {
                            keypoint,
                            coordinate,
                            value,
                        }) => {
                            assert_eq!((keypoint, coordinate), (j + 1, name));
                            assert!(
                                value.is_nan() == bad.is_nan() && (bad.is_nan() || value == bad)
                            );
                        }
                        other => panic!("{a} kp{} {name}: got {other:?}", j + 1),
                    }
                }
            }
        }
    }
}

#[test]
fn out_of_range_coordinates_are_named() {
    let mut p = good();
    p[2].z = 2.0 * MAX_COORDINATE_M;
    assert!(matches!(
        frame_from(Affordance::Grasp, &Keypoints::new(p)),
        Err(FrameError::KeypointOutOfRange {
            keypoint: 3,
            coordinate: 'z',
            ..
        })
    ));
    // Just inside the range is fine.
    let mut p = good();
    for q in &mut p {
        q.x += MAX_COORDINATE_M - 1.0;
    }
    frame_from(Affordance::Grasp, &Keypoints::new(p)).unwrap();
}

#[test]
fn separation_tolerance_is_configurable() {
    // kp3, kp4 2 mm apart: fine by default (1 mm), degenerate at 5 mm.
    let mut p = good();
    p[2] = Point3::new(0.0, -0.001, 0.5);
    p[3] = Point3::new(0.0, 0.001, 0.5);
    let kp = Keypoints::new(p);
    frame_from(Affordance::Grasp, &kp).unwrap();
    let strict = FrameTolerance {
        min_separation_m: 0.005,
        ..FrameTolerance::default()
    };
    assert!(matches!(
        frame_from_with(Affordance::Grasp, &kp, &strict),
        Err(FrameError::CoincidentKeypoints { first: 3, second: 4, min_m, .. }) if min_m == 0.005
    ));
    // At exactly the tolerance the pair is degenerate ("not farther apart").
    let exact = FrameTolerance {
        min_separation_m: 0.1,
        ..FrameTolerance::default()
    };
    assert!(matches!(
        frame_from_with(Affordance::Cut, &Keypoints::new(good()), &exact),
        Err(FrameError::CoincidentKeypoints {
            first: 1,
            second: 2,
            ..
        })
    ));
}

#[test]
fn angle_tolerance_is_configurable() {
    // Grasp: kp1 -> kp2 is 3 degrees from the task axis kp3 -> kp4 (y).
    let t = 3f64.to_radians();
    let mut p = good();
    p[0] = Point3::new(0.0, 0.0, 0.5);
    p[1] = Point3::new(0.1 * t.sin(), 0.1 * t.cos(), 0.5);
    let kp = Keypoints::new(p);
    let f = frame_from(Affordance::Grasp, &kp).unwrap();
    assert!((f.x_axis().into_inner() - Vector3::x()).norm() < 1e-12);
    let strict = FrameTolerance {
        min_angle_rad: 5f64.to_radians(),
        ..FrameTolerance::default()
    };
    match frame_from_with(Affordance::Grasp, &kp, &strict) {
        Err(FrameError::ParallelToAxis {
            first: 1,
            second: 2,
            angle_rad,
            ..
        }) => assert!((angle_rad - t).abs() < 1e-9),
        other => panic!("expected ParallelToAxis, got {other:?}"),
    }
    // A zero tolerance still rejects an exactly parallel pair.
    let zero = FrameTolerance {
        min_separation_m: 0.0,
        min_angle_rad: 0.0,
    };
    let mut p = good();
    p[1] = Point3::new(-0.05, 0.04, 0.5);
    assert!(matches!(
        frame_from_with(Affordance::Grasp, &Keypoints::new(p), &zero),
        Err(FrameError::ParallelToAxis {
            first: 1,
            second: 2,
            ..
        })
    ));
}

#[test]
fn invalid_tolerance_and_preference() {
    let bad = FrameTolerance {
        min_separation_m: -0.001,
        ..FrameTolerance::default()
    };
    assert!(matches!(
        frame_from_with(Affordance::Grasp, &Keypoints::new(good()), &bad),
        Err(FrameError::InvalidParameter {
            name: "min_separation_m",
            ..
        })
    ));
    let kp = Keypoints::new(good());
    for pref in [
        Preference::AlongDirection(Vector3::zeros()),
        Preference::AlongDirection(Vector3::new(f64::NAN, 0.0, 1.0)),
        Preference::TowardPoint(Point3::new(0.0, f64::INFINITY, 0.0)),
    ] {
        assert!(matches!(
            preferred_frame(
                Affordance::Grasp,
                &kp,
                Symmetry::Swap34,
                &pref,
                &FrameTolerance::default()
            ),
            Err(FrameError::InvalidParameter { .. })
        ));
    }
    // Degenerate keypoints stay an error under every ordering.
    let mut p = good();
    p[3] = p[2];
    assert!(matches!(
        preferred_frame(
            Affordance::Contain,
            &Keypoints::new(p),
            Symmetry::Both,
            &Preference::default(),
            &FrameTolerance::default()
        ),
        Err(FrameError::CoincidentKeypoints {
            first: 3,
            second: 4,
            ..
        })
    ));
}

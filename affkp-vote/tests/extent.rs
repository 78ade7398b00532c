//! `refine_extents` and `VoteConfig::extent`: keypoint pairs moved to the
//! region's extent along their axes, against hand-computed cases and a
//! brute-force reference.

use affkp_core::{Affordance, Keypoints, Region};
use affkp_vote::{ExtentRefinement, PointClasses, VoteConfig, VoteError, refine_extents, vote};
use nalgebra::{Point3, Vector3};
use ndarray::{Array2, Array3};
use proptest::prelude::*;

fn cloud(points: &[[f64; 3]]) -> Array2<f64> {
    Array2::from_shape_fn((points.len(), 3), |(i, a)| points[i][a])
}

/// A blade in the plane z = 0.5: 21 x 7 points, x in [0, 0.1] (along),
/// y in [-0.015, 0.015] (across), 5 mm apart in both.
fn blade() -> Vec<[f64; 3]> {
    let mut p = Vec::new();
    for i in 0..21 {
        for k in 0..7 {
            p.push([i as f64 * 0.005, -0.015 + k as f64 * 0.005, 0.5]);
        }
    }
    p
}

/// A handle on the line y = 0, z = 0.5: 101 points from x = 0 to 0.1 m.
fn handle() -> Vec<[f64; 3]> {
    (0..101).map(|i| [i as f64 * 0.001, 0.0, 0.5]).collect()
}

fn region(affordance: Affordance, kp: [[f64; 3]; 4], members: usize) -> Region {
    Region::new(
        affordance,
        Keypoints::from_arrays(kp),
        (0..members).collect(),
        1.0,
    )
}

fn close(a: Point3<f64>, b: [f64; 3]) -> bool {
    (a - Point3::from(b)).norm() < 1e-12
}

#[test]
fn a_short_pair_moves_to_the_quantiles_of_the_members_on_its_line() {
    // 101 handle points from x = 0 to 0.1; the voted ends at 0.02 / 0.08.
    let pts = handle();
    let kp = [
        [0.02, 0.0, 0.5],
        [0.08, 0.0, 0.5],
        [0.05, -0.01, 0.5],
        [0.05, 0.01, 0.5],
    ];
    let config = ExtentRefinement {
        pairs: [true, false],
        quantile: 0.1,
        ..ExtentRefinement::default()
    };
    let mut regions = vec![region(Affordance::Grasp, kp, 101)];
    refine_extents(&mut regions, cloud(&pts).view(), &config).unwrap();
    // floor(0.1 * 101) = 10: the 11th smallest (x = 0.010) and the 11th
    // largest (x = 0.090).
    let k = regions[0].keypoints.0;
    assert!(close(k[0], [0.010, 0.0, 0.5]), "{:?}", k[0]);
    assert!(close(k[1], [0.090, 0.0, 0.5]), "{:?}", k[1]);
    // kp3 / kp4 are not refined.
    assert!(close(k[2], kp[2]) && close(k[3], kp[3]));

    // Half strength: half way from the vote to the extent.
    let mut regions = vec![region(Affordance::Grasp, kp, 101)];
    let half = ExtentRefinement {
        strength: 0.5,
        ..config.clone()
    };
    refine_extents(&mut regions, cloud(&pts).view(), &half).unwrap();
    assert!(close(regions[0].keypoints.0[0], [0.015, 0.0, 0.5]));
    assert!(close(regions[0].keypoints.0[1], [0.085, 0.0, 0.5]));
}

#[test]
fn members_off_the_line_and_other_classes_are_left_out() {
    // The handle from 0 to 0.1, and 5 more members at x = 0.2, 3 cm off
    // the line: outside a cylinder of 0.25 * 6 cm = 1.5 cm, inside one of
    // 0.6 * 6 cm = 3.6 cm.
    let mut pts = handle();
    pts.extend((0..5).map(|_| [0.2, 0.03, 0.5]));
    let kp = [
        [0.02, 0.0, 0.5],
        [0.08, 0.0, 0.5],
        [0.05, -0.01, 0.5],
        [0.05, 0.01, 0.5],
    ];
    let narrow = ExtentRefinement {
        pairs: [true, false],
        quantile: 0.0,
        ..ExtentRefinement::default()
    };
    let mut regions = vec![region(Affordance::Grasp, kp, 106)];
    refine_extents(&mut regions, cloud(&pts).view(), &narrow).unwrap();
    assert!(close(regions[0].keypoints.0[1], [0.1, 0.0, 0.5]));
    let wide = ExtentRefinement {
        radius_share: 0.6,
        ..narrow.clone()
    };
    let mut regions = vec![region(Affordance::Grasp, kp, 106)];
    refine_extents(&mut regions, cloud(&pts).view(), &wide).unwrap();
    assert!(close(regions[0].keypoints.0[1], [0.2, 0.0, 0.5]));

    // A class the refinement does not name keeps its vote.
    let only_cut = ExtentRefinement {
        affordances: vec![Affordance::Cut],
        ..narrow
    };
    let mut regions = vec![region(Affordance::Grasp, kp, 106)];
    refine_extents(&mut regions, cloud(&pts).view(), &only_cut).unwrap();
    assert_eq!(regions[0].keypoints, Keypoints::from_arrays(kp));
}

#[test]
fn across_takes_a_collapsed_pair_across_the_other_in_the_regions_plane() {
    // Spine and edge voted 4 mm apart along the blade (the side unknown):
    // their own direction is x, the blade's length. Across kp3 -> kp4 (x)
    // in the plane z = 0.5 the axis is y, signed like the vote (+0.8 mm).
    let pts = blade();
    let kp = [
        [0.048, -0.0005, 0.5],
        [0.052, 0.0003, 0.5],
        [0.005, 0.0, 0.5],
        [0.095, 0.0, 0.5],
    ];
    let config = ExtentRefinement {
        pairs: [true, false],
        quantile: 0.0,
        min_radius_m: 0.003,
        across: true,
        ..ExtentRefinement::default()
    };
    let mut regions = vec![region(Affordance::Cut, kp, pts.len())];
    refine_extents(&mut regions, cloud(&pts).view(), &config).unwrap();
    let k = regions[0].keypoints.0;
    // The midpoint (0.05, -0.0001): the column x = 0.05 lies within 3 mm
    // of the line, y from -0.015 to 0.015; each keypoint moves along y only.
    assert!(close(k[0], [0.048, -0.015, 0.5]), "{:?}", k[0]);
    assert!(close(k[1], [0.052, 0.015, 0.5]), "{:?}", k[1]);

    // Along the voted direction the same pair would run to the blade's
    // ends instead: the reason for `across`.
    let mut regions = vec![region(Affordance::Cut, kp, pts.len())];
    let along = ExtentRefinement {
        across: false,
        ..config.clone()
    };
    refine_extents(&mut regions, cloud(&pts).view(), &along).unwrap();
    assert!(regions[0].keypoints.0[0].x < 0.01 && regions[0].keypoints.0[1].x > 0.09);

    // Voted the other way round, the axis turns with the vote.
    let swapped = [kp[1], kp[0], kp[2], kp[3]];
    let mut regions = vec![region(Affordance::Cut, swapped, pts.len())];
    refine_extents(&mut regions, cloud(&pts).view(), &config).unwrap();
    assert!((regions[0].keypoints.0[0].y - 0.015).abs() < 1e-12);
    assert!((regions[0].keypoints.0[1].y + 0.015).abs() < 1e-12);
}

#[test]
fn principal_takes_a_collapsed_pair_along_the_members_long_axis() {
    // A hammer's head seen from above: the blade's grid, 0.1 m along x and
    // 0.03 m across. The back and face were voted 6 mm apart and askew
    // (mostly across, +x a little): their own direction crosses the head.
    // The members' principal axis is x, signed like the vote.
    let pts = blade();
    let kp = [
        [0.049, -0.003, 0.5],
        [0.051, 0.003, 0.5],
        [0.05, -0.012, 0.5],
        [0.05, 0.012, 0.5],
    ];
    let config = ExtentRefinement {
        pairs: [true, false],
        quantile: 0.0,
        radius_share: 0.0,
        min_radius_m: 0.02,
        principal: true,
        ..ExtentRefinement::default()
    };
    let mut regions = vec![region(Affordance::Pound, kp, pts.len())];
    refine_extents(&mut regions, cloud(&pts).view(), &config).unwrap();
    let k = regions[0].keypoints.0;
    // The midpoint (0.05, 0): every member lies within 2 cm of the line
    // y = 0 (|y| <= 1.5 cm), x from 0 to 0.1; each keypoint moves along x
    // only, keeping its y.
    assert!(close(k[0], [0.0, -0.003, 0.5]), "{:?}", k[0]);
    assert!(close(k[1], [0.1, 0.003, 0.5]), "{:?}", k[1]);
    assert!(close(k[2], kp[2]) && close(k[3], kp[3]));

    // Along the voted direction the pair would stay across the head,
    // within its 3 cm width.
    let mut regions = vec![region(Affordance::Pound, kp, pts.len())];
    let along = ExtentRefinement {
        principal: false,
        ..config.clone()
    };
    refine_extents(&mut regions, cloud(&pts).view(), &along).unwrap();
    let k = regions[0].keypoints.0;
    assert!((k[1] - k[0]).norm() < 0.045, "{:?}", k);

    // Voted the other way round, the axis turns with the vote.
    let swapped = [kp[1], kp[0], kp[2], kp[3]];
    let mut regions = vec![region(Affordance::Pound, swapped, pts.len())];
    refine_extents(&mut regions, cloud(&pts).view(), &config).unwrap();
    assert!(regions[0].keypoints.0[0].x.abs() > 0.1 - 1e-12);
    assert!(regions[0].keypoints.0[1].x.abs() < 1e-12);

    // One axis per refinement.
    let both = ExtentRefinement {
        across: true,
        ..config
    };
    let err = refine_extents(&mut regions, cloud(&pts).view(), &both).unwrap_err();
    assert!(
        matches!(
            err,
            VoteError::InvalidConfig {
                field: "extent.principal",
                ..
            }
        ),
        "{err}"
    );
}

#[test]
fn centring_moves_a_pair_to_the_middle_of_the_other() {
    // A handle's contact points voted 2 cm toward its junction: the
    // convention puts them at the middle of kp1 -> kp2 (x = 0.05).
    let pts = handle();
    let kp = [
        [0.0, 0.0, 0.5],
        [0.1, 0.0, 0.5],
        [0.07, -0.01, 0.5],
        [0.07, 0.01, 0.5],
    ];
    for (centring, x) in [(1.0, 0.05), (0.5, 0.06), (0.0, 0.07)] {
        let config = ExtentRefinement {
            pairs: [false, true],
            strength: 0.0,
            centring,
            radius_share: 1.0,
            ..ExtentRefinement::default()
        };
        let mut regions = vec![region(Affordance::Grasp, kp, 101)];
        refine_extents(&mut regions, cloud(&pts).view(), &config).unwrap();
        let k = regions[0].keypoints.0;
        assert!(close(k[2], [x, -0.01, 0.5]), "{centring}: {:?}", k[2]);
        assert!(close(k[3], [x, 0.01, 0.5]), "{centring}: {:?}", k[3]);
        assert!(close(k[0], kp[0]) && close(k[1], kp[1]));
    }
    // The extent move comes first, then the centring: a pair of the
    // blade's spine and edge voted 1 cm toward the tip and collapsed.
    let pts = blade();
    let kp = [
        [0.06, -0.002, 0.5],
        [0.06, 0.002, 0.5],
        [0.0, 0.0, 0.5],
        [0.1, 0.0, 0.5],
    ];
    let config = ExtentRefinement {
        pairs: [true, false],
        quantile: 0.0,
        min_radius_m: 0.003,
        across: true,
        centring: 1.0,
        ..ExtentRefinement::default()
    };
    let mut regions = vec![region(Affordance::Cut, kp, pts.len())];
    refine_extents(&mut regions, cloud(&pts).view(), &config).unwrap();
    let k = regions[0].keypoints.0;
    assert!(close(k[0], [0.05, -0.015, 0.5]), "{:?}", k[0]);
    assert!(close(k[1], [0.05, 0.015, 0.5]), "{:?}", k[1]);
}

#[test]
fn degenerate_pairs_and_sparse_cylinders_are_left_as_voted() {
    let pts = blade();
    // Coincident kp1 and kp2, along their own (undefined) direction.
    let kp = [
        [0.05, 0.0, 0.5],
        [0.05, 0.0, 0.5],
        [0.0, 0.0, 0.5],
        [0.1, 0.0, 0.5],
    ];
    let mut regions = vec![region(Affordance::Cut, kp, pts.len())];
    refine_extents(
        &mut regions,
        cloud(&pts).view(),
        &ExtentRefinement {
            pairs: [true, false],
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(regions[0].keypoints, Keypoints::from_arrays(kp));
    // A cylinder holding fewer than `min_points` members.
    let mut regions = vec![region(Affordance::Cut, kp, pts.len())];
    let sparse = ExtentRefinement {
        pairs: [false, true],
        min_points: 1000,
        ..Default::default()
    };
    refine_extents(&mut regions, cloud(&pts).view(), &sparse).unwrap();
    assert_eq!(regions[0].keypoints, Keypoints::from_arrays(kp));
    // Across with under three members: no plane.
    let mut regions = vec![region(Affordance::Cut, kp, 2)];
    let across = ExtentRefinement {
        across: true,
        min_points: 1,
        ..Default::default()
    };
    refine_extents(&mut regions, cloud(&pts).view(), &across).unwrap();
    assert_eq!(regions[0].keypoints, Keypoints::from_arrays(kp));
    // Non-finite members are ignored, not spread into the keypoints.
    let mut pts = blade();
    pts[3] = [f64::NAN, 0.0, 0.5];
    pts[4] = [f64::INFINITY, 0.0, 0.5];
    let mut regions = vec![region(Affordance::Cut, kp, pts.len())];
    refine_extents(
        &mut regions,
        cloud(&pts).view(),
        &ExtentRefinement {
            pairs: [false, true],
            ..Default::default()
        },
    )
    .unwrap();
    assert!(
        regions[0]
            .keypoints
            .0
            .iter()
            .all(|k| k.coords.iter().all(|v| v.is_finite()))
    );
}

#[test]
fn bad_input_is_an_error_naming_it() {
    let pts = blade();
    let kp = [
        [0.0, 0.0, 0.5],
        [0.1, 0.0, 0.5],
        [0.05, -0.01, 0.5],
        [0.05, 0.01, 0.5],
    ];
    let mut regions = vec![region(Affordance::Grasp, kp, pts.len() + 1)];
    let err = refine_extents(
        &mut regions,
        cloud(&pts).view(),
        &ExtentRefinement::default(),
    )
    .unwrap_err();
    assert!(
        matches!(
            err,
            VoteError::ShapeMismatch {
                what: "region members",
                ..
            }
        ),
        "{err}"
    );
    let flat = Array2::<f64>::zeros((5, 2));
    let err = refine_extents(&mut regions, flat.view(), &ExtentRefinement::default()).unwrap_err();
    assert!(
        matches!(err, VoteError::ShapeMismatch { what: "points", .. }),
        "{err}"
    );
    for (bad, field) in [
        (
            ExtentRefinement {
                quantile: 0.5,
                ..Default::default()
            },
            "extent.quantile",
        ),
        (
            ExtentRefinement {
                quantile: f64::NAN,
                ..Default::default()
            },
            "extent.quantile",
        ),
        (
            ExtentRefinement {
                strength: 1.5,
                ..Default::default()
            },
            "extent.strength",
        ),
        (
            ExtentRefinement {
                radius_share: f64::INFINITY,
                ..Default::default()
            },
            "extent.radius_share",
        ),
        (
            ExtentRefinement {
                min_radius_m: -1.0,
                ..Default::default()
            },
            "extent.min_radius_m",
        ),
        (
            ExtentRefinement {
                centring: -0.1,
                ..Default::default()
            },
            "extent.centring",
        ),
    ] {
        let err = bad.validate().unwrap_err();
        assert!(
            matches!(err, VoteError::InvalidConfig { field: f, .. } if f == field),
            "{err}"
        );
        let config = VoteConfig {
            extent: vec![bad],
            ..VoteConfig::default()
        };
        assert!(config.validate().is_err());
    }
}

#[test]
fn vote_config_reads_a_list_of_refinements() {
    let c: VoteConfig = serde_json::from_str(
        r#"{"extent": [{"affordances": ["cut"], "pairs": [true, false], "across": true}, {}]}"#,
    )
    .unwrap();
    assert_eq!(c.extent.len(), 2);
    assert_eq!(c.extent[0].affordances, vec![Affordance::Cut]);
    assert!(c.extent[0].across && !c.extent[1].across);
    assert_eq!(c.extent[1], ExtentRefinement::default());
    assert!(VoteConfig::default().extent.is_empty());
    assert!(serde_json::from_str::<VoteConfig>(r#"{"extent": [{"quantiles": 0.1}]}"#).is_err());
    let back: VoteConfig = serde_json::from_str(&serde_json::to_string(&c).unwrap()).unwrap();
    assert_eq!(back, c);
}

#[test]
fn vote_refines_its_regions_as_refine_extents_does() {
    // The blade's points all vote spine and edge 2 mm either side of the
    // middle, and the blade's ends 1 cm short.
    let pts = blade();
    let n = pts.len();
    let kp = [
        [0.05, -0.002, 0.5],
        [0.05, 0.002, 0.5],
        [0.01, 0.0, 0.5],
        [0.09, 0.0, 0.5],
    ];
    let points = cloud(&pts);
    let offsets = Array3::from_shape_fn((n, 4, 3), |(i, j, a)| kp[j][a] - points[[i, a]]);
    let labels = vec![Affordance::Cut.index() as u8; n];
    let extent = vec![
        ExtentRefinement {
            pairs: [true, false],
            across: true,
            quantile: 0.0,
            min_radius_m: 0.003,
            ..Default::default()
        },
        ExtentRefinement {
            pairs: [false, true],
            quantile: 0.0,
            ..Default::default()
        },
    ];
    let plain = VoteConfig {
        min_points: 10,
        ..VoteConfig::default()
    };
    let refined = VoteConfig {
        extent: extent.clone(),
        ..plain.clone()
    };
    let mut expected = vote(
        points.view(),
        PointClasses::Labels(&labels),
        offsets.view(),
        &plain,
    )
    .unwrap();
    for e in &extent {
        refine_extents(&mut expected, points.view(), e).unwrap();
    }
    let got = vote(
        points.view(),
        PointClasses::Labels(&labels),
        offsets.view(),
        &refined,
    )
    .unwrap();
    assert_eq!(got, expected);
    let k = got[0].keypoints.0;
    assert!(
        (k[0].y + 0.015).abs() < 1e-9 && (k[1].y - 0.015).abs() < 1e-9,
        "{k:?}"
    );
    assert!(k[2].x.abs() < 1e-9 && (k[3].x - 0.1).abs() < 1e-9, "{k:?}");
    // Without member indices kept, the refinement still sees them.
    let dropped = VoteConfig {
        keep_members: false,
        ..refined
    };
    let got2 = vote(
        points.view(),
        PointClasses::Labels(&labels),
        offsets.view(),
        &dropped,
    )
    .unwrap();
    assert_eq!(got2[0].keypoints, got[0].keypoints);
    assert!(got2[0].members.is_empty());
}

fn arb_case() -> impl Strategy<Value = (Vec<[f64; 3]>, [[f64; 3]; 4], ExtentRefinement)> {
    let pt = || prop::array::uniform3(-0.1f64..0.1);
    (
        prop::collection::vec(pt(), 3..80),
        prop::array::uniform4(pt()),
        0.0f64..0.49,
        0.0f64..1.5,
        0.0f64..0.05,
        0.0f64..=1.0,
        0u8..3,
        any::<[bool; 2]>(),
    )
        .prop_map(
            |(pts, kp, quantile, radius_share, min_radius_m, strength, axis, pairs)| {
                let config = ExtentRefinement {
                    quantile,
                    radius_share,
                    min_radius_m,
                    strength,
                    across: axis == 1,
                    principal: axis == 2,
                    pairs,
                    min_points: 1,
                    ..ExtentRefinement::default()
                };
                (pts, kp, config)
            },
        )
}

proptest! {
    /// Along the voted axis, with strength 1: each refined keypoint lies
    /// where a brute-force sort of the cylinder's members puts the
    /// quantile, at its old distance from the line; unrefined pairs stay.
    #[test]
    fn voted_axis_matches_a_brute_force_quantile((pts, kp, config) in arb_case()) {
        let config = ExtentRefinement { across: false, principal: false, strength: 1.0, ..config };
        let mut regions = vec![region(Affordance::Scoop, kp, pts.len())];
        refine_extents(&mut regions, cloud(&pts).view(), &config).unwrap();
        let k = regions[0].keypoints.0;
        for p in 0..2 {
            let (a, b) = (Point3::from(kp[2 * p]), Point3::from(kp[2 * p + 1]));
            let len = (b - a).norm();
            let u = (b - a) / len;
            let m = nalgebra::center(&a, &b);
            let r = (len * config.radius_share).max(config.min_radius_m);
            // The implementation's cylinder test, so that no member on
            // its boundary is read two ways; the sort is the reference.
            let mut ts: Vec<f64> = pts.iter().map(|x| Point3::from(*x) - m)
                .filter(|v| v.norm_squared() - v.dot(&u).powi(2) <= r * r)
                .map(|v| v.dot(&u)).collect();
            ts.sort_by(f64::total_cmp);
            if !config.pairs[p] || len <= 1e-9 || ts.is_empty() {
                prop_assert!((k[2 * p] - a).norm() < 1e-12 && (k[2 * p + 1] - b).norm() < 1e-12);
                continue;
            }
            let q = ((config.quantile * ts.len() as f64).floor() as usize).min(ts.len() - 1);
            let (lo, hi) = (ts[q], ts[ts.len() - 1 - q]);
            prop_assert!(((k[2 * p] - m).dot(&u) - lo).abs() < 1e-9, "lo {} vs {}", (k[2 * p] - m).dot(&u), lo);
            prop_assert!(((k[2 * p + 1] - m).dot(&u) - hi).abs() < 1e-9);
            // Moved along u only.
            prop_assert!((k[2 * p] - a).cross(&u).norm() < 1e-9);
            prop_assert!((k[2 * p + 1] - b).cross(&u).norm() < 1e-9);
        }
    }

    /// With `principal`, a moved keypoint moves along the members' direction
    /// of greatest spread: no unit direction (the coordinate axes, the
    /// vote's own, random ones) has a larger variance of the members.
    #[test]
    fn principal_moves_along_the_direction_of_greatest_spread(
        (pts, kp, config) in arb_case(),
        dirs in prop::collection::vec(prop::array::uniform3(-1.0f64..1.0), 8),
    ) {
        let config = ExtentRefinement { across: false, principal: true, ..config };
        let mut regions = vec![region(Affordance::Pound, kp, pts.len())];
        refine_extents(&mut regions, cloud(&pts).view(), &config).unwrap();
        let n = pts.len() as f64;
        let mean = pts.iter().map(|x| Vector3::from(*x)).sum::<Vector3<f64>>() / n;
        let var = |u: &Vector3<f64>| pts.iter().map(|x| (Vector3::from(*x) - mean).dot(u).powi(2)).sum::<f64>() / n;
        let mut probes: Vec<Vector3<f64>> = dirs.iter().map(|d| Vector3::from(*d)).collect();
        probes.extend([Vector3::x(), Vector3::y(), Vector3::z()]);
        for p in 0..2 {
            probes.push(Point3::from(kp[2 * p + 1]) - Point3::from(kp[2 * p]));
        }
        for (after, before) in regions[0].keypoints.0.iter().zip(kp) {
            let moved: Vector3<f64> = after - Point3::from(before);
            if moved.norm() < 1e-9 {
                continue;
            }
            let u = moved.normalize();
            for d in probes.iter().filter_map(|d| d.try_normalize(1e-6)) {
                prop_assert!(var(&u) >= var(&d) - 1e-12, "{} < {}", var(&u), var(&d));
            }
        }
    }

    /// Any axis: strength 0 changes nothing; any strength keeps every
    /// keypoint finite and moves each along one line, by at most its
    /// strength's share of the way.
    #[test]
    fn strength_scales_the_move((pts, kp, config) in arb_case()) {
        let run = |strength: f64| {
            let mut regions = vec![region(Affordance::Pound, kp, pts.len())];
            refine_extents(&mut regions, cloud(&pts).view(), &ExtentRefinement { strength, ..config.clone() }).unwrap();
            regions[0].keypoints.0
        };
        let none = run(0.0);
        let full = run(1.0);
        let part = run(config.strength);
        for j in 0..4 {
            prop_assert!((none[j] - Point3::from(kp[j])).norm() < 1e-12);
            prop_assert!(part[j].coords.iter().all(|v| v.is_finite()));
            let whole: Vector3<f64> = full[j] - Point3::from(kp[j]);
            let share: Vector3<f64> = part[j] - Point3::from(kp[j]);
            prop_assert!((share - whole * config.strength).norm() < 1e-9);
        }
    }
}

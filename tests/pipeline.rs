//! The crates together: a synthetic scene (affkp-data) through the cloud
//! (affkp-core), voting (affkp-vote), metrics (affkp-metrics), frames
//! (affkp-frames) and a Franka task (affkp-franka).
//!
//! No trained network exists yet, so the network's output is stood in for by
//! the ground truth: each point's true label and its true offsets plus
//! seeded Gaussian noise of 3 mm. What is checked is that the crates fit and
//! that each stage keeps what the previous one found.

use affkp::data::{ExampleConfig, Scene, SceneConfig, ToolCategory, training_example};
use affkp::frames::frame_from;
use affkp::franka::{Joints, PlanConfig, Q_READY, Robot, Task, parse_frames, plan_task};
use affkp::metrics::{GtImage, GtRegion, PckRule, PredImage, evaluate_keypoints};
use affkp::nalgebra::{Isometry3, Translation3, Vector3};
use affkp::ndarray::{Array2, Array3};
use affkp::vote::{PointClasses, VoteConfig, vote};
use affkp::{Affordance, Region};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

/// A normal deviate (Box-Muller).
fn gaussian(rng: &mut StdRng, sigma: f64) -> f64 {
    let u1: f64 = rng.random::<f64>().max(f64::MIN_POSITIVE);
    let u2: f64 = rng.random();
    sigma * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Visible pixels of a region that is sure to be sampled densely enough.
const WELL_SEEN_PX: usize = 1000;

struct Run {
    scene: Scene,
    gt: Vec<affkp::data::GtRegion>,
    regions: Vec<Region>,
}

fn run(categories: &[ToolCategory], tools: usize, seed: u64) -> Run {
    let config = SceneConfig {
        categories: categories.to_vec(),
        min_tools: tools,
        max_tools: tools,
        ..SceneConfig::default()
    };
    let scene = Scene::random(&config, seed).unwrap();
    let sample = scene.render(&config.noise, seed);
    let ex = training_example(&sample, &ExampleConfig::default(), seed).unwrap();
    let n = ex.points.nrows();
    let points: Array2<f64> = ex.points.mapv(f64::from);
    let mut rng = StdRng::seed_from_u64(seed);
    let offsets: Array3<f64> = Array3::from_shape_fn((n, 4, 3), |(i, j, k)| {
        let o = f64::from(ex.offsets[[i, j, k]]);
        if ex.region[i] >= 0 {
            o + gaussian(&mut rng, 0.003)
        } else {
            o
        }
    });
    let labels: Vec<u8> = ex.labels.to_vec();
    let regions = vote(
        points.view(),
        PointClasses::Labels(&labels),
        offsets.view(),
        &VoteConfig::default(),
    )
    .unwrap();
    Run {
        scene,
        gt: ex.sample.regions.clone(),
        regions,
    }
}

#[test]
fn voting_recovers_the_keypoints_of_well_seen_regions() {
    let cats = [
        ToolCategory::Knife,
        ToolCategory::Mug,
        ToolCategory::Bowl,
        ToolCategory::Hammer,
        ToolCategory::Spoon,
    ];
    let mut gt_images = Vec::new();
    let mut pred_images = Vec::new();
    let mut well_seen = 0;
    for seed in 0..3 {
        let r = run(&cats, 3, seed);
        for g in &r.gt {
            // A region seen by at least 1,000 pixels (about 40 of the 12,288
            // sampled points) must be found, each keypoint within 1 cm of the
            // truth.
            if g.points < WELL_SEEN_PX {
                continue;
            }
            well_seen += 1;
            let best = r
                .regions
                .iter()
                .filter(|p| p.affordance == g.affordance)
                .map(|p| p.keypoints.mean_distance(&g.keypoints))
                .fold(f64::INFINITY, f64::min);
            assert!(
                best < 0.01,
                "seed {seed}: {} region off by {best} m",
                g.affordance
            );
        }
        gt_images.push(GtImage {
            name: format!("scene{seed}"),
            regions: r
                .gt
                .iter()
                .filter(|g| g.points >= WELL_SEEN_PX)
                .map(|g| GtRegion {
                    affordance: g.affordance,
                    keypoints: g.keypoints,
                    symmetry: g.symmetry,
                })
                .collect(),
        });
        pred_images.push(PredImage {
            name: format!("scene{seed}"),
            regions: r.regions.clone(),
        });
    }
    assert!(well_seen >= 5, "only {well_seen} well-seen regions");
    let eval = evaluate_keypoints(&gt_images, &pred_images).unwrap();
    for a in Affordance::FOREGROUND {
        if let Some(c) = eval.class(a)
            && c.matched() + c.missed() > 0
        {
            assert_eq!(c.missed(), 0, "{a}: a well-seen region was missed");
            assert_eq!(c.pck(0.3, PckRule::Mean), Some(1.0), "{a}");
        }
    }
}

#[test]
fn voted_regions_become_frames_and_a_wrap_grasp_plan() {
    let robot = Robot::panda();
    // The robot base stands 0.5 m behind the table point the camera looks at.
    let world_from_base =
        Isometry3::from_parts(Translation3::new(-0.5, 0.0, 0.0), Default::default());
    let mut planned = 0;
    for seed in 0..4 {
        let r = run(&[ToolCategory::Cup, ToolCategory::Mug], 1, seed);
        let base_from_camera = world_from_base.inverse() * r.scene.camera_from_world.inverse();
        let mut frames = Vec::new();
        for region in &r.regions {
            let f = frame_from(region.affordance, &region.keypoints).unwrap();
            // Orthonormal and right-handed.
            let m = f.pose.rotation.to_rotation_matrix().into_inner();
            assert!((m.transpose() * m - affkp::nalgebra::Matrix3::identity()).norm() < 1e-9);
            assert!((m.determinant() - 1.0).abs() < 1e-9);
            // The voted region's frame is close to the truth's.
            let g =
                r.gt.iter()
                    .filter(|g| g.affordance == region.affordance)
                    .min_by(|a, b| {
                        a.keypoints
                            .mean_distance(&region.keypoints)
                            .total_cmp(&b.keypoints.mean_distance(&region.keypoints))
                    })
                    .unwrap();
            if let Ok(truth) = frame_from(g.affordance, &g.keypoints) {
                let d: Vector3<f64> = f.origin() - truth.origin();
                assert!(d.norm() < 0.01, "frame origin off by {} m", d.norm());
            }
            frames.push(f.transformed(&base_from_camera));
        }
        let json = serde_json::to_string(&frames).unwrap();
        let task_frames = parse_frames(&json).unwrap();
        if !task_frames.iter().any(|f| f.affordance == "wrap-grasp") {
            continue;
        }
        let start: Joints = Q_READY;
        match plan_task(
            &robot,
            Task::Wrap,
            &task_frames,
            &start,
            &PlanConfig::default(),
        ) {
            Ok(plan) => {
                planned += 1;
                for s in plan.trajectory.samples() {
                    assert!(robot.limits().contains(&s.q), "sample outside the limits");
                }
            }
            Err(e) => {
                // A cup that is out of reach says which waypoint failed.
                assert!(e.to_string().contains("waypoint"), "{e}");
            }
        }
    }
    assert!(planned >= 1, "no wrap-grasp could be planned in 4 scenes");
}

#[test]
fn a_grasp_frames_width_is_measured_from_its_handles_points() {
    use affkp::model::GroundTruthNetwork;
    use affkp::pipeline::{DetectConfig, detect};
    let config = SceneConfig {
        categories: vec![
            ToolCategory::Knife,
            ToolCategory::Spoon,
            ToolCategory::Hammer,
        ],
        min_tools: 2,
        max_tools: 2,
        ..SceneConfig::default()
    };
    let (mut errors, mut flat) = (Vec::new(), 0);
    for seed in 0..8 {
        let scene = Scene::random(&config, seed).unwrap();
        let sample = scene.render(&config.noise, seed);
        // The truth's widths: kp3 -> kp4 lies across the handle's diameter.
        let truth: Vec<_> = sample
            .regions
            .iter()
            .filter(|r| r.affordance == Affordance::Grasp)
            .map(|r| (r.keypoints.center(), r.keypoints.0[2] - r.keypoints.0[3]))
            .collect();
        let net = GroundTruthNetwork::new(sample.clone());
        let cfg = DetectConfig {
            num_points: 12288,
            ..DetectConfig::default()
        };
        let d = detect(&net, &sample.rgb, &sample.depth, &sample.camera, &cfg).unwrap();
        let off = DetectConfig {
            width_from_points: false,
            ..cfg.clone()
        };
        let k = detect(&net, &sample.rgb, &sample.depth, &sample.camera, &off).unwrap();
        for (f, g) in d.frames.iter().zip(&k.frames) {
            if f.affordance != Affordance::Grasp {
                continue;
            }
            let (_, across) = truth
                .iter()
                .min_by(|a, b| {
                    (a.0 - f.origin())
                        .norm()
                        .total_cmp(&(b.0 - f.origin()).norm())
                })
                .unwrap();
            let (w, kw) = (f.width_m.unwrap(), g.width_m.unwrap());
            flat += usize::from(w != kw);
            errors.push((w - across.norm()).abs());
        }
    }
    assert!(
        errors.len() >= 8 && flat >= errors.len() / 2,
        "{flat} of {} measured",
        errors.len()
    );
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    assert!(
        mean < 0.0015,
        "measured widths off by {mean} m on average: {errors:?}"
    );
}

/// The truth with every blade's spine and edge exchanged in the offsets
/// (a network that gets the side wrong everywhere), and, optionally, a side
/// head that knows each point's side.
struct BackwardsBlades {
    truth: affkp::model::GroundTruthNetwork,
    with_sides: bool,
}

impl affkp::model::AffordanceNetwork for BackwardsBlades {
    fn predict(
        &self,
        input: &affkp::model::NetworkInput,
    ) -> Result<affkp::model::Prediction, affkp::model::ModelError> {
        let mut p = self.truth.predict(input)?;
        let n = input.len();
        let mut sides = Array2::from_elem((n, 2), 0.5f32);
        for (i, &label) in p.labels().iter().enumerate() {
            if label != Affordance::Cut.id() {
                continue;
            }
            let d = |j: usize| (0..3).map(|a| p.offsets[[i, j, a]].powi(2)).sum::<f32>();
            sides[[i, 0]] = if d(1) < d(0) { 0.95 } else { 0.05 };
            sides[[i, 1]] = if d(3) < d(2) { 0.95 } else { 0.05 };
            for a in 0..3 {
                p.offsets.swap([i, 0, a], [i, 1, a]);
            }
        }
        p.sides = self.with_sides.then_some(sides);
        Ok(p)
    }
}

#[test]
fn detect_orients_each_regions_sided_pairs_by_the_side_head() {
    use affkp::model::GroundTruthNetwork;
    use affkp::pipeline::{DetectConfig, detect};
    let config = SceneConfig {
        categories: vec![ToolCategory::Knife],
        min_tools: 1,
        max_tools: 2,
        ..SceneConfig::default()
    };
    let cfg = DetectConfig {
        num_points: 12288,
        ..DetectConfig::default()
    };
    let (mut blades, mut right_with, mut right_without) = (0, 0, 0);
    for seed in 0..6 {
        let sample = Scene::random(&config, seed)
            .unwrap()
            .render(&config.noise, seed);
        for with_sides in [true, false] {
            let net = BackwardsBlades {
                truth: GroundTruthNetwork::new(sample.clone()),
                with_sides,
            };
            let d = detect(&net, &sample.rgb, &sample.depth, &sample.camera, &cfg).unwrap();
            for r in d.regions.iter().filter(|r| r.affordance == Affordance::Cut) {
                let c = r.keypoints.center();
                let Some(t) = sample
                    .regions
                    .iter()
                    .filter(|g| g.affordance == Affordance::Cut)
                    .min_by(|a, b| {
                        (a.keypoints.center() - c)
                            .norm()
                            .total_cmp(&(b.keypoints.center() - c).norm())
                    })
                else {
                    continue;
                };
                let right = (r.keypoints.0[1] - r.keypoints.0[0])
                    .dot(&(t.keypoints.0[1] - t.keypoints.0[0]))
                    > 0.0;
                if with_sides {
                    blades += 1;
                    right_with += usize::from(right);
                } else {
                    right_without += usize::from(right);
                }
            }
        }
    }
    assert!(blades >= 4, "{blades} blades voted");
    assert_eq!(right_with, blades, "oriented by the side head");
    assert_eq!(right_without, 0, "without sides the blades stay backwards");
}

/// The truth with every wrap-grasp point's four offsets moved by the same
/// 1 cm across the image (a network whose votes for a round body are off
/// to one side).
struct ShiftedBodies {
    truth: affkp::model::GroundTruthNetwork,
}

impl affkp::model::AffordanceNetwork for ShiftedBodies {
    fn predict(
        &self,
        input: &affkp::model::NetworkInput,
    ) -> Result<affkp::model::Prediction, affkp::model::ModelError> {
        let mut p = self.truth.predict(input)?;
        for (i, &label) in p.labels().iter().enumerate() {
            if label == Affordance::WrapGrasp.id() {
                for j in 0..4 {
                    p.offsets[[i, j, 0]] += 0.01;
                }
            }
        }
        Ok(p)
    }
}

/// Over the wrap-grasp frames `detect` finds in scenes of `categories`
/// with [`ShiftedBodies`]' votes: how many it saw, and of those it fitted
/// to their points the mean origin and width errors against the truth;
/// panics on an axis more than 5 degrees off.
fn fitted_bodies(categories: Vec<ToolCategory>) -> (usize, Vec<f64>, Vec<f64>) {
    use affkp::model::GroundTruthNetwork;
    use affkp::pipeline::{DetectConfig, detect};
    let config = SceneConfig {
        categories,
        min_tools: 1,
        max_tools: 2,
        ..SceneConfig::default()
    };
    let cfg = DetectConfig {
        num_points: 12288,
        ..DetectConfig::default()
    };
    let off = DetectConfig {
        round_bodies_from_points: false,
        ..cfg.clone()
    };
    let (mut seen, mut fitted, mut widths, mut turns) = (0, Vec::new(), Vec::new(), 0);
    for seed in 0..6 {
        let sample = Scene::random(&config, seed)
            .unwrap()
            .render(&config.noise, seed);
        let truth: Vec<_> = sample
            .regions
            .iter()
            .filter(|r| r.affordance == Affordance::WrapGrasp)
            .map(|r| frame_from(Affordance::WrapGrasp, &r.keypoints).unwrap())
            .collect();
        let net = ShiftedBodies {
            truth: GroundTruthNetwork::new(sample.clone()),
        };
        let d = detect(&net, &sample.rgb, &sample.depth, &sample.camera, &cfg).unwrap();
        let k = detect(&net, &sample.rgb, &sample.depth, &sample.camera, &off).unwrap();
        let nearest = |f: &affkp::frames::AffordanceFrame| {
            truth
                .iter()
                .min_by(|a, b| {
                    (a.origin() - f.origin())
                        .norm()
                        .total_cmp(&(b.origin() - f.origin()).norm())
                })
                .unwrap()
        };
        for (f, g) in d.frames.iter().zip(&k.frames) {
            if f.affordance != Affordance::WrapGrasp {
                continue;
            }
            seen += 1;
            // The votes are 1 cm off.
            assert!((g.origin() - nearest(g).origin()).norm() > 0.008);
            if f == g {
                // Not elongated enough to fit (seen end-on, cut by the
                // image's border).
                continue;
            }
            let t = nearest(f);
            fitted.push((f.origin() - t.origin()).norm());
            widths.push((f.width_m.unwrap() - t.width_m.unwrap()).abs());
            let (x, tx) = (f.x_axis().into_inner(), t.x_axis().into_inner());
            turns += usize::from(x.dot(&tx).abs() < 5f64.to_radians().cos());
        }
    }
    assert_eq!(turns, 0, "axes more than 5 degrees off");
    (seen, fitted, widths)
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

#[test]
fn a_sausages_frame_is_fitted_to_its_points_not_its_votes() {
    let (seen, fitted, widths) = fitted_bodies(vec![ToolCategory::Sausage]);
    assert!(
        seen >= 6 && fitted.len() * 4 >= seen * 3,
        "{} of {seen} sausages fitted",
        fitted.len()
    );
    // The fit to the points is not off.
    assert!(mean(&fitted) < 0.0025, "fitted {fitted:?}");
    assert!(mean(&widths) < 0.002, "widths {widths:?}");
}

#[test]
fn a_cups_frame_is_fitted_about_its_axis_and_a_tomato_keeps_its_votes() {
    let (seen, fitted, widths) = fitted_bodies(vec![ToolCategory::Cup, ToolCategory::Mug]);
    assert!(
        seen >= 6 && fitted.len() * 4 >= seen * 3,
        "{} of {seen} cups fitted",
        fitted.len()
    );
    assert!(mean(&fitted) < 0.004, "fitted {fitted:?}");
    assert!(mean(&widths) < 0.003, "widths {widths:?}");
    // A sphere is no cylinder: every tomato frame is the voted one.
    let (seen, fitted, _) = fitted_bodies(vec![ToolCategory::Tomato]);
    assert!(
        seen >= 6 && fitted.is_empty(),
        "{} of {seen} tomatoes fitted",
        fitted.len()
    );
}

//! The synthetic generator: determinism, label / region consistency,
//! keypoints on the visible surface with the design's meaning per
//! affordance (`affkp_core::Keypoints`), and the
//! depth noise model's statistics.

use affkp_core::{Affordance, CameraIntrinsics};
use affkp_data::{DepthNoise, Scene, SceneConfig, generate};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

fn config(w: u32, h: u32) -> SceneConfig {
    SceneConfig::with_size(w, h).unwrap()
}

#[test]
fn same_seed_same_sample_other_seed_other_sample() {
    let c = config(64, 48);
    let a = generate(&c, 9).unwrap();
    assert_eq!(a, generate(&c, 9).unwrap());
    assert_ne!(a.rgb, generate(&c, 10).unwrap().rgb);
}

#[test]
fn every_labelled_pixel_belongs_to_a_region_with_that_count() {
    let c = config(160, 120);
    for seed in 0..15 {
        let s = generate(&c, seed).unwrap();
        assert!(!s.regions.is_empty());
        s.label.check_affordance_ids().unwrap();
        let mut counts = std::collections::HashMap::new();
        for (l, k) in s.label.as_array().iter().zip(s.instance.as_array().iter()) {
            assert_eq!(
                *l == 0,
                *k == 0,
                "labels and instances agree on the background"
            );
            if *l > 0 {
                *counts.entry((*k, *l)).or_insert(0usize) += 1;
            }
        }
        assert_eq!(counts.len(), s.regions.len(), "seed {seed}");
        for r in &s.regions {
            assert_eq!(counts[&(r.instance, r.affordance.id())], r.points);
            assert!(r.keypoints.is_finite());
        }
        // `region_at` finds each region on exactly its pixels, nothing on
        // the background or outside the image.
        let mut found = vec![0usize; s.regions.len()];
        for v in 0..120 {
            for u in 0..160 {
                match s.region_at(u, v) {
                    Some(r) => found[r] += 1,
                    None => assert_eq!(s.label.get(u, v), Some(0), "seed {seed} ({u}, {v})"),
                }
            }
        }
        let points: Vec<usize> = s.regions.iter().map(|r| r.points).collect();
        assert_eq!(found, points, "seed {seed}");
        assert_eq!((s.region_at(160, 0), s.region_at(0, 120)), (None, None));
    }
}

#[test]
fn keypoints_lie_on_the_visible_surface() {
    let mut c = config(320, 240);
    c.noise = DepthNoise::none();
    let (mut on, mut total, mut unexplained) = (0, 0, 0);
    for seed in 0..25 {
        let s = generate(&c, seed).unwrap();
        for r in &s.regions {
            for p in &r.keypoints.0 {
                total += 1;
                let uv = s.camera.project(p).expect("in front of the camera");
                assert!(
                    s.camera.contains(&uv),
                    "keypoint {p} projects outside the image"
                );
                let (u, v) = (uv.x.round() as usize, uv.y.round() as usize);
                // Look at the pixel and its 8 neighbours: the keypoint's own
                // tool must be seen there at the keypoint's depth.
                let hit = (-1i64..=1).any(|dv| {
                    (-1i64..=1).any(|du| {
                        let (uu, vv) = ((u as i64 + du) as usize, (v as i64 + dv) as usize);
                        s.instance.get(uu, vv) == Some(r.instance)
                            && s.depth
                                .get(uu, vv)
                                .is_some_and(|mm| (mm as f64 / 1000.0 - p.z).abs() < 0.012)
                    })
                });
                // Otherwise another, nearer tool hides it.
                let hidden = s
                    .instance
                    .get(u, v)
                    .is_some_and(|k| k != 0 && k != r.instance)
                    && s.depth
                        .get(u, v)
                        .is_some_and(|mm| (mm as f64) / 1000.0 < p.z);
                // Or it sits where its tool meets the table, at a silhouette:
                // the table at its depth, its tool (or a nearer tool hiding
                // it) beside it.
                let beside = |ok: &dyn Fn(u8, f64) -> bool| {
                    (-1i64..=1).any(|dv| {
                        (-1i64..=1).any(|du| {
                            let (uu, vv) = ((u as i64 + du) as usize, (v as i64 + dv) as usize);
                            match (s.instance.get(uu, vv), s.depth.get(uu, vv)) {
                                (Some(k), Some(mm)) => ok(k, mm as f64 / 1000.0),
                                _ => false,
                            }
                        })
                    })
                };
                let touching = s
                    .depth
                    .get(u, v)
                    .is_some_and(|mm| (mm as f64 / 1000.0 - p.z).abs() < 0.012)
                    && beside(&|k, z| k == r.instance || (k != 0 && z < p.z));
                on += usize::from(hit);
                unexplained += usize::from(!hit && !hidden && !touching);
            }
        }
    }
    // Keypoints are seen on their tool unless a nearer tool hides them.
    assert_eq!(
        unexplained, 0,
        "keypoints neither visible nor hidden (of {total})"
    );
    assert!(
        on as f64 >= 0.9 * total as f64,
        "{on} of {total} keypoints visible"
    );
}

#[test]
fn keypoints_have_their_design_meaning() {
    let c = config(160, 120);
    let d = |a: &Point3<f64>, b: &Point3<f64>| (a - b).norm();
    let mut seen = std::collections::HashSet::new();
    for seed in 0..60 {
        for r in generate(&c, seed).unwrap().regions {
            let [k1, k2, k3, k4] = r.keypoints.0;
            let tool = r.tool.clone().unwrap();
            seen.insert(r.affordance);
            let cos = |a: Vector3<f64>, b: Vector3<f64>| (a.normalize().dot(&b.normalize())).abs();
            match r.affordance {
                Affordance::Grasp => {
                    // Contact points across a handle, kp1 -> kp2 along it.
                    assert!(d(&k3, &k4) < 0.045, "{tool} grasp width {}", d(&k3, &k4));
                    // A mug's handle is seen end-on from above, where its
                    // surface keypoints draw together.
                    let min_len = if tool == "mug" { 0.005 } else { 0.025 };
                    assert!(
                        d(&k1, &k2) > min_len,
                        "{tool} handle length {}",
                        d(&k1, &k2)
                    );
                }
                Affordance::Cut => {
                    // Spine -> edge across the blade, kp3 -> kp4 along it.
                    assert!(d(&k1, &k2) < 0.08 && d(&k3, &k4) > 0.07, "{tool}");
                    assert!(
                        cos(k2 - k1, k4 - k3) < 0.2,
                        "{tool}: cutting direction across the blade"
                    );
                }
                Affordance::Scoop => {
                    assert!(d(&k1, &k2).min(d(&k3, &k4)) < 0.065, "{tool}");
                }
                Affordance::Contain => {
                    assert!(d(&k1, &k2).min(d(&k3, &k4)) > 0.05, "{tool}");
                    assert!(cos(k2 - k1, k4 - k3) < 0.35, "{tool}: rim diameters cross");
                }
                Affordance::WrapGrasp => {
                    let w = d(&k1, &k2);
                    assert!((0.035..0.1).contains(&w), "{tool} wrap width {w}");
                }
                Affordance::Pound => {
                    assert!(
                        cos(k2 - k1, k4 - k3) < 0.35,
                        "{tool}: striking direction across the head"
                    );
                }
                Affordance::Background => panic!("background region"),
            }
        }
    }
    assert_eq!(
        seen.len(),
        6,
        "all six affordances appear in 60 scenes: {seen:?}"
    );
}

/// A camera 0.8 m above an empty table, looking straight down.
fn empty_table(w: u32, h: u32) -> Scene {
    let camera = CameraIntrinsics::new(
        570.3 * w as f64 / 640.0,
        570.3 * w as f64 / 640.0,
        w as f64 / 2.0,
        h as f64 / 2.0,
        w,
        h,
    )
    .unwrap();
    // Camera z (forward) = world -z; camera x = world x; y = world -y.
    let rot = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
    let world_from_camera = Isometry3::from_parts(Translation3::new(0.0, 0.0, 0.8), rot);
    Scene {
        camera,
        camera_from_world: world_from_camera.inverse(),
        tools: Vec::new(),
        light: Vector3::new(0.0, 0.0, -1.0),
        table_color: [0.5; 3],
        table_stripes: 10.0,
    }
}

#[test]
fn depth_noise_matches_the_model() {
    let scene = empty_table(320, 240);
    let exact = scene.render(&DepthNoise::none(), 0);
    // Straight down at 0.8 m the exact depth is 800 mm at the centre.
    assert_eq!(exact.depth.get(160, 120), Some(800));
    let axial_only = DepthNoise {
        quantize: false,
        random_dropout: 0.0,
        ..DepthNoise::default()
    };
    let noisy = scene.render(&axial_only, 1);
    let (mut n, mut sum, mut sum2) = (0.0, 0.0, 0.0);
    for (a, b) in exact
        .depth
        .as_array()
        .iter()
        .zip(noisy.depth.as_array().iter())
    {
        if *a > 0 && *b > 0 {
            let e = *b as f64 - *a as f64;
            n += 1.0;
            sum += e;
            sum2 += e * e;
        }
    }
    let mean = sum / n;
    let std = (sum2 / n - mean * mean).sqrt();
    // Nguyen et al.: sigma(0.8 m, ~0 deg) = 1.2 + 1.9 * 0.16 = 1.504 mm
    // (up to 1.51 mm toward the image corners), plus two mm roundings
    // (1/12 mm^2 each) in quadrature.
    let expected = (1.504f64.powi(2) + 2.0 / 12.0).sqrt();
    assert!(mean.abs() < 0.05, "mean error {mean}");
    assert!((std - expected).abs() < 0.08, "std {std} vs {expected}");
    // Quantised: depths come in disparity steps of 2.85e-3 z^2 (1.8 mm at 0.8 m).
    let q = scene.render(
        &DepthNoise {
            axial: false,
            quantize: true,
            ..DepthNoise::none()
        },
        2,
    );
    let step = 2.85e-3 * 0.8f64 * 0.8 * 1000.0;
    let centre = q.depth.get(160, 120).unwrap() as f64;
    let k = (centre / step).round();
    assert!(
        (centre - k * step).abs() <= 0.5 + 1e-9,
        "{centre} is not a multiple of {step}"
    );
    // Dropout: about 0.2 % at random.
    let dropped = scene.render(&DepthNoise::default(), 3);
    let zeros =
        dropped.depth.as_array().iter().filter(|&&z| z == 0).count() as f64 / (320.0 * 240.0);
    assert!((0.0005..0.006).contains(&zeros), "{zeros}");
}

#[test]
fn tools_occlude_each_other() {
    let mut c = config(160, 120);
    c.min_tools = 3;
    c.max_tools = 4;
    c.noise = DepthNoise::none();
    let mut occluded = 0;
    for seed in 0..40 {
        let scene = Scene::random(&c, seed).unwrap();
        let full = scene.render(&c.noise, 0);
        for (k, tool) in scene.tools.iter().enumerate() {
            let alone = Scene {
                tools: vec![tool.clone()],
                ..scene.clone()
            }
            .render(&c.noise, 0);
            let count = |s: &affkp_data::Sample, id: u8| {
                s.instance.as_array().iter().filter(|&&i| i == id).count()
            };
            let (seen, unoccluded) = (count(&full, k as u8 + 1), count(&alone, 1));
            assert!(seen <= unoccluded, "others can only hide a tool");
            occluded += usize::from(seen < unoccluded);
        }
    }
    assert!(
        occluded >= 10,
        "tools hide each other: {occluded} of them partly hidden"
    );
}

/// Mean brightness and count of the pixels of region `r` nearer `a` than `b`
/// (both keypoints, camera frame), from the noiseless depth.
fn side_of(
    s: &affkp_data::Sample,
    r: &affkp_data::SampleRegion,
    a: &Point3<f64>,
    b: &Point3<f64>,
) -> (f64, usize) {
    let (mut sum, mut n) = (0.0, 0usize);
    for v in 0..s.camera.height as usize {
        for u in 0..s.camera.width as usize {
            if s.instance.get(u, v) != Some(r.instance)
                || s.label.get(u, v) != Some(r.affordance.id())
            {
                continue;
            }
            let Some(mm) = s.depth.get(u, v).filter(|&mm| mm > 0) else {
                continue;
            };
            let p = s.camera.backproject(u as f64, v as f64, mm as f64 / 1000.0);
            if (p - a).norm() < (p - b).norm() {
                let [r8, g8, b8] = s.rgb.get(u, v).unwrap();
                sum += (r8 as f64 + g8 as f64 + b8 as f64) / 3.0;
                n += 1;
            }
        }
    }
    (if n > 0 { sum / n as f64 } else { 0.0 }, n)
}

#[test]
fn the_image_shows_a_blades_edge_and_a_hammers_striking_face() {
    // kp1 / kp2 of a blade (spine / edge) and of a hammer (back / striking
    // face) have no symmetry flag, so the image must tell them apart: the
    // edge's bevel is darker than the spine side, the claw (the back)
    // narrower than the striking half.
    use affkp_data::ToolCategory;
    let mut c = config(320, 240);
    c.noise = DepthNoise::none();
    c.max_tools = 2;
    c.categories = vec![ToolCategory::Knife, ToolCategory::Saw, ToolCategory::Hammer];
    let (mut blades, mut dark_edges, mut hammers, mut narrow_backs) = (0, 0, 0, 0);
    for seed in 0..40 {
        let s = generate(&c, seed).unwrap();
        for r in &s.regions {
            let [k1, k2, ..] = r.keypoints.0;
            let (spine_or_back, n1) = side_of(&s, r, &k1, &k2);
            let (edge_or_face, n2) = side_of(&s, r, &k2, &k1);
            if n1 < 20 || n2 < 20 {
                continue;
            }
            match r.affordance {
                Affordance::Cut => {
                    blades += 1;
                    dark_edges += usize::from(edge_or_face + 15.0 < spine_or_back);
                }
                Affordance::Pound => {
                    hammers += 1;
                    narrow_backs += usize::from((n1 as f64) < 0.8 * n2 as f64);
                }
                _ => {}
            }
        }
    }
    assert!(
        blades >= 10 && hammers >= 10,
        "{blades} blades, {hammers} hammers seen"
    );
    assert!(
        dark_edges as f64 >= 0.9 * blades as f64,
        "{dark_edges} of {blades} blades darker on the edge side"
    );
    assert!(
        narrow_backs as f64 >= 0.8 * hammers as f64,
        "{narrow_backs} of {hammers} hammer heads narrower at the back"
    );
}

#[test]
fn a_blades_bevel_and_a_hammers_claw_sit_on_their_keypoints_sides() {
    use affkp_data::{Convex, Tool, ToolCategory};
    use rand::SeedableRng;
    let local = |rule: &affkp_data::KeypointRule| rule.resolve(&Isometry3::identity());
    for seed in 0..50 {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        for category in [ToolCategory::Knife, ToolCategory::Saw, ToolCategory::Hammer] {
            let tool = Tool::random(category, &mut rng);
            let region = &tool.regions[1];
            let [k1, k2] = [local(&region.keypoints[0]), local(&region.keypoints[1])];
            let parts: Vec<_> = tool
                .parts
                .iter()
                .filter(|p| p.label == region.affordance)
                .collect();
            assert_eq!(parts.len(), 2, "{category:?}: two parts");
            let half = |p: &affkp_data::Part| match p.outer.shape {
                Convex::Cuboid(h) => h,
                other => panic!("{other:?}"),
            };
            let y = |p: &affkp_data::Part| p.outer.pose.translation.y;
            if category == ToolCategory::Hammer {
                // The claw: thinner along the handle, on kp1's (the back's) side.
                let claw = parts
                    .iter()
                    .min_by(|a, b| half(a).x.total_cmp(&half(b).x))
                    .unwrap();
                assert!(half(claw).x < 0.7 * parts.iter().map(|p| half(p).x).fold(0.0, f64::max));
                assert!(
                    y(claw) * (k1.y - k2.y) > 0.0,
                    "seed {seed}: claw on the back"
                );
            } else {
                // The bevel: thinner, darker, on kp2's (the edge's) side.
                let bevel = parts
                    .iter()
                    .min_by(|a, b| half(a).z.total_cmp(&half(b).z))
                    .unwrap();
                let other = parts
                    .iter()
                    .max_by(|a, b| half(a).z.total_cmp(&half(b).z))
                    .unwrap();
                assert!(bevel.color.iter().sum::<f32>() < other.color.iter().sum::<f32>());
                // Darker than every table (linear RGB, Rec. 709
                // luminance): the darkest table is dark wood [0.45, 0.30,
                // 0.18], times at least 0.85 (the table's brightness) and
                // 0.86 (its grain's dark stripes).
                let luma = |c: [f32; 3]| 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2];
                let darkest_table = luma([0.45, 0.30, 0.18]) * 0.85 * 0.86;
                assert!(
                    luma(bevel.color) < 0.75 * darkest_table,
                    "seed {seed}: bevel {:?}",
                    bevel.color
                );
                assert!(
                    y(bevel) * (k2.y - k1.y) > 0.0,
                    "seed {seed}: bevel on the edge side"
                );
                // Together they cover the blade from spine to edge.
                let span = 2.0 * (half(bevel).y + half(other).y);
                assert!(
                    (span - (k2.y - k1.y).abs() / 0.8).abs() < 1e-9,
                    "seed {seed}"
                );
                // Both start at the handle; only the spine side runs on to
                // the tip (kp4), a quarter of the blade beyond the bevel.
                let x = |p: &affkp_data::Part| p.outer.pose.translation.x;
                let k4 = local(&region.keypoints[3]);
                let (bevel_end, flat_end) = (x(bevel) + half(bevel).x, x(other) + half(other).x);
                assert!((x(bevel) - half(bevel).x).abs() < 1e-12, "seed {seed}");
                assert!((x(other) - half(other).x).abs() < 1e-12, "seed {seed}");
                assert!(
                    k4.x > bevel_end && k4.x < flat_end,
                    "seed {seed}: tip past the bevel"
                );
                assert!(
                    (bevel_end - 0.75 * flat_end).abs() < 1e-9,
                    "seed {seed}: the bevel stops a quarter short of the tip"
                );
            }
        }
    }
}

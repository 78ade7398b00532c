//! Speed of the collision check (issue 15 target: one configuration
//! against a 12,288-point cloud in a few microseconds, the k-d tree built
//! once in `Scene::new`), and of a path check and an RRT-Connect detour.

use std::hint::black_box;

use affkp_franka::nalgebra::Point3;
use affkp_franka::{
    HandState, Q_READY, Robot, RrtConfig, Scene, SceneConfig, check_path, collides, rrt_connect,
};
use criterion::{Criterion, criterion_group, criterion_main};
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};

/// 12,288 points (PVN3D's cloud size): a table top at z = 0 in front of
/// the robot and a box-shaped object on it, none touching the arm at q_ready.
fn cloud() -> Vec<Point3<f64>> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(0);
    (0..12_288)
        .map(|i| {
            if i % 4 == 0 {
                Point3::new(
                    rng.random_range(0.45..0.6),
                    rng.random_range(-0.1..0.1),
                    rng.random_range(0.0..0.12),
                )
            } else {
                Point3::new(
                    rng.random_range(0.2..0.9),
                    rng.random_range(-0.5..0.5),
                    rng.random_range(-0.005..0.005),
                )
            }
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let robot = Robot::panda();
    let hand = HandState::default();
    let scene = Scene::new(&cloud(), SceneConfig::default()).unwrap();
    assert!(collides(&robot, &Q_READY, &hand, &scene).unwrap().is_none());
    c.bench_function("collides q_ready vs 12288 points", |b| {
        b.iter(|| collides(&robot, black_box(&Q_READY), &hand, &scene).unwrap())
    });
    // Down at the object: the hand's fingers reach into the cloud.
    let low = [0.0, 0.5, 0.0, -2.0, 0.0, 2.5, 0.785];
    c.bench_function("collides near the object vs 12288 points", |b| {
        b.iter(|| collides(&robot, black_box(&low), &hand, &scene).unwrap())
    });
    c.bench_function("Scene::new 12288 points", |b| {
        let pts = cloud();
        b.iter(|| Scene::new(black_box(&pts), SceneConfig::default()).unwrap())
    });
    let goal = [0.9, 0.3, 0.0, -2.0, 0.0, 2.3, 0.785];
    let start = [-0.9, 0.3, 0.0, -2.0, 0.0, 2.3, 0.785];
    c.bench_function("check_path 1.8 rad at 0.02 rad", |b| {
        b.iter(|| check_path(&robot, &start, black_box(&goal), &hand, &scene, 0.02).unwrap())
    });
    let mut wall = Vec::new();
    for i in 0..=75 {
        for k in 0..=35 {
            wall.push(Point3::new(0.15 + 0.01 * i as f64, 0.0, 0.01 * k as f64));
        }
    }
    let wall = Scene::new(&wall, SceneConfig::default()).unwrap();
    let mut g = c.benchmark_group("rrt");
    g.sample_size(10);
    g.bench_function("rrt_connect over a wall", |b| {
        b.iter(|| {
            rrt_connect(
                &robot,
                &start,
                &goal,
                &hand,
                &wall,
                robot.limits(),
                &RrtConfig::default(),
                0.02,
            )
            .unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

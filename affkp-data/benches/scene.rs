//! Speed of the synthetic generator: one 640x480 scene (scene drawing, ray
//! casting, noise, ground truth) on one core. Target: <= 50 ms.

use affkp_data::{Scene, SceneConfig, generate};
use criterion::{Criterion, criterion_group, criterion_main};

fn bench(c: &mut Criterion) {
    let config = SceneConfig::default();
    let mut seed = 0u64;
    c.bench_function("generate 640x480 (new scene each time)", |b| {
        b.iter(|| {
            seed += 1;
            generate(&config, seed).expect("scene")
        })
    });
    // The same 4-tool scene rendered repeatedly isolates the ray caster.
    let mut four = config.clone();
    four.min_tools = 4;
    let scene = Scene::random(&four, 1).expect("scene");
    c.bench_function("render 640x480, up to 4 tools", |b| {
        b.iter(|| scene.render(&four.noise, 1))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);

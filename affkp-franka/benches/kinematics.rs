//! Speed of FK, analytic IK and numerical IK, plus the success rates on
//! random reachable TCP poses (issue 6 targets: FK <= 200 ns, analytic IK <=
//! 2 us, numerical IK >= 99.9 % with median <= 20 us from q_ready, analytic
//! with its q7 sweep >= 99 % of the same poses).

use std::hint::black_box;
use std::time::{Duration, Instant};

use affkp_franka::nalgebra::Isometry3;
use affkp_franka::{AnalyticIk, EndFrame, Joints, NumericIk, Q_READY, Robot};
use criterion::{Criterion, criterion_group, criterion_main};
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};

const POSES: usize = 10_000;

fn random_configs(robot: &Robot, n: usize, seed: u64) -> Vec<Joints> {
    let l = robot.limits();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    (0..n)
        .map(|_| std::array::from_fn(|i| rng.random_range(l.q_min[i]..l.q_max[i])))
        .collect()
}

fn percentile(sorted: &[Duration], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize].as_secs_f64() * 1e6
}

/// Success rate and timing of one solver over all poses, printed.
fn report(name: &str, poses: &[Isometry3<f64>], mut solve: impl FnMut(&Isometry3<f64>) -> bool) {
    let mut times = Vec::with_capacity(poses.len());
    let mut ok = 0usize;
    for p in poses {
        let t0 = Instant::now();
        let s = solve(p);
        times.push(t0.elapsed());
        ok += usize::from(s);
    }
    times.sort();
    let mean = times.iter().map(|d| d.as_secs_f64()).sum::<f64>() / times.len() as f64 * 1e6;
    println!(
        "{name}: success {ok}/{} = {:.3} %, time median {:.2} us, mean {:.2} us, p99 {:.1} us, max {:.1} us",
        poses.len(),
        100.0 * ok as f64 / poses.len() as f64,
        percentile(&times, 0.5),
        mean,
        percentile(&times, 0.99),
        percentile(&times, 1.0),
    );
}

fn success_rates(robot: &Robot) {
    let poses: Vec<_> = random_configs(robot, POSES, 42)
        .iter()
        .map(|q| robot.fk(q, EndFrame::Tcp))
        .collect();
    let numeric = NumericIk::default();
    report(
        &format!(
            "{} numerical IK from q_ready ({POSES} random TCP poses)",
            robot.kind()
        ),
        &poses,
        |p| numeric.solve(robot, p, EndFrame::Tcp, &Q_READY).is_ok(),
    );
    let analytic = AnalyticIk::default();
    report(
        &format!(
            "{} analytic IK + q7 sweep from q_ready (same poses)",
            robot.kind()
        ),
        &poses,
        |p| analytic.solve(robot, p, EndFrame::Tcp, &Q_READY).is_ok(),
    );
    report(
        &format!(
            "{} analytic IK at q7 = q_ready's only (same poses)",
            robot.kind()
        ),
        &poses,
        |p| {
            analytic
                .solve_all(robot, p, EndFrame::Tcp, Q_READY[6], &Q_READY)
                .is_ok()
        },
    );
}

fn bench(c: &mut Criterion) {
    let robot = Robot::panda();
    success_rates(&robot);
    success_rates(&Robot::fr3());

    let configs = random_configs(&robot, 1024, 7);
    let mut i = 0;
    c.bench_function("fk_tcp_matrix", |b| {
        b.iter(|| {
            i = (i + 1) & 1023;
            black_box(robot.fk_matrix(black_box(&configs[i]), EndFrame::Tcp))
        })
    });
    c.bench_function("fk_tcp_isometry", |b| {
        b.iter(|| {
            i = (i + 1) & 1023;
            black_box(robot.fk(black_box(&configs[i]), EndFrame::Tcp))
        })
    });
    c.bench_function("jacobian_tcp", |b| {
        b.iter(|| {
            i = (i + 1) & 1023;
            black_box(robot.jacobian(black_box(&configs[i]), EndFrame::Tcp))
        })
    });
    let poses: Vec<_> = configs.iter().map(|q| robot.fk(q, EndFrame::Tcp)).collect();
    let analytic = AnalyticIk::default();
    c.bench_function("analytic_ik_all_solutions", |b| {
        b.iter(|| {
            i = (i + 1) & 1023;
            black_box(
                analytic
                    .solve_all(
                        &robot,
                        black_box(&poses[i]),
                        EndFrame::Tcp,
                        configs[i][6],
                        &Q_READY,
                    )
                    .ok(),
            )
        })
    });
    let numeric = NumericIk::default();
    c.bench_function("numeric_ik_from_q_ready", |b| {
        b.iter(|| {
            i = (i + 1) & 1023;
            black_box(
                numeric
                    .solve(&robot, black_box(&poses[i]), EndFrame::Tcp, &Q_READY)
                    .ok(),
            )
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);

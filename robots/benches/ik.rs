//! Median IK time: `cargo bench -p robots --bench ik` (criterion writes target/criterion/*/new/estimates.json).

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Isometry3;
use rand_chacha::rand_core::SeedableRng;
use rand_chacha::ChaCha8Rng;
use robots::ik::{self, unit_interval, IkOptions};
use robots::panda::{Panda, READY};

fn random_targets(robot: &Panda, count: usize) -> Vec<Isometry3<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(20261213);
    (0..count)
        .map(|_| {
            let q: Vec<f64> = (0..7)
                .map(|i| {
                    robot.arm.lower[i]
                        + (robot.arm.upper[i] - robot.arm.lower[i]) * unit_interval(&mut rng)
                })
                .collect();
            robot.arm.forward(&q)
        })
        .collect()
}

fn bench_ik(c: &mut Criterion) {
    let robot = Panda::new();
    let options = IkOptions::default();
    let targets = random_targets(&robot, 256);
    let mut next = 0;
    // Whole-workspace targets, as in the 1000-target test: restarts included.
    c.bench_function("ik/random_target_from_ready", |b| {
        b.iter(|| {
            next = (next + 1) % targets.len();
            black_box(ik::solve(&robot.arm, &targets[next], &READY, &options).ok())
        })
    });
    // What an expert or the ee_delta action mode asks: a few centimetres from where the arm is.
    let near = robot.arm.forward(&READY) * Isometry3::translation(0.05, -0.03, 0.02);
    c.bench_function("ik/5cm_step_from_ready", |b| {
        b.iter(|| black_box(ik::solve(&robot.arm, &near, &READY, &options).ok()))
    });
    c.bench_function("fk/tcp_with_jacobian", |b| {
        b.iter(|| black_box(robot.arm.forward_with_jacobian(black_box(&READY))))
    });
}

criterion_group!(benches, bench_ik);
criterion_main!(benches);

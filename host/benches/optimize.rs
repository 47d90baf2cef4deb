//! Optimizer benchmarks: the evaluation of the transcribed biped walk at 100
//! intervals (constraints, and constraints with the exact sparse Jacobian by
//! dual numbers, the exact Hessian of the Lagrangian by forward-over-reverse
//! passes on the tape), the transcription itself, and the Hessian of the
//! paper's 44-point quadruped trot.
//!
//! `cargo bench -p strider-host --bench optimize`

use std::sync::Arc;

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use strider_host::optimize::{guess, GaitProblem, Setup, Transcription};

fn setup(intervals: usize) -> (Transcription, Vec<f64>) {
    let text = include_str!("../../examples/biped-walk-50mpm.toml");
    let mut p = GaitProblem::from_toml(text, "biped-walk-50mpm.toml").unwrap();
    p.grid.intervals = intervals;
    at_guess(&p)
}

/// The transcription of `p` on its own grid and the heuristic guess.
fn at_guess(p: &GaitProblem) -> (Transcription, Vec<f64>) {
    let intervals = p.grid.intervals;
    let s = Arc::new(Setup::new(p).unwrap());
    let tr = Transcription::new(s, &guess::uniform(&[1.0], intervals));
    let x = guess::heuristic(&tr, &guess::GuessParams { step_length: None, crouch: None });
    (tr, x)
}

fn bench(c: &mut Criterion) {
    let (tr, x) = setup(100);
    let mut k = 0usize;
    c.bench_function("biped walk 100 intervals: constraints + objective", |b| {
        b.iter(|| {
            let mut y = x.clone();
            k += 1;
            y[5] += 1e-9 * k as f64; // defeat the cache
            black_box(tr.eval(&y, false).f)
        })
    });
    c.bench_function("biped walk 100 intervals: + exact sparse jacobian and gradient", |b| {
        b.iter(|| {
            let mut y = x.clone();
            k += 1;
            y[5] += 1e-9 * k as f64;
            black_box(tr.eval(&y, true).jac.len())
        })
    });
    bench_hessian(c, "biped walk 100 intervals: exact Hessian of the Lagrangian (jacobian cached)", &tr, &x);
    c.bench_function("biped walk 100 intervals: transcription (pattern)", |b| {
        b.iter(|| {
            let s = tr.s.clone();
            black_box(Transcription::new(s, &guess::uniform(&[1.0], 100)).jrow.len())
        })
    });
    let text = include_str!("../../examples/quadruped-trot.toml");
    let p = GaitProblem::from_toml(text, "quadruped-trot.toml").unwrap();
    let (tr, x) = at_guess(&p);
    bench_hessian(c, "quadruped trot 43 intervals: exact Hessian of the Lagrangian (jacobian cached)", &tr, &x);
}

/// The Hessian of the Lagrangian of `tr` at `x` (multipliers 0.5, the
/// Jacobian evaluated and cached first).
fn bench_hessian(c: &mut Criterion, name: &str, tr: &Transcription, x: &[f64]) {
    let lam = vec![0.5; tr.m()];
    let mut hv = vec![0.0; tr.hrow.len()];
    let _ = tr.eval(x, true);
    c.bench_function(name, |b| {
        b.iter(|| {
            tr.hessian(x, 1.0, &lam, &mut hv);
            black_box(hv[0])
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10).measurement_time(std::time::Duration::from_secs(3));
    targets = bench
}
criterion_main!(benches);

//! The optimizer's transcription: exact derivatives against finite
//! differences, and the cost of an evaluation.

use std::sync::Arc;
use std::time::Instant;
use strider_host::optimize::{guess, GaitProblem, Setup, Transcription};

fn biped_problem(intervals: usize) -> GaitProblem {
    let text = include_str!("../../examples/biped-walk-20mpm.toml");
    let mut p = GaitProblem::from_toml(text, "biped-walk-20mpm.toml").unwrap();
    p.grid.intervals = intervals;
    p.grid.refine_from.clear();
    p
}

#[test]
fn jacobian_matches_finite_differences() {
    let p = biped_problem(4);
    let s = Arc::new(Setup::new(&p).unwrap());
    let fr = guess::uniform(&[1.0], 4);
    let tr = Transcription::new(s, &fr);
    let gp = guess::GuessParams { step_length: None, crouch: None };
    let x = guess::heuristic(&tr, &gp);
    let e = tr.eval(&x, true).clone();
    let mut dense = vec![0.0; tr.m() * tr.n];
    for (k, (&r, &c)) in tr.jrow.iter().zip(&tr.jcol).enumerate() {
        dense[r * tr.n + c] += e.jac[k];
    }
    let mut worst: f64 = 0.0;
    let mut worst_g: f64 = 0.0;
    for c in 0..tr.n {
        let h = 1e-6 * (1.0 + x[c].abs());
        let mut xp = x.clone();
        xp[c] += h;
        let mut xm = x.clone();
        xm[c] -= h;
        let (gp_, fp) = {
            let e = tr.eval(&xp, false);
            (e.g.clone(), e.f)
        };
        let (gm, fm) = {
            let e = tr.eval(&xm, false);
            (e.g.clone(), e.f)
        };
        for r in 0..tr.m() {
            let fd = (gp_[r] - gm[r]) / (2.0 * h);
            let err = (fd - dense[r * tr.n + c]).abs() / (1.0 + fd.abs());
            assert!(err < 1e-5, "d g[{r}] ({}) / d x[{c}]: fd {fd} vs ad {}", tr.row_name(r), dense[r * tr.n + c]);
            worst = worst.max(err);
        }
        let fd = (fp - fm) / (2.0 * h);
        let err = (fd - e.grad[c]).abs() / (1.0 + fd.abs());
        assert!(err < 1e-5, "d f / d x[{c}]: fd {fd} vs ad {}", e.grad[c]);
        worst_g = worst_g.max(err);
    }
    eprintln!("jacobian vs central differences: worst relative error {worst:.2e}, gradient {worst_g:.2e}");
}

use strider_tests::check_hessian;

#[test]
fn hessian_matches_finite_differences() {
    for (ankle, sigma) in [(false, 1.0), (true, 0.37)] {
        let mut p = biped_problem(3);
        p.robot.ankle_torque = ankle;
        let s = Arc::new(Setup::new(&p).unwrap());
        let fr = guess::uniform(&[1.0], 3);
        let tr = Transcription::new(s, &fr);
        let gp = guess::GuessParams { step_length: None, crouch: None };
        let x = guess::heuristic(&tr, &gp);
        // multipliers of both signs and of different sizes
        let lam: Vec<f64> = (0..tr.m()).map(|r| ((r * 7919 % 113) as f64 / 56.0 - 1.0) * (1.0 + (r % 5) as f64)).collect();
        let n = tr.n;
        let (worst, scale) = check_hessian(&tr, &x, sigma, &lam, 2e-5, |_, _, _| {});
        assert!(scale > 1.0, "a Hessian that is not trivially zero");
        eprintln!(
            "ankle {ankle}: hessian vs central differences of the gradient of the Lagrangian: worst relative error {worst:.2e}; n {n}, {} nonzeros (lower)",
            tr.hrow.len()
        );
    }
}

#[test]
fn evaluation_timing() {
    let n = 100;
    let p = biped_problem(n);
    let s = Arc::new(Setup::new(&p).unwrap());
    let fr = guess::uniform(&[1.0], n);
    let t0 = Instant::now();
    let tr = Transcription::new(s, &fr);
    let t1 = Instant::now();
    let gp = guess::GuessParams { step_length: None, crouch: None };
    let x = guess::heuristic(&tr, &gp);
    let t2 = Instant::now();
    let _ = tr.eval(&x, true);
    let t3 = Instant::now();
    let mut y = x.clone();
    y[3] += 1e-3;
    let _ = tr.eval(&y, false);
    let t4 = Instant::now();
    let lam = vec![0.5; tr.m()];
    let mut hv = vec![0.0; tr.hrow.len()];
    tr.hessian(&y, 1.0, &lam, &mut hv);
    let t5 = Instant::now();
    tr.hessian(&y, 1.0, &lam, &mut hv);
    let t6 = Instant::now();
    eprintln!(
        "build {:?}, guess {:?}, eval+jac {:?}, eval {:?}, hessian (after eval+jac) {:?}, hessian (with eval+jac) {:?}; n {} m {} jacobian nnz {} hessian nnz {}",
        t1 - t0,
        t2 - t1,
        t3 - t2,
        t4 - t3,
        t6 - t5,
        t5 - t4,
        tr.n,
        tr.m(),
        tr.jrow.len(),
        tr.hrow.len()
    );
    let (v, row) = tr.max_violation(&x);
    eprintln!("guess violation {v:.3e} at {:?}", row.map(|r| tr.row_name(r)));
}

/// The cost of one evaluation of the paper's 44-point trot
/// (`examples/quadruped-trot.toml`, 43 intervals) at the heuristic guess:
/// the numbers in BENCHMARKS.md (run with `--nocapture`; not a speed test).
#[test]
fn quadruped_evaluation_timing() {
    let text = include_str!("../../examples/quadruped-trot.toml");
    let p = GaitProblem::from_toml(text, "quadruped-trot.toml").unwrap();
    let n = p.grid.intervals;
    let s = Arc::new(Setup::new(&p).unwrap());
    let fr = guess::uniform(&[1.0], n);
    let tr = Transcription::new(s, &fr);
    let gp = guess::GuessParams { step_length: None, crouch: None };
    let x = guess::heuristic(&tr, &gp);
    let t0 = Instant::now();
    let _ = tr.eval(&x, true);
    let t1 = Instant::now();
    let lam = vec![0.5; tr.m()];
    let mut hv = vec![0.0; tr.hrow.len()];
    tr.hessian(&x, 1.0, &lam, &mut hv);
    let t2 = Instant::now();
    tr.hessian(&x, 1.0, &lam, &mut hv);
    let t3 = Instant::now();
    assert!(hv.iter().all(|v| v.is_finite()));
    eprintln!(
        "quadruped trot, {n} intervals: eval+jac {:?}, hessian {:?} (first {:?}); n {} m {} jacobian nnz {} hessian nnz {}",
        t1 - t0,
        t3 - t2,
        t2 - t1,
        tr.n,
        tr.m(),
        tr.jrow.len(),
        tr.hrow.len()
    );
}

//! The largest biped walk of issue 6, 100 intervals, solved from the heuristic
//! guess with IPOPT and the exact Hessian: 20 intervals first, then the grid
//! refined to 100 where the local error is largest, warm-started.
//!
//! Before the IPOPT backend perturbed the constraint block of every KKT system
//! (`perturb_always_cd`, `optimize::ipopt`), this solve failed in IPOPT's
//! restoration phase at a feasible point (violation 1e-8): MUMPS reported a
//! wrong inertia, the Hessian's regularization climbed to 1e16 (measured at
//! 40 m/min: 153 + 284 iterations, 96 s, stopped at J_e1 3.0590). Now it
//! converges in about 20 iterations on the fine grid. Run with
//! `--features ipopt`.

#![cfg(feature = "ipopt")]

use strider_host::optimize::{self, GaitProblem, Start, Status};

fn walk_at_100_intervals(text: &str, name: &str) -> optimize::Solution {
    let mut p = GaitProblem::from_toml(text, name).expect("example parses");
    p.grid.intervals = 100;
    p.grid.refine_from = vec![20];
    p.solver.backend = "ipopt".into();
    p.solver.hessian = "exact".into();
    optimize::solve(&p, Start::Heuristic, &mut |l| eprintln!("{l}")).expect("solves")
}

#[test]
fn the_40_mpm_walk_converges_at_100_intervals() {
    let sol = walk_at_100_intervals(include_str!("../../examples/biped-walk-40mpm.toml"), "biped-walk-40mpm.toml");
    assert_eq!(sol.outcome.status, Status::Optimal, "{}", sol.outcome.detail);
    let r = sol.report("40 m/min, 100 intervals");
    assert_eq!(r.variables, 5129);
    assert!(r.max_violation < 1e-6, "max violation {}", r.max_violation);
    // measured: 20 intervals 3.2161 J/m, 100 intervals 3.0070 J/m, step 0.2817 m
    assert!(r.objective > 2.9 && r.objective < 3.1, "J_e1 {}", r.objective);
    assert!((r.step_length_m - 0.28).abs() < 0.02, "step {}", r.step_length_m);
    // the refined grid's stage is the short one: 16–17 iterations measured
    let fine = sol.stages.last().expect("two stages");
    assert_eq!(fine.intervals, 100);
    assert!(fine.iterations < 60, "{} iterations on the fine grid", fine.iterations);
}

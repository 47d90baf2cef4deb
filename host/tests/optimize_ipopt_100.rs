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

    // resumed from its own solution, the solve starts at the primal-dual
    // point it ended at. Measured: 1 or 2 iterations in 23 of 25 resumes, 8
    // and 29 in the other two (the start is 1e-9 from the bounds, and runs
    // of the same binary differ in round-off); 14–23 without the multipliers.
    // The chain took 112.
    assert!(sol.outcome.multipliers.is_some(), "IPOPT returns the multipliers");
    let mut p = GaitProblem::from_toml(include_str!("../../examples/biped-walk-40mpm.toml"), "biped-walk-40mpm.toml").unwrap();
    p.grid.intervals = 100;
    p.solver.backend = "ipopt".into();
    p.solver.hessian = "exact".into();
    // in this process, and through its `solution.json` (the `--warm` file)
    let file = strider_host::demo::ShippedSolution::of(&sol, "test".into(), "40");
    let text = serde_json::to_string(&file).unwrap();
    let back: strider_host::demo::ShippedSolution = serde_json::from_str(&text).unwrap();
    let back = back.solution(&p).unwrap();
    let (a, b) = (back.outcome.multipliers.clone().expect("the file keeps them"), sol.outcome.multipliers.clone().unwrap_or_default());
    let worst = a.g.iter().chain(&a.z_l).chain(&a.z_u).zip(b.g.iter().chain(&b.z_l).chain(&b.z_u)).fold(0.0f64, |w, (u, v)| w.max((u - v).abs() / (1.0 + v.abs())));
    assert!(a.fits(b.z_l.len(), b.g.len()) && worst < 1e-14, "the file's multipliers differ by {worst:e} (JSON round-off)");
    for (what, from) in [("in process", &sol), ("from the file", &back)] {
        let again = optimize::solve(&p, Start::Warm(from), &mut |l| eprintln!("{l}")).expect("solves");
        assert_eq!(again.outcome.status, Status::Optimal, "{what}: {}", again.outcome.detail);
        let chain: usize = sol.stages.iter().map(|s| s.iterations).sum();
        assert!(again.outcome.iterations < chain / 3, "{what}: the resumed solve took {} iterations, the chain {chain}", again.outcome.iterations);
        assert!((again.outcome.objective - sol.outcome.objective).abs() < 1e-4 * sol.outcome.objective.abs(), "{what}");
    }
}

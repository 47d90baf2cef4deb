//! A walk the actuators cannot reach is reported as infeasible, with the
//! binding actuator limit named (the actuator-margin problem,
//! `optimize::feasibility`); a reachable one is not. The biped at 50 m/min on
//! 6 intervals behind a torque-speed line (eq. 9) of 25.6 N·m stall torque and
//! 2 rad/s: its joints must turn faster than the line allows. Run with
//! `--features ipopt` for the IPOPT half.

use strider_host::optimize::feasibility::{actuator_margin, MarginNlp};
use strider_host::optimize::{self, guess, GaitProblem, Setup, SolveOptions, SparseNlp, Start, Status, Transcription};

/// The 50 m/min walk on 6 intervals, line with joint no-load speed
/// `max_speed` (rad/s), exact Hessian, 150 iterations.
fn problem(max_speed: f64, backend: &str) -> GaitProblem {
    let text = include_str!("../../examples/biped-walk-50mpm.toml")
        .replace(
            "[contact]",
            &format!("[actuators.line]\ngear_ratio = 100.0\nefficiency = 0.8\nslope = 625.0\nmax_speed = {max_speed}\n\n[contact]"),
        );
    let mut p = GaitProblem::from_toml(&text, "biped-walk-50mpm.toml").expect("example parses");
    p.grid.intervals = 6;
    p.grid.refine_from.clear();
    p.solver.backend = backend.into();
    p.solver.hessian = "exact".into();
    p.solver.max_iterations = 150;
    p
}

fn assert_unreachable(backend: &str) {
    let p = problem(2.0, backend);
    let sol = optimize::solve(&p, Start::Heuristic, &mut |l| eprintln!("{l}")).expect("solves");
    let m = sol.margin.as_ref().expect("a failed walk with actuator limits gets a margin verdict");
    assert!(m.status.converged(), "margin problem: {:?}", m.status);
    // measured: 57.4 % with both backends; hips and knees turn faster than 2 rad/s
    assert!(m.infeasible && m.excess > 0.3 && m.excess < 1.0, "excess {}", m.excess);
    assert_eq!(sol.outcome.status, Status::Infeasible);
    assert!(m.binding.iter().any(|(n, _)| n.contains("torque-speed line") && n.contains("hip")), "{:?}", m.binding);
    let r = sol.report("unreachable");
    assert_eq!(r.status, "infeasible");
    assert!(r.binding_actuator_constraints.iter().any(|n| n.contains("hip")), "{:?}", r.binding_actuator_constraints);
    assert!(sol.outcome.detail.contains("% more than the actuators deliver"), "{}", sol.outcome.detail);
}

#[test]
fn unreachable_walk_is_infeasible_naming_the_line_ripopt() {
    assert_unreachable("ripopt");
}

#[cfg(feature = "ipopt")]
#[test]
fn unreachable_walk_is_infeasible_naming_the_line_ipopt() {
    assert_unreachable("ipopt");
}

/// The margin verdict predicts: a line 1.65 × as fast as the unreachable
/// one (above the 1.574 the margin asked for) carries the walk, and the
/// solve converges with no margin problem run.
#[cfg(feature = "ipopt")]
#[test]
fn a_line_above_the_margin_carries_the_walk() {
    let p = problem(3.3, "ipopt");
    let sol = optimize::solve(&p, Start::Heuristic, &mut |l| eprintln!("{l}")).expect("solves");
    assert!(sol.outcome.status.converged(), "{:?}", sol.outcome.status);
    assert!(sol.margin.is_none());
}

/// The margin NLP is the gait's with `α w_r` added to the actuator rows and
/// one Jacobian column of the capacities; at `α = 0` it is the gait's.
#[test]
fn margin_nlp_relaxes_only_the_actuator_rows() {
    let p = problem(2.0, "ripopt");
    let s = std::sync::Arc::new(Setup::new(&p).expect("resolves"));
    let tr = Transcription::new(s, &guess::uniform(&[1.0], 6));
    let x = guess::heuristic(&tr, &guess::GuessParams { step_length: None, crouch: None });
    let rows = tr.actuator_rows();
    // 4 line rows per actuated joint (4) at each grid point and midpoint (13)
    assert_eq!(rows.len(), 4 * 4 * 13);
    assert!(rows.iter().all(|&(r, _)| tr.row_name(r).contains("torque-speed line")));
    assert!(rows.iter().all(|&(_, w)| (w - 25.6).abs() < 1e-9), "stall torque 2 rad/s × 100² × 0.8 / 625");
    let nlp = MarginNlp::new(&tr).expect("has actuator rows");
    let mut z = nlp.start(&x);
    assert_eq!(z.len(), tr.n + 1);
    // the start's α makes every actuator row hold
    let mut g = vec![0.0; nlp.m()];
    nlp.g(&z, &mut g);
    for &(r, _) in &rows {
        assert!(g[r] >= tr.gl[r], "{}", tr.row_name(r));
    }
    let mut g0 = vec![0.0; nlp.m()];
    *z.last_mut().expect("α") = 0.0;
    nlp.g(&z, &mut g0);
    let mut gt = vec![0.0; tr.m()];
    tr.g(&x, &mut gt);
    assert_eq!(g0, gt);
    // the α column of the Jacobian holds the capacities
    let mut jv = vec![0.0; nlp.jac_pattern().0.len()];
    nlp.jac(&z, &mut jv);
    let (jr, jc) = nlp.jac_pattern();
    let col: Vec<(usize, f64)> = jr.iter().zip(jc).zip(&jv).filter(|((_, &c), _)| c == tr.n).map(|((&r, _), &v)| (r, v)).collect();
    assert_eq!(col, rows);
    // a margin from the guess, with generous actuators, finds no excess
    let p = problem(20.0, "ripopt");
    let s = std::sync::Arc::new(Setup::new(&p).expect("resolves"));
    let tr = Transcription::new(s, &guess::uniform(&[1.0], 6));
    let x = guess::heuristic(&tr, &guess::GuessParams { step_length: None, crouch: None });
    let opt = SolveOptions { max_iter: 300, ..SolveOptions::default() };
    let m = actuator_margin(&tr, &x, &strider_host::optimize::solver::Ripopt, &opt).expect("has actuator rows");
    eprintln!("generous line: {}", m.summary());
    assert!(m.status.converged() && !m.infeasible && m.excess < 1e-4, "{}", m.summary());
}

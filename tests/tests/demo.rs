//! The stages of `strider demo` on a trot that needs no solve (the heuristic
//! guess of `examples/quadruped-trot.toml` as a "solution"): its gait table is
//! accepted by the emulated firmware over the real protocol (model hash,
//! joint names and limits of the firmware), the open-loop simulation and the
//! Floquet analysis run, and the report is written.

use std::sync::Arc;

use strider_host::demo::{self, DemoReport, TROT_TOML};
use strider_host::emulate::{run as emulate, EmulateOptions};
use strider_host::optimize::{guess, GaitProblem, Setup, SolveOutcome, Solution, Status, Transcription};

fn guess_solution() -> Solution {
    let p = GaitProblem::from_toml(TROT_TOML, "trot").unwrap();
    let s = Arc::new(Setup::new(&p).unwrap());
    let tr = Transcription::new(s, &guess::uniform(&[1.0], p.grid.intervals));
    let x = guess::heuristic(&tr, &guess::GuessParams { step_length: p.guess.step_length, crouch: p.guess.crouch });
    let outcome = SolveOutcome { status: Status::Limit, x: x.clone(), objective: 0.0, iterations: 0, seconds: 0.0, detail: "guess".into() };
    Solution { tr, x, stages: Vec::new(), outcome, eval_seconds: 0.0 }
}

#[test]
fn optimizer_table_is_uploaded_to_the_emulated_firmware() {
    let sol = guess_solution();
    let table = sol.gait_table();
    let r = emulate(Some(&table), &EmulateOptions { cycles: 1, ..EmulateOptions::default() })
        .unwrap_or_else(|e| panic!("the firmware refused the optimizer's table: {e}"));
    assert!(r.frames_sent > table.samples.len() as u64, "{r:?}");
    assert!(r.start_s.is_some(), "the firmware never started tracking: {:?}", r.transitions);
}

/// Slow in the test profile (72 hybrid simulations of a cycle for the
/// monodromy matrix): `cargo test -p strider-tests --test demo -- --ignored`.
#[test]
#[ignore]
fn simulation_floquet_and_report() {
    let sol = guess_solution();
    let c = demo::simulate(&sol).unwrap();
    assert!(c.max_joint_deviation_rad.is_finite());
    // the guess is not a periodic orbit; the analysis still gives a finite multiplier
    assert!(c.max_floquet_multiplier.is_some_and(|m| m.is_finite() && m > 0.0), "{c:?}");
    let s_h = sol.s_h_over_cycle(0.4);
    assert_eq!(s_h.len(), sol.trajectory(true).len());
    assert!(s_h.iter().all(|x| x.s_h.is_finite()), "two feet are down at every grid point");
    let r = DemoReport {
        backend: "none".into(),
        start: "guess".into(),
        optimization: sol.report("guess"),
        paper_nlp_size: [1621, 1100, 264],
        s_h,
        simulation: Some(c),
        simulation_error: None,
        emulation: None,
        emulation_error: Some("not run".into()),
        stage_seconds: [0.0; 4],
    };
    let md = demo::markdown(&r);
    for key in ["min S_H", "Floquet", "1621", "energy per metre", "not run"] {
        assert!(md.contains(key), "{key} missing from the report");
    }
}

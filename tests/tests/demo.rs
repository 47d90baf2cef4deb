//! The stages of `strider demo` on a trot that needs no solve (the heuristic
//! guess of `examples/quadruped-trot-demo.toml` as a "solution"): its gait table is
//! accepted by the emulated firmware over the real protocol (model hash,
//! joint names and limits of the firmware), the open-loop simulation and the
//! Floquet analysis run, and the report is written.

use std::sync::Arc;

use strider_host::demo::{self, DemoReport, ShippedSolution, TROT_SOLUTION, TROT_TOML};
use strider_host::emulate::{run as emulate, EmulateOptions};
use strider_host::optimize::{guess, GaitProblem, Setup, SolveOutcome, Solution, Status, Transcription};

fn guess_solution() -> Solution {
    let p = GaitProblem::from_toml(TROT_TOML, "trot").unwrap();
    let s = Arc::new(Setup::new(&p).unwrap());
    let tr = Transcription::new(s, &guess::uniform(&[1.0], p.grid.intervals));
    let x = guess::heuristic(&tr, &guess::GuessParams { step_length: p.guess.step_length, crouch: p.guess.crouch });
    let outcome = SolveOutcome::given(Status::Limit, x.clone(), "guess");
    Solution::at(tr, x, outcome)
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

/// The shipped solution, on its own grid.
fn shipped_solution() -> Solution {
    let sh: ShippedSolution = serde_json::from_str(TROT_SOLUTION).expect("shipped solution parses");
    sh.solution(&GaitProblem::from_toml(TROT_TOML, "trot").expect("problem parses")).expect("fits its problem")
}

/// The demo's simulate stage and report on the shipped trot (1–2 s: 40 spans
/// of 36 central differences each).
#[test]
fn simulation_floquet_and_report() {
    let sol = shipped_solution();
    let c = demo::simulate(&sol).unwrap();
    assert!(c.max_joint_deviation_rad.is_finite());
    assert!(c.segment_max_joint_deviation_rad.is_some_and(|d| d < 1e-3), "{c:?}");
    assert!(c.max_floquet_multiplier.is_some_and(|m| m.is_finite() && m > 1.0), "{c:?}");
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
        emulation_computed_torque: None,
        emulation_error: Some("not run".into()),
        stage_seconds: [0.0; 4],
        fallback: None,
        fig4: Vec::new(),
        fig4_error: Some("not run".into()),
    };
    let md = demo::markdown(&r);
    for key in ["min S_H", "Floquet", "span by span", "1621", "energy per metre", "not run"] {
        assert!(md.contains(key), "{key} missing from the report");
    }
}

/// The shipped solution (the demo's warm start) is a real solution of the
/// shipped problem: on its own grid it meets every constraint and bound to the
/// problem's constraint tolerance, and it trots at the problem's speed with
/// the paper's two diagonal legs down.
#[test]
fn shipped_solution_solves_the_shipped_problem() {
    let sh: ShippedSolution = serde_json::from_str(TROT_SOLUTION).unwrap();
    let p = GaitProblem::from_toml(TROT_TOML, "trot").unwrap();
    let s = Arc::new(Setup::new(&p).unwrap());
    let fracs = if sh.fracs.is_empty() { guess::uniform(&[1.0], p.grid.intervals) } else { sh.fracs.clone() };
    let tr = Transcription::new(s, &fracs);
    assert_eq!(tr.n, sh.x.len(), "{}", sh.generator);
    assert_eq!(tr.phases.iter().map(|pv| pv.n).sum::<usize>(), p.grid.intervals);
    let (viol, row) = tr.max_violation(&sh.x);
    assert!(viol < 1e-6, "max violation {viol:e} at {:?}", row.map(|r| tr.row_name(r)));
    let outcome = SolveOutcome::given(Status::Optimal, sh.x.clone(), "shipped");
    let sol = Solution::at(tr, sh.x.clone(), outcome);
    let r = sol.report("shipped");
    assert!((r.speed_mps - 0.15).abs() < 1e-6, "{}", r.speed_mps);
    assert!(r.energy_per_meter > 0.0 && r.energy_per_meter.is_finite(), "{}", r.energy_per_meter);
}

/// A robot that falls is not credited with the gait cycles that the
/// firmware's clock goes on counting over the frozen simulator: on the
/// event-driven plant under computed torque the shipped trot falls in its
/// first cycle (contact chatter, BENCHMARKS "Emulator"), so it completes
/// fewer cycles than asked. (Not zero: before the chatter error the
/// simulator stalls behind the control clock, and those steps still count;
/// BENCHMARKS, "The simulator falls behind the control clock".)
#[test]
fn a_fallen_robot_completes_no_further_cycles() {
    let table = shipped_solution().gait_table();
    // computed torque with the level base and the gains before the eleventh
    // session: this trot falls with them (`OutOfRange` 0.38 s into the
    // gait), and the simulator stops. (The tenth session used the
    // event-driven plant, where the old law also fell; under the present law
    // it does not fall there, and that plant's contact chatter then takes
    // minutes.)
    let mut opts = EmulateOptions { cycles: 4, ..EmulateOptions::default() };
    opts.configure = Some(|c| {
        c.ct_base = strider_firmware::control::BaseAcceleration::Level;
        (c.ct_kp, c.ct_kd, c.ct_joint_pd) = (900.0, 60.0, 1.0);
    });
    let r = emulate(Some(&table), &opts).unwrap();
    assert!(r.fell, "the case this test needs, a fall: {r:?}");
    assert!(r.cycles_completed < 4, "fell ({:?}) yet {} cycles completed", r.fall_reason, r.cycles_completed);
}

/// The shipped solution of the paper's 44-point trot
/// (`examples/quadruped-trot-solution.json`, IPOPT from the heuristic guess
/// by continuation over 10, 20 and 43 intervals) solves `examples/quadruped-trot.toml`: every constraint and
/// bound to 1e-6 on its 43 intervals, at the problem's speed, with the
/// paper's NLP size of Strider's transcription (BENCHMARKS "Quadruped").
#[test]
fn shipped_44_point_trot_solves_its_problem() {
    let sh: ShippedSolution = serde_json::from_str(include_str!("../../examples/quadruped-trot-solution.json")).unwrap();
    let p = GaitProblem::from_toml(include_str!("../../examples/quadruped-trot.toml"), "trot").unwrap();
    let sol = sh.solution(&p).unwrap_or_else(|e| panic!("{e:#}"));
    assert_eq!((sol.tr.n, sol.tr.phases[0].n), (5797, 43));
    let (viol, row) = sol.tr.max_violation(&sol.x);
    assert!(viol < 1e-6, "max violation {viol:e} at {:?}", row.map(|r| sol.tr.row_name(r)));
    let r = sol.report("44-point trot");
    assert!((r.speed_mps - 0.15).abs() < 1e-6, "{}", r.speed_mps);
    assert!((r.energy_per_meter - 0.0805).abs() < 1e-3, "{}", r.energy_per_meter);
}

/// The whole demo (the README's first command) with a 1 s budget for the
/// re-solve, which then falls back to the shipped solution: every stage
/// runs and the report folder holds the report, the optimizer's outputs and
/// Fig. 4, the energy-optimal trot beside the shipped stability-weighted
/// one, whose min S_H is the higher.
#[test]
fn the_demo_end_to_end() {
    let out = std::env::temp_dir().join(format!("strider-demo-e2e-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let o = demo::DemoOptions {
        out: out.clone(),
        backend: None,
        start: demo::DemoStart::Auto,
        cycles: 2,
        write_solution: None,
        max_optimize_seconds: 1.0,
        solution: None,
    };
    let mut lines = Vec::new();
    let r = demo::run(&o, &mut |l| lines.push(l.to_string())).unwrap_or_else(|e| panic!("{e:#}"));
    assert!(r.simulation.is_some(), "{:?}", r.simulation_error);
    assert!(r.emulation.is_some(), "{:?}", r.emulation_error);
    assert_eq!(r.fig4.len(), 2, "{:?}", r.fig4_error);
    let (energy, weighted) = (&r.fig4[0], &r.fig4[1]);
    assert!(weighted.min_s_h > energy.min_s_h, "{:?} vs {:?}", weighted.min_s_h, energy.min_s_h);
    assert!(weighted.energy_per_meter > energy.energy_per_meter, "the weighted trot costs more energy");
    assert!(energy.max_floquet_multiplier.is_some() && weighted.max_floquet_multiplier.is_some());
    for f in ["report.md", "report.json", "optimize/gait.json", "optimize/s_h.json", "optimize-weighted/s_h.json", "fig4/compare.md"] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("Fig. 4") && md.contains("stability-weighted"), "{md}");
    assert!(lines.iter().any(|l| l.starts_with("4/4 report")), "{lines:?}");
    let _ = std::fs::remove_dir_all(&out);
}

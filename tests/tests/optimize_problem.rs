//! The optimizer's problem files: every example parses and resolves; a bad
//! field is an error that names it; the report and gait table of a point
//! carry the required keys and validate.

use std::sync::Arc;
use strider_host::optimize::{guess, output, GaitProblem, Setup, SolveOutcome, Solution, Status, Transcription};

const EXAMPLES: [&str; 5] = [
    include_str!("../../examples/biped-walk-12mpm.toml"),
    include_str!("../../examples/biped-walk-20mpm.toml"),
    include_str!("../../examples/biped-walk-30mpm.toml"),
    include_str!("../../examples/biped-walk-40mpm.toml"),
    include_str!("../../examples/biped-walk-50mpm.toml"),
];

#[test]
fn examples_parse_and_resolve() {
    for (i, text) in EXAMPLES.iter().enumerate() {
        let p = GaitProblem::from_toml(text, "example").unwrap_or_else(|e| panic!("example {i}: {e}"));
        let s = Setup::new(&p).unwrap_or_else(|e| panic!("example {i}: {e}"));
        assert_eq!(s.model.nv(), 7);
        assert_eq!(s.actuated.len(), 4);
        assert_eq!(s.perm, vec![0, 1, 2, 5, 6, 3, 4]);
    }
}

#[test]
fn unknown_field_is_named() {
    let text = EXAMPLES[0].replace("[grid]\n", "[grid]\nfrobnicate = 3\n");
    let e = GaitProblem::from_toml(&text, "bad.toml").unwrap_err().to_string();
    assert!(e.contains("frobnicate"), "{e}");
    let text = EXAMPLES[0].replace("friction = 0.8", "friction = -1.0");
    let e = GaitProblem::from_toml(&text, "bad.toml").unwrap_err().to_string();
    assert!(e.contains("contact.friction"), "{e}");
    for bad in ["0.0", "-0.001", "nan", "inf"] {
        let text = EXAMPLES[0].replace("friction = 0.8", &format!("friction = 0.8\nmax_slide = {bad}"));
        let e = GaitProblem::from_toml(&text, "bad.toml").unwrap_err().to_string();
        assert!(e.contains("contact.max_slide"), "{bad}: {e}");
    }
    let text = EXAMPLES[0].replace("stance = [\"left_foot\"]", "stance = [\"left_hand\"]");
    let e = GaitProblem::from_toml(&text, "bad.toml").unwrap_err().to_string();
    assert!(e.contains("phases[0].stance") && e.contains("left_hand"), "{e}");
    let text = EXAMPLES[0].replace("mirror_joints = [[\"left_hip\", \"right_hip\"]", "mirror_joints = [[\"left_hop\", \"right_hip\"]");
    let p = GaitProblem::from_toml(&text, "bad.toml").unwrap();
    let e = Setup::new(&p).unwrap_err().to_string();
    assert!(e.contains("periodicity.mirror_joints") && e.contains("left_hop"), "{e}");
    let text = EXAMPLES[0].replace("ankle_torque = false", "ankle_torque = false\narmature = -1e-4");
    let e = GaitProblem::from_toml(&text, "bad.toml").unwrap_err().to_string();
    assert!(e.contains("robot.armature"), "{e}");
    // a good armature reaches every actuated joint of the model, not the base
    let text = EXAMPLES[0].replace("ankle_torque = false", "ankle_torque = false\narmature = 2e-4");
    let s = Setup::new(&GaitProblem::from_toml(&text, "arm.toml").unwrap()).unwrap();
    let root_nv = s.model.bodies[0].nv();
    assert!(s.model.armature()[root_nv..].iter().all(|a| *a == 2e-4));
    assert!(s.model.armature()[..root_nv].iter().all(|a| *a == 0.0));
    let text = EXAMPLES[0].replace("backend = \"ripopt\"", "backend = \"snopt\"");
    let e = GaitProblem::from_toml(&text, "bad.toml").unwrap_err().to_string();
    assert!(e.contains("solver.backend"), "{e}");
}

#[test]
fn guess_report_and_gait_table() {
    let mut p = GaitProblem::from_toml(EXAMPLES[1], "biped-walk-20mpm.toml").unwrap();
    p.grid.intervals = 8;
    p.grid.refine_from.clear();
    let s = Arc::new(Setup::new(&p).unwrap());
    let tr = Transcription::new(s, &guess::uniform(&[1.0], 8));
    let x = guess::heuristic(&tr, &guess::GuessParams { step_length: None, crouch: None });
    for (i, xi) in x.iter().enumerate() {
        assert!(*xi >= tr.xl[i] - 1e-12 && *xi <= tr.xu[i] + 1e-12, "guess outside the bounds at {i}");
    }
    let outcome = SolveOutcome::given(Status::Limit, x.clone(), "guess");
    let sol = Solution::at(tr, x, outcome);
    let r = sol.report("guess");
    let v = serde_json::to_value(&r).unwrap();
    for key in [
        "status", "variables", "equality_constraints", "inequality_constraints", "jacobian_nonzeros", "iterations",
        "solve_seconds", "objective", "max_violation", "speed_mps", "step_length_m", "period_s", "energy_per_meter",
        "min_s_h", "max_floquet_multiplier",
    ] {
        assert!(v.get(key).is_some(), "report lacks {key}");
    }
    assert!((r.speed_mps - 1.0 / 3.0).abs() < 1e-9, "{}", r.speed_mps);
    assert_eq!(r.status, "limit");
    assert!(!r.violated.is_empty(), "an unconverged point names its violated constraints");
    let table = sol.gait_table();
    assert_eq!(table.joints.len(), 4);
    assert_eq!(table.samples.len(), 16, "two mirrored halves of 8 intervals");
    table.validate().unwrap();
    let traj = sol.trajectory(true);
    // the second half mirrors the first: left hip then equals the right hip half a period earlier
    assert!((traj[9].q[3] - traj[0].q[5]).abs() < 1e-12);
    let _ = output::Report::clone(&r);
}

//! Quadruped gaits in the optimizer: the four example schedules (trot, pace,
//! amble, bound) on the built-in quadruped resolve and transcribe, their
//! mirror maps are the left/right reflection, the heuristic guess is finite
//! and within its bounds, the gait table of an optimized quadruped is accepted
//! by the firmware link's own checks (model hash, joint names, actuator
//! limits), and a URDF robot (Solo-12) transcribes and evaluates too.

use std::sync::Arc;

use strider_firmware::control::{quadruped as fq, quadruped_link_config};
use strider_host::optimize::{guess, GaitProblem, Setup, SolveOutcome, Solution, Status, Transcription};
use strider_shared::gait::{check_header, check_order, check_sample, Expect};

const EXAMPLES: [(&str, &str); 4] = [
    ("trot", include_str!("../../examples/quadruped-trot.toml")),
    ("pace", include_str!("../../examples/quadruped-pace.toml")),
    ("amble", include_str!("../../examples/quadruped-amble.toml")),
    ("bound", include_str!("../../examples/quadruped-bound.toml")),
];

fn transcribe(p: &GaitProblem) -> Transcription {
    let s = Arc::new(Setup::new(p).unwrap_or_else(|e| panic!("{}: {e}", p.name)));
    let shares: Vec<f64> = p.phases.iter().map(|ph| ph.grid_share).collect();
    Transcription::new(s, &guess::uniform(&shares, p.grid.intervals))
}

fn heuristic(tr: &Transcription, p: &GaitProblem) -> Vec<f64> {
    guess::heuristic(tr, &guess::GuessParams { step_length: p.guess.step_length, crouch: p.guess.crouch })
}

#[test]
fn schedules_resolve_transcribe_and_evaluate() {
    for (name, text) in EXAMPLES {
        let p = GaitProblem::from_toml(text, name).unwrap_or_else(|e| panic!("{name}: {e}"));
        let tr = transcribe(&p);
        let s = &tr.s;
        assert_eq!((s.model.nv(), s.actuated.len(), s.feet.len()), (18, 12, 4), "{name}");
        // 44 intervals (43 for the one-phase half cycles: 44 grid points)
        let intervals: usize = tr.phases.iter().map(|pv| pv.n).sum();
        let grid_points: usize = tr.phases.iter().map(|pv| pv.n + 1).sum();
        assert!(grid_points == 44 || intervals == 44, "{name}: {intervals} intervals");
        // every phase has two feet on the ground (S_H is defined)
        assert!(s.phases.iter().all(|ph| ph.stance.len() == 2), "{name}");
        let x = heuristic(&tr, &p);
        for (i, xi) in x.iter().enumerate() {
            assert!(xi.is_finite() && *xi >= tr.xl[i] - 1e-12 && *xi <= tr.xu[i] + 1e-12, "{name}: guess outside its bounds at {i}");
        }
        let e = tr.eval(&x, true);
        assert!(e.f.is_finite() && e.f > 0.0, "{name}: objective {}", e.f);
        assert!(e.g.iter().all(|g| g.is_finite()), "{name}: constraints");
        assert!(e.jac.iter().all(|g| g.is_finite()) && e.grad.iter().all(|g| g.is_finite()), "{name}: derivatives");
        assert_eq!(e.jac.len(), tr.jrow.len());
        let (eq, ineq) = tr.counts();
        eprintln!("{name}: {} variables, {eq} equality, {ineq} inequality constraints, {} jacobian nonzeros", tr.n, tr.jrow.len());
    }
}

/// The half-cycle mirror of the trot and pace is the reflection about the
/// sagittal plane: it swaps left and right legs, negates the lateral base
/// coordinates (y, roll, yaw) and the abductions, and maps the standing
/// posture onto itself; the full-cycle gaits have no mirror.
#[test]
fn mirror_is_the_sagittal_reflection() {
    let stand = strider_host::robots::quadruped::standing_configuration();
    for (name, text) in EXAMPLES {
        let p = GaitProblem::from_toml(text, name).unwrap();
        let s = Setup::new(&p).unwrap();
        if !s.half {
            assert!(matches!(name, "amble" | "bound"), "{name}");
            continue;
        }
        // FL (6..9) <-> FR (9..12), HL (12..15) <-> HR (15..18)
        let perm: Vec<usize> = (0..6).chain(9..12).chain(6..9).chain(15..18).chain(12..15).collect();
        assert_eq!(s.perm, perm, "{name}");
        for i in 0..18 {
            let negated = matches!(i, 1 | 3 | 5 | 6 | 9 | 12 | 15);
            assert_eq!(s.sign[i], if negated { -1.0 } else { 1.0 }, "{name}: sign of {i}");
        }
        assert_eq!(s.foot_perm, vec![1, 0, 3, 2]);
        let m = s.mirror(&stand);
        for i in 0..18 {
            assert!((m[i] - stand[i]).abs() < 1e-12, "{name}: the standing posture is symmetric ({i})");
        }
        // a tilted, sideways state: the mirror is an involution and flips roll
        let mut q = stand.to_vec();
        q[1] = 0.01;
        q[3] = 0.05;
        q[6] = 0.1;
        let mq = s.mirror(&q);
        assert_eq!((mq[1], mq[3], mq[9]), (-0.01, -0.05, -0.1));
        assert_eq!(s.mirror(&mq), q);
    }
}

/// The gait table of the trot (here its heuristic guess: the same code path
/// as an optimized one) carries the firmware's model hash, joint names and
/// limits, and passes the checks of the firmware link (`check_header` with the
/// firmware's own expectation, `check_sample`, `check_order`).
#[test]
fn quadruped_gait_table_is_accepted_by_the_firmware_link() {
    let p = GaitProblem::from_toml(EXAMPLES[0].1, "trot").unwrap();
    let tr = transcribe(&p);
    let x = heuristic(&tr, &p);
    let outcome = SolveOutcome::given(Status::Limit, x.clone(), "guess");
    let sol = Solution::at(tr, x, outcome);
    let table = sol.gait_table();
    assert_eq!(table.model_hash, fq::QUADRUPED.hash());
    let names: Vec<&str> = table.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, fq::JOINT_NAMES);
    assert_eq!(table.feet, fq::FEET);
    let cfg = quadruped_link_config(0, [0, 1, 0]).unwrap();
    let (header, samples) = table.to_wire().unwrap_or_else(|e| panic!("{e}"));
    let expect = Expect {
        schema_hash: strider_shared::schema::SCHEMA_HASH,
        model_hash: cfg.model_hash,
        joint_count: cfg.joint_count,
        actuator_limits: &cfg.actuator_limits[..fq::NJ],
    };
    check_header(&header, &expect).unwrap_or_else(|e| panic!("{e:?}"));
    for (i, s) in samples.iter().enumerate() {
        check_sample(&header, i as u16, s).unwrap_or_else(|e| panic!("sample {i}: {e:?}"));
    }
    check_order(samples.iter()).unwrap();
    // a URDF robot keeps the joint-names hash (no firmware description of it)
    assert_ne!(table.model_hash, strider_shared::hash::joint_names_hash(sol.tr.s.actuated_names.iter().map(|n| n.as_str())));
}

const SOLO_TROT: &str = r#"
name = "Solo-12 trot"
[robot]
urdf = "/work/shared/reference/urdf/solo12.urdf"
base = "free_flyer_bryant"
feet = ["FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT"]
[[phases]]
name = "FL+HR stance"
stance = ["FL_FOOT", "HR_FOOT"]
min_duration = 0.05
max_duration = 0.5
[periodicity]
kind = "half"
mirror_joints = [["FL_HAA", "FR_HAA"], ["FL_HFE", "FR_HFE"], ["FL_KFE", "FR_KFE"], ["HL_HAA", "HR_HAA"], ["HL_HFE", "HR_HFE"], ["HL_KFE", "HR_KFE"]]
mirror_feet = [["FL_FOOT", "FR_FOOT"], ["HL_FOOT", "HR_FOOT"]]
mirror_negate = ["root_joint[1]", "root_joint[3]", "root_joint[5]", "FL_HAA", "FR_HAA", "HL_HAA", "HR_HAA"]
[speed]
fixed = 0.3
[objective]
torque_squared = 1.0
[bounds]
torque = 3.0
[grid]
intervals = 12
[guess]
step_length = 0.06
[guess.posture]
FL_HFE = 0.8
FL_KFE = -1.6
FR_HFE = 0.8
FR_KFE = -1.6
HL_HFE = -0.8
HL_KFE = 1.6
HR_HFE = -0.8
HR_KFE = 1.6
"#;

/// The optimizer is not tied to the built-in robots: Solo-12 from its URDF
/// (Bryant base) transcribes with the same trot schedule, its guess puts the
/// stance feet on the ground, and the problem evaluates with finite
/// derivatives.
#[test]
fn solo12_urdf_trot_builds_and_evaluates() {
    let path = "/work/shared/reference/urdf/solo12.urdf";
    if !std::path::Path::new(path).exists() {
        eprintln!("skipped: {path} not on this machine");
        return;
    }
    let p = GaitProblem::from_toml(SOLO_TROT, "solo12-trot").unwrap();
    let tr = transcribe(&p);
    assert_eq!((tr.s.model.nv(), tr.s.actuated.len()), (18, 12));
    assert_eq!(tr.s.foot_perm, vec![1, 0, 3, 2]);
    let x = heuristic(&tr, &p);
    let e = tr.eval(&x, true);
    assert!(e.f.is_finite() && e.g.iter().all(|g| g.is_finite()) && e.jac.iter().all(|g| g.is_finite()));
    // the guess meets the touchdown heights of its start (feet at z = 0)
    let (viol, _) = tr.max_violation(&x);
    assert!(viol.is_finite());
    let start_rows: Vec<(String, f64)> = tr.violated(&x, 1e-3).into_iter().filter(|(n, _)| n.contains("touchdown")).collect();
    assert!(start_rows.is_empty(), "{start_rows:?}");
    // the guess starts from `guess.posture`, not from Solo's straight neutral
    // legs: every knee of every point bends the way the posture does
    let kfe: Vec<usize> = ["FL_KFE", "FR_KFE", "HL_KFE", "HR_KFE"]
        .iter()
        .map(|n| tr.s.actuated_names.iter().position(|a| a == n).unwrap() + 6)
        .collect();
    assert_eq!(tr.s.stand[kfe[0]], -1.6);
    assert!(tr.s.stand[2] > 0.1, "the base lowered onto the bent legs: z = {}", tr.s.stand[2]);
    for pv in &tr.phases {
        for j in 0..=2 * pv.n {
            let q = &x[pv.q(j)..pv.q(j) + 18];
            assert!(q[kfe[0]] < -0.5 && q[kfe[1]] < -0.5 && q[kfe[2]] > 0.5 && q[kfe[3]] > 0.5, "knees {:?}", kfe.iter().map(|&i| q[i]).collect::<Vec<_>>());
        }
    }
    // a posture names a joint of the robot and stays within its bounds
    for (bad, why) in [("FL_KNEE = 1.0", "no joint `FL_KNEE`"), ("FL_KFE = 20.0", "within its bounds"), ("root_joint = 0.1", "places the base")] {
        let text = SOLO_TROT.replace("FL_KFE = -1.6", bad);
        let e = Setup::new(&GaitProblem::from_toml(&text, "solo12-trot").unwrap()).err().map(|e| e.to_string()).unwrap_or_default();
        assert!(e.contains("guess.posture") && e.contains(why), "{bad}: {e}");
    }
}

/// The torque unit is checked and scales the torque variables: the same
/// guess in N·m whatever the unit.
#[test]
fn torque_unit_is_checked_and_scales_the_controls() {
    let text = EXAMPLES[0].1.replace("torque_unit = 0.2", "torque_unit = -1.0");
    let e = GaitProblem::from_toml(&text, "bad.toml").unwrap_err().to_string();
    assert!(e.contains("solver.torque_unit"), "{e}");
    let mut torques = Vec::new();
    for unit in ["0.2", "50.0"] {
        let mut p = GaitProblem::from_toml(&EXAMPLES[0].1.replace("torque_unit = 0.2", &format!("torque_unit = {unit}")), "trot").unwrap();
        p.grid.intervals = 6;
        p.grid.refine_from.clear();
        let tr = transcribe(&p);
        let x = heuristic(&tr, &p);
        let outcome = SolveOutcome::given(Status::Limit, x.clone(), "guess");
        let sol = Solution::at(tr, x, outcome);
        torques.push(sol.trajectory(false)[2].u.clone());
    }
    for (a, b) in torques[0].iter().zip(&torques[1]) {
        assert!((a - b).abs() < 1e-9 * (1.0 + a.abs()), "{a} vs {b} N·m");
    }
    assert!(torques[0].iter().any(|u| u.abs() > 1e-3), "the guess holds the robot up: {:?}", torques[0]);
}

/// A full-cycle 3-D gait can be shifted sideways at no cost, so its base's
/// lateral position is pinned at the start, as its forward one is; a half
/// cycle's mirror map (`y → −y`) already fixes it, so it stays free there.
#[test]
fn a_full_cycle_pins_the_lateral_position_at_the_start() {
    for (name, text) in EXAMPLES {
        let p = GaitProblem::from_toml(text, name).unwrap();
        let tr = transcribe(&p);
        let s = &tr.s;
        let y0 = tr.phases[0].q(0) + 1;
        let y1 = tr.phases[0].q(2) + 1;
        let full = p.periodicity.kind == strider_host::optimize::problem::PeriodKind::Full;
        assert_eq!(s.y_index, full.then_some(1), "{name}");
        if full {
            assert_eq!((tr.xl[y0], tr.xu[y0]), (0.0, 0.0), "{name}: y at the start");
        } else {
            assert!(tr.xl[y0] < -1.0 && tr.xu[y0] > 1.0, "{name}: y at the start is free");
        }
        assert!(tr.xl[y1] < -1.0 && tr.xu[y1] > 1.0, "{name}: y later is free");
    }
}

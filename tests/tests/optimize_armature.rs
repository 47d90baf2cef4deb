//! The drives' rotor inertia in the gait problem (`robot.armature`): the
//! shipped IPOPT solution of `examples/quadruped-trot-armature-demo.toml`
//! meets every constraint of its problem, and the same trajectory misses the
//! dynamics of the armature-free problem (`quadruped-trot-demo.toml`) by the
//! armature's share of the torques: the armature reaches the transcription's
//! dynamics through the firmware's CRBA, and the gait was optimized with it.
//! The stability-weighted trot of Fig. 4 on the same robot
//! (`quadruped-trot-stability-armature-demo.toml`) meets its problem too and
//! has the higher min S_H.

use std::sync::Arc;

use strider_host::demo::{ShippedSolution, TROT_TOML};
use strider_host::optimize::{guess, GaitProblem, Setup, SolveOutcome, Solution, Status, Transcription};

const ARMATURE_TOML: &str = include_str!("../../examples/quadruped-trot-armature-demo.toml");
const ARMATURE_SOLUTION: &str = include_str!("../../examples/quadruped-trot-armature-demo-solution.json");
const WEIGHTED_TOML: &str = include_str!("../../examples/quadruped-trot-stability-armature-demo.toml");
const WEIGHTED_SOLUTION: &str = include_str!("../../examples/quadruped-trot-stability-armature-demo-solution.json");

fn violation(problem: &str, sh: &ShippedSolution) -> (f64, String, Transcription) {
    let p = GaitProblem::from_toml(problem, "trot").unwrap();
    let s = Arc::new(Setup::new(&p).unwrap());
    let fracs = if sh.fracs.is_empty() { guess::uniform(&[1.0], p.grid.intervals) } else { sh.fracs.clone() };
    let tr = Transcription::new(s, &fracs);
    assert_eq!(tr.n, sh.x.len(), "{}", sh.generator);
    let (viol, row) = tr.max_violation(&sh.x);
    let name = row.map(|r| tr.row_name(r)).unwrap_or_default();
    (viol, name, tr)
}

#[test]
fn the_armature_trot_solves_its_problem_and_not_the_rigid_one() {
    let sh: ShippedSolution = serde_json::from_str(ARMATURE_SOLUTION).unwrap();
    let (viol, row, tr) = violation(ARMATURE_TOML, &sh);
    assert!(viol < 1e-6, "max violation {viol:e} at {row}");
    assert!(tr.s.model.armature()[6..].iter().all(|a| *a == 1e-4) && tr.s.model.armature()[..6].iter().all(|a| *a == 0.0));
    let (rigid, rigid_row, _) = violation(TROT_TOML, &sh);
    eprintln!("armature trot: violation {viol:.2e} on its problem, {rigid:.2e} on the rigid one (at {rigid_row})");
    assert!(rigid > 1e-4, "the rigid problem's violation {rigid:e} at {rigid_row}");
    let outcome = SolveOutcome::given(Status::Optimal, sh.x.clone(), "shipped");
    let r = Solution::at(tr, sh.x.clone(), outcome).report("shipped");
    assert!((r.speed_mps - 0.15).abs() < 1e-6, "{}", r.speed_mps);
    assert!(r.energy_per_meter > 0.0 && r.energy_per_meter.is_finite(), "{}", r.energy_per_meter);
}

#[test]
fn the_weighted_armature_trot_has_the_higher_min_s_h() {
    let report = |problem: &str, solution: &str| {
        let sh: ShippedSolution = serde_json::from_str(solution).unwrap();
        let (viol, row, tr) = violation(problem, &sh);
        assert!(viol < 1e-6, "max violation {viol:e} at {row}");
        let outcome = SolveOutcome::given(Status::Optimal, sh.x.clone(), "shipped");
        Solution::at(tr, sh.x.clone(), outcome).report("shipped")
    };
    let energy = report(ARMATURE_TOML, ARMATURE_SOLUTION);
    let weighted = report(WEIGHTED_TOML, WEIGHTED_SOLUTION);
    let (se, sw) = (energy.min_s_h.unwrap(), weighted.min_s_h.unwrap());
    eprintln!("armature trots: energy-optimal {:.4} J/m, min S_H {se:.6}; weighted {:.4} J/m, min S_H {sw:.6}", energy.energy_per_meter, weighted.energy_per_meter);
    assert!(sw > 1.03 * se, "weighted min S_H {sw} vs {se}");
}

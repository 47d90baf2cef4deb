//! Every shipped optimized trot of the quadruped (issue 7: the demo's
//! energy-optimal trot, the stability-weighted trot of Fig. 4, the paper's
//! 44-point trot) runs 10 cycles on the emulated firmware (software in the
//! loop, over the wire protocol) without falling: PD on the joints with the
//! table's feed-forward torques, on the time-stepping plant.
//!
//! Measured (BENCHMARKS.md, "Emulator"): 10 cycles each, tracking RMS
//! 0.013 rad, the torso covering 80–81 % of the table's planned distance. Under computed torque the same tables fall within the first
//! cycle; that is recorded there, not asserted here.

use strider_firmware::control::Law;
use strider_host::demo::{ShippedSolution, TROT_SOLUTION, TROT_TOML, WEIGHTED_SOLUTION, WEIGHTED_TOML};
use strider_host::emulate::{run as emulate, EmulateOptions, EmulateReport, PlantKind};
use strider_host::optimize::GaitProblem;

fn table(solution: &str, problem: &str) -> strider_host::gait::GaitTable {
    let sh: ShippedSolution = serde_json::from_str(solution).expect("shipped solution parses");
    let p = GaitProblem::from_toml(problem, "trot").expect("problem parses");
    sh.solution(&p).expect("fits its problem").gait_table()
}

fn run_pd(name: &str, solution: &str, problem: &str) -> EmulateReport {
    let t = table(solution, problem);
    let r = emulate(Some(&t), &EmulateOptions { cycles: 10, law: Law::PdFeedForward, ..EmulateOptions::default() }).unwrap();
    eprintln!(
        "{name}: fell {} ({:?}), {} cycles, rms {:.4} rad, walked {:.3} of {:.3} m",
        r.fell, r.fall_reason, r.cycles_completed, r.tracking_rms_all_rad, r.distance_m, r.planned_distance_m
    );
    assert_eq!(r.plant, PlantKind::TimeStepping);
    assert!(!r.fell, "{name}: {:?}", r.fall_reason);
    assert_eq!(r.final_mode, "Track", "{name}: {:?}", r.transitions);
    assert!(r.cycles_completed >= 10, "{name}: {}", r.cycles_completed);
    assert!(r.tracking_rms_all_rad < 0.03, "{name}: rms {}", r.tracking_rms_all_rad);
    assert!(r.distance_m > 0.6 * r.planned_distance_m && r.distance_m < 1.2 * r.planned_distance_m, "{name}: walked {} of {}", r.distance_m, r.planned_distance_m);
    assert_eq!(r.plant_lag_s, 0.0, "the robot's time is the control clock");
    r
}

#[test]
fn the_energy_optimal_demo_trot_runs_10_cycles() {
    run_pd("energy-optimal demo trot", TROT_SOLUTION, TROT_TOML);
}

#[test]
fn the_stability_weighted_trot_of_fig_4_runs_10_cycles() {
    run_pd("stability-weighted trot", WEIGHTED_SOLUTION, WEIGHTED_TOML);
}

#[test]
fn the_44_point_trot_runs_10_cycles() {
    run_pd(
        "44-point trot",
        include_str!("../../examples/quadruped-trot-solution.json"),
        include_str!("../../examples/quadruped-trot.toml"),
    );
}

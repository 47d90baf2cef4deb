//! The emulator is not tied to the built-in quadruped: Solo-12 from its URDF
//! (`../shared/reference/urdf/solo12.urdf`, via `STRIDER_REFERENCE_DIR`) runs
//! under the firmware's controller, software in the loop, with the gait
//! table the optimizer made for it (`examples/solo12-trot-gait.json`, from
//! `strider optimize examples/solo12-trot.toml --backend ipopt --hessian
//! exact`).
//!
//! What is checked: the controller holds Solo standing (its model, cast from
//! the host's, carries the plant's weight); the link accepts Solo's table
//! (model hash of its joint names, its actuator limits); and Solo walks it
//! for 10 cycles under both laws (BENCHMARKS.md, "Solo-12 in the emulator").

use std::path::PathBuf;

use strider_firmware::control::Law;
use strider_host::emulate::{run, EmuRobot, EmulateOptions};
use strider_host::gait::GaitTable;

fn solo() -> Option<EmuRobot> {
    let Some(dir) = std::env::var_os("STRIDER_REFERENCE_DIR").map(PathBuf::from) else {
        println!("skipped: STRIDER_REFERENCE_DIR is not set (the URDF is there)");
        return None;
    };
    let feet = ["FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT"].map(String::from).to_vec();
    Some(EmuRobot::Urdf { path: dir.join("urdf/solo12.urdf"), feet })
}

fn table() -> GaitTable {
    GaitTable::load(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../examples/solo12-trot-gait.json")).expect("examples/solo12-trot-gait.json")
}

#[test]
fn solo12_stands_under_the_firmware_controller() {
    let Some(robot) = solo() else { return };
    for law in [Law::ComputedTorque, Law::PdFeedForward] {
        let opts = EmulateOptions { law, stand_s: 1.0, stand_only: true, robot: robot.clone(), ..EmulateOptions::default() };
        let r = run(None, &opts).unwrap();
        assert!(!r.fell, "{law:?}: fell standing: {:?}", r.fall_reason);
        assert!(r.transitions.iter().all(|t| t.to != "Damp" && t.to != "Fault"), "{law:?}: {:?}", r.transitions);
    }
}

#[test]
fn solo12_walks_its_optimized_trot_for_ten_cycles() {
    let Some(robot) = solo() else { return };
    let t = table();
    assert_eq!(t.joints.len(), 12);
    assert_eq!(t.model_hash, t.joint_names_hash(), "a URDF robot's table carries the hash of its joint names");
    for law in [Law::PdFeedForward, Law::ComputedTorque] {
        let opts = EmulateOptions { law, cycles: 10, robot: robot.clone(), ..EmulateOptions::default() };
        let r = run(Some(&t), &opts).unwrap();
        eprintln!(
            "solo12 {law:?}: fell {} ({:?}), {} cycles, {:.3} m of {:.3} m, rms {:.4} rad, stance {}",
            r.fell, r.fall_reason, r.cycles_completed, r.distance_m, r.planned_distance_m, r.tracking_rms_all_rad, r.stance
        );
        assert!(r.stance.contains("first posture"), "stood in the table's first posture, not: {}", r.stance);
        assert!(!r.fell, "{law:?}: fell: {:?}", r.fall_reason);
        assert_eq!(r.cycles_completed, 10, "{law:?}");
        assert!(r.tracking_rms_all_rad < 0.15, "{law:?}: rms {}", r.tracking_rms_all_rad);
        // forward, at least 80 % of the planned 10 cycles of 2 × 8 cm
        assert!(r.planned_distance_m > 1.5 && r.planned_distance_m < 1.8, "planned {}", r.planned_distance_m);
        assert!(r.distance_m > 0.8 * r.planned_distance_m, "{law:?}: walked {} of {}", r.distance_m, r.planned_distance_m);
    }
}

/// A foot frame the URDF does not have is an error that names it.
#[test]
fn a_urdf_robot_without_the_foot_frame_is_an_error() {
    let Some(EmuRobot::Urdf { path, .. }) = solo() else { return };
    let robot = EmuRobot::Urdf { path, feet: ["FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_TOE"].map(String::from).to_vec() };
    let e = run(None, &EmulateOptions { stand_only: true, robot, ..EmulateOptions::default() }).err().expect("no HR_TOE");
    assert!(format!("{e:#}").contains("HR_TOE"), "{e:#}");
}

/// `strider emulate --urdf` as anyone would run it: exit 0 (not fallen) on
/// Solo's table for two cycles; with `--pil` (the board carries the built-in
/// quadruped only) an error that says so.
#[test]
fn the_cli_emulates_a_urdf_robot() {
    use strider_host::cli::emulate::{run as cli, EmulateArgs, LawArg};
    use strider_host::emulate::PlantKind;
    let Some(EmuRobot::Urdf { path, .. }) = solo() else { return };
    let args = |pil: bool| EmulateArgs {
        gait: PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../examples/solo12-trot-gait.json"),
        cycles: 2,
        loss: 0.0,
        corrupt: 0.0,
        mode: if pil { LawArg::Ct } else { LawArg::Pd },
        noise_q: 0.0,
        noise_v: 0.0,
        delay: 0,
        seed: 1,
        kd: strider_host::emulate::STABLE_KD,
        knee_gains: None,
        firmware_gains: false,
        measured_contacts: false,
        default_stance: false,
        pil,
        board: None,
        plant: PlantKind::default(),
        armature: 0.0,
        urdf: Some(path.clone()),
        json: true,
    };
    assert_eq!(cli(args(false)).unwrap(), 0, "exit code 0: not fallen");
    let e = cli(args(true)).err().expect("--pil with --urdf is refused");
    assert!(format!("{e:#}").contains("--urdf"), "{e:#}");
}

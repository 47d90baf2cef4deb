//! Processor in the loop: the board firmware in `qemu-system-arm -machine
//! mps2-an500` tracks the constructed trot in lock-step with the simulator,
//! and ends where software in the loop ends.
//!
//! Why the tolerance is tight: the board runs the same controller source as
//! software in the loop, in f32 on both sides, with the same libm (the
//! firmware's `Real` takes sin/cos/sqrt from the `libm` crate, not from the
//! platform), IEEE-754 single precision on the Cortex-M7's FPU (round to
//! nearest, no flush-to-zero by default) as on x86-64 SSE, and Rust does not
//! fuse multiply-adds on its own. So each step's torques are expected to be
//! the same bits, and the f64 simulator then integrates the same trajectory;
//! the report's figures (distance, tracking error, S_H) are compared to 1e-9,
//! which a single differing torque bit early in a 2000-step walk would exceed
//! (the tracking errors react to a 1e-7 torque change within a few steps at
//! this robot's 3e-5 kg·m² shank inertia).
//!
//! Needs `qemu-system-arm` (scripts/install-qemu.sh) and the
//! `thumbv7em-none-eabihf` target: with `CI=true` a missing one fails the
//! test with a message that says what to install, elsewhere the test is
//! skipped with that message.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use strider_host::emulate::pil::{self, PilOptions};
use strider_host::emulate::trot_table::{trot_table, TrotParams};
use strider_host::emulate::{run, EmulateOptions, EmulateReport, PlantKind};
use strider_host::gait::GaitTable;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

fn skip_or_fail(msg: String) {
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("CI=true and {msg}");
    }
    // straight to the process's stderr: libtest's capture would hide an eprintln
    let _ = writeln!(std::io::stderr(), "SKIPPED (not CI): {msg}");
}

/// The board's ELF, or why it cannot be had.
fn board() -> Result<PathBuf, String> {
    pil::qemu_version("qemu-system-arm").map_err(|e| format!("{e:#}"))?;
    pil::build_board().map_err(|e| format!("{e:#}"))
}

fn close(what: &str, a: f64, b: f64, tol: f64) {
    assert!((a - b).abs() <= tol * (1.0 + a.abs().max(b.abs())), "{what}: SIL {a} vs PIL {b}");
}

fn compare(sil: &EmulateReport, pil: &EmulateReport) {
    const TOL: f64 = 1e-9;
    assert_eq!(sil.fell, pil.fell, "fell: SIL {:?} PIL {:?}", sil.fall_reason, pil.fall_reason);
    close("distance_m", sil.distance_m, pil.distance_m, TOL);
    close("final_height_m", sil.final_height_m, pil.final_height_m, TOL);
    close("tracking_rms_all_rad", sil.tracking_rms_all_rad, pil.tracking_rms_all_rad, TOL);
    for (j, (a, b)) in sil.tracking_rms_rad.iter().zip(&pil.tracking_rms_rad).enumerate() {
        close(&format!("tracking_rms_rad[{j}]"), *a, *b, TOL);
    }
    for (j, (a, b)) in sil.tracking_max_rad.iter().zip(&pil.tracking_max_rad).enumerate() {
        close(&format!("tracking_max_rad[{j}]"), *a, *b, TOL);
    }
    close("min_s_h", sil.min_s_h.unwrap(), pil.min_s_h.unwrap(), TOL);
    assert_eq!(sil.track_steps, pil.track_steps);
    assert_eq!(sil.cycles_completed, pil.cycles_completed);
    assert_eq!(sil.start_s, pil.start_s);
    assert_eq!(sil.gait_start_s, pil.gait_start_s);
    assert_eq!(sil.frames_sent, pil.frames_sent, "the host's frames");
    assert_eq!(sil.frames_retransmitted, pil.frames_retransmitted);
    assert_eq!(sil.frames_received_from_firmware, pil.frames_received_from_firmware, "the firmware's frames");
    let modes = |r: &EmulateReport| r.transitions.iter().map(|t| (t.t_s, t.from.clone(), t.to.clone(), t.cause.clone())).collect::<Vec<_>>();
    assert_eq!(modes(sil), modes(pil));
    // the board's telemetry showed every transition (none fell in a counter gap)
    assert_eq!((sil.missed_transitions, pil.missed_transitions), (0, 0));
}

/// `table` under `opts` in software in the loop and with the board in QEMU
/// (300 s wall limit): both reports, after checking that the board did not
/// fall and ended where software in the loop ended ([`compare`]). `None`
/// (the test skipped) where QEMU or the target is missing outside CI.
fn sil_and_pil(table: &GaitTable, opts: &EmulateOptions) -> Option<(EmulateReport, EmulateReport)> {
    let elf = match board() {
        Ok(e) => e,
        Err(msg) => {
            skip_or_fail(msg);
            return None;
        }
    };
    let sil = run(Some(table), opts).unwrap();
    let mut o = PilOptions::new(elf);
    o.wall_limit = Duration::from_secs(300);
    let t0 = Instant::now();
    let pil = pil::run(Some(table), opts, &o).unwrap();
    let wall = t0.elapsed();
    eprintln!("SIL: {sil:?}\nPIL ({wall:?} wall): {pil:?}");
    assert!(!pil.fell, "{:?}", pil.fall_reason);
    compare(&sil, &pil);
    Some((sil, pil))
}

/// The constructed trot (`examples/quadruped-trot.json`, 0.46 s period) for
/// five cycles (2.3 s of control time) with computed torque, the board in
/// QEMU: not fallen, the same run as software in the loop, and the board's
/// instructions per control step.
#[test]
fn pil_trot_5_cycles_in_qemu_matches_sil() {
    let table = trot_table(&TrotParams::default());
    let opts = EmulateOptions { cycles: 5, watchdog: pil::BOARD_WATCHDOG, ..EmulateOptions::default() };
    let Some((sil, pil)) = sil_and_pil(&table, &opts) else { return };
    assert_eq!(pil.final_mode, "Track");
    assert!(pil.cycles_completed >= 5, "{}", pil.cycles_completed);
    // every Track and Hold step was counted by the board, none in SIL
    assert!(sil.instructions_per_step.is_none());
    let track = pil.instructions_per_step.expect("instructions per Track step");
    // Track steps: the approach to the table's first sample, then the gait
    let approach = ((pil.gait_start_s.unwrap() - pil.start_s.unwrap()) * 1e3).round() as u64;
    assert_eq!(track.steps, pil.track_steps + approach, "{track:?}");
    let hold = pil.instructions_per_hold_step.expect("instructions per Hold step");
    assert!(hold.steps > 50, "{hold:?}");
    // the budget for the whole step on the quadruped
    assert!(track.min > 5_000 && track.max < 60_000, "{track:?}");
    // the JSON report has the key with --pil only
    assert!(serde_json::to_value(&pil).unwrap().get("instructions_per_step").is_some());
    assert!(serde_json::to_value(&sil).unwrap().get("instructions_per_step").is_none());
}

/// The trot optimized for geared drives (`examples/quadruped-trot-armature-demo.toml`,
/// armature 1e-4 kg·m²) for two cycles with computed torque: the host sends
/// the armature over the link (`SetArmature`) to the board as to software in
/// the loop, and the board's run is SIL's to the last digit. (A board that
/// ignored it would not be: with the armature the computed torques differ
/// by more than 1e-4 N·m, `control_loop`'s
/// `set_armature_over_the_link_is_the_model_built_with_it`.)
#[test]
fn pil_armature_trot_in_qemu_matches_sil() {
    use strider_host::demo::ShippedSolution;
    use strider_host::optimize::GaitProblem;
    let sh: ShippedSolution = serde_json::from_str(include_str!("../../examples/quadruped-trot-armature-demo-solution.json")).unwrap();
    let p = GaitProblem::from_toml(include_str!("../../examples/quadruped-trot-armature-demo.toml"), "trot").unwrap();
    let table = sh.solution(&p).unwrap().gait_table();
    let opts = EmulateOptions { cycles: 2, watchdog: pil::BOARD_WATCHDOG, armature: 1e-4, ..EmulateOptions::default() };
    let Some((_, pil)) = sil_and_pil(&table, &opts) else { return };
    assert!(pil.cycles_completed >= 2, "{}", pil.cycles_completed);
}

/// The constructed trot with the delay-tolerant knee gains and another kd
/// on the other joints, two cycles: the
/// host sends the gains over the link (`SetGains`), and the board's run is
/// software in the loop's to the last digit.
#[test]
fn pil_gains_over_the_link_match_sil() {
    let table = trot_table(&TrotParams::default());
    let opts = EmulateOptions {
        cycles: 2,
        watchdog: pil::BOARD_WATCHDOG,
        kd: Some(0.03),
        knee_gains: Some(strider_firmware::control::config::DELAY_TOLERANT_KNEE),
        ..EmulateOptions::default()
    };
    let Some((_, pil)) = sil_and_pil(&table, &opts) else { return };
    assert!(pil.cycles_completed >= 2, "{}", pil.cycles_completed);
    // the gains reached the board: with the defaults it is another run
    let plain = run(Some(&table), &EmulateOptions { kd: Some(pil::BOARD_KD), knee_gains: None, ..opts.clone() }).unwrap();
    assert!((plain.tracking_rms_all_rad - pil.tracking_rms_all_rad).abs() > 1e-6, "{} vs {}", plain.tracking_rms_all_rad, pil.tracking_rms_all_rad);
}

/// The constructed trot under PD with the table's feed-forward torques, two
/// cycles: the host switches the board's law over the link (`SetLaw`), and
/// the board's run is software in the loop's to the last digit.
#[test]
fn pil_pd_trot_matches_sil() {
    use strider_firmware::control::Law;
    let table = trot_table(&TrotParams::default());
    let opts = EmulateOptions { cycles: 2, watchdog: pil::BOARD_WATCHDOG, law: Law::PdFeedForward, ..EmulateOptions::default() };
    let Some((_, pil)) = sil_and_pil(&table, &opts) else { return };
    assert_eq!(pil.law, "PdFeedForward");
    assert!(pil.cycles_completed >= 2, "{}", pil.cycles_completed);
}

/// `--pil` with options the board was not built with is a named error,
/// before QEMU or a build is needed.
#[test]
fn pil_refuses_options_the_board_was_not_built_with() {
    use strider_host::cli::emulate::{run as cli, EmulateArgs, LawArg};
    let args = |mode: LawArg, kd: f32, firmware_gains: bool| EmulateArgs {
        gait: root().join("examples/quadruped-trot.json"),
        cycles: 1,
        loss: 0.0,
        corrupt: 0.0,
        mode,
        noise_q: 0.0,
        noise_v: 0.0,
        delay: 0,
        seed: 1,
        kd,
        knee_gains: None,
        firmware_gains,
        measured_contacts: false,
        default_stance: false,
        pil: true,
        board: Some(PathBuf::from("/nonexistent/strider-board")),
        plant: PlantKind::default(),
        armature: 0.0,
        urdf: None,
        json: true,
    };
    // the law, the gains and the armature go over the link (`SetLaw`,
    // `SetGains`, `SetArmature`); a bad armature is the CLI's error
    for (a, named) in [
        (EmulateArgs { urdf: Some(PathBuf::from("/nonexistent/solo12.urdf")), ..args(LawArg::Pd, pil::BOARD_KD, false) }, "--urdf"),
        (EmulateArgs { armature: -1.0, ..args(LawArg::Ct, pil::BOARD_KD, false) }, "--armature"),
    ] {
        let err = cli(a).unwrap_err();
        assert!(format!("{err:#}").contains(named), "{named}: {err:#}");
    }
}

/// `strider emulate --pil --cycles 1 --json` end to end through the CLI's
/// code (QEMU check, the board, the JSON report): exit 0, not fallen.
#[test]
fn pil_cli_runs_one_cycle() {
    use strider_host::cli::emulate::{run as cli, EmulateArgs, LawArg};
    let elf = match board() {
        Ok(e) => e,
        Err(msg) => return skip_or_fail(msg),
    };
    // the shipped trot, as anyone would run it
    let a = EmulateArgs {
        gait: root().join("examples/quadruped-trot.json"),
        cycles: 1,
        loss: 0.0,
        corrupt: 0.0,
        mode: LawArg::Ct,
        noise_q: 0.0,
        noise_v: 0.0,
        delay: 0,
        seed: 1,
        kd: pil::BOARD_KD,
        knee_gains: None,
        firmware_gains: false,
        measured_contacts: false,
        default_stance: false,
        pil: true,
        board: Some(elf),
        plant: PlantKind::default(),
        armature: 0.0,
        urdf: None,
        json: false,
    };
    let code = cli(a);
    assert_eq!(code.unwrap(), 0, "exit code 0: not fallen");
}

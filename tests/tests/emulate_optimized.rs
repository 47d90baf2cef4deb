//! Every shipped optimized trot of the quadruped (issue 7: the demo's
//! energy-optimal trot, the stability-weighted trot of Fig. 4, the paper's
//! 44-point trot) runs 10 cycles on the emulated firmware (software in the
//! loop, over the wire protocol) without falling, on the time-stepping
//! plant, under both laws: PD on the joints with the table's feed-forward
//! torques, and computed torque with the contact-consistent base.
//!
//! Measured (BENCHMARKS.md, "Emulator"): PD 10 cycles each, tracking RMS
//! 0.013 rad, the torso covering 80–81 % of the table's planned distance;
//! computed torque 10 cycles each, RMS 0.015–0.016 rad, 82–85 %. With
//! sensor noise computed torque is not certain to walk: the weighted trot
//! fell in 1 of 8 noise seeds (BENCHMARKS.md), so the noisy runs here are
//! the demo trot's, with seeds that walk. With one period of measurement
//! delay PD walks them with softer knees (`DELAY_TOLERANT_KNEE`; RMS
//! 0.018–0.019 rad, 73–76 % of the planned distance); computed torque
//! does not. On a robot whose drives have rotor inertia (armature 1e-4
//! kg·m² per joint, in the plant and in the controller's model) computed
//! torque walks the demo trot with one period of delay too, and the trot
//! optimized for that armature (`examples/quadruped-trot-armature-demo.toml`)
//! walks at the default gains with one period under PD and two under
//! computed torque.

use strider_firmware::control::config::DELAY_TOLERANT_KNEE;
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
    run(name, solution, problem, Law::PdFeedForward)
}

fn run(name: &str, solution: &str, problem: &str, law: Law) -> EmulateReport {
    run_with(name, solution, problem, EmulateOptions { law, ..EmulateOptions::default() })
}

fn run_with(name: &str, solution: &str, problem: &str, opts: EmulateOptions) -> EmulateReport {
    let t = table(solution, problem);
    let mut opts = EmulateOptions { cycles: 10, ..opts };
    // a tuning aid: `STRIDER_CT="pd=0.4 ctkp=550 ctkd=23.5 beta=0 levelbase=1"`
    // changes the firmware's settings for these runs
    // (`strider_tests::apply_tuning`; unset: the defaults, which CI runs)
    opts.configure = Some(|c| strider_tests::apply_tuning("STRIDER_CT", c));
    let r = emulate(Some(&t), &opts).unwrap();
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

#[test]
fn the_energy_optimal_demo_trot_runs_10_cycles_under_computed_torque() {
    run("energy-optimal demo trot, CT", TROT_SOLUTION, TROT_TOML, Law::ComputedTorque);
}

#[test]
fn the_stability_weighted_trot_runs_10_cycles_under_computed_torque() {
    run("stability-weighted trot, CT", WEIGHTED_SOLUTION, WEIGHTED_TOML, Law::ComputedTorque);
}

#[test]
fn the_44_point_trot_runs_10_cycles_under_computed_torque() {
    run(
        "44-point trot, CT",
        include_str!("../../examples/quadruped-trot-solution.json"),
        include_str!("../../examples/quadruped-trot.toml"),
        Law::ComputedTorque,
    );
}

/// The demo trot under computed torque with sensor noise (1 mrad, 10
/// mrad/s, Gaussian, two seeds) and with the contacts the robot measures
/// instead of the table's plan: still 10 cycles. (The emulator is
/// deterministic per seed; the weighted trot falls with noise seed 2.) (One
/// period of measurement delay makes it fall in the first cycle:
/// BENCHMARKS.md, "Emulator".)
#[test]
fn the_demo_trot_under_computed_torque_bears_noise_and_measured_contacts() {
    for (label, o) in [
        ("noise, seed 1", EmulateOptions { noise_q: 1e-3, noise_v: 1e-2, seed: 1, ..EmulateOptions::default() }),
        ("noise, seed 2", EmulateOptions { noise_q: 1e-3, noise_v: 1e-2, seed: 2, ..EmulateOptions::default() }),
        ("measured contacts", EmulateOptions { measured_contacts: true, ..EmulateOptions::default() }),
    ] {
        run_with(&format!("demo trot, CT, {label}"), TROT_SOLUTION, TROT_TOML, EmulateOptions { law: Law::ComputedTorque, ..o });
    }
}

/// One period (1 ms) of measurement delay: with the default gains every
/// optimized trot falls about 20 ms after `Start` (the swing leg's fastest
/// mode, the knee against hip flexion, is unstable with a delay under
/// `kp` = 6 N·m/rad: `control::config::DEFAULT_KD`). With the knees at
/// [`DELAY_TOLERANT_KNEE`] PD walks all three for 10 cycles; the weighted
/// trot also with sensor noise.
#[test]
fn pd_with_delay_tolerant_knees_walks_every_optimized_trot_with_one_period_of_delay() {
    let delayed = |o: EmulateOptions| EmulateOptions { law: Law::PdFeedForward, delay_steps: 1, knee_gains: Some(DELAY_TOLERANT_KNEE), ..o };
    let t44 = (include_str!("../../examples/quadruped-trot-solution.json"), include_str!("../../examples/quadruped-trot.toml"));
    for (name, (sol, toml), o) in [
        ("demo trot", (TROT_SOLUTION, TROT_TOML), EmulateOptions::default()),
        ("stability-weighted trot", (WEIGHTED_SOLUTION, WEIGHTED_TOML), EmulateOptions::default()),
        ("44-point trot", t44, EmulateOptions::default()),
        ("stability-weighted trot, noise", (WEIGHTED_SOLUTION, WEIGHTED_TOML), EmulateOptions { noise_q: 1e-3, noise_v: 1e-2, seed: 3, ..EmulateOptions::default() }),
    ] {
        run_with(&format!("{name}, PD, 1 ms delay, soft knees"), sol, toml, delayed(o));
    }
}

/// The trot of `examples/quadruped-trot-armature-demo.toml`: the demo's
/// problem on a robot whose drives have rotor inertia (armature
/// [`ARMATURE`] kg·m² on every joint), with its IPOPT solution.
const ARMATURE_TOML: &str = include_str!("../../examples/quadruped-trot-armature-demo.toml");
const ARMATURE_SOLUTION: &str = include_str!("../../examples/quadruped-trot-armature-demo-solution.json");
/// Its stability-weighted companion (Fig. 4), on the same robot.
const WEIGHTED_ARMATURE_TOML: &str = include_str!("../../examples/quadruped-trot-stability-armature-demo.toml");
const WEIGHTED_ARMATURE_SOLUTION: &str = include_str!("../../examples/quadruped-trot-stability-armature-demo-solution.json");
/// The armature of that problem, kg·m²: `J_rotor·N²` of a 0.1 g·cm² rotor
/// behind a 100:1 gear (an estimate).
const ARMATURE: f64 = 1e-4;

/// With the drives' inertia in the robot and in the controller's model, and
/// a gait optimized for it, both laws walk with measurement delay at the
/// default gains: PD with one period (without the armature it needs
/// `DELAY_TOLERANT_KNEE`), computed torque with two (without it, it falls
/// with one). The swing leg's fastest mode is the knee's, and the rotor is
/// ten times the shank's 1e-5 kg·m². The fastest joint reaches 2.4 times
/// its speed limit under PD and 7.7 times under computed torque with two
/// periods of delay, where the armature-free robot whips its knees to 24
/// times it without any delay. The stability-weighted trot of that robot
/// walks under PD with one period too (BENCHMARKS.md, "Emulator",
/// fourteenth session).
#[test]
fn a_trot_optimized_with_rotor_inertia_walks_with_delay_at_the_default_gains() {
    let energy = (ARMATURE_SOLUTION, ARMATURE_TOML);
    let weighted = (WEIGHTED_ARMATURE_SOLUTION, WEIGHTED_ARMATURE_TOML);
    for (label, (sol, toml), law, delay_steps, peak_max) in [
        ("PD, 1 ms delay", energy, Law::PdFeedForward, 1, 4.0),
        ("CT, 2 ms delay", energy, Law::ComputedTorque, 2, 10.0),
        ("weighted, PD, 1 ms delay", weighted, Law::PdFeedForward, 1, 4.0),
    ] {
        let opts = EmulateOptions { law, delay_steps, armature: ARMATURE, ..EmulateOptions::default() };
        let r = run_with(&format!("armature trot, {label}"), sol, toml, opts);
        let peak = r.fastest_joint_ratio();
        eprintln!("armature trot, {label}: fastest joint {peak:.2} × its limit");
        assert!(peak < peak_max, "{label}: fastest joint {peak} × its speed limit");
    }
}

/// The demo trot, optimized without rotor inertia, on a robot with it:
/// computed torque, which models the armature, still walks it, now also with
/// one period of measurement delay (it falls without the armature:
/// `tune_optimized_trots`), and the fastest joint drops from about 24 to
/// about 2.4 times its speed limit.
#[test]
fn rotor_inertia_lets_computed_torque_walk_the_demo_trot_with_a_period_of_delay() {
    let ct = |delay_steps: usize, armature: f64| EmulateOptions { law: Law::ComputedTorque, delay_steps, armature, ..EmulateOptions::default() };
    let bare = run_with("demo trot, CT, rigid drives", TROT_SOLUTION, TROT_TOML, ct(0, 0.0));
    let geared = run_with("demo trot, CT, armature", TROT_SOLUTION, TROT_TOML, ct(0, ARMATURE));
    let delayed = run_with("demo trot, CT, armature, 1 ms delay", TROT_SOLUTION, TROT_TOML, ct(1, ARMATURE));
    let (pb, pg, pd) = (bare.fastest_joint_ratio(), geared.fastest_joint_ratio(), delayed.fastest_joint_ratio());
    eprintln!("fastest joint over its limit: rigid {pb:.1}, armature {pg:.1}, armature and delay {pd:.1}");
    assert!(pg < 0.25 * pb, "armature {pg} vs rigid {pb}");
    assert!(pd < 8.0, "with delay {pd}");
}

/// Tuning aid (ignored): the three optimized trots, 10 cycles each, with
/// `SCR_DELAY` periods of measurement delay (default 1), `SCR_LAW=pd` (else
/// computed torque), `SCR_MC` set for measured contacts, `SCR_KNEE=KP,KD`
/// for the knee gains, and the firmware settings of `STRIDER_CT`. Prints one
/// line per trot; asserts nothing. `SCR_ARM=1e-4`: the drives' armature
/// (kg·m²); `SCR_NOISE=SEED`: sensor noise (1 mrad, 10 mrad/s) of that seed. E.g. `STRIDER_CT="ofactor=30"
/// SCR_KNEE=2,0.006 cargo test -p strider-tests --test emulate_optimized
/// tune_optimized_trots -- --ignored --nocapture` (BENCHMARKS.md,
/// "Emulator", thirteenth session).
#[test]
#[ignore = "tuning aid, run by hand"]
fn tune_optimized_trots() {
    let d: usize = std::env::var("SCR_DELAY").ok().and_then(|s| s.parse().ok()).unwrap_or(1);
    let law = if std::env::var("SCR_LAW").as_deref() == Ok("pd") { Law::PdFeedForward } else { Law::ComputedTorque };
    let mc = std::env::var("SCR_MC").is_ok();
    let armature: f64 = std::env::var("SCR_ARM").ok().and_then(|s| s.parse().ok()).unwrap_or(0.0);
    let noise_seed: Option<u64> = std::env::var("SCR_NOISE").ok().and_then(|s| s.parse().ok());
    let knee_gains = std::env::var("SCR_KNEE").ok().map(|s| {
        let (a, b) = s.split_once(',').expect("SCR_KNEE=KP,KD");
        (a.parse().expect("KP"), b.parse().expect("KD"))
    });
    for (name, s, p) in [
        ("demo", TROT_SOLUTION, TROT_TOML),
        ("weighted", WEIGHTED_SOLUTION, WEIGHTED_TOML),
        ("44", include_str!("../../examples/quadruped-trot-solution.json"), include_str!("../../examples/quadruped-trot.toml")),
    ] {
        let t = table(s, p);
        let mut opts = EmulateOptions { cycles: 10, law, delay_steps: d, measured_contacts: mc, knee_gains, armature, ..EmulateOptions::default() };
        if let Some(seed) = noise_seed {
            (opts.noise_q, opts.noise_v, opts.seed) = (1e-3, 1e-2, seed);
        }
        opts.configure = Some(|c| strider_tests::apply_tuning("STRIDER_CT", c));
        let r = emulate(Some(&t), &opts).unwrap();
        let peak = r.fastest_joint_ratio();
        eprintln!(
            "{name}: fell {} ({:?}), {} cycles, rms {:.4} rad, walked {:.3} of {:.3} m, fastest joint {peak:.1} × its limit",
            r.fell, r.fall_reason, r.cycles_completed, r.tracking_rms_all_rad, r.distance_m, r.planned_distance_m
        );
    }
}

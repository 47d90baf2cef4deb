//! The work-point maths of the design study on a hand-computed case, and the
//! characteristic-line and power checks that must refuse an overloaded point.
//!
//! The case: a motor with K = 0.05 N·m/A and R = 2 Ω (slope R/K² = 800
//! (rad/s)/(N·m)), 4800 rpm no-load at its rated 24 V, on a 12 V supply
//! (2400 rpm = 80π rad/s); a gear of N = 10, η = 0.8; at most 10 W.

use std::f64::consts::PI;
use strider_host::design::check::{check_gait, periodic_rms};
use strider_host::design::load::{GaitLoad, JointLoad};
use strider_host::design::{Catalogue, Drive};

const CAT: &str = r#"
[supply]
voltage_v = 12.0

[[motors]]
name = "m"
rated_voltage_v = 24.0
no_load_speed_rpm = 4800.0
torque_constant_nm_per_a = 0.05
terminal_resistance_ohm = 2.0
rated_power_w = 10.0

[[gears]]
name = "g"
ratio = 10.0
efficiency = 0.8
"#;

fn drive() -> Drive {
    let c = Catalogue::from_toml(CAT, "test").unwrap();
    Drive::new(&c.motors[0], &c.gears[0], c.supply.voltage_v)
}

#[test]
fn hand_computed_work_point() {
    let d = drive();
    assert!((d.slope - 800.0).abs() < 1e-9, "{}", d.slope);
    // n_mV = n_m V_s / V_m = 2400 rpm
    assert!((d.no_load_speed - 80.0 * PI).abs() < 1e-9);
    assert!((d.stall_torque() - 80.0 * PI / 800.0).abs() < 1e-12);
    // u = 1.6 N·m at θ̇ = 5 rad/s: T_m = 1.6 / (10 · 0.8) = 0.2 N·m, ω_m = 50 rad/s
    let p = d.work_point(0.1, 1.6, 5.0);
    assert!((p.motor_torque - 0.2).abs() < 1e-12);
    assert!((p.motor_speed - 50.0).abs() < 1e-12);
    assert!((p.power - 8.0).abs() < 1e-12);
    // (|ω_m| + m |T_m|) / ω_0V = (50 + 160) / 80π
    assert!((p.line_use - 210.0 / (80.0 * PI)).abs() < 1e-12);
    assert!(p.within_line && p.within_power);
    // eq. 9 on the joint side: (θ̇_max − |θ̇|) N² η / m = (8π − 5) · 0.1 N·m
    let lim = d.line().torque_limit(5.0);
    assert!((lim - (8.0 * PI - 5.0) * 0.1).abs() < 1e-12, "{lim}");
    // braking (u and θ̇ of opposite signs) is limited by the same line
    let b = d.work_point(0.0, -1.6, 5.0);
    assert!((b.motor_torque + 0.2).abs() < 1e-12 && (b.line_use - p.line_use).abs() < 1e-12);
}

#[test]
fn overloaded_points_fail() {
    let d = drive();
    // T_m = 0.3 N·m at 50 rad/s: 50 + 240 > 80π; the joint limit is 2.013 N·m < 2.4
    let p = d.work_point(0.0, 2.4, 5.0);
    assert!(!p.within_line, "{p:?}");
    assert!(p.line_use > 1.0);
    // beyond the no-load speed, even without torque: 26 rad/s · 10 > 80π
    assert!(!d.work_point(0.0, 0.01, 26.0).within_line);
    // 1.6 N·m at 7 rad/s: under the line ((8π − 7) · 0.1 = 1.81) but 11.2 W > 10 W
    let q = d.work_point(0.0, 1.6, -7.0);
    assert!(q.within_line && !q.within_power, "{q:?}");
}

fn gait(torque: Vec<f64>, speed: Vec<f64>) -> GaitLoad {
    let n = torque.len();
    let t: Vec<f64> = (0..n).map(|k| k as f64 * 0.1).collect();
    GaitLoad {
        dir: "mem".into(),
        name: "test".into(),
        speed_mps: 0.5,
        status: "optimal".into(),
        violated: Vec::new(),
        binding: Vec::new(),
        period: 0.1 * n as f64,
        joints: vec![JointLoad { name: "knee".into(), t, torque, speed }],
    }
}

#[test]
fn a_gait_with_one_overloaded_point_is_not_carried() {
    let d = drive();
    let ok = check_gait(&d, &gait(vec![1.0, 1.6, 0.5, -1.0], vec![2.0, 5.0, -3.0, 0.0]));
    assert!(ok.carried, "{:?}", ok.joints[0].failures);
    assert!((ok.peak_power - 8.0).abs() < 1e-12);
    let bad = check_gait(&d, &gait(vec![1.0, 2.4, 0.5, -1.0], vec![2.0, 5.0, -3.0, 0.0]));
    assert!(!bad.carried);
    let f = &bad.joints[0].failures;
    // 2.4 N·m at 5 rad/s is also 12 W > 10 W
    assert_eq!(f.len(), 2, "{f:?}");
    assert!(f[0].contains("knee") && f[0].contains("eq. 9") && f[0].contains("t = 0.100 s"), "{f:?}");
    assert!(f[1].contains("eq. 24") && f[1].contains("12.0 W"), "{f:?}");
    // the Joule loss (eq. 19) of a constant 1 N·m for 0.4 s: (1 / (10 · 0.05))² · 2 Ω · 0.4 s = 3.2 J,
    // over 0.5 m/s · 0.4 s = 0.2 m
    let c = check_gait(&d, &gait(vec![1.0; 4], vec![0.0; 4]));
    assert!((c.joints[0].joule_loss - 3.2).abs() < 1e-12, "{}", c.joints[0].joule_loss);
    assert!((c.joule_per_meter - 16.0).abs() < 1e-9);
}

#[test]
fn rms_over_the_period() {
    // x = 0, 2 at t = 0, 0.5 over a period of 1: trapezoids 0.5 · (0 + 4)/2 twice → mean 2, RMS √2
    assert!((periodic_rms(&[0.0, 0.5], &[0.0, 2.0], 1.0) - 2f64.sqrt()).abs() < 1e-12);
    assert!((periodic_rms(&[0.0, 0.3, 0.7], &[3.0, -3.0, 3.0], 1.0) - 3.0).abs() < 1e-12);
    assert_eq!(periodic_rms(&[], &[], 1.0), 0.0);
}

//! Whether one motor × gear carries one gait: every joint's work points under
//! the characteristic line (eq. 9), within the power limit (eq. 24), and the
//! RMS torques within the continuous ratings the catalogue gives.

use super::load::{GaitLoad, JointLoad};
use super::work_point::{rpm, Drive, WorkPoint};
use strider_firmware::energy::joule_loss;

/// One joint of a gait through one drive.
#[derive(Debug, Clone, serde::Serialize)]
pub struct JointVerdict {
    /// Joint name.
    pub joint: String,
    /// Largest |T_m| (N·m).
    pub peak_motor_torque: f64,
    /// Largest |ω_m| (rad/s).
    pub peak_motor_speed: f64,
    /// RMS motor torque over the cycle (N·m).
    pub rms_motor_torque: f64,
    /// RMS joint torque over the cycle (N·m), against the gear's rating.
    pub rms_joint_torque: f64,
    /// Largest share of the line used (≤ 1 under the line).
    pub line_use: f64,
    /// Largest |θ̇ u| (W).
    pub peak_power: f64,
    /// Joule loss of the cycle, eq. 19 (J).
    pub joule_loss: f64,
    /// Why the drive does not carry this joint (empty: it does).
    pub failures: Vec<String>,
    /// The work points, one per sample.
    #[serde(skip)]
    pub points: Vec<WorkPoint>,
}

/// One gait through one drive, all joints.
#[derive(Debug, Clone, serde::Serialize)]
pub struct GaitVerdict {
    /// Gait speed (m/s).
    pub speed_mps: f64,
    /// Whether every joint is carried.
    pub carried: bool,
    /// Largest share of the line used over all joints.
    pub line_use: f64,
    /// Largest joint power over all joints (W).
    pub peak_power: f64,
    /// Joule loss per metre, eq. 19-20 summed over the joints (J/m).
    pub joule_per_meter: f64,
    /// The joints.
    pub joints: Vec<JointVerdict>,
}

/// `sqrt(∫ x² dt / T)` over one period `period` (s) of samples `(t, x)` in
/// `[0, period)`, trapezoidal with the wrap-around from the last sample to the
/// first (periodic); the plain RMS of the values when the times do not
/// ascend or `period` is not positive.
pub fn periodic_rms(t: &[f64], x: &[f64], period: f64) -> f64 {
    let n = t.len().min(x.len());
    if n == 0 {
        return 0.0;
    }
    let ascending = t.windows(2).all(|w| w[1] > w[0]);
    if !(period > 0.0) || !ascending || t[n - 1] >= period {
        return (x[..n].iter().map(|v| v * v).sum::<f64>() / n as f64).sqrt();
    }
    let mut s = 0.0;
    for k in 0..n {
        let (t1, x1) = if k + 1 < n { (t[k + 1], x[k + 1]) } else { (period + t[0], x[0]) };
        s += 0.5 * (x[k] * x[k] + x1 * x1) * (t1 - t[k]);
    }
    (s / period).sqrt()
}

fn joint_verdict(drive: &Drive, j: &JointLoad, period: f64) -> JointVerdict {
    let points: Vec<WorkPoint> =
        j.t.iter().zip(&j.torque).zip(&j.speed).map(|((&t, &u), &w)| drive.work_point(t, u, w)).collect();
    let tm: Vec<f64> = points.iter().map(|p| p.motor_torque).collect();
    let rms_m = periodic_rms(&j.t, &tm, period);
    let rms_u = periodic_rms(&j.t, &j.torque, period);
    let mg = drive.motor_gear();
    // eq. 19 over the periodic samples (the first one repeated at the period's end)
    let mut samples: Vec<(f64, [f64; 1])> = j.t.iter().zip(&j.torque).map(|(&t, &u)| (t, [u])).collect();
    let wrap = samples.first().copied().filter(|_| samples.last().is_some_and(|l| period > l.0));
    if let Some((_, u0)) = wrap {
        samples.push((period, u0));
    }
    let e_j = joule_loss(&[mg], samples.iter().map(|(t, u)| (*t, &u[..]))).unwrap_or(f64::NAN);
    let mut failures = Vec::new();
    let worst = points.iter().copied().max_by(|a, b| a.line_use.total_cmp(&b.line_use));
    if let Some(p) = worst.filter(|_| points.iter().any(|p| !p.within_line)) {
        failures.push(format!(
            "{}: above the characteristic line (eq. 9) at t = {:.3} s: {:.0} rpm, {:.1} mN·m at the motor, {:.0} % of the line",
            j.name,
            p.t,
            rpm(p.motor_speed.abs()),
            1e3 * p.motor_torque.abs(),
            100.0 * p.line_use
        ));
    }
    let pp = points.iter().copied().max_by(|a, b| a.power.total_cmp(&b.power));
    if let Some(p) = pp.filter(|_| points.iter().any(|p| !p.within_power)) {
        failures.push(format!(
            "{}: power |θ̇ u| = {:.1} W at t = {:.3} s above M_W = {:.1} W (eq. 24)",
            j.name, p.power, p.t, drive.max_power
        ));
    }
    if let Some(c) = drive.motor_continuous_torque.filter(|c| rms_m > *c) {
        failures.push(format!("{}: RMS motor torque {:.1} mN·m above the continuous {:.1} mN·m", j.name, 1e3 * rms_m, 1e3 * c));
    }
    if let Some(c) = drive.gear_continuous_torque.filter(|c| rms_u > *c) {
        failures.push(format!("{}: RMS output torque {rms_u:.2} N·m above the gear's continuous {c:.2} N·m", j.name));
    }
    JointVerdict {
        joint: j.name.clone(),
        peak_motor_torque: tm.iter().fold(0.0, |m, x| m.max(x.abs())),
        peak_motor_speed: points.iter().fold(0.0, |m, p| m.max(p.motor_speed.abs())),
        rms_motor_torque: rms_m,
        rms_joint_torque: rms_u,
        line_use: points.iter().fold(0.0, |m, p| m.max(p.line_use)),
        peak_power: j.peak_power(),
        joule_loss: e_j,
        failures,
        points,
    }
}

/// Check `gait` against `drive`.
pub fn check_gait(drive: &Drive, gait: &GaitLoad) -> GaitVerdict {
    let joints: Vec<JointVerdict> = gait.joints.iter().map(|j| joint_verdict(drive, j, gait.period)).collect();
    let distance = gait.speed_mps * gait.period;
    let e: f64 = joints.iter().map(|j| j.joule_loss).sum();
    GaitVerdict {
        speed_mps: gait.speed_mps,
        carried: joints.iter().all(|j| j.failures.is_empty()),
        line_use: joints.iter().fold(0.0, |m, j| m.max(j.line_use)),
        peak_power: joints.iter().fold(0.0, |m, j| m.max(j.peak_power)),
        joule_per_meter: if distance > 0.0 { e / distance } else { f64::NAN },
        joints,
    }
}

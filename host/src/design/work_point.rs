//! A motor behind a gear on the supply voltage, and the motor work point of a
//! joint torque and speed (the paper's Sect. 6 and eq. 9, 24).
//!
//! * motor torque `T_m = u / (N η)` (N·m) and speed `n_r = n_o N` (rad/s here)
//!   from the joint torque `u` and speed `n_o = θ̇` through a gear of ratio `N`
//!   and efficiency `η` (the paper's formula for every point: conservative
//!   for braking, where the gear's loss helps the motor);
//! * the no-load speed on the supply voltage, `ω_0V = ω_0 V_s / V_m`;
//! * the characteristic line `|ω_m| + m |T_m| ≤ ω_0V` on the motor side, which
//!   is eq. 9 on the joint side, `|u| ≤ (θ̇_max − |θ̇|) N² η / m` with
//!   `θ̇_max = ω_0V / N` (checked by the firmware's [`ActuatorLine`]);
//! * the power limit `|θ̇ u| ≤ M_W` (eq. 24, the firmware's [`PowerLimit`]).

use super::catalogue::{Gear, Motor, RAD_S_PER_RPM};
use strider_firmware::energy::{ActuatorLine, MotorGear, PowerLimit};

/// Relative slack of the line and power checks (rounding of the gait table's
/// f32 values and of the optimizer's constraint tolerance).
pub const CHECK_SLACK: f64 = 1e-6;

/// One motor × gear on the supply voltage, in SI units.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Drive {
    /// Gear ratio `N` (motor speed / joint speed).
    pub ratio: f64,
    /// Gear efficiency `η`.
    pub efficiency: f64,
    /// Motor line slope `m` ((rad/s)/(N·m), motor side).
    pub slope: f64,
    /// No-load motor speed at the supply voltage `ω_0V` (rad/s).
    pub no_load_speed: f64,
    /// Power bound `M_W` of eq. 24 (W).
    pub max_power: f64,
    /// Torque constant `K` (N·m/A).
    pub torque_constant: f64,
    /// Terminal resistance `R` (Ω).
    pub resistance: f64,
    /// Motor's continuous torque (N·m, motor side), if the catalogue gives it.
    pub motor_continuous_torque: Option<f64>,
    /// Gear's continuous output torque (N·m, joint side), if the catalogue gives it.
    pub gear_continuous_torque: Option<f64>,
}

/// A motor work point of one sample.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct WorkPoint {
    /// Time in the cycle (s).
    pub t: f64,
    /// Joint torque `u` (N·m).
    pub joint_torque: f64,
    /// Joint speed `θ̇` (rad/s).
    pub joint_speed: f64,
    /// Motor torque `T_m = u / (N η)` (N·m).
    pub motor_torque: f64,
    /// Motor speed `ω_m = θ̇ N` (rad/s).
    pub motor_speed: f64,
    /// Share of the line used, `(|ω_m| + m |T_m|) / ω_0V`: ≤ 1 under the line.
    pub line_use: f64,
    /// Mechanical joint power `|θ̇ u|` (W).
    pub power: f64,
    /// Whether the point satisfies eq. 9 (with [`CHECK_SLACK`]).
    pub within_line: bool,
    /// Whether the point satisfies eq. 24 (with [`CHECK_SLACK`]).
    pub within_power: bool,
}

impl Drive {
    /// `motor` behind `gear` on the supply voltage `supply_v` (V).
    pub fn new(motor: &Motor, gear: &Gear, supply_v: f64) -> Self {
        Drive {
            ratio: gear.ratio,
            efficiency: gear.efficiency,
            slope: motor.slope(),
            no_load_speed: motor.no_load_speed_at(supply_v),
            max_power: motor.max_power(),
            torque_constant: motor.torque_constant_nm_per_a,
            resistance: motor.terminal_resistance_ohm,
            motor_continuous_torque: motor.max_continuous_torque_nm,
            gear_continuous_torque: gear.max_continuous_torque_nm,
        }
    }

    /// Motor torque `u / (N η)` (N·m) of a joint torque `u` (N·m).
    pub fn motor_torque(&self, u: f64) -> f64 {
        u / (self.ratio * self.efficiency)
    }

    /// Motor speed `θ̇ N` (rad/s) of a joint speed `θ̇` (rad/s).
    pub fn motor_speed(&self, dq: f64) -> f64 {
        dq * self.ratio
    }

    /// Motor stall torque on the supply voltage `ω_0V / m` (N·m).
    pub fn stall_torque(&self) -> f64 {
        self.no_load_speed / self.slope
    }

    /// The joint-side characteristic line of eq. 9.
    pub fn line(&self) -> ActuatorLine<f64> {
        ActuatorLine {
            gear_ratio: self.ratio,
            efficiency: self.efficiency,
            slope: self.slope,
            max_speed: self.no_load_speed / self.ratio,
            peak_torque: None,
        }
    }

    /// The electrical model for the Joule loss (eq. 19).
    pub fn motor_gear(&self) -> MotorGear<f64> {
        MotorGear { torque_constant: self.torque_constant, resistance: self.resistance, gear_ratio: self.ratio }
    }

    /// The work point of joint torque `u` (N·m) at joint speed `dq` (rad/s), time `t` (s).
    pub fn work_point(&self, t: f64, u: f64, dq: f64) -> WorkPoint {
        let (tm, wm) = (self.motor_torque(u), self.motor_speed(dq));
        let line = self.line();
        let tol_u = CHECK_SLACK * line.stall_torque();
        let within_line = line.constraint_values(u, dq).iter().all(|c| *c >= -tol_u);
        let within_power = PowerLimit { max_power: self.max_power }
            .constraint_values(u, dq)
            .iter()
            .all(|c| *c >= -CHECK_SLACK * self.max_power);
        WorkPoint {
            t,
            joint_torque: u,
            joint_speed: dq,
            motor_torque: tm,
            motor_speed: wm,
            line_use: (wm.abs() + self.slope * tm.abs()) / self.no_load_speed,
            power: (u * dq).abs(),
            within_line,
            within_power,
        }
    }
}

/// rpm of a speed in rad/s.
pub fn rpm(w: f64) -> f64 {
    w / RAD_S_PER_RPM
}

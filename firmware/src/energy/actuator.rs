//! The torque-speed limit of a motor-gear train (eq. 9).
//!
//! A DC motor's characteristic line gives its speed `ω_m = ω_0 − m τ_m` (rad/s)
//! for its torque `τ_m` (N·m), with the no-load speed `ω_0` and the slope
//! `m` ((rad/s)/(N·m), motor side). Behind a gear of ratio `G` and efficiency
//! `η`, the joint turns at `θ̇ = ω_m / G` and gets `u = G η τ_m`; the joint's
//! largest speed is `θ̇_max = ω_0 / G`. Eliminating `τ_m` gives eq. 9:
//!
//! `|u| ≤ (θ̇_max − |θ̇|) G² η / m`.
//!
//! The envelope in the `(|θ̇|, |u|)` plane is the triangle with corners
//! `(0, u_stall)` (`u_stall = θ̇_max G² η / m`) and `(θ̇_max, 0)`. Eq. 9 is
//! symmetric: braking (u and θ̇ of opposite signs) is limited by the same
//! line. An optional peak torque (the drive's current limit) cuts the
//! triangle at `|u| = u_peak`, which adds the corner
//! `(θ̇_c, u_peak)`, `θ̇_c = θ̇_max − u_peak m / (G² η)`.
//!
//! The torque the actuator delivers ([`ActuatorLine::clamp`], the firmware's
//! and the simulator's model) is not symmetric: the line limits a motor that
//! drives the joint (`u θ̇ ≥ 0`); one that brakes it (`u θ̇ < 0`) has the
//! back-EMF on its side (a DC motor at zero voltage still brakes with
//! `−k² ω / R`), so only the drive's current limit bounds it: the stall
//! torque, or the peak torque if lower. With the symmetric triangle a joint
//! beyond `θ̇_max` could not be slowed at all: in the emulator a quadruped's
//! knee knocked off the ground spun freely at 17–22 rad/s (its line ends at
//! 5.7 rad/s) with every command clamped to zero.

use crate::scalar::Real;

/// The motor-gear characteristic line of one joint (eq. 9).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActuatorLine<T> {
    /// Gear ratio `G` (motor speed / joint speed, dimensionless, > 0).
    pub gear_ratio: T,
    /// Gear efficiency `η` (dimensionless, in (0, 1]).
    pub efficiency: T,
    /// Slope `m` of the motor characteristic line ((rad/s)/(N·m), motor
    /// side: no-load speed / stall torque, > 0).
    pub slope: T,
    /// `θ̇_max`, the joint's largest speed (rad/s, joint side: no-load motor
    /// speed / G).
    pub max_speed: T,
    /// An optional peak joint torque (N·m), e.g. from the drive's current
    /// limit; `None`: only the line.
    pub peak_torque: Option<T>,
}

impl<T: Real> ActuatorLine<T> {
    /// The line from motor data sheet values: no-load speed `no_load_speed`
    /// (rad/s, motor side) and stall torque `stall_torque` (N·m, motor side),
    /// gear ratio `gear_ratio` and efficiency `efficiency`, no peak torque.
    pub fn from_motor_data(no_load_speed: T, stall_torque: T, gear_ratio: T, efficiency: T) -> Self {
        ActuatorLine {
            gear_ratio,
            efficiency,
            slope: no_load_speed / stall_torque,
            max_speed: no_load_speed / gear_ratio,
            peak_torque: None,
        }
    }

    /// `G² η / m` (N·m per rad/s): how much joint torque a unit of joint speed
    /// costs on the line.
    #[inline]
    pub fn torque_per_speed(&self) -> T {
        self.gear_ratio * self.gear_ratio * self.efficiency / self.slope
    }

    /// The joint stall torque `θ̇_max G² η / m` (N·m): the line at `θ̇ = 0`.
    #[inline]
    pub fn stall_torque(&self) -> T {
        self.max_speed * self.torque_per_speed()
    }

    /// The joint speed (rad/s) where the peak torque meets the line
    /// (`θ̇_max − u_peak m / (G² η)`), if there is a peak torque below the
    /// stall torque.
    pub fn corner_speed(&self) -> Option<T> {
        match self.peak_torque {
            Some(p) if p < self.stall_torque() => Some(self.max_speed - p / self.torque_per_speed()),
            _ => None,
        }
    }

    /// The largest admissible `|u|` (N·m) at joint speed `dq` (rad/s): the
    /// line of eq. 9 (zero beyond `θ̇_max`), capped by the peak torque.
    pub fn torque_limit(&self, dq: T) -> T {
        let line = ((self.max_speed - dq.abs()) * self.torque_per_speed()).max(T::zero());
        match self.peak_torque {
            Some(p) => line.min(p),
            None => line,
        }
    }

    /// The commanded torque `u` (N·m) clamped to what the actuator can
    /// deliver at joint speed `dq` (rad/s), the firmware's actuator model:
    /// driving (`u dq ≥ 0`) up to [`ActuatorLine::torque_limit`], braking
    /// (`u dq < 0`) up to the stall torque (capped by the peak torque), see
    /// the module docs. Continuous in `u`; jumps at `dq = 0` only where the
    /// two bounds differ (never at rest: both are the stall torque there).
    pub fn clamp(&self, u: T, dq: T) -> T {
        let braking = (u > T::zero() && dq < T::zero()) || (u < T::zero() && dq > T::zero());
        let l = if braking {
            let stall = self.stall_torque();
            match self.peak_torque {
                Some(p) => stall.min(p),
                None => stall,
            }
        } else {
            self.torque_limit(dq)
        };
        u.max(-l).min(l)
    }

    /// The constraint values of eq. 9 for the optimizer (N·m), all `≥ 0` iff
    /// `|u| ≤ (θ̇_max − |θ̇|) G² η / m`: the four linear (hence smooth)
    /// functions `(θ̇_max ∓ θ̇) G² η / m ∓ u`, since `|x| ≤ c` is `±x ≤ c`.
    pub fn constraint_values(&self, u: T, dq: T) -> [T; 4] {
        let k = self.torque_per_speed();
        let (a, b) = ((self.max_speed - dq) * k, (self.max_speed + dq) * k);
        [a - u, a + u, b - u, b + u]
    }

    /// The constraint values of the peak torque (N·m), `u_peak ∓ u ≥ 0`, when
    /// there is one.
    pub fn peak_constraint_values(&self, u: T) -> Option<[T; 2]> {
        self.peak_torque.map(|p| [p - u, p + u])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// G = 10, η = 0.8, m = 100 (rad/s)/(N·m), θ̇_max = 5 rad/s:
    /// G²η/m = 0.8 N·m/(rad/s), stall torque 4 N·m.
    fn line() -> ActuatorLine<f64> {
        ActuatorLine { gear_ratio: 10.0, efficiency: 0.8, slope: 100.0, max_speed: 5.0, peak_torque: None }
    }

    #[test]
    fn clamp_at_the_corner_points() {
        let a = line();
        assert!((a.stall_torque() - 4.0).abs() < 1e-15);
        // corner (0, stall)
        assert!((a.clamp(10.0, 0.0) - 4.0).abs() < 1e-15);
        assert!((a.clamp(-10.0, 0.0) + 4.0).abs() < 1e-15);
        // corner (θ̇_max, 0), and beyond
        assert_eq!(a.clamp(10.0, 5.0), 0.0);
        assert_eq!(a.clamp(-10.0, -7.0), 0.0);
        // driving: on the line, both directions of speed and torque
        assert!((a.clamp(10.0, 2.5) - 2.0).abs() < 1e-15);
        assert!((a.clamp(-10.0, -2.5) + 2.0).abs() < 1e-15);
        // braking: the stall torque, also beyond the no-load speed
        assert!((a.clamp(10.0, -2.5) - 4.0).abs() < 1e-15);
        assert!((a.clamp(-10.0, 2.5) + 4.0).abs() < 1e-15);
        assert!((a.clamp(-10.0, 7.0) + 4.0).abs() < 1e-15);
        assert_eq!(a.clamp(-3.0, 7.0), -3.0);
        // the symmetric limit of eq. 9 (the optimizer's) is the line
        assert!((a.torque_limit(-2.5) - 2.0).abs() < 1e-15);
        // inside: untouched
        assert_eq!(a.clamp(1.0, 2.5), 1.0);
        // the constraint values vanish on the corners and are negative outside
        let c = a.constraint_values(4.0, 0.0);
        assert!(c.iter().all(|x| *x >= -1e-15) && c.iter().any(|x| x.abs() < 1e-15));
        assert!(a.constraint_values(2.0, -2.5).iter().all(|x| *x >= -1e-15));
        assert!(a.constraint_values(2.1, -2.5).iter().any(|x| *x < 0.0));
        assert!(a.constraint_values(0.0, 5.5).iter().any(|x| *x < 0.0));
        assert_eq!(a.peak_constraint_values(1.0), None);
    }

    /// A 3 N·m peak torque cuts the triangle: the corner is at
    /// θ̇_c = 5 − 3 / 0.8 = 1.25 rad/s.
    #[test]
    fn peak_torque_adds_a_corner() {
        let a = ActuatorLine { peak_torque: Some(3.0), ..line() };
        assert!((a.corner_speed().unwrap() - 1.25).abs() < 1e-15);
        assert!((a.clamp(10.0, 0.0) - 3.0).abs() < 1e-15);
        assert!((a.clamp(10.0, 1.0) - 3.0).abs() < 1e-15);
        assert!((a.clamp(-10.0, 1.25) + 3.0).abs() < 1e-15);
        assert!((a.clamp(-10.0, 6.0) + 3.0).abs() < 1e-15, "braking: the peak torque");
        assert!((a.clamp(10.0, 2.5) - 2.0).abs() < 1e-15);
        assert_eq!(a.peak_constraint_values(3.5), Some([-0.5, 6.5]));
        assert_eq!(ActuatorLine { peak_torque: Some(5.0), ..line() }.corner_speed(), None);
    }

    /// 3000 rpm no-load, 0.5 N·m stall at the motor, G = 10, η = 0.8: the joint
    /// gets 314.16/10 rad/s at most and G η τ_stall = 4 N·m at rest.
    #[test]
    fn from_data_sheet() {
        let w0 = 3000.0 * core::f64::consts::TAU / 60.0;
        let a = ActuatorLine::from_motor_data(w0, 0.5, 10.0, 0.8);
        assert!((a.max_speed - w0 / 10.0).abs() < 1e-12);
        assert!((a.stall_torque() - 4.0).abs() < 1e-12);
    }
}

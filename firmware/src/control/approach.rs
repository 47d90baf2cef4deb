//! The approach: after a `Start` from Hold, the joints move from the held
//! posture to the table's first sample, then the gait clock spins up from
//! rest to full speed.
//!
//! An optimized gait rarely starts in the standing posture (the demo trot
//! walks on almost straight knees, 0.6 rad from the bent stand), and its
//! first sample already moves (`q̇(0)` up to the speed limit). Jumping to it,
//! or blending into it while the clock runs at full speed, asks the legs for
//! several times their speed limit, and with four feet on the ground for
//! motions the ground does not allow. So the approach has two parts:
//!
//! 1. **Move** (only if the postures differ): one quintic per joint from rest
//!    at the held posture `q_h` to rest at the table's `q₀`,
//!    `q(t) = q_h + (q₀ − q_h) H(t / T_m)`, `H(τ) = 10τ³ − 15τ⁴ + 6τ⁵`, the feet
//!    of the held posture down. `T_m` is the shortest that keeps every
//!    joint's peak speed `1.875 |q₀ − q_h| / T_m` under `speed_fraction` of
//!    its limit.
//! 2. **Spin-up**: the gait clock runs at the rate `ṡ(t) = 3x² − 2x³`, `x = t
//!    / T_r`, from 0 to 1 over `T_r`: the reference is the table's path
//!    `q_tab(s)` taken slowly first, `q̇ = q_tab'(s) ṡ`, `q̈ = q_tab''(s) ṡ² +
//!    q_tab'(s) s̈`, with the table's contacts. The path is the table's, so
//!    its stance feet stay where the table has them; only the pace changes.
//!
//! Both durations are bounded ([`MAX_APPROACH_S`]): a bounded number of steps.

use super::reference::Reference;
use crate::energy::ActuatorLine;
use strider_shared::MAX_JOINTS;

/// The longest move, s (a posture change that needs more is made at a speed
/// above `speed_fraction`), and the longest spin-up.
pub const MAX_APPROACH_S: f32 = 5.0;

/// Peak of `H'` on [0, 1] (at `τ = 1/2`): the quintic's peak speed is this
/// times the mean speed.
const PEAK_SPEED_RATIO: f32 = 1.875;

/// Postures closer than this on every joint (rad) need no move.
const SAME_POSTURE: f32 = 1e-4;

/// The move's duration, s, from the held posture `from` to the target
/// `to` (first `to.n` joints): see the module documentation; 0 when the
/// postures agree. A non-finite or non-positive speed limit counts as no
/// limit on that joint.
pub fn move_duration(from: &[f32; MAX_JOINTS], to: &Reference, actuators: &[ActuatorLine<f32>; MAX_JOINTS], speed_fraction: f32, min_s: f32) -> f32 {
    let far = from.iter().zip(to.q.iter()).take(to.n).any(|(h, q)| (q - h).abs() > SAME_POSTURE);
    if !far {
        return 0.0;
    }
    let mut t = if min_s.is_finite() { min_s.max(0.0) } else { 0.0 };
    for ((h, q), a) in from.iter().zip(to.q.iter()).zip(actuators.iter()).take(to.n) {
        let limit = a.max_speed * speed_fraction;
        if limit.is_finite() && limit > 0.0 {
            let need = PEAK_SPEED_RATIO * (q - h).abs() / limit;
            if need.is_finite() {
                t = t.max(need);
            }
        }
    }
    t.min(MAX_APPROACH_S)
}

fn bounded(t: f32) -> f32 {
    if t.is_finite() {
        t.clamp(0.0, MAX_APPROACH_S)
    } else {
        0.0
    }
}

/// A planned approach and its progress.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Approach {
    from: [f32; MAX_JOINTS],
    to: [f32; MAX_JOINTS],
    n: usize,
    contacts: u8,
    move_s: f32,
    ramp_s: f32,
    elapsed_s: f32,
}

impl Approach {
    /// The approach from the held posture `from` with the feet `contacts`
    /// down to the table's first sample `to`: a move over `move_s`, then the
    /// spin-up over `ramp_s` seconds.
    pub fn new(from: &[f32; MAX_JOINTS], contacts: u8, to: &Reference, move_s: f32, ramp_s: f32) -> Self {
        Approach { from: *from, to: to.q, n: to.n.min(MAX_JOINTS), contacts, move_s: bounded(move_s), ramp_s: bounded(ramp_s), elapsed_s: 0.0 }
    }

    /// Its duration, s.
    pub fn duration_s(&self) -> f32 {
        self.move_s + self.ramp_s
    }

    /// Time left, s (0 when done).
    pub fn remaining_s(&self) -> f32 {
        (self.duration_s() - self.elapsed_s).max(0.0)
    }

    /// Whether the joints are moving to the table's first posture (the gait
    /// clock waits).
    pub fn moving(&self) -> bool {
        self.elapsed_s < self.move_s && self.move_s > 0.0
    }

    /// Whether the gait runs at full speed.
    pub fn done(&self) -> bool {
        self.elapsed_s >= self.duration_s()
    }

    /// Moves the approach on by `dt_s` seconds.
    pub fn advance(&mut self, dt_s: f32) {
        self.elapsed_s = (self.elapsed_s + dt_s.max(0.0)).min(self.duration_s());
    }

    /// The gait clock's rate `(ṡ, s̈)` now (dimensionless, 1/s): `(0, 0)`
    /// while moving, then the spin-up, `(1, 0)` when done.
    pub fn rate(&self) -> (f32, f32) {
        if self.elapsed_s < self.move_s {
            return (0.0, 0.0);
        }
        if self.ramp_s <= 0.0 || self.done() {
            return (1.0, 0.0);
        }
        let x = ((self.elapsed_s - self.move_s) / self.ramp_s).clamp(0.0, 1.0);
        (x * x * (3.0 - 2.0 * x), 6.0 * x * (1.0 - x) / self.ramp_s)
    }

    /// Replaces the table's reference `r` (sampled at the clock's phase) by
    /// the approach's: while moving, the quintic at rest between the
    /// postures with the held contacts and no feed-forward torque; while
    /// spinning up, the table's velocities and accelerations at the clock's
    /// pace. (Under PD the controller then adds the static torques of the
    /// moving posture, [`super::hold`], as it does in Hold.)
    pub fn reference(&self, r: &mut Reference) {
        if self.moving() {
            let tt = self.move_s;
            let x = (self.elapsed_s / tt).clamp(0.0, 1.0);
            let h = x * x * x * (10.0 + x * (-15.0 + 6.0 * x));
            let dh = 30.0 * x * x * (1.0 - x) * (1.0 - x) / tt;
            let ddh = 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x) / (tt * tt);
            let outs = r.q.iter_mut().zip(r.qd.iter_mut()).zip(r.qdd.iter_mut());
            for (((q, qd), qdd), (a, b)) in outs.zip(self.from.iter().zip(self.to.iter())).take(self.n) {
                *q = a + (b - a) * h;
                *qd = (b - a) * dh;
                *qdd = (b - a) * ddh;
            }
            r.contacts = self.contacts;
            r.tau_ff = [0.0; MAX_JOINTS];
            return;
        }
        let (sd, sdd) = self.rate();
        for (qd, qdd) in r.qd.iter_mut().zip(r.qdd.iter_mut()).take(self.n) {
            *qdd = *qdd * sd * sd + *qd * sdd;
            *qd *= sd;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn target() -> Reference {
        let mut r = Reference::new();
        r.n = 3;
        r.q[..3].copy_from_slice(&[0.5, -0.6, 0.1]);
        r.qd[..3].copy_from_slice(&[1.0, 0.0, -2.0]);
        r.qdd[..3].copy_from_slice(&[3.0, -1.0, 0.0]);
        r.tau_ff[..3].copy_from_slice(&[0.2, 0.2, 0.2]);
        r.contacts = 0b0101;
        r
    }

    /// The approach's reference at `t` for the table reference `table`.
    fn at(a: &Approach, t: f32, table: &Reference) -> Reference {
        let mut a = *a;
        a.elapsed_s = 0.0;
        a.advance(t);
        let mut r = *table;
        a.reference(&mut r);
        r
    }

    #[test]
    fn the_move_goes_from_rest_to_rest_on_the_held_feet() {
        let from = [0.1; MAX_JOINTS];
        let to = target();
        let a = Approach::new(&from, 0b1111, &to, 0.8, 0.5);
        let r0 = at(&a, 0.0, &to);
        let r1 = at(&a, 0.8 - 1e-4, &to);
        for j in 0..3 {
            assert!((r0.q[j] - 0.1).abs() < 1e-6 && r0.qd[j].abs() < 1e-6 && r0.qdd[j].abs() < 1e-5);
            assert!((r1.q[j] - to.q[j]).abs() < 1e-4, "q {j}");
            assert!(r1.qd[j].abs() < 1e-3, "qd {j}");
        }
        assert_eq!((r0.contacts, r0.tau_ff), (0b1111, [0.0; MAX_JOINTS]));
        assert_eq!(a.rate(), (0.0, 0.0));
        // derivatives of the quintic are those of its position
        let h = 1e-3;
        for k in 1..8 {
            let t = 0.1 * k as f32;
            let (m, c, p) = (at(&a, t - h, &to), at(&a, t, &to), at(&a, t + h, &to));
            for j in 0..3 {
                assert!(((p.q[j] - m.q[j]) / (2.0 * h) - c.qd[j]).abs() < 2e-2, "qd {j} at {t}");
                assert!(((p.qd[j] - m.qd[j]) / (2.0 * h) - c.qdd[j]).abs() < 0.2, "qdd {j} at {t}");
            }
        }
    }

    #[test]
    fn the_spin_up_takes_the_tables_path_at_a_rising_pace() {
        let to = target();
        let a = Approach::new(&to.q, 0b1111, &to, 0.0, 0.5);
        let mut b = a;
        let mut s = 0.0f32;
        let mut last = 0.0f32;
        for _ in 0..510 {
            let (sd, sdd) = b.rate();
            assert!((0.0..=1.0).contains(&sd) && sd >= last - 1e-6 && sdd >= -1e-6);
            last = sd;
            s += sd * 0.001;
            b.advance(0.001);
        }
        s -= 0.01; // the 10 steps after the ramp at full pace
        assert!(b.done() && b.rate() == (1.0, 0.0));
        // ∫ṡ dt over the ramp is half of it
        assert!((s - 0.25).abs() < 2e-3, "{s}");
        let mid = at(&a, 0.25, &to);
        let (sd, sdd) = (0.5, 6.0 * 0.25 / 0.5);
        assert_eq!(mid.q, to.q);
        assert_eq!(mid.contacts, to.contacts);
        assert_eq!(mid.tau_ff, to.tau_ff);
        for j in 0..3 {
            assert!((mid.qd[j] - to.qd[j] * sd).abs() < 1e-6);
            assert!((mid.qdd[j] - (to.qdd[j] * sd * sd + to.qd[j] * sdd)).abs() < 1e-5);
        }
    }

    #[test]
    fn move_duration_keeps_the_peak_speed_under_the_fraction_of_the_limit() {
        let line = ActuatorLine { gear_ratio: 1.0, efficiency: 1.0, slope: 1.0, max_speed: 2.0, peak_torque: None };
        let acts = [line; MAX_JOINTS];
        let to = target();
        let from = [0.0; MAX_JOINTS];
        // largest move 0.6 rad at 0.5 · 2 rad/s: 1.875 · 0.6 / 1 = 1.125 s
        let t = move_duration(&from, &to, &acts, 0.5, 0.2);
        assert!((t - 1.125).abs() < 1e-5, "{t}");
        let a = Approach::new(&from, 0, &to, t, 0.0);
        let peak = (0..1000).map(|k| at(&a, t * k as f32 / 1000.0, &to).qd[1].abs()).fold(0.0f32, f32::max);
        assert!(peak <= 1.0 + 1e-3, "{peak}");
        assert_eq!(move_duration(&to.q, &to, &acts, 0.5, 0.2), 0.0);
        assert_eq!(move_duration(&from, &to, &acts, 1e-6, 0.2), MAX_APPROACH_S);
        assert_eq!(move_duration(&from, &to, &acts, f32::NAN, f32::NAN), 0.0);
    }

    #[test]
    fn finishes_and_reports_the_time_left() {
        let mut a = Approach::new(&[0.0; MAX_JOINTS], 0, &target(), 0.01, 0.01);
        assert!(!a.done() && (a.remaining_s() - 0.02).abs() < 1e-6);
        for _ in 0..30 {
            a.advance(0.001);
        }
        assert!(a.done() && a.remaining_s() == 0.0);
        let z = Approach::new(&[0.0; MAX_JOINTS], 0, &target(), f32::NAN, f32::INFINITY);
        assert!(z.done());
    }
}

//! The monitors: measurement checks and the fall detector.
//!
//! [`check_measurement`] runs in every mode; [`FallDetector`] in Hold and
//! Track. Tilt and S_H must stay beyond their bounds for
//! [`ControlConfig::fall_steps`] steps (a single noisy sample is not a fall); a
//! joint beyond its limit counts at once.

use super::config::ControlConfig;
use super::measurement::Measurement;
use crate::model::Model;
use strider_shared::msg::TransitionCause;

/// Largest |base position| (m) and |base speed| (m/s, rad/s) a measurement
/// may have before it is "out of range".
const BASE_RANGE: f32 = 1.0e3;
const BASE_SPEED: f32 = 1.0e2;

/// Checks a measurement: every value finite (`TransitionCause::NotFinite`), Bryant
/// roll and pitch within ±π, the base within [`BASE_RANGE`], base rates within
/// [`BASE_SPEED`] (`TransitionCause::OutOfRange`). Joint speeds are checked by
/// [`joint_overspeed`], whose verdict must persist
/// ([`ControlConfig::overspeed_steps`]).
pub fn check_measurement<const NV: usize>(m: &Measurement<NV>) -> Result<(), TransitionCause> {
    if !m.q.iter().chain(m.v.iter()).all(|x| x.is_finite()) {
        return Err(TransitionCause::NotFinite);
    }
    let pi = core::f32::consts::PI;
    let base_q_ok = m.q.iter().take(6).enumerate().all(|(k, x)| if k < 3 { x.abs() <= BASE_RANGE } else { x.abs() <= 4.0 * pi });
    let tilt_ok = m.q.get(3..5).is_some_and(|a| a.iter().all(|x| x.abs() <= pi));
    let base_v_ok = m.v.iter().take(6).all(|x| x.abs() <= BASE_SPEED);
    if base_q_ok && tilt_ok && base_v_ok {
        Ok(())
    } else {
        Err(TransitionCause::OutOfRange)
    }
}

/// Whether a measured joint speed exceeds `overspeed_factor` times its limit.
pub fn joint_overspeed<const NB: usize, const NV: usize>(model: &Model<f32, NB, NV>, config: &ControlConfig, m: &Measurement<NV>) -> bool {
    m.v.iter().skip(6).zip(super::config::joint_limits(model)).any(|(v, (_, vmax))| v.abs() > config.overspeed_factor * vmax)
}

/// The torso's tilt (rad): the angle between its z axis and the world's, from
/// the Bryant angles (`cos tilt = cos φ cos θ`).
pub fn tilt(roll: f32, pitch: f32) -> f32 {
    libm::acosf((libm::cosf(roll) * libm::cosf(pitch)).clamp(-1.0, 1.0))
}

/// The fall detector's persistence counters.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FallDetector {
    tilt_steps: u16,
    s_h_steps: u16,
}

impl FallDetector {
    /// Resets the counters (on entering Hold or Track).
    pub fn reset(&mut self) {
        *self = FallDetector::default();
    }

    /// One step of the detector: the measurement `m`, the stability index
    /// `s_h` (`None`: undefined, e.g. fewer than two feet down) with `legs`
    /// feet in contact. Returns the cause of a fall, if there is one.
    pub fn check<const NB: usize, const NV: usize>(
        &mut self,
        model: &Model<f32, NB, NV>,
        config: &ControlConfig,
        m: &Measurement<NV>,
        s_h: Option<f32>,
        legs: u32,
    ) -> Option<TransitionCause> {
        let margin = config.joint_limit_margin;
        let beyond = model.bodies.iter().skip(1).any(|b| {
            let n = b.nq();
            let qs = m.q.get(b.idx_q..b.idx_q + n).unwrap_or(&[]);
            qs.iter().zip(b.lower.iter().zip(b.upper.iter())).any(|(q, (lo, up))| *q < *lo - margin || *q > *up + margin)
        });
        if beyond {
            return Some(TransitionCause::JointLimit);
        }
        let (roll, pitch) = (m.q.get(3).copied().unwrap_or(0.0), m.q.get(4).copied().unwrap_or(0.0));
        let tilted = tilt(roll, pitch) > config.tilt_max;
        self.tilt_steps = if tilted { self.tilt_steps.saturating_add(1) } else { 0 };
        let unstable = legs >= u32::from(config.s_h_min_legs) && s_h.is_some_and(|s| s < config.s_h_min);
        self.s_h_steps = if unstable { self.s_h_steps.saturating_add(1) } else { 0 };
        let n = config.fall_steps.max(1);
        if self.tilt_steps >= n {
            Some(TransitionCause::Tilt)
        } else if self.s_h_steps >= n {
            Some(TransitionCause::Unstable)
        } else {
            None
        }
    }
}

//! The simulator's settings.

use super::error::{check_time, SimError};
use super::integrator::{Integrator, StepControl};
use serde::{Deserialize, Serialize};

/// Baumgarte stabilization of the contact drift: the acceleration-level
/// constraint `J q̈ + J̇ q̇ = 0` is replaced by
/// `J q̈ + J̇ q̇ + kd · J q̇ + kp · e = 0`, with `e` the position error of the foot
/// from its anchor (the point where it stuck; for a sliding foot, its
/// height above the ground). Without it, an acceleration-level constraint lets
/// the foot drift by the integration error; with it, the drift decays.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Baumgarte {
    /// Position gain (1/s²).
    pub kp: f64,
    /// Velocity gain (1/s).
    pub kd: f64,
}

/// Everything a run can be tuned by.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SimConfig {
    /// The integrator.
    pub integrator: Integrator,
    /// RK4: the fixed step (s). Dormand-Prince: the first step tried (s).
    pub dt: f64,
    /// Dormand-Prince: relative tolerance.
    pub rtol: f64,
    /// Dormand-Prince: absolute tolerance.
    pub atol: f64,
    /// Dormand-Prince: smallest step (s).
    pub h_min: f64,
    /// Dormand-Prince: largest step (s).
    pub h_max: f64,
    /// Coulomb friction coefficient `μ_t` of eq. 5.
    pub mu: f64,
    /// Drift stabilization of the held contacts (`None`: off).
    pub baumgarte: Option<Baumgarte>,
    /// A free foot touches down when it is this far below the ground (m); a
    /// sliding or sticking foot lifts off when its normal force is below
    /// `-force_tolerance`. These small margins keep a mode that was just
    /// entered from switching back at once on round-off.
    pub contact_tolerance: f64,
    /// See `contact_tolerance` (N).
    pub force_tolerance: f64,
    /// A sliding foot sticks again when its velocity along the sliding
    /// direction falls below `-slip_velocity` (m/s); also the regularization
    /// of the sliding direction at the start of a slip.
    pub slip_velocity: f64,
    /// A foot that touches down slower than this along the ground normal
    /// (m/s) enters contact without the impact map: the drift
    /// stabilization takes up its velocity, and the forces decide which feet
    /// stay down. Rigid impacts at vanishing speed only redistribute
    /// round-off: measured on the built-in quadruped standing on four feet
    /// after a 1e-6 perturbation, two front feet touching down at ~0.25 mm/s
    /// each released the other through a pulling impulse, 18 000 times in
    /// 0.2 s. 0: every touchdown is an impact.
    pub impact_velocity: f64,
    /// Event times are located to this precision (s).
    pub event_time_tolerance: f64,
    /// Most contact events at one instant before the run stops with
    /// [`SimError::TooManyEvents`].
    pub max_events_per_instant: usize,
    /// Most contact events within any 1 ms of simulated time before the run
    /// stops with [`SimError::Chatter`] (a gait has a few per foot per
    /// step; 0: no limit).
    pub max_events_per_ms: usize,
    /// Controller sampling: `None` calls the controller at every evaluation
    /// of the dynamics (continuous feedback); `Some(p)` holds its torques
    /// for `p` seconds (a digital controller at `1/p` Hz).
    pub control_period: Option<f64>,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            integrator: Integrator::DormandPrince,
            dt: 1e-3,
            rtol: 1e-8,
            atol: 1e-10,
            h_min: 1e-12,
            h_max: 1e-2,
            mu: 0.8,
            baumgarte: Some(Baumgarte { kp: 400.0, kd: 40.0 }),
            contact_tolerance: 1e-9,
            force_tolerance: 1e-9,
            slip_velocity: 1e-6,
            impact_velocity: 1e-3,
            event_time_tolerance: 1e-11,
            max_events_per_instant: 64,
            max_events_per_ms: 1000,
            control_period: None,
        }
    }
}

impl SimConfig {
    /// How deep inside the ground (m) a released foot must be for its
    /// touchdown to be re-armed there ([`super::ContactState::release`]):
    /// ten contact tolerances.
    pub fn release_depth(&self) -> f64 {
        10.0 * self.contact_tolerance
    }

    /// Fixed-step RK4 at `dt` with the controller sampled every step: the
    /// real-time emulation setting.
    pub fn rk4(dt: f64) -> Self {
        SimConfig { integrator: Integrator::Rk4, dt, control_period: Some(dt), ..Self::default() }
    }
    /// Adaptive Dormand-Prince at the given tolerances.
    pub fn adaptive(rtol: f64, atol: f64) -> Self {
        SimConfig { integrator: Integrator::DormandPrince, rtol, atol, ..Self::default() }
    }
    /// The step control of the adaptive integrator.
    pub fn step_control(&self) -> StepControl {
        StepControl { rtol: self.rtol, atol: self.atol, h_min: self.h_min, h_max: self.h_max }
    }
    /// Check every setting.
    pub fn validate(&self) -> Result<(), SimError> {
        check_time("dt", self.dt)?;
        check_time("h_max", self.h_max)?;
        check_time("h_min", self.h_min)?;
        check_time("event_time_tolerance", self.event_time_tolerance)?;
        if let Some(p) = self.control_period {
            check_time("control_period", p)?;
        }
        let bad = |s: &str| Err(SimError::BadConfig(s.to_string()));
        if !(self.rtol > 0.0 && self.rtol.is_finite() && self.atol > 0.0 && self.atol.is_finite()) {
            return bad("rtol and atol must be positive and finite");
        }
        if !(self.mu >= 0.0 && self.mu.is_finite()) {
            return bad("friction coefficient mu must be >= 0 and finite");
        }
        if !(self.impact_velocity >= 0.0 && self.impact_velocity.is_finite()) {
            return bad("impact_velocity must be >= 0 and finite");
        }
        if !(self.contact_tolerance >= 0.0 && self.force_tolerance >= 0.0 && self.slip_velocity > 0.0) {
            return bad("contact_tolerance, force_tolerance must be >= 0, slip_velocity > 0");
        }
        if let Some(b) = self.baumgarte {
            if !(b.kp >= 0.0 && b.kd >= 0.0 && b.kp.is_finite() && b.kd.is_finite()) {
                return bad("Baumgarte gains must be >= 0 and finite");
            }
        }
        if self.max_events_per_instant == 0 {
            return bad("max_events_per_instant must be > 0");
        }
        Ok(())
    }
}

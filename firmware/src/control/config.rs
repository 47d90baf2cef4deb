//! The controller's settings: control law, gains, actuator lines, monitors.

use crate::energy::ActuatorLine;
use crate::model::Model;
use strider_shared::msg::ControlLaw;
use strider_shared::MAX_JOINTS;

/// Which torque law tracks the reference.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Law {
    /// Decentralized PD with the table's feed-forward torque (paper Fig. 5):
    /// `τ = τ_ff + K_p (q_ref − q) + K_d (q̇_ref − q̇)`, joint by joint.
    PdFeedForward,
    /// Centralized computed torque with the model (paper Fig. 6): the desired
    /// acceleration `q̈_ref + K_p' e + K_d' ė`, RNEA, and the contact forces that
    /// make the unactuated base rows hold (see [`super::computed_torque`]).
    ComputedTorque,
}

/// The law as the wire carries it (`HostMsg::SetLaw`).
impl From<ControlLaw> for Law {
    fn from(l: ControlLaw) -> Self {
        match l {
            ControlLaw::PdFeedForward => Law::PdFeedForward,
            ControlLaw::ComputedTorque => Law::ComputedTorque,
        }
    }
}

impl From<Law> for ControlLaw {
    fn from(l: Law) -> Self {
        match l {
            Law::PdFeedForward => ControlLaw::PdFeedForward,
            Law::ComputedTorque => ControlLaw::ComputedTorque,
        }
    }
}

/// Computed torque: what the base's desired acceleration is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BaseAcceleration {
    /// Zero on the position, the levelling feedback (`base_kp`, `base_kd`)
    /// on the angles, whatever the stance legs do.
    Level,
    /// The levelling feedback corrected so that the feet in contact do not
    /// accelerate (see [`super::computed_torque::contact_consistent_base`]).
    ContactConsistent,
}

/// Everything the controller is configured with. [`ControlConfig::for_model`]
/// gives defaults for a model; every field may be changed before
/// [`super::Controller::new`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControlConfig {
    /// Control rate, Hz (1 kHz by default). The step is `1 / rate_hz` seconds.
    pub rate_hz: u32,
    /// The torque law.
    pub law: Law,
    /// Default PD gains (Fig. 5), N·m/rad, per actuated joint; a table sample's
    /// own gains replace them, `SetGains` from the host changes them.
    pub kp: [f32; MAX_JOINTS],
    /// Default PD damping gains, N·m·s/rad, per actuated joint.
    pub kd: [f32; MAX_JOINTS],
    /// Computed torque: position feedback on the desired acceleration, 1/s²
    /// (`ω²` of the closed-loop error dynamics).
    pub ct_kp: f32,
    /// Computed torque: velocity feedback on the desired acceleration, 1/s (`2 ζ ω`).
    pub ct_kd: f32,
    /// Computed torque: the weight of the decentralized joint PD (`kp`, `kd`
    /// or the table's gains) added to the model's torques (0: pure computed
    /// torque; see [`super::computed_torque`] for the step and for why the default is 0.4).
    pub ct_joint_pd: f32,
    /// Computed torque: desired base angular acceleration `−k_p (φ, θ, 0) −
    /// k_d (φ̇, θ̇, ψ̇)` keeps the torso level, 1/s².
    pub base_kp: f32,
    /// Base attitude damping, 1/s.
    pub base_kd: f32,
    /// Computed torque: the base's desired acceleration.
    pub ct_base: BaseAcceleration,
    /// The contact-consistent base in the directions the feet leave free:
    /// 0 takes the base's dynamics, 1 the levelling feedback (which the
    /// contact forces cannot then meet), between a blend (dimensionless).
    pub base_null_level: f32,
    /// Relative Tikhonov regularization of the contact-force solve (times the
    /// largest diagonal entry of `J_baseᵀ J_base`).
    pub force_regularization: f32,
    /// Track entered from Hold: before the gait clock runs, the joints
    /// approach the table's first sample from the held posture with a peak
    /// speed of at most this fraction of each joint's speed limit
    /// (dimensionless; 0: jump to the table's first sample). See
    /// [`super::approach`].
    pub approach_speed: f32,
    /// The shortest move of the approach (when the postures differ), s.
    pub approach_min_s: f32,
    /// Track entered from Hold: the gait clock's spin-up from rest to full
    /// pace after the move, s (0: full pace at once).
    pub spin_up_s: f32,
    /// Foot placement ([`super::foot_placement`]): swing feet land
    /// `placement_gain` × the torso's horizontal velocity error further, s
    /// (0: off, the default: see the module for what it did and did not do
    /// in the emulator; about `√(h/g)` ≈ 0.1 s for the built-in quadruped).
    pub placement_gain: f32,
    /// The lag of a swing foot's placement offset behind its target, s.
    pub placement_tau: f32,
    /// The largest placement offset, m.
    pub placement_max: f32,
    /// The fastest a placement offset moves (on top of the table's swing), m/s.
    pub placement_speed: f32,
    /// Levelling of the legs' references against the torso's measured roll
    /// and pitch (dimensionless, 0: off, 1: full; see
    /// [`super::foot_placement`]).
    pub placement_level: f32,
    /// A liftoff waits for the touchdowns ([`super::touchdown`]): the longest
    /// the gait clock holds for a planned touchdown that has not happened, s
    /// (0, the default: never; needs contact sensing in the measurement; see
    /// the module for what 0.1 s did in the emulator).
    pub touchdown_wait_s: f32,
    /// While the clock holds, the late feet reach down at this speed, m/s …
    pub reach_speed: f32,
    /// … to at most this far below their planned path, m.
    pub reach_max: f32,
    /// Damping mode: `τ = −d q̇`, N·m·s/rad.
    pub damping: f32,
    /// Under PD, Hold and the approach's move add the static torques of the
    /// measured posture on the feet down ([`super::hold::static_torques`])
    /// as feed-forward, so that the joint PD only corrects (without them a
    /// robot held on three feet sags onto two).
    pub hold_gravity: bool,
    /// Entering Hold without measured contacts, the feet within this height
    /// of the lowest foot are the ones down ([`super::hold::feet_down`]), m.
    pub hold_feet_tolerance: f32,
    /// Actuator characteristic lines (eq. 9), per actuated joint.
    pub actuators: [ActuatorLine<f32>; MAX_JOINTS],
    /// Fall detector: largest base tilt (angle between torso z and world z), rad.
    pub tilt_max: f32,
    /// Fall detector: S_H below this (kg·m²/s) is a fall …
    pub s_h_min: f32,
    /// … when at least this many feet are in contact (with two legs S_H is
    /// routinely negative in a trot: the paper's two-leg rule).
    pub s_h_min_legs: u8,
    /// Steps a tilt or S_H violation must last before it counts as a fall.
    pub fall_steps: u16,
    /// Fall detector: a measured joint position beyond its limit by more than
    /// this (rad) is a fall.
    pub joint_limit_margin: f32,
    /// A measured joint speed above this multiple of its limit is out of range
    /// (a sensor fault, not a motion) …
    pub overspeed_factor: f32,
    /// … when it lasts this many steps: a foot's touchdown (an impact) makes
    /// a light leg's joint speeds jump for a step or two (measured in the
    /// emulator: 12–13 rad/s on the quadruped's knees after a
    /// swing foot scuffed the ground, against 4 × 2.84 rad/s), which is a
    /// motion, not a broken sensor.
    pub overspeed_steps: u16,
    /// Bad measurements lasting this many steps in damping end in the fault mode.
    pub sensor_fault_steps: u16,
    /// Swing-tip speed for S_H's `H_max`, m/s.
    pub v_tip_max: f32,
    /// Ground height for the ZMP, m.
    pub ground_z: f32,
    /// Telemetry every this many steps (and at every transition).
    pub telemetry_every: u32,
}

/// Default joint PD derivative gain, N·m·s/rad (with `kp` = 6 N·m/rad on
/// every joint).
///
/// A joint PD loop is a discrete feedback: the torque, held for one period
/// `dt`, comes from the state `k` periods old. On a mode of joint-space
/// inertia `λ` it is `w' = w − a w₋ₖ − b q₋ₖ` with `a = kd·dt/λ`,
/// `b = kp·dt²/λ`. The fastest mode of a swing leg is not the shank about
/// the knee (`M_kk ≈ 3.3·10⁻⁵ kg·m²`) but the knee against hip flexion, the
/// smallest eigenvalue of the leg's 3 × 3 joint-space inertia: 1.9·10⁻⁵
/// kg·m² standing, 1.1·10⁻⁵ in the optimized trots' postures. There, at
/// 1 kHz, `a ≈ 1.8` and `b ≈ 0.55`:
/// - without delay (`k = 0`) the loop is stable (spectral radius 0.79 on
///   that mode, 0.98 over all modes of the leg, the slow ones);
/// - **with one period of delay it is not** (radius 1.46 on the worst leg
///   and posture), and with `kp = 6` no `kd` from 0.003 to 0.02 brings the
///   fast mode's radius under 1.2. In the emulator
///   the optimized trots fall 20 ms after `Start` with `--delay 1`.
/// - Knee gains of 2 N·m/rad and 0.006 N·m·s/rad ([`DELAY_TOLERANT_KNEE`])
///   are stable with one period (radius 0.99, the slow hip modes), not with
///   two. They walk the optimized trots with one period of delay, at a cost
///   in tracking without delay (BENCHMARKS.md, "Emulator").
///
/// (`firmware/src/control/tests.rs`,
/// `the_swing_leg_under_default_pd_needs_soft_knees_for_one_period_of_delay`,
/// simulates the linearized loop on the model's CRBA inertia. The earlier
/// design rule here took `M_kk` for the inertia and ignored `kp`, and so
/// claimed stability with one period of delay.)
pub const DEFAULT_KD: f32 = 0.02;

/// PD gains `(kp N·m/rad, kd N·m·s/rad)` for the knees of the built-in
/// quadruped (`quadruped::KNEES`) that keep a swing leg stable with one
/// period of measurement delay at 1 kHz (see [`DEFAULT_KD`]); the hips keep
/// the defaults.
pub const DELAY_TOLERANT_KNEE: (f32, f32) = (2.0, 0.006);

/// Default damping-mode coefficient `d` (`τ = −d q̇`), N·m·s/rad.
///
/// Damping alone is `w' = w − a w₋ₖ`, `a = d·dt/λ`: stable for `a < 2`
/// without delay and for `a < 1` with one period. On the fastest swing-leg
/// mode (`λ ≈ 1.1·10⁻⁵ kg·m²`, see [`DEFAULT_KD`]) 0.006 gives `a ≈ 0.55`,
/// stable either way; the former 0.02 (`a ≈ 1.8`) was not with one period
/// of delay.
pub const DEFAULT_DAMPING: f32 = 0.006;

impl ControlConfig {
    /// Defaults for a model with a floating base and `nv − 6` actuated joints:
    /// 1 kHz, computed torque, gains for a small (1-2 kg) quadruped, actuator
    /// lines from the model's limits (see [`default_actuator`]).
    pub fn for_model<const NB: usize, const NV: usize>(model: &Model<f32, NB, NV>) -> Self {
        let mut actuators = [default_actuator(1.0, 3.0); MAX_JOINTS];
        for (a, (effort, speed)) in actuators.iter_mut().zip(joint_limits(model)) {
            *a = default_actuator(effort, speed);
        }
        ControlConfig {
            rate_hz: 1000,
            law: Law::ComputedTorque,
            kp: [6.0; MAX_JOINTS],
            kd: [DEFAULT_KD; MAX_JOINTS],
            ct_kp: 550.0,
            ct_kd: 23.5,
            ct_joint_pd: 0.4,
            base_kp: 100.0,
            base_kd: 20.0,
            ct_base: BaseAcceleration::ContactConsistent,
            base_null_level: 0.0,
            force_regularization: 1e-4,
            approach_speed: 0.5,
            approach_min_s: 0.2,
            spin_up_s: 0.0,
            placement_gain: 0.0,
            placement_tau: 0.03,
            placement_max: 0.03,
            placement_speed: 0.1,
            placement_level: 0.0,
            touchdown_wait_s: 0.0,
            reach_speed: 0.05,
            reach_max: 0.015,
            damping: DEFAULT_DAMPING,
            hold_gravity: true,
            hold_feet_tolerance: 0.005,
            actuators,
            tilt_max: 0.7,
            s_h_min: -0.05,
            s_h_min_legs: 3,
            fall_steps: 20,
            joint_limit_margin: 0.1,
            overspeed_factor: 4.0,
            overspeed_steps: 10,
            sensor_fault_steps: 100,
            v_tip_max: 0.3,
            ground_z: 0.0,
            telemetry_every: 10,
        }
    }

    /// The control period, s.
    pub fn dt(&self) -> f32 {
        1.0 / self.rate_hz.max(1) as f32
    }

    /// The control period, whole µs (what the gait clock advances by).
    pub fn dt_us(&self) -> u32 {
        1_000_000 / self.rate_hz.max(1)
    }
}

/// `(effort, velocity)` limits of the actuated coordinates (after the base's 6).
pub(crate) fn joint_limits<const NB: usize, const NV: usize>(model: &Model<f32, NB, NV>) -> impl Iterator<Item = (f32, f32)> + '_ {
    model.bodies.iter().skip(1).flat_map(|b| b.effort.iter().zip(b.velocity.iter()).take(b.nv()).map(|(e, v)| (*e, *v)))
}

/// An actuator line for a joint with effort limit `effort` (N·m) and speed
/// limit `speed` (rad/s) when no motor data is known: the line reaches zero
/// torque at twice the speed limit and passes through twice the effort at
/// rest, capped by `effort` (so up to the speed limit the cap decides, and the
/// line only bites beyond it). Estimates, not data: replace them with the
/// motor's `ActuatorLine::from_motor_data` on a real robot.
pub fn default_actuator(effort: f32, speed: f32) -> ActuatorLine<f32> {
    let (effort, speed) = (if effort.is_finite() { effort } else { 1.0 }, if speed.is_finite() { speed } else { 3.0 });
    let max_speed = 2.0 * speed;
    let stall = 2.0 * effort;
    ActuatorLine { gear_ratio: 1.0, efficiency: 1.0, slope: max_speed / stall, max_speed, peak_torque: Some(effort) }
}

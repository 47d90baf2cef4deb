//! The controller's modes, the events that move it between them, and the
//! transition table.
//!
//! | event ↓ / mode → | Idle | Hold | Track | Damp | Fault |
//! |---|---|---|---|---|---|
//! | `Start` (a usable table) | Track | Track | · | Track | · |
//! | `Hold` | Hold | · | Hold | Hold | · |
//! | `Damp` | Damp | Damp | Damp | · | Damp |
//! | `Stop` | · | Idle | Idle | Idle | Idle |
//! | link watchdog expired | · | Damp | Damp | · | · |
//! | fall: tilt, S_H, joint beyond limit | · | Damp | Damp | · | · |
//! | measurement NaN / out of range | Damp | Damp | Damp | · ¹ | · |
//! | bad measurements for `sensor_fault_steps` | · | · | · | Fault | · |
//! | internal error (dynamics, non-finite torque) | Fault | Fault | Fault | Fault | · |
//! | a non-repeating table played out | · | · | Hold | · | · |
//!
//! `·`: no transition (a command is ignored and counted). ¹ In damping, joints
//! whose measured speed is not finite get no torque; the others stay damped.
//!
//! Order within one step: (1) a bad measurement, else an expired watchdog (at
//! most one of the two); (2) host commands in arrival order — after a safety
//! transition in this step, while the watchdog is expired or while the
//! measurement is bad only `Damp` and `Stop` are taken, and `Start` also
//! needs a table that fits the robot; (3) in Hold and Track, the fall detector
//! and internal errors while the torques are computed (the torques are then
//! those of the new mode, in the same step); (4) the end of a non-repeating
//! table. A refused command is counted (`ControlStats::refused_commands`).
//!
//! Torques per mode: Idle and Fault none; Damp `−d q̇`; Hold the active law on
//! the posture captured on entry; Track the active law on the gait table.

use strider_shared::msg::{Fault, Mode, TransitionCause};

/// What the controller is doing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ControlMode {
    /// Powered, no torque (after boot and `Stop`).
    Idle,
    /// Holding the posture captured on entry.
    Hold,
    /// Tracking the active gait table.
    Track,
    /// Joint damping: the safe state every fault ends in.
    Damp,
    /// No torque, latched: damping itself is not possible (a sensor lost, an
    /// internal error). Left by `Stop` (to Idle) or `Damp`.
    Fault,
}

/// Why a transition happened.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cause {
    /// The host's `Start`.
    Start,
    /// The host's `Hold`.
    Hold,
    /// The host's `Damp`.
    Damp,
    /// The host's `Stop`.
    Stop,
    /// The link's heartbeat watchdog expired.
    LinkTimeout,
    /// The torso tilted beyond `tilt_max`.
    Tilt,
    /// S_H stayed below `s_h_min`.
    Unstable,
    /// A measured joint position beyond its limit.
    JointLimit,
    /// A measured value is NaN or infinite.
    NotFinite,
    /// A measured value is finite but impossible (overspeed, Bryant angles
    /// beyond ±π, a base far away).
    OutOfRange,
    /// Measurements stayed bad in damping.
    SensorLost,
    /// The dynamics failed or produced non-finite torques from finite inputs.
    Internal,
    /// A non-repeating table reached its end.
    TableEnded,
}

impl Cause {
    /// The wire's fault code for this cause (`Fault::None` for commands).
    pub fn fault(self) -> Fault {
        match self {
            Cause::Start | Cause::Hold | Cause::Damp | Cause::Stop | Cause::TableEnded => Fault::None,
            Cause::LinkTimeout => Fault::LinkTimeout,
            // the wire has no tilt code: a fall is "unstable"
            Cause::Tilt | Cause::Unstable => Fault::Unstable,
            Cause::JointLimit => Fault::JointLimit,
            // the wire has no out-of-range code: a measurement that cannot be used
            Cause::NotFinite | Cause::OutOfRange | Cause::SensorLost => Fault::NotFinite,
            Cause::Internal => Fault::Internal,
        }
    }

    /// The wire's cause (telemetry's `last_transition`): one to one.
    pub fn wire(self) -> TransitionCause {
        match self {
            Cause::Start => TransitionCause::Start,
            Cause::Hold => TransitionCause::Hold,
            Cause::Damp => TransitionCause::Damp,
            Cause::Stop => TransitionCause::Stop,
            Cause::LinkTimeout => TransitionCause::LinkTimeout,
            Cause::Tilt => TransitionCause::Tilt,
            Cause::Unstable => TransitionCause::Unstable,
            Cause::JointLimit => TransitionCause::JointLimit,
            Cause::NotFinite => TransitionCause::NotFinite,
            Cause::OutOfRange => TransitionCause::OutOfRange,
            Cause::SensorLost => TransitionCause::SensorLost,
            Cause::Internal => TransitionCause::Internal,
            Cause::TableEnded => TransitionCause::TableEnded,
        }
    }

    /// Whether the cause is a safety event (not a host command).
    pub fn is_fault(self) -> bool {
        self.fault() != Fault::None
    }
}

impl ControlMode {
    /// The wire's mode.
    pub fn wire(self) -> Mode {
        match self {
            ControlMode::Idle => Mode::Idle,
            ControlMode::Hold => Mode::Holding,
            ControlMode::Track => Mode::Running,
            ControlMode::Damp => Mode::Damping,
            ControlMode::Fault => Mode::Fault,
        }
    }

    /// The transition table (module documentation): the mode `cause` leads to
    /// from `self`, or `None` for no transition.
    pub fn next(self, cause: Cause) -> Option<ControlMode> {
        use ControlMode::{Damp as D, Fault as F, Hold as H, Idle as I, Track as T};
        let to = match (cause, self) {
            (Cause::Start, I | H | D) => T,
            (Cause::Hold, I | T | D) => H,
            (Cause::Damp, I | H | T | F) => D,
            (Cause::Stop, H | T | D | F) => I,
            (Cause::LinkTimeout | Cause::Tilt | Cause::Unstable | Cause::JointLimit, H | T) => D,
            (Cause::NotFinite | Cause::OutOfRange, I | H | T) => D,
            (Cause::SensorLost, D) => F,
            (Cause::Internal, I | H | T | D) => F,
            (Cause::TableEnded, T) => H,
            _ => return None,
        };
        Some(to)
    }
}

impl Transition {
    /// The wire's record of this transition (time wrapping at 2³² µs).
    pub fn wire(&self) -> strider_shared::msg::Transition {
        strider_shared::msg::Transition {
            t_us: (self.t_us & 0xFFFF_FFFF) as u32,
            from: self.from.wire(),
            to: self.to.wire(),
            cause: self.cause.wire(),
        }
    }
}

/// One transition, as the controller logs and reports it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Transition {
    /// Control step at which it happened.
    pub step: u32,
    /// Measurement time, µs.
    pub t_us: u64,
    /// Mode before.
    pub from: ControlMode,
    /// Mode after.
    pub to: ControlMode,
    /// Why.
    pub cause: Cause,
}

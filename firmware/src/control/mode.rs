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
//! the posture captured on entry, on the feet that were down then (PD with
//! the posture's static torques as feed-forward, [`super::hold`]); Track the
//! active law on the gait table.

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

/// The cause of a transition is the wire's [`TransitionCause`] itself (one
/// type on both sides of the link); what the controller derives from it is
/// here.
pub trait CauseExt {
    /// The wire's fault code for this cause (`Fault::None` for commands).
    fn fault(&self) -> Fault;
    /// Whether the cause is a safety event (not a host command).
    fn is_fault(&self) -> bool;
}

impl CauseExt for TransitionCause {
    fn fault(&self) -> Fault {
        use TransitionCause as C;
        match self {
            C::Start | C::Hold | C::Damp | C::Stop | C::TableEnded => Fault::None,
            C::LinkTimeout => Fault::LinkTimeout,
            // the wire has no tilt code: a fall is "unstable"
            C::Tilt | C::Unstable => Fault::Unstable,
            C::JointLimit => Fault::JointLimit,
            // the wire has no out-of-range code: a measurement that cannot be used
            C::NotFinite | C::OutOfRange | C::SensorLost => Fault::NotFinite,
            C::Internal => Fault::Internal,
        }
    }

    fn is_fault(&self) -> bool {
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

    /// The mode the wire's `mode` stands for; `None` for `Stopped`, which this
    /// controller never reports (it stops to Idle).
    pub fn from_wire(mode: Mode) -> Option<ControlMode> {
        match mode {
            Mode::Idle => Some(ControlMode::Idle),
            Mode::Holding => Some(ControlMode::Hold),
            Mode::Running => Some(ControlMode::Track),
            Mode::Damping => Some(ControlMode::Damp),
            Mode::Fault => Some(ControlMode::Fault),
            Mode::Stopped => None,
        }
    }

    /// The transition table (module documentation): the mode `cause` leads to
    /// from `self`, or `None` for no transition.
    pub fn next(self, cause: TransitionCause) -> Option<ControlMode> {
        use ControlMode::{Damp as D, Fault as F, Hold as H, Idle as I, Track as T};
        use TransitionCause as C;
        let to = match (cause, self) {
            (C::Start, I | H | D) => T,
            (C::Hold, I | T | D) => H,
            (C::Damp, I | H | T | F) => D,
            (C::Stop, H | T | D | F) => I,
            (C::LinkTimeout | C::Tilt | C::Unstable | C::JointLimit, H | T) => D,
            (C::NotFinite | C::OutOfRange, I | H | T) => D,
            (C::SensorLost, D) => F,
            (C::Internal, I | H | T | D) => F,
            (C::TableEnded, T) => H,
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
            cause: self.cause,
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
    pub cause: TransitionCause,
}

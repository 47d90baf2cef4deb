//! The onboard tracking controller (paper Sect. 5, Figs. 5 and 6).
//!
//! At a fixed rate (1 kHz by default) [`Controller::step`] takes the measured
//! state ([`Measurement`]), interpolates the active gait table
//! ([`interpolate`]: cubic Hermite, periodic tables wrapped in phase),
//! computes the joint torques with one of two laws ([`Law`]): decentralized
//! PD with the table's feed-forward torque ([`pd`], Fig. 5) or centralized
//! computed torque with the model ([`computed_torque`], Fig. 6: RNEA with the
//! contact forces of a small least-squares solve, [`contact_forces`], that
//! respects the unactuated base rows, plus the joint PD in parallel), clamps them by the actuator line and
//! the torque limits ([`limits`]), computes S_H and the ZMP ([`stability`]),
//! watches for faults ([`monitor`]) and reports ([`telemetry`]). Everything is
//! `f32`, allocation-free and panic-free.
//!
//! # How a step is driven
//!
//! The caller owns the link (anything that implements [`LinkPort`]; the
//! firmware's [`crate::link::Link`] does) and feeds it whatever bytes arrived
//! (`SerialEnd::receive`, `CanEnd`), then calls
//! `controller.step(&mut link, &measurement)` once per period, applies
//! `output.tau[..output.n]` to the joints, and drains outgoing frames
//! (`SerialEnd::transmit`). Inside a step, in order:
//!
//! 1. at a cycle boundary — every step while not tracking, and the step after
//!    the gait clock wraps while tracking — a committed table is activated
//!    (`take_pending_at_boundary`); otherwise a pending table waits;
//! 2. the measurement is checked, then the link watchdog (`must_damp`);
//! 3. host commands (`take_command`) go through the transition table of
//!    [`mode`]; `SetGains` changes the default gains;
//! 4. the torques of the mode; in Hold and Track the fall detector;
//! 5. the gait clock advances by one period (`1 / rate_hz`, not by the
//!    measurement time: the step is the clock);
//! 6. telemetry every `telemetry_every` steps and at every transition
//!    (`send_telemetry`).
//!
//! A host emulator runs the same thing in lock-step: per control period, move
//! the simulator's bytes into the link, build a [`Measurement`] from the
//! simulated state ([`base`] converts a quaternion base), step, apply the
//! torques in the simulator for one period, move the link's frames back.
//! Processor in the loop is the same with the board in QEMU: the state goes
//! to the board and the torques come back as [`robot_bus`] frames (UART2 of
//! the MPS2 board), one step per state frame.
//!
//! # Modes
//!
//! Idle, Hold, Track, Damp, Fault; the transition table is in [`mode`]. Every
//! transition is logged with its step, time and cause
//! ([`Controller::transitions`], [`StepOutput::transitions`]) and goes out in
//! telemetry as the wire's mode, fault code and `last_transition`. The cause
//! is the wire's own [`TransitionCause`](strider_shared::msg::TransitionCause);
//! [`CauseExt`] gives its fault code.

pub mod approach;
pub mod base;
pub mod computed_torque;
pub mod config;
pub mod contact_forces;
pub mod controller;
pub mod description;
pub mod foot_placement;
pub mod hold;
pub mod interpolate;
pub mod limits;
pub mod measurement;
pub mod mode;
pub mod monitor;
pub mod pd;
pub mod phase;
pub mod port;
pub mod quadruped;
pub mod reference;
pub mod robot_bus;
pub mod stability;
pub mod telemetry;
pub mod touchdown;

pub use config::{BaseAcceleration, ControlConfig, Law};
pub use controller::{ControlError, ControlStats, Controller, StepOutput};
pub use measurement::Measurement;
pub use mode::{CauseExt, ControlMode, Transition};
pub use port::LinkPort;
pub use reference::Reference;

use crate::link::LinkConfig;
use crate::model::Model;
use strider_shared::gait::JointLimits;
use strider_shared::MAX_JOINTS;

/// The controller of the built-in quadruped.
pub type QuadrupedController = Controller<{ quadruped::NB }, { quadruped::NV }>;

/// The quadruped's controller with `config` (`None`: the defaults).
pub fn quadruped_controller(config: Option<ControlConfig>) -> Result<QuadrupedController, ControlError> {
    let model = quadruped::model::<f32>()?;
    let config = config.unwrap_or_else(|| ControlConfig::for_model(&model));
    Controller::new(model, config, &quadruped::FOOT_FRAMES)
}

/// The actuator limits of the actuated joints (after a 6-dof base) as the link
/// checks tables against them.
pub fn actuator_limits<const NB: usize, const NV: usize>(model: &Model<f32, NB, NV>) -> [JointLimits; MAX_JOINTS] {
    let mut out = [JointLimits { q_min: 0.0, q_max: 0.0, qd_max: 0.0, tau_max: 0.0 }; MAX_JOINTS];
    let coords = model.bodies.iter().skip(1).flat_map(|b| {
        (0..b.nv()).map(move |k| JointLimits {
            q_min: b.lower.get(k).copied().unwrap_or(f32::NEG_INFINITY),
            q_max: b.upper.get(k).copied().unwrap_or(f32::INFINITY),
            qd_max: b.velocity.get(k).copied().unwrap_or(f32::INFINITY),
            tau_max: b.effort.get(k).copied().unwrap_or(f32::INFINITY),
        })
    });
    for (o, l) in out.iter_mut().zip(coords) {
        *o = l;
    }
    out
}

/// The link configuration of the quadruped: its model hash
/// ([`quadruped::QUADRUPED`]`.hash()`), 12 joints, its actuator limits, a
/// watchdog of `watchdog_us` µs.
pub fn quadruped_link_config(watchdog_us: u64, firmware_version: [u8; 3]) -> Result<LinkConfig, ControlError> {
    let model = quadruped::model::<f32>()?;
    Ok(LinkConfig {
        model_hash: quadruped::QUADRUPED.hash(),
        joint_count: quadruped::NJ as u8,
        actuator_limits: actuator_limits(&model),
        watchdog_us,
        firmware_version,
    })
}

#[cfg(test)]
mod tests;

//! The telemetry record of one step, in the wire's [`Telemetry`] type.

use heapless::Vec;
use strider_shared::msg::{Fault, Mode, Telemetry, Transition};
use strider_shared::MAX_JOINTS;

fn vec(x: &[f32]) -> Vec<f32, MAX_JOINTS> {
    let mut v = Vec::new();
    for a in x.iter().take(MAX_JOINTS) {
        let _ = v.push(*a); // at most MAX_JOINTS
    }
    v
}

/// A telemetry record: time (µs, wrapping at 2³² µs), mode and fault, the
/// measured joint positions and speeds, the commanded (clamped) torques, the
/// tracking error `q_ref − q`, and S_H (kg·m²/s; NaN when undefined: fewer
/// than two feet down), the count of transitions since boot and the latest
/// one with its cause.
#[allow(clippy::too_many_arguments)]
pub fn record(
    t_us: u64,
    mode: Mode,
    fault: Fault,
    q: &[f32],
    qd: &[f32],
    tau: &[f32],
    error: &[f32],
    s_h: Option<f32>,
    transitions: u32,
    last_transition: Option<Transition>,
) -> Telemetry {
    Telemetry {
        t_us: (t_us & 0xFFFF_FFFF) as u32,
        mode,
        fault,
        q: vec(q),
        qd: vec(qd),
        tau: vec(tau),
        tracking_error: vec(error),
        stability_index: s_h.unwrap_or(f32::NAN),
        transitions,
        last_transition,
    }
}

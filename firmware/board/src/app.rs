//! The board-independent main loop: the link on a byte stream, the control
//! loop on the timer.

use embedded_io::{Read, ReadReady, Write};
use strider_firmware::control::robot_bus::{decode_state, encode_torques, state_len, torque_len, TorqueFrame};
use strider_firmware::control::{Controller, QuadrupedController};
use strider_shared::serial::{encode, encoded_max, Decoder};
use strider_firmware::link::serial::{SerialEnd, SERIAL_FRAME_MAX};
use strider_firmware::link::Link;

use crate::board::{ControlTimer, Robot};
use strider_firmware::control::quadruped::{FOOT_FRAMES, NV};

/// Step timing, in core clocks.
#[derive(Clone, Copy, Debug, Default)]
pub struct StepTiming {
    /// Steps timed.
    pub steps: u32,
    /// The last step.
    pub last: u32,
    /// The longest step.
    pub max: u32,
}

/// The controller afresh (step 0, Idle) with telemetry at every step.
/// Not inlined: the new controller is built on this function's stack frame
/// (≈ 33 KB), once, and not on the running loop's.
#[inline(never)]
fn restart_for_lockstep(ctl: &mut QuadrupedController) {
    let mut cfg = *ctl.config();
    cfg.telemetry_every = 1;
    if let Ok(fresh) = Controller::new(ctl.model().clone(), cfg, &FOOT_FRAMES) {
        *ctl = fresh;
    }
}

/// Runs forever: receive, step on every tick, transmit. `console` gets a
/// line of step timing every `report_every` steps (0: never).
///
/// Processor in the loop: once a valid state frame arrives on the robot bus
/// `bus` ([`strider_firmware::control::robot_bus`]), the loop is in
/// lock-step with the host: one step per state frame, at the frame's time
/// (the link's watchdog too), answered by a torque frame with the step's
/// instruction count (`clocks × instructions_per_clock`, the `ctl.step` call
/// alone, on the timer's counter with its interrupt off, so that the counts
/// repeat exactly); the timer's ticks and `robot` are no longer used. On entering lock-step
/// the controller starts afresh (step 0, Idle: the timer's steps before it
/// are forgotten) with telemetry at every step, so the host scores every
/// step; a step's link frames are written before its torque frame, so the
/// host has them when the torques arrive.
#[allow(clippy::too_many_arguments)]
pub fn run<U, B, C, T, R>(
    mut uart: U,
    mut bus: B,
    instructions_per_clock: u32,
    mut console: C,
    mut timer: T,
    mut robot: R,
    link: &mut Link,
    serial: &mut SerialEnd,
    ctl: &mut QuadrupedController,
    frame: &mut [u8; SERIAL_FRAME_MAX],
    report_every: u32,
) -> !
where
    U: Read + ReadReady + Write,
    B: Read + ReadReady + Write,
    C: core::fmt::Write,
    T: ControlTimer,
    R: Robot<NV>,
{
    let mut rx = [0u8; 64];
    let mut timing = StepTiming::default();
    let mut bus_rx: Decoder<{ encoded_max(state_len(NV)) }> = Decoder::new();
    let mut bus_tx = [0u8; encoded_max(torque_len(12))];
    let mut lockstep: Option<u64> = None; // time of the last state frame
    loop {
        while uart.read_ready().unwrap_or(false) {
            let now = lockstep.unwrap_or_else(|| timer.now_us());
            match uart.read(&mut rx) {
                Ok(n) => serial.receive(link, now, rx.get(..n).unwrap_or(&[])),
                Err(_) => link.note_bad_frame(),
            }
        }
        while bus.read_ready().unwrap_or(false) {
            let Ok(n) = bus.read(&mut rx) else { break };
            for &b in rx.get(..n).unwrap_or(&[]) {
                let Some(Ok(state)) = bus_rx.feed(b) else { continue };
                let Ok(m) = decode_state::<NV>(state) else { continue };
                if lockstep.is_none() {
                    restart_for_lockstep(ctl);
                    timer.quiet();
                }
                lockstep = Some(m.t_us);
                let c0 = timer.counter();
                let out = ctl.step(link, &m);
                let dt = timer.counter_elapsed(c0, timer.counter());
                let mut tau = [0.0f32; 12];
                for (o, t) in tau.iter_mut().zip(out.tau.iter()) {
                    *o = *t;
                }
                let (mode, cycles, phase, approaching) = (out.mode, out.cycles, out.phase, out.approaching);
                let reply = TorqueFrame {
                    step: ctl.stats().steps,
                    mode,
                    tau,
                    instructions: dt.saturating_mul(instructions_per_clock),
                    cycles,
                    phase,
                    approaching,
                };
                // the link's answers and telemetry of this step go out first:
                // the host reads them when the torque frame has arrived
                while let Some(k) = serial.transmit(link, frame) {
                    let _ = uart.write_all(frame.get(..k).unwrap_or(&[]));
                }
                let mut raw = [0u8; torque_len(12)];
                if let Ok(k) = encode_torques(&reply, &mut raw) {
                    if let Ok(k) = encode(raw.get(..k).unwrap_or(&[]), &mut bus_tx) {
                        let _ = bus.write_all(bus_tx.get(..k).unwrap_or(&[]));
                    }
                }
            }
        }
        if lockstep.is_none() && timer.tick() {
            let t_us = timer.now_us();
            let m = robot.measure(t_us);
            let c0 = timer.counter();
            let out = ctl.step(link, &m);
            robot.actuate(out.tau.get(..out.n).unwrap_or(&[]));
            let dt = timer.counter_elapsed(c0, timer.counter());
            timing.steps = timing.steps.wrapping_add(1);
            timing.last = dt;
            timing.max = timing.max.max(dt);
            if report_every != 0 && timing.steps % report_every == 0 {
                let _ = writeln!(
                    console,
                    "steps {} mode {:?} step clocks last {} max {}",
                    timing.steps,
                    ctl.mode(),
                    timing.last,
                    timing.max
                );
            }
        }
        while let Some(n) = serial.transmit(link, frame) {
            let _ = uart.write_all(frame.get(..n).unwrap_or(&[]));
        }
    }
}

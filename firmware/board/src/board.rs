//! The board abstraction: what the control loop needs of a board besides a
//! UART (`embedded-io`): a control-rate timer and the robot's sensors and
//! actuators. A port to a real board implements these and `embedded_io`'s
//! `Read + ReadReady + Write` for its UART (see README.md).

use strider_firmware::control::Measurement;

/// The control-rate timer.
pub trait ControlTimer {
    /// `true` once per control period (a tick happened since the last call).
    fn tick(&mut self) -> bool;
    /// Monotonic time, µs.
    fn now_us(&self) -> u64;
    /// Stops the periodic interrupt, the counter keeps running (lock-step:
    /// the host paces the loop, and no interrupt lands inside a timed step).
    fn quiet(&mut self);
    /// The raw counter of core clocks (for step timing; with
    /// [`ControlTimer::counter_elapsed`]).
    fn counter(&self) -> u32;
    /// Core clocks from the [`ControlTimer::counter`] reading `start` to
    /// `end`, for spans shorter than one control period. Unlike differences
    /// of [`ControlTimer::clock_ticks`] it needs no interrupt to have run,
    /// so a step that straddles the period's wrap is timed right.
    fn counter_elapsed(&self, start: u32, end: u32) -> u32;
}

/// The robot's sensors and actuators.
pub trait Robot<const NV: usize> {
    /// The measured state at `t_us`.
    fn measure(&mut self, t_us: u64) -> Measurement<NV>;
    /// Applies joint torques (N·m) until the next call.
    fn actuate(&mut self, tau: &[f32]);
}

//! A liftoff waits for the touchdowns: the gait clock holds while a foot the
//! table has down is not on the ground, if the next step would lift another.
//!
//! A gait table times its touchdowns for a level torso over level ground. In
//! a trot the torso tips about the support diagonal (point feet make no
//! moment about the line through them, see [`super::foot_placement`]), so
//! the swing feet of one side arrive late: measured in the emulator, the
//! constructed trot's new stance pair hung up to 6 mm above the ground at
//! its planned touchdown after a 0.06 rad tilt, while the old pair lifted on
//! the clock and left one foot (or none) under the robot, which fell.
//!
//! With contact sensing (the measurement's `contacts`), before the clock
//! advances by one period:
//!
//! * `planned` = the table's contacts now, `next` = at the next step,
//!   `measured` = the feet on the ground;
//! * if the step lifts a foot (`planned & !next ≠ 0`) while a foot of `next`
//!   is not on the ground (`late = next & !measured ≠ 0`), the clock stays:
//!   the feet already down keep carrying the robot;
//! * a late foot (planned down, not on the ground) reaches down at
//!   [`ControlConfig::reach_speed`] (to [`ControlConfig::reach_max`] below
//!   their planned path, through the legs' jacobians of
//!   [`super::foot_placement`]) from its planned touchdown on, whether or
//!   not the clock waits; while the clock waits the reference's rates are
//!   zero (the plan is stopped in time, not only in position);
//! * after [`ControlConfig::touchdown_wait_s`] without the touchdown the
//!   clock goes on regardless (a foot in a hole is a fall for the detector
//!   to judge, not a reason to stand forever), and the wait is over until
//!   the feet match the plan again.
//!
//! Without contact sensing (`measured` unknown) nothing waits.
//!
//! **Measured, and why it is off by default** (`touchdown_wait_s` = 0):
//! with 0.1 s, `reach_speed` 0.05 m/s and `reach_max` 15 mm, on the
//! constructed trots of `strider_host::emulate::trot_table` with contact
//! sensing (the `emulate_tune` aid, 20 cycles each), it did not make them
//! walk better: of five tables × two laws, against the same runs without
//! it, one ran longer (computed torque, 0.4 s period: 0.23 m walked instead
//! of 0.07 m, then the overspeed check), four fell sooner or stopped
//! sooner. The touchdowns it was written for turned out to be mostly a
//! simulator fault (point feet released a few nanometres inside the ground
//! never touched down again, fixed in `strider_host::sim`), not a late
//! plan.

use super::config::ControlConfig;

/// The state of the wait between steps.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TouchdownWait {
    /// How long the clock has been held, µs.
    waited_us: u32,
    /// The late feet of the last decision (bit `i`: foot `i`).
    late: u8,
    /// The wait timed out and has not been re-armed.
    expired: bool,
}

impl TouchdownWait {
    /// No wait (on entering Hold or Track, or a new table).
    pub fn reset(&mut self) {
        *self = TouchdownWait::default();
    }

    /// The feet to reach down in the coming step: those the last decision
    /// found late (planned down, not on the ground), whether or not the
    /// clock is held.
    pub fn reaching(&self) -> u8 {
        self.late
    }

    /// Whether the clock is being held.
    pub fn holding(&self) -> bool {
        self.waited_us > 0
    }

    /// How far the gait clock may move this step, µs: `dt_us` or 0 (held).
    pub fn decide(&mut self, config: &ControlConfig, planned: u8, next: u8, measured: Option<u8>, dt_us: u32) -> u32 {
        let limit_us = if config.touchdown_wait_s.is_finite() && config.touchdown_wait_s > 0.0 {
            (config.touchdown_wait_s * 1.0e6) as u32
        } else {
            0
        };
        let Some(measured) = measured else {
            self.reset();
            return dt_us;
        };
        let late = next & !measured;
        let lifting = planned & !next;
        if late == 0 || limit_us == 0 {
            // the feet match the plan (a later wait may start afresh), or off
            self.reset();
            return dt_us;
        }
        self.late = late;
        if lifting == 0 || self.expired {
            self.waited_us = 0;
            return dt_us;
        }
        if self.waited_us >= limit_us {
            self.expired = true;
            self.waited_us = 0;
            return dt_us;
        }
        self.waited_us = self.waited_us.saturating_add(dt_us.max(1));
        0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::quadruped;

    fn config(wait_s: f32) -> ControlConfig {
        let mut c = ControlConfig::for_model(&quadruped::model::<f32>().unwrap());
        c.touchdown_wait_s = wait_s;
        c
    }

    #[test]
    fn the_clock_holds_while_a_planned_touchdown_has_not_happened() {
        let c = config(0.005);
        let mut w = TouchdownWait::default();
        // FL+HR down now (0b1001), FR+HL next (0b0110); only FL+HR measured
        assert_eq!(w.decide(&c, 0b1001, 0b0110, Some(0b1001), 1000), 0);
        assert!(w.holding());
        assert_eq!(w.reaching(), 0b0110);
        // FR lands: HL still late, still held
        assert_eq!(w.decide(&c, 0b1001, 0b0110, Some(0b1011), 1000), 0);
        assert_eq!(w.reaching(), 0b0100);
        // both down: the clock moves and the lift goes ahead
        assert_eq!(w.decide(&c, 0b1001, 0b0110, Some(0b1111), 1000), 1000);
        assert!(!w.holding());
        assert_eq!(w.reaching(), 0);
    }

    #[test]
    fn the_wait_ends_after_its_limit_and_is_rearmed_when_the_feet_match() {
        let c = config(0.003);
        let mut w = TouchdownWait::default();
        let late = |w: &mut TouchdownWait| w.decide(&c, 0b1001, 0b0110, Some(0b1001), 1000);
        assert_eq!([late(&mut w), late(&mut w), late(&mut w)], [0, 0, 0]);
        // 3 ms held: the fourth step goes on, and so do the ones after it
        assert_eq!([late(&mut w), late(&mut w)], [1000, 1000]);
        assert!(!w.holding());
        // the feet match the plan again: the next late touchdown waits again
        assert_eq!(w.decide(&c, 0b0110, 0b0110, Some(0b0110), 1000), 1000);
        assert_eq!(late(&mut w), 0);
    }

    #[test]
    fn nothing_waits_without_contact_sensing_or_a_lift_or_a_limit() {
        let mut w = TouchdownWait::default();
        let c = config(0.1);
        assert_eq!(w.decide(&c, 0b1001, 0b0110, None, 1000), 1000);
        // a late foot but nothing lifts (all planned down next): it reaches
        assert_eq!(w.decide(&c, 0b1001, 0b1111, Some(0b1001), 1000), 1000);
        assert_eq!(w.reaching(), 0b0110);
        assert!(!w.holding());
        let off = config(0.0);
        assert_eq!(w.decide(&off, 0b1001, 0b0110, Some(0b1001), 1000), 1000);
        let nan = config(f32::NAN);
        assert_eq!(w.decide(&nan, 0b1001, 0b0110, Some(0b1001), 1000), 1000);
    }
}

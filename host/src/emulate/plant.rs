//! The emulated robot (a quadruped, [`EmuRobot`]) on one of the two simulators, stepped
//! to each control time with the firmware's torques held.

use super::robot::EmuRobot;
use crate::sim::{ContactState, SimConfig, SimError, Simulator, TimeStepping, TimeSteppingConfig};
use crate::robots::{RobotModel, NB, NV};
use serde::Serialize;
use strider_firmware::dynamics::ContactKind;
use std::cell::RefCell;
use std::rc::Rc;

/// Which simulator the emulated robot runs on.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum PlantKind {
    /// [`TimeStepping`]: rigid contacts with Coulomb friction, 0.25 ms
    /// steps, four per control period, always at the control time.
    #[default]
    TimeStepping,
    /// The event-driven hybrid [`Simulator`] (RK4 at 1 ms, one step per
    /// control period): the paper's model, but a step cut short at a
    /// contact event leaves the robot behind the control clock, and a
    /// chattering contact stops the run.
    Events,
}

/// The robot on its simulator.
pub enum Plant {
    /// On the time-stepping simulator.
    Stepping(Box<TimeStepping<NB, NV>>),
    /// On the event-driven simulator, whose controller hook reads the
    /// shared torques.
    Events(Box<Simulator<NB, NV>>, Rc<RefCell<Vec<f64>>>),
}

impl Plant {
    /// The `robot` (quaternion base) with point feet, standing
    /// ([`EmuRobot::standing`]); `armature` (kg·m², every actuated joint:
    /// `J_rotor·N²` of its motor and gear) added to the model's joint-space
    /// inertia.
    pub fn new(kind: PlantKind, period_s: f64, armature: f64, robot: &EmuRobot) -> anyhow::Result<Self> {
        let model = robot.plant_model(armature)?;
        let standing = robot.standing(&model)?;
        let names = robot.feet();
        let feet_names: Vec<&str> = names.iter().map(String::as_str).collect();
        let mut plant = match kind {
            PlantKind::TimeStepping => {
                let cfg = TimeSteppingConfig { dt: period_s / 4.0, ..TimeSteppingConfig::default() };
                Plant::Stepping(Box::new(TimeStepping::new(model, &feet_names, cfg)?))
            }
            PlantKind::Events => {
                let feet: Vec<(&str, ContactKind)> = feet_names.iter().map(|n| (*n, ContactKind::Point)).collect();
                let mut sim = Simulator::new(model, &feet, SimConfig::rk4(period_s))?;
                let tau = Rc::new(RefCell::new(vec![0.0; NV]));
                let t2 = tau.clone();
                sim.set_controller(move |_t: f64, _q: &[f64], _v: &[f64], _c: &[ContactState], out: &mut [f64]| {
                    for (o, t) in out.iter_mut().zip(t2.borrow().iter()) {
                        *o = *t;
                    }
                });
                Plant::Events(Box::new(sim), tau)
            }
        };
        let rest = vec![0.0; plant.model().nv()];
        plant.set_state(0.0, &standing, &rest)?;
        Ok(plant)
    }

    /// The model.
    pub fn model(&self) -> &RobotModel {
        match self {
            Plant::Stepping(s) => s.model(),
            Plant::Events(s, _) => s.model(),
        }
    }
    /// Configuration (quaternion base, length nq).
    pub fn q(&self) -> &[f64] {
        match self {
            Plant::Stepping(s) => s.q(),
            Plant::Events(s, _) => s.q(),
        }
    }
    /// Velocity (length nv).
    pub fn v(&self) -> &[f64] {
        match self {
            Plant::Stepping(s) => s.v(),
            Plant::Events(s, _) => s.v(),
        }
    }
    /// Time (s).
    pub fn time(&self) -> f64 {
        match self {
            Plant::Stepping(s) => s.time(),
            Plant::Events(s, _) => s.time(),
        }
    }
    /// The feet's contact states.
    pub fn contacts(&self) -> &[ContactState] {
        match self {
            Plant::Stepping(s) => s.contacts(),
            Plant::Events(s, _) => s.contacts(),
        }
    }
    /// Set the state at `t`.
    pub fn set_state(&mut self, t: f64, q: &[f64], v: &[f64]) -> Result<(), SimError> {
        match self {
            Plant::Stepping(s) => s.set_state(t, q, v),
            Plant::Events(s, _) => s.set_state(t, q, v),
        }
    }

    /// Hold the joint torques `tau` (length nv − 6, N·m) and advance to
    /// `t_next`: the time-stepping simulator gets there; the event-driven
    /// one takes one step, which a contact event can cut short.
    pub fn advance(&mut self, tau: &[f64], t_next: f64) -> Result<(), SimError> {
        match self {
            Plant::Stepping(s) => {
                let mut full = [0.0; NV];
                for (o, t) in full.iter_mut().skip(6).zip(tau) {
                    *o = *t;
                }
                s.set_torques(&full[..s.model().nv()])?;
                s.step_to(t_next).map(|_| ())
            }
            Plant::Events(s, held) => {
                {
                    let mut h = held.borrow_mut();
                    for (o, t) in h.iter_mut().skip(6).zip(tau) {
                        *o = *t;
                    }
                }
                s.step(t_next).map(|_| ())
            }
        }
    }
}

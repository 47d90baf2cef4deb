//! The hybrid simulator (Sect. 2 of the paper): the tree with unilateral
//! point and flat-foot contacts, event location for touchdown (eq. 4),
//! liftoff and slip (eq. 5), the inelastic impact map (eq. 7), a
//! unit-quaternion base, fixed-step RK4 and adaptive Dormand-Prince 5(4), a
//! controller hook with actuator limits, level or uneven ground, and the
//! Floquet analysis of periodic motions (Sect. 3.1).
//!
//! One concept per file: [`integrator`], [`events`], [`contact_mode`],
//! [`mode_dynamics`] (forces and impacts in a mode), [`held`] (the fast
//! path of held contacts: `base_schur` through the floating base, else
//! [`tree_factor`]; `unrolled` for their short fixed-length kernels),
//! [`terrain`],
//! [`controller`], [`config`], [`simulator`] (the event-driven loop),
//! [`trajectory`], [`floquet`] (with [`on_ground`] for gaits that start on
//! the ground), [`error`].

mod base_schur;
pub mod config;
pub mod contact_mode;
pub mod controller;
pub mod error;
pub mod events;
pub mod floquet;
pub mod held;
pub mod indices;
pub mod integrator;
pub mod mode_dynamics;
pub mod on_ground;
pub mod simulator;
pub mod terrain;
pub mod time_stepping;
pub mod trajectory;
pub mod tree_factor;
mod unrolled;

pub use config::{Baumgarte, SimConfig};
pub use contact_mode::{ContactMode, ContactState, EventKind, EventRecord, Foot};
pub use controller::{ActuatorFn, Controller, PdHold, ZeroTorque};
pub use error::SimError;
pub use integrator::{Integrator, Ode};
pub use simulator::Simulator;
pub use terrain::{Flat, Heightfield, Terrain};
pub use time_stepping::{TimeStepping, TimeSteppingConfig};
pub use trajectory::{Sample, Trajectory};

/// nalgebra, whose matrices the Floquet analysis returns.
pub use nalgebra;

use strider_firmware::model::Model;

/// Whether the joint of body `i` is actuated (every joint but a floating root).
pub fn actuated<const NB: usize, const NV: usize>(model: &Model<f64, NB, NV>, i: usize) -> bool {
    !mode_dynamics::is_floating_root(model, i)
}

/// Per velocity dof: whether it is actuated, and its effort limit (|·|, N·m
/// or N; ∞ where the model gives none).
pub fn actuation<const NB: usize, const NV: usize>(model: &Model<f64, NB, NV>) -> (Vec<bool>, Vec<f64>) {
    let nv = model.nv();
    let mut actuated_dofs = vec![false; nv];
    let mut effort = vec![f64::INFINITY; nv];
    for (i, b) in model.bodies.iter().enumerate() {
        for k in 0..b.nv() {
            actuated_dofs[b.idx_v + k] = actuated(model, i);
            effort[b.idx_v + k] = b.effort[k].abs();
        }
    }
    (actuated_dofs, effort)
}

//! Recursive multibody algorithms, one per file (as in Pinocchio).
//!
//! Every algorithm takes `(&Model, &mut Data, inputs…)`, checks the lengths of
//! its inputs once and returns a [`ModelError`](crate::model::ModelError) if
//! they are wrong, and leaves its results in [`Data`](crate::model::Data).
//! None allocates. Inside, indices come from the validated `Model` (every body
//! index `< nbodies <= NB`, every parent `<` its child, every velocity index
//! `< nv <= NV`), which is why these modules use plain indexing.

pub mod aba;
pub mod all_terms;
pub mod centroidal;
pub mod com;
pub mod contact;
pub mod crba;
pub mod energy;
pub mod impact;
pub mod jacobian;
mod joint_ops;
pub mod kinematics;
pub mod linalg;
pub mod minv;
pub mod rnea;

pub use aba::{aba, aba_with_external_forces};
pub use all_terms::{dynamics_terms, dynamics_terms_without_root_rows, gravity_acceleration};
pub use centroidal::{centroidal_momentum, centroidal_momentum_rate};
pub use com::{center_of_mass, com_jacobian};
pub use contact::{constrained_dynamics, Contact, ContactData, ContactKind};
pub use crba::crba;
pub use energy::{kinetic_energy, potential_energy};
pub use impact::impulse_dynamics;
pub use jacobian::{compute_joint_jacobians, frame_drift, frame_jacobian, frame_placement, frame_velocity, ReferenceFrame};
pub use kinematics::forward_kinematics;
pub use minv::minv;
pub use rnea::{generalized_gravity, nonlinear_effects, rnea};

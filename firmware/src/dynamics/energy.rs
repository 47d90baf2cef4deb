//! Kinetic and potential energy of the multibody system.
#![allow(clippy::indexing_slicing)] // see the module doc of `dynamics`

use crate::model::{Data, Model};
use crate::scalar::Real;

/// Kinetic energy `½ vᵀ M v` (J): the links' from the body twists left by
/// [`super::forward_kinematics`] with `v`, plus the drives' `½ armature·v²`
/// (`v`: the same joint velocities, length `nv`; entries past it are ignored).
pub fn kinetic_energy<T: Real, const NB: usize, const NV: usize>(model: &Model<T, NB, NV>, data: &Data<T, NB, NV>, v: &[T]) -> T {
    let links = model.bodies.iter().enumerate().fold(T::zero(), |e, (i, b)| e + b.inertia.kinetic_energy(&data.v[i]));
    let rotors = model.armature().iter().zip(v).fold(T::zero(), |s, (a, w)| s + *a * *w * *w);
    links + T::from_f64(0.5) * rotors
}

/// Potential energy `-Σ mᵢ g·cᵢ` (J) in the model's gravity field, zero at
/// the world origin, from the placements left by [`super::forward_kinematics`].
pub fn potential_energy<T: Real, const NB: usize, const NV: usize>(model: &Model<T, NB, NV>, data: &Data<T, NB, NV>) -> T {
    model.bodies.iter().enumerate().fold(T::zero(), |e, (i, b)| {
        let c = data.o_m_i[i].act_point(b.inertia.com);
        e - model.gravity.dot(c) * b.inertia.mass
    })
}

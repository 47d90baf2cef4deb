//! Robot models: the built-in robots of the paper and URDF import.
//!
//! Every model is a [`RobotModel`], the firmware's [`Model`] in `f64` with the
//! host's capacities [`NB`] bodies (and frames) and [`NV`] velocity dofs; cast
//! it with [`Model::cast`] for `f32` or dual numbers.
//!
//! * [`biped`]: the planar five-link biped (torso, thighs, shanks) with human
//!   segment data from Winter's anthropometric table; nq = nv = 7.
//! * [`quadruped`]: a Sony AIBO ERS-210 class quadruped (nine bodies, universal
//!   hips); nq = nv = 18 with Bryant angles, or nq = 19 with a quaternion base.
//! * [`urdf`]: import of a URDF file with the floating base of the caller's
//!   choice, reproducing Pinocchio's model (joint order, merged fixed links).
//!
//! Generalized coordinates follow Pinocchio's conventions (see the firmware's
//! `model` module): joints in depth-first order, a quaternion free-flyer has
//! `q = [x, y, z, qx, qy, qz, qw, joints…]`.

pub mod biped;
mod error;
pub mod quadruped;
pub mod urdf;
mod urdf_check;

pub use error::RobotError;

use strider_firmware::model::{Data, Joint, Model};

/// Body capacity of the host's models (moving bodies; also the frame capacity).
pub const NB: usize = 24;
/// Velocity-dof capacity of the host's models.
pub const NV: usize = 32;

/// The host's robot model: `f64`, at most [`NB`] bodies and [`NV`] dofs.
pub type RobotModel = Model<f64, NB, NV>;
/// The workspace that goes with a [`RobotModel`] (large: box it if you keep many).
pub type RobotData = Data<f64, NB, NV>;

/// The joint that attaches a robot's root body to the world.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FloatingBase {
    /// No joint: the root link is the world (a fixed-base robot).
    Fixed,
    /// Free-flyer with a unit quaternion, Pinocchio's `JointModelFreeFlyer`:
    /// `q = [x, y, z, qx, qy, qz, qw]`, nq = 7, nv = 6.
    FreeFlyer,
    /// Free-flyer with Bryant (x-y-z Cardan) angles: `q = [x, y, z, φ, θ, ψ]`,
    /// nq = nv = 6 (for optimization; singular at θ = ±π/2).
    FreeFlyerBryant,
    /// Planar joint in the sagittal x-z plane: `q = [x, z, pitch]`, nq = nv = 3
    /// (not Pinocchio's `JointModelPlanar`, which moves in the x-y plane).
    Planar,
}

impl FloatingBase {
    /// The firmware joint of this base, `None` for [`FloatingBase::Fixed`].
    pub fn joint(self) -> Option<Joint<f64>> {
        match self {
            FloatingBase::Fixed => None,
            FloatingBase::FreeFlyer => Some(Joint::FreeFlyer),
            FloatingBase::FreeFlyerBryant => Some(Joint::FreeFlyerBryant),
            FloatingBase::Planar => Some(Joint::Planar),
        }
    }
}

/// The name of the root joint that a floating base gets (Pinocchio's).
pub const ROOT_JOINT: &str = "root_joint";

/// The names [`builtin`] knows.
pub const BUILTINS: [&str; 2] = ["biped", "quadruped"];

/// A built-in robot by name: `"biped"` ([`biped::biped`]) or `"quadruped"`
/// ([`quadruped::quadruped`], Bryant-angle base).
pub fn builtin(name: &str) -> Result<RobotModel, RobotError> {
    match name {
        "biped" => biped::biped(),
        "quadruped" => quadruped::quadruped(),
        _ => biped::parse_builtin(name)
            .unwrap_or_else(|| Err(RobotError::UnknownBuiltin { name: name.to_string(), known: BUILTINS.join(", ") })),
    }
}

/// Check a model's inertias: every body's spatial inertia is positive definite
/// and physically consistent (principal moments satisfy the triangle
/// inequality). Returns the name of the first offending body.
pub fn check_inertias(model: &RobotModel) -> Result<(), String> {
    for b in model.bodies.iter() {
        let i = &b.inertia;
        if !i.is_positive_definite() {
            return Err(format!("body `{}`: inertia not positive definite", b.name));
        }
        let (a, bb, c) = (i.inertia_com.m[0][0], i.inertia_com.m[1][1], i.inertia_com.m[2][2]);
        let slack = 1e-12 * (a + bb + c);
        if a + bb < c - slack || bb + c < a - slack || a + c < bb - slack {
            return Err(format!("body `{}`: principal moments violate the triangle inequality", b.name));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_names_resolve() {
        for name in BUILTINS {
            let m = builtin(name).unwrap();
            assert!(m.nbodies() > 0, "{name}");
        }
        let e = builtin("hexapod").unwrap_err().to_string();
        assert!(e.contains("hexapod") && e.contains("biped"), "{e}");
    }
}

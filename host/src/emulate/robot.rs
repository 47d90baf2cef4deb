//! Which robot the emulator runs: the built-in quadruped, or a quadruped
//! read from its URDF (Solo-12 in the tests).
//!
//! The firmware's controller is the same code for both; only its model
//! differs. The board carries the built-in quadruped as constant data
//! ([`strider_firmware::control::quadruped`]); software in the loop can also
//! give the controller a URDF robot, cast from the host's model (Bryant base,
//! `f32`, [`EMU_NB`] bodies at most). The plant is the same robot with a
//! quaternion base on the simulator, point feet at the named foot frames.
//!
//! A URDF robot has no firmware description in this build, so its link
//! identifies it by the hash of its joint names, as its gait tables do
//! (`optimize::output`).

use std::path::PathBuf;

use anyhow::Context;
use strider_firmware::control::{actuator_limits, quadruped, Controller};
use strider_firmware::link::LinkConfig;
use strider_firmware::model::Model;

use crate::robots::quadruped as builtin;
use crate::robots::{urdf, FloatingBase, RobotModel};

/// Velocity dofs of every emulated robot: a 6-dof base and 12 joints.
pub const NV: usize = quadruped::NV;

/// Body capacity of the software-in-the-loop controller's model: enough for
/// the built-in quadruped (9) and a 12-joint URDF quadruped with one body per
/// joint (13).
pub const EMU_NB: usize = 16;

/// The software-in-the-loop controller.
pub type EmuController = Controller<EMU_NB, NV>;

/// The emulated robot.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum EmuRobot {
    /// The built-in quadruped (`robots::quadruped`), which the board firmware
    /// also carries.
    #[default]
    Quadruped,
    /// A quadruped from its URDF, with 12 actuated joints and these four
    /// foot frames (point feet, in the controller's contact-bit order).
    Urdf {
        /// The URDF file.
        path: PathBuf,
        /// The foot frames.
        feet: Vec<String>,
    },
}

impl EmuRobot {
    /// The foot frames' names, in contact-bit order.
    pub fn feet(&self) -> Vec<String> {
        match self {
            EmuRobot::Quadruped => builtin::FEET.iter().map(|s| s.to_string()).collect(),
            EmuRobot::Urdf { feet, .. } => feet.clone(),
        }
    }

    fn urdf(&self, base: FloatingBase) -> anyhow::Result<Option<RobotModel>> {
        match self {
            EmuRobot::Quadruped => Ok(None),
            EmuRobot::Urdf { path, feet } => {
                let m = urdf::load_urdf(path, base).with_context(|| format!("the emulated robot {}", path.display()))?;
                anyhow::ensure!(m.nv() == NV, "{}: {} velocity dofs; the emulator runs a 6-dof base with 12 joints ({NV})", path.display(), m.nv());
                anyhow::ensure!(feet.len() == 4, "{}: {} foot frames given; the emulator runs four feet", path.display(), feet.len());
                for f in feet {
                    anyhow::ensure!(m.frame_index(f).is_some(), "{}: no frame `{f}` for a foot", path.display());
                }
                Ok(Some(m))
            }
        }
    }

    /// The plant's model: quaternion base, `armature` (kg·m²) on every
    /// actuated joint.
    pub fn plant_model(&self, armature: f64) -> anyhow::Result<RobotModel> {
        let mut model = match self.urdf(FloatingBase::FreeFlyer)? {
            Some(m) => m,
            None => builtin::quadruped_quaternion()?,
        };
        model.set_drive_armature(armature).map_err(|e| anyhow::anyhow!("armature {armature} kg·m²: {e}"))?;
        Ok(model)
    }

    /// The controller's model (Bryant base, `f32`) with `armature` (kg·m²)
    /// on every actuated joint, and its foot frames' indices.
    pub fn firmware_model(&self, armature: f32) -> anyhow::Result<(Model<f32, EMU_NB, NV>, Vec<usize>)> {
        let (mut model, frames) = match self.urdf(FloatingBase::FreeFlyerBryant)? {
            None => {
                let m = quadruped::model::<f32>().map_err(|e| anyhow::anyhow!("model: {e:?}"))?;
                (m.cast_into::<f32, EMU_NB, NV>().map_err(|e| anyhow::anyhow!("model: {e:?}"))?, quadruped::FOOT_FRAMES.to_vec())
            }
            Some(m) => {
                let frames = self.feet().iter().filter_map(|f| m.frame_index(f)).collect();
                (m.cast_into::<f32, EMU_NB, NV>().map_err(|e| anyhow::anyhow!("{}: {e:?}", m.name))?, frames)
            }
        };
        model.set_drive_armature(armature).map_err(|e| anyhow::anyhow!("armature {armature} kg·m²: {e}"))?;
        Ok((model, frames))
    }

    /// The standing configuration (quaternion base, the plant's `q`) before
    /// any table: the built-in quadruped's stand; a URDF robot's neutral
    /// joints with the lowest foot on the ground.
    pub fn standing(&self, plant: &RobotModel) -> anyhow::Result<Vec<f64>> {
        match self {
            EmuRobot::Quadruped => Ok(builtin::standing_configuration_quaternion().to_vec()),
            EmuRobot::Urdf { .. } => {
                let (q, _) = super::stance::stand_in(plant, &self.feet(), &[0.0; NV - 6])?;
                Ok(q.to_vec())
            }
        }
    }

    /// The actuated joints of the knees (index among the 12), for
    /// `EmulateOptions::knee_gains`: the built-in's, or a URDF robot's
    /// joints named `*KNEE*` or `*KFE*`.
    pub fn knees(&self, model: &Model<f32, EMU_NB, NV>) -> Vec<usize> {
        match self {
            EmuRobot::Quadruped => quadruped::KNEES.to_vec(),
            EmuRobot::Urdf { .. } => model
                .bodies
                .iter()
                .skip(1)
                .enumerate()
                .filter(|(_, b)| {
                    let n = b.name.to_ascii_uppercase();
                    n.contains("KNEE") || n.contains("KFE")
                })
                .map(|(k, _)| k)
                .collect(),
        }
    }

    /// The link's configuration: the model hash a table for this robot
    /// carries, 12 joints, the model's actuator limits.
    pub fn link_config(&self, model: &Model<f32, EMU_NB, NV>, watchdog_us: u64) -> anyhow::Result<LinkConfig> {
        match self {
            EmuRobot::Quadruped => {
                strider_firmware::control::quadruped_link_config(watchdog_us, [0, 1, 0]).map_err(|e| anyhow::anyhow!("link config: {e:?}"))
            }
            EmuRobot::Urdf { .. } => {
                let names: Vec<&str> = model.bodies.iter().skip(1).map(|b| b.name.as_str()).collect();
                Ok(LinkConfig {
                    model_hash: strider_shared::hash::joint_names_hash(names.iter().copied()),
                    joint_count: (NV - 6) as u8,
                    actuator_limits: actuator_limits(model),
                    watchdog_us,
                    firmware_version: [0, 1, 0],
                })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The built-in quadruped cast to the emulator's capacity is the
    /// firmware's model, body for body and frame for frame.
    #[test]
    fn the_builtin_quadruped_keeps_its_model_at_the_emulators_capacity() {
        let (m, frames) = EmuRobot::Quadruped.firmware_model(0.0).unwrap();
        let fw = quadruped::model::<f32>().unwrap();
        assert_eq!(m.bodies.len(), fw.bodies.len());
        assert_eq!(m.nq(), fw.nq());
        for (a, b) in m.bodies.iter().zip(fw.bodies.iter()) {
            assert_eq!(a, b);
        }
        assert_eq!(m.frames.as_slice(), fw.frames.as_slice());
        assert_eq!(frames, quadruped::FOOT_FRAMES.to_vec());
        assert_eq!(EmuRobot::Quadruped.knees(&m), quadruped::KNEES.to_vec());
    }
}

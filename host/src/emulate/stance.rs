//! The robot placed standing in a gait table's first posture.
//!
//! An optimized gait starts far from the default stand (the demo trot walks
//! on almost straight, splayed legs), and with four feet on the ground the
//! joints cannot move from one posture to the other without the feet
//! sliding: the foot positions relative to each other change. So the
//! emulator stands the robot in the table's first posture, where the table
//! has its feet on the ground (a trot's touchdown of one pair and liftoff of
//! the other), and holds it there before `Start`.
//!
//! The base pose: forward kinematics with the base at the origin gives the
//! feet in the base frame; the torso is rotated (no yaw) so that the
//! least-squares plane through the feet is horizontal, and lifted so that
//! the lowest foot is on the ground (`z = 0`). The other feet are above it by
//! their distance from that plane; [`stand_in`] reports the largest.

use anyhow::Context;
use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use strider_firmware::dynamics::{forward_kinematics, frame_placement};
use strider_firmware::model::Data;

use crate::robots::quadruped as robot;
use crate::robots::RobotModel;

/// The largest height of a foot above the lowest in a table's first
/// posture for the robot to be stood in it (m): a table that starts with a
/// foot in the air is started from the default stand instead.
pub const MAX_FOOT_SPREAD: f64 = 0.003;

/// The standing configuration of the quaternion-base quadruped with the
/// joint angles `joints` (rad, model order): `[x, y, z, qx, qy, qz, qw,
/// joints…]` (length 19), and the largest height of a foot above the
/// ground in it (m).
pub fn stand_in(model: &RobotModel, joints: &[f64]) -> anyhow::Result<([f64; 19], f64)> {
    anyhow::ensure!(joints.len() == 12, "{} joint angles for the quadruped's 12 joints", joints.len());
    anyhow::ensure!(joints.iter().all(|x| x.is_finite()), "a joint angle is not finite: {joints:?}");
    let mut q = [0.0; 19];
    q[6] = 1.0;
    q[7..].copy_from_slice(joints);
    let mut data: Box<Data<f64, { crate::robots::NB }, { crate::robots::NV }>> = Box::default();
    forward_kinematics(model, &mut data, &q, None, None).map_err(|e| anyhow::anyhow!("forward kinematics: {e:?}"))?;
    let mut feet = Vec::with_capacity(robot::FEET.len());
    for name in robot::FEET {
        let f = model.frame_index(name).with_context(|| format!("the model has no frame {name}"))?;
        let p = frame_placement(model, &data, f).map_err(|e| anyhow::anyhow!("{name}: {e:?}"))?.trans;
        feet.push(Vector3::new(p.x, p.y, p.z));
    }
    let centroid = feet.iter().sum::<Vector3<f64>>() / feet.len() as f64;
    let cov = feet.iter().map(|p| (p - centroid) * (p - centroid).transpose()).sum::<Matrix3<f64>>();
    let eig = cov.symmetric_eigen();
    let k = eig.eigenvalues.imin();
    let mut normal: Vector3<f64> = eig.eigenvectors.column(k).into_owned();
    // the feet are below the torso: the plane's normal towards it is up
    if normal.dot(&(-centroid)) < 0.0 {
        normal = -normal;
    }
    let rot = UnitQuaternion::rotation_between(&normal, &Vector3::z()).unwrap_or_else(UnitQuaternion::identity);
    let heights: Vec<f64> = feet.iter().map(|p| (rot * p).z).collect();
    let lowest = heights.iter().copied().fold(f64::INFINITY, f64::min);
    let highest = heights.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    q[2] = -lowest;
    let c = rot.coords; // [qx, qy, qz, qw]
    q[3..7].copy_from_slice(&[c[0], c[1], c[2], c[3]]);
    Ok((q, highest - lowest))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_stand_is_found_again() {
        let m = robot::quadruped_quaternion().unwrap();
        let (q, spread) = stand_in(&m, &robot::standing_joint_angles()).unwrap();
        let want = robot::standing_configuration_quaternion();
        for (a, b) in q.iter().zip(want.iter()) {
            assert!((a - b).abs() < 1e-9, "{q:?} vs {want:?}");
        }
        assert!(spread < 1e-9);
    }

    #[test]
    fn splayed_legs_stand_level_on_the_lowest_foot() {
        let m = robot::quadruped_quaternion().unwrap();
        let mut j = robot::standing_joint_angles();
        j[0] = 0.2; // front-left abduction: that foot moves out and up
        j[4] -= 0.1;
        let (q, spread) = stand_in(&m, &j).unwrap();
        let mut data: Box<Data<f64, { crate::robots::NB }, { crate::robots::NV }>> = Box::default();
        forward_kinematics(&m, &mut data, &q, None, None).unwrap();
        let z: Vec<f64> = robot::FEET.iter().map(|n| frame_placement(&m, &data, m.frame_index(n).unwrap()).unwrap().trans.z).collect();
        let min = z.iter().copied().fold(f64::INFINITY, f64::min);
        assert!(min.abs() < 1e-12, "{z:?}");
        assert!(z.iter().all(|h| *h >= -1e-12 && *h <= spread + 1e-12), "{z:?} {spread}");
        assert!(stand_in(&m, &j[..11]).is_err());
        j[3] = f64::NAN;
        assert!(stand_in(&m, &j).is_err());
    }
}

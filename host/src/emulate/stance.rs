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
use strider_firmware::dynamics::{center_of_mass, forward_kinematics, frame_placement};
use strider_firmware::model::Data;

use crate::robots::RobotModel;

/// The largest height of a foot above the lowest in a table's first
/// posture for the robot to be stood in it (m): a table that starts with a
/// foot in the air is started from the default stand instead.
pub const MAX_FOOT_SPREAD: f64 = 0.003;

/// The least static stability margin (m) of a three-foot stand the
/// emulator puts the robot in ([`stand_on_three`]).
pub const MIN_STATIC_MARGIN: f64 = 0.005;

/// The standing configuration of the quaternion-base quadruped with the
/// joint angles `joints` (rad, model order): `[x, y, z, qx, qy, qz, qw,
/// joints…]` (length 19), and the largest height of a foot above the
/// ground in it (m).
pub fn stand_in(model: &RobotModel, feet: &[String], joints: &[f64]) -> anyhow::Result<([f64; 19], f64)> {
    let (q, _, feet) = posture(model, feet, joints)?;
    let centroid = feet.iter().sum::<Vector3<f64>>() / feet.len() as f64;
    let cov = feet.iter().map(|p| (p - centroid) * (p - centroid).transpose()).sum::<Matrix3<f64>>();
    let eig = cov.symmetric_eigen();
    let k = eig.eigenvalues.imin();
    let normal: Vector3<f64> = eig.eigenvectors.column(k).into_owned();
    let (q, heights) = level(q, &feet, normal);
    let highest = heights.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    Ok((q, highest))
}

/// The feet `names` (base frame, m) of the quaternion-base model `model`
/// with the joint angles `joints` and the base at the origin.
pub fn feet_in_base(model: &RobotModel, names: &[String], joints: &[f64]) -> anyhow::Result<Vec<Vector3<f64>>> {
    Ok(posture(model, names, joints)?.2)
}

/// A configuration with its centre of mass and its feet (base frame, m).
type Posture = ([f64; 19], Vector3<f64>, Vec<Vector3<f64>>);

/// The quaternion-base configuration with the joint angles `joints` and the
/// base at the origin; its centre of mass and its feet `names` (base frame, m).
fn posture(model: &RobotModel, names: &[String], joints: &[f64]) -> anyhow::Result<Posture> {
    anyhow::ensure!(joints.len() == 12, "{} joint angles for the quadruped's 12 joints", joints.len());
    anyhow::ensure!(model.nq() == 19, "a quaternion-base quadruped (nq 19), not nq {}", model.nq());
    anyhow::ensure!(joints.iter().all(|x| x.is_finite()), "a joint angle is not finite: {joints:?}");
    let mut q = [0.0; 19];
    q[6] = 1.0;
    q[7..].copy_from_slice(joints);
    let mut data: Box<Data<f64, { crate::robots::NB }, { crate::robots::NV }>> = Box::default();
    forward_kinematics(model, &mut data, &q, None, None).map_err(|e| anyhow::anyhow!("forward kinematics: {e:?}"))?;
    center_of_mass(model, &mut data).map_err(|e| anyhow::anyhow!("centre of mass: {e:?}"))?;
    let com = Vector3::new(data.com.x, data.com.y, data.com.z);
    let mut feet = Vec::with_capacity(names.len());
    for name in names {
        let f = model.frame_index(name).with_context(|| format!("the model has no frame {name}"))?;
        let p = frame_placement(model, &data, f).map_err(|e| anyhow::anyhow!("{name}: {e:?}"))?.trans;
        feet.push(Vector3::new(p.x, p.y, p.z));
    }
    Ok((q, com, feet))
}

/// The joint configuration `q` (base at the origin, feet at `feet` in the
/// base frame) with the torso turned so that `normal` (flipped towards the
/// torso if need be) points up and lifted so that the lowest foot is on the
/// ground; and each foot's height above the ground (m).
fn level(mut q: [f64; 19], feet: &[Vector3<f64>], normal: Vector3<f64>) -> ([f64; 19], Vec<f64>) {
    let centroid = feet.iter().sum::<Vector3<f64>>() / feet.len().max(1) as f64;
    // the feet are below the torso: the plane's normal towards it is up
    let normal = if normal.dot(&(-centroid)) < 0.0 { -normal } else { normal };
    let rot = UnitQuaternion::rotation_between(&normal, &Vector3::z()).unwrap_or_else(UnitQuaternion::identity);
    let heights: Vec<f64> = feet.iter().map(|p| (rot * p).z).collect();
    let lowest = heights.iter().copied().fold(f64::INFINITY, f64::min);
    q[2] = -lowest;
    let c = rot.coords; // [qx, qy, qz, qw]
    q[3..7].copy_from_slice(&[c[0], c[1], c[2], c[3]]);
    (q, heights.iter().map(|h| h - lowest).collect())
}

/// A three-foot stand in the posture `joints`, for a table whose first
/// posture has a foot in the air (an amble never has four feet down).
#[derive(Clone, Debug, PartialEq)]
pub struct ThreeFootStand {
    /// The configuration (quaternion base, length 19).
    pub q: [f64; 19],
    /// The foot in the air (index into the feet).
    pub lifted: usize,
    /// Its height above the ground (m).
    pub lift: f64,
    /// Distance of the centre of mass's ground projection inside the support
    /// triangle of the other three (m, the static stability margin).
    pub margin: f64,
}

/// The robot in the posture `joints` on three feet: for each choice of the
/// foot in the air that is not in `planned` (bit `i`: foot `i` of `feet`
/// is on the ground in the table), the torso turned so that
/// the other three are on the ground; the one with the largest static
/// stability margin, if a choice keeps the lifted foot above the ground and
/// the centre of mass over the triangle.
pub fn stand_on_three(model: &RobotModel, feet: &[String], joints: &[f64], planned: u8) -> anyhow::Result<Option<ThreeFootStand>> {
    let (q, com, feet) = posture(model, feet, joints)?;
    let mut best: Option<ThreeFootStand> = None;
    for lifted in (0..feet.len()).filter(|i| planned & (1 << i) == 0) {
        let tri: Vec<Vector3<f64>> = feet.iter().enumerate().filter(|(i, _)| *i != lifted).map(|(_, p)| *p).collect();
        let normal = (tri[1] - tri[0]).cross(&(tri[2] - tri[0]));
        if normal.norm() < 1e-9 {
            continue;
        }
        let (qs, heights) = level(q, &feet, normal.normalize());
        let lift = heights[lifted];
        // the three are on the plane; the fourth must be above it
        if lift <= MAX_FOOT_SPREAD {
            continue;
        }
        let rot = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(qs[6], qs[3], qs[4], qs[5]));
        let flat = |p: &Vector3<f64>| {
            let w = rot * p;
            nalgebra::Vector2::new(w.x, w.y)
        };
        let (c, t) = (flat(&com), [flat(&tri[0]), flat(&tri[1]), flat(&tri[2])]);
        let margin = (0..3)
            .map(|e| {
                let (a, b, o) = (t[e], t[(e + 1) % 3], t[(e + 2) % 3]);
                let d = b - a;
                let n = nalgebra::Vector2::new(-d.y, d.x) / d.norm();
                // signed distance, positive on the side of the opposite corner
                let side = if n.dot(&(o - a)) >= 0.0 { 1.0 } else { -1.0 };
                side * n.dot(&(c - a))
            })
            .fold(f64::INFINITY, f64::min);
        if margin > 0.0 && best.as_ref().is_none_or(|b| margin > b.margin) {
            best = Some(ThreeFootStand { q: qs, lifted, lift, margin });
        }
    }
    Ok(best)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robots::quadruped as robot;

    fn feet() -> Vec<String> {
        robot::FEET.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn the_default_stand_is_found_again() {
        let m = robot::quadruped_quaternion().unwrap();
        let (q, spread) = stand_in(&m, &feet(), &robot::standing_joint_angles()).unwrap();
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
        let (q, spread) = stand_in(&m, &feet(), &j).unwrap();
        let mut data: Box<Data<f64, { crate::robots::NB }, { crate::robots::NV }>> = Box::default();
        forward_kinematics(&m, &mut data, &q, None, None).unwrap();
        let z: Vec<f64> = robot::FEET.iter().map(|n| frame_placement(&m, &data, m.frame_index(n).unwrap()).unwrap().trans.z).collect();
        let min = z.iter().copied().fold(f64::INFINITY, f64::min);
        assert!(min.abs() < 1e-12, "{z:?}");
        assert!(z.iter().all(|h| *h >= -1e-12 && *h <= spread + 1e-12), "{z:?} {spread}");
        assert!(stand_in(&m, &feet(), &j[..11]).is_err());
        j[3] = f64::NAN;
        assert!(stand_in(&m, &feet(), &j).is_err());
    }

    /// A leg folded up: the robot stands on three feet, which are on the
    /// ground, the fourth above them, the centre of mass over their
    /// triangle. (With the centre of mass on the diagonal, lifting the short
    /// leg itself is marginal: the stand found tilts onto the short leg and
    /// lifts the diagonally opposite foot.)
    #[test]
    fn a_short_leg_stands_on_three_feet() {
        let m = robot::quadruped_quaternion().unwrap();
        let mut j = robot::standing_joint_angles();
        // front-left: the knee bent further, the foot pulled up
        j[2] += if robot::standing_joint_angles()[2] < 0.0 { -0.6 } else { 0.6 };
        let (_, spread) = stand_in(&m, &feet(), &j).unwrap();
        assert!(spread > MAX_FOOT_SPREAD, "the feet must not all touch for this test: {spread}");
        let t = stand_on_three(&m, &feet(), &j, 0).unwrap().expect("stands on three");
        assert!(t.margin > 0.0 && t.lift > MAX_FOOT_SPREAD, "{t:?}");
        let mut data: Box<Data<f64, { crate::robots::NB }, { crate::robots::NV }>> = Box::default();
        forward_kinematics(&m, &mut data, &t.q, None, None).unwrap();
        let z: Vec<f64> = robot::FEET.iter().map(|n| frame_placement(&m, &data, m.frame_index(n).unwrap()).unwrap().trans.z).collect();
        for (i, h) in z.iter().enumerate() {
            if i == t.lifted {
                assert!((h - t.lift).abs() < 1e-12, "{z:?} {t:?}");
            } else {
                assert!(h.abs() < 1e-12, "foot {i} at {h}: {z:?}");
            }
        }
        // a foot the table has on the ground is never the lifted one
        let keep = 1u8 << t.lifted;
        if let Some(o) = stand_on_three(&m, &feet(), &j, keep).unwrap() {
            assert_ne!(o.lifted, t.lifted);
            assert!(o.margin <= t.margin);
        }
        assert_eq!(stand_on_three(&m, &feet(), &j, 0b1111).unwrap(), None);
        assert!(stand_on_three(&m, &feet(), &j[..11], 0).is_err());
    }
}

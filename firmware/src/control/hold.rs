//! Holding a posture: which feet carry the robot, and the static torques
//! that carry it on them.
//!
//! Hold's joint PD (`K_p (q_h − q) − K_d q̇`) makes a torque only out of an
//! error, so under gravity a PD-held robot sags until the errors carry its
//! weight. On four feet the sag is shared and small. On three feet — a gait
//! that never has four feet down, the amble, is stood on three — the sag
//! tilts the torso towards the free corner, and in the emulator the third
//! foot's normal force fell from 2.5 N to 0 within 35 ms: the robot was on
//! two feet and rolled over before `Start` (eleventh session).
//!
//! So on entering Hold the controller finds the feet that are down
//! ([`feet_down`]) and the joint torques that hold the measured posture at
//! rest on them ([`static_torques`]): the inverse dynamics at zero velocity
//! and acceleration, `g(q)`, with the base rows carried by contact forces
//! (the same least-squares solve as computed torque,
//! [`super::contact_forces`]). PD adds them as its feed-forward, so it only
//! corrects.

use super::computed_torque::{contact_points, placements_from_rnea};
use super::contact_forces::{solve_and_apply, ContactForces, FootPoint};
use crate::dynamics::{compute_joint_jacobians, forward_kinematics, frame_placement, rnea};
use crate::model::{Data, Model, ModelError};
use strider_shared::{MAX_FEET, MAX_JOINTS};

/// The regularization of the static contact-force solve (relative to the
/// largest diagonal of `J_base J_baseᵀ`): the controller's 1e-4
/// ([`super::ControlConfig::force_regularization`], made for a moving robot)
/// leaves about 0.014 N·m of the weight's moment unbalanced on three feet of
/// the quadruped, which the PD would take up as sag; this leaves under
/// 5e-3 N·m (the test below).
pub const STATIC_REGULARIZATION: f32 = 1e-6;

/// The feet (bit `i`: `foot_frames[i]`) whose world height in the
/// configuration `q` (Bryant base, length `nv`) is within `tolerance` (m)
/// of the lowest foot's: the feet the robot stands on, from its posture and
/// the base's attitude, without a contact sensor or the base's height.
pub fn feet_down<const NB: usize, const NV: usize>(
    model: &Model<f32, NB, NV>,
    data: &mut Data<f32, NB, NV>,
    q: &[f32],
    foot_frames: &[usize],
    tolerance: f32,
) -> Result<u8, ModelError> {
    forward_kinematics(model, data, q, None, None)?;
    let mut z = [f32::INFINITY; MAX_FEET];
    for (o, &f) in z.iter_mut().zip(foot_frames) {
        *o = frame_placement(model, data, f)?.trans.z;
    }
    let n = foot_frames.len().min(MAX_FEET);
    let lowest = z.iter().take(n).copied().fold(f32::INFINITY, f32::min);
    if !lowest.is_finite() {
        return Err(ModelError::NotFinite);
    }
    let tol = if tolerance.is_finite() { tolerance.max(0.0) } else { 0.0 };
    Ok(z.iter().take(n).enumerate().fold(0u8, |bits, (i, h)| if h - lowest <= tol { bits | (1 << i) } else { bits }))
}

/// The joint torques (N·m, first `nv − 6` into `tau`) that hold the
/// configuration `q` at rest with the feet `contacts` down (bits over
/// `foot_frames`), and the contact forces that carry the base: RNEA at
/// zero velocity and acceleration, then `J_baseᵀ λ = g_base` and
/// `τ = g_joints − J_jointsᵀ λ`. The solve's regularization is
/// [`STATIC_REGULARIZATION`], or `fallback` (as in [`solve_and_apply`]) if
/// that is singular (two feet, whose forces make no moment about the line
/// through them). With no foot down the base rows cannot be carried
/// and the torques are the joint rows of `g(q)` alone (what holds each
/// joint against its own subtree's weight).
pub fn static_torques<const NB: usize, const NV: usize>(
    model: &Model<f32, NB, NV>,
    data: &mut Data<f32, NB, NV>,
    q: &[f32],
    foot_frames: &[usize],
    contacts: u8,
    fallback: f32,
    tau: &mut [f32; MAX_JOINTS],
) -> Result<ContactForces, ModelError> {
    rnea(model, data, q, None, None)?;
    placements_from_rnea(model, data);
    compute_joint_jacobians(model, data);
    let mut feet = [FootPoint { foot: 0, body: 0, point: crate::spatial::Vec3::zeros() }; MAX_FEET];
    let k = contact_points(model, data, foot_frames, contacts, &mut feet)?;
    let mut full = data.tau;
    let mut b = [0.0f32; 6];
    for (o, t) in b.iter_mut().zip(full.iter()) {
        *o = *t;
    }
    let feet = feet.get(..k).unwrap_or(&[]);
    // (`solve_and_apply` changes `full` only when it succeeds)
    let forces = solve_and_apply(model, data, feet, &b, STATIC_REGULARIZATION, &mut full).or_else(|_| solve_and_apply(model, data, feet, &b, fallback, &mut full))?;
    for (o, t) in tau.iter_mut().zip(full.iter().skip(6)) {
        *o = *t;
    }
    if !tau.iter().all(|t| t.is_finite()) {
        return Err(ModelError::NotFinite);
    }
    Ok(forces)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::quadruped::{self, FOOT_FRAMES};
    use crate::dynamics::rnea;

    fn stand() -> [f32; quadruped::NV] {
        let mut q = [0.0f32; quadruped::NV];
        q[6..].copy_from_slice(&quadruped::standing_joint_angles());
        q
    }

    #[test]
    fn the_default_stand_has_four_feet_down_and_a_lifted_foot_is_not() {
        let model = quadruped::model::<f32>().unwrap();
        let mut data = Data::new();
        let q = stand();
        assert_eq!(feet_down(&model, &mut data, &q, &FOOT_FRAMES, 0.005).unwrap(), 0b1111);
        // bend a hind knee further (hind knees bend positive): its foot
        // (HL, bit 2) comes up
        let mut bent = q;
        bent[6 + quadruped::KNEES[2]] += 0.4;
        let down = feet_down(&model, &mut data, &bent, &FOOT_FRAMES, 0.005).unwrap();
        assert_eq!(down, 0b1011, "{down:04b}");
        // the base's height does not matter, its attitude does
        let mut high = q;
        high[2] += 0.3;
        assert_eq!(feet_down(&model, &mut data, &high, &FOOT_FRAMES, 0.005).unwrap(), 0b1111);
        let mut rolled = q;
        rolled[3] = 0.2;
        let down = feet_down(&model, &mut data, &rolled, &FOOT_FRAMES, 0.005).unwrap();
        assert_eq!(down.count_ones(), 2, "rolled, the feet of one side are down: {down:04b}");
    }

    #[test]
    fn static_torques_balance_gravity_through_the_feet() {
        let model = quadruped::model::<f32>().unwrap();
        let mut data = Data::new();
        let q = stand();
        // the centre of mass is ahead of the centre of the feet (the head):
        // inside the triangles without a hind foot, outside FR–HL–HR
        for contacts in [0b1111u8, 0b0111, 0b1011] {
            let mut tau = [0.0f32; MAX_JOINTS];
            let f = static_torques(&model, &mut data, &q, &FOOT_FRAMES, contacts, 1e-4, &mut tau).unwrap_or_else(|e| panic!("{contacts:04b}: {e:?}"));
            assert_eq!(f.count, contacts.count_ones() as usize);
            // the feet carry the weight
            let weight: f32 = model.bodies.iter().map(|b| b.inertia.mass).sum::<f32>() * 9.81;
            let fz: f32 = f.iter().map(|(_, l)| l.z).sum();
            assert!((fz - weight).abs() < 1e-3 * weight, "{fz} against {weight}");
            // and g(q) = S τ + Σ J_kᵀ λ_k on every row: the robot is at rest
            rnea(&model, &mut data, &q, None, None).unwrap();
            let g = data.tau;
            placements_from_rnea(&model, &mut data);
            compute_joint_jacobians(&model, &mut data);
            let mut residual = [0.0f32; quadruped::NV];
            for (r, (gi, t)) in residual.iter_mut().zip(g.iter().zip([0.0f32; 6].iter().chain(tau.iter()))) {
                *r = gi - t;
            }
            for (foot, l) in f.iter() {
                crate::dynamics::jacobian::point_columns(&model, &data, foot.body, foot.point, |c, lin, _| {
                    if let Some(r) = residual.get_mut(c) {
                        *r -= lin.dot(*l);
                    }
                });
            }
            let worst = residual.iter().fold(0.0f32, |m, r| m.max(r.abs()));
            // the joint rows hold exactly; the base's moment rows to the
            // regularization's error (0.014 N·m on three feet at the
            // controller's 1e-4, against a weight moment of about 1.5 N·m)
            assert!(worst < 5e-3, "{contacts:04b}: residual {worst} N·m in {residual:?}");
            assert!(residual.iter().skip(6).all(|r| r.abs() < 1e-5), "{contacts:04b}: joint rows {residual:?}");
        }
        // without FL the weight is outside the support: a foot would have to
        // pull, and the solve drops it (the stand cannot hold)
        let mut tau = [0.0f32; MAX_JOINTS];
        let f = static_torques(&model, &mut data, &q, &FOOT_FRAMES, 0b1110, 1e-4, &mut tau).unwrap();
        assert!(f.iter().any(|(_, l)| l.z == 0.0), "{:?}", f.lambda);
    }
}

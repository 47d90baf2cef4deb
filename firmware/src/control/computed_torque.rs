//! Centralized computed torque with the model (paper Fig. 6).
//!
//! 1. The desired acceleration: joints `q̈_ref + K_p' (q_ref − q) + K_d' (q̇_ref
//!    − q̇)`; the base `−k_p (φ, θ, 0) − k_d (φ̇, θ̇, ψ̇)` on its angles (keep
//!    the torso level) and zero on its position.
//! 2. Inverse dynamics `τ = M a_des + nle` by RNEA (all `nv` rows).
//! 3. The feet in contact carry the base rows: [`super::contact_forces`]
//!    solves `J_baseᵀ λ = τ_base` and the joints get `τ_j − J_jᵀ λ`.
//! 4. The decentralized PD of the reference (`K_p e + K_d ė`, the table's or
//!    the controller's joint gains, times [`ControlConfig::ct_joint_pd`]) is
//!    added in parallel.
//!
//! Why step 4: the acceleration feedback of step 1 becomes a torque through
//! the model's inertia, and a swing shank of the quadruped has
//! `I ≈ 3.2·10⁻⁵ kg·m²` about its knee, so `ct_kp = 900 /s²` is a stiffness of
//! only 0.03 N·m/rad (the PD's is 6). Any load the model does not predict —
//! a foot planned in swing that is still on the ground, a stance foot that
//! has lifted, a contact-force split the ground does not take — then moves
//! the light legs freely: measured in the emulator, the law without step 4
//! left the trot after 74 ms with an abduction joint beyond 4× its speed
//! limit. With step 4 the model supplies the torque the motion needs
//! (gravity, inertia, the contact forces' share) and the joint PD only the
//! correction, so it tracks better than PD alone on the same gains
//! (`tests/tests/emulate_sil.rs`).
//!
//! The RNEA forward pass already has every joint transform; the world
//! placements for the jacobians, the centre of mass and the momentum are
//! chained from it ([`placements_from_rnea`]) instead of running forward
//! kinematics a second time.

use super::config::ControlConfig;
use super::contact_forces::{solve_and_apply, ContactForces, FootPoint};
use super::reference::Reference;
use crate::dynamics::{compute_joint_jacobians, frame_placement, rnea};
use crate::model::{Data, Model, ModelError, NO_PARENT};
use crate::spatial::Se3;
use strider_shared::{MAX_FEET, MAX_JOINTS};

/// The desired acceleration `a_des` (length `nv`) for the measured `q`, `v`.
pub fn desired_acceleration<const NV: usize>(config: &ControlConfig, r: &Reference, q: &[f32; NV], v: &[f32; NV], a: &mut [f32; NV]) {
    let g = |x: &[f32; NV], k: usize| x.get(k).copied().unwrap_or(0.0);
    let base = [
        0.0,
        0.0,
        0.0,
        -config.base_kp * g(q, 3) - config.base_kd * g(v, 3),
        -config.base_kp * g(q, 4) - config.base_kd * g(v, 4),
        -config.base_kd * g(v, 5),
    ];
    for (o, b) in a.iter_mut().zip(base) {
        *o = b;
    }
    let refs = r.q.iter().zip(r.qd.iter().zip(r.qdd.iter()));
    let meas = q.iter().skip(6).zip(v.iter().skip(6));
    for (o, ((qm, vm), (qr, (qdr, qddr)))) in a.iter_mut().skip(6).zip(meas.zip(refs)).take(r.n) {
        *o = qddr + config.ct_kp * (qr - qm) + config.ct_kd * (qdr - vm);
    }
}

/// World placements `data.o_m_i` from the joint placements `data.li_m_i`
/// that [`rnea`] leaves (parents come before children).
pub fn placements_from_rnea<const NB: usize, const NV: usize>(model: &Model<f32, NB, NV>, data: &mut Data<f32, NB, NV>) {
    for (i, b) in model.bodies.iter().enumerate() {
        let parent = if b.parent == NO_PARENT { Some(Se3::identity()) } else { data.o_m_i.get(b.parent).copied() };
        if let (Some(p), Some(li), Some(o)) = (parent, data.li_m_i.get(i).copied(), data.o_m_i.get_mut(i)) {
            *o = p.compose(&li);
        }
    }
}

/// Feet in contact (bit `i` of `contacts` for foot frame `foot_frames[i]`)
/// and their world points, after the placements are known.
pub fn contact_points<const NB: usize, const NV: usize>(
    model: &Model<f32, NB, NV>,
    data: &Data<f32, NB, NV>,
    foot_frames: &[usize],
    contacts: u8,
    out: &mut [FootPoint; MAX_FEET],
) -> Result<usize, ModelError> {
    let mut n = 0;
    for (i, &frame) in foot_frames.iter().enumerate().take(MAX_FEET) {
        if contacts & (1 << i) == 0 {
            continue;
        }
        let body = model.frames.get(frame).ok_or(ModelError::NoSuchFrame)?.body;
        let point = frame_placement(model, data, frame)?.trans;
        if let Some(o) = out.get_mut(n) {
            *o = FootPoint { foot: i, body, point };
            n += 1;
        }
    }
    Ok(n)
}

/// The computed-torque joint torques (N·m, first `r.n`) into `tau`, and the
/// contact forces. Leaves in `data`: RNEA's results, `o_m_i`, `o_s`.
#[allow(clippy::too_many_arguments)]
pub fn computed_torque<const NB: usize, const NV: usize>(
    model: &Model<f32, NB, NV>,
    data: &mut Data<f32, NB, NV>,
    config: &ControlConfig,
    r: &Reference,
    q: &[f32; NV],
    v: &[f32; NV],
    foot_frames: &[usize],
    tau: &mut [f32; MAX_JOINTS],
) -> Result<ContactForces, ModelError> {
    let mut a = [0.0f32; NV];
    desired_acceleration(config, r, q, v, &mut a);
    let nv = model.nv();
    let (qs, vs, as_) = (q.get(..nv).unwrap_or(&[]), v.get(..nv).unwrap_or(&[]), a.get(..nv).unwrap_or(&[]));
    rnea(model, data, qs, Some(vs), Some(as_))?;
    placements_from_rnea(model, data);
    compute_joint_jacobians(model, data);
    let mut feet = [FootPoint { foot: 0, body: 0, point: crate::spatial::Vec3::zeros() }; MAX_FEET];
    let k = contact_points(model, data, foot_frames, r.contacts, &mut feet)?;
    let mut full = data.tau;
    let mut b = [0.0f32; 6];
    for (o, t) in b.iter_mut().zip(full.iter()) {
        *o = *t;
    }
    let forces = solve_and_apply(model, data, feet.get(..k).unwrap_or(&[]), &b, config.force_regularization, &mut full)?;
    let pd = config.ct_joint_pd;
    let refs = r.q.iter().zip(r.qd.iter()).zip(r.kp.iter().zip(r.kd.iter()));
    let meas = q.iter().skip(6).zip(v.iter().skip(6));
    for ((o, t), ((qm, vm), ((qr, qdr), (kp, kd)))) in tau.iter_mut().zip(full.iter().skip(6)).zip(meas.zip(refs)).take(r.n) {
        *o = *t + pd * (kp * (qr - qm) + kd * (qdr - vm));
    }
    Ok(forces)
}

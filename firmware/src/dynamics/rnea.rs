//! The recursive Newton-Euler algorithm: inverse dynamics, nonlinear effects,
//! generalized gravity.
#![allow(clippy::indexing_slicing)] // see the module doc of `dynamics`

use super::joint_ops::{s_mul, s_tr};
use super::kinematics::gravity_motion;
use crate::model::{Data, Model, ModelError, NO_PARENT};
use crate::scalar::Real;

/// Inverse dynamics: `τ = M(q) a + C(q, v) v + g(q)` (the joints' armature
/// in `M`).
///
/// `q`: configuration (length `nq`); `v`, `a`: velocity and acceleration
/// (length `nv`, `None` for zero). Result in `data.tau[..nv]` (N·m / N);
/// also fills `data.v`, `data.a_gf` (accelerations with gravity) and `data.f`
/// (joint wrenches, body frame).
pub fn rnea<T: Real, const NB: usize, const NV: usize>(
    model: &Model<T, NB, NV>,
    data: &mut Data<T, NB, NV>,
    q: &[T],
    v: Option<&[T]>,
    a: Option<&[T]>,
) -> Result<(), ModelError> {
    let zeros = [T::zero(); NV];
    // the armature's `armature · q̈` only where there is a q̈ (not for the
    // nonlinear effects or gravity)
    let accelerating = a.is_some();
    let (v, a) = model.check_qva(q, v, a, &zeros)?;
    let a0 = gravity_motion(model);
    for (i, b) in model.bodies.iter().enumerate() {
        let (iq, iv, nv) = (b.idx_q, b.idx_v, b.nv());
        let js = &mut data.joint[i];
        b.joint.calc(&q[iq..iq + b.nq()], &v[iv..iv + nv], js);
        let li = b.placement.compose(&js.m);
        data.li_m_i[i] = li;
        let sa = s_mul(&b.joint, js, &a[iv..iv + nv]) + js.c;
        let (vi, ai) = if b.parent == NO_PARENT {
            (js.vj, li.act_inv_motion(&a0) + sa)
        } else {
            let p = b.parent;
            let vi = li.act_inv_motion(&data.v[p]) + js.vj;
            (vi, li.act_inv_motion(&data.a_gf[p]) + sa + vi.cross(&js.vj))
        };
        data.v[i] = vi;
        data.a_gf[i] = ai;
        let iner = &b.inertia;
        data.f[i] = iner.mul_motion(&ai) + vi.cross_force(&iner.mul_motion(&vi));
    }
    for (i, b) in model.bodies.iter().enumerate().rev() {
        let iv = b.idx_v;
        s_tr(&b.joint, &data.joint[i], &data.f[i], &mut data.tau[iv..iv + b.nv()]);
        if b.parent != NO_PARENT {
            let fp = data.li_m_i[i].act_force(&data.f[i]);
            data.f[b.parent] += fp;
        }
    }
    // the drives' armature: `τ += armature · q̈`
    if accelerating {
        for ((t, arm), acc) in data.tau.iter_mut().zip(model.armature()).zip(a) {
            *t += *arm * *acc;
        }
    }
    Ok(())
}

/// Nonlinear effects `C(q, v) v + g(q)` (RNEA with `a = 0`), into `data.nle`.
pub fn nonlinear_effects<T: Real, const NB: usize, const NV: usize>(
    model: &Model<T, NB, NV>,
    data: &mut Data<T, NB, NV>,
    q: &[T],
    v: &[T],
) -> Result<(), ModelError> {
    rnea(model, data, q, Some(v), None)?;
    data.nle = data.tau;
    Ok(())
}

/// Generalized gravity `g(q)` (RNEA with `v = a = 0`), into `data.g`.
pub fn generalized_gravity<T: Real, const NB: usize, const NV: usize>(
    model: &Model<T, NB, NV>,
    data: &mut Data<T, NB, NV>,
    q: &[T],
) -> Result<(), ModelError> {
    rnea(model, data, q, None, None)?;
    data.g = data.tau;
    Ok(())
}

//! The articulated-body algorithm: forward dynamics in O(N).
#![allow(clippy::indexing_slicing)] // see the module doc of `dynamics`

use super::joint_ops::s_mul;
use super::kinematics::gravity_motion;
use super::linalg::spd_inverse;
use crate::model::{Data, Model, ModelError, NO_PARENT};
use crate::scalar::Real;
use crate::spatial::Force;

/// Forward dynamics: the `ddq` that solves `M(q) ddq + C(q, v) v + g(q) = τ`
/// (the joints' armature in `M`: `D = Sᵀ Iᴬ S + armature`).
///
/// `q`: configuration (length `nq`); `v`, `tau`: velocity and joint forces
/// (length `nv`). Result in `data.ddq[..nv]` (the time derivative of `v`);
/// also fills `data.v`, `data.a_gf` (body accelerations with gravity),
/// `data.c` (bias accelerations), `data.y` (articulated inertias),
/// `data.u_cols`, `data.dinv`.
pub fn aba<T: Real, const NB: usize, const NV: usize>(
    model: &Model<T, NB, NV>,
    data: &mut Data<T, NB, NV>,
    q: &[T],
    v: &[T],
    tau: &[T],
) -> Result<(), ModelError> {
    aba_with_external_forces(model, data, q, v, tau, None)
}

/// [`aba`] with external wrenches `fext[i]` acting on each body `i`,
/// expressed in that body's frame at its origin.
pub fn aba_with_external_forces<T: Real, const NB: usize, const NV: usize>(
    model: &Model<T, NB, NV>,
    data: &mut Data<T, NB, NV>,
    q: &[T],
    v: &[T],
    tau: &[T],
    fext: Option<&[Force<T>; NB]>,
) -> Result<(), ModelError> {
    model.check_qv(q, v)?;
    if tau.len() != model.nv() {
        return Err(ModelError::WrongVelocitySize);
    }
    // pass 1: kinematics, bias accelerations, rigid inertias and bias forces
    for (i, b) in model.bodies.iter().enumerate() {
        let (iq, iv) = (b.idx_q, b.idx_v);
        let js = &mut data.joint[i];
        b.joint.calc(&q[iq..iq + b.nq()], &v[iv..iv + b.nv()], js);
        let li = b.placement.compose(&js.m);
        data.li_m_i[i] = li;
        let vi = if b.parent == NO_PARENT {
            data.c[i] = js.c;
            js.vj
        } else {
            let vi = li.act_inv_motion(&data.v[b.parent]) + js.vj;
            data.c[i] = js.c + vi.cross(&js.vj);
            vi
        };
        data.v[i] = vi;
        data.y[i] = b.inertia.to_inertia6();
        let mut pa = vi.cross_force(&b.inertia.mul_motion(&vi));
        if let Some(fe) = fext {
            pa -= fe[i];
        }
        data.pa[i] = pa;
    }
    // pass 2: articulated inertias, leaves to root
    let armature = model.armature();
    for (i, b) in model.bodies.iter().enumerate().rev() {
        let (iv, nv) = (b.idx_v, b.nv());
        let ia = data.y[i];
        let js = &data.joint[i];
        let mut pa = data.pa[i];
        let mut ia_art = ia;
        match b.joint.axis_index() {
            Some(ax) => {
                let u = ia.col(ax);
                let d = u.get(ax) + armature[iv];
                if !(d > T::zero()) {
                    return Err(ModelError::Singular);
                }
                let dinv = T::one() / d;
                let ut = tau[iv] - pa.get(ax);
                data.u_cols[i][0] = u;
                data.dinv[i][0][0] = dinv;
                data.u_tau[i][0] = ut;
                if b.parent != NO_PARENT {
                    ia_art.sub_rank1(&u, dinv);
                    pa += ia_art.mul_motion(&data.c[i]) + u.scale(dinv * ut);
                }
            }
            None => {
                let mut d = [[T::zero(); 6]; 6];
                for k in 0..nv {
                    data.u_cols[i][k] = ia.mul_motion(&js.s[k]);
                }
                for r in 0..nv {
                    for k in 0..nv {
                        d[r][k] = js.s[r].dot(&data.u_cols[i][k]);
                    }
                    d[r][r] += armature[iv + r];
                    data.u_tau[i][r] = tau[iv + r] - js.s[r].dot(&pa);
                }
                let mut dinv = [[T::zero(); 6]; 6];
                spd_inverse(&d, nv, &mut dinv)?;
                data.dinv[i] = dinv;
                if b.parent != NO_PARENT {
                    ia_art.sub_weighted(&data.u_cols[i], &dinv, nv);
                    let mut corr = ia_art.mul_motion(&data.c[i]);
                    for r in 0..nv {
                        let mut w = T::zero();
                        for k in 0..nv {
                            w += dinv[r][k] * data.u_tau[i][k];
                        }
                        corr += data.u_cols[i][r].scale(w);
                    }
                    pa += corr;
                }
            }
        }
        if b.parent != NO_PARENT {
            let li = &data.li_m_i[i];
            let yp = ia_art.transform_to_parent(li);
            let fp = li.act_force(&pa);
            data.y[b.parent] += yp;
            data.pa[b.parent] += fp;
        }
    }
    // pass 3: accelerations, root to leaves
    let a0 = gravity_motion(model);
    for (i, b) in model.bodies.iter().enumerate() {
        let (iv, nv) = (b.idx_v, b.nv());
        let li = &data.li_m_i[i];
        let ap = if b.parent == NO_PARENT { a0 } else { data.a_gf[b.parent] };
        let mut ai = li.act_inv_motion(&ap) + data.c[i];
        match b.joint.axis_index() {
            Some(_) => {
                let u = &data.u_cols[i][0];
                let dd = data.dinv[i][0][0] * (data.u_tau[i][0] - ai.dot(u));
                data.ddq[iv] = dd;
            }
            None => {
                let mut r6 = [T::zero(); 6];
                for k in 0..nv {
                    r6[k] = data.u_tau[i][k] - ai.dot(&data.u_cols[i][k]);
                }
                for r in 0..nv {
                    let mut s = T::zero();
                    for k in 0..nv {
                        s += data.dinv[i][r][k] * r6[k];
                    }
                    data.ddq[iv + r] = s;
                }
            }
        }
        ai += s_mul(&b.joint, &data.joint[i], &data.ddq[iv..iv + nv]);
        data.a_gf[i] = ai;
    }
    Ok(())
}

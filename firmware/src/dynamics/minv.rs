//! The inverse of the joint-space inertia matrix in O(N²) operations without
//! forming `M`: the innovations factorization of the paper (Sect. 2.3,
//! eq. 10-11; Rodriguez, Jain & Kreutz-Delgado 1991), computed as Carpentier's
//! recursive algorithm in Pinocchio (`computeMinverse`).
//!
//! The articulated-body inertias `Iᴬ` and `D = Sᵀ Iᴬ S` of the ABA backward
//! pass are the Kalman-filter quantities of eq. 10-11: with the innovations gain
//! `G = Iᴬ S D⁻¹` (here `U D⁻¹`) the factorization reads
//! `M⁻¹ = (I − K Φ G)ᵀ D⁻¹ (I − K Φ G)`, and the two passes below apply its
//! factors row by row: the backward pass fills each joint's rows within its
//! subtree, the forward pass propagates the parent's contributions.
#![allow(clippy::indexing_slicing)] // see the module doc of `dynamics`

use super::all_terms::world_placements;
use super::linalg::spd_inverse;
use crate::model::{Data, Model, ModelError, NO_PARENT};
use crate::scalar::Real;
use crate::spatial::{Force, Motion};

/// The inverse mass matrix `M(q)⁻¹` (nv × nv, symmetric, full) into
/// `data.minv`. Also fills placements (`data.o_m_i`), articulated inertias
/// (`data.y`), `data.u_cols`, `data.dinv` and the world-frame subspace columns
/// `data.o_s`.
pub fn minv<T: Real, const NB: usize, const NV: usize>(
    model: &Model<T, NB, NV>,
    data: &mut Data<T, NB, NV>,
    q: &[T],
) -> Result<(), ModelError> {
    if q.len() != model.nq() {
        return Err(ModelError::WrongConfigurationSize);
    }
    let nvt = model.nv();
    let zeros = [T::zero(); NV];
    world_placements(model, data, q, &zeros[..nvt]);
    for (i, b) in model.bodies.iter().enumerate() {
        data.y[i] = b.inertia.to_inertia6();
    }
    for f in data.minv_f.iter_mut().take(nvt) {
        *f = Force::zeros();
    }
    // backward pass
    let armature = model.armature();
    for (i, b) in model.bodies.iter().enumerate().rev() {
        let (iv, nv, nvs) = (b.idx_v, b.nv(), b.nv_subtree);
        let ia = data.y[i];
        let js = &data.joint[i];
        let mut d = [[T::zero(); 6]; 6];
        for k in 0..nv {
            data.u_cols[i][k] = match b.joint.axis_index() {
                Some(ax) => ia.col(ax),
                None => ia.mul_motion(&js.s[k]),
            };
        }
        for r in 0..nv {
            for k in 0..nv {
                d[r][k] = js.s[r].dot(&data.u_cols[i][k]);
            }
            // the armature of the joint's drive: `D = Sᵀ Iᴬ S + armature`
            d[r][r] += armature[iv + r];
        }
        let mut dinv = [[T::zero(); 6]; 6];
        if nv == 1 {
            if !(d[0][0] > T::zero()) {
                return Err(ModelError::Singular);
            }
            dinv[0][0] = T::one() / d[0][0];
        } else {
            spd_inverse(&d, nv, &mut dinv)?;
        }
        data.dinv[i] = dinv;
        // U in the world frame
        let om = data.o_m_i[i];
        let mut uw = [Force::zeros(); 6];
        for k in 0..nv {
            uw[k] = om.act_force(&data.u_cols[i][k]);
        }
        for r in 0..nv {
            for k in 0..nv {
                data.minv[iv + r][iv + k] = dinv[r][k];
            }
            // entries right of the subtree are filled by the forward pass from zero
            for c in iv + nvs..nvt {
                data.minv[iv + r][c] = T::zero();
            }
        }
        let nch = nvs - nv;
        if nch > 0 {
            // Minv[i, children] = -(S D⁻¹)ᵀ F[children]
            for r in 0..nv {
                let mut sd = Motion::zeros();
                for k in 0..nv {
                    sd += data.o_s[iv + k].scale(dinv[k][r]);
                }
                for c in iv + nv..iv + nvs {
                    data.minv[iv + r][c] = -sd.dot(&data.minv_f[c]);
                }
            }
            if b.parent != NO_PARENT {
                for c in iv..iv + nvs {
                    let mut acc = Force::zeros();
                    for k in 0..nv {
                        acc += uw[k].scale(data.minv[iv + k][c]);
                    }
                    data.minv_f[c] += acc;
                }
            }
        } else {
            for c in iv..iv + nvs {
                let mut acc = Force::zeros();
                for k in 0..nv {
                    acc += uw[k].scale(data.minv[iv + k][c]);
                }
                data.minv_f[c] = acc;
            }
        }
        if b.parent != NO_PARENT {
            let mut ia_art = ia;
            if nv == 1 {
                ia_art.sub_rank1(&data.u_cols[i][0], dinv[0][0]);
            } else {
                ia_art.sub_weighted(&data.u_cols[i], &dinv, nv);
            }
            let yp = ia_art.transform_to_parent(&data.li_m_i[i]);
            data.y[b.parent] += yp;
        }
    }
    // forward pass
    for (i, b) in model.bodies.iter().enumerate() {
        let (iv, nv) = (b.idx_v, b.nv());
        let om = data.o_m_i[i];
        if b.parent != NO_PARENT {
            let p = b.parent;
            // UD⁻¹ in the world frame
            for r in 0..nv {
                let mut ud = Force::zeros();
                for k in 0..nv {
                    ud += data.u_cols[i][k].scale(data.dinv[i][k][r]);
                }
                let udw = om.act_force(&ud);
                for c in iv..nvt {
                    let x = data.minv_a[p][c].dot(&udw);
                    data.minv[iv + r][c] -= x;
                }
            }
        }
        for c in iv..nvt {
            let mut m = Motion::zeros();
            for k in 0..nv {
                m += data.o_s[iv + k].scale(data.minv[iv + k][c]);
            }
            if b.parent != NO_PARENT {
                m += data.minv_a[b.parent][c];
            }
            data.minv_a[i][c] = m;
        }
    }
    for r in 0..nvt {
        for c in 0..r {
            data.minv[r][c] = data.minv[c][r];
        }
    }
    Ok(())
}

//! The composite-rigid-body algorithm: the joint-space inertia matrix.
#![allow(clippy::indexing_slicing)] // see the module doc of `dynamics`

use super::all_terms::world_placements;
use crate::model::{Data, Model, ModelError, NO_PARENT};
use crate::scalar::Real;

/// The joint-space inertia matrix `M(q)` (nv × nv, symmetric, full; the
/// joints' armature on its diagonal) into `data.m`. Also fills `data.li_m_i`, `data.o_m_i`, `data.joint` and the
/// world-frame subspace columns `data.o_s`.
///
/// The composite inertias are carried in the world frame (as Pinocchio does):
/// a composite of rigid bodies is a rigid-body inertia (10 numbers), so
/// accumulating a child into its parent is a plain sum, and each entry of `M`
/// is one 6-D product `M[r][c] = (ᵒS_r)ᵀ ᵒIᶜ_{body(c)} ᵒS_c` for `c` in the
/// subtree of `r`'s body.
pub fn crba<T: Real, const NB: usize, const NV: usize>(
    model: &Model<T, NB, NV>,
    data: &mut Data<T, NB, NV>,
    q: &[T],
) -> Result<(), ModelError> {
    if q.len() != model.nq() {
        return Err(ModelError::WrongConfigurationSize);
    }
    let zeros = [T::zero(); NV];
    world_placements(model, data, q, &zeros[..model.nv()]);
    for (i, b) in model.bodies.iter().enumerate() {
        data.ycrb[i] = b.inertia.transform_to_parent(&data.o_m_i[i]);
    }
    mass_matrix_from_composites(model, data, true);
    Ok(())
}

/// The backward pass of the CRBA: from the world-frame inertia of every body
/// in `data.ycrb` and the world subspace columns `data.o_s`, accumulate the
/// composite inertias (leaves to root, in place) and fill `data.m` (full,
/// symmetric) and `data.f_crb`. Without `root_rows`, the rows and columns
/// of `M` of the root bodies' dofs are zero (and their `data.f_crb` is not
/// written).
pub(crate) fn mass_matrix_from_composites<T: Real, const NB: usize, const NV: usize>(
    model: &Model<T, NB, NV>,
    data: &mut Data<T, NB, NV>,
    root_rows: bool,
) {
    let nvt = model.nv();
    // the entries outside the subtrees are zero; the others are written
    // below, both triangles at once
    // (whole rows of the capacity: stores of a constant size, not a call
    // to memset per row)
    for row in data.m.iter_mut().take(nvt) {
        *row = [T::zero(); NV];
    }
    for (i, b) in model.bodies.iter().enumerate().rev() {
        let (iv, nv, nvs) = (b.idx_v, b.nv(), b.nv_subtree);
        if !root_rows && b.parent == NO_PARENT {
            continue;
        }
        for c in iv..iv + nv {
            data.f_crb[c] = data.ycrb[i].mul_motion(&data.o_s[c]);
        }
        for r in iv..iv + nv {
            let s = data.o_s[r];
            for c in r..iv + nvs {
                let x = s.dot(&data.f_crb[c]);
                data.m[r][c] = x;
                data.m[c][r] = x;
            }
        }
        if b.parent != NO_PARENT {
            data.ycrb[b.parent] = data.ycrb[b.parent].add(&data.ycrb[i]);
        }
    }
    // the drives' armature, on the diagonal
    let armature = model.armature();
    for b in model.bodies.iter().filter(|b| root_rows || b.parent != NO_PARENT) {
        for r in b.idx_v..b.idx_v + b.nv() {
            data.m[r][r] += armature[r];
        }
    }
}

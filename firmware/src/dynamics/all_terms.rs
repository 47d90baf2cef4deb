//! One kinematics pass for the mass matrix, the nonlinear effects and the
//! world-frame motion of every body (Pinocchio's `computeAllTerms`, for the
//! terms a constrained forward dynamics needs).
//!
//! [`world_placements`] is the first pass that [`super::crba`] and
//! [`super::minv`] share: joint states, placements and the world-frame
//! subspace columns. [`dynamics_terms`] extends it with the world twists and
//! bias accelerations and then computes `M(q)` by the composite-rigid-body
//! algorithm and `C(q, v) v + g(q)` by a world-frame Newton-Euler pass on the
//! same world inertias, so the joint transforms (and their sines and cosines)
//! are evaluated once per call instead of once per algorithm.
#![allow(clippy::indexing_slicing)] // see the module doc of `dynamics`

use super::crba::mass_matrix_from_composites;
use super::kinematics::gravity_motion;
use crate::model::{Body, Data, Joint, Model, ModelError, NO_PARENT};
use crate::scalar::Real;
use crate::spatial::{Force, Mat3, Motion, Se3, Vec3};

/// The first pass of the world-frame algorithms at configuration `q`
/// (length `nq`, checked by the caller) and joint velocity `v` (length `nv`;
/// zeros when only placements are wanted): fills `data.joint` (joint
/// transforms, subspaces, twists and biases), `data.li_m_i`, `data.o_m_i` and
/// the world-frame subspace columns `data.o_s` (motions at the world origin,
/// world axes).
#[inline]
pub(crate) fn world_placements<T: Real, const NB: usize, const NV: usize>(
    model: &Model<T, NB, NV>,
    data: &mut Data<T, NB, NV>,
    q: &[T],
    v: &[T],
) {
    world_pass(model, data, q, v, |_, _, _| {});
}

/// [`world_placements`], calling `then(i, body, data)` for each body `i` as soon as
/// its placement and world subspace columns are in `data` (parents before
/// children): one loop over the bodies for passes that only need the body's
/// own and its parent's quantities, so the placement just computed is still
/// at hand.
#[inline(always)]
fn world_pass<T: Real, const NB: usize, const NV: usize>(
    model: &Model<T, NB, NV>,
    data: &mut Data<T, NB, NV>,
    q: &[T],
    v: &[T],
    mut then: impl FnMut(usize, &Body<T>, &mut Data<T, NB, NV>),
) {
    for (i, b) in model.bodies.iter().enumerate() {
        let (iq, iv) = (b.idx_q, b.idx_v);
        let js = &mut data.joint[i];
        b.joint.calc_inline(&q[iq..iq + b.nq()], &v[iv..iv + b.nv()], js);
        // a joint frame that is a pure translation of its parent (as in most
        // robot descriptions) needs no rotation products here
        let translation_only = b.placement.rot == Mat3::identity();
        let li = if translation_only {
            Se3::new(js.m.rot, js.m.trans + b.placement.trans)
        } else {
            place_joint(&b.placement, &b.joint, &js.m)
        };
        data.li_m_i[i] = li;
        let om = match (data.o_m_i.get(b.parent), b.joint.axis_index()) {
            (None, _) => li,
            // the parent's rotation times R_k(θ): two of its columns rotate
            (Some(op), Some(k)) if translation_only => {
                let (c, s) = axis_cos_sin(&js.m.rot, k);
                Se3::new(op.rot.mul_coordinate_rotation(k - 3, s, c), op.act_point(li.trans))
            }
            (Some(op), _) => op.compose(&li),
        };
        data.o_m_i[i] = om;
        match b.joint.axis_index() {
            // `ᵒS = [p × r; r]` with `r` the rotation's column of the axis
            Some(k) => data.o_s[iv] = angular_column(&om, om.rot.col(k - 3)),
            None => {
                for k in 0..b.nv() {
                    let s = &js.s[k];
                    data.o_s[iv + k] = if subspace_column_is_linear(&b.joint, k) {
                        Motion::new(om.rot.mul_vec(s.lin), Vec3::zeros())
                    } else {
                        angular_column(&om, om.rot.mul_vec(s.ang))
                    };
                }
            }
        }
        then(i, b, data);
    }
}

/// The joint frame's placement times the joint transform, `X_T · M_J`: for a
/// revolute joint about a coordinate axis (`M_J` a pure rotation
/// `R_k(θ)`, read from `m`) two columns of `R_T` rotate into each other and
/// the translation is `X_T`'s; otherwise the general product.
#[inline(always)]
fn place_joint<T: Real>(placement: &Se3<T>, joint: &Joint<T>, m: &Se3<T>) -> Se3<T> {
    match joint.axis_index() {
        Some(k) => {
            let (c, s) = axis_cos_sin(&m.rot, k);
            Se3::new(placement.rot.mul_coordinate_rotation(k - 3, s, c), placement.trans)
        }
        None => placement.compose(m),
    }
}

/// The cosine and sine of the angle of `rot`, a rotation about the
/// coordinate axis of the subspace index `k` (3, 4, 5:
/// [`Joint::axis_index`]).
#[inline(always)]
fn axis_cos_sin<T: Real>(rot: &Mat3<T>, k: usize) -> (T, T) {
    // R_k(θ) e_a = c e_a + s e_b, (a, b) the axes after k in cyclic order
    let (a, b) = match k {
        3 => (1, 2),
        4 => (2, 0),
        _ => (0, 1),
    };
    (rot.m[a][a], rot.m[b][a])
}

/// The world-frame motion `[p × w; w]` of a pure rotation about the world
/// axis `w` through the origin `p` of the body frame `om` (a subspace column
/// `[0; a]` with `w = R a`).
#[inline(always)]
fn angular_column<T: Real>(om: &Se3<T>, w: Vec3<T>) -> Motion<T> {
    Motion::new(om.trans.cross(w), w)
}

/// Whether column `k` of the joint's motion subspace is a pure translation
/// `[l; 0]` (otherwise it is a pure rotation `[0; a]`: every joint type's
/// columns are one or the other).
#[inline(always)]
fn subspace_column_is_linear<T>(joint: &Joint<T>, k: usize) -> bool {
    match joint {
        Joint::Prismatic { .. } => true,
        Joint::FreeFlyer | Joint::FreeFlyerBryant => k < 3,
        Joint::Planar => k < 2,
        Joint::RevoluteX
        | Joint::RevoluteY
        | Joint::RevoluteZ
        | Joint::Revolute { .. }
        | Joint::Universal { .. }
        | Joint::Spherical => false,
    }
}

/// The mass matrix, the nonlinear effects and the world-frame motion of every
/// body at `(q, v)`, from one kinematics pass.
///
/// `q`: configuration (length `nq`); `v`: velocity (length `nv`). Fills
/// * `data.m`: `M(q)` (nv × nv, symmetric, full; kg, kg·m, kg·m²), the same
///   matrix as [`super::crba`];
/// * `data.nle`: `C(q, v) v + g(q)` (N, N·m), as [`super::nonlinear_effects`];
/// * `data.ov`: each body's spatial velocity in the world frame (at the world
///   origin, world axes; m/s, rad/s);
/// * `data.oa`: each body's spatial acceleration at `q̈ = 0` in the world
///   frame, gravity included as a base acceleration `[-g; 0]` (m/s², rad/s²):
///   subtract [`gravity_acceleration`] for the drift `J̇ q̇` of a jacobian;
/// * `data.joint`, `data.li_m_i`, `data.o_m_i`, `data.o_s` (as
///   [`world_placements`]), `data.ycrb` (world composite inertias),
///   `data.f_crb`.
///
/// Not filled: the body-frame fields `data.v`, `data.a`, `data.f`. The
/// Newton-Euler pass runs on world-frame quantities: each body's world inertia
/// `ᵒI_i` (needed by the CRBA anyway) gives its wrench
/// `ᵒf_i = ᵒI_i ᵒa_i + ᵒv_i ×* ᵒI_i ᵒv_i`, the subtree wrenches are plain sums,
/// and `nle_k = (ᵒS_k)ᵀ ᵒf_body(k)`.
pub fn dynamics_terms<T: Real, const NB: usize, const NV: usize>(
    model: &Model<T, NB, NV>,
    data: &mut Data<T, NB, NV>,
    q: &[T],
    v: &[T],
) -> Result<(), ModelError> {
    all_terms(model, data, q, v, true)
}

/// [`dynamics_terms`] without the rows and columns of `M` of the root
/// bodies' dofs, for solvers that eliminate the branches onto a floating
/// base in spatial form: they need the composite inertia of the whole tree
/// (`data.ycrb` of the root, world frame) and the composite momenta
/// `data.f_crb` of the other dofs instead. Those rows and columns of
/// `data.m` and the root's `data.f_crb` are left unchanged (the other entries
/// of `M`, `data.nle` and the world-frame motion are those of
/// [`dynamics_terms`]); the CRBA's products for the root, which has the most
/// dofs below it, are skipped.
pub fn dynamics_terms_without_root_rows<T: Real, const NB: usize, const NV: usize>(
    model: &Model<T, NB, NV>,
    data: &mut Data<T, NB, NV>,
    q: &[T],
    v: &[T],
) -> Result<(), ModelError> {
    all_terms(model, data, q, v, false)
}

/// [`dynamics_terms`], with or without the root rows of `M`.
#[inline(always)]
fn all_terms<T: Real, const NB: usize, const NV: usize>(
    model: &Model<T, NB, NV>,
    data: &mut Data<T, NB, NV>,
    q: &[T],
    v: &[T],
    root_rows: bool,
) -> Result<(), ModelError> {
    model.check_qv(q, v)?;
    let a0 = gravity_motion(model);
    let mut of = [Force::zeros(); NB];
    world_pass(model, data, q, v, |i, b, data| {
        let (iv, nv) = (b.idx_v, b.nv());
        // (the placement read in place: a copy of it would go through the stack)
        let om = &data.o_m_i[i];
        // the joint twist in the world: Σ ᵒS_k v_k
        let mut vj = Motion::zeros();
        for k in 0..nv {
            vj += data.o_s[iv + k].scale(v[iv + k]);
        }
        // a root's twist is its joint's, and `vj × vj` is exactly zero
        let (ov, mut oa) = match (data.ov.get(b.parent), data.oa.get(b.parent)) {
            (Some(vp), Some(ap)) => {
                let ov = *vp + vj;
                (ov, *ap + ov.cross(&vj))
            }
            _ => (vj, a0),
        };
        if b.joint.axis_index().is_none() {
            oa += om.act_motion(&data.joint[i].c);
        }
        let oi = b.inertia.transform_to_parent(om);
        data.ov[i] = ov;
        data.oa[i] = oa;
        data.ycrb[i] = oi;
        of[i] = oi.mul_motion(&oa) + ov.cross_force(&oi.mul_motion(&ov));
    });
    mass_matrix_from_composites(model, data, root_rows);
    for (i, b) in model.bodies.iter().enumerate().rev() {
        for r in b.idx_v..b.idx_v + b.nv() {
            data.nle[r] = data.o_s[r].dot(&of[i]);
        }
        if b.parent != NO_PARENT {
            let fi = of[i];
            of[b.parent] += fi;
        }
    }
    Ok(())
}

/// The base acceleration `[-g; 0]` that [`dynamics_terms`] includes in
/// `data.oa` (world frame).
pub fn gravity_acceleration<T: Real, const NB: usize, const NV: usize>(model: &Model<T, NB, NV>) -> Motion<T> {
    gravity_motion(model)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::{crba, forward_kinematics, nonlinear_effects, rnea};
    use crate::model::Joint;
    use crate::spatial::{Inertia, Mat3, Se3, Vec3};

    /// A floating base with two three-joint legs (revolute about x, y, a
    /// general axis), off-diagonal inertias and offsets.
    fn model() -> Model<f64, 8, 16> {
        let mut m = Model::new("two legs").unwrap();
        let inertia = |mass: f64, c: [f64; 3]| {
            let i = [[0.03, 0.001, -0.002], [0.001, 0.02, 0.0015], [-0.002, 0.0015, 0.025]];
            Inertia::new(mass, Vec3::from_array(c), Mat3::from_f64(i))
        };
        let base = m.add_body("base", None, Joint::FreeFlyer, Se3::identity(), inertia(3.0, [0.01, -0.02, 0.03])).unwrap();
        let axis = Vec3::new(0.3, 0.9, -0.2).scale(1.0 / (0.09f64 + 0.81 + 0.04).sqrt());
        for (names, y) in [(["hip_l", "thigh_l", "shank_l"], 0.12), (["hip_r", "thigh_r", "shank_r"], -0.12)] {
            let at = |x: f64, y: f64, z: f64| Se3::translation(Vec3::new(x, y, z));
            let hip = m.add_body(names[0], Some(base), Joint::RevoluteX, at(0.2, y, -0.05), inertia(0.5, [0.0, 0.01, -0.04]));
            let thigh = m.add_body(names[1], hip.ok(), Joint::RevoluteY, at(0.0, 0.03, -0.1), inertia(0.4, [0.01, 0.0, -0.08]));
            m.add_body(names[2], thigh.ok(), Joint::revolute(axis), at(0.01, 0.0, -0.16), inertia(0.2, [0.0, -0.005, -0.07]))
                .unwrap();
        }
        m
    }

    #[test]
    fn matches_crba_and_rnea() {
        let m = model();
        let (nq, nv) = (m.nq(), m.nv());
        let mut q: [f64; 16] = core::array::from_fn(|i| 0.3 * (1.3 * i as f64).sin());
        let n = (q[3] * q[3] + q[4] * q[4] + q[5] * q[5] + q[6] * q[6]).sqrt();
        for x in &mut q[3..7] {
            *x /= n;
        }
        let v: [f64; 16] = core::array::from_fn(|i| 0.7 * (0.9 * i as f64 + 0.4).cos());
        let mut d: Data<f64, 8, 16> = Data::new();
        crba(&m, &mut d, &q[..nq]).unwrap_or(());
        nonlinear_effects(&m, &mut d, &q[..nq], &v[..nv]).unwrap_or(());
        let (m_ref, nle_ref) = (d.m, d.nle);
        forward_kinematics(&m, &mut d, &q[..nq], Some(&v[..nv]), None).unwrap_or(());
        let (v_ref, a_ref, o_ref) = (d.v, d.a, d.o_m_i);
        let mut d2: Data<f64, 8, 16> = Data::new();
        assert!(dynamics_terms(&m, &mut d2, &q[..nq], &v[..nv]).is_ok());
        for r in 0..nv {
            for c in 0..nv {
                assert!((d2.m[r][c] - m_ref[r][c]).abs() < 1e-13, "M[{r}][{c}] {} vs {}", d2.m[r][c], m_ref[r][c]);
            }
            assert!((d2.nle[r] - nle_ref[r]).abs() < 1e-12, "nle[{r}] {} vs {}", d2.nle[r], nle_ref[r]);
        }
        let g = gravity_acceleration(&m);
        for i in 0..m.nbodies() {
            // the world-frame motion is the body-frame motion of forward kinematics, transformed
            let ov = o_ref[i].act_motion(&v_ref[i]);
            let oa = o_ref[i].act_motion(&a_ref[i]);
            let da = d2.oa[i] - g;
            for k in 0..6 {
                assert!((d2.ov[i].get(k) - ov.get(k)).abs() < 1e-13);
                assert!((da.get(k) - oa.get(k)).abs() < 1e-12, "oa[{i}][{k}] {} vs {}", da.get(k), oa.get(k));
            }
        }
    }

    /// The fast paths of the placements (a universal joint about coordinate
    /// axes, revolute joints about coordinate axes behind rotated and
    /// translated joint frames, a Bryant base) against the body-frame
    /// Newton-Euler algorithm: `M q̈ + nle = rnea(q, v, q̈)`.
    #[test]
    fn fast_placements_match_rnea() {
        let mut m: Model<f64, 8, 16> = Model::new("fast paths").unwrap();
        let inertia = |mass: f64, c: [f64; 3]| {
            let i = [[0.03, 0.001, -0.002], [0.001, 0.02, 0.0015], [-0.002, 0.0015, 0.025]];
            Inertia::new(mass, Vec3::from_array(c), Mat3::from_f64(i))
        };
        let tilt = Se3::new(Mat3::axis_angle(Vec3::new(0.6, 0.0, 0.8), 0.4), Vec3::new(0.05, -0.02, -0.1));
        let base = m.add_body("base", None, Joint::FreeFlyerBryant, Se3::identity(), inertia(3.0, [0.01, -0.02, 0.03]));
        let (x, y) = (Vec3::new(1.0, 0.0, 0.0), Vec3::new(0.0, 1.0, 0.0));
        let at = |x: f64, y: f64, z: f64| Se3::translation(Vec3::new(x, y, z));
        let universal = |axis1, axis2| Joint::Universal { axis1, axis2 };
        let hip = m.add_body("hip", base.ok(), universal(x, y), at(0.2, 0.1, 0.0), inertia(0.5, [0.0, 0.01, -0.04]));
        let knee = m.add_body("knee", hip.ok(), Joint::RevoluteY, at(0.0, 0.0, -0.1), inertia(0.4, [0.01, 0.0, -0.08]));
        let ankle = m.add_body("ankle", knee.ok(), Joint::RevoluteZ, tilt, inertia(0.2, [0.0, -0.005, -0.07]));
        let z = Vec3::new(0.0, 0.0, 1.0);
        m.add_body("toe", ankle.ok(), universal(y, z), tilt, inertia(0.1, [0.01, 0.0, 0.0])).unwrap();
        let (nq, nv) = (m.nq(), m.nv());
        let q: [f64; 16] = core::array::from_fn(|i| 0.4 * (1.1 * i as f64 + 0.3).sin());
        let v: [f64; 16] = core::array::from_fn(|i| 0.7 * (0.9 * i as f64 + 0.4).cos());
        let a: [f64; 16] = core::array::from_fn(|i| 0.5 * (0.7 * i as f64 + 1.2).sin());
        let mut d: Data<f64, 8, 16> = Data::new();
        rnea(&m, &mut d, &q[..nq], Some(&v[..nv]), Some(&a[..nv])).unwrap_or(());
        let tau = d.tau;
        let mut d2: Data<f64, 8, 16> = Data::new();
        assert!(dynamics_terms(&m, &mut d2, &q[..nq], &v[..nv]).is_ok());
        for r in 0..nv {
            let ma: f64 = (0..nv).map(|c| d2.m[r][c] * a[c]).sum();
            assert!((ma + d2.nle[r] - tau[r]).abs() < 1e-12, "row {r}: {} vs {}", ma + d2.nle[r], tau[r]);
            for c in 0..nv {
                assert_eq!(d2.m[r][c], d2.m[c][r]);
            }
        }
        // the universal joint's rotation against the general axis-angle product
        let hb = &m.bodies[1];
        let r = Mat3::axis_angle(x, q[hb.idx_q]).mul_mat(&Mat3::axis_angle(y, q[hb.idx_q + 1]));
        for (ra, rb) in d2.joint[1].m.rot.m.iter().zip(r.m.iter()) {
            for (u, w) in ra.iter().zip(rb) {
                assert!((u - w).abs() < 1e-15);
            }
        }
        // and the world placements against forward kinematics
        forward_kinematics(&m, &mut d, &q[..nq], Some(&v[..nv]), None).unwrap_or(());
        for i in 0..m.nbodies() {
            for r in 0..3 {
                assert!((d2.o_m_i[i].trans.get(r) - d.o_m_i[i].trans.get(r)).abs() < 1e-14);
                for c in 0..3 {
                    assert!((d2.o_m_i[i].rot.m[r][c] - d.o_m_i[i].rot.m[r][c]).abs() < 1e-14);
                }
            }
        }
    }

    /// Without the root rows: the same `M` outside the root's rows and
    /// columns, the same `nle`, and the root's composite inertia is the
    /// whole tree's (`M_bb = S_bᵀ Iᶜ S_b`, `M_bc = S_bᵀ f_crb[c]`).
    #[test]
    fn without_root_rows_matches_the_full_terms() {
        let m = model();
        let (nq, nv) = (m.nq(), m.nv());
        let mut q: [f64; 16] = core::array::from_fn(|i| 0.3 * (0.7 * i as f64 + 0.2).cos());
        let n = (q[3] * q[3] + q[4] * q[4] + q[5] * q[5] + q[6] * q[6]).sqrt();
        for x in &mut q[3..7] {
            *x /= n;
        }
        let v: [f64; 16] = core::array::from_fn(|i| 0.6 * (1.1 * i as f64).sin());
        let mut d: Data<f64, 8, 16> = Data::new();
        assert!(dynamics_terms(&m, &mut d, &q[..nq], &v[..nv]).is_ok());
        // a workspace full of garbage: every entry is written, the root's
        // rows and columns with zeros
        let mut d2: Data<f64, 8, 16> = Data::new();
        for row in d2.m.iter_mut() {
            row.fill(f64::NAN);
        }
        assert!(dynamics_terms_without_root_rows(&m, &mut d2, &q[..nq], &v[..nv]).is_ok());
        let nb = m.bodies[0].nv();
        for r in 0..nv {
            assert_eq!(d2.nle[r], d.nle[r]);
            for c in 0..nv {
                if r >= nb && c >= nb {
                    assert_eq!(d2.m[r][c], d.m[r][c]);
                } else {
                    assert_eq!(d2.m[r][c], 0.0);
                }
            }
        }
        // and the full terms write every entry of M
        let mut d3: Data<f64, 8, 16> = Data::new();
        for row in d3.m.iter_mut() {
            row.fill(f64::NAN);
        }
        assert!(dynamics_terms(&m, &mut d3, &q[..nq], &v[..nv]).is_ok());
        for r in 0..nv {
            assert_eq!(d3.m[r][..nv], d.m[r][..nv]);
        }
        for r in 0..nb {
            for c in 0..nv {
                let f = if c < nb { d2.ycrb[0].mul_motion(&d2.o_s[c]) } else { d2.f_crb[c] };
                let x = d2.o_s[r].dot(&f);
                assert!((x - d.m[r][c]).abs() < 1e-13, "M[{r}][{c}] {x} vs {}", d.m[r][c]);
            }
        }
    }

    #[test]
    fn wrong_sizes_are_errors() {
        let m = model();
        let mut d: Data<f64, 8, 16> = Data::new();
        let q = [0.0; 16];
        assert_eq!(dynamics_terms(&m, &mut d, &q[..m.nq() - 1], &q[..m.nv()]), Err(ModelError::WrongConfigurationSize));
        assert_eq!(dynamics_terms(&m, &mut d, &q[..m.nq()], &q[..m.nv() + 1]), Err(ModelError::WrongVelocitySize));
    }
}

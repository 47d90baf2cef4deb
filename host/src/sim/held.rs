//! The constrained dynamics of held contacts (every foot on the ground
//! sticks): eq. 1 with the Baumgarte term, from one kinematics pass.
//!
//! [`HeldContacts::prepare`] evaluates everything that depends on the state
//! `(q, v)` and the contact modes but not on the joint torques: the mass
//! matrix and nonlinear effects by the firmware's
//! [`dynamics_terms`] (one pass for the CRBA, the Newton-Euler terms and the
//! world-frame twists and bias accelerations), the foot jacobians and drifts
//! straight from the world-frame subspace columns (only the columns of the
//! dofs that move each foot), the sparse `Lᵀ D L` factor of `M`
//! ([`TreeFactor`]), `Yᵀ = L⁻ᵀ Jᵀ` and the Cholesky factor of the Delassus
//! matrix `J M⁻¹ Jᵀ = Y D⁻¹ Yᵀ`, and the kinematics of every foot.
//! [`HeldContacts::solve`] then gives the accelerations and contact forces
//! for any torques in a few hundred flops:
//!
//! `q̈₀ = M⁻¹ (τ − nle)`, `(J M⁻¹ Jᵀ) λ = −γ − k_d J q̇ − k_p e − J q̈₀`,
//! `q̈ = q̈₀ + M⁻¹ Jᵀ λ`.
//!
//! A sampled controller changes the torques at a state the integrator has
//! just evaluated (the end of a step), so the simulator reuses the prepared
//! state there ([`HeldContacts::prepared_for`]).
#![allow(clippy::needless_range_loop)]

use super::config::Baumgarte;
use super::contact_mode::{ContactMode, ContactState, Foot};
use super::error::SimError;
use super::mode_dynamics::{FootKin, NC};
use super::tree_factor::TreeFactor;
use strider_firmware::dynamics::linalg::{cholesky, cholesky_solve};
use strider_firmware::dynamics::{dynamics_terms, gravity_acceleration, ContactKind};
use strider_firmware::model::{Data, Model, ModelError};
use strider_firmware::spatial::{Mat3, Vec3};

/// The prepared held-contact system of one state and contact mode.
#[derive(Clone, Debug)]
pub struct HeldContacts<const NV: usize> {
    tf: TreeFactor<NV>,
    /// Per foot: the dofs that move it (ascending, closed under ancestors).
    support: Vec<Vec<usize>>,
    /// Per pair of feet: the dofs that move both.
    common: Vec<Vec<Vec<usize>>>,
    /// Constraint rows of the prepared state.
    k: usize,
    row_foot: [usize; NC],
    /// Jacobian rows (entries valid on the row's support only).
    j: Box<[[f64; NV]; NC]>,
    /// Rows of `Y = J L⁻¹` (entries valid on the row's support only).
    y: Box<[[f64; NV]; NC]>,
    /// `−γ − k_d J q̇ − k_p e` per row.
    base_rhs: [f64; NC],
    nle: [f64; NV],
    dinv: [f64; NV],
    /// Cholesky factor of the Delassus matrix.
    del: Box<[[f64; NC]; NC]>,
    /// The rotation of each foot frame (world axes of its columns).
    pub rot: Vec<Mat3<f64>>,
    /// The kinematics of every foot at the prepared state.
    pub kin: Vec<FootKin>,
    /// The multipliers of the last solve (row order: feet in contact, in
    /// foot order; point feet: world force; flat feet: sole-frame wrench).
    pub lambda: [f64; NC],
    /// The prepared state `[q; v]` (normalized `q`), empty if none.
    key: Vec<f64>,
    /// The modes and anchors the rows were built for.
    key_modes: Vec<(ContactMode, [f64; 3])>,
}

impl<const NV: usize> HeldContacts<NV> {
    /// The solver for `model` with the feet `feet`.
    pub fn new<const NB: usize>(model: &Model<f64, NB, NV>, feet: &[Foot]) -> Self {
        let tf = TreeFactor::new(model);
        let support: Vec<Vec<usize>> = feet
            .iter()
            .map(|f| {
                let body = model.frames.get(f.frame).map(|fr| fr.body).unwrap_or(0);
                match model.bodies.get(body) {
                    Some(b) if b.nv() > 0 => tf.support(b.idx_v + b.nv() - 1),
                    _ => Vec::new(),
                }
            })
            .collect();
        let common = support
            .iter()
            .map(|a| support.iter().map(|b| a.iter().copied().filter(|i| b.contains(i)).collect()).collect())
            .collect();
        HeldContacts {
            tf,
            support,
            common,
            k: 0,
            row_foot: [0; NC],
            j: Box::new([[0.0; NV]; NC]),
            y: Box::new([[0.0; NV]; NC]),
            base_rhs: [0.0; NC],
            nle: [0.0; NV],
            dinv: [0.0; NV],
            del: Box::new([[0.0; NC]; NC]),
            rot: Vec::new(),
            kin: Vec::new(),
            lambda: [0.0; NC],
            key: Vec::new(),
            key_modes: Vec::new(),
        }
    }

    /// Forget the prepared state.
    pub fn invalidate(&mut self) {
        self.key.clear();
        self.key_modes.clear();
    }

    /// Whether the foot kinematics [`HeldContacts::kin`] are those of `(q, v)`
    /// (`q` normalized).
    pub fn kinematics_for(&self, q: &[f64], v: &[f64]) -> bool {
        self.key.len() == q.len() + v.len() && self.key[..q.len()] == *q && self.key[q.len()..] == *v
    }

    /// Whether the system is prepared for `(q, v)` (`q` normalized) and these
    /// modes and anchors.
    pub fn prepared_for(&self, q: &[f64], v: &[f64], modes: &[ContactState]) -> bool {
        self.kinematics_for(q, v)
            && self.key_modes.len() == modes.len()
            && self.key_modes.iter().zip(modes).all(|(a, m)| a.0 == m.mode && a.1 == m.anchor)
    }

    /// Evaluate and factor everything that does not depend on the torques at
    /// `(q, v)` (`q` normalized) with every foot that is in contact held at
    /// its anchor. Errors: [`ModelError::Singular`] (as [`SimError::Model`])
    /// when the Delassus matrix is not positive definite (dependent rows), for
    /// the caller's general solver.
    pub fn prepare<const NB: usize>(
        &mut self,
        model: &Model<f64, NB, NV>,
        data: &mut Data<f64, NB, NV>,
        feet: &[Foot],
        modes: &[ContactState],
        q: &[f64],
        v: &[f64],
        baumgarte: Option<Baumgarte>,
    ) -> Result<(), SimError> {
        self.invalidate();
        let nv = model.nv();
        dynamics_terms(model, data, q, v)?;
        let g = gravity_acceleration(model);
        let (kp, kd) = baumgarte.map(|b| (b.kp, b.kd)).unwrap_or((0.0, 0.0));
        self.kin.clear();
        self.rot.clear();
        let mut k = 0;
        for (fi, f) in feet.iter().enumerate() {
            let fr = model.frames.get(f.frame).ok_or(ModelError::NoSuchFrame)?;
            let body = fr.body;
            let om = data.o_m_i[body].compose(&fr.placement);
            let p = om.trans;
            let ov = data.ov[body];
            let vp = ov.lin + ov.ang.cross(p);
            self.kin.push(FootKin { p: p.to_array(), v: vp.to_array(), rot: om.rot.m });
            self.rot.push(om.rot);
            let st = &modes[fi];
            if !st.in_contact() {
                continue;
            }
            let rows = f.kind.rows();
            if k + rows > NC {
                return Err(SimError::Model(ModelError::TooManyContacts));
            }
            let sup = &self.support[fi];
            // the acceleration at q̈ = 0, gravity excluded (world frame)
            let oa = data.oa[body] - g;
            let e = p - Vec3::from_array(st.anchor);
            let mut gamma = [0.0; 6];
            let mut err = [0.0; 6];
            match f.kind {
                ContactKind::Point => {
                    // world-aligned rows at the foot point
                    for &c in sup {
                        let s = data.o_s[c];
                        let l = s.lin + s.ang.cross(p);
                        self.j[k][c] = l.x;
                        self.j[k + 1][c] = l.y;
                        self.j[k + 2][c] = l.z;
                    }
                    // classical acceleration of the foot point
                    let a = oa.lin + oa.ang.cross(p) + ov.ang.cross(vp);
                    gamma[..3].copy_from_slice(&a.to_array());
                    err[..3].copy_from_slice(&e.to_array());
                }
                ContactKind::Flat => {
                    // rows in the sole's axes: [linear; angular] at its origin
                    let r = om.rot;
                    for &c in sup {
                        let s = data.o_s[c];
                        let l = r.tr_mul_vec(s.lin + s.ang.cross(p));
                        let w = r.tr_mul_vec(s.ang);
                        for (d, x) in [l.x, l.y, l.z, w.x, w.y, w.z].into_iter().enumerate() {
                            self.j[k + d][c] = x;
                        }
                    }
                    let al = r.tr_mul_vec(oa.lin + oa.ang.cross(p));
                    let aw = r.tr_mul_vec(oa.ang);
                    gamma = [al.x, al.y, al.z, aw.x, aw.y, aw.z];
                    err[..3].copy_from_slice(&r.tr_mul_vec(e).to_array());
                }
            }
            for d in 0..rows {
                let row = &self.j[k + d];
                let mut jv = 0.0;
                for &c in sup {
                    jv += row[c] * v[c];
                }
                // J q̈ = −γ − kd J v − kp e
                self.base_rhs[k + d] = -gamma[d] - kd * jv - kp * err[d];
                self.row_foot[k + d] = fi;
            }
            k += rows;
        }
        self.k = k;
        self.nle[..nv].copy_from_slice(&data.nle[..nv]);
        self.tf.factor(&data.m)?;
        for i in 0..nv {
            self.dinv[i] = 1.0 / self.tf.d(i);
        }
        for r in 0..k {
            let sup = &self.support[self.row_foot[r]];
            for &c in sup {
                self.y[r][c] = self.j[r][c];
            }
            self.tf.solve_lt_sparse(&mut self.y[r], sup);
        }
        for r in 0..k {
            for c in 0..=r {
                let mut s = 0.0;
                let (yr, yc) = (&self.y[r], &self.y[c]);
                for &i in &self.common[self.row_foot[r]][self.row_foot[c]] {
                    s += yr[i] * yc[i] * self.dinv[i];
                }
                self.del[r][c] = s;
                self.del[c][r] = s;
            }
        }
        cholesky(&mut self.del, k)?;
        self.key.extend_from_slice(q);
        self.key.extend_from_slice(v);
        self.key_modes.extend(modes.iter().map(|m| (m.mode, m.anchor)));
        Ok(())
    }

    /// The accelerations (into `ddq`, length nv) and the multipliers (into
    /// [`HeldContacts::lambda`]) of the prepared state for the torques `tau`.
    pub fn solve(&mut self, tau: &[f64], ddq: &mut [f64]) {
        let nv = ddq.len();
        let k = self.k;
        for i in 0..nv {
            ddq[i] = tau[i] - self.nle[i];
        }
        self.tf.solve(ddq);
        let mut b = [0.0; NC];
        for r in 0..k {
            let row = &self.j[r];
            let mut s = 0.0;
            for &c in &self.support[self.row_foot[r]] {
                s += row[c] * ddq[c];
            }
            b[r] = self.base_rhs[r] - s;
        }
        cholesky_solve(&self.del, k, &mut b[..k]);
        let mut z = [0.0; NV];
        for r in 0..k {
            let l = b[r];
            let yr = &self.y[r];
            for &i in &self.support[self.row_foot[r]] {
                z[i] += yr[i] * l;
            }
        }
        for i in 0..nv {
            z[i] *= self.dinv[i];
        }
        self.tf.solve_l(&mut z[..nv]);
        for i in 0..nv {
            ddq[i] += z[i];
        }
        self.lambda = b;
    }
}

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
//! matrix `J M⁻¹ Jᵀ = Y D⁻¹ Yᵀ`, and the kinematics of every foot. A foot's
//! rows are nonzero only on the chain of dofs from the root to its body
//! ([`TreeFactor::chain`]): they are kept compact along it, the rows of one
//! foot are processed together, and a Delassus block of two feet runs over
//! the common prefix of their chains (the base dofs of a legged robot).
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
use strider_firmware::dynamics::linalg::cholesky_solve;
use strider_firmware::dynamics::{dynamics_terms, gravity_acceleration, ContactKind};
use strider_firmware::model::{Data, Model, ModelError};
use strider_firmware::spatial::{Mat3, Vec3};

/// The prepared held-contact system of one state and contact mode.
///
/// The rows of one foot are nonzero only on the chain of dofs that move it
/// ([`TreeFactor::chain`]); `j`-, `y`-rows are kept compact along that chain
/// (entry `p` at the dof of depth `p`), and two feet's chains share a prefix
/// (the base dofs of a legged robot), over which their Delassus entries run.
#[derive(Clone, Debug)]
pub struct HeldContacts<const NV: usize> {
    tf: TreeFactor<NV>,
    /// Per foot: the last dof of its body (its chain), `None` if the body has
    /// no dofs.
    last: Vec<Option<usize>>,
    /// Per pair of feet (`a · nfeet + b`): the length of the common prefix of
    /// their chains (the dofs that move both).
    common: Vec<usize>,
    nfeet: usize,
    /// Constraint rows of the prepared state.
    k: usize,
    /// The rows of each foot in contact, in row order.
    blocks: [Block; NC],
    nblk: usize,
    /// Rows of `Y = J L⁻¹`, compact along the row's chain.
    y: Box<[[f64; NV]; NC]>,
    /// `−γ − k_d J q̇ − k_p e` per row.
    base_rhs: [f64; NC],
    nle: [f64; NV],
    dinv: [f64; NV],
    /// Cholesky factor of the Delassus matrix (lower triangle).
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
        let last: Vec<Option<usize>> = feet
            .iter()
            .map(|f| {
                let body = model.frames.get(f.frame).map(|fr| fr.body).unwrap_or(0);
                match model.bodies.get(body) {
                    Some(b) if b.nv() > 0 => Some(b.idx_v + b.nv() - 1),
                    _ => None,
                }
            })
            .collect();
        let chain = |l: &Option<usize>| l.map(|l| tf.chain(l)).unwrap_or(&[]);
        let mut common = Vec::with_capacity(feet.len() * feet.len());
        for a in &last {
            for b in &last {
                common.push(chain(a).iter().zip(chain(b)).take_while(|(x, y)| x == y).count());
            }
        }
        HeldContacts {
            tf,
            last,
            common,
            nfeet: feet.len(),
            k: 0,
            blocks: [Block::default(); NC],
            nblk: 0,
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
        self.nblk = 0;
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
            let last = self.last[fi];
            let ch = last.map(|l| self.tf.chain(l)).unwrap_or(&[]);
            let m = ch.len();
            // the acceleration at q̈ = 0, gravity excluded (world frame)
            let oa = data.oa[body] - g;
            let e = p - Vec3::from_array(st.anchor);
            let mut gamma = [0.0; 6];
            let mut err = [0.0; 6];
            let yk = &mut self.y[k..k + rows];
            match f.kind {
                ContactKind::Point => {
                    // world-aligned rows at the foot point
                    if let [y0, y1, y2] = yk {
                        for (((a, b), c), &col) in y0.iter_mut().zip(y1.iter_mut()).zip(y2.iter_mut()).zip(ch) {
                            let s = data.o_s[col];
                            let l = s.lin + s.ang.cross(p);
                            *a = l.x;
                            *b = l.y;
                            *c = l.z;
                        }
                    }
                    // classical acceleration of the foot point
                    let a = oa.lin + oa.ang.cross(p) + ov.ang.cross(vp);
                    gamma[..3].copy_from_slice(&a.to_array());
                    err[..3].copy_from_slice(&e.to_array());
                }
                ContactKind::Flat => {
                    // rows in the sole's axes: [linear; angular] at its origin
                    let r = om.rot;
                    for (pi, &col) in ch.iter().enumerate() {
                        let s = data.o_s[col];
                        let l = r.tr_mul_vec(s.lin + s.ang.cross(p));
                        let w = r.tr_mul_vec(s.ang);
                        for (row, x) in yk.iter_mut().zip([l.x, l.y, l.z, w.x, w.y, w.z]) {
                            row[pi] = x;
                        }
                    }
                    let al = r.tr_mul_vec(oa.lin + oa.ang.cross(p));
                    let aw = r.tr_mul_vec(oa.ang);
                    gamma = [al.x, al.y, al.z, aw.x, aw.y, aw.z];
                    err[..3].copy_from_slice(&r.tr_mul_vec(e).to_array());
                }
            }
            for d in 0..rows {
                let mut jv = 0.0;
                for (x, &col) in yk[d][..m].iter().zip(ch) {
                    jv += x * v[col];
                }
                // J q̈ = −γ − kd J v − kp e
                self.base_rhs[k + d] = -gamma[d] - kd * jv - kp * err[d];
            }
            if let Some(b) = self.blocks.get_mut(self.nblk) {
                *b = Block { row: k, rows, foot: fi, last: last.unwrap_or(0), len: m };
                self.nblk += 1;
            }
            k += rows;
        }
        self.k = k;
        self.nle[..nv].copy_from_slice(&data.nle[..nv]);
        self.tf.factor(&data.m)?;
        for i in 0..nv {
            self.dinv[i] = 1.0 / self.tf.d(i);
        }
        let blocks = &self.blocks[..self.nblk];
        // Y = J L⁻¹, the rows of a foot together along its chain
        for bl in blocks {
            let y = &mut self.y[bl.row..bl.row + bl.rows];
            match y {
                [y0, y1, y2] => self.tf.solve_lt_chain3(bl.last, [&mut y0[..bl.len], &mut y1[..bl.len], &mut y2[..bl.len]]),
                _ => {
                    for yr in y {
                        self.tf.solve_lt_chain(bl.last, &mut yr[..bl.len]);
                    }
                }
            }
        }
        // the Delassus matrix Y D⁻¹ Yᵀ (lower triangle), block by block over
        // the dofs that move both feet (a prefix of both chains)
        let mut dc = [0.0; NV];
        for (ia, ba) in blocks.iter().enumerate() {
            let ch = self.tf.chain(ba.last).get(..ba.len).unwrap_or(&[]);
            for (x, &c) in dc.iter_mut().zip(ch) {
                *x = self.dinv[c];
            }
            for bb in &blocks[..=ia] {
                let n = self.common[ba.foot * self.nfeet + bb.foot];
                let ya = &self.y[ba.row..ba.row + ba.rows];
                let yb = &self.y[bb.row..bb.row + bb.rows];
                match (ya, yb) {
                    ([a0, a1, a2], [b0, b1, b2]) => {
                        let s = delassus_block3([&a0[..n], &a1[..n], &a2[..n]], [&b0[..n], &b1[..n], &b2[..n]], &dc[..n]);
                        for (i, si) in s.iter().enumerate() {
                            self.del[ba.row + i][bb.row..bb.row + 3].copy_from_slice(si);
                        }
                    }
                    _ => {
                        for (i, yr) in ya.iter().enumerate() {
                            for (j, yc) in yb.iter().enumerate() {
                                let mut s = 0.0;
                                for ((a, b), di) in yr[..n].iter().zip(&yc[..n]).zip(&dc[..n]) {
                                    s += a * b * di;
                                }
                                self.del[ba.row + i][bb.row + j] = s;
                            }
                        }
                    }
                }
            }
        }
        cholesky_lower(&mut self.del, k)?;
        self.key.extend_from_slice(q);
        self.key.extend_from_slice(v);
        self.key_modes.extend(modes.iter().map(|m| (m.mode, m.anchor)));
        Ok(())
    }

    /// The accelerations (into `ddq`, length nv) and the multipliers (into
    /// [`HeldContacts::lambda`]) of the prepared state for the torques `tau`.
    ///
    /// With `M⁻¹ = L⁻¹ D⁻¹ L⁻ᵀ` and `Y = J L⁻¹`: `w = D⁻¹ L⁻ᵀ (τ − nle)`,
    /// `J q̈₀ = Y w`, `q̈ = L⁻¹ (w + D⁻¹ Yᵀ λ)`.
    pub fn solve(&mut self, tau: &[f64], ddq: &mut [f64]) {
        let nv = ddq.len().min(NV);
        let k = self.k;
        for ((x, t), n) in ddq.iter_mut().zip(tau).zip(&self.nle) {
            *x = t - n;
        }
        self.tf.solve_lt(ddq);
        for (x, di) in ddq.iter_mut().zip(&self.dinv) {
            *x *= di;
        }
        let blocks = &self.blocks[..self.nblk];
        // J q̈₀ = Y w, per foot along its chain
        let mut b = [0.0; NC];
        for bl in blocks {
            let ch = self.tf.chain(bl.last).get(..bl.len).unwrap_or(&[]);
            let ys = &self.y[bl.row..bl.row + bl.rows];
            let bs = &mut b[bl.row..bl.row + bl.rows];
            let rhs = &self.base_rhs[bl.row..bl.row + bl.rows];
            match (ys, &mut *bs) {
                ([y0, y1, y2], [b0, b1, b2]) => {
                    let (mut s0, mut s1, mut s2) = (0.0, 0.0, 0.0);
                    for (((a0, a1), a2), &c) in y0.iter().zip(y1).zip(y2).zip(ch) {
                        let w = ddq[c];
                        s0 += a0 * w;
                        s1 += a1 * w;
                        s2 += a2 * w;
                    }
                    *b0 = rhs[0] - s0;
                    *b1 = rhs[1] - s1;
                    *b2 = rhs[2] - s2;
                }
                _ => {
                    for ((yr, br), r) in ys.iter().zip(bs.iter_mut()).zip(rhs) {
                        let mut s = 0.0;
                        for (y, &c) in yr.iter().zip(ch) {
                            s += y * ddq[c];
                        }
                        *br = r - s;
                    }
                }
            }
        }
        cholesky_solve(&self.del, k, &mut b[..k]);
        // Yᵀ λ
        let mut z = [0.0; NV];
        for bl in blocks {
            let ch = self.tf.chain(bl.last).get(..bl.len).unwrap_or(&[]);
            let ys = &self.y[bl.row..bl.row + bl.rows];
            let ls = &b[bl.row..bl.row + bl.rows];
            match (ys, ls) {
                ([y0, y1, y2], [l0, l1, l2]) => {
                    for (((a0, a1), a2), &c) in y0.iter().zip(y1).zip(y2).zip(ch) {
                        let mut t = z[c];
                        t += a0 * l0;
                        t += a1 * l1;
                        t += a2 * l2;
                        z[c] = t;
                    }
                }
                _ => {
                    for (yr, l) in ys.iter().zip(ls) {
                        for (y, &c) in yr.iter().zip(ch) {
                            z[c] += y * l;
                        }
                    }
                }
            }
        }
        for ((x, zi), di) in ddq.iter_mut().zip(&z[..nv]).zip(&self.dinv) {
            *x += zi * di;
        }
        self.tf.solve_l(ddq);
        self.lambda = b;
    }
}

/// The rows of one foot in contact.
#[derive(Clone, Copy, Debug, Default)]
struct Block {
    /// First row and number of rows.
    row: usize,
    rows: usize,
    foot: usize,
    /// The last dof of the foot's chain and the chain's length.
    last: usize,
    len: usize,
}

/// The 3×3 block `Σ_p a_i[p] b_j[p] d[p]` of the Delassus matrix for two
/// point feet (`a_i`, `b_j`, `d` of one length: the common dofs).
#[inline]
fn delassus_block3(a: [&[f64]; 3], b: [&[f64]; 3], d: &[f64]) -> [[f64; 3]; 3] {
    let mut s = [[0.0; 3]; 3];
    let n = d.len().min(a[0].len()).min(a[1].len()).min(a[2].len()).min(b[0].len()).min(b[1].len()).min(b[2].len());
    for p in 0..n {
        let dp = d[p];
        let (x, y) = ([a[0][p], a[1][p], a[2][p]], [b[0][p], b[1][p], b[2][p]]);
        for (si, xi) in s.iter_mut().zip(x) {
            for (sij, yj) in si.iter_mut().zip(y) {
                *sij += xi * yj * dp;
            }
        }
    }
    s
}

/// The Cholesky factor `L` (`a = L Lᵀ`) of the leading `n×n` block of the SPD
/// matrix `a`, in place, from its lower triangle only (the firmware's
/// [`strider_firmware::dynamics::linalg::cholesky`], the same arithmetic on
/// row slices). [`ModelError::Singular`] for a pivot below `64 ε` times the
/// largest diagonal entry.
fn cholesky_lower<const N: usize>(a: &mut [[f64; N]; N], n: usize) -> Result<(), ModelError> {
    if n > N {
        return Err(ModelError::TooManyContacts);
    }
    let scale = (0..n).fold(0.0f64, |s, j| s.max(a[j][j].abs()));
    let tiny = scale * f64::EPSILON * 64.0;
    for j in 0..n {
        let (above, below) = a.split_at_mut(j + 1);
        let rj = &mut above[j];
        let mut d = rj[j];
        for x in &rj[..j] {
            d -= x * x;
        }
        if !(d > tiny) || !d.is_finite() {
            return Err(ModelError::Singular);
        }
        let l = d.sqrt();
        rj[j] = l;
        let inv = 1.0 / l;
        for ri in below[..n - j - 1].iter_mut() {
            let mut s = ri[j];
            for (x, y) in ri[..j].iter().zip(&rj[..j]) {
                s -= x * y;
            }
            ri[j] = s * inv;
        }
    }
    Ok(())
}


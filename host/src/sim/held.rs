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
//! ([`TreeFactor`]), `Yᵀ = L⁻ᵀ Jᵀ`, `Z = Y D⁻¹` and the Cholesky factor of
//! the Delassus matrix `J M⁻¹ Jᵀ = Z Yᵀ`, and the kinematics of every foot. A foot's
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
//! When the tree is a floating base with legs and every foot in contact sits
//! on a leg, [`HeldContacts::prepare`] instead reduces the system onto the
//! base ([`BaseSchur`]: per-leg 3×3 factors and one 6×6, from the terms of
//! [`dynamics_terms_without_root_rows`]) and keeps the sparse factor as the
//! fallback when a leg's rows are dependent on its own dofs.
//!
//! A sampled controller changes the torques at a state the integrator has
//! just evaluated (the end of a step), so the simulator reuses the prepared
//! state there ([`HeldContacts::prepared_for`]).
#![allow(clippy::needless_range_loop)]

use super::base_schur::BaseSchur;
use super::config::Baumgarte;
use super::contact_mode::{ContactMode, ContactState, Foot};
use super::error::SimError;
use super::mode_dynamics::{FootKin, NC};
use super::tree_factor::TreeFactor;
use super::unrolled::{cholesky_lower, cholesky_solve, len, with_len};
use strider_firmware::dynamics::{dynamics_terms, dynamics_terms_without_root_rows, gravity_acceleration, ContactKind};
use strider_firmware::model::{Data, Model, ModelError};
use strider_firmware::spatial::{Mat3, Se3, Vec3};

/// The most rows of one foot (a flat foot's wrench).
const R_MAX: usize = 6;
/// The most feet in contact: every foot has at least 3 rows.
const NBLK: usize = NC / 3;

/// One foot's rows of a matrix on its chain of dofs, by chain position:
/// `[p][r]` is row `r` at the dof `chain[p]` (rows past the foot's count
/// unused). A foot's rows stored column by column make every update along
/// the chain a short vector operation across its rows.
type ChainRows<const NV: usize> = [[f64; R_MAX]; NV];

/// The prepared held-contact system of one state and contact mode.
///
/// The rows of one foot are nonzero only on the chain of dofs that move it
/// ([`TreeFactor::chain`]); its rows of `J`, `Y` and `Z` are kept compact
/// along that chain ([`ChainRows`]: entry `p` at the dof of depth `p`), and
/// two feet's chains share a prefix (the base dofs of a legged robot), over
/// which their Delassus entries run. The short loops along a chain run with
/// their length a constant ([`with_len!`]).
#[derive(Clone, Debug)]
pub struct HeldContacts<const NV: usize> {
    tf: TreeFactor<NV>,
    /// Per foot: the last dof of its body (its chain), `None` if the body has
    /// no dofs.
    last: Vec<Option<usize>>,
    /// Per foot: whether its frame is a pure translation of its body's.
    translated: Vec<bool>,
    /// Per pair of feet (`a · nfeet + b`): the length of the common prefix of
    /// their chains (the dofs that move both).
    common: Vec<usize>,
    nfeet: usize,
    /// Constraint rows of the prepared state.
    k: usize,
    /// The rows of each foot in contact, in row order.
    blocks: [Block; NBLK],
    nblk: usize,
    /// Per block: its rows of `J`, then of `Y = J L⁻¹`, along its chain.
    y: Box<[ChainRows<NV>; NBLK]>,
    /// Per block: its rows of `Z = Y D⁻¹` along its chain.
    z: Box<[ChainRows<NV>; NBLK]>,
    /// Per block: the spatial row `r` (`[lin; ang]`, force-like) of each of
    /// its rows, `J`'s entry at a dof with the world column `s` being `r · s`.
    spatial: Box<[[[f64; 6]; R_MAX]; NBLK]>,
    /// `−γ − k_d J q̇ − k_p e` per row.
    base_rhs: [f64; NC],
    nle: [f64; NV],
    dinv: [f64; NV],
    /// Cholesky factor of the Delassus matrix (lower triangle; the upper one
    /// holds the Delassus blocks of the diagonal, unused).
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
    /// The modes and anchors the rows were built for (two vectors: filling
    /// one of `(mode, anchor)` pairs went through a stack copy whose loads
    /// straddled its stores, a store-forwarding stall per foot).
    key_modes: Vec<ContactMode>,
    key_anchors: Vec<[f64; 3]>,
    /// The system through the floating base ([`BaseSchur`]), used when
    /// `use_schur` and its structure fits the prepared state (`schur_ready`);
    /// the sparse factor and the Delassus matrix otherwise.
    schur: BaseSchur,
    use_schur: bool,
    schur_ready: bool,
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
        let translated = feet
            .iter()
            .map(|f| model.frames.get(f.frame).is_some_and(|fr| fr.placement.rot == Mat3::identity()))
            .collect();
        let foot_bodies: Vec<usize> = feet.iter().map(|f| model.frames.get(f.frame).map(|fr| fr.body).unwrap_or(0)).collect();
        HeldContacts {
            schur: BaseSchur::new(model, &foot_bodies),
            use_schur: true,
            schur_ready: false,
            tf,
            last,
            translated,
            common,
            nfeet: feet.len(),
            k: 0,
            blocks: [Block::default(); NBLK],
            nblk: 0,
            y: Box::new([[[0.0; R_MAX]; NV]; NBLK]),
            z: Box::new([[[0.0; R_MAX]; NV]; NBLK]),
            spatial: Box::new([[[0.0; 6]; R_MAX]; NBLK]),
            base_rhs: [0.0; NC],
            nle: [0.0; NV],
            dinv: [0.0; NV],
            del: Box::new([[0.0; NC]; NC]),
            rot: Vec::new(),
            kin: Vec::new(),
            lambda: [0.0; NC],
            key: Vec::new(),
            key_modes: Vec::new(),
            key_anchors: Vec::new(),
        }
    }

    /// Whether to solve through the floating base ([`BaseSchur`]) when the
    /// structure allows (the default), or always by the sparse factor of `M`
    /// and the Delassus matrix. Forgets the prepared state.
    pub fn set_base_schur(&mut self, on: bool) {
        self.use_schur = on;
        self.invalidate();
    }

    /// Whether the prepared state is solved through the floating base.
    pub fn solves_through_base(&self) -> bool {
        self.schur_ready
    }

    /// Forget the prepared state.
    pub fn invalidate(&mut self) {
        self.key.clear();
        self.key_modes.clear();
        self.key_anchors.clear();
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
            && self.key_anchors.len() == modes.len()
            && self.key_modes.iter().zip(&self.key_anchors).zip(modes).all(|((k, a), m)| *k == m.mode && *a == m.anchor)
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
        // through the base, the root's rows of M are not needed
        let through_base = self.use_schur && self.schur.fits(feet, modes);
        if through_base {
            dynamics_terms_without_root_rows(model, data, q, v)?;
        } else {
            dynamics_terms(model, data, q, v)?;
        }
        // through the base, the base columns of J are its spatial rows
        let nb = model.bodies.first().map(|b| b.nv()).unwrap_or(0);
        let k = self.foot_rows(model, data, feet, modes, baumgarte, if through_base { nb } else { 0 })?;
        self.k = k;
        self.nle[..nv].copy_from_slice(&data.nle[..nv]);
        self.schur_ready = through_base && self.prepare_schur(model, data).is_ok();
        if !self.schur_ready {
            if through_base {
                dynamics_terms(model, data, q, v)?;
                self.foot_rows(model, data, feet, modes, baumgarte, 0)?;
            }
            self.tf.factor(&data.m)?;
            for i in 0..nv {
                self.dinv[i] = 1.0 / self.tf.d(i);
            }
            self.delassus();
            cholesky_lower(&mut self.del, k)?;
        }
        self.key.extend_from_slice(q);
        self.key.extend_from_slice(v);
        self.key_modes.extend(modes.iter().map(|m| m.mode));
        self.key_anchors.extend(modes.iter().map(|m| m.anchor));
        Ok(())
    }

    /// The kinematics of every foot ([`HeldContacts::kin`],
    /// [`HeldContacts::rot`]) and, for each foot in contact, its spatial rows
    /// (into `spatial`), its rows of `J` along its chain from the position
    /// `from` on (into `y`), `−γ − k_d J q̇ − k_p e` and its block;
    /// returns the number of rows. Reads the world-frame terms of
    /// [`dynamics_terms`] in `data`.
    #[inline(never)]
    fn foot_rows<const NB: usize>(
        &mut self,
        model: &Model<f64, NB, NV>,
        data: &Data<f64, NB, NV>,
        feet: &[Foot],
        modes: &[ContactState],
        baumgarte: Option<Baumgarte>,
        from: usize,
    ) -> Result<usize, SimError> {
        let g = gravity_acceleration(model);
        let (kp, kd) = baumgarte.map(|b| (b.kp, b.kd)).unwrap_or((0.0, 0.0));
        self.kin.clear();
        self.rot.clear();
        let mut k = 0;
        self.nblk = 0;
        for (fi, f) in feet.iter().enumerate() {
            let fr = model.frames.get(f.frame).ok_or(ModelError::NoSuchFrame)?;
            let body = fr.body;
            let ob = &data.o_m_i[body];
            let om = if self.translated.get(fi).copied().unwrap_or(false) {
                Se3::new(ob.rot, ob.act_point(fr.placement.trans))
            } else {
                ob.compose(&fr.placement)
            };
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
            let nblk = self.nblk;
            if k + rows > NC || nblk >= NBLK {
                return Err(SimError::Model(ModelError::TooManyContacts));
            }
            let last = self.last[fi];
            let ch = last.map(|l| self.tf.chain(l)).unwrap_or(&[]);
            let m = ch.len();
            // the acceleration at q̈ = 0, gravity excluded (world frame)
            let oa = data.oa[body] - g;
            let e = p - Vec3::from_array(st.anchor);
            // γ, J q̇ (the foot's velocity, which J's rows applied to v give)
            // and the position error; J q̈ = −γ − kd J v − kp e
            let yk = &mut self.y[nblk];
            let sp = &mut self.spatial[nblk];
            // the chain past `from` (the positions of the rows to fill)
            let from = from.min(m);
            let (y_rows, cols) = (&mut yk[from..m], &ch[from..]);
            match f.kind {
                ContactKind::Point => {
                    // r = [e; p × e] for the world axes e
                    sp[0] = [1.0, 0.0, 0.0, 0.0, p.z, -p.y];
                    sp[1] = [0.0, 1.0, 0.0, -p.z, 0.0, p.x];
                    sp[2] = [0.0, 0.0, 1.0, p.y, -p.x, 0.0];
                    // world-aligned rows at the foot point
                    for (yp, &col) in y_rows.iter_mut().zip(cols) {
                        let s = data.o_s[col];
                        let l = s.lin + s.ang.cross(p);
                        yp[..3].copy_from_slice(&l.to_array());
                    }
                    // classical acceleration of the foot point
                    let a = oa.lin + oa.ang.cross(p) + ov.ang.cross(vp);
                    let r = -a - vp.scale(kd) - e.scale(kp);
                    if let Some(b) = self.base_rhs.get_mut(k..k + 3) {
                        b.copy_from_slice(&r.to_array());
                    }
                }
                ContactKind::Flat => {
                    let mut err = [0.0; 6];
                    // rows in the sole's axes: [linear; angular] at its origin
                    let r = om.rot;
                    for k in 0..3 {
                        // r = [a; p × a] and [0; a] for the sole's axes a
                        let a = r.col(k);
                        let pa = p.cross(a);
                        sp[k] = [a.x, a.y, a.z, pa.x, pa.y, pa.z];
                        sp[k + 3] = [0.0, 0.0, 0.0, a.x, a.y, a.z];
                    }
                    for (yp, &col) in y_rows.iter_mut().zip(cols) {
                        let s = data.o_s[col];
                        let l = r.tr_mul_vec(s.lin + s.ang.cross(p));
                        let w = r.tr_mul_vec(s.ang);
                        *yp = [l.x, l.y, l.z, w.x, w.y, w.z];
                    }
                    let al = r.tr_mul_vec(oa.lin + oa.ang.cross(p));
                    let aw = r.tr_mul_vec(oa.ang);
                    let gamma = [al.x, al.y, al.z, aw.x, aw.y, aw.z];
                    let (vl, vw) = (r.tr_mul_vec(vp), r.tr_mul_vec(ov.ang));
                    let jv = [vl.x, vl.y, vl.z, vw.x, vw.y, vw.z];
                    err[..3].copy_from_slice(&r.tr_mul_vec(e).to_array());
                    for d in 0..rows {
                        self.base_rhs[k + d] = -gamma[d] - kd * jv[d] - kp * err[d];
                    }
                }
            }
            self.blocks[nblk] = Block { row: k, rows, foot: fi, last: last.unwrap_or(0), len: m };
            self.nblk += 1;
            k += rows;
        }
        Ok(k)
    }

    /// The system through the floating base from the rows of `J` (in `y`
    /// and `spatial`) and the terms of [`dynamics_terms_without_root_rows`];
    /// fails when its structure does not fit.
    fn prepare_schur<const NB: usize>(
        &mut self,
        model: &Model<f64, NB, NV>,
        data: &Data<f64, NB, NV>,
    ) -> Result<(), super::base_schur::Unsupported> {
        self.schur.clear_rows();
        for ((bl, y), sp) in self.blocks[..self.nblk].iter().zip(self.y.iter()).zip(self.spatial.iter()) {
            let chain = if bl.len == 0 { &[][..] } else { self.tf.chain(bl.last) };
            self.schur.add_rows(bl.foot, bl.row, &sp[..bl.rows], chain, &y[..bl.len])?;
        }
        let nb = model.bodies.first().map(|b| b.nv()).unwrap_or(0);
        self.schur.prepare(&data.m, &data.f_crb, &data.ycrb[0], &data.o_s[..nb])
    }

    /// `Y = J L⁻¹` (in place of `J`), `Z = Y D⁻¹` and the lower triangle of
    /// the Delassus matrix `Z Yᵀ` (into `del`), block by block over the dofs
    /// that move both feet (a prefix of both chains). Not inlined, as
    /// [`HeldContacts::foot_rows`]: `prepare`'s code stays small and its
    /// profile readable.
    #[inline(never)]
    fn delassus(&mut self) {
        let blocks = &self.blocks[..self.nblk];
        let h = self.tf.factor_rows();
        // Y = J L⁻¹ and Z = Y D⁻¹, the rows of a foot together along its chain
        for (bl, (y, z)) in blocks.iter().zip(self.y.iter_mut().zip(self.z.iter_mut())) {
            let Some(ck) = self.tf.chain_array(bl.last) else { continue };
            let n = bl.len;
            match bl.rows {
                3 => with_len!(n, N => lt_chain::<3, N, NV>(h, ck, y, &self.dinv, z, n),
                    _ => lt_chain::<3, 0, NV>(h, ck, y, &self.dinv, z, n)),
                _ => with_len!(n, N => lt_chain::<R_MAX, N, NV>(h, ck, y, &self.dinv, z, n),
                    _ => lt_chain::<R_MAX, 0, NV>(h, ck, y, &self.dinv, z, n)),
            }
        }
        // the Delassus matrix Z Yᵀ = Y D⁻¹ Yᵀ (lower triangle), block by
        // block over the dofs that move both feet (a prefix of both chains)
        for (ia, ba) in blocks.iter().enumerate() {
            for (ib, bb) in blocks[..=ia].iter().enumerate() {
                let n = self.common[ba.foot * self.nfeet + bb.foot].min(ba.len).min(bb.len);
                let (za, yb) = (&self.z[ia], &self.y[ib]);
                let s = match (ba.rows, bb.rows) {
                    (3, 3) => with_len!(n, N => delassus_block::<3, 3, N, NV>(za, yb, n),
                        _ => delassus_block::<3, 3, 0, NV>(za, yb, n)),
                    _ => delassus_block::<R_MAX, R_MAX, 0, NV>(za, yb, n),
                };
                for (i, si) in s.iter().enumerate().take(ba.rows) {
                    if let Some(d) = self.del.get_mut(ba.row + i).and_then(|r| r.get_mut(bb.row..bb.row + bb.rows)) {
                        d.copy_from_slice(&si[..bb.rows]);
                    }
                }
            }
        }
    }

    /// The accelerations (into `ddq`, length nv) and the multipliers (into
    /// [`HeldContacts::lambda`]) of the prepared state for the torques `tau`.
    ///
    /// With `M⁻¹ = L⁻¹ D⁻¹ L⁻ᵀ`, `Y = J L⁻¹` and `Z = Y D⁻¹`:
    /// `u = L⁻ᵀ (τ − nle)`, `J q̈₀ = Z u`, `q̈ = L⁻¹ (D⁻¹ u + Zᵀ λ)`.
    pub fn solve(&mut self, tau: &[f64], ddq: &mut [f64]) {
        let nv = ddq.len().min(NV);
        let k = self.k;
        let mut u = [0.0; NV];
        for ((x, t), n) in u.iter_mut().zip(tau).zip(&self.nle[..nv]) {
            *x = t - n;
        }
        if self.schur_ready {
            self.lambda = [0.0; NC];
            self.schur.solve(&u[..nv], &self.base_rhs[..k], &mut self.lambda, ddq);
            return;
        }
        self.tf.solve_lt(&mut u[..nv]);
        let blocks = &self.blocks[..self.nblk];
        // J q̈₀ = Z u, per foot along its chain
        let mut b = [0.0; NC];
        for (bl, z) in blocks.iter().zip(self.z.iter()) {
            let Some(ck) = self.tf.chain_array(bl.last) else { continue };
            let n = bl.len;
            let s = match bl.rows {
                3 => with_len!(n, N => chain_mul::<3, N, NV>(z, ck, &u, n), _ => chain_mul::<3, 0, NV>(z, ck, &u, n)),
                _ => chain_mul::<R_MAX, 0, NV>(z, ck, &u, n),
            };
            let rhs = &self.base_rhs[bl.row..bl.row + bl.rows];
            for ((bi, r), si) in b[bl.row..bl.row + bl.rows].iter_mut().zip(rhs).zip(&s) {
                *bi = r - si;
            }
        }
        cholesky_solve(&self.del, k, &mut b[..k]);
        // D⁻¹ u + Zᵀ λ
        let mut x = [0.0; NV];
        for ((xi, ui), di) in x.iter_mut().zip(&u[..nv]).zip(&self.dinv) {
            *xi = ui * di;
        }
        for (bl, z) in blocks.iter().zip(self.z.iter()) {
            let Some(ck) = self.tf.chain_array(bl.last) else { continue };
            let n = bl.len;
            let mut l = [0.0; R_MAX];
            l[..bl.rows].copy_from_slice(&b[bl.row..bl.row + bl.rows]);
            match bl.rows {
                3 => with_len!(n, N => chain_tr_mul::<3, N, NV>(z, ck, &l, &mut x, n),
                    _ => chain_tr_mul::<3, 0, NV>(z, ck, &l, &mut x, n)),
                _ => chain_tr_mul::<R_MAX, 0, NV>(z, ck, &l, &mut x, n),
            }
        }
        self.tf.solve_l(&mut x[..nv]);
        ddq[..nv].copy_from_slice(&x[..nv]);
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

/// `y ← L⁻ᵀ y` for the first `R` rows `y` of one foot given along its chain
/// `ck` of length `n` (the rows' nonzeros lie on it, and stay there), with
/// `h` the rows of the factor ([`TreeFactor::factor_rows`]); then
/// `z = y D⁻¹` along the chain.
#[inline(always)]
fn lt_chain<const R: usize, const N: usize, const NV: usize>(
    h: &[[f64; NV]; NV],
    ck: &[usize; NV],
    y: &mut ChainRows<NV>,
    dinv: &[f64; NV],
    z: &mut ChainRows<NV>,
    n: usize,
) {
    let n = len::<N, NV>(n);
    for q in (1..n).rev() {
        let a = y[q];
        // the entries of L's row ck[q] at its ancestors, which are ck[..q]
        let hq = &h[ck[q].min(NV - 1)];
        for p in 0..q {
            let l = hq[p];
            for r in 0..R {
                y[p][r] -= l * a[r];
            }
        }
    }
    for p in 0..n {
        let d = dinv[ck[p].min(NV - 1)];
        for r in 0..R {
            z[p][r] = y[p][r] * d;
        }
    }
}

/// The `RA × RB` block `Σ_{p<n} za[p][i] yb[p][j]` of the Delassus matrix
/// for two feet (`n` the dofs that move both).
#[inline(always)]
fn delassus_block<const RA: usize, const RB: usize, const N: usize, const NV: usize>(
    za: &ChainRows<NV>,
    yb: &ChainRows<NV>,
    n: usize,
) -> [[f64; R_MAX]; R_MAX] {
    let mut s = [[0.0; R_MAX]; R_MAX];
    for p in 0..len::<N, NV>(n) {
        let (a, b) = (&za[p], &yb[p]);
        for i in 0..RA.min(R_MAX) {
            for j in 0..RB.min(R_MAX) {
                s[i][j] += a[i] * b[j];
            }
        }
    }
    s
}

/// `Σ_{p<n} z[p][r] u[ck[p]]` for the first `R` rows `z` of one foot along
/// its chain `ck`.
#[inline(always)]
fn chain_mul<const R: usize, const N: usize, const NV: usize>(
    z: &ChainRows<NV>,
    ck: &[usize; NV],
    u: &[f64; NV],
    n: usize,
) -> [f64; R_MAX] {
    let mut s = [0.0; R_MAX];
    for p in 0..len::<N, NV>(n) {
        let w = u[ck[p].min(NV - 1)];
        for r in 0..R.min(R_MAX) {
            s[r] += z[p][r] * w;
        }
    }
    s
}

/// `x[ck[p]] += Σ_r z[p][r] l[r]` for `p < n`: the transpose of [`chain_mul`].
#[inline(always)]
fn chain_tr_mul<const R: usize, const N: usize, const NV: usize>(
    z: &ChainRows<NV>,
    ck: &[usize; NV],
    l: &[f64; R_MAX],
    x: &mut [f64; NV],
    n: usize,
) {
    for p in 0..len::<N, NV>(n) {
        let mut t = 0.0;
        for r in 0..R.min(R_MAX) {
            t += z[p][r] * l[r];
        }
        x[ck[p].min(NV - 1)] += t;
    }
}

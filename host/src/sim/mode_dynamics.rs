//! The continuous dynamics of the tree in one contact mode: the right-hand
//! side `ẋ = f(t, x)` with `x = [q; v]` that the integrators see, the contact
//! forces (eq. 1, with Coulomb friction for sliding feet) and the impact map
//! (eq. 7).
//!
//! While every foot on the ground sticks, [`HeldContacts`] gives the forces
//! and accelerations (the equations of the firmware's [`constrained_dynamics`],
//! tested against it, from one kinematics pass and the sparse factor of `M`),
//! corrected by the Baumgarte term. Sliding feet, and
//! contacts with dependent rows (a planar model: the out-of-plane rows of
//! its contact jacobian are zero), go through [`Plant::general_contact`]:
//! rows whose jacobian is zero are dropped, a sliding foot keeps only its
//! normal row with the generalized force `(n − μ d)ᵀ J λ_n`, and the small
//! unsymmetric system is solved by LU.
#![allow(clippy::needless_range_loop)]

use super::config::SimConfig;
use super::contact_mode::{ContactMode, ContactState, Foot};
use super::controller::{ActuatorFn, Controller};
use super::error::SimError;
use super::held::HeldContacts;
use super::integrator::Ode;
use super::terrain::Terrain;
use nalgebra::{DMatrix, DVector};
use strider_firmware::dynamics::linalg::cholesky_solve;
use strider_firmware::dynamics::{
    aba, compute_joint_jacobians, constrained_dynamics, forward_kinematics, frame_drift, frame_jacobian, frame_placement,
    impulse_dynamics, minv, nonlinear_effects, Contact, ContactData, ContactKind, ReferenceFrame,
};
use strider_firmware::model::{Data, Joint, Model, ModelError, NO_PARENT};
use strider_firmware::scalar::Real;
use strider_firmware::spatial::{Mat3, Vec3};

/// Contact rows capacity: 8 point feet or 4 flat feet.
pub const NC: usize = 24;

/// Kinematics of one foot (world axes).
#[derive(Clone, Copy, Debug, Default)]
pub struct FootKin {
    /// Position of the frame origin (m).
    pub p: [f64; 3],
    /// Linear velocity of the frame origin (m/s).
    pub v: [f64; 3],
    /// Rotation of the frame (columns: its axes in world).
    pub rot: [[f64; 3]; 3],
}

/// Everything the right-hand side needs besides the state.
pub struct Plant<const NB: usize, const NV: usize> {
    /// The robot.
    pub model: Model<f64, NB, NV>,
    /// Workspace of the algorithms.
    pub data: Box<Data<f64, NB, NV>>,
    /// Workspace of the contact algorithms.
    pub cd: Box<ContactData<f64, NC, NV>>,
    /// The feet.
    pub feet: Vec<Foot>,
    /// The mode and last force of each foot.
    pub modes: Vec<ContactState>,
    /// The ground.
    pub terrain: Box<dyn Terrain>,
    /// The controller.
    pub controller: Box<dyn Controller>,
    /// Optional actuator model after the effort limits.
    pub actuator: Option<ActuatorFn>,
    /// The settings.
    pub cfg: SimConfig,
    /// Torques held by a sampled controller (`None`: call it every evaluation).
    pub held_tau: Option<Vec<f64>>,
    /// Whether each velocity index is actuated.
    pub actuated: Vec<bool>,
    /// Effort limit of each velocity index.
    pub effort: Vec<f64>,
    /// The accelerations of the last evaluation.
    pub last_ddq: Vec<f64>,
    /// The applied torques of the last evaluation.
    pub last_tau: Vec<f64>,
    /// The time of the last evaluation.
    pub last_t: f64,
    qn: Vec<f64>,
    /// The held-contact system of the last state evaluated with every foot
    /// on the ground sticking.
    held: Box<HeldContacts<NV>>,
}

fn mat_rows(m: &Mat3<f64>) -> [[f64; 3]; 3] {
    m.m
}

fn dot3(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

impl<const NB: usize, const NV: usize> Plant<NB, NV> {
    /// A plant; `actuated`/`effort` from the model.
    pub fn new(model: Model<f64, NB, NV>, feet: Vec<Foot>, cfg: SimConfig) -> Self {
        let nv = model.nv();
        let (actuated, effort) = super::actuation(&model);
        let nf = feet.len();
        let held = Box::new(HeldContacts::new(&model, &feet));
        Plant {
            data: Box::default(),
            cd: Box::default(),
            modes: vec![ContactState::free(); nf],
            feet,
            terrain: Box::new(super::terrain::Flat::level()),
            controller: Box::new(super::controller::ZeroTorque),
            actuator: None,
            cfg,
            held_tau: None,
            actuated,
            effort,
            last_ddq: vec![0.0; nv],
            last_tau: vec![0.0; nv],
            last_t: 0.0,
            qn: vec![0.0; model.nq()],
            held,
            model,
        }
    }

    /// The commanded torques at `(t, q, v)` after the limits: zero on
    /// unactuated dofs, clamped to the effort limits, then the actuator model.
    pub fn torques(&mut self, t: f64, q: &[f64], v: &[f64], out: &mut [f64]) -> Result<(), SimError> {
        out.iter_mut().for_each(|x| *x = 0.0);
        self.controller.torques(t, q, v, &self.modes, out);
        self.limit(v, out);
        super::error::check_finite("tau", out)
    }

    /// Apply actuation and effort limits to `tau` in place.
    pub fn limit(&mut self, v: &[f64], tau: &mut [f64]) {
        for (i, x) in tau.iter_mut().enumerate() {
            if !self.actuated[i] {
                *x = 0.0;
            } else {
                let e = self.effort[i];
                *x = x.clamp(-e, e);
            }
        }
        if let Some(a) = self.actuator.as_mut() {
            a(v, tau);
        }
    }

    /// Ground height under a point, with the NaN check.
    pub fn ground(&self, x: f64, y: f64) -> Result<f64, SimError> {
        let h = self.terrain.height(x, y);
        if h.is_nan() || h == f64::INFINITY {
            return Err(SimError::TerrainNotFinite { x, y });
        }
        Ok(h)
    }

    /// Normalized copy of the configuration part of `x` in `self.qn`.
    fn normalized_q(&mut self, q: &[f64]) -> Result<(), SimError> {
        self.qn.copy_from_slice(q);
        self.model.normalize(&mut self.qn)?;
        Ok(())
    }

    /// Forward kinematics at `(q, v)` and the kinematics of every foot.
    pub fn foot_kinematics(&mut self, q: &[f64], v: &[f64], out: &mut Vec<FootKin>) -> Result<(), SimError> {
        self.normalized_q(q)?;
        if self.held.kinematics_for(&self.qn, v) {
            out.clone_from(&self.held.kin);
            return Ok(());
        }
        forward_kinematics(&self.model, &mut self.data, &self.qn, Some(v), None)?;
        out.clear();
        for f in &self.feet {
            let m = frame_placement(&self.model, &self.data, f.frame)?;
            let fr = &self.model.frames[f.frame];
            let bv = &self.data.v[fr.body];
            // velocity of the frame origin in world axes
            let pl = fr.placement.trans;
            let lin_body = bv.lin + bv.ang.cross(pl);
            let vw = self.data.o_m_i[fr.body].rot.mul_vec(lin_body);
            out.push(FootKin { p: m.trans.to_array(), v: vw.to_array(), rot: mat_rows(&m.rot) });
        }
        Ok(())
    }

    /// Accelerations (`last_ddq`) and contact forces (into `modes[*].force`)
    /// at the normalized configuration `qn` (in `self.qn`), `v`, `tau`.
    fn accelerations(&mut self, t: f64, v: &[f64], tau: &[f64]) -> Result<(), SimError> {
        let nv = self.model.nv();
        let active = self.modes.iter().filter(|m| m.in_contact()).count();
        let q = core::mem::take(&mut self.qn);
        let r = (|| {
            if active == 0 {
                aba(&self.model, &mut self.data, &q, v, tau)?;
                self.last_ddq.copy_from_slice(&self.data.ddq[..nv]);
                return Ok(());
            }
            if self.modes.iter().all(|m| m.mode != ContactMode::Slip) {
                match self.stick_fast(&q, v, tau) {
                    Ok(()) => return Ok(()),
                    Err(SimError::Model(ModelError::Singular)) => {}
                    Err(e) => return Err(e),
                }
            }
            self.general_contact(t, &q, v, tau)
        })();
        self.qn = q;
        r
    }

    /// All feet on the ground stick: eq. 1 with the Baumgarte term, by
    /// [`HeldContacts`] (one kinematics pass, the sparse `Lᵀ D L` factor of
    /// `M` and the Delassus matrix; the same equations as
    /// [`constrained_dynamics`], tested against it). The factorization is
    /// kept and reused while the state and the modes stay the same (a
    /// sampled controller's new torques at the end of a step).
    fn stick_fast(&mut self, q: &[f64], v: &[f64], tau: &[f64]) -> Result<(), SimError> {
        let nv = self.model.nv();
        if !self.held.prepared_for(q, v, &self.modes) {
            self.held.prepare(&self.model, &mut self.data, &self.feet, &self.modes, q, v, self.cfg.baumgarte)?;
        }
        self.held.solve(tau, &mut self.last_ddq[..nv]);
        let l = &self.held.lambda;
        let mut r = 0;
        for (fi, f) in self.feet.iter().enumerate() {
            let st = &mut self.modes[fi];
            if !st.in_contact() {
                st.force = [0.0; 3];
                st.moment = [0.0; 3];
                continue;
            }
            match f.kind {
                ContactKind::Point => {
                    st.force = [l[r], l[r + 1], l[r + 2]];
                    st.moment = [0.0; 3];
                }
                ContactKind::Flat => {
                    let rm = self.held.rot.get(fi).copied().unwrap_or(Mat3::identity());
                    st.force = rm.mul_vec(Vec3::new(l[r], l[r + 1], l[r + 2])).to_array();
                    st.moment = rm.mul_vec(Vec3::new(l[r + 3], l[r + 4], l[r + 5])).to_array();
                }
            }
            r += f.kind.rows();
        }
        Ok(())
    }

    /// The firmware's [`constrained_dynamics`] for the feet that stick, with
    /// the Baumgarte term: the reference the fast path is tested against.
    pub fn stick_reference(&mut self, q: &[f64], v: &[f64], tau: &[f64]) -> Result<(Vec<f64>, Vec<[f64; 3]>), SimError> {
        let nv = self.model.nv();
        let mut qn = q.to_vec();
        self.model.normalize(&mut qn)?;
        let mut contacts = Vec::new();
        for (f, m) in self.feet.iter().zip(&self.modes) {
            if m.in_contact() {
                contacts.push(Contact { frame: f.frame, kind: f.kind });
            }
        }
        constrained_dynamics(&self.model, &mut self.data, &mut self.cd, &contacts, &qn, v, tau)?;
        let k = self.cd.rows;
        let mut corr = [0.0; NC];
        if let Some(b) = self.cfg.baumgarte {
            let mut r = 0;
            for (fi, f) in self.feet.iter().enumerate() {
                if !self.modes[fi].in_contact() {
                    continue;
                }
                let m = frame_placement(&self.model, &self.data, f.frame)?;
                let e = m.trans - Vec3::from_array(self.modes[fi].anchor);
                let el = match f.kind {
                    ContactKind::Point => e,
                    ContactKind::Flat => m.rot.tr_mul_vec(e),
                };
                for j in 0..f.kind.rows() {
                    let mut jv = 0.0;
                    for c in 0..nv {
                        jv += self.cd.j[r + j][c] * v[c];
                    }
                    corr[r + j] = -(b.kd * jv + b.kp * if j < 3 { el.get(j) } else { 0.0 });
                }
                r += f.kind.rows();
            }
            cholesky_solve(&self.cd.delassus, k, &mut corr[..k]);
        }
        let mut ddq = vec![0.0; nv];
        for i in 0..nv {
            let mut s = self.cd.ddq[i];
            for j in 0..k {
                s += self.cd.minv_jt[i][j] * corr[j];
            }
            ddq[i] = s;
        }
        let forces = (0..k / 3).map(|p| [0, 1, 2].map(|c| self.cd.lambda[3 * p + c] + corr[3 * p + c])).collect();
        Ok((ddq, forces))
    }

    /// Build the constraint rows of the feet on the ground: for each row the
    /// constraint jacobian `J`, the force direction `W` (`= J` unless the foot
    /// slides), the drift, the stabilization error and the foot/row it came
    /// from. Needs forward kinematics with `v` and the joint jacobians.
    fn rows(&self, v: &[f64], sliding_as_stick: bool) -> Result<Vec<Row<NV>>, SimError> {
        let nv = self.model.nv();
        let mut out = Vec::new();
        let mut jf = [[0.0; NV]; 6];
        for (fi, f) in self.feet.iter().enumerate() {
            let st = &self.modes[fi];
            if !st.in_contact() {
                continue;
            }
            let slide = st.mode == ContactMode::Slip && !sliding_as_stick;
            let m = frame_placement(&self.model, &self.data, f.frame)?;
            let anchor = Vec3::from_array(st.anchor);
            let e = m.trans - anchor;
            match f.kind {
                ContactKind::Point => {
                    frame_jacobian(&self.model, &self.data, f.frame, ReferenceFrame::LocalWorldAligned, &mut jf)?;
                    let d = frame_drift(&self.model, &self.data, f.frame, ReferenceFrame::LocalWorldAligned)?;
                    if !slide {
                        for k in 0..3 {
                            out.push(Row { dir: [0.0; 3], j: jf[k], w: jf[k], gamma: d.lin.get(k), err: e.get(k), foot: fi, comp: k });
                        }
                    } else {
                        let p = m.trans;
                        let n = self.terrain.normal(p.x, p.y);
                        let vel = foot_velocity(&self.model, &self.data, f.frame, &jf, v);
                        let vn = dot3(vel, n);
                        let vt = [vel[0] - vn * n[0], vel[1] - vn * n[1], vel[2] - vn * n[2]];
                        let dir = slide_direction(vt, st.slide_dir, self.cfg.slip_velocity);
                        let mut j = [0.0; NV];
                        let mut w = [0.0; NV];
                        for c in 0..nv {
                            for k in 0..3 {
                                j[c] += n[k] * jf[k][c];
                                w[c] += (n[k] - self.cfg.mu * dir[k]) * jf[k][c];
                            }
                        }
                        let h = p.z - self.ground(p.x, p.y)?;
                        out.push(Row { dir, j, w, gamma: dot3(d.lin.to_array(), n), err: h * n[2], foot: fi, comp: 9 });
                    }
                }
                ContactKind::Flat => {
                    frame_jacobian(&self.model, &self.data, f.frame, ReferenceFrame::Local, &mut jf)?;
                    let d = frame_drift(&self.model, &self.data, f.frame, ReferenceFrame::Local)?;
                    let el = m.rot.tr_mul_vec(e);
                    let errs = [el.x, el.y, el.z, 0.0, 0.0, 0.0];
                    if !slide {
                        for k in 0..6 {
                            out.push(Row { dir: [0.0; 3], j: jf[k], w: jf[k], gamma: d.get(k), err: errs[k], foot: fi, comp: k });
                        }
                    } else {
                        let mut vl = [0.0; 3];
                        for k in 0..2 {
                            for c in 0..nv {
                                vl[k] += jf[k][c] * v[c];
                            }
                        }
                        let ul = m.rot.tr_mul_vec(Vec3::from_array(st.slide_dir)).to_array();
                        let dir = slide_direction([vl[0], vl[1], 0.0], [ul[0], ul[1], 0.0], self.cfg.slip_velocity);
                        let mut w = jf[2];
                        for c in 0..nv {
                            w[c] -= self.cfg.mu * (dir[0] * jf[0][c] + dir[1] * jf[1][c]);
                        }
                        out.push(Row { dir, j: jf[2], w, gamma: d.get(2), err: errs[2], foot: fi, comp: 10 });
                        for k in 3..6 {
                            out.push(Row { dir: [0.0; 3], j: jf[k], w: jf[k], gamma: d.get(k), err: 0.0, foot: fi, comp: k });
                        }
                    }
                }
            }
        }
        // drop rows with a zero jacobian (planar models)
        let scale = out.iter().flat_map(|r| r.j[..nv].iter()).fold(0.0f64, |a, x| a.max(x.abs())).max(1.0);
        out.retain(|r| r.j[..nv].iter().fold(0.0f64, |a, x| a.max(x.abs())) > 1e-12 * scale);
        Ok(out)
    }

    /// The general contact solver (sliding feet, dependent rows).
    fn general_contact(&mut self, t: f64, q: &[f64], v: &[f64], tau: &[f64]) -> Result<(), SimError> {
        let nv = self.model.nv();
        forward_kinematics(&self.model, &mut self.data, q, Some(v), None)?;
        compute_joint_jacobians(&self.model, &mut self.data);
        let rows = self.rows(v, false)?;
        nonlinear_effects(&self.model, &mut self.data, q, v)?;
        minv(&self.model, &mut self.data, q)?;
        let k = rows.len();
        let minv = DMatrix::from_fn(nv, nv, |i, j| self.data.minv[i][j]);
        let jm = DMatrix::from_fn(k, nv, |r, c| rows[r].j[c]);
        let wm = DMatrix::from_fn(k, nv, |r, c| rows[r].w[c]);
        let rhs_tau = DVector::from_fn(nv, |i, _| tau[i] - self.data.nle[i]);
        let vv = DVector::from_column_slice(&v[..nv]);
        let minv_wt = &minv * wm.transpose();
        let a = &jm * &minv_wt;
        let ddq0 = &minv * &rhs_tau;
        let jv = &jm * &vv;
        let (kp, kd) = self.cfg.baumgarte.map(|b| (b.kp, b.kd)).unwrap_or((0.0, 0.0));
        let b = DVector::from_fn(k, |r, _| -(rows[r].gamma + (jm.row(r) * &ddq0)[0]) - kd * jv[r] - kp * rows[r].err);
        let lambda = a.lu().solve(&b).ok_or(SimError::SingularContacts { t })?;
        if lambda.iter().any(|x| !x.is_finite()) {
            return Err(SimError::SingularContacts { t });
        }
        let ddq = ddq0 + &minv_wt * &lambda;
        self.last_ddq.copy_from_slice(ddq.as_slice());
        self.store_forces(&rows, lambda.as_slice())
    }

    /// Per-foot world force and moment from the row multipliers.
    fn store_forces(&mut self, rows: &[Row<NV>], lambda: &[f64]) -> Result<(), SimError> {
        let mut fl = vec![[0.0f64; 6]; self.feet.len()];
        for (r, l) in rows.iter().zip(lambda) {
            let f = &mut fl[r.foot];
            match r.comp {
                k @ 0..=5 => f[k] += l,
                9 => {
                    // sliding point foot: λ_n (n − μ d), world
                    let p = frame_placement(&self.model, &self.data, self.feet[r.foot].frame)?.trans;
                    let n = self.terrain.normal(p.x, p.y);
                    let d = r.dir;
                    for k in 0..3 {
                        f[k] += l * (n[k] - self.cfg.mu * d[k]);
                    }
                }
                _ => {
                    // sliding flat foot: normal row in sole axes
                    f[2] += l;
                    f[0] -= self.cfg.mu * l * r.dir[0];
                    f[1] -= self.cfg.mu * l * r.dir[1];
                }
            }
        }
        for (fi, foot) in self.feet.iter().enumerate() {
            let f = fl[fi];
            let st = &mut self.modes[fi];
            if !st.in_contact() {
                st.force = [0.0; 3];
                st.moment = [0.0; 3];
                continue;
            }
            match foot.kind {
                ContactKind::Point => {
                    st.force = [f[0], f[1], f[2]];
                    st.moment = [0.0; 3];
                }
                ContactKind::Flat => {
                    let rot = frame_placement(&self.model, &self.data, foot.frame)?.rot;
                    st.force = rot.mul_vec(Vec3::new(f[0], f[1], f[2])).to_array();
                    st.moment = rot.mul_vec(Vec3::new(f[3], f[4], f[5])).to_array();
                }
            }
        }
        Ok(())
    }

    /// The inelastic impact (eq. 7) when the feet in `set` (indices) close,
    /// all held as sticking contacts: the velocity after it into `v_after` and
    /// the normal impulse of each foot of the set (N·s).
    pub fn impact(&mut self, t: f64, q: &[f64], v: &[f64], set: &[usize], v_after: &mut [f64]) -> Result<Vec<f64>, SimError> {
        let nv = self.model.nv();
        self.normalized_q(q)?;
        let qn = core::mem::take(&mut self.qn);
        let r = (|| {
            let mut contacts = Vec::new();
            for &i in set {
                contacts.push(Contact { frame: self.feet[i].frame, kind: self.feet[i].kind });
            }
            let mut normal = vec![0.0; set.len()];
            match impulse_dynamics(&self.model, &mut self.data, &mut self.cd, &contacts, &qn, v) {
                Ok(()) => {
                    v_after.copy_from_slice(&self.cd.v_after[..nv]);
                    let mut r = 0;
                    for (s, &i) in set.iter().enumerate() {
                        let l = &self.cd.lambda;
                        normal[s] = match self.feet[i].kind {
                            ContactKind::Point => {
                                let p = frame_placement(&self.model, &self.data, self.feet[i].frame)?.trans;
                                dot3([l[r], l[r + 1], l[r + 2]], self.terrain.normal(p.x, p.y))
                            }
                            ContactKind::Flat => l[r + 2],
                        };
                        r += self.feet[i].kind.rows();
                    }
                    return Ok(normal);
                }
                Err(ModelError::Singular) => {}
                Err(e) => return Err(e.into()),
            }
            // dependent rows: drop zero rows and solve
            let saved: Vec<ContactState> = self.modes.clone();
            for (i, m) in self.modes.iter_mut().enumerate() {
                m.mode = if set.contains(&i) { ContactMode::Stick } else { ContactMode::Free };
            }
            forward_kinematics(&self.model, &mut self.data, &qn, Some(v), None)?;
            compute_joint_jacobians(&self.model, &mut self.data);
            let rows = self.rows(v, true);
            self.modes = saved;
            let rows = rows?;
            minv(&self.model, &mut self.data, &qn)?;
            let k = rows.len();
            let minv = DMatrix::from_fn(nv, nv, |i, j| self.data.minv[i][j]);
            let jm = DMatrix::from_fn(k, nv, |r, c| rows[r].j[c]);
            let minv_jt = &minv * jm.transpose();
            let a = &jm * &minv_jt;
            let vv = DVector::from_column_slice(&v[..nv]);
            let b = -(&jm * &vv);
            let lam = a.lu().solve(&b).ok_or(SimError::SingularContacts { t })?;
            let va = vv + &minv_jt * &lam;
            v_after.copy_from_slice(va.as_slice());
            for (row, l) in rows.iter().zip(lam.iter()) {
                if row.comp == 2 {
                    if let Some(s) = set.iter().position(|&i| i == row.foot) {
                        normal[s] += l;
                    }
                }
            }
            Ok(normal)
        })();
        self.qn = qn;
        r
    }
}

/// One constraint row.
pub(crate) struct Row<const NV: usize> {
    dir: [f64; 3],
    j: [f64; NV],
    w: [f64; NV],
    gamma: f64,
    err: f64,
    foot: usize,
    comp: usize,
}

fn foot_velocity<const NB: usize, const NV: usize>(
    model: &Model<f64, NB, NV>,
    _data: &Data<f64, NB, NV>,
    _frame: usize,
    jf: &[[f64; NV]; 6],
    v: &[f64],
) -> [f64; 3] {
    let mut out = [0.0; 3];
    for k in 0..3 {
        for c in 0..model.nv() {
            out[k] += jf[k][c] * v[c];
        }
    }
    out
}

/// The unit sliding direction: that of the sliding velocity, regularized by
/// the direction `u` the slip started in (used while the velocity is still ~0).
pub fn slide_direction(vt: [f64; 3], u: [f64; 3], eps: f64) -> [f64; 3] {
    let w = [vt[0] + eps * u[0], vt[1] + eps * u[1], vt[2] + eps * u[2]];
    let n = dot3(w, w).sqrt();
    if n > 0.0 {
        [w[0] / n, w[1] / n, w[2] / n]
    } else {
        u
    }
}

impl<const NB: usize, const NV: usize> Ode for Plant<NB, NV> {
    fn dim(&self) -> usize {
        self.model.nq() + self.model.nv()
    }

    fn rhs(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), SimError> {
        let (nq, nv) = (self.model.nq(), self.model.nv());
        let (q, v) = x.split_at(nq);
        if !all_finite(x) {
            return Err(SimError::Diverged { t });
        }
        self.normalized_q(q)?;
        let mut tau = core::mem::take(&mut self.last_tau);
        let r = match &self.held_tau {
            Some(h) => {
                tau.copy_from_slice(h);
                Ok(())
            }
            None => {
                let qn = core::mem::take(&mut self.qn);
                let r = self.torques(t, &qn, v, &mut tau);
                self.qn = qn;
                r
            }
        };
        let r = r.and_then(|_| self.accelerations(t, v, &tau));
        self.last_tau = tau;
        r?;
        self.last_t = t;
        let (dq, dv) = dx.split_at_mut(nq);
        configuration_rate(&self.model, q, &self.qn, v, dq);
        dv.copy_from_slice(&self.last_ddq[..nv]);
        Ok(())
    }

    fn project(&self, x: &mut [f64]) {
        let nq = self.model.nq();
        let _ = self.model.normalize(&mut x[..nq]);
    }
}

/// `q̇` from `v` at `q` (embedding coordinates): a free-flyer's position moves
/// with `R v_lin`, its quaternion with `½ q ⊗ (ω, 0)` (Pinocchio's
/// `integrate` differentiated at zero); other joints have `q̇ = v`. `qn` is
/// `q` with unit quaternions (for `R`); the raw `q` is used for the
/// quaternion rate so that its norm is a first integral.
pub fn configuration_rate<T: Real, const NB: usize, const NV: usize>(
    model: &Model<T, NB, NV>,
    q: &[T],
    qn: &[T],
    v: &[T],
    dq: &mut [T],
) {
    for b in model.bodies.iter() {
        let (iq, iv) = (b.idx_q, b.idx_v);
        match b.joint {
            Joint::FreeFlyer => {
                let r = Mat3::from_quaternion(qn[iq + 3], qn[iq + 4], qn[iq + 5], qn[iq + 6]);
                let p = r.mul_vec(Vec3::new(v[iv], v[iv + 1], v[iv + 2]));
                dq[iq] = p.x;
                dq[iq + 1] = p.y;
                dq[iq + 2] = p.z;
                quat_rate(&q[iq + 3..iq + 7], &v[iv + 3..iv + 6], &mut dq[iq + 3..iq + 7]);
            }
            Joint::Spherical => quat_rate(&q[iq..iq + 4], &v[iv..iv + 3], &mut dq[iq..iq + 4]),
            _ => {
                let n = b.nv();
                for (d, x) in dq[iq..iq + n].iter_mut().zip(&v[iv..iv + n]) {
                    *d = *x;
                }
            }
        }
    }
}

/// Whether every entry is finite: `a · 0` is zero for finite `a` and NaN
/// otherwise, summed in two lanes without a branch per entry (a vector
/// multiply and add per pair, instead of a test and a jump per entry).
fn all_finite(x: &[f64]) -> bool {
    let mut acc = [0.0f64; 2];
    let pairs = x.chunks_exact(2);
    let rest = pairs.remainder();
    for p in pairs {
        acc[0] += p[0] * 0.0;
        acc[1] += p[1] * 0.0;
    }
    for a in rest {
        acc[0] += a * 0.0;
    }
    (acc[0] + acc[1]).is_finite()
}

/// `q̇ = ½ q ⊗ (ω, 0)` for `q = (x, y, z, w)`, `ω` in the child frame.
fn quat_rate<T: Real>(q: &[T], w: &[T], out: &mut [T]) {
    let h = T::from_f64(0.5);
    let (x, y, z, s) = (q[0], q[1], q[2], q[3]);
    let (a, b, c) = (w[0], w[1], w[2]);
    out[0] = h * (s * a + y * c - z * b);
    out[1] = h * (s * b + z * a - x * c);
    out[2] = h * (s * c + x * b - y * a);
    out[3] = -(h * (x * a + y * b + z * c));
}

/// Whether body `i`'s joint is actuated: every joint but a floating root
/// (free-flyer, or the planar base of a sagittal model).
pub fn is_floating_root<const NB: usize, const NV: usize>(model: &Model<f64, NB, NV>, i: usize) -> bool {
    model.bodies.get(i).is_some_and(|b| {
        b.parent == NO_PARENT && matches!(b.joint, Joint::FreeFlyer | Joint::FreeFlyerBryant | Joint::Planar)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robots::quadruped;

    #[test]
    fn fast_held_contacts_match_the_firmware_constrained_dynamics() {
        for model in [quadruped::quadruped_quaternion().unwrap(), quadruped::quadruped().unwrap()] {
            let feet: Vec<Foot> = quadruped::FEET
                .iter()
                .map(|n| Foot { name: n.to_string(), frame: model.frame_index(n).unwrap(), kind: ContactKind::Point })
                .collect();
            let nv = model.nv();
            let mut q = if model.nq() == 19 {
                quadruped::standing_configuration_quaternion().to_vec()
            } else {
                quadruped::standing_configuration().to_vec()
            };
            for (i, x) in q.iter_mut().enumerate().skip(7) {
                *x += 0.05 * (i as f64).sin();
            }
            let v: Vec<f64> = (0..nv).map(|i| 0.3 * (1.7 * i as f64).cos()).collect();
            let tau: Vec<f64> = (0..nv).map(|i| if i < 6 { 0.0 } else { 0.2 * (0.9 * i as f64).sin() }).collect();
            let mut p = Plant::new(model, feet, SimConfig::default());
            for (i, m) in p.modes.iter_mut().enumerate() {
                m.mode = ContactMode::Stick;
                m.anchor = [0.01 * i as f64, -0.005, 0.002];
            }
            let (ddq_ref, f_ref) = p.stick_reference(&q, &v, &tau).unwrap();
            p.stick_fast(&q, &v, &tau).unwrap();
            let scale = ddq_ref.iter().fold(1.0f64, |a, x| a.max(x.abs()));
            for i in 0..nv {
                assert!((p.last_ddq[i] - ddq_ref[i]).abs() < 1e-9 * scale, "ddq[{i}] {} vs {}", p.last_ddq[i], ddq_ref[i]);
            }
            for (m, f) in p.modes.iter().zip(&f_ref) {
                for c in 0..3 {
                    assert!((m.force[c] - f[c]).abs() < 1e-9 * scale, "{:?} vs {:?}", m.force, f);
                }
            }
        }
    }
}

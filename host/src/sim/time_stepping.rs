//! Time stepping with rigid unilateral contacts and Coulomb friction: the
//! velocity-level scheme of Moreau and Jean, in the form of Stewart & Trinkle
//! (1996) and Anitescu & Potra (1997), as robot simulators with a digital
//! controller use it (a fixed step, the torques held over it).
//!
//! One step of size `h` from `(q, v)` with the held torques `τ`:
//!
//! 1. the free velocity `v_f = v + h M(q)⁻¹ (τ − C(q, v) v − g(q))`;
//! 2. for every foot within [`TimeSteppingConfig::margin`] of the ground, its
//!    contact jacobian `J_i` (3 × nv, rows: two tangents and the upward ground
//!    normal) and its gap `φ_i` (m, positive above the ground);
//! 3. the contact impulses `p` (N·s) from the complementarity problem of the
//!    Delassus matrix `W = J M⁻¹ Jᵀ`, with the contact velocities
//!    `c = J v_f + W p` after the step:
//!    * unilateral contact (eq. 6 at the velocity level, with the gap):
//!      `0 ≤ p_n ⊥ c_n + s ≥ 0`, `s = φ/h` above the ground (the foot may
//!      close the gap within the step, not more) and `s = β φ/h` inside it
//!      (a fraction `β` of a penetration is pushed out per step);
//!    * Coulomb friction (eq. 5): `|p_t| ≤ μ p_n`, a sticking foot's
//!      `c_t = 0` inside the cone, a sliding foot's impulse on its edge;
//! 4. `v⁺ = v_f + M⁻¹ Jᵀ p`, `q⁺ = q ⊕ h v⁺` (the base's SE(3) exponential).
//!
//! The complementarity problem is solved by block Gauss–Seidel over the feet,
//! warm-started from the previous step's impulses. Each foot's 3 × 3
//! problem: zero if it separates, else the sticking impulse if that is in
//! the cone, else a projected Gauss–Seidel inside the block (the normal row,
//! then the tangential pair clamped to the cone's radius). That last is
//! Coulomb's law with maximum dissipation only where the foot's tangential
//! block of `W` is isotropic; otherwise the sliding impulse's direction is
//! off by the block's anisotropy. (An exact sliding solve by a fixed point
//! on the direction came first. It was replaced on the suspicion that it
//! made the impulses explode in the emulator; the cause was a step of
//! round-off size, and the exact solve has not been tried again.)
//!
//! What this buys over the event-driven [`super::Simulator`]: there are no
//! events, so no Zeno chatter and no stick/slip mode choice to get wrong; a
//! touchdown is an inelastic impact (eq. 7) within the step, and a stance
//! foot that unloads leaves the ground when its impulse reaches zero. What it
//! costs: first order in time (a touchdown is resolved to the step, not
//! located), and a resting foot sits on the ground within `β`-corrected
//! round-off rather than on an exact constraint manifold.
#![allow(clippy::needless_range_loop)]

use super::contact_mode::{ContactMode, ContactState, Foot};
use super::error::{check_finite, check_len, SimError};
use super::terrain::{Flat, Terrain};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use strider_firmware::dynamics::{dynamics_terms, frame_jacobian, frame_placement, ContactKind, ReferenceFrame};
use strider_firmware::model::{Data, Model};

/// The settings of [`TimeStepping`].
#[derive(Clone, Debug, PartialEq)]
pub struct TimeSteppingConfig {
    /// The step `h` (s).
    pub dt: f64,
    /// Coulomb friction coefficient `μ` (eq. 5).
    pub mu: f64,
    /// Fraction `β` of a penetration pushed out per step (0..=1).
    pub erp: f64,
    /// Feet closer to the ground than this (m) enter the contact problem.
    /// A foot farther away cannot reach the ground within one step unless
    /// it moves faster than `margin / dt`.
    pub margin: f64,
    /// Most Gauss–Seidel sweeps per step.
    pub max_sweeps: usize,
    /// The sweeps stop when no impulse changed by more than this fraction
    /// of the largest impulse.
    pub tolerance: f64,
}

impl Default for TimeSteppingConfig {
    fn default() -> Self {
        TimeSteppingConfig { dt: 2.5e-4, mu: 0.8, erp: 0.2, margin: 0.02, max_sweeps: 200, tolerance: 1e-10 }
    }
}

impl TimeSteppingConfig {
    /// Check every setting.
    pub fn validate(&self) -> Result<(), SimError> {
        super::error::check_time("dt", self.dt)?;
        let bad = |s: &str| Err(SimError::BadConfig(s.to_string()));
        if !(self.mu >= 0.0 && self.mu.is_finite()) {
            return bad("friction coefficient mu must be >= 0 and finite");
        }
        if !(0.0..=1.0).contains(&self.erp) {
            return bad("erp must be in [0, 1]");
        }
        if !(self.margin >= 0.0 && self.margin.is_finite()) {
            return bad("margin must be >= 0 and finite");
        }
        if self.max_sweeps == 0 || !(self.tolerance > 0.0 && self.tolerance.is_finite()) {
            return bad("max_sweeps must be > 0 and tolerance positive and finite");
        }
        Ok(())
    }
}

/// One foot in the contact problem of a step.
#[derive(Clone, Copy, Debug)]
struct Active {
    /// Index of the foot.
    foot: usize,
    /// Contact basis, world axes: tangent 1, tangent 2, upward normal.
    basis: [[f64; 3]; 3],
    /// Gap (m, positive above the ground).
    gap: f64,
}

/// What the Gauss–Seidel solve of the last step did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SolveStats {
    /// Feet in the contact problem.
    pub feet: usize,
    /// Sweeps done.
    pub sweeps: usize,
    /// Whether the sweeps met the tolerance.
    pub converged: bool,
}

/// A time-stepping simulator of a robot with point feet, at most `NB`
/// bodies and `NV` dofs (see the module documentation).
pub struct TimeStepping<const NB: usize, const NV: usize> {
    model: Model<f64, NB, NV>,
    data: Box<Data<f64, NB, NV>>,
    feet: Vec<Foot>,
    terrain: Box<dyn Terrain>,
    cfg: TimeSteppingConfig,
    actuated: Vec<bool>,
    effort: Vec<f64>,
    t: f64,
    q: Vec<f64>,
    v: Vec<f64>,
    tau: Vec<f64>,
    contacts: Vec<ContactState>,
    /// The last step's impulse of each foot, contact basis (N·s): the warm start.
    last_impulse: Vec<[f64; 3]>,
    stats: SolveStats,
    steps: u64,
    q_next: Vec<f64>,
}

impl<const NB: usize, const NV: usize> TimeStepping<NB, NV> {
    /// A simulator of `model` whose point feet are the frames named in
    /// `feet`, at its neutral configuration at rest, on level ground at
    /// `z = 0`, with zero torque.
    pub fn new(model: Model<f64, NB, NV>, feet: &[&str], cfg: TimeSteppingConfig) -> Result<Self, SimError> {
        cfg.validate()?;
        let mut fs = Vec::new();
        for name in feet {
            let frame = model.frame_index(name).ok_or_else(|| SimError::NoSuchFrame(name.to_string()))?;
            fs.push(Foot { name: name.to_string(), frame, kind: ContactKind::Point });
        }
        let (nq, nv) = (model.nq(), model.nv());
        let (actuated, effort) = super::actuation(&model);
        let mut q = vec![0.0; nq];
        model.neutral(&mut q)?;
        let nf = fs.len();
        Ok(TimeStepping {
            data: Box::default(),
            feet: fs,
            terrain: Box::new(Flat::level()),
            cfg,
            actuated,
            effort,
            t: 0.0,
            q,
            v: vec![0.0; nv],
            tau: vec![0.0; nv],
            contacts: vec![ContactState::free(); nf],
            last_impulse: vec![[0.0; 3]; nf],
            stats: SolveStats::default(),
            steps: 0,
            q_next: vec![0.0; nq],
            model,
        })
    }

    /// Replace the ground.
    pub fn set_terrain(&mut self, terrain: impl Terrain + 'static) {
        self.terrain = Box::new(terrain);
    }
    /// The model.
    pub fn model(&self) -> &Model<f64, NB, NV> {
        &self.model
    }
    /// The settings.
    pub fn config(&self) -> &TimeSteppingConfig {
        &self.cfg
    }
    /// The feet.
    pub fn feet(&self) -> &[Foot] {
        &self.feet
    }
    /// Time (s).
    pub fn time(&self) -> f64 {
        self.t
    }
    /// Configuration (length nq).
    pub fn q(&self) -> &[f64] {
        &self.q
    }
    /// Velocity (length nv).
    pub fn v(&self) -> &[f64] {
        &self.v
    }
    /// Each foot's state over the last step: `Stick` or `Slip` with a
    /// positive normal impulse, else `Free`; `force` is the mean force of
    /// the step (impulse / h, world axes, N) and `position` the foot at the
    /// step's start.
    pub fn contacts(&self) -> &[ContactState] {
        &self.contacts
    }
    /// The last step's contact solve.
    pub fn last_solve(&self) -> SolveStats {
        self.stats
    }
    /// Steps taken since the start.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Set the state at time `t`: checks sizes and finiteness, normalizes the
    /// quaternions, forgets the previous impulses. A foot inside the ground
    /// is pushed out over the next steps (by `erp`), not refused.
    pub fn set_state(&mut self, t: f64, q: &[f64], v: &[f64]) -> Result<(), SimError> {
        check_len("q", q.len(), self.model.nq())?;
        check_len("v", v.len(), self.model.nv())?;
        check_finite("q", q)?;
        check_finite("v", v)?;
        if !t.is_finite() {
            return Err(SimError::BadTime { what: "t", value: t });
        }
        let mut qn = q.to_vec();
        self.model.normalize(&mut qn)?;
        check_finite("q (normalized)", &qn)?;
        self.q = qn;
        self.v = v.to_vec();
        self.t = t;
        self.last_impulse.iter_mut().for_each(|p| *p = [0.0; 3]);
        for c in self.contacts.iter_mut() {
            *c = ContactState::free();
        }
        Ok(())
    }

    /// Set the torques held from now on (length nv, N·m / N): zero on the
    /// unactuated dofs and clamped to the effort limits. A non-finite torque
    /// is refused and the held torques stay as they were.
    pub fn set_torques(&mut self, tau: &[f64]) -> Result<(), SimError> {
        check_len("tau", tau.len(), self.model.nv())?;
        check_finite("tau", tau)?;
        for (i, (o, x)) in self.tau.iter_mut().zip(tau).enumerate() {
            *o = if self.actuated[i] { x.clamp(-self.effort[i], self.effort[i]) } else { 0.0 };
        }
        Ok(())
    }

    /// Step until the time reaches `t_stop`, in equal steps of at most
    /// `dt`. Returns the new time. A failed step leaves the state at
    /// the last good step.
    pub fn step_to(&mut self, t_stop: f64) -> Result<f64, SimError> {
        if !t_stop.is_finite() {
            return Err(SimError::BadTime { what: "t_stop", value: t_stop });
        }
        let span = t_stop - self.t;
        if span <= 0.0 {
            return Ok(self.t);
        }
        // equal steps of at most dt that land on t_stop (a remnant of
        // round-off is not a step of its own)
        let n = ((span / self.cfg.dt) * (1.0 - 1e-9)).ceil().max(1.0);
        let h = span / n;
        for _ in 0..n as u64 {
            self.step(h)?;
        }
        self.t = t_stop;
        Ok(self.t)
    }

    /// One step of size `h` (s) with the held torques.
    pub fn step(&mut self, h: f64) -> Result<(), SimError> {
        super::error::check_time("h", h)?;
        let (nq, nv) = (self.model.nq(), self.model.nv());
        let (model, data) = (&self.model, &mut *self.data);
        // 1. the free velocity; one pass gives M, the nonlinear effects and
        // the world placements and joint columns the feet need below
        dynamics_terms(model, data, &self.q, &self.v)?;
        let mut rhs = DVector::from_fn(nv, |i, _| self.tau[i] - data.nle[i]);
        let m = DMatrix::from_fn(nv, nv, |i, j| data.m[i][j]);
        let chol = m.cholesky().ok_or(SimError::SingularContacts { t: self.t })?;
        chol.solve_mut(&mut rhs);
        let v_free = DVector::from_fn(nv, |i, _| self.v[i] + h * rhs[i]);
        // 2. the feet near the ground
        let mut active: Vec<Active> = Vec::new();
        let mut rows: Vec<[f64; NV]> = Vec::new();
        let mut jac = [[0.0; NV]; 6];
        for (i, foot) in self.feet.iter().enumerate() {
            let p = frame_placement(model, data, foot.frame)?.trans;
            let p = [p.x, p.y, p.z];
            self.contacts[i] = ContactState { position: p, ..ContactState::free() };
            let g = self.terrain.height(p[0], p[1]);
            if g.is_nan() || g == f64::INFINITY {
                return Err(SimError::TerrainNotFinite { x: p[0], y: p[1] });
            }
            if g == f64::NEG_INFINITY {
                continue;
            }
            let n = self.terrain.normal(p[0], p[1]);
            // distance to the ground's tangent plane below the foot
            let gap = (p[2] - g) * n[2];
            if gap > self.cfg.margin {
                continue;
            }
            frame_jacobian(model, data, foot.frame, ReferenceFrame::LocalWorldAligned, &mut jac)?;
            let basis = tangent_basis(n);
            for d in basis.iter() {
                let mut r = [0.0; NV];
                for c in 0..nv {
                    r[c] = d[0] * jac[0][c] + d[1] * jac[1][c] + d[2] * jac[2][c];
                }
                rows.push(r);
            }
            active.push(Active { foot: i, basis, gap });
        }
        // a foot out of the problem starts from no impulse when it returns
        for (i, l) in self.last_impulse.iter_mut().enumerate() {
            if !active.iter().any(|a| a.foot == i) {
                *l = [0.0; 3];
            }
        }
        let v_next = if active.is_empty() {
            self.stats = SolveStats { feet: 0, sweeps: 0, converged: true };
            v_free
        } else {
            // 3. the impulses
            let k = 3 * active.len();
            let j = DMatrix::from_fn(k, nv, |r, c| rows[r][c]);
            let mut minv_jt = j.transpose();
            chol.solve_mut(&mut minv_jt);
            let w = &j * &minv_jt;
            let mut b = &j * &v_free;
            for (a, act) in active.iter().enumerate() {
                // a gap may close within this step; a penetration is pushed
                // out at a rate of the nominal step, whatever this step's size
                b[3 * a + 2] += if act.gap >= 0.0 { act.gap / h } else { self.cfg.erp * act.gap / self.cfg.dt.max(h) };
            }
            let mut p = DVector::from_fn(k, |r, _| self.last_impulse[active[r / 3].foot][r % 3]);
            self.stats = solve_impulses(&w, &b, self.cfg.mu, self.cfg.max_sweeps, self.cfg.tolerance, &mut p);
            self.stats.feet = active.len();
            let c = &b + &w * &p;
            for (a, act) in active.iter().enumerate() {
                let pa = [p[3 * a], p[3 * a + 1], p[3 * a + 2]];
                self.last_impulse[act.foot] = pa;
                if pa[2] <= 0.0 {
                    continue;
                }
                let st = &mut self.contacts[act.foot];
                let slide = (c[3 * a] * c[3 * a] + c[3 * a + 1] * c[3 * a + 1]).sqrt();
                let pt = (pa[0] * pa[0] + pa[1] * pa[1]).sqrt();
                st.mode = if slide > 1e-6 && pt >= self.cfg.mu * pa[2] * (1.0 - 1e-6) { ContactMode::Slip } else { ContactMode::Stick };
                for x in 0..3 {
                    st.force[x] = (0..3).map(|d| act.basis[d][x] * pa[d]).sum::<f64>() / h;
                }
                if st.mode == ContactMode::Slip && slide > 0.0 {
                    for x in 0..3 {
                        st.slide_dir[x] = (act.basis[0][x] * c[3 * a] + act.basis[1][x] * c[3 * a + 1]) / slide;
                    }
                }
            }
            v_free + minv_jt * p
        };
        // 4. the new state
        let v_next: Vec<f64> = v_next.iter().copied().collect();
        check_finite("v", &v_next)?;
        self.model.integrate(&self.q, &v_next, h, &mut self.q_next)?;
        self.model.normalize(&mut self.q_next)?;
        check_finite("q", &self.q_next)?;
        debug_assert_eq!(self.q_next.len(), nq);
        core::mem::swap(&mut self.q, &mut self.q_next);
        self.v = v_next;
        self.t += h;
        self.steps += 1;
        Ok(())
    }
}

/// Two unit tangents and the unit normal `n`, a right-handed basis (rows).
fn tangent_basis(n: [f64; 3]) -> [[f64; 3]; 3] {
    let n = Vector3::from(n).normalize();
    // the world axis least aligned with n, projected onto the tangent plane
    let e = if n.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
    let t1 = (e - n * n.dot(&e)).normalize();
    let t2 = n.cross(&t1);
    [t1.into(), t2.into(), n.into()]
}

/// Block Gauss–Seidel on the contact complementarity problem `c = b + W p`
/// (3 rows per foot: tangents, normal) from the start `p`.
fn solve_impulses(w: &DMatrix<f64>, b: &DVector<f64>, mu: f64, max_sweeps: usize, tol: f64, p: &mut DVector<f64>) -> SolveStats {
    let nf = b.len() / 3;
    let mut stats = SolveStats { feet: nf, sweeps: 0, converged: false };
    for sweep in 0..max_sweeps {
        let mut change: f64 = 0.0;
        let mut scale: f64 = 0.0;
        for i in 0..nf {
            let a = w.fixed_view::<3, 3>(3 * i, 3 * i).into_owned();
            // the velocity of foot i from b and the other feet's impulses
            let mut r = Vector3::new(b[3 * i], b[3 * i + 1], b[3 * i + 2]);
            for j in 0..nf {
                if j != i {
                    let pj = Vector3::new(p[3 * j], p[3 * j + 1], p[3 * j + 2]);
                    r += w.fixed_view::<3, 3>(3 * i, 3 * j) * pj;
                }
            }
            let new = local_impulse(&a, &r, mu);
            for d in 0..3 {
                change = change.max((new[d] - p[3 * i + d]).abs());
                p[3 * i + d] = new[d];
            }
            scale = scale.max(new.amax());
        }
        stats.sweeps = sweep + 1;
        if change <= tol * scale || scale == 0.0 {
            stats.converged = true;
            break;
        }
    }
    stats
}

/// The exact impulse of one foot with the contact velocity `c = r + A p`
/// (rows: tangents, normal): zero if the foot separates, else sticking
/// (`c = 0`) if that is inside the friction cone, else sliding with Coulomb
/// friction at the cone's edge opposite the sliding velocity.
fn local_impulse(a: &Matrix3<f64>, r: &Vector3<f64>, mu: f64) -> Vector3<f64> {
    if r.z >= 0.0 {
        return Vector3::zeros();
    }
    let stick = a.lu().solve(&(-r)).unwrap_or_else(Vector3::zeros);
    let pt = (stick.x * stick.x + stick.y * stick.y).sqrt();
    if stick.z > 0.0 && pt <= mu * stick.z {
        return stick;
    }
    // sliding: Gauss–Seidel over the normal row and the tangential pair,
    // each solved with the other fixed and projected (p_n ≥ 0, |p_t| ≤ μ p_n),
    // from the stick impulse projected onto the cone. It converges for the
    // positive definite block and stays bounded where an exact sliding
    // solve (the normal row along the cone's edge) divides by almost zero.
    let mut p = {
        let pn = stick.z.max(0.0);
        let s = if pt > 0.0 { (mu * pn / pt).min(1.0) } else { 0.0 };
        Vector3::new(stick.x * s, stick.y * s, pn)
    };
    let att = nalgebra::Matrix2::new(a[(0, 0)], a[(0, 1)], a[(1, 0)], a[(1, 1)]);
    let att_inv = att.try_inverse();
    for _ in 0..100 {
        let old = p;
        p.z = (-(r.z + a[(2, 0)] * p.x + a[(2, 1)] * p.y) / a[(2, 2)]).max(0.0);
        let rt = nalgebra::Vector2::new(r.x + a[(0, 2)] * p.z, r.y + a[(1, 2)] * p.z);
        let mut t = match att_inv {
            Some(inv) => -(inv * rt),
            None => nalgebra::Vector2::zeros(),
        };
        let n = t.norm();
        if n > mu * p.z {
            t *= mu * p.z / n;
        }
        (p.x, p.y) = (t.x, t.y);
        if (p - old).amax() <= 1e-14 * p.amax() {
            break;
        }
    }
    if p.iter().all(|x| x.is_finite()) {
        p
    } else {
        Vector3::zeros()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robots::quadruped as robot;
    use strider_firmware::dynamics::{forward_kinematics, impulse_dynamics, Contact, ContactData};

    const G: f64 = 9.81;
    type Quad = TimeStepping<{ crate::robots::NB }, { crate::robots::NV }>;

    fn quad(cfg: TimeSteppingConfig) -> Quad {
        let model = robot::quadruped_quaternion().expect("model");
        TimeStepping::new(model, &robot::FEET, cfg).expect("simulator")
    }

    /// The standing posture with the feet `lift` metres above the ground.
    fn standing(lift: f64) -> Vec<f64> {
        let mut q = robot::standing_configuration_quaternion().to_vec();
        q[2] += lift;
        q
    }

    /// Joint PD to the standing posture:
    /// what holds the robot up in these tests.
    fn hold_torques(s: &Quad, q0: &[f64]) -> Vec<f64> {
        // the firmware's default gains, stable at this step
        let (kp, kd) = (6.0, 0.02);
        let mut tau = vec![0.0; s.model().nv()];
        for j in 6..tau.len() {
            tau[j] = kp * (q0[j + 1] - s.q()[j + 1]) - kd * s.v()[j];
        }
        tau
    }

    #[test]
    fn free_fall_is_ballistic_to_first_order() {
        let mut s = quad(TimeSteppingConfig::default());
        s.set_terrain(Flat::none());
        let q0 = standing(0.5);
        let v0 = {
            let mut v = vec![0.0; 18];
            v[0] = 0.3;
            v
        };
        s.set_state(0.0, &q0, &v0).unwrap();
        let t = 0.2;
        s.step_to(t).unwrap();
        assert!((s.time() - t).abs() < 1e-12);
        // semi-implicit Euler: z is off by h g t / 2 from the parabola
        let z = q0[2] - 0.5 * G * t * t;
        let err = (s.q()[2] - z).abs();
        assert!(err <= 0.6 * s.config().dt * G * t, "z {} against {z}", s.q()[2]);
        assert!((s.q()[0] - q0[0] - 0.3 * t).abs() < 1e-9);
        assert!((s.v()[2] + G * t).abs() < 1e-9, "vz {}", s.v()[2]);
        assert!(s.contacts().iter().all(|c| c.mode == ContactMode::Free));
    }

    /// A touchdown within one step at a tiny step is the inelastic impact of
    /// eq. 7 (the firmware's impulse dynamics, tested against Pinocchio) when
    /// friction holds every foot.
    #[test]
    fn a_touchdown_is_the_inelastic_impact_map() {
        let cfg = TimeSteppingConfig { dt: 1e-7, mu: 50.0, ..TimeSteppingConfig::default() };
        let mut s = quad(cfg);
        // on the ground: a gap would let the feet close it within the step
        let q = standing(0.0);
        let mut v = vec![0.0; 18];
        (v[0], v[2], v[4]) = (0.2, -0.4, 0.3);
        v[8] = 0.5;
        s.set_state(0.0, &q, &v).unwrap();
        s.step(1e-7).unwrap();
        let model = s.model().clone();
        let mut data: Box<Data<f64, { crate::robots::NB }, { crate::robots::NV }>> = Box::default();
        let mut cd: Box<ContactData<f64, 12, { crate::robots::NV }>> = Box::default();
        let contacts: Vec<Contact> =
            s.feet().iter().map(|f| Contact { frame: f.frame, kind: ContactKind::Point }).collect();
        impulse_dynamics(&model, &mut data, &mut cd, &contacts, &q, &v).unwrap();
        let dv: f64 = (0..18).map(|i| (s.v()[i] - cd.v_after[i]).abs()).fold(0.0, f64::max);
        // the step adds h·g of gravity on top of the impact
        assert!(dv < 1e-4, "largest difference from the impact map {dv:.3e}: {:?} against {:?}", s.v(), &cd.v_after[..18]);
        assert!(s.contacts().iter().all(|c| c.mode == ContactMode::Stick), "{:?}", s.contacts());
        assert!(s.last_solve().converged);
    }

    #[test]
    fn standing_feet_carry_the_weight_and_do_not_slide() {
        let mut s = quad(TimeSteppingConfig::default());
        let q0 = standing(0.0);
        s.set_state(0.0, &q0, &[0.0; 18]).unwrap();
        let mut p0 = Vec::new();
        for k in 0..4000 {
            let tau = hold_torques(&s, &q0);
            s.set_torques(&tau).unwrap();
            s.step(s.config().dt).unwrap();
            if k == 0 {
                p0 = s.contacts().iter().map(|c| c.position).collect();
            }
        }
        let weight = s.model().total_mass() * G;
        let fz: f64 = s.contacts().iter().map(|c| c.force[2]).sum();
        assert!((fz - weight).abs() < 1e-6 * weight, "normal forces {fz} N against the weight {weight} N");
        for (c, p) in s.contacts().iter().zip(&p0) {
            assert_eq!(c.mode, ContactMode::Stick);
            let slide = ((c.position[0] - p[0]).powi(2) + (c.position[1] - p[1]).powi(2)).sqrt();
            // sticking holds the velocity, so the position creeps only by
            // the second-order error of each step, while the robot sags
            assert!(slide < 1e-7, "a foot slid {slide:.3e} m");
            assert!(c.position[2].abs() < 1e-9, "foot at z = {:.3e} m", c.position[2]);
        }
        let vmax = s.v().iter().fold(0.0f64, |a, b| a.max(b.abs()));
        assert!(vmax < 1e-4, "still moving at {vmax:.3e}");
    }

    /// A robot pushed along the ground on low friction slides, and Coulomb
    /// friction takes its forward momentum at `μ m g`.
    #[test]
    fn sliding_feet_brake_at_coulomb_friction() {
        let mu = 0.2;
        let mut s = quad(TimeSteppingConfig { mu, ..TimeSteppingConfig::default() });
        let q0 = standing(0.0);
        let mut v = vec![0.0; 18];
        v[0] = 1.0;
        s.set_state(0.0, &q0, &v).unwrap();
        let m = s.model().total_mass();
        let momentum = |s: &Quad| {
            let model = s.model();
            let mut d: Box<Data<f64, { crate::robots::NB }, { crate::robots::NV }>> = Box::default();
            forward_kinematics(model, &mut d, s.q(), Some(s.v()), None).unwrap();
            strider_firmware::dynamics::center_of_mass(model, &mut d).unwrap();
            strider_firmware::dynamics::centroidal_momentum(model, &mut d).unwrap();
            d.hg.lin.x
        };
        let h0 = momentum(&s);
        let t = 0.1;
        let mut impulse_n = 0.0;
        while s.time() < t - 1e-12 {
            let tau = hold_torques(&s, &q0);
            s.set_torques(&tau).unwrap();
            s.step(s.config().dt).unwrap();
            impulse_n += s.contacts().iter().map(|c| c.force[2]).sum::<f64>() * s.config().dt;
            assert!(s.contacts().iter().all(|c| c.mode == ContactMode::Slip), "t {}: {:?}", s.time(), s.contacts());
        }
        let drop = h0 - momentum(&s);
        assert!((drop - mu * impulse_n).abs() < 1e-5 * drop, "momentum lost {drop} against μ∫F_n {}", mu * impulse_n);
        assert!((drop - mu * m * G * t).abs() < 0.02 * drop, "momentum lost {drop} against μ m g t {}", mu * m * G * t);
    }

    #[test]
    fn a_dropped_robot_does_not_sink_into_the_ground() {
        let mut s = quad(TimeSteppingConfig::default());
        let q0 = standing(0.03);
        s.set_state(0.0, &q0, &[0.0; 18]).unwrap();
        let mut lowest: f64 = 0.0;
        while s.time() < 0.5 {
            let tau = hold_torques(&s, &q0);
            s.set_torques(&tau).unwrap();
            s.step(s.config().dt).unwrap();
            for c in s.contacts() {
                lowest = lowest.min(c.position[2]);
            }
        }
        // the touchdown at 0.77 m/s is stopped within a step, to the
        // second-order error of the step (the feet move on arcs, the
        // constraint is on their velocity at the step's end)
        assert!(lowest > -1e-7, "a foot reached {lowest:.3e} m");
        assert!(s.contacts().iter().all(|c| c.mode == ContactMode::Stick), "{:?} {:?}", s.contacts(), s.v());
    }

    /// `step_to` lands on the target in equal steps: a remnant of round-off
    /// is no step of its own. (It was: a step of 1e-13 s made the
    /// penetration correction `β φ / h` push a stance foot out at 10⁸ m/s.)
    #[test]
    fn step_to_lands_in_equal_steps_without_a_remnant() {
        let mut s = quad(TimeSteppingConfig::default());
        let q0 = standing(0.0);
        s.set_state(0.0, &q0, &[0.0; 18]).unwrap();
        let mut t = 0.0;
        for k in 1..=400 {
            // the control clock of the emulator: k periods of 1 ms
            let t_next = k as f64 * 1e-3;
            let tau = hold_torques(&s, &q0);
            s.set_torques(&tau).unwrap();
            t = s.step_to(t_next).unwrap();
            assert_eq!(t, t_next);
        }
        assert_eq!(s.steps(), 1600, "four steps of 0.25 ms per period");
        s.step_to(t + 1e-3 + 1e-15).unwrap();
        assert_eq!(s.steps(), 1604);
        let vmax = s.v().iter().fold(0.0f64, |a, b| a.max(b.abs()));
        assert!(vmax < 0.05, "the held robot stands: {vmax}");
    }

    #[test]
    fn bad_input_is_an_error_and_changes_nothing() {
        let mut s = quad(TimeSteppingConfig::default());
        let q0 = standing(0.0);
        s.set_state(0.0, &q0, &[0.0; 18]).unwrap();
        let mut tau = vec![0.0; 18];
        tau[7] = f64::NAN;
        assert!(s.set_torques(&tau).is_err());
        assert!(s.set_torques(&[0.0; 3]).is_err());
        assert!(s.set_state(0.0, &q0[..5], &[0.0; 18]).is_err());
        let mut bad = q0.clone();
        bad[9] = f64::INFINITY;
        assert!(s.set_state(0.0, &bad, &[0.0; 18]).is_err());
        assert_eq!(s.q(), &q0[..]);
        assert!(s.step_to(f64::NAN).is_err());
        assert!(TimeStepping::new(robot::quadruped_quaternion().unwrap(), &["NO_FOOT"], TimeSteppingConfig::default()).is_err());
        let cfg = TimeSteppingConfig { erp: 2.0, ..TimeSteppingConfig::default() };
        assert!(TimeStepping::new(robot::quadruped_quaternion().unwrap(), &robot::FEET, cfg).is_err());
    }
}

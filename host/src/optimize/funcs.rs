//! The functions of the transcription, each of a few NLP variables, generic
//! over the scalar so that [`super::ad`] differentiates them exactly.
//!
//! * [`PointFn`]: at a grid point or an interval midpoint, the inverse-dynamics
//!   residual `M(q) q̈ + nle(q, q̇) − B u − Σ Jᵀλ = 0` (RNEA), the contact
//!   acceleration constraint `J q̈ + J̇ q̇ = 0`, friction (eq. 5), swing-foot
//!   clearance (eq. 4), the torque-speed line (eq. 9), the power limit
//!   (eq. 24), the S_H path constraint of the min-max criterion J_s2
//!   (eq. 17-18: `term − σ ≥ 0` for the terms of the two-leg S_H, with the
//!   auxiliary parameter `σ` an input), and the objective integrands
//!   (eq. 15, 19, 21, ∫uᵀu).
//! * [`DefectFn`]: the Hermite-Simpson defects of one interval (separated form:
//!   midpoint interpolation and Simpson quadrature), for `x = (q, q̇)`, `ẋ = (q̇, q̈)`.
//! * [`StartFn`]: position and velocity of the stance feet at a phase start.
//! * [`SlideFn`]: the bound on a stance foot's slide within its phase
//!   (`contact.max_slide`, at the later grid points).
//! * [`HoldFn`]: a stance foot held in place at a later grid point
//!   (`contact.hold`: position and velocity).
//! * [`ImpactFn`]: the inelastic impact `M (q̇⁺ − q̇⁻) = Jᵀ Λ` (eq. 7).
//! * [`RateFn`]: control-rate bounds (eq. 8).
//! * [`LinFn`]: linear rows (continuity, periodicity eq. 2, speed).

use std::ops::Range;
use std::sync::Arc;

use super::ad::{Func, Ws};
use super::setup::Setup;
use strider_firmware::dynamics::{
    center_of_mass, centroidal_momentum, compute_joint_jacobians, forward_kinematics, frame_drift, frame_jacobian, frame_placement,
    generalized_gravity, rnea, ReferenceFrame,
};
use strider_firmware::scalar::Real;
use strider_firmware::spatial::Vec3;
use strider_firmware::stability::s_h::{s_h, ShParams, SupportLeg};

/// The robot model in scalar `T`.
type RModel<T> = strider_firmware::model::Model<T, { crate::robots::NB }, { crate::robots::NV }>;
/// Its workspace.
type RData<T> = strider_firmware::model::Data<T, { crate::robots::NB }, { crate::robots::NV }>;

/// What an output of a function is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// An equality constraint `= 0`.
    Eq,
    /// An inequality constraint `>= 0`.
    Ineq,
    /// An objective integrand (0 Joule power, 1 |mechanical power|, 2 postural, 3 uᵀu).
    Integrand(usize),
}

/// Names of the integrands.
pub const INTEGRANDS: usize = 4;

/// The point function (see the module documentation).
#[derive(Clone)]
pub struct PointFn {
    /// The problem.
    pub s: Arc<Setup>,
    /// Stance feet.
    pub stance: Vec<usize>,
    /// Clearance bound for the swing feet at this point (m).
    pub clearance: f64,
    /// Whether this point carries the S_H path constraint of J_s2 (two
    /// stance feet, `objective.min_s_h > 0`): then the last input is the
    /// auxiliary parameter `σ` (kg·m²/s).
    pub s_h: bool,
    /// Whether the point carries the stance feet's acceleration-level
    /// contact rows (full DAE): every point, except the interval midpoints
    /// under `contact.hold`, whose feet are held at the position and
    /// velocity level at the grid points instead ([`HoldFn`]).
    pub contact_rows: bool,
}

/// The swing tip's largest speed `v_tip^max` (m/s) in the optimizer's S_H
/// (the default of [`super::stability`]).
pub const S_H_V_TIP_MAX: f64 = super::stability::DEFAULT_V_TIP_MAX;

/// Outputs of the S_H path constraint at a point (the two-leg index's terms,
/// the paper's rule: two before the crossing, one after).
pub const S_H_ROWS: usize = 2;

/// Where each group of a [`PointFn`]'s outputs lies (ranges into its outputs).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct PointLayout {
    /// Dynamics residual: `nv` rows (RNEA), or with the reduced dynamics the
    /// independent accelerations `q̈₁ − f(q₁, q̇₁, u)`.
    pub dynamics: Range<usize>,
    /// Contact acceleration of each stance foot (full DAE only).
    pub contact: Range<usize>,
    /// Friction cones (eq. 5): 2 per stance foot (planar) or 1 (3-D).
    pub friction: Range<usize>,
    /// Clearance of each swing foot (eq. 4).
    pub clearance: Range<usize>,
    /// Torque-speed line (eq. 9): 4 per actuated joint.
    pub line: Range<usize>,
    /// Power limit (eq. 24): 2 per actuated joint.
    pub power: Range<usize>,
    /// S_H path constraint (eq. 18).
    pub s_h: Range<usize>,
    /// Reduced dynamics: the unilateral contact (eq. 6), each stance foot's
    /// normal force `≥ 0` (a variable bound in the full DAE).
    pub normal: Range<usize>,
    /// Reduced dynamics: position then velocity bounds of the dependent
    /// joints (2 rows each: `x − lo`, `hi − x`), stance foot by foot.
    pub joint_bounds: Range<usize>,
    /// Reduced dynamics: each stance leg's reach margin (Sect. 2.4's monitor).
    pub reach: Range<usize>,
    /// The objective integrands.
    pub integrands: Range<usize>,
}

impl PointFn {
    /// Positions, velocities and accelerations per point: `nv`, or the
    /// independent ones with the reduced dynamics.
    pub fn nx(&self) -> usize {
        if self.s.reduced.is_some() {
            self.s.independent(&self.stance).len()
        } else {
            self.s.model.nv()
        }
    }

    /// The output groups.
    pub fn layout(&self) -> PointLayout {
        let s = &self.s;
        let ns = self.stance.len();
        let nr = s.rows_per_foot();
        let na = s.actuated.len();
        let red = s.reduced.is_some();
        let mut k = 0;
        let mut next = |n: usize| {
            k += n;
            k - n..k
        };
        PointLayout {
            dynamics: next(self.nx()),
            contact: next(if red || !self.contact_rows { 0 } else { nr * ns }),
            friction: next(if nr == 2 { 2 } else { 1 } * ns),
            clearance: next(s.feet.len() - ns),
            line: next(if s.line.is_some() { 4 * na } else { 0 }),
            power: next(if s.power.is_some() { 2 * na } else { 0 }),
            s_h: next(if self.s_h { S_H_ROWS } else { 0 }),
            normal: next(if red { ns } else { 0 }),
            joint_bounds: next(if red { 12 * ns } else { 0 }),
            reach: next(if red { ns } else { 0 }),
            integrands: next(INTEGRANDS),
        }
    }

    /// Kinds of the outputs, in order.
    pub fn kinds(&self) -> Vec<Kind> {
        let l = self.layout();
        let mut k = vec![Kind::Eq; l.contact.end];
        k.resize(l.integrands.start, Kind::Ineq);
        k.extend((0..INTEGRANDS).map(Kind::Integrand));
        k
    }

    /// The name of output `k`.
    pub fn output_name(&self, k: usize) -> String {
        let s = &self.s;
        let l = self.layout();
        let swing: Vec<usize> = (0..s.feet.len()).filter(|x| !self.stance.contains(x)).collect();
        let foot = |i: usize| s.feet.get(self.stance.get(i).copied().unwrap_or(0)).cloned().unwrap_or_default();
        let joint = |i: usize| s.actuated_names.get(i).cloned().unwrap_or_default();
        let nr = s.rows_per_foot();
        let fric = if nr == 2 { 2 } else { 1 };
        let ind = s.independent(&self.stance);
        if l.dynamics.contains(&k) {
            let dof = ind.get(k).copied().unwrap_or(k);
            return format!("dynamics residual (dof {dof})");
        }
        if l.contact.contains(&k) {
            return format!("contact acceleration of {}", foot((k - l.contact.start) / nr));
        }
        if l.friction.contains(&k) {
            return format!("friction cone of {}", foot((k - l.friction.start) / fric));
        }
        if l.clearance.contains(&k) {
            return format!("clearance of {}", s.feet.get(swing[k - l.clearance.start]).cloned().unwrap_or_default());
        }
        if l.line.contains(&k) {
            return format!("torque-speed line (eq. 9) of {}", joint((k - l.line.start) / 4));
        }
        if l.power.contains(&k) {
            return format!("power limit (eq. 24) of {}", joint((k - l.power.start) / 2));
        }
        if l.s_h.contains(&k) {
            return format!("S_H path constraint (eq. 18), term {}", k - l.s_h.start);
        }
        if l.normal.contains(&k) {
            return format!("normal force of {} (unilateral contact, eq. 6)", foot(k - l.normal.start));
        }
        if l.joint_bounds.contains(&k) {
            let r = k - l.joint_bounds.start;
            let (what, r) = if r < 6 * self.stance.len() { ("position", r) } else { ("velocity", r - 6 * self.stance.len()) };
            let side = if r % 2 == 0 { "lower" } else { "upper" };
            return format!("dependent joint {what} bound ({side}) of {}, joint {}", foot(r / 6), (r / 2) % 3);
        }
        if l.reach.contains(&k) {
            return format!("leg reach of {}", foot(k - l.reach.start));
        }
        format!("output {k}")
    }
}

fn sqrt_smooth<T: Real>(x: T, eps: f64) -> T {
    (x * x + T::from_f64(eps * eps)).sqrt()
}

impl Func for PointFn {
    fn n_in(&self) -> usize {
        let s = &self.s;
        // full DAE: the contact forces; reduced: the contact points (x, y)
        let per_foot = if s.reduced.is_some() { 2 } else { s.rows_per_foot() };
        3 * self.nx() + s.nu() + per_foot * self.stance.len() + usize::from(self.s_h)
    }

    fn eval<T: Real>(&self, ws: &mut Ws<T>, z: &[T], out: &mut Vec<T>) {
        if self.s.reduced.is_some() {
            return super::reduced::point_eval(self, ws, z, out);
        }
        let s = &self.s;
        let (model, data) = (&ws.model, &mut *ws.data);
        let nv = model.nv();
        let na = s.actuated.len();
        let nr = s.rows_per_foot();
        let (q, v, a) = (&z[..nv], &z[nv..2 * nv], &z[2 * nv..3 * nv]);
        let u = &z[3 * nv..3 * nv + s.nu()];
        let lam = &z[3 * nv + s.nu()..3 * nv + s.nu() + nr * self.stance.len()];
        let zero = T::zero();
        let _ = forward_kinematics(model, data, q, Some(v), None);
        compute_joint_jacobians(model, data);
        let mut res = [zero; crate::robots::NV];
        let mut acc = Vec::with_capacity(nr * self.stance.len());
        let mut jf = [[zero; crate::robots::NV]; 6];
        for (si, &f) in self.stance.iter().enumerate() {
            let frame = s.foot_frames[f];
            let _ = frame_jacobian(model, data, frame, ReferenceFrame::LocalWorldAligned, &mut jf);
            let d = frame_drift(model, data, frame, ReferenceFrame::LocalWorldAligned)
                .map(|m| m.lin)
                .unwrap_or(strider_firmware::spatial::Vec3::zeros());
            for (r, &ax) in s.contact_axes.iter().enumerate() {
                let l = lam[si * nr + r];
                let mut ja = d.get(ax);
                for c in 0..nv {
                    res[c] -= jf[ax][c] * l;
                    ja += jf[ax][c] * a[c];
                }
                acc.push(ja);
            }
            if s.ankle {
                let tau = u[na + f];
                for c in 0..nv {
                    res[c] -= jf[4][c] * tau;
                }
            }
        }
        let _ = rnea(model, data, q, Some(v), Some(a));
        for c in 0..nv {
            res[c] += data.tau[c];
        }
        for (k, &i) in s.actuated.iter().enumerate() {
            res[i] -= u[k];
        }
        out.extend_from_slice(&res[..nv]);
        if self.contact_rows {
            out.extend_from_slice(&acc);
        }
        let sigma = if self.s_h { z[z.len() - 1] } else { zero };
        self.path_rows(model, data, v, u, lam, sigma, out);
        self.integrands(model, data, v, u, lam, out);
    }
}

impl PointFn {
    /// The path constraints after the dynamics (friction, clearance, line,
    /// power, S_H) at the kinematics left in `data` (positions of `q`),
    /// with the full velocity `v`, controls `u` (N·m) and the stance feet's
    /// contact forces `lam` (N, [`Setup::contact_axes`] rows per foot).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn path_rows<T: Real>(&self, model: &RModel<T>, data: &mut RData<T>, v: &[T], u: &[T], lam: &[T], sigma: T, out: &mut Vec<T>) {
        let s = &self.s;
        let nr = s.rows_per_foot();
        let zero = T::zero();
        // friction (eq. 5); the normal force's sign is a variable bound (with
        // the reduced dynamics, a row of its own: `PointLayout::normal`)
        let mu = T::from_f64(s.mu);
        let nrow = s.normal_row();
        for si in 0..self.stance.len() {
            let l = &lam[si * nr..(si + 1) * nr];
            if nr == 2 {
                let t = l[1 - nrow];
                out.push(mu * l[nrow] - t);
                out.push(mu * l[nrow] + t);
            } else {
                out.push(mu * l[2] - sqrt_smooth(l[0] * l[0] + l[1] * l[1], 1e-3));
            }
        }
        // clearance of the swing feet (eq. 4)
        for f in 0..s.feet.len() {
            if !self.stance.contains(&f) {
                let z = frame_placement(model, data, s.foot_frames[f]).map(|m| m.trans.z).unwrap_or(zero);
                out.push(z - T::from_f64(self.clearance));
            }
        }
        if let Some(line) = &s.line {
            let line = strider_firmware::energy::ActuatorLine {
                gear_ratio: T::from_f64(line.gear_ratio),
                efficiency: T::from_f64(line.efficiency),
                slope: T::from_f64(line.slope),
                max_speed: T::from_f64(line.max_speed),
                peak_torque: None,
            };
            for (k, &i) in s.actuated.iter().enumerate() {
                out.extend_from_slice(&line.constraint_values(u[k], v[i]));
            }
        }
        if let Some(p) = &s.power {
            let p = strider_firmware::energy::PowerLimit { max_power: T::from_f64(p.max_power) };
            for (k, &i) in s.actuated.iter().enumerate() {
                out.extend_from_slice(&p.constraint_values(u[k], v[i]));
            }
        }
        if self.s_h {
            let _ = center_of_mass(model, data);
            let _ = centroidal_momentum(model, data);
            // the paper's two-leg rule, as the reported S_H: before the CoM
            // crosses the support line both terms, after it h_max − h_l alone
            // (its row then holds the same term twice); the switch is the one
            // place where the constraint is not smooth
            let params = ShParams::for_model(model, Vec3::new(T::from_f64(1.0), zero, zero), T::from_f64(S_H_V_TIP_MAX));
            let legs: Vec<SupportLeg<T>> = self
                .stance
                .iter()
                .filter_map(|&f| {
                    let leg = (*s.legs.get(f)?)?;
                    let foot = frame_placement(model, data, s.foot_frames[f]).ok()?.trans;
                    Some(SupportLeg { leg, foot })
                })
                .collect();
            let terms: Vec<T> = s_h(&legs, data.com, &data.hg, &params).map(|ix| ix.terms().collect()).unwrap_or_default();
            for r in 0..S_H_ROWS {
                // an undefined index (feet on one point) leaves the row at −σ
                let t = terms.get(r).or(terms.last()).copied().unwrap_or(zero);
                out.push(t - sigma);
            }
        }
    }

    /// The objective integrands (Joule power, |mechanical power|, the
    /// postural index's CoM–CoP distance², uᵀu) at the kinematics in `data`.
    pub(crate) fn integrands<T: Real>(&self, model: &RModel<T>, data: &mut RData<T>, v: &[T], u: &[T], lam: &[T], out: &mut Vec<T>) {
        let s = &self.s;
        let zero = T::zero();
        let mut joule = zero;
        if let Some(m) = &s.motor {
            let m = strider_firmware::energy::MotorGear {
                torque_constant: T::from_f64(m.torque_constant),
                resistance: T::from_f64(m.resistance),
                gear_ratio: T::from_f64(m.gear_ratio),
            };
            for &uk in u {
                joule += m.joule_power(uk);
            }
        }
        let mut power = zero;
        let mut usq = zero;
        for (k, &i) in s.actuated.iter().enumerate() {
            power += sqrt_smooth(u[k] * v[i], 1e-2);
        }
        for &uk in u {
            usq += uk * uk;
        }
        let post = if s.weights[2] > 0.0 && !self.stance.is_empty() {
            // the CoP of the normal forces against the CoM, along x
            let nr = s.rows_per_foot();
            let (mut num, mut den) = (zero, T::from_f64(1.0));
            for (si, &f) in self.stance.iter().enumerate() {
                let p = frame_placement(model, data, s.foot_frames[f]).map(|m| m.trans.x).unwrap_or(zero);
                let lz = lam[si * nr + s.normal_row()];
                num += lz * p;
                den += lz;
            }
            let _ = center_of_mass(model, data);
            (data.com.x - num / den).sq()
        } else {
            zero
        };
        out.push(joule);
        out.push(power);
        out.push(post);
        out.push(usq);
    }
}

/// Hermite-Simpson defects of one interval; inputs
/// `[q_k, v_k, a_k, q_m, v_m, a_m, q_k+1, v_k+1, a_k+1, T]`, `h = frac · T`,
/// and under `contact.hold` ([`DefectFn::hold`]) the interval's velocity
/// correction `γ` after them.
#[derive(Clone)]
pub struct DefectFn {
    /// Velocity dimension.
    pub nv: usize,
    /// The interval's share of the phase duration.
    pub frac: f64,
    /// `contact.hold`: the problem and the stance feet whose contact
    /// jacobian at `q_m` projects the correction `γ` (one input per contact
    /// row, [`Setup::contact_axes`] rows per foot) into the Simpson rule for
    /// `q`: `q_k+1 − q_k = h/6 (v_k + 4 (v_m + J(q_m)ᵀ γ) + v_k+1)`.
    pub hold: Option<(Arc<Setup>, Vec<usize>)>,
}

impl Func for DefectFn {
    fn n_in(&self) -> usize {
        9 * self.nv + 1 + self.hold.as_ref().map_or(0, |(s, feet)| s.rows_per_foot() * feet.len())
    }
    fn eval<T: Real>(&self, ws: &mut Ws<T>, z: &[T], out: &mut Vec<T>) {
        let n = self.nv;
        let g = |blk: usize, i: usize| z[blk * n + i];
        let h = z[9 * n] * T::from_f64(self.frac);
        let (half, eighth, sixth) = (T::from_f64(0.5), T::from_f64(0.125), T::from_f64(1.0 / 6.0));
        let four = T::from_f64(4.0);
        // the held feet's velocity correction Jᵀγ at the midpoint (zero
        // without `contact.hold`)
        let mut corr = [T::zero(); crate::robots::NV];
        if let Some((s, feet)) = &self.hold {
            let (model, data) = (&ws.model, &mut *ws.data);
            let _ = forward_kinematics(model, data, &z[3 * n..4 * n], None, None);
            compute_joint_jacobians(model, data);
            let gamma = &z[9 * n + 1..];
            let nr = s.rows_per_foot();
            let mut jf = [[T::zero(); crate::robots::NV]; 6];
            for (si, &f) in feet.iter().enumerate() {
                let _ = frame_jacobian(model, data, s.foot_frames[f], ReferenceFrame::LocalWorldAligned, &mut jf);
                for (r, &ax) in s.contact_axes.iter().enumerate() {
                    let gr = gamma[si * nr + r];
                    for (c, x) in corr.iter_mut().enumerate().take(n) {
                        *x += jf[ax][c] * gr;
                    }
                }
            }
        }
        // midpoint interpolation of q and v
        for i in 0..n {
            out.push(g(3, i) - half * (g(0, i) + g(6, i)) - eighth * h * (g(1, i) - g(7, i)));
        }
        for i in 0..n {
            out.push(g(4, i) - half * (g(1, i) + g(7, i)) - eighth * h * (g(2, i) - g(8, i)));
        }
        // Simpson quadrature
        for i in 0..n {
            out.push(g(6, i) - g(0, i) - sixth * h * (g(1, i) + four * (g(4, i) + corr[i]) + g(7, i)));
        }
        for i in 0..n {
            out.push(g(7, i) - g(1, i) - sixth * h * (g(2, i) + four * g(5, i) + g(8, i)));
        }
    }
}

/// Control rates of one interval (eq. 8): inputs `[u_k, u_k+1, T]`, outputs
/// `h·rate ∓ (u_k+1 − u_k) >= 0`. Controls are in scaled units.
#[derive(Clone)]
pub struct RateFn {
    /// Controls.
    pub nu: usize,
    /// Interval share.
    pub frac: f64,
    /// Largest rate (scaled units per second).
    pub rate: f64,
}

impl Func for RateFn {
    fn n_in(&self) -> usize {
        2 * self.nu + 1
    }
    fn eval<T: Real>(&self, _ws: &mut Ws<T>, z: &[T], out: &mut Vec<T>) {
        let h = z[2 * self.nu] * T::from_f64(self.frac * self.rate);
        for i in 0..self.nu {
            let du = z[self.nu + i] - z[i];
            out.push(h - du);
            out.push(h + du);
        }
    }
}

/// At a phase start, inputs `[q, v]`: the height of the feet that touch down
/// (`= 0`), and, after an impact, the contact velocities of all stance feet (`= 0`).
#[derive(Clone)]
pub struct StartFn {
    /// The problem.
    pub s: Arc<Setup>,
    /// Feet that touch down.
    pub new_feet: Vec<usize>,
    /// Stance feet whose velocity is constrained.
    pub still_feet: Vec<usize>,
}

impl Func for StartFn {
    fn n_in(&self) -> usize {
        2 * self.s.model.nv()
    }
    fn eval<T: Real>(&self, ws: &mut Ws<T>, z: &[T], out: &mut Vec<T>) {
        let s = &self.s;
        let (model, data) = (&ws.model, &mut *ws.data);
        let nv = model.nv();
        let (q, v) = (&z[..nv], &z[nv..2 * nv]);
        let _ = forward_kinematics(model, data, q, Some(v), None);
        compute_joint_jacobians(model, data);
        for &f in &self.new_feet {
            out.push(frame_placement(model, data, s.foot_frames[f]).map(|m| m.trans.z).unwrap_or(T::zero()));
        }
        foot_velocities(s, &self.still_feet, model, data, v, out);
    }
}

/// The slide bound of the stance feet (`contact.max_slide`): inputs
/// `[q₀, q_k]` (the phase's first point and a later grid point), outputs per
/// foot of `feet` the dimensionless `1 − |p_f(q_k) − p_f(q₀)|² / max_slide²`
/// (`≥ 0`: the foot within `max_slide` of where the phase started; the
/// distance along the contact axes).
#[derive(Clone)]
pub struct SlideFn {
    /// The problem.
    pub s: Arc<Setup>,
    /// The stance feet.
    pub feet: Vec<usize>,
    /// The bound, m.
    pub max_slide: f64,
}

impl Func for SlideFn {
    fn n_in(&self) -> usize {
        2 * self.s.model.nv()
    }
    fn eval<T: Real>(&self, ws: &mut Ws<T>, z: &[T], out: &mut Vec<T>) {
        let s = &self.s;
        let (model, data) = (&ws.model, &mut *ws.data);
        let nv = model.nv();
        let p0 = foot_positions(s, &self.feet, model, data, &z[..nv]);
        let p = foot_positions(s, &self.feet, model, data, &z[nv..2 * nv]);
        let inv2 = T::from_f64(1.0 / (self.max_slide * self.max_slide));
        for (p, p0) in p.iter().zip(&p0) {
            let mut d2 = T::zero();
            for &ax in &s.contact_axes {
                let d = p.get(ax) - p0.get(ax);
                d2 += d * d;
            }
            out.push(T::one() - d2 * inv2);
        }
    }
}

/// The stance feet held at a later grid point of their phase
/// (`contact.hold`): inputs `[q₀, q_k, v_k]` (the phase's first point and
/// the grid point), outputs per foot of `feet` the displacement
/// `p_f(q_k) − p_f(q₀)` (m) and then the velocity `J_f(q_k) v_k` (m/s),
/// along [`Setup::contact_axes`], all `= 0`.
#[derive(Clone)]
pub struct HoldFn {
    /// The problem.
    pub s: Arc<Setup>,
    /// The stance feet.
    pub feet: Vec<usize>,
}

impl Func for HoldFn {
    fn n_in(&self) -> usize {
        3 * self.s.model.nv()
    }
    fn eval<T: Real>(&self, ws: &mut Ws<T>, z: &[T], out: &mut Vec<T>) {
        let s = &self.s;
        let (model, data) = (&ws.model, &mut *ws.data);
        let nv = model.nv();
        let p0 = foot_positions(s, &self.feet, model, data, &z[..nv]);
        let p = foot_positions(s, &self.feet, model, data, &z[nv..2 * nv]);
        for (p, p0) in p.iter().zip(&p0) {
            for &ax in &s.contact_axes {
                out.push(p.get(ax) - p0.get(ax));
            }
        }
        // the jacobians at q_k, which the last kinematics left in `data`
        compute_joint_jacobians(model, data);
        foot_velocities(s, &self.feet, model, data, &z[2 * nv..3 * nv], out);
    }
}

/// The contact velocities `J_f(q) v` (m/s) of `feet` along
/// [`Setup::contact_axes`], pushed onto `out`, with the joint jacobians at
/// `q` already in `data`.
fn foot_velocities<T: Real>(s: &Setup, feet: &[usize], model: &RModel<T>, data: &mut RData<T>, v: &[T], out: &mut Vec<T>) {
    let mut jf = [[T::zero(); crate::robots::NV]; 6];
    for &f in feet {
        let _ = frame_jacobian(model, data, s.foot_frames[f], ReferenceFrame::LocalWorldAligned, &mut jf);
        for &ax in &s.contact_axes {
            let mut x = T::zero();
            for (j, vc) in jf[ax].iter().zip(v) {
                x += *j * *vc;
            }
            out.push(x);
        }
    }
}

/// The world positions of the frames of `feet` at `q` (m), by forward
/// kinematics into `data`.
fn foot_positions<T: Real>(s: &Setup, feet: &[usize], model: &RModel<T>, data: &mut RData<T>, q: &[T]) -> Vec<Vec3<T>> {
    let _ = forward_kinematics(model, data, q, None, None);
    feet.iter().map(|&f| frame_placement(model, data, s.foot_frames[f]).map(|m| m.trans).unwrap_or(Vec3::zeros())).collect()
}

/// The impact (eq. 7): inputs `[q, v⁻, v⁺, Λ]`, outputs `M(q)(v⁺ − v⁻) − Jᵀ Λ`.
#[derive(Clone)]
pub struct ImpactFn {
    /// The problem.
    pub s: Arc<Setup>,
    /// Feet in contact after the impact (their impulses).
    pub feet: Vec<usize>,
}

impl Func for ImpactFn {
    fn n_in(&self) -> usize {
        3 * self.s.model.nv() + self.s.rows_per_foot() * self.feet.len()
    }
    fn eval<T: Real>(&self, ws: &mut Ws<T>, z: &[T], out: &mut Vec<T>) {
        let nv = ws.model.nv();
        let mut dv = [T::zero(); crate::robots::NV];
        for i in 0..nv {
            dv[i] = z[2 * nv + i] - z[nv + i];
        }
        impact_residual(&self.s, &self.feet, &ws.model, &mut ws.data, &z[..nv], &dv[..nv], &z[3 * nv..], out);
    }
}

/// The impact residual (eq. 7) `M(q) Δv − Σ Jᵀ Λ` at `q` for the velocity
/// jump `dv` and the impulses `lam` (N·s, [`Setup::contact_axes`] rows per
/// foot of `feet`): `nv` rows into `out`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn impact_residual<T: Real>(
    s: &Setup,
    feet: &[usize],
    model: &RModel<T>,
    data: &mut RData<T>,
    q: &[T],
    dv: &[T],
    lam: &[T],
    out: &mut Vec<T>,
) {
    let nv = model.nv();
    let nr = s.rows_per_foot();
    let _ = generalized_gravity(model, data, q);
    let g: Vec<T> = data.g[..nv].to_vec();
    let _ = rnea(model, data, q, None, Some(dv));
    let mut res: Vec<T> = (0..nv).map(|i| data.tau[i] - g[i]).collect();
    let _ = forward_kinematics(model, data, q, None, None);
    compute_joint_jacobians(model, data);
    let mut jf = [[T::zero(); crate::robots::NV]; 6];
    for (si, &f) in feet.iter().enumerate() {
        let _ = frame_jacobian(model, data, s.foot_frames[f], ReferenceFrame::LocalWorldAligned, &mut jf);
        for (r, &ax) in s.contact_axes.iter().enumerate() {
            for c in 0..nv {
                res[c] -= jf[ax][c] * lam[si * nr + r];
            }
        }
    }
    out.extend_from_slice(&res);
}

/// Linear rows `Σ c·z` over its inputs (`rows[r] = [(input, coefficient)]`) plus a constant.
#[derive(Clone)]
pub struct LinFn {
    /// Number of inputs.
    pub n: usize,
    /// The rows.
    pub rows: Vec<Vec<(usize, f64)>>,
}

impl Func for LinFn {
    fn n_in(&self) -> usize {
        self.n
    }
    fn eval<T: Real>(&self, _ws: &mut Ws<T>, z: &[T], out: &mut Vec<T>) {
        for r in &self.rows {
            let mut x = T::zero();
            for &(i, c) in r {
                x += z[i] * T::from_f64(c);
            }
            out.push(x);
        }
    }
}

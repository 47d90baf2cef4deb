//! The reduced dynamics of Sect. 2.4 (eq. 12-13) in the transcription
//! (`dynamics.reduced`): in each phase the stance legs' joints are dependent
//! states, and the collocated ODE has the independent states only.
//!
//! Per point of a phase with `n_s` feet down the variables are `q₁`, `q̇₁`,
//! `q̈₁` (each `nv − 3 n_s`: for the quadruped in an amble 12 + 12 states
//! instead of 18 + 18) and, per phase, the contact point `(x, y)` of each
//! stance foot on the ground (`z = 0`). The point function expands the state
//! by the analytic leg inverse kinematics (eq. 12,
//! [`strider_firmware::reduced::Partition`]) and imposes the reduced
//! equations of motion (eq. 13) in implicit form, by RNEA (see
//! [`point_eval`]); the contact forces are its outputs, not variables, so
//! the unilateral contact (eq. 6) becomes a row, and so do the
//! dependent joints' position and velocity bounds and the legs' reach (the
//! monitor that keeps the state where the inverse kinematics is defined).
//!
//! At a phase boundary [`LinkFn`] expands both sides: the coordinates that
//! are independent after the boundary continue (or jump by the impact,
//! eq. 7), the new stance feet's contact points are where the feet touched
//! down, a touching-down foot is at the ground.
//!
//! Guesses, warm starts and grid refinement go through the full DAE
//! transcription of the same problem: [`restrict`] takes a full point to a
//! reduced one, [`expand`] the other way; a solved reduced gait is reported
//! in full coordinates.

use std::sync::Arc;

use super::ad::{Func, Ws};
use super::funcs::{impact_residual, PointFn};
use super::setup::Setup;
use super::transcription::Transcription;
use crate::robots::{RobotData, NB, NV};
use strider_firmware::dynamics::{forward_kinematics, frame_drift, frame_jacobian, frame_placement, rnea, ContactData, ReferenceFrame};
use strider_firmware::model::{Data, Model};
use strider_firmware::reduced::{LegChain, Partition, Stance};
use strider_firmware::scalar::Real;
use strider_firmware::spatial::{Mat3, Vec3};

/// The smallest reach margin of a stance leg ([`LegChain::reach`],
/// dimensionless) the path constraint keeps: 0.1 % short of a stretched leg
/// (a knee bent about 5° for equal thigh and shank), where the leg jacobian
/// is still regular. Knee bounds in the problem can keep it further away.
pub const REACH_MARGIN: f64 = 1e-3;

fn cast_leg<T: Real>(l: &LegChain<f64>) -> LegChain<T> {
    LegChain {
        hip_body: l.hip_body,
        knee_body: l.knee_body,
        parent_body: l.parent_body,
        foot_frame: l.foot_frame,
        hip: l.hip.cast(),
        thigh: T::from_f64(l.thigh),
        shank: T::from_f64(l.shank),
        bend: l.bend,
        idx_q: l.idx_q,
        idx_v: l.idx_v,
    }
}

/// The partition over the problem's four legs, in scalar `T`.
fn partition<T: Real>(s: &Setup) -> Option<Partition<T, 4>> {
    let legs = s.reduced.as_ref()?;
    match legs.as_slice() {
        [a, b, c, d] => Some(Partition::new([cast_leg(a), cast_leg(b), cast_leg(c), cast_leg(d)])),
        _ => None,
    }
}

/// The stance of the feet `feet` with contact points `pc` (`x, y` per foot
/// in `feet` order, m; on the ground, `z = 0`).
fn stance_of<T: Real>(feet: &[usize], pc: &[T]) -> Stance<T, 4> {
    let mut st: Stance<T, 4> = [None; 4];
    for (si, &f) in feet.iter().enumerate() {
        if let Some(slot) = st.get_mut(f) {
            *slot = Some(Vec3::new(pc[2 * si], pc[2 * si + 1], T::zero()));
        }
    }
    st
}

fn nan_fill<T: Real>(out: &mut Vec<T>, n: usize) {
    out.extend(std::iter::repeat_n(T::from_f64(f64::NAN), n));
}

/// Full `q`, `q̇`, the contact forces and `Z q̈` (see [`evaluate`]).
type Expanded<T> = ([T; NV], [T; NV], Vec<T>, Vec<T>);

/// `(q, q̇)` in full coordinates, the contact forces (N, 3 per foot in
/// `feet` order) and `Z q̈` of the reduced state `(q₁, q̇₁)` under the feet
/// `feet` held at `pc`, with joint forces `tau` (nv): eq. 12-13. Leaves the
/// kinematics of `(q, q̇)` in `data`. `None` where the leg inverse
/// kinematics or the dynamics are undefined.
#[allow(clippy::too_many_arguments)]
fn evaluate<T: Real>(
    part: &Partition<T, 4>,
    model: &Model<T, NB, NV>,
    data: &mut Data<T, NB, NV>,
    cd: &mut ContactData<T, 12, NV>,
    feet: &[usize],
    pc: &[T],
    q1: &[T],
    v1: &[T],
    tau: &[T],
) -> Option<Expanded<T>> {
    let nv = model.nv();
    let st = stance_of(feet, pc);
    let (mut q, mut v) = ([T::zero(); NV], [T::zero(); NV]);
    let mut qdd1 = vec![T::zero(); q1.len()];
    part.reduced_dynamics(model, data, cd, &st, q1, v1, tau, &mut q[..nv], &mut v[..nv], &mut qdd1).ok()?;
    // cd.lambda holds the feet in leg (foot index) order
    let mut order = feet.to_vec();
    order.sort_unstable();
    let mut lam = Vec::with_capacity(3 * feet.len());
    for f in feet {
        let r = order.iter().position(|g| g == f)?;
        lam.extend_from_slice(&cd.lambda[3 * r..3 * r + 3]);
    }
    forward_kinematics(model, data, &q[..nv], Some(&v[..nv]), None).ok()?;
    Some((q, v, lam, qdd1))
}

/// `(q, q̇)` in full coordinates of the reduced state `(q₁, q̇₁)` under the
/// feet `feet` held at `pc` (eq. 12), leaving the kinematics of `(q, q̇)`
/// and the joint jacobians in `data`; `None` outside the legs' reach.
#[allow(clippy::too_many_arguments)]
fn expand_qv<T: Real>(
    part: &Partition<T, 4>,
    model: &Model<T, NB, NV>,
    data: &mut Data<T, NB, NV>,
    feet: &[usize],
    pc: &[T],
    q1: &[T],
    v1: &[T],
) -> Option<([T; NV], [T; NV])> {
    let nv = model.nv();
    let st = stance_of(feet, pc);
    let (mut q, mut v) = ([T::zero(); NV], [T::zero(); NV]);
    part.expand(model, data, &st, q1, v1, &mut q[..nv], &mut v[..nv]).ok()?;
    Some((q, v))
}

/// `a⁻¹ b` by Cramer's rule; `None` for a singular (or NaN) `a`.
#[allow(clippy::neg_cmp_op_on_partial_ord)] // `!(x > ε)` is true for NaN too
fn solve3<T: Real>(a: &Mat3<T>, b: Vec3<T>) -> Option<Vec3<T>> {
    let det = a.det();
    if !(det.abs() > T::from_f64(1e-12)) {
        return None;
    }
    let (c0, c1, c2) = (a.col(0), a.col(1), a.col(2));
    Some(Vec3::new(Mat3::from_cols(b, c1, c2).det() / det, Mat3::from_cols(c0, b, c2).det() / det, Mat3::from_cols(c0, c1, b).det() / det))
}

/// [`PointFn`] with the reduced dynamics: inputs `[q₁, q̇₁, q̈₁, u, p_c, (σ)]`.
///
/// The reduced equations of motion (eq. 13) in implicit form, by one RNEA
/// pass and no mass matrix: with the state expanded (eq. 12) and the
/// dependent accelerations from the stance feet's acceleration constraint
/// (`J_c,2 q̈₂ = −J_c,1 q̈₁ − J̇ q̇`, leg by leg), the residual
/// `r = RNEA(q, q̇, q̈) − B u` must be `Σ Jᵀ λ`. A stance leg's own joint rows
/// give its foot's force, `λ = J_c,2⁻ᵀ r₂`; the independent rows are then the
/// `n₁` equations `r₁ − J_c,1ᵀ λ = 0`, which is `Nᵀ r = 0` for the null-space
/// basis `N = [I; −J_c,2⁻¹ J_c,1]` of the contact constraints.
pub(crate) fn point_eval<T: Real>(f: &PointFn, ws: &mut Ws<T>, z: &[T], out: &mut Vec<T>) {
    let s = &f.s;
    let nv = ws.model.nv();
    let ind = s.independent(&f.stance);
    let n1 = ind.len();
    let nu = s.nu();
    let ns = f.stance.len();
    let nout = f.layout().integrands.end;
    let (q1, v1, a1) = (&z[..n1], &z[n1..2 * n1], &z[2 * n1..3 * n1]);
    let u = &z[3 * n1..3 * n1 + nu];
    let pc = &z[3 * n1 + nu..3 * n1 + nu + 2 * ns];
    let sigma = if f.s_h { z[z.len() - 1] } else { T::zero() };
    let Some(part) = partition::<T>(s) else { return nan_fill(out, nout) };
    let (model, data) = (&ws.model, &mut *ws.data);
    let Some((q, v)) = expand_qv(&part, model, data, &f.stance, pc, q1, v1) else { return nan_fill(out, nout) };
    // q̈: the independent entries, then each stance leg's from its foot's
    // acceleration constraint (a foot's jacobian has no other leg's columns)
    let mut a = [T::zero(); NV];
    for (k, &i) in ind.iter().enumerate() {
        a[i] = a1[k];
    }
    let mut jfs = Vec::with_capacity(ns);
    for &ft in &f.stance {
        let leg = &part.legs[ft];
        let mut jf = [[T::zero(); NV]; 6];
        if frame_jacobian(model, data, leg.foot_frame, ReferenceFrame::LocalWorldAligned, &mut jf).is_err() {
            return nan_fill(out, nout);
        }
        let Ok(drift) = frame_drift(model, data, leg.foot_frame, ReferenceFrame::LocalWorldAligned) else { return nan_fill(out, nout) };
        let mut b = Vec3::zeros() - drift.lin;
        for c in 0..nv {
            if c < leg.idx_v || c >= leg.idx_v + 3 {
                b -= Vec3::new(jf[0][c], jf[1][c], jf[2][c]).scale(a[c]);
            }
        }
        let col = |k: usize| Vec3::new(jf[0][leg.idx_v + k], jf[1][leg.idx_v + k], jf[2][leg.idx_v + k]);
        let j2 = Mat3::from_cols(col(0), col(1), col(2));
        let Some(a2) = solve3(&j2, b) else { return nan_fill(out, nout) };
        a[leg.idx_v..leg.idx_v + 3].copy_from_slice(&a2.to_array());
        jfs.push((jf, j2));
    }
    if rnea(model, data, &q[..nv], Some(&v[..nv]), Some(&a[..nv])).is_err() {
        return nan_fill(out, nout);
    }
    let mut r = [T::zero(); NV];
    r[..nv].copy_from_slice(&data.tau[..nv]);
    for (k, &i) in s.actuated.iter().enumerate() {
        r[i] -= u[k];
    }
    let mut lam = Vec::with_capacity(3 * ns);
    for (&ft, (_, j2)) in f.stance.iter().zip(&jfs) {
        let leg = &part.legs[ft];
        let r2 = Vec3::new(r[leg.idx_v], r[leg.idx_v + 1], r[leg.idx_v + 2]);
        let Some(l) = solve3(&j2.transpose(), r2) else { return nan_fill(out, nout) };
        lam.extend_from_slice(&l.to_array());
    }
    for &i in &ind {
        let mut x = r[i];
        for (si, (jf, _)) in jfs.iter().enumerate() {
            for ax in 0..3 {
                x -= jf[ax][i] * lam[3 * si + ax];
            }
        }
        out.push(x);
    }
    f.path_rows(model, data, &v[..nv], u, &lam, sigma, out);
    for si in 0..ns {
        out.push(lam[3 * si + 2]);
    }
    for (bounds, x) in [(&s.q_bounds, &q), (&s.v_bounds, &v)] {
        for &ft in &f.stance {
            let leg = &part.legs[ft];
            for k in 0..3 {
                let i = leg.idx_v + k;
                out.push(x[i] - T::from_f64(bounds[i][0]));
                out.push(T::from_f64(bounds[i][1]) - x[i]);
            }
        }
    }
    for (si, &ft) in f.stance.iter().enumerate() {
        let leg = &part.legs[ft];
        let p = data.o_m_i[leg.parent_body].act_inv_point(Vec3::new(pc[2 * si], pc[2 * si + 1], T::zero()));
        out.push(leg.reach(p) - T::from_f64(REACH_MARGIN));
    }
    f.integrands(model, data, &v[..nv], u, &lam, out);
}

/// A phase boundary with the reduced dynamics. Inputs: the previous phase's
/// last point `[q₁, q̇₁]` and contact points, this phase's first point
/// `[q₁, q̇₁]` and contact points, and at an impact the impulses `Λ`
/// (N·s, 3 per stance foot of this phase). Outputs, all `= 0`:
/// * the coordinates independent in this phase, `q_i − sign_i q⁻_perm(i)`
///   (the forward coordinate skipped at the cycle's wrap, as in the full
///   transcription);
/// * per stance foot of this phase, its contact point relative to the base,
///   `x` and `y`, against the foot's position before the boundary (mirrored
///   at a half cycle's wrap); and, for a foot that touches down, its height;
/// * without an impact the independent velocities continue; with one, the
///   impact `M(q)(v⁺ − v⁻) − Jᵀ Λ` (eq. 7) in the previous phase's frame,
///   `v⁺` from this phase's state (whose stance feet are then still).
#[derive(Clone)]
pub struct LinkFn {
    /// The problem.
    pub s: Arc<Setup>,
    /// The previous phase's stance feet.
    pub prev: Vec<usize>,
    /// This phase's stance feet.
    pub this: Vec<usize>,
    /// Feet of this phase that touch down (this phase's indices).
    pub new_feet: Vec<usize>,
    /// The cycle's wrap (last phase → first): the forward coordinate is free.
    pub wrap: bool,
    /// The half cycle's mirror map applies.
    pub mirror: bool,
    /// An impact at the boundary.
    pub impact: bool,
}

impl LinkFn {
    /// The foot `f` of this phase in the previous phase's frame.
    fn map_foot(&self, f: usize) -> usize {
        if self.mirror {
            self.s.foot_perm[f]
        } else {
            f
        }
    }

    /// Number of outputs.
    pub fn n_out(&self) -> usize {
        let nv = self.s.model.nv();
        let n1 = self.s.independent(&self.this).len();
        let pos = n1 - usize::from(self.wrap) + 2 * self.this.len() + self.new_feet.len();
        pos + if self.impact { nv } else { n1 }
    }
}

impl Func for LinkFn {
    fn n_in(&self) -> usize {
        let np = self.s.independent(&self.prev).len();
        let nt = self.s.independent(&self.this).len();
        2 * np + 2 * self.prev.len() + 2 * nt + 2 * self.this.len() + if self.impact { 3 * self.this.len() } else { 0 }
    }

    fn eval<T: Real>(&self, ws: &mut Ws<T>, z: &[T], out: &mut Vec<T>) {
        let s = &self.s;
        let nv = ws.model.nv();
        let ip = s.independent(&self.prev);
        let it = s.independent(&self.this);
        let (np, nt) = (ip.len(), it.len());
        let mut o = 0;
        let mut take = move |n: usize| {
            o += n;
            &z[o - n..o]
        };
        let (q1p, v1p, pcp) = (take(np), take(np), take(2 * self.prev.len()));
        let (q1t, v1t, pct) = (take(nt), take(nt), take(2 * self.this.len()));
        let lam = take(if self.impact { 3 * self.this.len() } else { 0 });
        let Some(part) = partition::<T>(s) else { return nan_fill(out, self.n_out()) };
        let (model, data) = (&ws.model, &mut *ws.data);
        // before: full state, base and the feet of this phase (in the previous frame)
        let Some((qp, vp)) = expand_qv(&part, model, data, &self.prev, pcp, q1p, v1p) else {
            return nan_fill(out, self.n_out());
        };
        let base_p = data.o_m_i[0].trans;
        let mut feet_p = Vec::with_capacity(self.this.len());
        for &f in &self.this {
            let Ok(m) = frame_placement(model, data, s.foot_frames[self.map_foot(f)]) else { return nan_fill(out, self.n_out()) };
            feet_p.push(m.trans);
        }
        let Some((qt, vt)) = expand_qv(&part, model, data, &self.this, pct, q1t, v1t) else {
            return nan_fill(out, self.n_out());
        };
        let base_t = data.o_m_i[0].trans;
        let (perm, sign): (Vec<usize>, Vec<f64>) = if self.mirror { (s.perm.clone(), s.sign.clone()) } else { ((0..nv).collect(), vec![1.0; nv]) };
        for &i in &it {
            if self.wrap && i == s.x_index {
                continue;
            }
            out.push(qt[i] - T::from_f64(sign[i]) * qp[perm[i]]);
        }
        // world vectors mirror as the base translation does
        let wsign = [sign[0], sign[1], sign[2]];
        for (si, &f) in self.this.iter().enumerate() {
            let rel = feet_p[si] - base_p;
            out.push(pct[2 * si] - base_t.x - T::from_f64(wsign[0]) * rel.x);
            out.push(pct[2 * si + 1] - base_t.y - T::from_f64(wsign[1]) * rel.y);
            if self.new_feet.contains(&f) {
                out.push(feet_p[si].z);
            }
        }
        if self.impact {
            let mut dv = [T::zero(); NV];
            for i in 0..nv {
                dv[i] = T::from_f64(sign[i]) * vt[perm[i]] - vp[i];
            }
            let feet: Vec<usize> = self.this.iter().map(|&f| self.map_foot(f)).collect();
            impact_residual(s, &feet, model, data, &qp[..nv], &dv[..nv], lam, out);
        } else {
            for &i in &it {
                out.push(vt[i] - T::from_f64(sign[i]) * vp[perm[i]]);
            }
        }
    }
}

/// A point of a reduced phase near the robot standing on its feet `feet`
/// (the centre of the random points the transcription samples its sparsity
/// patterns at: far from it the inverse kinematics is undefined):
/// `[q₁, q̇₁ = 0, q̈₁ = 0]` and the feet's contact points.
pub(crate) fn sample_state(s: &Setup, feet: &[usize]) -> (Vec<f64>, Vec<f64>) {
    let q = super::guess::standing(s);
    let mut data = Box::new(RobotData::new());
    let _ = forward_kinematics(&s.model, &mut data, &q, None, None);
    let ind = s.independent(feet);
    let mut x: Vec<f64> = ind.iter().map(|&i| q[i]).collect();
    x.resize(3 * ind.len(), 0.0);
    let mut pc = Vec::new();
    for &f in feet {
        let p = frame_placement(&s.model, &data, s.foot_frames[f]).map(|m| m.trans).unwrap_or(Vec3::zeros());
        pc.extend([p.x, p.y]);
    }
    (x, pc)
}

/// The reduced point of `red` (a reduced transcription) from the point `xf`
/// of `full`, the full DAE transcription of the same problem on the same
/// grid: the independent entries of every point, the contact points as the
/// mean of the stance feet's positions over the phase, the rest copied.
///
/// The full DAE lets a stance foot drift within its phase (by the
/// collocation error), so the mean can be out of the leg's reach at some
/// point of the phase, where the inverse kinematics is undefined. Such a
/// contact point is moved into reach ([`into_reach`]); one that every point
/// reaches with the margin [`REACH_MARGIN`] is kept as it is, so that
/// `restrict(expand(x)) = x`.
pub fn restrict(full: &Transcription, xf: &[f64], red: &Transcription) -> Vec<f64> {
    let s = &*red.s;
    let nv = s.model.nv();
    let mut x = vec![0.0; red.n];
    let mut data = Box::new(RobotData::new());
    let legs: &[LegChain<f64>] = s.reduced.as_deref().map_or(&[], |l| l.as_slice());
    for (pr, pf) in red.phases.iter().zip(&full.phases) {
        let ind = s.independent(&pr.stance);
        let n1 = ind.len();
        let mut pc = vec![0.0; 2 * pr.stance.len()];
        // each stance leg's hip in the world frame at every point of the phase
        let mut hips: Vec<Vec<Vec3<f64>>> = vec![Vec::with_capacity(2 * pr.n + 1); pr.stance.len()];
        for j in 0..=2 * pr.n {
            let (o, of) = (pr.q(j), pf.q(j));
            for (k, &i) in ind.iter().enumerate() {
                for b in 0..3 {
                    let r = o + b * n1 + k;
                    x[r] = xf[of + b * nv + i].clamp(red.xl[r], red.xu[r]);
                }
            }
            let _ = forward_kinematics(&s.model, &mut data, &xf[of..of + nv], None, None);
            for (si, &f) in pr.stance.iter().enumerate() {
                if let Ok(m) = frame_placement(&s.model, &data, s.foot_frames[f]) {
                    pc[2 * si] += m.trans.x / (2 * pr.n + 1) as f64;
                    pc[2 * si + 1] += m.trans.y / (2 * pr.n + 1) as f64;
                }
                if let (Some(leg), Some(h)) = (legs.get(f), hips.get_mut(si)) {
                    if let Some(base) = data.o_m_i.get(leg.parent_body) {
                        h.push(base.act_point(leg.hip));
                    }
                }
            }
        }
        for (si, &f) in pr.stance.iter().enumerate() {
            if let (Some(leg), Some(h)) = (legs.get(f), hips.get(si)) {
                let c = into_reach([pc[2 * si], pc[2 * si + 1]], h, leg.thigh + leg.shank);
                pc[2 * si..2 * si + 2].copy_from_slice(&c);
            }
        }
        if let Some(p0) = pr.pc {
            x[p0..p0 + pc.len()].copy_from_slice(&pc);
        }
    }
    copy_shared(full, xf, red, &mut x);
    x
}

/// A contact point `c` (`x, y` on the ground, m) that a stretched leg of
/// length `reach` (thigh + shank, m) from each of the hip positions `hips`
/// (world frame, m) reaches: `c` itself when every hip reaches it with the
/// margin [`REACH_MARGIN`], else `c` moved into the intersection of the
/// discs that each hip reaches with twice that margin, by alternating
/// projections (at most 200 sweeps; a hip higher than the leg reaches with
/// that margin is skipped: no contact point serves it). The folded-leg
/// limit is not checked: a stance foot under its hip is far from it.
fn into_reach(c: [f64; 2], hips: &[Vec3<f64>], reach: f64) -> [f64; 2] {
    let dist = |c: [f64; 2], h: &Vec3<f64>| ((c[0] - h.x).powi(2) + (c[1] - h.y).powi(2) + h.z * h.z).sqrt();
    if hips.iter().all(|h| dist(c, h) <= reach * (1.0 - REACH_MARGIN)) {
        return c;
    }
    let r_max = reach * (1.0 - 2.0 * REACH_MARGIN);
    let mut c = c;
    for _ in 0..200 {
        let mut moved = false;
        for h in hips {
            let r2 = r_max * r_max - h.z * h.z;
            if r2 <= 0.0 {
                continue;
            }
            let (dx, dy) = (c[0] - h.x, c[1] - h.y);
            let d = (dx * dx + dy * dy).sqrt();
            let r = r2.sqrt();
            if d > r {
                let k = r / d * (1.0 - 1e-12);
                c = [h.x + dx * k, h.y + dy * k];
                moved = true;
            }
        }
        if !moved {
            break;
        }
    }
    c
}

/// Copy the variables that the full and the reduced transcription of one
/// problem on one grid share (controls, durations, impulses, σ) from `a`'s
/// point `xa` into `b`'s point `xb`.
fn copy_shared(a: &Transcription, xa: &[f64], b: &Transcription, xb: &mut [f64]) {
    let nu = a.s.nu();
    for (pa, pb) in a.phases.iter().zip(&b.phases) {
        let nuv = (pa.n + 1) * nu;
        xb[pb.u0..pb.u0 + nuv].copy_from_slice(&xa[pa.u0..pa.u0 + nuv]);
        for (&i, &j) in pb.tk.iter().zip(&pa.tk) {
            xb[i] = xa[j];
        }
    }
    for (ib, ia) in b.impulses.iter().zip(&a.impulses) {
        if let (Some((fb, r)), Some((fa, _))) = (ib, ia) {
            xb[*fb..fb + r].copy_from_slice(&xa[*fa..fa + r]);
        }
    }
    if let (Some(i), Some(j)) = (b.sigma, a.sigma) {
        xb[i] = xa[j];
    }
}

/// The full DAE transcription of `red`'s problem on its grid, and the point
/// `x` of `red` in it: every point expanded by eq. 12, its `q̈` and contact
/// forces from the constrained dynamics (eq. 13), the rest copied. A point
/// where the expansion fails (a foot out of its leg's reach) keeps the
/// independent entries and zeros elsewhere.
pub fn expand(red: &Transcription, x: &[f64]) -> (Transcription, Vec<f64>) {
    let s = &*red.s;
    let sf = Arc::new(s.full());
    let fracs: Vec<Vec<f64>> = red.phases.iter().map(|pv| pv.frac.clone()).collect();
    let full = Transcription::new(sf, &fracs);
    let nv = s.model.nv();
    let nu = s.nu();
    let fs = s.mass * s.g;
    let mut xf = vec![0.0; full.n];
    let mut data = Box::new(RobotData::new());
    let mut cd: Box<ContactData<f64, 12, NV>> = Box::default();
    let Some(part) = partition::<f64>(s) else { return (full, xf) };
    for (pr, pf) in red.phases.iter().zip(&full.phases) {
        let ind = s.independent(&pr.stance);
        let n1 = ind.len();
        let pc: Vec<f64> = pr.pc.map(|p0| x[p0..p0 + 2 * pr.stance.len()].to_vec()).unwrap_or_default();
        for j in 0..=2 * pr.n {
            let (o, of) = (pr.q(j), pf.q(j));
            let k = j / 2;
            let mut tau = [0.0; NV];
            for (c, &i) in s.actuated.iter().enumerate() {
                let u = if j % 2 == 0 { x[pr.u(k, nu) + c] } else { 0.5 * (x[pr.u(k, nu) + c] + x[pr.u(k + 1, nu) + c]) };
                tau[i] = u * s.u_scale;
            }
            let (q1, v1) = (&x[o..o + n1], &x[o + n1..o + 2 * n1]);
            match evaluate(&part, &s.model, &mut data, &mut cd, &pr.stance, &pc, q1, v1, &tau[..nv]) {
                Some((q, v, lam, _)) => {
                    xf[of..of + nv].copy_from_slice(&q[..nv]);
                    xf[of + nv..of + 2 * nv].copy_from_slice(&v[..nv]);
                    xf[of + 2 * nv..of + 3 * nv].copy_from_slice(&cd.ddq[..nv]);
                    for (r, l) in lam.iter().enumerate() {
                        xf[of + 3 * nv + r] = l / fs;
                    }
                }
                None => {
                    for (kk, &i) in ind.iter().enumerate() {
                        for b in 0..3 {
                            xf[of + b * nv + i] = x[o + b * n1 + kk];
                        }
                    }
                }
            }
        }
    }
    copy_shared(red, x, &full, &mut xf);
    (full, xf)
}


#[cfg(test)]
mod tests {
    use super::*;

    fn dist(c: [f64; 2], h: &Vec3<f64>) -> f64 {
        ((c[0] - h.x).powi(2) + (c[1] - h.y).powi(2) + h.z * h.z).sqrt()
    }

    #[test]
    fn a_contact_point_in_reach_is_kept() {
        let hips = [Vec3::new(0.0, 0.0, 0.1), Vec3::new(0.05, 0.01, 0.1)];
        let c = [0.02, 0.0];
        assert_eq!(into_reach(c, &hips, 0.15), c);
    }

    #[test]
    fn a_contact_point_out_of_reach_moves_into_every_hips_reach() {
        // a hip moving 6 cm forward at 10 cm height, leg 0.14 m: the discs
        // on the ground have radius 9.8 cm; a contact point 5 cm behind the
        // first hip is 11 cm behind the last one
        let hips: Vec<Vec3<f64>> = (0..7).map(|k| Vec3::new(0.01 * k as f64, 0.0, 0.1)).collect();
        let reach = 0.14;
        let c = [-0.05, 0.0];
        assert!(dist(c, &hips[6]) > reach * (1.0 - REACH_MARGIN));
        let p = into_reach(c, &hips, reach);
        for h in &hips {
            let d = dist(p, h);
            assert!(d <= reach * (1.0 - 2.0 * REACH_MARGIN) + 1e-12, "{d} from {h:?}");
        }
        // moved no further than it had to: onto the last hip's disc
        assert!((dist(p, &hips[6]) - reach * (1.0 - 2.0 * REACH_MARGIN)).abs() < 1e-9);
        assert!(p[0] > c[0] && p[1].abs() < 1e-12);
    }

    #[test]
    fn a_hip_above_the_legs_length_is_skipped() {
        let hips = [Vec3::new(0.0, 0.0, 0.1), Vec3::new(0.0, 0.0, 0.2)];
        let p = into_reach([0.2, 0.0], &hips, 0.15);
        assert!(dist(p, &hips[0]) <= 0.15 * (1.0 - 2.0 * REACH_MARGIN) + 1e-12);
        assert!(p.iter().all(|x| x.is_finite()));
    }
}

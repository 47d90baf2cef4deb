//! The heuristic initial guess (Sect. 4.2), interpolation of a solution onto
//! a new grid (warm start, continuation) and the local error that decides
//! where a grid is refined.
//!
//! The guess: the base moves at the target speed at a constant height, level;
//! each stance foot stays where it landed (under the base at the middle of its
//! stance); a swing foot travels from its liftoff point to its next touchdown
//! point on an arc; the joint angles follow by inverse kinematics of each leg
//! (damped Gauss-Newton on the foot frame Jacobian), the velocities and
//! accelerations by differences in time, and the torques and contact forces
//! by least squares from inverse dynamics, `B u + Jᵀ λ = M q̈ + nle`.

use nalgebra::{DMatrix, DVector};

use super::ad::Ad;
use super::funcs::{Kind, PointFn};
use super::setup::{Setup, SpeedMode};
use super::transcription::Transcription;
use crate::robots::{RobotData, NV};
use strider_firmware::dynamics::{
    compute_joint_jacobians, forward_kinematics, frame_jacobian, frame_placement, rnea, ReferenceFrame,
};

/// Parameters of the heuristic guess.
#[derive(Debug, Clone, Copy)]
pub struct GuessParams {
    /// Step length (m): distance the base travels in a half cycle.
    pub step_length: Option<f64>,
    /// Crouch fraction.
    pub crouch: Option<f64>,
}

/// The guess's speed and step length (m/s, m).
pub fn speed_and_step(s: &Setup, p: &GuessParams) -> (f64, f64) {
    let v = match s.speed {
        SpeedMode::Fixed(v) => v,
        SpeedMode::Free(lo, hi) => (0.5f64).clamp(lo, hi),
    };
    let d = p.step_length.unwrap_or((0.1 + 0.5 * (v - 0.2)).max(0.1));
    (v, d)
}

/// The standing configuration the guess starts from ([`Setup::stand`]).
pub(crate) fn standing(s: &Setup) -> Vec<f64> {
    s.stand.clone()
}

/// A standing configuration of `model`: the built-in robot's own standing
/// posture (`builtin` = `"biped"` or `"quadruped"`), else the neutral
/// configuration; then the joint
/// angles of `posture` (velocity index, rad), and the base moved vertically
/// (world z, or the planar model's height coordinate with `contact_rows` =
/// 2) until the lowest foot of `foot_frames` is at z = 0.
pub(crate) fn standing_posture(
    model: &crate::robots::RobotModel,
    builtin: Option<&str>,
    foot_frames: &[usize],
    contact_rows: usize,
    posture: &[(usize, f64)],
) -> Vec<f64> {
    let nv = model.nv();
    let own = match builtin {
        Some("biped") if nv == 7 => Some(crate::robots::biped::standing_configuration().to_vec()),
        Some("quadruped") if nv == 18 => Some(crate::robots::quadruped::standing_configuration().to_vec()),
        _ => None,
    };
    let on_ground = own.is_some() && posture.is_empty();
    let mut q = own.unwrap_or_else(|| {
        let mut q = vec![0.0; nv];
        let _ = model.neutral(&mut q);
        q
    });
    for &(i, a) in posture {
        if let Some(x) = q.get_mut(i) {
            *x = a;
        }
    }
    if on_ground {
        return q;
    }
    let mut data = Box::new(RobotData::new());
    let _ = forward_kinematics(model, &mut data, &q, None, None);
    let low = foot_frames
        .iter()
        .filter_map(|&f| frame_placement(model, &data, f).ok().map(|m| m.trans.z))
        .fold(f64::INFINITY, f64::min);
    let zi = if contact_rows == 2 { 1 } else { 2 };
    if low.is_finite() {
        q[zi] -= low;
    }
    q
}

/// The dofs (velocity indices, root excluded) that move foot frame `frame`.
fn leg_dofs(s: &Setup, frame: usize) -> Vec<usize> {
    let m = &s.model;
    let mut b = m.frames[frame].body;
    let mut out = Vec::new();
    while b != usize::MAX && b != 0 && b < m.bodies.len() {
        let body = &m.bodies[b];
        for k in 0..body.nv() {
            out.push(body.idx_v + k);
        }
        b = body.parent;
    }
    out
}

/// Foot world positions at time `t` of a cycle.
struct Schedule {
    /// (start, end, stance) over one full period.
    phases: Vec<(f64, f64, Vec<usize>)>,
    period: f64,
}

impl Schedule {
    fn in_stance(&self, f: usize, t: f64) -> bool {
        let t = t.rem_euclid(self.period);
        self.phases.iter().any(|(a, b, st)| t >= *a - 1e-12 && t <= *b + 1e-12 && st.contains(&f))
    }
    /// The stance stretch of foot `f` containing or around `t`: (last stance
    /// start, last stance end) before-or-at `t`, and the next stance start/end.
    fn stretches(&self, f: usize) -> Vec<(f64, f64)> {
        // contiguous stance stretches over three periods, merged
        let mut s: Vec<(f64, f64)> = Vec::new();
        for k in -1..=1 {
            let off = k as f64 * self.period;
            for (a, b, st) in &self.phases {
                if st.contains(&f) {
                    let (a, b) = (a + off, b + off);
                    if let Some(last) = s.last_mut() {
                        if (last.1 - a).abs() < 1e-9 {
                            last.1 = b;
                            continue;
                        }
                    }
                    s.push((a, b));
                }
            }
        }
        s
    }
}

fn smooth_step(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * (3.0 - 2.0 * s)
}

/// Targets of the feet at time `t`.
fn foot_targets(s: &Setup, sch: &Schedule, rel: &[[f64; 3]], v: f64, lift: f64, t: f64) -> Vec<[f64; 3]> {
    (0..s.feet.len())
        .map(|f| {
            let st = sch.stretches(f);
            if st.is_empty() {
                return [v * t + rel[f][0], rel[f][1], lift];
            }
            let pos = |(a, b): (f64, f64)| v * 0.5 * (a + b) + rel[f][0];
            if sch.in_stance(f, t) {
                let cur = st.iter().copied().find(|&(a, b)| t >= a - 1e-9 && t <= b + 1e-9).unwrap_or(st[0]);
                [pos(cur), rel[f][1], 0.0]
            } else {
                let prev = st.iter().copied().filter(|&(_, b)| b <= t + 1e-9).last().unwrap_or(st[0]);
                let next = st.iter().copied().find(|&(a, _)| a >= t - 1e-9).unwrap_or(prev);
                let span = (next.0 - prev.1).max(1e-9);
                let sf = ((t - prev.1) / span).clamp(0.0, 1.0);
                let x = pos(prev) + (pos(next) - pos(prev)) * smooth_step(sf);
                [x, rel[f][1], lift * 4.0 * sf * (1.0 - sf)]
            }
        })
        .collect()
}

/// Solve the leg angles of `q` (base fixed) so that the feet reach `targets`.
fn ik(s: &Setup, data: &mut RobotData, q: &mut [f64], targets: &[[f64; 3]]) {
    let nv = s.model.nv();
    let mut jf = [[0.0; NV]; 6];
    for _ in 0..30 {
        let _ = forward_kinematics(&s.model, data, q, None, None);
        compute_joint_jacobians(&s.model, data);
        let mut worst: f64 = 0.0;
        for (f, &frame) in s.foot_frames.iter().enumerate() {
            let dofs = leg_dofs(s, frame);
            let p = frame_placement(&s.model, data, frame).map(|m| m.trans).unwrap_or(strider_firmware::spatial::Vec3::zeros());
            let _ = frame_jacobian(&s.model, data, frame, ReferenceFrame::LocalWorldAligned, &mut jf);
            let axes = &s.contact_axes;
            let jm = DMatrix::from_fn(axes.len(), dofs.len(), |r, c| jf[axes[r]][dofs[c]]);
            let e = DVector::from_fn(axes.len(), |r, _| targets[f][axes[r]] - p.get(axes[r]));
            worst = worst.max(e.amax());
            let jt = jm.transpose();
            let a = &jt * &jm + DMatrix::identity(dofs.len(), dofs.len()) * 1e-6;
            if let Some(dq) = a.lu().solve(&(&jt * e)) {
                for (c, &i) in dofs.iter().enumerate() {
                    q[i] += dq[c].clamp(-0.3, 0.3);
                    let [lo, hi] = s.q_bounds[i];
                    q[i] = q[i].clamp(lo + 1e-3, hi - 1e-3);
                }
            }
        }
        if worst < 1e-12 {
            break;
        }
    }
    let _ = nv;
}

/// The heuristic guess on `tr`'s grid.
pub fn heuristic(tr: &Transcription, gp: &GuessParams) -> Vec<f64> {
    let s = &*tr.s;
    let nv = s.model.nv();
    let nu = s.nu();
    let nr = s.rows_per_foot();
    let (v, d) = speed_and_step(s, gp);
    let dist = if s.half { d } else { 2.0 * d };
    let total = dist / v;
    let shares: f64 = tr.phases.iter().map(|p| p.n as f64).sum();
    let durations: Vec<f64> = tr
        .phases
        .iter()
        .zip(&s.phases)
        .map(|(pv, ph)| (total * pv.n as f64 / shares).clamp(ph.duration[0], ph.duration[1]))
        .collect();
    // one full period of the schedule
    let mut sch = Schedule { phases: Vec::new(), period: 0.0 };
    let mut t = 0.0;
    let halves = if s.half { 2 } else { 1 };
    for h in 0..halves {
        for (p, ph) in s.phases.iter().enumerate() {
            let st = if h == 1 { ph.stance.iter().map(|&f| s.foot_perm[f]).collect() } else { ph.stance.clone() };
            sch.phases.push((t, t + durations[p], st));
            t += durations[p];
        }
    }
    sch.period = t;
    let speed = dist / durations.iter().sum::<f64>();
    let q_stand = standing(s);
    let mut data = Box::new(RobotData::new());
    let _ = forward_kinematics(&s.model, &mut data, &q_stand, None, None);
    let zi = if nr == 2 { 1 } else { 2 };
    let h_stand = q_stand[zi];
    let rel: Vec<[f64; 3]> = s
        .foot_frames
        .iter()
        .map(|&f| {
            let p = frame_placement(&s.model, &data, f).map(|m| m.trans).unwrap_or(strider_firmware::spatial::Vec3::zeros());
            [p.x - q_stand[0], if nr == 2 { 0.0 } else { p.y - q_stand[1] }, 0.0]
        })
        .collect();
    let crouch = gp.crouch.unwrap_or(0.02);
    let h0 = (h_stand * h_stand - 0.25 * d * d).max(0.25 * h_stand * h_stand).sqrt() * (1.0 - crouch);
    // swing arc: 1.5 × the clearance, at least 3 cm (a human-sized leg) or a
    // tenth of the hip height for a small robot
    let lift = (1.5 * s.clearance).max(0.03f64.min(0.1 * h_stand));
    let base = |t: f64, q: &mut [f64]| {
        q[0] = speed * t;
        q[zi] = h0;
    };
    let mut q_ik = q_stand.clone();
    let mut qt = |t: f64, q_ik: &mut Vec<f64>| -> Vec<f64> {
        base(t, q_ik);
        let tg = foot_targets(s, &sch, &rel, speed, lift, t);
        ik(s, &mut data, q_ik, &tg);
        q_ik.clone()
    };
    let mut x = vec![0.0; tr.n];
    let mut t0 = 0.0;
    let mut data2 = Box::new(RobotData::new());
    let mut jf = [[0.0; NV]; 6];
    for (p, pv) in tr.phases.iter().enumerate() {
        let tp = durations[p];
        let dt = 1e-3 * tp;
        for j in 0..=2 * pv.n {
            let t = t0 + pv.s(j) * tp;
            // one-sided differences at the phase ends, central inside
            let (ta, tb, tc) = if j == 0 {
                (t, t + dt, t + 2.0 * dt)
            } else if j == 2 * pv.n {
                (t - 2.0 * dt, t - dt, t)
            } else {
                (t - dt, t, t + dt)
            };
            let qa = qt(ta, &mut q_ik);
            let qb = qt(tb, &mut q_ik);
            let qc = qt(tc, &mut q_ik);
            let q = qt(t, &mut q_ik);
            let vel: Vec<f64> = (0..nv)
                .map(|i| if j == 0 { (-3.0 * qa[i] + 4.0 * qb[i] - qc[i]) / (2.0 * dt) } else if j == 2 * pv.n { (qa[i] - 4.0 * qb[i] + 3.0 * qc[i]) / (2.0 * dt) } else { (qc[i] - qa[i]) / (2.0 * dt) })
                .collect();
            let acc: Vec<f64> = (0..nv).map(|i| (qa[i] - 2.0 * qb[i] + qc[i]) / (dt * dt)).collect();
            let o = pv.q(j);
            for i in 0..nv {
                x[o + i] = q[i].clamp(tr.xl[o + i], tr.xu[o + i]);
                x[o + nv + i] = vel[i].clamp(tr.xl[o + nv + i], tr.xu[o + nv + i]);
                x[o + 2 * nv + i] = acc[i].clamp(-s.a_bound, s.a_bound);
            }
            // inverse dynamics by least squares
            let _ = rnea(&s.model, &mut data2, &q, Some(&vel), Some(&acc));
            let tau: Vec<f64> = data2.tau[..nv].to_vec();
            let _ = forward_kinematics(&s.model, &mut data2, &q, Some(&vel), None);
            compute_joint_jacobians(&s.model, &mut data2);
            let na = s.actuated.len();
            let nank = if s.ankle { pv.stance.len() } else { 0 };
            let nc = nr * pv.stance.len();
            let ny = na + nank + nc;
            let mut a = DMatrix::<f64>::zeros(nv, ny);
            for (k, &i) in s.actuated.iter().enumerate() {
                a[(i, k)] = 1.0;
            }
            for (si, &f) in pv.stance.iter().enumerate() {
                let _ = frame_jacobian(&s.model, &data2, s.foot_frames[f], ReferenceFrame::LocalWorldAligned, &mut jf);
                for c in 0..nv {
                    if nank > 0 {
                        a[(c, na + si)] = jf[4][c];
                    }
                    for (r, &ax) in s.contact_axes.iter().enumerate() {
                        a[(c, na + nank + si * nr + r)] = jf[ax][c];
                    }
                }
            }
            let b = DVector::from_column_slice(&tau);
            let at = a.transpose();
            let y = (&at * &a + DMatrix::identity(ny, ny) * 1e-6)
                .lu()
                .solve(&(&at * b))
                .unwrap_or_else(|| DVector::zeros(ny));
            let fs = s.mass * s.g;
            for r in 0..nc {
                let val = y[na + nank + r] / fs;
                let idx = o + 3 * nv + r;
                x[idx] = if r % nr == s.normal_row() { val.max(0.05) } else { val }.clamp(tr.xl[idx], tr.xu[idx]);
            }
            if j % 2 == 0 {
                let uo = pv.u(j / 2, nu);
                for k in 0..na {
                    x[uo + k] = (y[k] / s.u_scale).clamp(tr.xl[uo + k], tr.xu[uo + k]);
                }
                if nank > 0 {
                    for (si, &f) in pv.stance.iter().enumerate() {
                        x[uo + na + f] = (y[na + si] / s.u_scale).clamp(tr.xl[uo + na + f], tr.xu[uo + na + f]);
                    }
                }
            }
        }
        for &tv in &pv.tk {
            x[tv] = tp;
        }
        t0 += tp;
    }
    for (first, rows) in tr.impulses.iter().flatten() {
        for r in 0..*rows {
            x[first + r] = if r % nr == s.normal_row() { 0.05 } else { 0.0 };
        }
    }
    x
}

fn hermite(p0: f64, m0: f64, p1: f64, m1: f64, t: f64) -> f64 {
    let (t2, t3) = (t * t, t * t * t);
    (2.0 * t3 - 3.0 * t2 + 1.0) * p0 + (t3 - 2.0 * t2 + t) * m0 + (-2.0 * t3 + 3.0 * t2) * p1 + (t3 - t2) * m1
}

fn quad(a: f64, m: f64, b: f64, t: f64) -> f64 {
    a * 2.0 * (t - 0.5) * (t - 1.0) - m * 4.0 * t * (t - 1.0) + b * 2.0 * t * (t - 0.5)
}

/// The state of phase `p` of `tr`'s solution `x` at phase fraction `sf`, as
/// a point vector `[q, v, a, λ]` and the controls `u`.
pub fn sample(tr: &Transcription, x: &[f64], p: usize, sf: f64) -> (Vec<f64>, Vec<f64>) {
    let s = &*tr.s;
    let nv = s.model.nv();
    let nu = s.nu();
    let pv = &tr.phases[p];
    let mut k = 0;
    let mut start = 0.0;
    while k + 1 < pv.n && start + pv.frac[k] < sf {
        start += pv.frac[k];
        k += 1;
    }
    let tau = ((sf - start) / pv.frac[k]).clamp(0.0, 1.0);
    let h = x[pv.t] * pv.frac[k];
    let (a0, am, a1) = (pv.q(2 * k), pv.q(2 * k + 1), pv.q(2 * k + 2));
    let mut pt = vec![0.0; pv.psz];
    for i in 0..nv {
        pt[i] = hermite(x[a0 + i], h * x[a0 + nv + i], x[a1 + i], h * x[a1 + nv + i], tau);
        pt[nv + i] = hermite(x[a0 + nv + i], h * x[a0 + 2 * nv + i], x[a1 + nv + i], h * x[a1 + 2 * nv + i], tau);
    }
    for i in 2 * nv..pv.psz {
        pt[i] = quad(x[a0 + i], x[am + i], x[a1 + i], tau);
    }
    let (u0, u1) = (pv.u(k, nu), pv.u(k + 1, nu));
    let u = (0..nu).map(|c| x[u0 + c] * (1.0 - tau) + x[u1 + c] * tau).collect();
    (pt, u)
}

/// Interpolate the solution `x_old` of `old` onto `new`'s grid (same problem).
pub fn regrid(old: &Transcription, x_old: &[f64], new: &Transcription) -> Vec<f64> {
    let nu = new.s.nu();
    let mut x = vec![0.0; new.n];
    for (p, pv) in new.phases.iter().enumerate() {
        for j in 0..=2 * pv.n {
            let (pt, u) = sample(old, x_old, p, pv.s(j));
            x[pv.q(j)..pv.q(j) + pv.psz].copy_from_slice(&pt);
            if j % 2 == 0 {
                let o = pv.u(j / 2, nu);
                x[o..o + nu].copy_from_slice(&u);
            }
        }
        for &tv in &pv.tk {
            x[tv] = x_old[old.phases[p].t];
        }
    }
    for (a, b) in new.impulses.iter().zip(&old.impulses) {
        if let (Some((fa, r)), Some((fb, _))) = (a, b) {
            x[*fa..fa + r].copy_from_slice(&x_old[*fb..fb + r]);
        }
    }
    x
}

/// Move a point `x_old` of `old` onto `new`, the transcription of the same
/// problem on the same grid with `contact.hold` flipped: every variable is
/// copied as it is, the velocity corrections `γ` that only `new` has start
/// at 0, those that only `old` has are dropped. `None` if the two layouts
/// differ in more than the `γ` blocks.
pub fn across_hold(old: &Transcription, x_old: &[f64], new: &Transcription) -> Option<Vec<f64>> {
    let others = |tr: &Transcription| -> Vec<usize> {
        let gamma = tr.gamma_vars();
        (0..tr.n).filter(|i| !gamma.iter().any(|g| g.contains(i))).collect()
    };
    let (from, to) = (others(old), others(new));
    if from.len() != to.len() || x_old.len() != old.n || old.phases.len() != new.phases.len() {
        return None;
    }
    if old.phases.iter().zip(&new.phases).any(|(a, b)| a.n != b.n || a.psz != b.psz || a.frac != b.frac) {
        return None;
    }
    let mut x = vec![0.0; new.n];
    for (&i, &j) in from.iter().zip(&to) {
        x[j] = x_old[i];
    }
    Some(x)
}

/// The local error of each interval of each phase: the largest dynamics and
/// contact residual (in units of the robot's weight) of the interpolated
/// solution at the quarter points, where collocation does not enforce it.
pub fn local_errors(tr: &Transcription, x: &[f64]) -> Vec<Vec<f64>> {
    let s = &tr.s;
    let nv = s.model.nv();
    let nu = s.nu();
    let fs = s.mass * s.g;
    let mut ad = Ad::new(&s.model);
    let mut out = Vec::new();
    tr.phases
        .iter()
        .enumerate()
        .map(|(p, pv)| {
            let f = PointFn { s: s.clone(), stance: pv.stance.clone(), clearance: 0.0, s_h: false, contact_rows: true };
            let kinds = f.kinds();
            let mut start = 0.0;
            (0..pv.n)
                .map(|k| {
                    let mut e: f64 = 0.0;
                    for tq in [0.25, 0.75] {
                        let (pt, u) = sample(tr, x, p, start + tq * pv.frac[k]);
                        let mut z = pt[..3 * nv].to_vec();
                        z.extend(u.iter().map(|v| v * s.u_scale));
                        z.extend(pt[3 * nv..].iter().map(|l| l * fs));
                        ad.value(&f, &z, &mut out);
                        for (r, kd) in kinds.iter().enumerate() {
                            if *kd == Kind::Eq {
                                e = e.max(out[r].abs() / if r < nv { fs } else { 1.0 });
                            }
                        }
                    }
                    start += pv.frac[k];
                    let _ = nu;
                    e
                })
                .collect()
        })
        .collect()
}

/// Refine a grid to `target` intervals in total by splitting the intervals of
/// largest error (a split interval's halves get a sixteenth of its error:
/// Hermite-Simpson is fourth order).
pub fn refine(fracs: &[Vec<f64>], errors: &[Vec<f64>], target: usize) -> Vec<Vec<f64>> {
    let mut items: Vec<Vec<(f64, f64)>> =
        fracs.iter().zip(errors).map(|(f, e)| f.iter().copied().zip(e.iter().copied()).collect()).collect();
    let mut count: usize = items.iter().map(|v| v.len()).sum();
    while count < target {
        let mut best = (0, 0, -1.0);
        for (p, v) in items.iter().enumerate() {
            for (k, &(_, e)) in v.iter().enumerate() {
                if e > best.2 {
                    best = (p, k, e);
                }
            }
        }
        let (p, k, _) = best;
        let (f, e) = items[p][k];
        items[p][k] = (0.5 * f, e / 16.0);
        items[p].insert(k + 1, (0.5 * f, e / 16.0));
        count += 1;
    }
    items.into_iter().map(|v| v.into_iter().map(|(f, _)| f).collect()).collect()
}

/// A uniform grid of `total` intervals split over the phases by their grid shares.
pub fn uniform(shares: &[f64], total: usize) -> Vec<Vec<f64>> {
    let sum: f64 = shares.iter().sum();
    let mut counts: Vec<usize> = shares.iter().map(|s| ((s / sum) * total as f64).floor().max(2.0) as usize).collect();
    let mut k = 0;
    while counts.iter().sum::<usize>() < total {
        counts[k % shares.len()] += 1;
        k += 1;
    }
    counts.into_iter().map(|n| vec![1.0 / n as f64; n]).collect()
}

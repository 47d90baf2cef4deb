//! The open-loop replay of an optimized gait (used by `strider optimize
//! --simulate` and `strider demo`), with its own feed-forward torques
//! (linear between grid points, as collocated):
//!
//! * the **whole cycle** from the collocated start: how far an open-loop
//!   walk drifts from its plan. An unstable gait (all of them, open loop)
//!   leaves it exponentially, so this is a measure of instability, not of
//!   the transcription's accuracy;
//! * **segment by segment** (multiple shooting): each span between two
//!   interval midpoints simulated from the collocated state at its start
//!   and compared with the collocated state at its end. That difference is
//!   the collocation's own error (RK4 at 1 kHz is far more accurate), of
//!   4th order in the interval length for Hermite-Simpson, so it is the
//!   check that the simulated walk follows the collocated one within what
//!   the grid can resolve. Midpoints, not grid points, bound the spans so
//!   that the impacts (at phase boundaries, on grid points) fall inside;
//! * the **largest Floquet multiplier** of the stroboscopic cycle map at the
//!   first midpoint, from the product of the spans' transition matrices
//!   (each by central differences about the collocated state, perturbed
//!   states projected onto the stance contacts). One cycle of an unstable
//!   gait magnifies any finite-difference step out of the linear range (the
//!   biped walks grow ~2.7× per interval), the short spans do not.

use serde::Serialize;

use super::stability::DEFAULT_V_TIP_MAX;
use super::Solution;
use crate::sim::floquet::{max_floquet_multiplier, monodromy_fd};
use crate::sim::{ContactState, SimConfig, Simulator};
use strider_firmware::dynamics::ContactKind;

/// The open-loop simulation of one optimized cycle.
#[derive(Debug, Clone, Serialize)]
pub struct SimCheck {
    /// Period simulated (s).
    pub period_s: f64,
    /// Whole-cycle replay: the largest |q_sim − q_opt| over the actuated
    /// joints at the grid points of the cycle (rad), up to where it stopped.
    pub max_joint_deviation_rad: f64,
    /// Why the whole-cycle replay stopped before the end of the cycle.
    pub whole_cycle_error: Option<String>,
    /// Base height difference after one cycle (m): the vertical base
    /// coordinate (z in 3-D, the second in the sagittal plane).
    pub end_height_deviation_m: f64,
    /// Largest Floquet multiplier (modulus) of the simulated cycle map, open
    /// loop, from the product of the spans' transition matrices.
    pub max_floquet_multiplier: Option<f64>,
    /// Why the Floquet analysis failed, if it did.
    pub floquet_error: Option<String>,
    /// Smallest S_H of the simulated cycle (kg·m²/s).
    pub min_s_h_simulated: Option<f64>,
    /// Segment replay: the largest joint difference at the end of a span
    /// between interval midpoints simulated from the collocated state (rad).
    pub segment_max_joint_deviation_rad: Option<f64>,
    /// Segment replay: the largest base-position difference at a span end (m).
    pub segment_max_base_deviation_m: Option<f64>,
    /// Spans of the segment replay (two per interval of the full cycle).
    pub segments: usize,
    /// Why the segment replay failed, if it did.
    pub segment_error: Option<String>,
    /// Wall time of the simulation and the monodromy matrix (s).
    pub seconds: f64,
}

/// The simulator of a robot model.
type ReplaySim = Simulator<{ crate::robots::NB }, { crate::robots::NV }>;

/// A collocated state of the full cycle: time (s), `q`, `v`, the feet on
/// the ground (indices).
type Point = (f64, Vec<f64>, Vec<f64>, Vec<usize>);

/// The collocated states at the interval midpoints of the full cycle (the
/// second half mirrored for a half-cycle gait), in time order, and the base
/// travel of one full cycle (m).
fn midpoints(sol: &Solution) -> (Vec<Point>, f64) {
    let tr = &sol.tr;
    let s = &*tr.s;
    let x = &sol.x;
    let nv = s.model.nv();
    let mut pts = Vec::new();
    let mut t0 = 0.0;
    for pv in &tr.phases {
        let tp = x[pv.t];
        for k in 0..pv.n {
            let o = pv.q(2 * k + 1);
            pts.push((t0 + pv.s(2 * k + 1) * tp, x[o..o + nv].to_vec(), x[o + nv..o + 2 * nv].to_vec(), pv.stance.clone()));
        }
        t0 += tp;
    }
    let d = tr.distance(x);
    if s.half {
        let second: Vec<Point> = pts
            .iter()
            .map(|(t, q, v, st)| {
                let mut q = s.mirror(q);
                q[s.x_index] += d;
                let st = (0..s.feet.len()).filter(|&f| st.contains(&s.foot_perm[f])).collect();
                (t + t0, q, s.mirror(v), st)
            })
            .collect();
        pts.extend(second);
        (pts, 2.0 * d)
    } else {
        (pts, d)
    }
}

/// The open-loop simulator of the gait: its feet, its friction, the
/// collocated torques of the full cycle (linear between grid points,
/// periodic in time).
fn replay_simulator(sol: &Solution) -> anyhow::Result<(ReplaySim, Vec<crate::optimize::output::TrajectoryPoint>, f64)> {
    let s = &*sol.tr.s;
    let pts = sol.trajectory(true);
    let period = pts.last().map(|p| p.t).unwrap_or(0.0);
    anyhow::ensure!(period > 0.0, "empty cycle");
    let times: Vec<f64> = pts.iter().map(|p| p.t).collect();
    let torques: Vec<Vec<f64>> = pts.iter().map(|p| p.u.clone()).collect();
    let actuated = s.actuated.clone();
    let na = actuated.len();
    let feet: Vec<(&str, ContactKind)> = s.feet.iter().map(|f| (f.as_str(), ContactKind::Point)).collect();
    let cfg = SimConfig { mu: s.mu, ..SimConfig::default() };
    let mut sim = Simulator::new(s.model.clone(), &feet, cfg)?;
    sim.set_controller(move |t: f64, _q: &[f64], _v: &[f64], _c: &[ContactState], out: &mut [f64]| {
        let t = t.rem_euclid(period);
        let k = times.partition_point(|&x| x <= t).clamp(1, times.len() - 1);
        let (ta, tb) = (times[k - 1], times[k]);
        let w = if tb > ta { ((t - ta) / (tb - ta)).clamp(0.0, 1.0) } else { 0.0 };
        for (c, &i) in actuated.iter().enumerate().take(na) {
            out[i] = torques[k - 1][c] * (1.0 - w) + torques[k][c] * w;
        }
    });
    Ok((sim, pts, period))
}

/// The spans of the full cycle: start time (s), collocated start `q`, `v`,
/// stance feet, length (s), collocated end `q`. The last span wraps to the
/// first midpoint of the next cycle.
type Span = (f64, Vec<f64>, Vec<f64>, Vec<usize>, f64, Vec<f64>);

fn spans(sol: &Solution, period: f64) -> anyhow::Result<Vec<Span>> {
    let s = &*sol.tr.s;
    let (mids, travel) = midpoints(sol);
    anyhow::ensure!(mids.len() >= 2, "too few intervals");
    Ok(mids
        .iter()
        .enumerate()
        .map(|(i, (ta, qa, va, stance))| {
            let (tb, qb) = match mids.get(i + 1) {
                Some((t, q, _, _)) => (*t, q.clone()),
                None => {
                    let (t, q, _, _) = &mids[0];
                    let mut q = q.clone();
                    q[s.x_index] += travel;
                    (t + period, q)
                }
            };
            (*ta, qa.clone(), va.clone(), stance.clone(), tb - ta, qb)
        })
        .collect())
}

/// The transition matrix of one span about its collocated start (planned
/// stance feet exactly on the ground: the collocation holds them to its
/// tolerance, 1.8e-7 m deep at a midpoint of the 20 m/min walk, deeper than
/// `set_state` accepts), and the simulated end configuration.
fn span_matrix(sim: &mut ReplaySim, model: &crate::robots::RobotModel, sp: &Span) -> anyhow::Result<(nalgebra::DMatrix<f64>, Vec<f64>)> {
    let (ta, qa, va, stance, h, _) = sp;
    let (q0, v0) = sim.onto_ground(stance, qa, va)?;
    let (q1, _) = sim.cycle_map(&q0, &v0, *ta, *h)?;
    let span = |q: &[f64], v: &[f64]| {
        let (q, v) = sim.onto_ground(stance, q, v)?;
        sim.cycle_map(&q, &v, *ta, *h)
    };
    Ok((monodromy_fd(model, span, &q0, &v0, FD_STEP)?, q1))
}

/// The finite-difference step of the transition matrices (rad, m, rad/s, m/s).
const FD_STEP: f64 = 1e-6;

/// The segment replay and the Floquet multiplier from its spans: the largest
/// joint and base differences at the span ends, the spans, and the largest
/// multiplier.
fn shooting(sol: &Solution, sim: &mut ReplaySim, period: f64) -> anyhow::Result<(f64, f64, usize, f64)> {
    let s = &*sol.tr.s;
    let nv = s.model.nv();
    // the base position coordinates: x, z in the sagittal plane; x, y, z in 3-D
    let base = if s.contact_axes.len() == 2 { 0..2 } else { 0..3 };
    let (mut dj, mut db): (f64, f64) = (0.0, 0.0);
    let mut phi = nalgebra::DMatrix::<f64>::identity(2 * nv, 2 * nv);
    let all = spans(sol, period)?;
    for sp in &all {
        let (step, q1) = span_matrix(sim, &s.model, sp)?;
        let qb = &sp.5;
        for &j in &s.actuated {
            dj = dj.max((q1[j] - qb[j]).abs());
        }
        for j in base.clone() {
            db = db.max((q1[j] - qb[j]).abs());
        }
        phi = step * phi;
    }
    Ok((dj, db, all.len(), max_floquet_multiplier(&phi)))
}

/// The transition matrix over the first `count` spans of the cycle two ways:
/// the product of the spans' matrices (as [`simulate`] does for the whole
/// cycle), and central differences over the whole horizon at once from the
/// first midpoint. They agree to first order in the collocation error while
/// the horizon is short enough for the direct differences to stay linear: the
/// check of the product.
pub fn span_product_and_direct(sol: &Solution, count: usize) -> anyhow::Result<(nalgebra::DMatrix<f64>, nalgebra::DMatrix<f64>)> {
    let s = &*sol.tr.s;
    let nv = s.model.nv();
    let (mut sim, _, period) = replay_simulator(sol)?;
    let all = spans(sol, period)?;
    anyhow::ensure!(count >= 1 && count <= all.len(), "{count} spans asked of {}", all.len());
    let mut phi = nalgebra::DMatrix::<f64>::identity(2 * nv, 2 * nv);
    for sp in &all[..count] {
        phi = span_matrix(&mut sim, &s.model, sp)?.0 * phi;
    }
    let (ta, qa, va, stance, _, _) = &all[0];
    let horizon: f64 = all[..count].iter().map(|sp| sp.4).sum();
    let (q0, v0) = sim.onto_ground(stance, qa, va)?;
    let map = |q: &[f64], v: &[f64]| {
        let (q, v) = sim.onto_ground(stance, q, v)?;
        sim.cycle_map(&q, &v, *ta, horizon)
    };
    let direct = monodromy_fd(&s.model, map, &q0, &v0, FD_STEP)?;
    Ok((phi, direct))
}

/// Simulate the optimized full cycle open loop (its own feed-forward torques,
/// linear between grid points), replay it span by span, and compute the
/// largest Floquet multiplier of the cycle map (see the module docs).
pub fn simulate(sol: &Solution) -> anyhow::Result<SimCheck> {
    let t0 = std::time::Instant::now();
    let s = &*sol.tr.s;
    let (mut sim, pts, period) = replay_simulator(sol)?;
    let (q0, v0) = (pts[0].q.clone(), pts[0].v.clone());
    // one cycle, sampled at the grid times, up to where the simulation
    // stops (a fall can end in contact chatter, see SimError::Chatter)
    let mut dev: f64 = 0.0;
    let mut traj = crate::sim::Trajectory::new(s.feet.clone());
    let mut whole_cycle_error = None;
    let mut run = |dev: &mut f64, traj: &mut crate::sim::Trajectory| -> Result<(), crate::sim::SimError> {
        sim.set_state(0.0, &q0, &v0)?;
        let mut budget = (sim.step_budget(period), 0);
        for p in pts.iter().skip(1) {
            sim.step_to(p.t, 1e-12, &mut budget)?;
            for &i in &s.actuated {
                *dev = dev.max((sim.q()[i] - p.q[i]).abs());
            }
            traj.samples.push(sim.sample()?);
        }
        Ok(())
    };
    if let Err(e) = run(&mut dev, &mut traj) {
        whole_cycle_error = Some(format!("stopped at t = {:.4} s: {e}", sim.time()));
    }
    let zi = if s.contact_axes.len() == 2 { 1 } else { 2 };
    let end_dz = sim.q()[zi] - q0[zi];
    let kinds = vec![ContactKind::Point; s.feet.len()];
    let ix = crate::sim::indices::indices(&s.model, &traj, &kinds, 0.0, DEFAULT_V_TIP_MAX);
    let (seg, mult, segment_error, floquet_error) = match shooting(sol, &mut sim, period) {
        Ok((dj, db, n, m)) => (Some((dj, db, n)), Some(m), None, None),
        Err(e) => (None, None, Some(e.to_string()), Some(format!("segment replay failed: {e}"))),
    };
    Ok(SimCheck {
        period_s: period,
        max_joint_deviation_rad: dev,
        end_height_deviation_m: end_dz,
        whole_cycle_error,
        max_floquet_multiplier: mult,
        floquet_error,
        min_s_h_simulated: ix.s_h_min.map(|(v, _)| v),
        segment_max_joint_deviation_rad: seg.map(|s| s.0),
        segment_max_base_deviation_m: seg.map(|s| s.1),
        segments: seg.map(|s| s.2).unwrap_or(0),
        segment_error,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

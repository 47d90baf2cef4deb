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
//!
//! Why the multipliers are so large (10¹⁵–10²⁶, the paper's trots 664 and
//! 630): each span's own spectral radius gives a local growth rate
//! ([`SimCheck::max_growth_rate_per_s`]), and along these cycles it is
//! nearly constant, its mode ([`SimCheck::growth_mode`]) a stance leg's knee
//! with its hip flexion. The energy-optimal gaits stand on nearly straight
//! knees (the shipped trot 0.01–0.04 rad), where the leg's jacobian is
//! singular: bending the knee by `δk` while the thigh turns by
//! `δk·l₂/(l₁+l₂)` keeps foot and hip in place to first order, so only the
//! leg's own inertia `I = I_thigh,hip a² + I_shank,foot b²` (`a = l₂/(l₁+l₂)`,
//! `b = l₁/(l₁+l₂)`) resists, and under the axial load `F` with the torques
//! fixed (open loop) the motion has the negative stiffness
//! `k = F l₁l₂/(l₁+l₂)`: it buckles at `√(k/I)`. For the trot that is
//! 87.6 and 77.1 /s for its two stance legs against 87.0 and 76.4 /s in the
//! simulator's span matrix (`tests/tests/optimize_replay.rs`); for the
//! 20 m/min biped walk (F = its weight) 28.9 /s against 28.5–29.2 /s. The
//! torso's own modes are far slower (trot 13, 9, 6 /s; biped 7.2 and
//! 2.8 /s): the legs, not the body, set the multiplier.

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
    /// The fastest local divergence along the cycle (1/s): the largest
    /// `ln ρ(Φ_k) / h_k` over the spans that keep their contacts (those
    /// across an impact are left out), `Φ_k` a span's transition matrix and
    /// `h_k` its length. The multiplier is roughly `exp` of this rate's
    /// integral over the cycle, so it says how fast the open-loop gait leaves
    /// its plan, and [`Self::growth_mode`] says what diverges.
    pub max_growth_rate_per_s: Option<f64>,
    /// Start of the span with that rate (s into the cycle).
    pub growth_time_s: Option<f64>,
    /// The coordinates that carry that span's dominant mode: the velocities
    /// with the largest components of its eigenvector (power iteration),
    /// largest first (at most three, each at least 0.3 of the largest), and
    /// the component of each (the largest +1; a negative one moves the other
    /// way). A stance knee with its hip flexion is a nearly
    /// straight stance leg buckling under its load (see the module docs).
    pub growth_mode: Vec<(String, f64)>,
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

impl SimCheck {
    /// The fastest local divergence in words: `87.0 /s at t = 0.028 s, in
    /// FL_KNEE, FL_HIP[1]`, if the span replay ran.
    pub fn growth_summary(&self) -> Option<String> {
        let rate = self.max_growth_rate_per_s?;
        let names: Vec<&str> = self.growth_mode.iter().map(|(n, _)| n.as_str()).collect();
        Some(format!("{rate:.1} /s at t = {:.3} s, in {}", self.growth_time_s.unwrap_or(0.0), names.join(", ")))
    }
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
fn shooting(sol: &Solution, sim: &mut ReplaySim, period: f64) -> anyhow::Result<Shooting> {
    let s = &*sol.tr.s;
    let nv = s.model.nv();
    // the base position coordinates: x, z in the sagittal plane; x, y, z in 3-D
    let base = if s.contact_axes.len() == 2 { 0..2 } else { 0..3 };
    let (mut dj, mut db): (f64, f64) = (0.0, 0.0);
    let mut phi = nalgebra::DMatrix::<f64>::identity(2 * nv, 2 * nv);
    let mut fastest: Option<(f64, f64, nalgebra::DMatrix<f64>)> = None;
    let all = spans(sol, period)?;
    for (i, sp) in all.iter().enumerate() {
        let (step, q1) = span_matrix(sim, &s.model, sp)?;
        let qb = &sp.5;
        for &j in &s.actuated {
            dj = dj.max((q1[j] - qb[j]).abs());
        }
        for j in base.clone() {
            db = db.max((q1[j] - qb[j]).abs());
        }
        // spans across a contact change (their impacts) are left out: the
        // rate is the smooth dynamics' own
        let smooth = all.get((i + 1) % all.len()).is_some_and(|next| next.3 == sp.3);
        let rate = max_floquet_multiplier(&step).ln() / sp.4;
        if smooth && rate.is_finite() && fastest.as_ref().is_none_or(|f| rate > f.0) {
            fastest = Some((rate, sp.0, step.clone()));
        }
        phi = step * phi;
    }
    let root_nv = nv - s.actuated.len();
    let growth = fastest.map(|(rate, t, step)| (rate, t, dominant_coordinates(&s.actuated_names, root_nv, &step)));
    Ok(Shooting { joint: dj, base: db, spans: all.len(), multiplier: max_floquet_multiplier(&phi), growth })
}

/// What [`shooting`] finds: the largest span-end differences (joints, rad;
/// base, m), the spans, the largest Floquet multiplier, and the fastest
/// span's growth rate (1/s), start (s) and mode.
struct Shooting {
    joint: f64,
    base: f64,
    spans: usize,
    multiplier: f64,
    growth: Option<(f64, f64, Vec<(String, f64)>)>,
}

/// The velocity coordinates of the dominant mode of a transition matrix
/// `phi` (`2nv × 2nv`, tangent `[δq; δv]`; power iteration from a uniform
/// start, normalized to a largest velocity component of 1): at most three,
/// each at least 0.3, named `base[i]` for the first `root_nv` and by
/// `joint_names` after them.
fn dominant_coordinates(joint_names: &[String], root_nv: usize, phi: &nalgebra::DMatrix<f64>) -> Vec<(String, f64)> {
    let nv = phi.nrows() / 2;
    let mut v = nalgebra::DVector::<f64>::from_element(2 * nv, 1.0);
    for _ in 0..POWER_STEPS {
        let w = phi * &v;
        let top = w.amax();
        if !(top > 0.0 && top.is_finite()) {
            return Vec::new();
        }
        v = w / top;
    }
    let vel: Vec<f64> = (0..nv).map(|i| v[nv + i]).collect();
    let mut order: Vec<usize> = (0..nv).collect();
    order.sort_by(|&a, &b| vel[b].abs().total_cmp(&vel[a].abs()));
    // signed, so that the largest component is +1 and the others' signs
    // say which way they move with it
    let top = match order.first() {
        Some(&i) if vel[i] != 0.0 => vel[i],
        _ => return Vec::new(),
    };
    order
        .into_iter()
        .take(3)
        .filter(|&i| vel[i].abs() >= 0.3 * top.abs())
        .map(|i| {
            let name = if i < root_nv { format!("base[{i}]") } else { joint_names.get(i - root_nv).cloned().unwrap_or_else(|| format!("v[{i}]")) };
            (name, vel[i] / top)
        })
        .collect()
}

/// Power iterations of [`dominant_coordinates`]: the trot's two stance legs
/// grow at 87 and 76 /s, a ratio of 1.14 per 18.5 ms span, so 200 steps
/// leave the second mode below 10⁻¹¹.
const POWER_STEPS: usize = 200;

/// One span's transition matrix about the collocated cycle.
#[derive(Debug, Clone)]
pub struct SpanTransition {
    /// Start time in the cycle (s).
    pub t: f64,
    /// Length (s).
    pub h: f64,
    /// Stance feet at the start (indices into the problem's feet).
    pub stance: Vec<usize>,
    /// `∂x(t + h)/∂x(t)`, `2nv × 2nv`, tangent coordinates `[δq; δv]`.
    pub phi: nalgebra::DMatrix<f64>,
}

/// The transition matrices of every span of the full cycle, in time order:
/// their product (last first) is the monodromy matrix of [`simulate`]. Each
/// span's own spectral radius `ρ` gives the local growth rate `ln ρ / h`
/// (1/s) along the cycle, which says where an open-loop gait diverges.
pub fn span_transitions(sol: &Solution) -> anyhow::Result<Vec<SpanTransition>> {
    let s = &*sol.tr.s;
    let (mut sim, _, period) = replay_simulator(sol)?;
    spans(sol, period)?
        .iter()
        .map(|sp| Ok(SpanTransition { t: sp.0, h: sp.4, stance: sp.3.clone(), phi: span_matrix(&mut sim, &s.model, sp)?.0 }))
        .collect()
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
    let (seg, mult, growth, segment_error, floquet_error) = match shooting(sol, &mut sim, period) {
        Ok(r) => (Some((r.joint, r.base, r.spans)), Some(r.multiplier), r.growth, None, None),
        Err(e) => (None, None, None, Some(e.to_string()), Some(format!("segment replay failed: {e}"))),
    };
    Ok(SimCheck {
        period_s: period,
        max_joint_deviation_rad: dev,
        end_height_deviation_m: end_dz,
        whole_cycle_error,
        max_floquet_multiplier: mult,
        floquet_error,
        max_growth_rate_per_s: growth.as_ref().map(|g| g.0),
        growth_time_s: growth.as_ref().map(|g| g.1),
        growth_mode: growth.map(|g| g.2).unwrap_or_default(),
        min_s_h_simulated: ix.s_h_min.map(|(v, _)| v),
        segment_max_joint_deviation_rad: seg.map(|s| s.0),
        segment_max_base_deviation_m: seg.map(|s| s.1),
        segments: seg.map(|s| s.2).unwrap_or(0),
        segment_error,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::dominant_coordinates;
    use nalgebra::DMatrix;

    /// The dominant mode of a transition matrix is found and named: one base
    /// coordinate and two joints, the largest eigenvalue (3) with the
    /// eigenvector `δv = (0, 1, −0.5)` (the joints), a slower mode (2) along
    /// the base's velocity.
    #[test]
    fn the_dominant_mode_is_named_by_its_velocities() {
        let nv = 3;
        // columns of t: the eigenvectors; d: their eigenvalues
        let mut t = DMatrix::<f64>::identity(2 * nv, 2 * nv);
        t[(nv + 1, nv + 1)] = 1.0;
        t[(nv + 2, nv + 1)] = -0.5;
        let d = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![0.5, 0.5, 0.5, 2.0, 3.0, 0.5]));
        let phi = &t * d * t.clone().try_inverse().expect("invertible");
        let names = vec!["HIP".to_string(), "KNEE".to_string()];
        let mode = dominant_coordinates(&names, 1, &phi);
        assert_eq!(mode.len(), 2, "{mode:?}");
        assert_eq!(mode[0].0, "HIP");
        assert!((mode[0].1 - 1.0).abs() < 1e-9);
        assert_eq!(mode[1].0, "KNEE");
        assert!((mode[1].1 + 0.5).abs() < 1e-9, "{mode:?}");
        // the sign of the eigenvector does not matter: the largest is +1
        let flipped = dominant_coordinates(&names, 1, &(&phi * -1.0));
        assert!((flipped[0].1 - 1.0).abs() < 1e-9 && (flipped[1].1 + 0.5).abs() < 1e-9, "{flipped:?}");
        // a zero matrix has no mode
        assert!(dominant_coordinates(&names, 1, &DMatrix::zeros(6, 6)).is_empty());
    }
}

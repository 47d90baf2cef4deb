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
//!   the collocation's own error (Dormand-Prince to a relative 10⁻⁸ is far
//!   more accurate), of 4th order in the interval length for
//!   Hermite-Simpson, so it is the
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
//!
//! That is the open loop of fixed *torques*, the paper's. A robot whose
//! amplifiers set motor *voltages* has another one ([`Drive::Voltage`]): the
//! back-EMF of eq. 19's motor then damps every joint by `d = (G K)²/R` about
//! its planned speed. The buckling mode turns the knee by `δk` and the hip by
//! `a δk`, so it is damped by `d (1 + a²)`, and with the negative stiffness
//! `k` it grows at the positive root of `I s² + d (1 + a²) s − k = 0`
//! instead of `√(k/I)`: about `k/(d (1 + a²))` when the damping dominates.
//! [`SimCheck::voltage`] is the same analysis with that drive; on the demo
//! trots it leaves the torso's roll and pitch as the fastest mode (7.6 /s).

use serde::Serialize;

use super::stability::DEFAULT_V_TIP_MAX;
use super::output::TrajectoryPoint;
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
    /// The same span replay and Floquet analysis with the motors held at
    /// their collocated voltages ([`Drive::Voltage`]): from
    /// [`simulate_with_voltages`]; `None` from [`simulate`] and without a
    /// motor model (`actuators.motor`).
    pub voltage: Option<VoltageCheck>,
    /// Wall time of the simulation and the monodromy matrices (s).
    pub seconds: f64,
}

/// The span replay of [`SimCheck`] with the motors driven by their
/// collocated voltages instead of their torques ([`Drive::Voltage`]): the
/// open loop of a voltage-driven robot, in which the back-EMF damps the
/// stance legs' buckling (see the module docs).
#[derive(Debug, Clone, Serialize)]
pub struct VoltageCheck {
    /// The back-EMF damping `(G K)²/R` of every joint (N·m·s/rad).
    pub damping_nm_s_per_rad: f64,
    /// Largest Floquet multiplier (modulus) of the cycle map.
    pub max_floquet_multiplier: Option<f64>,
    /// As [`SimCheck::max_growth_rate_per_s`] (1/s).
    pub max_growth_rate_per_s: Option<f64>,
    /// As [`SimCheck::growth_time_s`] (s).
    pub growth_time_s: Option<f64>,
    /// As [`SimCheck::growth_mode`].
    pub growth_mode: Vec<(String, f64)>,
    /// As [`SimCheck::segment_max_joint_deviation_rad`] (rad).
    pub segment_max_joint_deviation_rad: Option<f64>,
    /// Why the analysis failed, if it did.
    pub error: Option<String>,
}

/// A growth rate, where it is and its mode in words: `87.0 /s at t = 0.028
/// s, in FL_KNEE, FL_HIP[1]`.
fn growth_words(rate: f64, time: Option<f64>, mode: &[(String, f64)]) -> String {
    let names: Vec<&str> = mode.iter().map(|(n, _)| n.as_str()).collect();
    format!("{rate:.1} /s at t = {:.3} s, in {}", time.unwrap_or(0.0), names.join(", "))
}

impl SimCheck {
    /// The fastest local divergence in words: `87.0 /s at t = 0.028 s, in
    /// FL_KNEE, FL_HIP[1]`, if the span replay ran.
    pub fn growth_summary(&self) -> Option<String> {
        Some(growth_words(self.max_growth_rate_per_s?, self.growth_time_s, &self.growth_mode))
    }
}

impl VoltageCheck {
    /// The voltage-driven multiplier and fastest divergence in words.
    pub fn summary(&self) -> String {
        match (self.max_floquet_multiplier, &self.error) {
            (Some(m), _) => format!(
                "{m:.3e} (back-EMF damping {:.3} N·m·s/rad{})",
                self.damping_nm_s_per_rad,
                self.max_growth_rate_per_s.map(|r| format!("; fastest divergence {}", growth_words(r, self.growth_time_s, &self.growth_mode))).unwrap_or_default()
            ),
            (None, Some(e)) => format!("- ({e})"),
            (None, None) => "-".into(),
        }
    }

    /// The analysis with the motors at their collocated voltages.
    fn of(sol: &Solution, period: f64) -> Self {
        let d = back_emf_damping(&sol.tr.s).unwrap_or(f64::NAN);
        let run = shooting(sol, Drive::Voltage, period);
        match run {
            Ok(r) => {
                let g = r.growth;
                VoltageCheck {
                    damping_nm_s_per_rad: d,
                    max_floquet_multiplier: Some(r.multiplier),
                    max_growth_rate_per_s: g.as_ref().map(|g| g.0),
                    growth_time_s: g.as_ref().map(|g| g.1),
                    growth_mode: g.map(|g| g.2).unwrap_or_default(),
                    segment_max_joint_deviation_rad: Some(r.joint),
                    error: None,
                }
            }
            Err(e) => VoltageCheck {
                damping_nm_s_per_rad: d,
                max_floquet_multiplier: None,
                max_growth_rate_per_s: None,
                growth_time_s: None,
                growth_mode: Vec::new(),
                segment_max_joint_deviation_rad: None,
                error: Some(e.to_string()),
            },
        }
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

/// How the replay drives the joints, open loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Drive {
    /// The collocated joint torques `u(t)`, linear between grid points: the
    /// paper's open loop (Sect. 2.5: the sensitivities of `ẋ = f(x, u(t))`).
    Torque,
    /// The collocated motor voltages. With eq. 19's DC motor behind its gear
    /// (torque constant `K`, resistance `R`, ratio `G`, inductance
    /// neglected) a joint's torque at the voltage `U` is
    /// `G K (U − G K q̇)/R`. The voltage that gives the collocated torque `u`
    /// on the collocated motion is `U(t) = R u(t)/(G K) + G K q̇_c(t)`, so
    /// with `U(t)` fixed the joint feels `u(t) + d (q̇_c(t) − q̇)`: the
    /// back-EMF damps it by `d = (G K)²/R` about its planned speed `q̇_c`
    /// (the Hermite cubic of the collocated `q̇` and `q̈` between grid
    /// points). Along the plan the two drives give the same torques, so they
    /// replay the same cycle; off it only this one resists. That is the
    /// open loop of a robot whose amplifiers set motor voltages (a
    /// torque-controlled drive, the [`Drive::Torque`] case, has a current
    /// loop that cancels the back-EMF).
    Voltage,
}

/// The back-EMF damping `(G K)²/R` (N·m·s/rad) of the problem's motor, or
/// why there is none.
fn back_emf_damping(s: &super::setup::Setup) -> anyhow::Result<f64> {
    let m = s.motor.as_ref().ok_or_else(|| anyhow::anyhow!("no actuators.motor: no motor voltage to hold"))?;
    let gk = m.gear_ratio * m.torque_constant;
    anyhow::ensure!(m.resistance > 0.0, "a motor without resistance has no finite back-EMF damping");
    Ok(gk * gk / m.resistance)
}

/// The collocated velocity at `t` between two grid points `a` and `b`
/// (`ta ≤ t ≤ tb`): the cubic Hermite of their `q̇` and `q̈` (the
/// velocity's part of Hermite-Simpson's state cubic), coordinate `i`.
fn planned_velocity(a: &TrajectoryPoint, b: &TrajectoryPoint, t: f64, i: usize) -> f64 {
    let h = b.t - a.t;
    if h <= 0.0 {
        return a.v[i];
    }
    let s = ((t - a.t) / h).clamp(0.0, 1.0);
    let (s2, s3) = (s * s, s * s * s);
    (2.0 * s3 - 3.0 * s2 + 1.0) * a.v[i] + (s3 - 2.0 * s2 + s) * h * a.a[i] + (3.0 * s2 - 2.0 * s3) * b.v[i] + (s3 - s2) * h * b.a[i]
}

/// The first integrator step under [`Drive::Voltage`], in time constants
/// of the fastest damped joint mode (dimensionless). The demo trot's largest
/// multiplier with 0.5, 1 and 2: 41.21, 41.28 and 41.22.
const VOLTAGE_STEP: f64 = 2.0;

/// An upper bound of the largest eigenvalue of the actuated block of `M(q)⁻¹`
/// (1/(kg·m²)) over the cycle's grid points (Gershgorin's, on the free
/// system: contacts only stiffen the motion), so that `d` times it bounds
/// the fastest rate at which a joint damping `d` acts.
fn damping_rate_bound(s: &super::setup::Setup, pts: &[TrajectoryPoint]) -> anyhow::Result<f64> {
    let nv = s.model.nv();
    let mut data = Box::new(crate::robots::RobotData::new());
    let mut top: f64 = 0.0;
    for p in pts {
        strider_firmware::dynamics::crba(&s.model, &mut data, &p.q).map_err(|e| anyhow::anyhow!("{e}"))?;
        let m = nalgebra::DMatrix::from_fn(nv, nv, |r, c| data.m[r][c]);
        let inv = m.try_inverse().ok_or_else(|| anyhow::anyhow!("singular mass matrix at t = {} s", p.t))?;
        let na = s.actuated.len();
        let block = nalgebra::DMatrix::from_fn(na, na, |r, c| inv[(s.actuated[r], s.actuated[c])]);
        top = top.max(block.symmetric_eigenvalues().max());
    }
    Ok(top)
}

/// What the open-loop simulator of a gait is built from, taken out of the
/// [`Solution`] so that threads can each build their own: the robot, its
/// feet and friction, the collocated grid points of the full cycle (their
/// torques linear between them, periodic in time), and the drive.
struct Replay {
    model: crate::robots::RobotModel,
    feet: Vec<String>,
    mu: f64,
    actuated: Vec<usize>,
    plan: Vec<TrajectoryPoint>,
    period: f64,
    /// The back-EMF damping (N·m·s/rad; 0 under [`Drive::Torque`]).
    damping: f64,
    /// The integrator's first step (s), which also sets its step budget.
    dt: f64,
}

impl Replay {
    fn of(sol: &Solution, drive: Drive) -> anyhow::Result<Self> {
        let s = &*sol.tr.s;
        let plan = sol.trajectory(true);
        let period = plan.last().map(|p| p.t).unwrap_or(0.0);
        anyhow::ensure!(period > 0.0, "empty cycle");
        let damping = match drive {
            Drive::Torque => 0.0,
            Drive::Voltage => back_emf_damping(s)?,
        };
        let mut dt = SimConfig::default().dt;
        if damping > 0.0 {
            // the damping is stiff for light legs (the trot's lightest
            // joint: d/I of 18 000 /s). Dormand-Prince adapts its step to
            // that; its first step, and with it the step budget of each
            // span (10 × span / dt), are set to VOLTAGE_STEP time constants
            // of the fastest damped mode
            dt = dt.min(VOLTAGE_STEP / (damping * damping_rate_bound(s, &plan)?));
        }
        Ok(Replay { model: s.model.clone(), feet: s.feet.clone(), mu: s.mu, actuated: s.actuated.clone(), plan, period, damping, dt })
    }

    /// The simulator, with the open-loop controller of the drive.
    fn simulator(&self) -> anyhow::Result<ReplaySim> {
        let feet: Vec<(&str, ContactKind)> = self.feet.iter().map(|f| (f.as_str(), ContactKind::Point)).collect();
        let cfg = SimConfig { mu: self.mu, dt: self.dt, ..SimConfig::default() };
        let mut sim = Simulator::new(self.model.clone(), &feet, cfg)?;
        let (plan, actuated, period, d) = (self.plan.clone(), self.actuated.clone(), self.period, self.damping);
        let times: Vec<f64> = plan.iter().map(|p| p.t).collect();
        sim.set_controller(move |t: f64, _q: &[f64], v: &[f64], _c: &[ContactState], out: &mut [f64]| {
            let t = t.rem_euclid(period);
            let k = times.partition_point(|&x| x <= t).clamp(1, times.len() - 1);
            let (pa, pb) = (&plan[k - 1], &plan[k]);
            let w = if pb.t > pa.t { ((t - pa.t) / (pb.t - pa.t)).clamp(0.0, 1.0) } else { 0.0 };
            for (c, &i) in actuated.iter().enumerate() {
                out[i] = pa.u[c] * (1.0 - w) + pb.u[c] * w;
                if d > 0.0 {
                    out[i] += d * (planned_velocity(pa, pb, t, i) - v[i]);
                }
            }
        });
        Ok(sim)
    }
}

/// The open-loop simulator of the gait under `drive`, the full cycle's grid
/// points and its period (s).
fn replay_simulator(sol: &Solution, drive: Drive) -> anyhow::Result<(ReplaySim, Vec<TrajectoryPoint>, f64)> {
    let r = Replay::of(sol, drive)?;
    Ok((r.simulator()?, r.plan, r.period))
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
fn shooting(sol: &Solution, drive: Drive, period: f64) -> anyhow::Result<Shooting> {
    let s = &*sol.tr.s;
    let nv = s.model.nv();
    // the base position coordinates: x, z in the sagittal plane; x, y, z in 3-D
    let base = if s.contact_axes.len() == 2 { 0..2 } else { 0..3 };
    let (mut dj, mut db): (f64, f64) = (0.0, 0.0);
    let mut phi = nalgebra::DMatrix::<f64>::identity(2 * nv, 2 * nv);
    let mut fastest: Option<(f64, f64, nalgebra::DMatrix<f64>)> = None;
    let all = spans(sol, period)?;
    for (i, (sp, (step, q1))) in all.iter().zip(span_matrices(sol, drive, &all)?).enumerate() {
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

/// The transition matrix and simulated end configuration of every span
/// ([`span_matrix`]), in order. The spans are independent (each starts from
/// its collocated state), so they are shared out in contiguous runs over the
/// machine's cores, one simulator per thread.
fn span_matrices(sol: &Solution, drive: Drive, all: &[Span]) -> anyhow::Result<Vec<(nalgebra::DMatrix<f64>, Vec<f64>)>> {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get()).clamp(1, all.len().max(1));
    let run = all.len().div_ceil(threads).max(1);
    let replay = Replay::of(sol, drive)?;
    let replay = &replay;
    std::thread::scope(|scope| {
        let parts: Vec<_> = all
            .chunks(run)
            .map(|part| {
                scope.spawn(move || -> anyhow::Result<Vec<_>> {
                    let mut sim = replay.simulator()?;
                    part.iter().map(|sp| span_matrix(&mut sim, &replay.model, sp)).collect()
                })
            })
            .collect();
        let mut out = Vec::with_capacity(all.len());
        for p in parts {
            out.extend(p.join().map_err(|_| anyhow::anyhow!("a span replay thread panicked"))??);
        }
        Ok(out)
    })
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
pub fn span_transitions(sol: &Solution, drive: Drive) -> anyhow::Result<Vec<SpanTransition>> {
    let period = sol.trajectory(true).last().map(|p| p.t).unwrap_or(0.0);
    let all = spans(sol, period)?;
    let phis = span_matrices(sol, drive, &all)?;
    Ok(all.iter().zip(phis).map(|(sp, (phi, _))| SpanTransition { t: sp.0, h: sp.4, stance: sp.3.clone(), phi }).collect())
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
    let (mut sim, _, period) = replay_simulator(sol, Drive::Torque)?;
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

/// The span replay and Floquet analysis of [`SimCheck::voltage`] alone: the
/// optimized cycle with its motors held at their collocated voltages
/// ([`Drive::Voltage`]).
///
/// Its cost depends on the gait: the damping is stiff, and the simulator
/// takes steps to match. The demo trot's 40 spans take 10 s on two cores,
/// the 20 m/min biped's 200 and Solo-12's 20 a few seconds; on the 44-point
/// trot (`examples/quadruped-trot-solution.json`) it had not finished after
/// 46 min (its torque-held spans take 1.4 s), which is why [`simulate`]
/// leaves it out.
pub fn voltage_check(sol: &Solution) -> VoltageCheck {
    let period = sol.trajectory(true).last().map(|p| p.t).unwrap_or(0.0);
    VoltageCheck::of(sol, period)
}

/// [`simulate`], and with a motor model (`actuators.motor`) also
/// [`voltage_check`] into [`SimCheck::voltage`].
pub fn simulate_with_voltages(sol: &Solution) -> anyhow::Result<SimCheck> {
    let t0 = std::time::Instant::now();
    let mut c = simulate(sol)?;
    if sol.tr.s.motor.is_some() {
        c.voltage = Some(VoltageCheck::of(sol, c.period_s));
    }
    c.seconds = t0.elapsed().as_secs_f64();
    Ok(c)
}

/// Simulate the optimized full cycle open loop (its own feed-forward torques,
/// linear between grid points), replay it span by span, and compute the
/// largest Floquet multiplier of the cycle map (see the module docs).
/// [`SimCheck::voltage`] is left empty: [`simulate_with_voltages`] fills it.
pub fn simulate(sol: &Solution) -> anyhow::Result<SimCheck> {
    let t0 = std::time::Instant::now();
    let s = &*sol.tr.s;
    let (mut sim, pts, period) = replay_simulator(sol, Drive::Torque)?;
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
    let (seg, mult, growth, segment_error, floquet_error) = match shooting(sol, Drive::Torque, period) {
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
        voltage: None,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::{dominant_coordinates, planned_velocity};
    use crate::optimize::output::TrajectoryPoint;
    use nalgebra::DMatrix;

    /// The planned velocity between two grid points is the Hermite cubic of
    /// their velocities and accelerations: exact for a cubic velocity, equal
    /// to the end values at the ends, and the first point's across a zero-length
    /// step (an impact: two points at one time).
    #[test]
    fn the_planned_velocity_is_the_hermite_cubic_of_the_grid_points() {
        // v(t) = 1 + 2t − 3t² + 4t³, a(t) = 2 − 6t + 12t²
        let v = |t: f64| 1.0 + 2.0 * t - 3.0 * t * t + 4.0 * t * t * t;
        let a = |t: f64| 2.0 - 6.0 * t + 12.0 * t * t;
        let point = |t: f64| TrajectoryPoint { t, q: vec![0.0], v: vec![v(t)], a: vec![a(t)], u: vec![], contacts: vec![] };
        let (pa, pb) = (point(0.3), point(0.7));
        for t in [0.3, 0.35, 0.5, 0.61, 0.7] {
            assert!((planned_velocity(&pa, &pb, t, 0) - v(t)).abs() < 1e-12, "t = {t}");
        }
        // outside the span it holds the end value
        assert!((planned_velocity(&pa, &pb, 0.9, 0) - v(0.7)).abs() < 1e-12);
        let jump = TrajectoryPoint { v: vec![-5.0], ..point(0.7) };
        assert_eq!(planned_velocity(&pb, &jump, 0.7, 0), pb.v[0]);
    }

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

//! The gait optimizer: multiphase direct collocation of the hybrid dynamics
//! (the paper's Sect. 4.1, as in DIRCOL), exact sparse derivatives from dual
//! numbers through the firmware's dynamics, and an interior-point NLP solver.
//!
//! * [`problem`]: the problem file (TOML) and its type [`GaitProblem`].
//! * [`setup`]: the problem resolved against its robot.
//! * [`funcs`]: the constraint and objective functions, generic over the scalar.
//! * [`ad`]: their exact Jacobians by forward-mode [`strider_firmware::scalar::Dual`] numbers.
//! * [`rev`]: the tape of their exact Hessians (forward-over-reverse).
//! * [`transcription`]: Hermite-Simpson collocation into a sparse NLP.
//! * [`solver`]: the NLP trait with sparse triplets and its backends.
//! * [`guess`]: the heuristic initial guess, warm start, grid refinement.
//! * [`output`]: `report.json` and the gait table.
//! * [`stability`]: S_H and the contact forces along a solved cycle.
//! * [`feasibility`]: the actuator-margin problem that tells an unreachable
//!   walk from a failed solve and names the binding actuator limit.
//!
//! [`solve`] runs the whole chain: guess (or warm start), a solve on each grid
//! of the continuation, refinement where the local error is largest.

pub mod ad;
pub mod feasibility;
pub mod funcs;
pub mod guess;
#[cfg(feature = "ipopt")]
pub mod ipopt;
pub mod output;
pub mod problem;
pub mod reduced;
pub mod replay;
pub mod rev;
pub mod setup;
pub mod solver;
pub mod stability;
pub mod transcription;

use std::sync::Arc;

pub use problem::{GaitProblem, ProblemError};
pub use setup::Setup;
pub use solver::{NlpSolver, SolveOptions, SolveOutcome, SparseNlp, Status};
pub use transcription::Transcription;

/// One solve of the continuation.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Stage {
    /// Intervals of the grid.
    pub intervals: usize,
    /// Status.
    pub status: Status,
    /// Iterations.
    pub iterations: usize,
    /// Wall time (s).
    pub seconds: f64,
    /// Objective.
    pub objective: f64,
    /// Largest constraint violation.
    pub max_violation: f64,
}

impl Stage {
    /// The stage of one solve on `tr`, logged.
    fn record(tr: &Transcription, out: &SolveOutcome, solver: &str, log: &mut dyn FnMut(&str)) -> Stage {
        let (viol, _) = tr.max_violation(&out.x);
        log(&format!(
            "  {solver}: {:?} after {} iterations in {:.3} s, objective {:.6e}, max violation {viol:.2e}",
            out.status, out.iterations, out.seconds, out.objective
        ));
        Stage {
            intervals: tr.intervals(),
            status: out.status.clone(),
            iterations: out.iterations,
            seconds: out.seconds,
            objective: out.objective,
            max_violation: viol,
        }
    }
}

/// A solved (or failed) gait problem.
pub struct Solution {
    /// The transcription of the last stage.
    pub tr: Transcription,
    /// Its final point.
    pub x: Vec<f64>,
    /// The stages of the continuation.
    pub stages: Vec<Stage>,
    /// The last solve's outcome.
    pub outcome: SolveOutcome,
    /// Seconds spent in function and derivative evaluations (all stages).
    pub eval_seconds: f64,
    /// The actuator-margin verdict, when the last grid did not converge and
    /// the problem has actuator limits ([`feasibility`]).
    pub margin: Option<feasibility::Margin>,
    /// The size of the NLP of the last stage (with the reduced dynamics the
    /// reduced NLP, while `tr` is the full DAE transcription of the solution).
    pub nlp: NlpSize,
    /// With the reduced dynamics: the largest constraint violation of the
    /// solution in the full DAE transcription (its collocation error in the
    /// dependent states).
    pub full_dae_violation: Option<f64>,
    /// With the reduced dynamics, when the solve did not converge: the
    /// reduced NLP's violated constraints (name, violation), which `tr`
    /// (the full transcription) cannot name.
    pub nlp_violated: Option<Vec<(String, f64)>>,
}

impl Solution {
    /// The solution `x` of `tr` with the outcome `outcome` and no solve
    /// history (a loaded solution, a guess under test).
    pub fn at(tr: Transcription, x: Vec<f64>, outcome: SolveOutcome) -> Self {
        let nlp = NlpSize::of(&tr);
        Solution { tr, x, stages: Vec::new(), outcome, eval_seconds: 0.0, margin: None, nlp, full_dae_violation: None, nlp_violated: None }
    }
}

/// Where to start.
pub enum Start<'a> {
    /// The heuristic guess.
    Heuristic,
    /// A solution of a related problem (same robot and schedule).
    Warm(&'a Solution),
    /// An explicit point on the first grid (for tests).
    Point(Vec<f64>),
}

/// The backend named in the problem.
pub fn backend(name: &str) -> Result<Box<dyn NlpSolver>, ProblemError> {
    match name {
        "ripopt" => Ok(Box::new(solver::Ripopt)),
        #[cfg(feature = "ipopt")]
        "ipopt" => Ok(Box::new(ipopt::Ipopt)),
        other => Err(problem::invalid(
            "solver.backend",
            format!("`{other}` is not available in this build (the IPOPT backend needs `--features ipopt`)"),
        )),
    }
}

/// Solve `p` from `start`, calling `log` with a line per stage.
pub fn solve(p: &GaitProblem, start: Start<'_>, log: &mut dyn FnMut(&str)) -> Result<Solution, ProblemError> {
    let s = Arc::new(Setup::new(p)?);
    let solver = backend(&p.solver.backend)?;
    let shares: Vec<f64> = p.phases.iter().map(|ph| ph.grid_share).collect();
    let mut grids = p.grid.refine_from.clone();
    grids.push(p.grid.intervals);
    if matches!(start, Start::Warm(_)) {
        grids = vec![p.grid.intervals];
    }
    let gp = guess::GuessParams { step_length: p.guess.step_length, crouch: p.guess.crouch };
    let base_opt = SolveOptions {
        tol: p.solver.tolerance,
        constr_tol: p.solver.constraint_tolerance,
        max_iter: p.solver.max_iterations,
        max_seconds: p.solver.max_seconds,
        print_level: p.solver.print_level,
        warm: false,
        exact_hessian: p.solver.hessian == "exact",
        extra: p.solver.options.iter().map(|(k, v)| (k.clone(), v.clone())).collect(),
        multipliers: None,
    };
    let mut stages = Vec::new();
    let mut last_x0 = Vec::new();
    let mut prev: Option<(Transcription, Vec<f64>)> = None;
    let mut eval_seconds = 0.0;
    let mut last = None;
    for (gi, &total) in grids.iter().enumerate() {
        // every start is made on the full DAE transcription of the grid and,
        // with the reduced dynamics, restricted to the independent states
        let (_, x0, warm) = match (&prev, &start) {
            (Some((tr, x)), _) => {
                // with the reduced dynamics, the point in full coordinates
                let expanded = tr.s.reduced.is_some().then(|| reduced::expand(tr, x));
                let (trf, xf) = expanded.as_ref().map_or((tr, x.as_slice()), |(t, v)| (t, v.as_slice()));
                let errs = guess::local_errors(trf, xf);
                let fr: Vec<Vec<f64>> = tr.phases.iter().map(|pv| pv.frac.clone()).collect();
                let nf = guess::refine(&fr, &errs, total);
                let x0 = start_on(&s, &nf, |nt| guess::regrid(trf, xf, nt));
                (nf, Some(x0), true)
            }
            (None, Start::Warm(sol)) => {
                // a solution with as many intervals per phase as this grid
                // keeps its own (possibly refined) grid and point exactly;
                // any other is interpolated onto the uniform grid
                let nf = guess::uniform(&shares, total);
                let same = sol.tr.phases.len() == nf.len()
                    && sol.tr.phases.iter().zip(&nf).all(|(pv, f)| pv.n == f.len())
                    && sol.x.len() == sol.tr.n;
                if same {
                    let own: Vec<Vec<f64>> = sol.tr.phases.iter().map(|pv| pv.frac.clone()).collect();
                    let x0 = start_on(&s, &own, |nt| if nt.n == sol.x.len() { sol.x.clone() } else { guess::regrid(&sol.tr, &sol.x, nt) });
                    (own, Some(x0), true)
                } else {
                    let x0 = start_on(&s, &nf, |nt| guess::regrid(&sol.tr, &sol.x, nt));
                    (nf, Some(x0), true)
                }
            }
            (None, Start::Point(x)) => {
                let nf = guess::uniform(&shares, total);
                let nt = Transcription::new(s.clone(), &nf);
                (nf, Some((nt, x.clone())), false)
            }
            (None, Start::Heuristic) => {
                let nf = guess::uniform(&shares, total);
                let x0 = start_on(&s, &nf, |nt| guess::heuristic(nt, &gp));
                (nf, Some(x0), false)
            }
        };
        let (tr, mut x0) = x0.unwrap_or_else(|| unreachable!());
        // a warm start takes the solution's multipliers only for the same
        // problem (resuming a solve): from a neighbour (another speed) the
        // primal start alone did better, measured on the 100-interval sweep
        // (BENCHMARKS.md)
        let multipliers = match (&prev, &start) {
            (None, Start::Warm(sol)) if same_problem(&sol.tr, &tr, &x0) => sol.outcome.multipliers.clone(),
            _ => None,
        };
        tr.seed_sigma(&mut x0);
        last_x0 = x0.clone();
        let opt = SolveOptions { warm, multipliers, ..base_opt.clone() };
        let (eq, ineq) = tr.counts();
        log(&format!(
            "grid {}/{}: {} intervals, {} variables, {} equality + {} inequality constraints, {} jacobian nonzeros",
            gi + 1,
            grids.len(),
            total,
            tr.n,
            eq,
            ineq,
            tr.jrow.len()
        ));
        let out = solver.solve(&tr, &x0, &opt);
        eval_seconds += *tr.eval_seconds.borrow();
        stages.push(Stage::record(&tr, &out, solver.name(), log));
        let ok = out.status.converged();
        let x = out.x.clone();
        last = Some(out);
        prev = Some((tr, x));
        if !ok {
            break;
        }
    }
    let (tr, mut x) = prev.unwrap_or_else(|| unreachable!());
    let mut outcome = last.unwrap_or_else(|| unreachable!());
    let mut margin = None;
    let eval_before = *tr.eval_seconds.borrow();
    if !outcome.status.converged() {
        // unreachable walk or failed solve? the actuator-margin problem says
        // from the last grid's start (measured: the 50 m/min walk on 20
        // intervals converges from there in 251 iterations, not in 400 from
        // the failed point), then from the failed point
        // its own budget of iterations, at least MARGIN_MIN_ITERATIONS: the
        // gait's may be a short one on purpose
        let margin_opt = SolveOptions { max_iter: base_opt.max_iter.max(feasibility::MARGIN_MIN_ITERATIONS), ..base_opt.clone() };
        let mut m = feasibility::actuator_margin(&tr, &last_x0, solver.as_ref(), &margin_opt);
        if m.as_ref().is_some_and(|m| !m.status.converged()) {
            log(&format!("  actuator margin from the start: {}; again from the failed point", m.as_ref().map(|m| m.summary()).unwrap_or_default()));
            m = feasibility::actuator_margin(&tr, &x, solver.as_ref(), &margin_opt);
        }
        if let Some(m) = m {
            log(&format!("  actuator margin: {} ({} iterations, {:.3} s)", m.summary(), m.iterations, m.seconds));
            let (viol, _) = tr.max_violation(&m.x);
            stages.push(Stage {
                intervals: tr.intervals(),
                status: m.status.clone(),
                iterations: m.iterations,
                seconds: m.seconds,
                objective: m.excess,
                max_violation: viol,
            });
            if m.infeasible {
                outcome.status = Status::Infeasible;
                outcome.detail = format!("{}; {}", outcome.detail, m.summary());
                x = m.x.clone();
                outcome.x = x.clone();
                outcome.objective = tr.f(&x);
            } else if m.status.converged() {
                // the limits can be met: the walk from the margin problem's
                // point, which meets them
                let out = solver.solve(&tr, &m.x, &SolveOptions { warm: true, ..base_opt.clone() });
                log("  the gait again, from the margin problem's point:");
                stages.push(Stage::record(&tr, &out, solver.name(), log));
                x = out.x.clone();
                outcome = out;
            }
            margin = Some(m);
        }
    }
    eval_seconds += *tr.eval_seconds.borrow() - eval_before;
    let nlp = NlpSize::of(&tr);
    let nlp_violated = if s.reduced.is_some() && !outcome.status.converged() { Some(tr.violated(&x, 1e-6)) } else { None };
    let (tr, x, full_dae_violation) = if s.reduced.is_some() {
        let (trf, xf) = reduced::expand(&tr, &x);
        let (viol, row) = trf.max_violation(&xf);
        log(&format!(
            "  the reduced solution in the full DAE transcription: max violation {viol:.2e} ({})",
            row.map(|r| trf.row_name(r)).unwrap_or_default()
        ));
        outcome.x = xf.clone();
        (trf, xf, Some(viol))
    } else {
        (tr, x, None)
    };
    Ok(Solution { tr, x, stages, outcome, eval_seconds, margin, nlp, full_dae_violation, nlp_violated })
}

/// Whether `a` and `b` are the same NLP: the same size and bounds, and the
/// same objective and constraint values at `x` to round-off (a problem at
/// another speed differs in its speed row).
fn same_problem(a: &Transcription, b: &Transcription, x: &[f64]) -> bool {
    if !(a.n == b.n && x.len() == a.n && a.xl == b.xl && a.xu == b.xu && a.gl == b.gl && a.gu == b.gu) {
        return false;
    }
    // both with derivatives: the same code path, whatever either cached
    let (ea, eb) = (a.eval(x, true), b.eval(x, true));
    let close = |u: f64, v: f64| (u - v).abs() <= 1e-10 * (1.0 + u.abs().max(v.abs()));
    close(ea.f, eb.f) && ea.g.len() == eb.g.len() && ea.g.iter().zip(eb.g.iter()).all(|(u, v)| close(*u, *v))
}

/// The transcription of `s` on the grid `fracs` and its start from `make`,
/// a point of the full DAE transcription on that grid (restricted with the
/// reduced dynamics).
fn start_on(s: &Arc<Setup>, fracs: &[Vec<f64>], make: impl FnOnce(&Transcription) -> Vec<f64>) -> (Transcription, Vec<f64>) {
    if s.reduced.is_some() {
        let full = Transcription::new(Arc::new(s.full()), fracs);
        let mut xf = make(&full);
        centre_laterally(&full, &mut xf);
        let red = Transcription::new(s.clone(), fracs);
        let x = reduced::restrict(&full, &xf, &red);
        (red, x)
    } else {
        let tr = Transcription::new(s.clone(), fracs);
        let mut x = make(&tr);
        centre_laterally(&tr, &mut x);
        (tr, x)
    }
}

/// Shift `x`, a point of the full DAE transcription `tr`, sideways so that
/// the base starts at y = 0, where the transcription pins it
/// ([`Setup::y_index`]): a start from a solution made without the pin (or
/// of another problem) keeps its gait, only its lateral position changes.
fn centre_laterally(tr: &Transcription, x: &mut [f64]) {
    let Some(iy) = tr.s.y_index else { return };
    let Some(y0) = tr.phases.first().and_then(|pv| x.get(pv.q(0) + iy)).copied() else { return };
    for pv in &tr.phases {
        for j in 0..=2 * pv.n {
            if let Some(y) = x.get_mut(pv.q(j) + iy) {
                *y -= y0;
            }
        }
    }
}

/// The size of a transcribed NLP.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct NlpSize {
    /// Variables.
    pub variables: usize,
    /// Equality constraints.
    pub equality_constraints: usize,
    /// Inequality constraints.
    pub inequality_constraints: usize,
    /// Nonzeros of the constraint Jacobian.
    pub jacobian_nonzeros: usize,
    /// Whether the dynamics are the reduced ODE (Sect. 2.4).
    pub reduced: bool,
    /// Whether the full DAE holds the stance feet at every grid point
    /// (`contact.hold`).
    pub held: bool,
}

impl NlpSize {
    /// The size of `tr`.
    pub fn of(tr: &Transcription) -> Self {
        let (eq, ineq) = tr.counts();
        NlpSize { variables: tr.n, equality_constraints: eq, inequality_constraints: ineq, jacobian_nonzeros: tr.jrow.len(), reduced: tr.s.reduced.is_some(), held: tr.s.hold }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_start_shifted_sideways_is_centred_on_the_pin() {
        let text = include_str!("../../../examples/quadruped-amble.toml");
        let mut p = GaitProblem::from_toml(text, "quadruped-amble.toml").unwrap();
        p.grid.intervals = 8;
        let s = Arc::new(Setup::new(&p).unwrap());
        let fr = guess::uniform(&[1.0; 4], 8);
        let gp = guess::GuessParams { step_length: p.guess.step_length, crouch: p.guess.crouch };
        let (tr, x) = start_on(&s, &fr, |t| guess::heuristic(t, &gp));
        let iy = s.y_index.unwrap();
        assert_eq!(x[tr.phases[0].q(0) + iy], 0.0);
        // the same guess 3 m to the side (a solution that wandered there)
        let (_, shifted) = start_on(&s, &fr, |t| {
            let mut x = guess::heuristic(t, &gp);
            for pv in &t.phases {
                for j in 0..=2 * pv.n {
                    x[pv.q(j) + iy] += 3.0;
                }
            }
            x
        });
        let d = x.iter().zip(&shifted).fold(0.0f64, |a, (u, v)| a.max((u - v).abs()));
        assert!(d < 1e-12, "centred start differs by {d}");
        assert!(shifted.iter().zip(&tr.xl).zip(&tr.xu).all(|((v, l), u)| v >= l && v <= u));
    }
}

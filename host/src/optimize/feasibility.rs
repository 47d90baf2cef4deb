//! The actuator-margin problem: is a gait that the solver could not find
//! out of the actuators' reach, and which limit binds?
//!
//! A walk too fast for its motors makes the NLP infeasible, and an
//! interior-point solver then wanders (restoration, iteration limit) without
//! a verdict. This module asks the question directly. With one extra variable
//! `α ≥ 0`, every actuator row (the torque-speed line of eq. 9, the power
//! limit of eq. 24) is relaxed by `α` times its own capacity `w_r`,
//!
//! ```text
//!   min  α + μ f(x)   s.t.  g_r(x) + α w_r ≥ 0   (actuator rows r)
//!                           every other constraint of the gait, unchanged,
//! ```
//!
//! with `w_r` the stall torque at the joint (N·m) for the line and `M_W` (W)
//! for the power limit, so `α` is dimensionless: the walk needs `1 + α` times
//! the actuator's capacity. The dynamics, contact, periodicity and clearance
//! constraints stay hard, so `α* > 0` means that no walk of this problem (near
//! the point found) meets the actuator limits, and the rows that are active at
//! `α*` are the binding actuator constraints. It is the min-max construction
//! of eq. 17-18 applied to the constraint excess; the small `μ f` (μ = 10⁻³)
//! keeps the optimum unique when `α* = 0`.

use super::solver::{NlpSolver, SolveOptions, SparseNlp, Status};
use super::transcription::Transcription;

/// The weight `μ` of the gait's own objective in the margin problem.
const MU: f64 = 1e-3;
/// Upper bound of `α` (100 × the actuators' capacity).
const ALPHA_MAX: f64 = 100.0;
/// `α*` above this (0.1 % of capacity) is an infeasible walk.
pub const INFEASIBLE_EXCESS: f64 = 1e-3;

/// The margin problem over a transcription.
pub struct MarginNlp<'a> {
    tr: &'a Transcription,
    /// Relaxed rows and their capacity `w_r`.
    rows: Vec<(usize, f64)>,
    xl: Vec<f64>,
    xu: Vec<f64>,
    jrow: Vec<usize>,
    jcol: Vec<usize>,
}

impl<'a> MarginNlp<'a> {
    /// The margin problem of `tr`, or `None` if it has no actuator rows.
    pub fn new(tr: &'a Transcription) -> Option<Self> {
        let rows = tr.actuator_rows();
        if rows.is_empty() {
            return None;
        }
        let (mut xl, mut xu) = (tr.xl.clone(), tr.xu.clone());
        xl.push(0.0);
        xu.push(ALPHA_MAX);
        let (mut jrow, mut jcol) = (tr.jrow.clone(), tr.jcol.clone());
        for &(r, _) in &rows {
            jrow.push(r);
            jcol.push(tr.n);
        }
        Some(MarginNlp { tr, rows, xl, xu, jrow, jcol })
    }

    /// The start: `x` with the smallest `α` that makes its actuator rows hold.
    pub fn start(&self, x: &[f64]) -> Vec<f64> {
        let e = self.tr.eval(x, false);
        let a = self.rows.iter().map(|&(r, w)| (self.tr.gl[r] - e.g[r]) / w).fold(0.0, f64::max);
        drop(e);
        let mut z = x.to_vec();
        z.push((a * 1.01 + 1e-3).min(ALPHA_MAX));
        z
    }
}

impl SparseNlp for MarginNlp<'_> {
    fn n(&self) -> usize {
        self.tr.n + 1
    }
    fn m(&self) -> usize {
        self.tr.m()
    }
    fn x_bounds(&self) -> (&[f64], &[f64]) {
        (&self.xl, &self.xu)
    }
    fn g_bounds(&self) -> (&[f64], &[f64]) {
        self.tr.g_bounds()
    }
    fn jac_pattern(&self) -> (&[usize], &[usize]) {
        (&self.jrow, &self.jcol)
    }
    fn f(&self, x: &[f64]) -> f64 {
        let n = self.tr.n;
        x[n] + MU * self.tr.f(&x[..n])
    }
    fn grad(&self, x: &[f64], out: &mut [f64]) {
        let n = self.tr.n;
        self.tr.grad(&x[..n], &mut out[..n]);
        for o in &mut out[..n] {
            *o *= MU;
        }
        out[n] = 1.0;
    }
    fn g(&self, x: &[f64], out: &mut [f64]) {
        let n = self.tr.n;
        self.tr.g(&x[..n], out);
        for &(r, w) in &self.rows {
            out[r] += x[n] * w;
        }
    }
    fn jac(&self, x: &[f64], out: &mut [f64]) {
        let n = self.tr.n;
        let nz = self.tr.jrow.len();
        self.tr.jac(&x[..n], &mut out[..nz]);
        for (o, &(_, w)) in out[nz..].iter_mut().zip(&self.rows) {
            *o = w;
        }
    }
    fn hess_pattern(&self) -> (&[usize], &[usize]) {
        // α enters linearly: the Lagrangian's Hessian is the gait's, with
        // the objective weighted by μ
        self.tr.hess_pattern()
    }
    fn hess(&self, x: &[f64], sigma: f64, lambda: &[f64], out: &mut [f64]) {
        self.tr.hess(&x[..self.tr.n], MU * sigma, lambda, out);
    }
}

/// The verdict of the margin problem.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Margin {
    /// How the margin problem ended.
    pub status: Status,
    /// Iterations and wall time (s) of its solve.
    pub iterations: usize,
    /// Wall time (s).
    pub seconds: f64,
    /// `α*`: the excess over the actuators' capacity the walk needs
    /// (dimensionless, 0.25 = 25 % more stall torque or power).
    pub excess: f64,
    /// Whether the walk is out of the actuators' reach (`α*` above
    /// [`INFEASIBLE_EXCESS`], margin problem converged).
    pub infeasible: bool,
    /// The actuator constraints active at `α*`, named (joint and limit),
    /// each once, with the number of its rows (grid points and midpoints,
    /// one of the line's four sides or the power limit's two) that bind.
    pub binding: Vec<(String, usize)>,
    /// The gait part of the margin problem's solution.
    #[serde(skip)]
    pub x: Vec<f64>,
}

impl Margin {
    /// One line for logs and reports.
    pub fn summary(&self) -> String {
        let names: Vec<String> = self.binding.iter().map(|(n, k)| format!("{n} ({k} rows)")).collect();
        if self.infeasible {
            format!(
                "infeasible: the walk needs {:.1} % more than the actuators deliver; binding: {}",
                100.0 * self.excess,
                names.join(", ")
            )
        } else if self.status.converged() {
            format!("the actuator limits can be met (excess {:.2e})", self.excess)
        } else {
            format!("actuator margin problem did not converge ({:?}, excess {:.3})", self.status, self.excess)
        }
    }
}

/// Solve the margin problem of `tr` from `x` (a failed gait point). `None`
/// The fewest iterations [`super::solve`] gives the margin problem, whatever
/// the gait's own budget (ripopt, exact Hessian, the unreachable 50 m/min
/// walk on 6 intervals: more than 150 from the start).
pub const MARGIN_MIN_ITERATIONS: usize = 400;

/// if the problem has no actuator limits.
pub fn actuator_margin(tr: &Transcription, x: &[f64], solver: &dyn NlpSolver, opt: &SolveOptions) -> Option<Margin> {
    let nlp = MarginNlp::new(tr)?;
    let z0 = nlp.start(x);
    let opt = SolveOptions { warm: false, ..opt.clone() };
    let out = solver.solve(&nlp, &z0, &opt);
    let n = tr.n;
    let excess = out.x.get(n).copied().unwrap_or(f64::NAN);
    let xg = out.x[..n.min(out.x.len())].to_vec();
    // the actuator rows active at α*: g_r + α* w_r within 10⁻³ w_r of 0
    let e = tr.eval(&xg, false);
    let mut binding: Vec<(String, usize)> = Vec::new();
    for &(r, w) in &nlp.rows {
        if e.g[r] + excess * w - tr.gl[r] < 1e-3 * w {
            let name = tr.row_name(r);
            let what = name.split_once(": ").map(|(_, w)| w.to_string()).unwrap_or(name);
            match binding.iter_mut().find(|(n, _)| *n == what) {
                Some((_, k)) => *k += 1,
                None => binding.push((what, 1)),
            }
        }
    }
    drop(e);
    binding.sort_by_key(|b| std::cmp::Reverse(b.1));
    let infeasible = out.status.converged() && excess > INFEASIBLE_EXCESS;
    Some(Margin { status: out.status, iterations: out.iterations, seconds: out.seconds, excess, infeasible, binding, x: xg })
}

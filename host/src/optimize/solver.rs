//! The NLP behind one trait with sparse triplets, and its solvers.
//!
//! [`SparseNlp`] is `min f(x)` s.t. `g_l <= g(x) <= g_u`, `x_l <= x <= x_u`,
//! with the constraint Jacobian as triplets whose pattern is fixed. A
//! [`NlpSolver`] takes one and returns a [`SolveOutcome`]. Backends:
//! [`Ripopt`] (pure Rust, default) and, with the `ipopt` feature,
//! [`super::ipopt::Ipopt`] (the system's IPOPT through its C interface).

use std::time::Instant;

/// A sparse NLP.
pub trait SparseNlp {
    /// Number of variables.
    fn n(&self) -> usize;
    /// Number of constraints.
    fn m(&self) -> usize;
    /// Variable bounds.
    fn x_bounds(&self) -> (&[f64], &[f64]);
    /// Constraint bounds.
    fn g_bounds(&self) -> (&[f64], &[f64]);
    /// Jacobian pattern (rows, columns).
    fn jac_pattern(&self) -> (&[usize], &[usize]);
    /// Objective.
    fn f(&self, x: &[f64]) -> f64;
    /// Objective gradient.
    fn grad(&self, x: &[f64], out: &mut [f64]);
    /// Constraints.
    fn g(&self, x: &[f64], out: &mut [f64]);
    /// Jacobian values in pattern order.
    fn jac(&self, x: &[f64], out: &mut [f64]);
    /// Pattern of the Hessian of the Lagrangian (rows, columns; lower
    /// triangle, `row >= col`), empty if the NLP provides none.
    fn hess_pattern(&self) -> (&[usize], &[usize]) {
        (&[], &[])
    }
    /// Values of the Hessian of the Lagrangian `σ ∇²f + Σ λ_i ∇²g_i` in
    /// pattern order.
    fn hess(&self, _x: &[f64], _sigma: f64, _lambda: &[f64], _out: &mut [f64]) {}
}

/// Options common to the backends.
#[derive(Debug, Clone)]
pub struct SolveOptions {
    /// Convergence tolerance.
    pub tol: f64,
    /// Constraint-violation tolerance.
    pub constr_tol: f64,
    /// Iteration limit.
    pub max_iter: usize,
    /// Wall-time limit (s).
    pub max_seconds: f64,
    /// Log verbosity.
    pub print_level: u8,
    /// Start from a converged solution (smaller barrier parameter, pushed less).
    pub warm: bool,
    /// Use the NLP's exact Hessian of the Lagrangian (if it provides one);
    /// otherwise the limited-memory (L-BFGS) approximation.
    pub exact_hessian: bool,
    /// Extra backend options (`name`, `value`), passed through as given
    /// (IPOPT: numbers, integers or strings by the form of the value).
    pub extra: Vec<(String, String)>,
    /// With `warm`: the multipliers of the solution the start comes from
    /// (an NLP of the same size), so that the backend starts at that primal
    /// and dual point with a small barrier parameter instead of estimating
    /// the duals (IPOPT's `warm_start_init_point`). Ignored if their lengths
    /// are not the NLP's.
    pub multipliers: Option<Multipliers>,
}

/// The multipliers of a solve, in the backends' common convention (IPOPT's:
/// `∇f + J_gᵀ λ − z_L + z_U = 0` at a solution).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Multipliers {
    /// Constraint multipliers `λ` (length m).
    pub g: Vec<f64>,
    /// Lower-bound multipliers `z_L ≥ 0` (length n).
    pub z_l: Vec<f64>,
    /// Upper-bound multipliers `z_U ≥ 0` (length n).
    pub z_u: Vec<f64>,
}

impl Multipliers {
    /// Whether they belong to an NLP of `n` variables and `m` constraints,
    /// and are finite.
    pub fn fits(&self, n: usize, m: usize) -> bool {
        self.g.len() == m
            && self.z_l.len() == n
            && self.z_u.len() == n
            && self.g.iter().chain(&self.z_l).chain(&self.z_u).all(|v| v.is_finite())
    }

    /// These, if they [`fit`](Multipliers::fits) an NLP of `n` variables and
    /// `m` constraints (what a backend returns).
    pub fn checked(self, n: usize, m: usize) -> Option<Self> {
        self.fits(n, m).then_some(self)
    }
}

/// The warm-start multipliers of `opt` if there are some for an NLP of `n`
/// variables and `m` constraints.
pub fn warm_multipliers(opt: &SolveOptions, n: usize, m: usize) -> Option<&Multipliers> {
    opt.multipliers.as_ref().filter(|mu| opt.warm && mu.fits(n, m))
}

impl Default for SolveOptions {
    fn default() -> Self {
        SolveOptions {
            tol: 1e-6,
            constr_tol: 1e-6,
            max_iter: 1000,
            max_seconds: 300.0,
            print_level: 0,
            warm: false,
            exact_hessian: true,
            extra: Vec::new(),
            multipliers: None,
        }
    }
}

/// How a solve ended.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Converged.
    Optimal,
    /// Converged to the relaxed tolerances.
    Acceptable,
    /// The constraints could not be met.
    Infeasible,
    /// Iteration or time limit.
    Limit,
    /// Anything else (numerical trouble), with the backend's word.
    Failed(String),
}

impl Status {
    /// Whether the point is usable (optimal or acceptable).
    pub fn converged(&self) -> bool {
        matches!(self, Status::Optimal | Status::Acceptable)
    }
}

/// The result of a solve.
#[derive(Debug, Clone)]
pub struct SolveOutcome {
    /// Status.
    pub status: Status,
    /// The final point.
    pub x: Vec<f64>,
    /// Objective at `x`.
    pub objective: f64,
    /// Iterations.
    pub iterations: usize,
    /// Wall time (s).
    pub seconds: f64,
    /// The backend's own status text.
    pub detail: String,
    /// The multipliers at `x`, if the backend returned them.
    pub multipliers: Option<Multipliers>,
}

impl SolveOutcome {
    /// The outcome of a point that was not solved here (a guess, a shipped
    /// solution): no iterations, no time, no multipliers, objective 0.
    pub fn given(status: Status, x: Vec<f64>, detail: impl Into<String>) -> Self {
        SolveOutcome { status, x, objective: 0.0, iterations: 0, seconds: 0.0, detail: detail.into(), multipliers: None }
    }
}

/// An NLP solver.
pub trait NlpSolver {
    /// The backend's name.
    fn name(&self) -> &'static str;
    /// Solve from `x0`.
    fn solve(&self, nlp: &dyn SparseNlp, x0: &[f64], opt: &SolveOptions) -> SolveOutcome;
}

/// How far a warm start with multipliers pushes the point and the bound
/// multipliers from their bounds (IPOPT's `warm_start_*_push`, `*_frac`):
/// little, the point is a solution.
pub const WARM_PUSH: f64 = 1e-9;

/// The barrier parameter a warm start with multipliers begins at: near the
/// end of a converged solve (IPOPT's `mu_target` 0, the last μ of a
/// 10⁻⁶-tolerance solve is of order 10⁻⁹ to 10⁻⁷).
pub const WARM_MU: f64 = 1e-7;

/// The pure-Rust interior-point solver `ripopt` (IPOPT's algorithm), with the
/// NLP's exact Hessian or the limited-memory (L-BFGS) approximation.
pub struct Ripopt;

struct Adapter<'a> {
    nlp: &'a dyn SparseNlp,
    x0: &'a [f64],
    exact: bool,
}

impl ripopt::NlpProblem for Adapter<'_> {
    fn num_variables(&self) -> usize {
        self.nlp.n()
    }
    fn num_constraints(&self) -> usize {
        self.nlp.m()
    }
    fn bounds(&self, x_l: &mut [f64], x_u: &mut [f64]) {
        let (l, u) = self.nlp.x_bounds();
        x_l.copy_from_slice(l);
        x_u.copy_from_slice(u);
    }
    fn constraint_bounds(&self, g_l: &mut [f64], g_u: &mut [f64]) {
        let (l, u) = self.nlp.g_bounds();
        g_l.copy_from_slice(l);
        g_u.copy_from_slice(u);
    }
    fn initial_point(&self, x0: &mut [f64]) {
        x0.copy_from_slice(self.x0);
    }
    fn objective(&self, x: &[f64], _new_x: bool, obj: &mut f64) -> bool {
        *obj = self.nlp.f(x);
        obj.is_finite()
    }
    fn gradient(&self, x: &[f64], _new_x: bool, grad: &mut [f64]) -> bool {
        self.nlp.grad(x, grad);
        grad.iter().all(|g| g.is_finite())
    }
    fn constraints(&self, x: &[f64], _new_x: bool, g: &mut [f64]) -> bool {
        self.nlp.g(x, g);
        g.iter().all(|g| g.is_finite())
    }
    fn jacobian_structure(&self) -> (Vec<usize>, Vec<usize>) {
        let (r, c) = self.nlp.jac_pattern();
        (r.to_vec(), c.to_vec())
    }
    fn jacobian_values(&self, x: &[f64], _new_x: bool, vals: &mut [f64]) -> bool {
        self.nlp.jac(x, vals);
        vals.iter().all(|v| v.is_finite())
    }
    fn hessian_structure(&self) -> (Vec<usize>, Vec<usize>) {
        if !self.exact {
            return (Vec::new(), Vec::new());
        }
        let (r, c) = self.nlp.hess_pattern();
        (r.to_vec(), c.to_vec())
    }
    fn hessian_values(&self, x: &[f64], _new_x: bool, obj_factor: f64, lambda: &[f64], vals: &mut [f64]) -> bool {
        if !self.exact {
            return true;
        }
        self.nlp.hess(x, obj_factor, lambda, vals);
        vals.iter().all(|v| v.is_finite())
    }
}

/// `mu` with the bound multipliers of the fixed variables (`x_L = x_U`) at
/// `x` recovered from stationarity, `z_L − z_U = ∇f + J_gᵀ λ`, split by sign.
/// Both backends take fixed variables out of the problem (IPOPT 3.11's
/// `make_parameter`, ripopt 0.8.2's preprocessing) and return 0 for both
/// their multipliers, which a warm start would then begin from.
pub fn with_fixed_bound_multipliers(nlp: &dyn SparseNlp, x: &[f64], mut mu: Multipliers) -> Multipliers {
    let (lo, hi) = nlp.x_bounds();
    let fixed: Vec<usize> = (0..nlp.n()).filter(|&i| lo.get(i).is_some_and(|l| Some(l) == hi.get(i))).collect();
    if fixed.is_empty() || x.len() != nlp.n() {
        return mu;
    }
    let mut r = vec![0.0; nlp.n()];
    nlp.grad(x, &mut r);
    let (rows, cols) = nlp.jac_pattern();
    let mut jac = vec![0.0; rows.len()];
    nlp.jac(x, &mut jac);
    for ((&i, &j), v) in rows.iter().zip(cols).zip(&jac) {
        if let (Some(rj), Some(l)) = (r.get_mut(j), mu.g.get(i)) {
            *rj += v * l;
        }
    }
    for i in fixed {
        mu.z_l[i] = r[i].max(0.0);
        mu.z_u[i] = (-r[i]).max(0.0);
    }
    mu
}

impl Ripopt {
    /// ripopt's options for `opt`, without a warm start's multipliers.
    fn options(opt: &SolveOptions, exact: bool) -> ripopt::SolverOptions {
        ripopt::SolverOptions {
            tol: opt.tol,
            constr_viol_tol: opt.constr_tol,
            max_iter: opt.max_iter,
            max_wall_time: opt.max_seconds,
            print_level: opt.print_level,
            hessian_approximation_lbfgs: !exact,
            mu_init: if opt.warm { 1e-4 } else { 0.1 },
            ..Default::default()
        }
    }
}

impl NlpSolver for Ripopt {
    fn name(&self) -> &'static str {
        "ripopt"
    }
    fn solve(&self, nlp: &dyn SparseNlp, x0: &[f64], opt: &SolveOptions) -> SolveOutcome {
        let exact = opt.exact_hessian && !nlp.hess_pattern().0.is_empty();
        let mut o = Self::options(opt, exact);
        let with_multipliers = warm_multipliers(opt, nlp.n(), nlp.m());
        if let Some(mu) = with_multipliers {
            o.warm_start = true;
            // ripopt 0.8.2 hands the warm start's options on unchanged to
            // the problems it derives from ours. Its fixed-variable
            // elimination (the start's pinned x: 2737 variables of the demo
            // trot's 2738) then misaligns every bound multiplier after the
            // fixed one (a debug build stops on an assertion), and its
            // restoration problem (8064 variables) indexes the 2738 of ours
            // out of bounds, a panic in any build. So a start with
            // multipliers keeps the fixed variables (their bounds relaxed by
            // 1e-8) and has no restoration phase: where it would need one,
            // it fails, and the start is retried without the multipliers.
            o.enable_preprocessing = false;
            o.fixed_variable_treatment = ripopt::FixedVariableTreatment::RelaxBounds;
            o.disable_nlp_restoration = true;
            o.warm_start_y = Some(mu.g.clone());
            o.warm_start_z_l = Some(mu.z_l.clone());
            o.warm_start_z_u = Some(mu.z_u.clone());
            o.warm_start_bound_push = WARM_PUSH;
            o.warm_start_bound_frac = WARM_PUSH;
            o.warm_start_mult_bound_push = WARM_PUSH;
            o.warm_start_target_mu = Some(WARM_MU);
            // the inequality rows' slacks at their values, with their
            // bound multipliers from λ (λ < 0 where g ≥ g_l binds), pushed
            // as little as the variables (ripopt pushes slacks by
            // `bound_push`)
            let mut g = vec![0.0; nlp.m()];
            nlp.g(x0, &mut g);
            let (gl, gu) = nlp.g_bounds();
            let ineq = |i: usize| gl.get(i) != gu.get(i);
            o.warm_start_v_l = Some(mu.g.iter().enumerate().map(|(i, l)| if ineq(i) { (-l).max(0.0) } else { 0.0 }).collect());
            o.warm_start_v_u = Some(mu.g.iter().enumerate().map(|(i, l)| if ineq(i) { l.max(0.0) } else { 0.0 }).collect());
            o.warm_start_s = Some(g);
            o.bound_push = WARM_PUSH;
            o.bound_frac = WARM_PUSH;
        }
        let adapter = Adapter { nlp, x0, exact };
        let t0 = Instant::now();
        use ripopt::SolveStatus as S;
        let mut r = ripopt::solve(&adapter, &o);
        let mut detail = String::new();
        // a failure, not a limit: the iterations or the time are spent
        let failed = !matches!(r.status, S::Optimal | S::Acceptable | S::StopAtTinyStep | S::MaxIterations | S::MaxTimeExceeded);
        if with_multipliers.is_some() && failed {
            let remaining = opt.max_seconds - t0.elapsed().as_secs_f64();
            if remaining > 0.0 {
                detail = format!("with the warm start's multipliers: {:?} after {} iterations; then without them: ", r.status, r.iterations);
                let first = r.iterations;
                let primal = SolveOptions { multipliers: None, max_seconds: remaining, max_iter: opt.max_iter.saturating_sub(first), ..opt.clone() };
                r = ripopt::solve(&adapter, &Self::options(&primal, exact));
                r.iterations += first;
            }
        }
        let seconds = t0.elapsed().as_secs_f64();
        let status = match r.status {
            S::Optimal => Status::Optimal,
            S::Acceptable | S::StopAtTinyStep => Status::Acceptable,
            S::Infeasible | S::LocalInfeasibility => Status::Infeasible,
            S::RestorationFailed => Status::Failed("restoration failed".into()),
            S::MaxIterations | S::MaxTimeExceeded => Status::Limit,
            other => Status::Failed(format!("{other:?}")),
        };
        let multipliers = Multipliers { g: r.constraint_multipliers, z_l: r.bound_multipliers_lower, z_u: r.bound_multipliers_upper }
            .checked(nlp.n(), nlp.m())
            .map(|mu| with_fixed_bound_multipliers(nlp, &r.x, mu));
        SolveOutcome { status, objective: r.objective, x: r.x, iterations: r.iterations, seconds, detail: format!("{detail}{:?}", r.status), multipliers }
    }
}

impl SparseNlp for super::transcription::Transcription {
    fn n(&self) -> usize {
        self.n
    }
    fn m(&self) -> usize {
        self.gl.len()
    }
    fn x_bounds(&self) -> (&[f64], &[f64]) {
        (&self.xl, &self.xu)
    }
    fn g_bounds(&self) -> (&[f64], &[f64]) {
        (&self.gl, &self.gu)
    }
    fn jac_pattern(&self) -> (&[usize], &[usize]) {
        (&self.jrow, &self.jcol)
    }
    fn f(&self, x: &[f64]) -> f64 {
        self.eval(x, false).f
    }
    fn grad(&self, x: &[f64], out: &mut [f64]) {
        out.copy_from_slice(&self.eval(x, true).grad);
    }
    fn g(&self, x: &[f64], out: &mut [f64]) {
        out.copy_from_slice(&self.eval(x, false).g);
    }
    fn jac(&self, x: &[f64], out: &mut [f64]) {
        out.copy_from_slice(&self.eval(x, true).jac);
    }
    fn hess_pattern(&self) -> (&[usize], &[usize]) {
        (&self.hrow, &self.hcol)
    }
    fn hess(&self, x: &[f64], sigma: f64, lambda: &[f64], out: &mut [f64]) {
        self.hessian(x, sigma, lambda, out);
    }
}

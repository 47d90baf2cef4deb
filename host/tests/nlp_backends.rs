//! Both NLP backends on Hock & Schittkowski problem 71 (IPOPT's own example):
//! min x₁x₄(x₁+x₂+x₃) + x₃ s.t. x₁x₂x₃x₄ ≥ 25, Σxᵢ² = 40, 1 ≤ xᵢ ≤ 5, from
//! (1, 5, 5, 1); the optimum is f* = 17.0140173 at (1, 4.743, 3.821, 1.379).
//! The IPOPT backend is tested with `--features ipopt`.

use strider_host::optimize::{NlpSolver, SolveOptions, SparseNlp};
use strider_host::optimize::solver::Multipliers;

struct Hs071 {
    lo: Vec<f64>,
    hi: Vec<f64>,
    glo: Vec<f64>,
    ghi: Vec<f64>,
    rows: Vec<usize>,
    cols: Vec<usize>,
    hrows: Vec<usize>,
    hcols: Vec<usize>,
    exact: bool,
}

impl Hs071 {
    fn new() -> Self {
        Hs071 {
            lo: vec![1.0; 4],
            hi: vec![5.0; 4],
            glo: vec![25.0, 40.0],
            ghi: vec![2e19, 40.0],
            rows: vec![0, 0, 0, 0, 1, 1, 1, 1],
            cols: vec![0, 1, 2, 3, 0, 1, 2, 3],
            hrows: vec![0, 1, 1, 2, 2, 2, 3, 3, 3, 3],
            hcols: vec![0, 0, 1, 0, 1, 2, 0, 1, 2, 3],
            exact: true,
        }
    }
}

impl SparseNlp for Hs071 {
    fn n(&self) -> usize {
        4
    }
    fn m(&self) -> usize {
        2
    }
    fn x_bounds(&self) -> (&[f64], &[f64]) {
        (&self.lo, &self.hi)
    }
    fn g_bounds(&self) -> (&[f64], &[f64]) {
        (&self.glo, &self.ghi)
    }
    fn jac_pattern(&self) -> (&[usize], &[usize]) {
        (&self.rows, &self.cols)
    }
    fn f(&self, x: &[f64]) -> f64 {
        x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2]
    }
    fn grad(&self, x: &[f64], g: &mut [f64]) {
        g[0] = x[3] * (2.0 * x[0] + x[1] + x[2]);
        g[1] = x[0] * x[3];
        g[2] = x[0] * x[3] + 1.0;
        g[3] = x[0] * (x[0] + x[1] + x[2]);
    }
    fn g(&self, x: &[f64], out: &mut [f64]) {
        out[0] = x[0] * x[1] * x[2] * x[3];
        out[1] = x.iter().map(|v| v * v).sum();
    }
    fn jac(&self, x: &[f64], out: &mut [f64]) {
        out[0] = x[1] * x[2] * x[3];
        out[1] = x[0] * x[2] * x[3];
        out[2] = x[0] * x[1] * x[3];
        out[3] = x[0] * x[1] * x[2];
        for k in 0..4 {
            out[4 + k] = 2.0 * x[k];
        }
    }
    fn hess_pattern(&self) -> (&[usize], &[usize]) {
        if self.exact {
            (&self.hrows, &self.hcols)
        } else {
            (&[], &[])
        }
    }
    fn hess(&self, x: &[f64], s: f64, l: &[f64], out: &mut [f64]) {
        out[0] = s * 2.0 * x[3] + 2.0 * l[1];
        out[1] = s * x[3] + l[0] * x[2] * x[3];
        out[2] = 2.0 * l[1];
        out[3] = s * x[3] + l[0] * x[1] * x[3];
        out[4] = l[0] * x[0] * x[3];
        out[5] = 2.0 * l[1];
        out[6] = s * (2.0 * x[0] + x[1] + x[2]) + l[0] * x[1] * x[2];
        out[7] = s * x[0] + l[0] * x[0] * x[2];
        out[8] = s * x[0] + l[0] * x[0] * x[1];
        out[9] = 2.0 * l[1];
    }
}

fn check(solver: &dyn NlpSolver) {
    let mut iters = Vec::new();
    for exact in [true, false] {
        let opt = SolveOptions { max_iter: 500, max_seconds: 30.0, exact_hessian: exact, ..SolveOptions::default() };
        let nlp = Hs071 { exact, ..Hs071::new() };
        let out = solver.solve(&nlp, &[1.0, 5.0, 5.0, 1.0], &opt);
        println!(
            "{} (exact Hessian {exact}): {:?} f = {} after {} iterations, x = {:?}",
            solver.name(),
            out.status,
            out.objective,
            out.iterations,
            out.x
        );
        assert!(out.status.converged(), "{}: {:?} {}", solver.name(), out.status, out.detail);
        assert!((out.objective - 17.014_017_3).abs() < 1e-4, "{}: f = {}", solver.name(), out.objective);
        iters.push(out.iterations);
    }
    // IPOPT's own example converges in 8 iterations with the exact Hessian
    assert!(iters[0] <= 15, "{}: exact Hessian took {} iterations", solver.name(), iters[0]);
}

/// The multipliers a backend returns satisfy `∇f + J_gᵀ λ − z_L + z_U = 0` at
/// its solution (the convention a warm start hands back to it), and a warm
/// start from the solution with them converges at once.
fn check_warm_start(solver: &dyn NlpSolver, nlp: &Hs071) {
    let fixed = nlp.lo[0] == nlp.hi[0];
    let opt = SolveOptions { max_iter: 500, max_seconds: 30.0, tol: 1e-9, ..SolveOptions::default() };
    let cold = solver.solve(nlp, &[1.0, 5.0, 5.0, 1.0], &opt);
    assert!(cold.status.converged(), "{}: {:?}", solver.name(), cold.status);
    let mu: Multipliers = cold.multipliers.clone().expect("the backend returns multipliers");
    assert!(mu.fits(4, 2), "{mu:?}");
    let (mut grad, mut jac) = ([0.0; 4], [0.0; 8]);
    nlp.grad(&cold.x, &mut grad);
    nlp.jac(&cold.x, &mut jac);
    let (rows, cols) = nlp.jac_pattern();
    let mut r: Vec<f64> = (0..4).map(|i| grad[i] - mu.z_l[i] + mu.z_u[i]).collect();
    for ((&i, &j), v) in rows.iter().zip(cols).zip(jac) {
        r[j] += v * mu.g[i];
    }
    let worst = r.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    assert!(worst < 1e-6, "{}: stationarity residual {r:?} with {mu:?}", solver.name());
    // x₁ = 1 sits on its lower bound with a positive multiplier (fixed
    // there, it has z_L − z_U of that value, however split)
    assert!(mu.z_l[0] - mu.z_u[0] > 0.1, "{}: z_L {:?}, z_U {:?}", solver.name(), mu.z_l, mu.z_u);
    let primal = solver.solve(nlp, &cold.x, &SolveOptions { warm: true, ..opt.clone() });
    let warm = solver.solve(nlp, &cold.x, &SolveOptions { warm: true, multipliers: Some(mu), ..opt.clone() });
    println!(
        "{}{}: cold {} iterations; warm {} without the multipliers, {} with them ({})",
        solver.name(),
        if fixed { ", x₁ fixed" } else { "" },
        cold.iterations,
        primal.iterations,
        warm.iterations,
        warm.detail
    );
    assert!(warm.status.converged(), "{}: {:?} {}", solver.name(), warm.status, warm.detail);
    assert!((warm.objective - 17.014_017_3).abs() < 1e-6, "{}: f = {}", solver.name(), warm.objective);
    assert!(warm.iterations <= 3, "{}: the warm start took {} iterations (cold {})", solver.name(), warm.iterations, cold.iterations);
}

#[test]
fn ripopt_solves_hs071() {
    check(&strider_host::optimize::solver::Ripopt);
}

/// HS071 with x₁ fixed at its optimal value 1 (`x_L = x_U`), as a gait's
/// pinned start is: a backend that eliminates fixed variables must still
/// hand the warm start's multipliers to the right ones.
fn hs071_fixed() -> Hs071 {
    let mut nlp = Hs071::new();
    nlp.hi[0] = 1.0;
    nlp
}

#[test]
fn ripopt_warm_starts_with_multipliers() {
    check_warm_start(&strider_host::optimize::solver::Ripopt, &Hs071::new());
}

/// ripopt 0.8.2 eliminates the fixed variable but applied the warm start's
/// bound multipliers to the reduced problem unmapped (a debug build stopped
/// on a length assertion, 4 against 3); the backend now keeps the variable.
#[test]
fn ripopt_warm_starts_with_multipliers_and_a_fixed_variable() {
    check_warm_start(&strider_host::optimize::solver::Ripopt, &hs071_fixed());
}

#[cfg(feature = "ipopt")]
#[test]
fn ipopt_warm_starts_with_multipliers() {
    check_warm_start(&strider_host::optimize::ipopt::Ipopt, &Hs071::new());
    check_warm_start(&strider_host::optimize::ipopt::Ipopt, &hs071_fixed());
}

#[cfg(feature = "ipopt")]
#[test]
fn ipopt_solves_hs071() {
    check(&strider_host::optimize::ipopt::Ipopt);
}

/// Sequential MUMPS (Debian's IPOPT links `libmumps_seq`) keeps global state:
/// two IPOPT solves at once in one process aborted it ("PB allocation in
/// DMUMPS_LOAD_INIT", `strider sweep --backend ipopt` with two chains). The
/// backend takes a process-wide lock around each solve; here four threads
/// solve HS071 ten times each at once.
#[cfg(feature = "ipopt")]
#[test]
fn ipopt_solves_on_several_threads_at_once() {
    std::thread::scope(|sc| {
        for _ in 0..4 {
            sc.spawn(|| {
                for _ in 0..10 {
                    check(&strider_host::optimize::ipopt::Ipopt);
                }
            });
        }
    });
}

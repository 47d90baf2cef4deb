//! The IPOPT backend (feature `ipopt`): a small binding to IPOPT's C interface
//! (`IpStdCInterface.h`) of the system library, Debian's `coinor-libipopt-dev`
//! (3.11 on bookworm; MUMPS as its linear solver), with its limited-memory
//! Hessian approximation. Written here rather than through the `ipopt` crate,
//! whose build script trips over Debian's static library.

use std::ffi::{c_char, c_int, c_void, CString};
use std::time::Instant;

use super::solver::{warm_multipliers, with_fixed_bound_multipliers, Multipliers, NlpSolver, SolveOptions, SolveOutcome, SparseNlp, Status, WARM_MU, WARM_PUSH};

type Index = c_int;
type Number = f64;
type Bool = c_int;
type Problem = *mut c_void;

type EvalF = extern "C" fn(Index, *mut Number, Bool, *mut Number, *mut c_void) -> Bool;
type EvalGradF = extern "C" fn(Index, *mut Number, Bool, *mut Number, *mut c_void) -> Bool;
type EvalG = extern "C" fn(Index, *mut Number, Bool, Index, *mut Number, *mut c_void) -> Bool;
type EvalJacG =
    extern "C" fn(Index, *mut Number, Bool, Index, Index, *mut Index, *mut Index, *mut Number, *mut c_void) -> Bool;
type EvalH = extern "C" fn(
    Index,
    *mut Number,
    Bool,
    Number,
    Index,
    *mut Number,
    Bool,
    Index,
    *mut Index,
    *mut Index,
    *mut Number,
    *mut c_void,
) -> Bool;

#[link(name = "ipopt")]
extern "C" {
    fn CreateIpoptProblem(
        n: Index,
        x_l: *mut Number,
        x_u: *mut Number,
        m: Index,
        g_l: *mut Number,
        g_u: *mut Number,
        nele_jac: Index,
        nele_hess: Index,
        index_style: Index,
        eval_f: EvalF,
        eval_g: EvalG,
        eval_grad_f: EvalGradF,
        eval_jac_g: EvalJacG,
        eval_h: EvalH,
    ) -> Problem;
    fn FreeIpoptProblem(p: Problem);
    fn SetIntermediateCallback(p: Problem, cb: Intermediate) -> Bool;
    fn AddIpoptStrOption(p: Problem, key: *mut c_char, val: *mut c_char) -> Bool;
    fn AddIpoptNumOption(p: Problem, key: *mut c_char, val: Number) -> Bool;
    fn AddIpoptIntOption(p: Problem, key: *mut c_char, val: Index) -> Bool;
    fn IpoptSolve(
        p: Problem,
        x: *mut Number,
        g: *mut Number,
        obj: *mut Number,
        mult_g: *mut Number,
        mult_x_l: *mut Number,
        mult_x_u: *mut Number,
        user: *mut c_void,
    ) -> c_int;
}

struct User<'a> {
    nlp: &'a dyn SparseNlp,
    iterations: std::cell::Cell<usize>,
    /// The wall-clock end of the solve (`solver.max_seconds`): IPOPT 3.11's
    /// own limit is on CPU time, which the multi-threaded Hessian spends
    /// faster than the clock.
    deadline: Instant,
}

type Intermediate = extern "C" fn(
    Index,
    Index,
    Number,
    Number,
    Number,
    Number,
    Number,
    Number,
    Number,
    Number,
    Index,
    *mut c_void,
) -> Bool;

extern "C" fn intermediate(
    _alg_mod: Index,
    iter: Index,
    _obj: Number,
    _inf_pr: Number,
    _inf_du: Number,
    _mu: Number,
    _d_norm: Number,
    _reg: Number,
    _a_du: Number,
    _a_pr: Number,
    _ls: Index,
    u: *mut c_void,
) -> Bool {
    let u = user(u);
    u.iterations.set(iter.max(0) as usize);
    // false: stop (IPOPT's status 5, user requested stop)
    (Instant::now() < u.deadline) as Bool
}

fn user<'a>(p: *mut c_void) -> &'a User<'a> {
    // SAFETY: IPOPT passes back the pointer given to IpoptSolve, a live `User`.
    unsafe { &*(p as *const User<'a>) }
}

fn slice<'a>(x: *mut Number, n: Index) -> &'a [f64] {
    // SAFETY: IPOPT's arrays have the announced length.
    unsafe { std::slice::from_raw_parts(x, n as usize) }
}

fn slice_mut<'a>(x: *mut Number, n: Index) -> &'a mut [f64] {
    // SAFETY: as above.
    unsafe { std::slice::from_raw_parts_mut(x, n as usize) }
}

extern "C" fn eval_f(n: Index, x: *mut Number, _new: Bool, obj: *mut Number, u: *mut c_void) -> Bool {
    let v = user(u).nlp.f(slice(x, n));
    // SAFETY: obj points to one number.
    unsafe { *obj = v };
    v.is_finite() as Bool
}

extern "C" fn eval_grad_f(n: Index, x: *mut Number, _new: Bool, g: *mut Number, u: *mut c_void) -> Bool {
    let out = slice_mut(g, n);
    user(u).nlp.grad(slice(x, n), out);
    out.iter().all(|v| v.is_finite()) as Bool
}

extern "C" fn eval_g(n: Index, x: *mut Number, _new: Bool, m: Index, g: *mut Number, u: *mut c_void) -> Bool {
    let out = slice_mut(g, m);
    user(u).nlp.g(slice(x, n), out);
    out.iter().all(|v| v.is_finite()) as Bool
}

/// Write a triplet pattern into IPOPT's index arrays.
fn copy_pattern(r: &[usize], c: &[usize], nele: Index, irow: *mut Index, jcol: *mut Index) -> Bool {
    // SAFETY: irow and jcol have nele entries.
    let (ir, jc) = unsafe { (std::slice::from_raw_parts_mut(irow, nele as usize), std::slice::from_raw_parts_mut(jcol, nele as usize)) };
    for k in 0..(nele as usize).min(r.len()) {
        ir[k] = r[k] as Index;
        jc[k] = c[k] as Index;
    }
    1
}

extern "C" fn eval_jac_g(
    n: Index,
    x: *mut Number,
    _new: Bool,
    _m: Index,
    nele: Index,
    irow: *mut Index,
    jcol: *mut Index,
    values: *mut Number,
    u: *mut c_void,
) -> Bool {
    let nlp = user(u).nlp;
    if values.is_null() {
        let (r, c) = nlp.jac_pattern();
        return copy_pattern(r, c, nele, irow, jcol);
    }
    let out = slice_mut(values, nele);
    nlp.jac(slice(x, n), out);
    out.iter().all(|v| v.is_finite()) as Bool
}

extern "C" fn eval_h(
    n: Index,
    x: *mut Number,
    _new: Bool,
    obj_factor: Number,
    m: Index,
    lambda: *mut Number,
    _newl: Bool,
    nele: Index,
    irow: *mut Index,
    jcol: *mut Index,
    values: *mut Number,
    u: *mut c_void,
) -> Bool {
    let nlp = user(u).nlp;
    let (r, c) = nlp.hess_pattern();
    if r.len() != nele as usize {
        return 0; // limited-memory mode: never called
    }
    if values.is_null() {
        return copy_pattern(r, c, nele, irow, jcol);
    }
    let out = slice_mut(values, nele);
    nlp.hess(slice(x, n), obj_factor, slice(lambda, m), out);
    out.iter().all(|v| v.is_finite()) as Bool
}

/// IPOPT (system library, C interface), with the NLP's exact Hessian of the
/// Lagrangian or the limited-memory approximation.
pub struct Ipopt;

/// One IPOPT solve at a time in a process. Debian's IPOPT factors with
/// sequential MUMPS (`libmumps_seq` and its MPI stub), which keeps global
/// state: two solves at once (`strider sweep` with two chains) aborted the
/// process in `DMUMPS_LOAD_INIT` or crashed it. Chains on other threads wait
/// for the lock; the Hessian inside a solve still runs on every core.
static SOLVE_LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn cs(s: &str) -> CString {
    CString::new(s).unwrap_or_default()
}

impl NlpSolver for Ipopt {
    fn name(&self) -> &'static str {
        "ipopt"
    }
    fn solve(&self, nlp: &dyn SparseNlp, x0: &[f64], opt: &SolveOptions) -> SolveOutcome {
        let (n, m) = (nlp.n(), nlp.m());
        let (xl, xu) = nlp.x_bounds();
        let (gl, gu) = nlp.g_bounds();
        let clip = |v: &[f64]| v.iter().map(|x| x.clamp(-1e19, 1e19)).collect::<Vec<f64>>();
        let (mut xl, mut xu, mut gl, mut gu) = (clip(xl), clip(xu), clip(gl), clip(gu));
        let nnz = nlp.jac_pattern().0.len();
        let exact = opt.exact_hessian && !nlp.hess_pattern().0.is_empty();
        let nnz_h = if exact { nlp.hess_pattern().0.len() } else { 0 };
        let warm_mult = warm_multipliers(opt, n, m);
        // held until the problem is freed; a poisoned lock (a panic in an
        // earlier solve's callback) guards no data, so it is taken anyway
        let _one_at_a_time = SOLVE_LOCK.lock().unwrap_or_else(|e| e.into_inner());
        let t0 = Instant::now();
        // SAFETY: the arrays live through the call; IPOPT copies them.
        let p = unsafe {
            CreateIpoptProblem(
                n as Index,
                xl.as_mut_ptr(),
                xu.as_mut_ptr(),
                m as Index,
                gl.as_mut_ptr(),
                gu.as_mut_ptr(),
                nnz as Index,
                nnz_h as Index,
                0,
                eval_f,
                eval_g,
                eval_grad_f,
                eval_jac_g,
                eval_h,
            )
        };
        if p.is_null() {
            return SolveOutcome {
                status: Status::Failed("CreateIpoptProblem failed".into()),
                x: x0.to_vec(),
                objective: f64::NAN,
                iterations: 0,
                seconds: 0.0,
                detail: "CreateIpoptProblem returned null".into(),
                multipliers: None,
            };
        }
        // SAFETY: p is a live problem; the strings outlive the calls.
        unsafe {
            SetIntermediateCallback(p, intermediate);
            let ha = if exact { "exact" } else { "limited-memory" };
            AddIpoptStrOption(p, cs("hessian_approximation").into_raw(), cs(ha).into_raw());
            // adaptive from a guess; monotone from a converged neighbour, where
            // the adaptive rule raised μ from 1e-5 to 1 at the fifth
            // iteration and threw the 20 → 100 interval refinement off
            let mu = if opt.warm { "monotone" } else { "adaptive" };
            AddIpoptStrOption(p, cs("mu_strategy").into_raw(), cs(mu).into_raw());
            // δ_c = 1e-8·μ^¼ on the constraint block of every KKT system, not
            // only when MUMPS reports it singular. The equality Jacobian has
            // full rank (smallest normalized singular value 5e-5 at the
            // 100-interval walk), but its rows and columns differ in scale by
            // orders of magnitude. Without it, MUMPS reported a wrong inertia
            // near the optimum, δ_w climbed to 1e16 and restoration failed at
            // a feasible point (the 100-interval biped walks at 20, 30 and
            // 40 m/min); with it all five converge in 16–34 iterations on
            // the fine grid (BENCHMARKS.md, sixteenth session).
            // `--option perturb_always_cd=no` undoes it.
            AddIpoptStrOption(p, cs("perturb_always_cd").into_raw(), cs("yes").into_raw());
            AddIpoptNumOption(p, cs("tol").into_raw(), opt.tol);
            AddIpoptNumOption(p, cs("constr_viol_tol").into_raw(), opt.constr_tol);
            // the limit is the wall clock (the intermediate callback); CPU
            // time only as a backstop, for a solve on every core
            AddIpoptNumOption(p, cs("max_cpu_time").into_raw(), opt.max_seconds * 8.0);
            AddIpoptIntOption(p, cs("max_iter").into_raw(), opt.max_iter as Index);
            AddIpoptIntOption(p, cs("print_level").into_raw(), opt.print_level.min(12) as Index);
            if warm_mult.is_some() {
                // a solution with its multipliers: start at that primal-dual
                // point, barely pushed from the bounds, near the end of the
                // barrier path
                AddIpoptStrOption(p, cs("warm_start_init_point").into_raw(), cs("yes").into_raw());
                for k in ["warm_start_bound_push", "warm_start_bound_frac", "warm_start_slack_bound_push", "warm_start_slack_bound_frac", "warm_start_mult_bound_push"] {
                    AddIpoptNumOption(p, cs(k).into_raw(), WARM_PUSH);
                }
                AddIpoptNumOption(p, cs("mu_init").into_raw(), WARM_MU);
            } else if opt.warm {
                // a converged neighbour: start with a small barrier parameter
                AddIpoptNumOption(p, cs("mu_init").into_raw(), 1e-4);
                AddIpoptNumOption(p, cs("bound_push").into_raw(), 1e-6);
                AddIpoptNumOption(p, cs("bound_frac").into_raw(), 1e-6);
            }
            for (k, v) in &opt.extra {
                if let Ok(i) = v.parse::<Index>() {
                    AddIpoptIntOption(p, cs(k).into_raw(), i);
                } else if let Ok(x) = v.parse::<f64>() {
                    AddIpoptNumOption(p, cs(k).into_raw(), x);
                } else {
                    AddIpoptStrOption(p, cs(k).into_raw(), cs(v).into_raw());
                }
            }
        }
        let mut x = x0.to_vec();
        let mut g = vec![0.0; m];
        let mut obj = 0.0;
        let (mut mg, mut ml, mut mu) = match warm_mult {
            Some(w) => (w.g.clone(), w.z_l.clone(), w.z_u.clone()),
            None => (vec![0.0; m], vec![0.0; n], vec![0.0; n]),
        };
        let deadline = t0 + std::time::Duration::from_secs_f64(opt.max_seconds.clamp(0.0, 1e9));
        let u = User { nlp, iterations: std::cell::Cell::new(0), deadline };
        // SAFETY: all buffers have the sizes IPOPT expects; `u` outlives the call.
        let code = unsafe {
            let r = IpoptSolve(
                p,
                x.as_mut_ptr(),
                g.as_mut_ptr(),
                &mut obj,
                mg.as_mut_ptr(),
                ml.as_mut_ptr(),
                mu.as_mut_ptr(),
                &u as *const User<'_> as *mut c_void,
            );
            FreeIpoptProblem(p);
            r
        };
        let seconds = t0.elapsed().as_secs_f64();
        let status = match code {
            0 => Status::Optimal,
            1 | 3 | 6 => Status::Acceptable,
            2 => Status::Infeasible,
            // a failed restoration is not a proof of infeasibility: the 30 m/min
            // walk on 100 intervals ended there with a violation of 1e-8
            -2 => Status::Failed("restoration failed".into()),
            // iterations, CPU time, or the wall clock (5, from the callback)
            -1 | -4 | 5 => Status::Limit,
            c => Status::Failed(format!("IPOPT status {c}")),
        };
        // IPOPT 3.11 leaves the objective unset on some exits (the CPU-time
        // limit): report the objective of the point it returns
        let objective = if x.iter().all(|v| v.is_finite()) { nlp.f(&x) } else { obj };
        let multipliers = Multipliers { g: mg, z_l: ml, z_u: mu }.checked(n, m).map(|mu| with_fixed_bound_multipliers(nlp, &x, mu));
        SolveOutcome { status, x, objective, iterations: u.iterations.get(), seconds, detail: format!("IPOPT status {code}"), multipliers }
    }
}

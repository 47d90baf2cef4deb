//! `strider optimize PROBLEM.toml --out DIR`: solve a gait problem and write
//! `report.json`, `gait.json` (the gait table, [`crate::gait`] format),
//! `trajectory.json`, `solution.json` (the start of a `--warm` solve) and plots.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;

use super::solver_args::SolverOverrides;
use crate::optimize::{self, GaitProblem, Start};

/// Arguments of `strider optimize`.
#[derive(Debug, Args)]
pub struct OptimizeArgs {
    /// The problem file (TOML; see `examples/`).
    pub problem: PathBuf,
    /// Output directory (created).
    #[arg(long, default_value = "optimize-out")]
    pub out: PathBuf,
    /// No per-iteration log (stage summaries only).
    #[arg(long)]
    pub quiet: bool,
    /// Override the problem's grid size (intervals of the final grid).
    #[arg(long)]
    pub intervals: Option<usize>,
    /// `--backend`, `--hessian`, `--option`.
    #[command(flatten)]
    pub solver: SolverOverrides,
    /// Override the problem's dynamics (`dynamics.reduced`, `contact.hold`):
    /// `full` (the contact DAE, Sect. 4.1), `held` (the contact DAE with the
    /// stance feet held at every grid point, `contact.hold`; clears
    /// `contact.max_slide`) or `reduced` (the ODE in the independent states,
    /// Sect. 2.4).
    #[arg(long, value_parser = ["full", "held", "reduced"])]
    pub dynamics: Option<String>,
    /// Robustness study: solve from the heuristic guess, then from `N` random
    /// perturbations of it, and count the solves that reach the same optimum
    /// (converged, objective within 1 %). Writes `perturb.json` in `--out`.
    #[arg(long, value_name = "N")]
    pub perturb: Option<usize>,
    /// Seed of the perturbations.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Size of the perturbations: each variable moves by up to this fraction
    /// of (|value| + 0.05), uniformly at random, clipped to its bounds.
    #[arg(long, default_value_t = 0.1)]
    pub perturb_size: f64,
    /// Simulate the optimized cycle open loop with its own torques in the
    /// hybrid simulator, compare it with the collocated one and compute its
    /// largest Floquet multiplier (finite-difference monodromy matrix): into
    /// `report.json` and `simulation.json`.
    #[arg(long)]
    pub simulate: bool,
    /// With --simulate and `actuators.motor`: also the Floquet analysis with
    /// the motors held at their collocated voltages instead of their torques
    /// (the back-EMF damps the joints; `max_floquet_multiplier_voltage`). The
    /// damped replay is stiff: seconds for the demo trot, but it can take
    /// very long (see BENCHMARKS.md).
    #[arg(long, requires = "simulate")]
    pub voltage: bool,
    /// Start from this solution file (the format of
    /// `examples/quadruped-trot-demo-solution.json`: the `solution.json` that
    /// `strider optimize` writes, or `strider demo --write-solution`) instead of the heuristic guess: a solution of a
    /// problem with this robot, schedule and grid, e.g. the energy-optimal
    /// gait as the start of a stability-weighted one.
    #[arg(long, value_name = "FILE")]
    pub warm: Option<PathBuf>,
}

/// The solution in `file` as a [`optimize::Solution`] of `p` without the
/// J_s2 parameter σ, which the warm start seeds (a file that carries σ, the
/// `solution.json` of a stability-weighted solve, has it dropped).
pub fn load_warm(p: &GaitProblem, file: &std::path::Path) -> anyhow::Result<optimize::Solution> {
    let mut base = p.clone();
    base.objective.min_s_h = 0.0;
    let warm = || crate::demo::ShippedSolution::load(file)?.without_sigma(p)?.solution(&base);
    warm().with_context(|| format!("--warm {}", file.display()))
}

/// Write the outputs of a solution into `dir`: `report.json`,
/// `trajectory.json`, `solution.json` (for `--warm`), `gait.json`, for a
/// quadruped `s_h.json` (S_H over the cycle, for `strider compare`), and plots.
pub fn write_outputs(sol: &optimize::Solution, name: &str, dir: &std::path::Path) -> anyhow::Result<optimize::output::Report> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let report = sol.report(name);
    std::fs::write(dir.join("report.json"), serde_json::to_string_pretty(&report)?)?;
    let traj = sol.trajectory(true);
    std::fs::write(dir.join("trajectory.json"), serde_json::to_string(&traj)?)?;
    let generator = format!("strider optimize (status {}, {} iterations)", report.status, report.iterations);
    let file = crate::demo::ShippedSolution::of(sol, generator, name);
    std::fs::write(dir.join("solution.json"), serde_json::to_string(&file)?)?;
    let sh = optimize::output::ShCurve::of(sol);
    if !sh.samples.is_empty() {
        std::fs::write(dir.join("s_h.json"), serde_json::to_string(&sh)?)?;
    }
    let table = sol.gait_table();
    table.save_json(dir.join("gait.json")).context("writing gait.json")?;
    if let Err(e) = table.validate() {
        eprintln!("warning: the gait table does not validate: {e}");
    }
    optimize::output::plot(sol, dir).map_err(|e| anyhow::anyhow!("writing plots: {e}"))?;
    Ok(report)
}

/// Run `strider optimize`.
pub fn run(a: OptimizeArgs) -> anyhow::Result<i32> {
    let mut p = GaitProblem::load(&a.problem)?;
    if let Some(n) = a.intervals {
        p.grid.intervals = n;
        p.grid.refine_from.retain(|&m| m < n);
    }
    a.solver.apply(&mut p.solver)?;
    if let Some(d) = &a.dynamics {
        p.dynamics.reduced = d == "reduced";
        p.set_hold(d == "held");
    }
    if !a.quiet {
        p.solver.print_level = p.solver.print_level.max(5);
    }
    let name = if p.name.is_empty() { a.problem.display().to_string() } else { p.name.clone() };
    if let Some(n) = a.perturb {
        return perturb_study(&p, n, a.seed, a.perturb_size, &a.out);
    }
    let warm = a.warm.as_deref().map(|f| load_warm(&p, f)).transpose()?;
    let start = warm.as_ref().map_or(Start::Heuristic, Start::Warm);
    let sol = optimize::solve(&p, start, &mut |line| eprintln!("{line}"))?;
    let mut r = write_outputs(&sol, &name, &a.out)?;
    if a.simulate {
        let check = if a.voltage { optimize::replay::simulate_with_voltages(&sol) } else { optimize::replay::simulate(&sol) };
        match check {
            Ok(c) => {
                println!(
                    "simulated open loop: span by span (from the collocated state at each interval midpoint, {} spans) the joints end within {} rad of the collocated ones; the whole cycle from its start strays {:.4} rad{}, base height {:+.4} m at the end; largest Floquet multiplier {}{}",
                    c.segments,
                    c.segment_max_joint_deviation_rad.map_or_else(|| format!("- ({})", c.segment_error.clone().unwrap_or_default()), |d| format!("{d:.2e}")),
                    c.max_joint_deviation_rad,
                    c.whole_cycle_error.as_ref().map(|e| format!(" ({e})")).unwrap_or_default(),
                    c.end_height_deviation_m,
                    c.max_floquet_multiplier.map_or_else(|| format!("- ({})", c.floquet_error.clone().unwrap_or_default()), |m| format!("{m:.3e}")),
                    c.growth_summary().map(|g| format!("; fastest divergence {g}")).unwrap_or_default()
                );
                if let Some(vc) = &c.voltage {
                    println!("with the motors at their collocated voltages (back-EMF damping): largest Floquet multiplier {}", vc.summary());
                    r.max_floquet_multiplier_voltage = vc.max_floquet_multiplier;
                }
                r.max_floquet_multiplier = c.max_floquet_multiplier;
                r.simulated_max_joint_deviation_rad = Some(c.max_joint_deviation_rad);
                std::fs::write(a.out.join("simulation.json"), serde_json::to_string_pretty(&c)?)?;
                std::fs::write(a.out.join("report.json"), serde_json::to_string_pretty(&r)?)?;
            }
            Err(e) => println!("simulation of the optimized cycle failed: {e}"),
        }
    }
    println!(
        "{}: {} in {} iterations, {:.3} s; objective {:.6}, max violation {:.1e}; speed {:.4} m/s, step {:.4} m, period {:.4} s, {:.3} J/m",
        name, r.status, r.iterations, r.solve_seconds, r.objective, r.max_violation, r.speed_mps, r.step_length_m, r.period_s, r.energy_per_meter
    );
    println!("stance feet slide by up to {:.2} mm within their phases (the collocation error of the contact)", 1e3 * r.max_stance_drift_m);
    if !r.violated.is_empty() {
        println!("constraints not met:");
        for (n, v) in &r.violated {
            println!("  {n}: {v:.3e}");
        }
    }
    if !r.binding_actuator_constraints.is_empty() {
        println!("binding actuator constraints: {}", r.binding_actuator_constraints.join("; "));
    }
    println!("wrote {}", a.out.display());
    Ok(if sol.outcome.status.converged() { 0 } else { 2 })
}

/// One solve of the robustness study.
#[derive(serde::Serialize)]
struct Trial {
    seed: u64,
    status: optimize::Status,
    iterations: usize,
    seconds: f64,
    objective: f64,
    max_violation: f64,
    same_optimum: bool,
}

/// The lowest objective of the converged solves (`(converged, objective)`).
fn best_optimum(solves: &[(bool, f64)]) -> Option<f64> {
    solves.iter().filter(|(ok, f)| *ok && f.is_finite()).map(|&(_, f)| f).min_by(|a, b| a.total_cmp(b))
}

/// Whether a solve converged to within 1 % of the objective `target`.
fn within_one_percent(converged: bool, objective: f64, target: f64) -> bool {
    converged && (objective - target).abs() <= 0.01 * target.abs()
}

/// `--perturb N`: the heuristic guess on the first grid, then `n` random
/// perturbations of it; a trial reaches the same optimum if it converges on
/// every grid and its objective is within 1 % of the unperturbed solve's.
fn perturb_study(p: &GaitProblem, n: usize, seed: u64, size: f64, out: &std::path::Path) -> anyhow::Result<i32> {
    use rand::{Rng, SeedableRng};
    use std::sync::Arc;
    anyhow::ensure!(size.is_finite() && size >= 0.0, "--perturb-size must be a non-negative number");
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let s = Arc::new(optimize::Setup::new(p)?);
    let first = p.grid.refine_from.first().copied().unwrap_or(p.grid.intervals);
    let shares: Vec<f64> = p.phases.iter().map(|ph| ph.grid_share).collect();
    let tr = optimize::Transcription::new(s, &optimize::guess::uniform(&shares, first));
    let gp = optimize::guess::GuessParams { step_length: p.guess.step_length, crouch: p.guess.crouch };
    let x0 = optimize::guess::heuristic(&tr, &gp);
    let run = |x: Vec<f64>| optimize::solve(p, Start::Point(x), &mut |_| {});
    let reference = run(x0.clone())?;
    let ref_ok = reference.stages.iter().all(|st| st.status.converged());
    let fref = reference.outcome.objective;
    let trial = |seed: u64, sol: &optimize::Solution| {
        let ok = sol.stages.iter().all(|st| st.status.converged());
        let last = sol.stages.last();
        Trial {
            seed,
            status: sol.outcome.status.clone(),
            iterations: sol.stages.iter().map(|st| st.iterations).sum(),
            seconds: sol.stages.iter().map(|st| st.seconds).sum(),
            objective: sol.outcome.objective,
            max_violation: last.map(|st| st.max_violation).unwrap_or(f64::NAN),
            same_optimum: ref_ok && within_one_percent(ok, sol.outcome.objective, fref),
        }
    };
    let r0 = trial(0, &reference);
    eprintln!(
        "reference (heuristic guess): {:?}, {} iterations, {:.2} s, objective {:.6}",
        r0.status, r0.iterations, r0.seconds, r0.objective
    );
    let mut trials = Vec::new();
    for k in 0..n {
        let ts = seed.wrapping_mul(1000).wrapping_add(k as u64);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(ts);
        let x: Vec<f64> = x0
            .iter()
            .enumerate()
            .map(|(i, &v)| (v + size * (v.abs() + 0.05) * rng.gen_range(-1.0..1.0)).clamp(tr.xl[i], tr.xu[i]))
            .collect();
        let sol = run(x)?;
        let t = trial(ts, &sol);
        eprintln!(
            "trial {}/{n} (seed {ts}): {:?}, {} iterations, {:.2} s, objective {:.6}{}",
            k + 1,
            t.status,
            t.iterations,
            t.seconds,
            t.objective,
            if t.same_optimum { "" } else { "  (different)" }
        );
        trials.push(t);
    }
    let same = trials.iter().filter(|t| t.same_optimum).count();
    let name = if p.name.is_empty() { "problem" } else { &p.name };
    println!("{name}: {same} of {n} perturbed starts reach the optimum of the heuristic guess ({fref:.6}) within 1 % (perturbation {size}, seed {seed})");
    // the guess itself may land on a worse local optimum than the
    // perturbed starts: count against the best one found too
    let solves: Vec<(bool, f64)> = std::iter::once(&r0).chain(&trials).map(|t| (t.status.converged(), t.objective)).collect();
    let best = best_optimum(&solves);
    let reach_best = best.map(|b| trials.iter().filter(|t| within_one_percent(t.status.converged(), t.objective, b)).count());
    if let (Some(b), Some(k)) = (best, reach_best) {
        println!(
            "{name}: {k} of {n} perturbed starts reach the best optimum found ({b:.6}) within 1 %{}",
            if within_one_percent(ref_ok, fref, b) { ", as does the guess" } else { "; the guess does not" }
        );
    }
    let j = serde_json::json!({
        "perturbation": size,
        "seed": seed,
        "reference": r0,
        "trials": trials,
        "same_optimum": same,
        "best_objective": best,
        "reach_best": reach_best,
        "count": n,
    });
    std::fs::write(out.join("perturb.json"), serde_json::to_string_pretty(&j)?)?;
    Ok(if ref_ok && same * 10 >= n * 9 { 0 } else { 2 })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_best_optimum_is_the_lowest_converged_objective() {
        let solves = [(true, 0.2584), (true, 0.2342), (false, 0.1), (true, f64::NAN), (true, 0.3313)];
        assert_eq!(best_optimum(&solves), Some(0.2342));
        assert_eq!(best_optimum(&[(false, 1.0)]), None);
        assert!(within_one_percent(true, 0.2360, 0.2342));
        assert!(!within_one_percent(true, 0.2584, 0.2342));
        assert!(!within_one_percent(false, 0.2342, 0.2342));
    }
}

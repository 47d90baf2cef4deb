//! `strider sweep PROBLEM.toml --speeds 0.2,0.33,… --out DIR`: a family of
//! problems that differ in speed, each warm-started from its neighbour's
//! solution, solved in parallel chains (one per core), with one table
//! (`sweep.json`, `sweep.csv`), the fits of step length and energy per metre,
//! and their plots (`step_length.svg`/`.png`, `energy.svg`/`.png`).

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;

use super::solver_args::SolverOverrides;
use crate::optimize::output::{points_chart, Axes};
use crate::optimize::{self, GaitProblem, Start};

/// Arguments of `strider sweep`.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// The base problem; its `speed.fixed` is replaced by each speed.
    pub problem: PathBuf,
    /// Speeds (m/s), comma separated.
    #[arg(long, value_delimiter = ',', required = true)]
    pub speeds: Vec<f64>,
    /// Output directory.
    #[arg(long, default_value = "sweep-out")]
    pub out: PathBuf,
    /// Parallel chains (default: the number of cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// `--backend`, `--hessian`, `--option`.
    #[command(flatten)]
    pub solver: SolverOverrides,
    /// Override the problem's grid size (intervals of the final grid).
    #[arg(long)]
    pub intervals: Option<usize>,
}

/// One row of the sweep table.
#[derive(Debug, Clone, serde::Serialize)]
pub struct SweepRow {
    /// Target speed (m/s).
    pub speed_mps: f64,
    /// Status.
    pub status: String,
    /// Step length (m).
    pub step_length_m: f64,
    /// Period (s).
    pub period_s: f64,
    /// Joule loss per metre (J/m).
    pub energy_per_meter: f64,
    /// Hip amplitude (m).
    pub hip_amplitude_m: f64,
    /// Iterations.
    pub iterations: usize,
    /// Solve time (s).
    pub solve_seconds: f64,
}

/// Least-squares line `y = a + b x`, with r².
pub fn linear_fit(x: &[f64], y: &[f64]) -> (f64, f64, f64) {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    let b = sxy / sxx;
    let a = my - b * mx;
    let ss_res: f64 = x.iter().zip(y).map(|(xi, yi)| (yi - a - b * xi).powi(2)).sum();
    let ss_tot: f64 = y.iter().map(|yi| (yi - my).powi(2)).sum();
    (a, b, 1.0 - ss_res / ss_tot)
}

/// Least-squares fit `E = a / v + b v`, with r².
pub fn hyperbolic_fit(v: &[f64], e: &[f64]) -> (f64, f64, f64) {
    let (mut s11, mut s12, mut s22, mut r1, mut r2) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (&vi, &ei) in v.iter().zip(e) {
        let (f1, f2) = (1.0 / vi, vi);
        s11 += f1 * f1;
        s12 += f1 * f2;
        s22 += f2 * f2;
        r1 += f1 * ei;
        r2 += f2 * ei;
    }
    let det = s11 * s22 - s12 * s12;
    let a = (r1 * s22 - r2 * s12) / det;
    let b = (s11 * r2 - s12 * r1) / det;
    let me = e.iter().sum::<f64>() / e.len() as f64;
    let ss_res: f64 = v.iter().zip(e).map(|(vi, ei)| (ei - a / vi - b * vi).powi(2)).sum();
    let ss_tot: f64 = e.iter().map(|ei| (ei - me).powi(2)).sum();
    (a, b, 1.0 - ss_res / ss_tot)
}

/// The fits of a sweep's converged rows: step length `a + b·v` and energy
/// per metre `a/v + b·v`, each `(a, b, r²)`; `None` below three rows.
pub type Fits = ((f64, f64, f64), (f64, f64, f64));

/// The fits of `rows` (converged ones only, at least three).
pub fn fits(rows: &[&SweepRow]) -> Option<Fits> {
    if rows.len() < 3 {
        return None;
    }
    let v: Vec<f64> = rows.iter().map(|r| r.speed_mps).collect();
    let step = linear_fit(&v, &rows.iter().map(|r| r.step_length_m).collect::<Vec<_>>());
    let energy = hyperbolic_fit(&v, &rows.iter().map(|r| r.energy_per_meter).collect::<Vec<_>>());
    Some((step, energy))
}

/// The plots of a sweep into `dir` (Fig. 2 and the energy relation):
/// `step_length.svg`/`.png`, the optimal step length against speed with its
/// line, and `energy.svg`/`.png`, the Joule loss per metre with its
/// `a/v + b·v` curve. Speeds in m/s, step lengths in m, energy in J/m.
pub fn plot_fits(dir: &std::path::Path, rows: &[&SweepRow], f: &Fits) -> Result<(), Box<dyn std::error::Error>> {
    let (lo, hi) = rows.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), r| (a.min(r.speed_mps), b.max(r.speed_mps)));
    let pad = 0.05 * (hi - lo).max(1e-3);
    let (x0, x1) = ((lo - pad).max(1e-3), hi + pad);
    let curve = |g: &dyn Fn(f64) -> f64| -> Vec<(f64, f64)> { (0..=100).map(|k| x0 + (x1 - x0) * k as f64 / 100.0).map(|v| (v, g(v))).collect() };
    let ((a0, b0, r2), (ah, bh, r2h)) = *f;
    let steps = [("optimal step length".to_string(), rows.iter().map(|r| (r.speed_mps, r.step_length_m)).collect())];
    let line = [(format!("{a0:.3} m + {b0:.3} s · v (r² = {r2:.3})"), curve(&|v| a0 + b0 * v))];
    let axes = |title, ylabel| Axes { title, xlabel: "v (m/s)", ylabel, x: (x0, x1) };
    points_chart(dir, "step_length", &axes("step length against speed (Fig. 2)", "step length (m)"), &steps, &line)?;
    let energy = [("Joule loss per metre J_e1".to_string(), rows.iter().map(|r| (r.speed_mps, r.energy_per_meter)).collect())];
    let hyper = [(format!("{ah:.3} / v + {bh:.3} · v (r² = {r2h:.3})"), curve(&|v| ah / v + bh * v))];
    points_chart(dir, "energy", &axes("energy per metre against speed", "J/m"), &energy, &hyper)
}

/// Solve `base` at each speed; chains of neighbouring speeds run in parallel,
/// each solve warm-started from the previous one in its chain.
pub fn sweep(base: &GaitProblem, speeds: &[f64], jobs: usize, dir: Option<&std::path::Path>) -> Vec<SweepRow> {
    let jobs = jobs.clamp(1, speeds.len().max(1));
    let chunk = speeds.len().div_ceil(jobs);
    let chains: Vec<Vec<(usize, f64)>> =
        speeds.iter().copied().enumerate().collect::<Vec<_>>().chunks(chunk).map(|c| c.to_vec()).collect();
    let mut rows: Vec<Option<SweepRow>> = vec![None; speeds.len()];
    std::thread::scope(|sc| {
        let handles: Vec<_> = chains
            .into_iter()
            .map(|chain| {
                // the dynamics workspaces are large: a main-thread sized stack
                std::thread::Builder::new().stack_size(64 << 20).spawn_scoped(sc, move || {
                    let mut out = Vec::new();
                    let mut prev: Option<optimize::Solution> = None;
                    for (i, v) in chain {
                        let mut p = base.clone();
                        p.speed.fixed = Some(v);
                        p.name = format!("{} at {v:.4} m/s", base.name);
                        let start = match &prev {
                            Some(s) if s.outcome.status.converged() => Start::Warm(s),
                            _ => Start::Heuristic,
                        };
                        let mut sol = optimize::solve(&p, start, &mut |l| eprintln!("[{v:.3} m/s] {l}"));
                        if sol.as_ref().map(|s| !s.outcome.status.converged()).unwrap_or(false) && prev.is_some() {
                            sol = optimize::solve(&p, Start::Heuristic, &mut |l| eprintln!("[{v:.3} m/s, cold] {l}"));
                        }
                        match sol {
                            Ok(s) => {
                                let r = s.report(&p.name);
                                if let Some(d) = dir {
                                    let _ = super::optimize::write_outputs(&s, &p.name, &d.join(format!("v{v:.4}")));
                                }
                                out.push((
                                    i,
                                    SweepRow {
                                        speed_mps: v,
                                        status: r.status.clone(),
                                        step_length_m: r.step_length_m,
                                        period_s: r.period_s,
                                        energy_per_meter: r.energy_per_meter,
                                        hip_amplitude_m: r.hip_amplitude_m,
                                        iterations: r.iterations,
                                        solve_seconds: r.solve_seconds,
                                    },
                                ));
                                prev = Some(s);
                            }
                            Err(e) => eprintln!("[{v:.3} m/s] {e}"),
                        }
                    }
                    out
                })
            })
            .collect();
        for h in handles.into_iter().flatten() {
            if let Ok(v) = h.join() {
                for (i, r) in v {
                    rows[i] = Some(r);
                }
            }
        }
    });
    rows.into_iter().flatten().collect()
}

/// Run `strider sweep`.
pub fn run(a: SweepArgs) -> anyhow::Result<i32> {
    let mut base = GaitProblem::load(&a.problem)?;
    a.solver.apply(&mut base.solver)?;
    if let Some(n) = a.intervals {
        base.grid.intervals = n;
        base.grid.refine_from.retain(|&m| m < n);
    }
    let jobs = a.jobs.unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1));
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let rows = sweep(&base, &a.speeds, jobs, Some(&a.out));
    let ok: Vec<&SweepRow> = rows.iter().filter(|r| r.status == "optimal" || r.status == "acceptable").collect();
    let mut csv = String::from("speed_mps,status,step_length_m,period_s,energy_per_meter,hip_amplitude_m,iterations,solve_seconds\n");
    for r in &rows {
        csv.push_str(&format!(
            "{},{},{},{},{},{},{},{}\n",
            r.speed_mps, r.status, r.step_length_m, r.period_s, r.energy_per_meter, r.hip_amplitude_m, r.iterations, r.solve_seconds
        ));
    }
    std::fs::write(a.out.join("sweep.csv"), csv)?;
    let fits = match fits(&ok) {
        Some(f @ ((a0, b0, r2), (ah, bh, r2h))) => {
            println!("step length = {a0:.4} + {b0:.4} v  (r² = {r2:.4})");
            println!("energy per metre = {ah:.4} / v + {bh:.4} v  (r² = {r2h:.4})");
            plot_fits(&a.out, &ok, &f).map_err(|e| anyhow::anyhow!("plotting the sweep's fits: {e}"))?;
            serde_json::json!({"step_length": {"intercept": a0, "slope": b0, "r2": r2}, "energy_per_meter": {"a_over_v": ah, "b_times_v": bh, "r2": r2h}})
        }
        None => serde_json::Value::Null,
    };
    std::fs::write(a.out.join("sweep.json"), serde_json::to_string_pretty(&serde_json::json!({"rows": rows, "fits": fits}))?)?;
    for r in &rows {
        println!(
            "{:.4} m/s: {} step {:.4} m, period {:.4} s, {:.3} J/m, hip ±{:.4} m, {} it, {:.3} s",
            r.speed_mps, r.status, r.step_length_m, r.period_s, r.energy_per_meter, 0.5 * r.hip_amplitude_m, r.iterations, r.solve_seconds
        );
    }
    Ok(if ok.len() == rows.len() && rows.len() == a.speeds.len() { 0 } else { 2 })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(v: f64, d: f64, e: f64) -> SweepRow {
        SweepRow { speed_mps: v, status: "optimal".into(), step_length_m: d, period_s: d / v, energy_per_meter: e, hip_amplitude_m: 0.0, iterations: 1, solve_seconds: 0.0 }
    }

    /// The fits recover exact data (d = 0.1 + 0.3 v, E = 0.2/v + 5 v) and
    /// the plots are written, with the fits in their legends.
    #[test]
    fn fits_and_plots_of_a_sweep() {
        let rows: Vec<SweepRow> = [0.2, 0.35, 0.5, 0.65, 0.8].iter().map(|&v| row(v, 0.1 + 0.3 * v, 0.2 / v + 5.0 * v)).collect();
        let ok: Vec<&SweepRow> = rows.iter().collect();
        assert!(fits(&ok[..2]).is_none());
        let f = fits(&ok).expect("five rows");
        let ((a0, b0, r2), (ah, bh, r2h)) = f;
        for (got, want) in [(a0, 0.1), (b0, 0.3), (r2, 1.0), (ah, 0.2), (bh, 5.0), (r2h, 1.0)] {
            assert!((got - want).abs() < 1e-9, "{got} against {want}");
        }
        let dir = std::env::temp_dir().join(format!("strider-sweep-plots-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        plot_fits(&dir, &ok, &f).unwrap();
        if crate::optimize::output::font_ready() {
            for file in ["step_length.svg", "step_length.png", "energy.svg", "energy.png"] {
                assert!(dir.join(file).metadata().map(|m| m.len() > 1000).unwrap_or(false), "{file}");
            }
            let svg = std::fs::read_to_string(dir.join("energy.svg")).unwrap();
            assert!(svg.contains("0.200 / v + 5.000 · v"), "the fit is not in the legend");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}

//! `strider demo`: the whole pipeline on the built-in quadruped.
//!
//! 1. **Optimize** the trot of `examples/quadruped-trot-demo.toml` (the
//!    problem of `examples/quadruped-trot.toml` on 20 intervals refined from
//!    10, Joule loss per distance) by direct collocation
//!    ([`crate::optimize::solve`]).
//! 2. **Simulate** the optimized cycle open loop with its own torques in the
//!    hybrid simulator ([`crate::sim`]), compare with the collocated
//!    trajectory, and compute the largest Floquet multiplier of the cycle map
//!    (finite-difference monodromy matrix, [`crate::sim::floquet`]) and the
//!    indices (S_H over the cycle, [`crate::optimize::stability`]). The
//!    same for the shipped stability-weighted trot of Fig. 4
//!    (`examples/quadruped-trot-stability-demo.toml`, J_e1 − 100 σ), set
//!    beside the energy-optimal one ([`crate::cli::compare`]) in `fig4/`.
//! 3. **Upload and run** its gait table on the emulated firmware over the real
//!    wire protocol (software in the loop, [`crate::emulate::run`], on the
//!    time-stepping plant) for a few cycles, with the tracking error: under
//!    PD with the table's feed-forward torques, then once more under
//!    computed torque.
//! 4. **Report**: `report.md`, `report.json` and plots in the output folder,
//!    with the optimizer's own outputs in `optimize/`.
//!
//! Each stage is also a command of its own: `strider optimize`, `strider
//! simulate`, `strider emulate`.
//!
//! The start of the optimization: by default from the shipped IPOPT solution
//! `examples/quadruped-trot-demo-solution.json` (on its own refined grid), which
//! the backend re-solves to its own tolerance, so the numbers are the
//! backend's, checked by its convergence test, not copied. This is the
//! paper's "after good starting values": from Strider's heuristic guess the
//! continuation of `examples/quadruped-trot-demo.toml` (10, then 20 intervals)
//! takes minutes with the exact Hessian, not the demo's few tens of seconds.
//! (The paper's 44 grid points, `examples/quadruped-trot.toml`, converge
//! from the guess by the continuation 10 → 20 → 43 intervals, in about 4
//! minutes with IPOPT; the demo uses the 21-point grid.)
//! `--start guess` runs that cold solve with any backend (and `--write-solution`
//! refreshes the shipped file from it).

use std::path::{Path, PathBuf};

use anyhow::Context;
use serde::Serialize;

use crate::emulate::{run as emulate, EmulateOptions, EmulateReport};
use strider_firmware::control::Law;
use crate::optimize::output::Report;
use crate::optimize::stability::{ShSample, DEFAULT_V_TIP_MAX};
use crate::optimize::{self, GaitProblem, Solution, SolveOutcome, Start, Status, Transcription};
pub use crate::optimize::replay::{simulate, SimCheck};

/// The demo's problem: the shipped trot.
pub const TROT_TOML: &str = include_str!("../../../examples/quadruped-trot-demo.toml");
/// An IPOPT solution of [`TROT_TOML`] on its grid (variables `x`), the warm
/// start of the default backend.
pub const TROT_SOLUTION: &str = include_str!("../../../examples/quadruped-trot-demo-solution.json");

/// The stability-weighted trot of Fig. 4 (J_s2 weighted with J_e1).
pub const WEIGHTED_TOML: &str = include_str!("../../../examples/quadruped-trot-stability-demo.toml");
/// An IPOPT solution of [`WEIGHTED_TOML`] (with its σ), on the grid of [`TROT_SOLUTION`].
pub const WEIGHTED_SOLUTION: &str = include_str!("../../../examples/quadruped-trot-stability-demo-solution.json");

/// Where the optimization starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DemoStart {
    /// The shipped solution if it fits the problem, else the heuristic guess.
    Auto,
    /// Strider's heuristic guess.
    Guess,
    /// The shipped IPOPT solution, re-solved by the backend.
    Shipped,
}

/// Options of the demo.
#[derive(Debug, Clone)]
pub struct DemoOptions {
    /// Output folder.
    pub out: PathBuf,
    /// NLP backend; default IPOPT when built with it, else ripopt.
    pub backend: Option<String>,
    /// Start of the optimization.
    pub start: DemoStart,
    /// Gait cycles on the emulated firmware.
    pub cycles: u32,
    /// Write the optimized variables here (to refresh the shipped solution).
    pub write_solution: Option<PathBuf>,
    /// Wall-time budget of each NLP solve (s); the problem's own limit if smaller.
    pub max_optimize_seconds: f64,
    /// Start from this solution file (the shipped file's format) instead of
    /// the copy of `examples/quadruped-trot-demo-solution.json` built into the binary.
    pub solution: Option<PathBuf>,
}

/// The shipped solution file.
#[derive(Debug, Clone, serde::Deserialize, Serialize)]
pub struct ShippedSolution {
    /// How it was made.
    pub generator: String,
    /// Problem name.
    pub problem: String,
    /// Number of NLP variables (must match the transcription).
    pub variables: usize,
    /// The variables.
    pub x: Vec<f64>,
    /// Per phase, the interval shares of the phase duration of the grid the
    /// variables live on (a refined grid is not uniform); uniform if absent.
    #[serde(default)]
    pub fracs: Vec<Vec<f64>>,
    /// The solve's multipliers, if it returned them: a `--warm` start of
    /// the same problem resumes from the primal-dual point.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub multipliers: Option<crate::optimize::solver::Multipliers>,
}

/// Everything the demo found (`report.json`).
#[derive(Debug, Clone, Serialize)]
pub struct DemoReport {
    /// Backend used.
    pub backend: String,
    /// `guess` or `shipped solution`.
    pub start: String,
    /// The optimizer's report (sizes, status, speed, stride, energy, min S_H, …).
    pub optimization: Report,
    /// The paper's NLP size at 44 grid points: variables, equality, inequality constraints.
    pub paper_nlp_size: [usize; 3],
    /// S_H at the grid points of the optimized cycle (kg·m²/s).
    pub s_h: Vec<ShSample>,
    /// The open-loop simulation and Floquet analysis.
    pub simulation: Option<SimCheck>,
    /// Why the simulation failed, if it did.
    pub simulation_error: Option<String>,
    /// The emulator run (PD with the table's feed-forward torques).
    pub emulation: Option<EmulateReport>,
    /// The same run under computed torque.
    pub emulation_computed_torque: Option<EmulateReport>,
    /// Why the emulation failed, if it did.
    pub emulation_error: Option<String>,
    /// Wall time per stage (s): optimize, simulate, emulate, report.
    pub stage_seconds: [f64; 4],
    /// Set when the re-solve of the shipped solution did not converge and
    /// the later stages ran on the shipped solution instead: why.
    pub fallback: Option<String>,
    /// Fig. 4: the energy-optimal trot and the shipped stability-weighted
    /// one side by side (empty if that stage failed: `fig4_error`).
    pub fig4: Vec<crate::cli::compare::Row>,
    /// Why the Fig. 4 comparison is missing.
    pub fig4_error: Option<String>,
}

fn default_backend() -> &'static str {
    if cfg!(feature = "ipopt") {
        "ipopt"
    } else {
        "ripopt"
    }
}

impl ShippedSolution {
    /// This solution as a [`Solution`] of `p` on its own grid (uniform if the
    /// file has none): an error if `p` transcribes to another number of
    /// variables (another robot, schedule or grid).
    pub fn solution(&self, p: &GaitProblem) -> anyhow::Result<Solution> {
        // a solution is in full coordinates, also of a reduced-dynamics problem
        let tr = self.transcription(p)?;
        if let Some(x) = self.across_hold(p, &tr)? {
            // its multipliers belong to the other problem
            let outcome = SolveOutcome::given(Status::Optimal, x.clone(), self.generator.clone());
            return Ok(Solution::at(tr, x, outcome));
        }
        anyhow::ensure!(
            self.variables == tr.n && self.x.len() == tr.n,
            "the solution has {} variables, the transcription of `{}` on its grid {} (same robot, schedule and grid needed)",
            self.x.len(),
            p.name,
            tr.n
        );
        let outcome = SolveOutcome { multipliers: self.multipliers.clone(), ..SolveOutcome::given(Status::Optimal, self.x.clone(), self.generator.clone()) };
        Ok(Solution::at(tr, self.x.clone(), outcome))
    }

    /// A solution of `p` with `contact.hold` flipped (the other layout: the
    /// velocity corrections `γ` added or dropped), moved onto `tr`, the
    /// transcription of `p` on the same grid; `None` if this solution is not
    /// one of that problem either (or is one of `p` itself).
    fn across_hold(&self, p: &GaitProblem, tr: &Transcription) -> anyhow::Result<Option<Vec<f64>>> {
        if self.x.len() == tr.n {
            return Ok(None);
        }
        let mut q = p.clone();
        q.set_hold(!p.contact.hold);
        let other = self.transcription(&q)?;
        Ok(if other.n == self.x.len() { optimize::guess::across_hold(&other, &self.x, tr) } else { None })
    }

    /// The full-coordinate transcription of `p` on this solution's grid.
    pub fn transcription(&self, p: &GaitProblem) -> anyhow::Result<Transcription> {
        let s = std::sync::Arc::new(optimize::Setup::new(p)?.full());
        let shares: Vec<f64> = p.phases.iter().map(|ph| ph.grid_share).collect();
        let fracs = if self.fracs.is_empty() { optimize::guess::uniform(&shares, p.grid.intervals) } else { self.fracs.clone() };
        Ok(Transcription::new(s, &fracs))
    }

    /// Drop the J_s2 parameter σ (eq. 17-18) from a solution of `p` that
    /// carries it (a stability-weighted gait's own `solution.json`); a
    /// solution without it is left as it is.
    pub fn without_sigma(mut self, p: &GaitProblem) -> anyhow::Result<Self> {
        if p.objective.min_s_h > 0.0 {
            let tr = self.transcription(p)?;
            if let Some(i) = tr.sigma.filter(|&i| self.x.len() == tr.n && i < self.x.len()) {
                self.x.remove(i);
                self.variables = self.x.len();
                // they belong to the problem with σ
                self.multipliers = None;
            }
        }
        Ok(self)
    }

    /// The file of a solution (its full-coordinate point and grid).
    pub fn of(sol: &Solution, generator: String, problem: &str) -> Self {
        ShippedSolution {
            generator,
            problem: problem.to_string(),
            variables: sol.tr.n,
            x: sol.x.clone(),
            fracs: sol.tr.phases.iter().map(|pv| pv.frac.clone()).collect(),
            multipliers: sol.outcome.multipliers.clone(),
        }
    }

    /// Read a solution file (JSON).
    pub fn load(file: &Path) -> anyhow::Result<Self> {
        let text = std::fs::read_to_string(file).with_context(|| format!("reading {}", file.display()))?;
        serde_json::from_str(&text).with_context(|| format!("{}", file.display()))
    }
}

/// The shipped solution as a [`Solution`] on `p`'s grid, for a warm start.
fn shipped(p: &GaitProblem, file: Option<&Path>) -> anyhow::Result<Solution> {
    let sh: ShippedSolution = match file {
        Some(f) => ShippedSolution::load(f)?,
        None => serde_json::from_str(TROT_SOLUTION).context("examples/quadruped-trot-demo-solution.json")?,
    };
    sh.solution(p).context(
        "refresh the shipped solution with `strider demo --backend ipopt --start guess --write-solution examples/quadruped-trot-demo-solution.json` (a build with --features ipopt)",
    )
}

/// Run the demo; `log` gets a line per step.
pub fn run(o: &DemoOptions, log: &mut dyn FnMut(&str)) -> anyhow::Result<DemoReport> {
    let mut p = GaitProblem::from_toml(TROT_TOML, "examples/quadruped-trot-demo.toml")?;
    p.solver.backend = o.backend.clone().unwrap_or_else(|| default_backend().to_string());
    p.solver.print_level = 0;
    p.solver.max_seconds = p.solver.max_seconds.min(o.max_optimize_seconds);
    let from_shipped = match o.start {
        DemoStart::Guess => false,
        DemoStart::Shipped => true,
        DemoStart::Auto => true,
    };
    std::fs::create_dir_all(&o.out).with_context(|| format!("creating {}", o.out.display()))?;
    let t = std::time::Instant::now();
    log(&format!("1/4 optimize: {} with {}, from {}", p.name, p.solver.backend, if from_shipped { "the shipped IPOPT solution" } else { "the heuristic guess" }));
    let warm = if from_shipped {
        match shipped(&p, o.solution.as_deref()) {
            Ok(w) => Some(w),
            Err(e) if o.start == DemoStart::Auto => {
                log(&format!("    no usable shipped solution ({e}); starting from the heuristic guess"));
                None
            }
            Err(e) => return Err(e),
        }
    } else {
        None
    };
    let from_shipped = warm.is_some();
    let start = warm.as_ref().map_or(Start::Heuristic, Start::Warm);
    let solved = optimize::solve(&p, start, &mut |l| log(&format!("    {l}")))?;
    // a re-solve of the shipped solution that does not converge (another
    // backend's tolerance, its time budget) must not replace that solution
    let (sol, fallback) = match warm {
        Some(w) if !solved.outcome.status.converged() => {
            let why = format!(
                "the {} re-solve of the shipped solution stopped with {:?} after {} iterations; the later stages use the shipped IPOPT solution itself",
                p.solver.backend, solved.outcome.status, solved.outcome.iterations
            );
            log(&format!("    {why}"));
            (w, Some(why))
        }
        _ => (solved, None),
    };
    let report = crate::cli::optimize::write_outputs(&sol, &p.name, &o.out.join("optimize"))?;
    if let Some(path) = &o.write_solution {
        let sh = ShippedSolution::of(
            &sol,
            format!("strider demo --backend {} (status {}, {} iterations)", p.solver.backend, report.status, report.iterations),
            &p.name,
        );
        std::fs::write(path, serde_json::to_string(&sh)?).with_context(|| format!("writing {}", path.display()))?;
    }
    let t_opt = t.elapsed().as_secs_f64();
    log(&format!(
        "    {}: {} iterations, {:.2} s; {:.3} m/s, stride {:.3} m, {:.3} J/m, min S_H {}",
        report.status,
        report.iterations,
        report.solve_seconds,
        report.speed_mps,
        2.0 * report.step_length_m,
        report.energy_per_meter,
        report.min_s_h.map_or("-".into(), |v| format!("{v:.4}"))
    ));
    if !sol.outcome.status.converged() && fallback.is_none() {
        log("    the optimization did not converge: the later stages run on its last point");
    }
    let t = std::time::Instant::now();
    log("2/4 simulate: one cycle open loop with the optimized torques, Floquet multipliers");
    let (simulation, simulation_error) = match crate::optimize::replay::simulate_with_voltages(&sol) {
        Ok(c) => {
            log(&format!(
                "    span by span within {} rad of the collocated cycle; whole cycle within {:.4} rad{}; largest Floquet multiplier {}{}",
                fmt_sci(c.segment_max_joint_deviation_rad),
                c.max_joint_deviation_rad,
                c.whole_cycle_error.as_ref().map(|e| format!(" ({e})")).unwrap_or_default(),
                c.max_floquet_multiplier.map_or("-".into(), |m| format!("{m:.3e}")),
                c.growth_summary().map(|g| format!("; fastest divergence {g}")).unwrap_or_default()
            ));
            (Some(c), None)
        }
        Err(e) => {
            log(&format!("    simulation failed: {e}"));
            (None, Some(e.to_string()))
        }
    };
    if let Some(vc) = simulation.as_ref().and_then(|c| c.voltage.as_ref()) {
        log(&format!("    with the motors at their collocated voltages: largest Floquet multiplier {}", vc.summary()));
    }
    let energy_floquet = simulation.as_ref().map(|c| (c.max_floquet_multiplier, c.voltage.as_ref().and_then(|v| v.max_floquet_multiplier))).unwrap_or_default();
    let (fig4, fig4_error) = match fig4(&o.out, energy_floquet) {
        Ok(rows) => {
            for r in &rows {
                log(&format!(
                    "    Fig. 4, {}: {:.4} J/m, min S_H {}, largest Floquet multiplier {} (motor voltages held: {})",
                    r.label,
                    r.energy_per_meter,
                    r.min_s_h.map_or("-".into(), |v| format!("{v:.6}")),
                    r.max_floquet_multiplier.map_or("-".into(), |m| format!("{m:.3e}")),
                    r.max_floquet_multiplier_voltage.map_or("-".into(), |m| format!("{m:.3e}"))
                ));
            }
            (rows, None)
        }
        Err(e) => {
            log(&format!("    Fig. 4 comparison failed: {e:#}"));
            (Vec::new(), Some(format!("{e:#}")))
        }
    };
    let t_sim = t.elapsed().as_secs_f64();
    let t = std::time::Instant::now();
    log(&format!("3/4 emulate: upload the gait table to the firmware (software in the loop) and run {} cycles", o.cycles));
    let table = sol.gait_table();
    let opts = EmulateOptions { cycles: o.cycles, law: Law::PdFeedForward, ..EmulateOptions::default() };
    let emulation_computed_torque = emulate(Some(&table), &EmulateOptions { law: Law::ComputedTorque, ..opts.clone() }).ok();
    if let Some(r) = &emulation_computed_torque {
        log(&format!(
            "    computed torque: {} cycles, fell: {}{}, tracking RMS {:.4} rad",
            r.cycles_completed,
            r.fell,
            r.fall_reason.as_ref().map(|s| format!(" ({s})")).unwrap_or_default(),
            r.tracking_rms_all_rad
        ));
    }
    let (emulation, emulation_error) = match emulate(Some(&table), &opts) {
        Ok(r) => {
            log(&format!(
                "    PD with feed-forward: {} cycles, fell: {}, tracking RMS {:.4} rad, walked {:.3} m (table {:.3} m)",
                r.cycles_completed, r.fell, r.tracking_rms_all_rad, r.distance_m, r.planned_distance_m
            ));
            (Some(r), None)
        }
        Err(e) => {
            log(&format!("    emulation failed: {e}"));
            (None, Some(e.to_string()))
        }
    };
    let t_emu = t.elapsed().as_secs_f64();
    let t = std::time::Instant::now();
    log(&format!("4/4 report: {}", o.out.display()));
    let mut r = DemoReport {
        backend: p.solver.backend.clone(),
        start: if from_shipped { "shipped solution".into() } else { "guess".into() },
        s_h: sol.s_h_over_cycle(DEFAULT_V_TIP_MAX),
        optimization: report,
        paper_nlp_size: [1621, 1100, 264],
        simulation,
        simulation_error,
        emulation,
        emulation_computed_torque,
        emulation_error,
        stage_seconds: [t_opt, t_sim, t_emu, 0.0],
        fallback,
        fig4,
        fig4_error,
    };
    plots(&sol, &r, &o.out).map_err(|e| anyhow::anyhow!("writing plots: {e}"))?;
    r.stage_seconds[3] = t.elapsed().as_secs_f64();
    std::fs::write(o.out.join("report.json"), serde_json::to_string_pretty(&r)?)?;
    std::fs::write(o.out.join("report.md"), markdown(&r))?;
    Ok(r)
}

/// Fig. 4: the demo's energy-optimal trot (its outputs already in
/// `out/optimize`, its largest Floquet multiplier `energy_floquet`) beside the
/// shipped stability-weighted trot ([`WEIGHTED_SOLUTION`], simulated here
/// for its multiplier), its outputs into `out/optimize-weighted`, the
/// comparison (table, S_H of both over the cycle) into `out/fig4`.
fn fig4(out: &Path, energy_floquet: (Option<f64>, Option<f64>)) -> anyhow::Result<Vec<crate::cli::compare::Row>> {
    use crate::cli::compare;
    let p = GaitProblem::from_toml(WEIGHTED_TOML, "examples/quadruped-trot-stability-demo.toml")?;
    let sh: ShippedSolution = serde_json::from_str(WEIGHTED_SOLUTION).context("examples/quadruped-trot-stability-demo-solution.json")?;
    let sol = sh.solution(&p).context("examples/quadruped-trot-stability-demo-solution.json")?;
    let dir = out.join("optimize-weighted");
    crate::cli::optimize::write_outputs(&sol, &p.name, &dir)?;
    let floquet = crate::optimize::replay::simulate_with_voltages(&sol).ok().map(|c| (c.max_floquet_multiplier, c.voltage.and_then(|v| v.max_floquet_multiplier))).unwrap_or_default();
    let labels = ["energy-optimal (J_e1)", "stability-weighted (J_e1 − 100 σ)"];
    let mut rows = Vec::new();
    let mut curves = Vec::new();
    for ((d, label), m) in [out.join("optimize"), dir].iter().zip(labels).zip([energy_floquet, floquet]) {
        let mut r = compare::row(d, Some(label))?;
        (r.max_floquet_multiplier, r.max_floquet_multiplier_voltage) = m;
        if let Some(c) = compare::curve(d)? {
            curves.push((label.to_string(), c));
        }
        rows.push(r);
    }
    compare::write(&out.join("fig4"), &rows, &curves, "s_h")?;
    Ok(rows)
}

/// The plots: joint angles, S_H, contact forces over the cycle, tracking error per joint.
fn plots(sol: &Solution, r: &DemoReport, dir: &Path) -> Result<(), Box<dyn std::error::Error>> {
    use crate::optimize::output::{line_chart, Series};
    let s = &*sol.tr.s;
    let pts = sol.trajectory(true);
    let names = &sol.gait_table().joints;
    let joints: Vec<(String, Vec<(f64, f64)>)> = s
        .actuated
        .iter()
        .zip(names)
        .map(|(&i, j)| (j.name.clone(), pts.iter().map(|p| (p.t, p.q[i])).collect()))
        .collect();
    let sh: Vec<(String, Vec<(f64, f64)>)> = vec![("S_H".into(), r.s_h.iter().filter(|x| x.s_h.is_finite()).map(|x| (x.t, x.s_h)).collect())];
    let half = sol.contact_forces();
    let period = pts.last().map(|p| p.t).unwrap_or(1.0);
    let tail = if s.half { 0.5 * period } else { period };
    let nrow = s.normal_row();
    let forces: Vec<(String, Vec<(f64, f64)>)> = (0..s.feet.len())
        .map(|f| {
            let mut v: Vec<(f64, f64)> = half.iter().map(|(t, fs)| (*t, fs[f][nrow])).collect();
            if s.half {
                let g = s.foot_perm[f];
                v.extend(half.iter().map(|(t, fs)| (t + tail, fs[g][nrow])));
            }
            (format!("{} normal force", s.feet[f]), v)
        })
        .collect();
    let t1 = period.max(1e-6);
    let charts: [(&str, &str, &str, &str, f64, &Series); 3] = [
        ("joints", "joint angles over the cycle", "t (s)", "rad", t1, &joints),
        ("s_h", "stability index S_H over the cycle", "t (s)", "kg·m²/s", t1, &sh),
        ("forces", "normal contact forces over the cycle", "t (s)", "N", t1, &forces),
    ];
    for (file, title, xl, yl, x1, ser) in charts {
        line_chart(dir, file, title, xl, yl, x1, ser)?;
    }
    if let Some(e) = &r.emulation {
        let rms: Vec<(f64, f64)> = e.tracking_rms_rad.iter().enumerate().map(|(k, v)| (k as f64, *v)).collect();
        let max: Vec<(f64, f64)> = e.tracking_max_rad.iter().enumerate().map(|(k, v)| (k as f64, *v)).collect();
        let ser = vec![("RMS tracking error".to_string(), rms), ("largest tracking error".to_string(), max)];
        line_chart(dir, "tracking", "tracking error per joint on the emulated firmware", "joint (FL abd, flex, knee, FR …, HL …, HR …)", "rad", 11.0, &ser)?;
    }
    Ok(())
}

fn fmt_opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("–".into(), |x| format!("{x:.digits$}"))
}

fn fmt_sci(v: Option<f64>) -> String {
    v.map_or("–".into(), |x| format!("{x:.2e}"))
}

/// The human-readable report.
pub fn markdown(r: &DemoReport) -> String {
    let o = &r.optimization;
    let mut m = String::new();
    let mut w = |s: String| {
        m.push_str(&s);
        m.push('\n');
    };
    w("# Strider demo: an optimized quadruped trot, simulated and run on the emulated firmware".into());
    w(String::new());
    w(format!(
        "The built-in Sony-like quadruped (1.5 kg, 9 links, universal hips, 18 position states) trots; the gait was optimized by direct collocation (Hermite-Simpson, {} backend, from {}), simulated open loop with its own torques, then uploaded over the wire protocol to the firmware's control loop running against the simulator (software in the loop).",
        r.backend, r.start
    ));
    if let Some(f) = &r.fallback {
        w(String::new());
        w(format!("**Note:** {f}."));
    }
    w(String::new());
    w("## 1. The optimized gait".into());
    w(String::new());
    w(format!("| quantity | value | meaning |\n|---|---|---|"));
    w(format!("| status | {} ({} iterations, {:.2} s in the solver) | `optimal`: the solver's KKT test passed |", o.status, o.iterations, o.solve_seconds));
    w(format!("| speed | {:.3} m/s | average forward speed over the cycle (fixed by the problem) |", o.speed_mps));
    w(format!("| stride length | {:.3} m | distance per full cycle (two steps) |", 2.0 * o.step_length_m));
    w(format!("| period | {:.3} s | one full cycle of all four legs |", o.period_s));
    w(format!("| energy per metre | {:.3} J/m | Joule loss in the motors per metre walked (J_e1, the objective) |", o.energy_per_meter));
    w(format!("| min S_H | {} kg·m²/s | the smallest angular-momentum stability margin over the cycle (eq. 16-17; below 0 the robot tips over its support line if uncontrolled) |", fmt_opt(o.min_s_h, 4)));
    w(format!("| max violation | {:.1e} | largest constraint residual of the solution |", o.max_violation));
    w(String::new());
    w(format!(
        "NLP size (this grid): {} variables, {} equality and {} inequality constraints ({} Jacobian nonzeros); the paper's trot at 44 grid points had {}, {} and {} (Strider at 44 grid points: 5797, 5282 and 348, `examples/quadruped-trot.toml`). Strider's transcription carries the accelerations and contact forces as variables at every grid point *and* every interval midpoint (Hermite-Simpson collocation, with an inverse-dynamics residual) and the full 36 states, where the paper's DIRCOL used the states and controls at the grid points of a reduced model; the NLP is larger but every constraint touches one point, so it stays very sparse.",
        o.variables, o.equality_constraints, o.inequality_constraints, o.jacobian_nonzeros, r.paper_nlp_size[0], r.paper_nlp_size[1], r.paper_nlp_size[2]
    ));
    w(String::new());
    w("Plots: `joints.png` (the twelve joint angles over the cycle), `s_h.png` (S_H over the cycle, as the paper's Fig. 4), `forces.png` (the normal contact force of each foot: the diagonal pairs alternate). The optimizer's own outputs (gait table `gait.json`, `report.json`, trajectory, height and torque plots) are in `optimize/`.".into());
    w(String::new());
    w("## 2. Simulation (open loop, the optimized torques only)".into());
    w(String::new());
    match (&r.simulation, &r.simulation_error) {
        (Some(c), _) => {
            w(format!(
                "- span by span (each stretch between two interval midpoints simulated from the collocated state, {} spans): the joints end within **{}** rad of the collocated ones, the base within {} m. That is the collocation's own error (Hermite-Simpson, shrinking with the cube of the interval length); it says the simulator and the optimizer model the same robot.",
                c.segments,
                fmt_sci(c.segment_max_joint_deviation_rad),
                fmt_sci(c.segment_max_base_deviation_m)
            ));
            w(format!(
                "- the whole cycle from the collocated start, open loop: the joints stray up to {:.4} rad over one cycle ({:.3} s){}; the base height ends {:+.4} m off. An unstable gait leaves its plan exponentially: the next line says how fast.",
                c.max_joint_deviation_rad,
                c.period_s,
                c.whole_cycle_error.as_ref().map(|e| format!(" (the simulation {e})")).unwrap_or_default(),
                c.end_height_deviation_m
            ));
            w(format!("- largest Floquet multiplier of the cycle map (product of the spans' transition matrices): **{}** (above 1: the open-loop gait is unstable and needs the feedback of the controller; the paper's trots had 664 and 630, and a value orders of magnitude above those means that open-loop deviations grow far faster in this model: BENCHMARKS.md, \"Floquet multipliers by multiple shooting\"){}.", fmt_sci(c.max_floquet_multiplier), c.floquet_error.as_ref().map(|e| format!(" — {e}")).unwrap_or_default()));
            if let Some(g) = c.growth_summary() {
                w(format!("- what diverges: the fastest local growth along the cycle is {g}. A stance knee with its hip flexion is a nearly straight stance leg buckling under the robot's weight: with the torques fixed only the light leg's inertia resists (`optimize::replay`), so the legs, not the torso, set the multiplier; the controller's joint feedback removes that mode."));
            }
            if let Some(vc) = &c.voltage {
                w(format!(
                    "- the same analysis with the motors held at their collocated voltages instead of their torques (the open loop of voltage-driven motors, eq. 19's motor: the back-EMF damps every joint about its planned speed by {:.3} N·m·s/rad): largest Floquet multiplier **{}**{}{}. The damping stops the legs' buckling, so what remains is the torso's own divergence, of the paper's order (664 and 630).",
                    vc.damping_nm_s_per_rad,
                    fmt_sci(vc.max_floquet_multiplier),
                    vc.max_growth_rate_per_s.map(|r| format!(", fastest divergence {r:.1} /s in {}", vc.growth_mode.iter().map(|(n, _)| n.as_str()).collect::<Vec<_>>().join(", "))).unwrap_or_default(),
                    vc.error.as_ref().map(|e| format!(" — {e}")).unwrap_or_default()
                ));
            }
            w(format!("- min S_H of the simulated cycle: {} kg·m²/s.", fmt_opt(c.min_s_h_simulated, 4)));
        }
        (None, Some(e)) => w(format!("The simulation failed: {e}")),
        _ => {}
    }
    w(String::new());
    w("### Fig. 4: energy-optimal and stability-weighted".into());
    w(String::new());
    if r.fig4.is_empty() {
        w(format!("The comparison failed: {}", r.fig4_error.as_deref().unwrap_or("no gaits")));
    } else {
        w("The paper's Fig. 4 sets an energy-optimal trot beside one that also maximizes the smallest S_H over the cycle (the min-max criterion J_s2, eq. 17-18, weighted with J_e1). The first row is the trot above; the second is the shipped solution of `examples/quadruped-trot-stability-demo.toml`, simulated here the same way. The weighted trot should have the higher min S_H and cost more energy per metre; the paper's largest Floquet multipliers were 664 and 630 (the weighted one slightly lower). The multipliers are given open loop in the torques (the paper's definition) and in the motor voltages (see above). S_H of both over the cycle: `fig4/s_h.svg`.".into());
        w(String::new());
        w(crate::cli::compare::markdown(&r.fig4));
    }
    w(String::new());
    w("## 3. On the emulated firmware (software in the loop)".into());
    w(String::new());
    match (&r.emulation, &r.emulation_error) {
        (Some(e), _) => {
            w(format!("- upload over the emulated serial line: {} frames sent, {} retransmitted, {:.3} s; the firmware accepted the table (its model hash and actuator limits matched).", e.frames_sent, e.frames_retransmitted, e.upload_s));
            w("- the robot: the built-in quadruped on the time-stepping simulator (rigid contacts with Coulomb friction, 0.25 ms steps, always at the control time); the firmware: PD on the joints with the table's feed-forward torques, at 1 kHz.".into());
            w(format!("- ran {} cycles; fell: **{}**{}; final mode {}.", e.cycles_completed, e.fell, e.fall_reason.as_ref().map(|s| format!(" ({s})")).unwrap_or_default(), e.final_mode));
            w(format!("- walked {:.3} m (the table plans {:.3} m).", e.distance_m, e.planned_distance_m));
            w(format!("- tracking error, all joints: RMS {:.4} rad; per joint in `tracking.png`.", e.tracking_rms_all_rad));
            w(format!("- min S_H measured by the firmware: {} kg·m²/s.", fmt_opt(e.min_s_h, 4)));
            if let Some(c) = &r.emulation_computed_torque {
                w(format!(
                    "- the same table under computed torque (the firmware's model-based law, with the base's acceleration made consistent with the stance feet): {} cycles, fell: **{}**{}, walked {:.3} m, tracking RMS {:.4} rad.{}",
                    c.cycles_completed,
                    c.fell,
                    c.fall_reason.as_ref().map(|s| format!(" ({s})")).unwrap_or_default(),
                    c.distance_m,
                    c.tracking_rms_all_rad,
                    if c.fell { " BENCHMARKS.md (\"Emulator\") has what is known about computed torque on the optimized trots and how its gains were chosen." } else { "" }
                ));
            }
        }
        (None, Some(e)) => w(format!("The emulation failed: {e}")),
        _ => {}
    }
    w(String::new());
    w(format!(
        "Stage times: optimize {:.1} s, simulate {:.1} s, emulate {:.1} s, report {:.1} s. Each stage on its own: `strider optimize examples/quadruped-trot-demo.toml --out DIR --simulate --voltage`, `strider simulate`, `strider emulate --gait DIR/gait.json`.",
        r.stage_seconds[0], r.stage_seconds[1], r.stage_seconds[2], r.stage_seconds[3]
    ));
    m
}

#[cfg(test)]
mod tests {
    use super::ShippedSolution;

    /// `solution.json` gives back the very variables it was written from, bit
    /// for bit: a `--warm` start of the same problem then starts where the
    /// solve ended (serde_json's `float_roundtrip`; its default parser is off
    /// by up to an ulp).
    #[test]
    fn a_solution_file_round_trips_its_floats_exactly() {
        // values spread over many binades, as variables and multipliers are
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let x: Vec<f64> = (0..4000)
            .map(|_| {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                let mantissa = (state >> 12) as f64 / (1u64 << 52) as f64;
                let exponent = (state % 40) as i32 - 20;
                (1.0 + mantissa) * 2f64.powi(exponent) * if state & 1 == 0 { 1.0 } else { -1.0 }
            })
            .collect();
        let file = ShippedSolution { generator: "test".into(), problem: "p".into(), variables: x.len(), x: x.clone(), fracs: vec![], multipliers: None };
        let back: ShippedSolution = serde_json::from_str(&serde_json::to_string(&file).unwrap()).unwrap();
        let differing = x.iter().zip(&back.x).filter(|(a, b)| a.to_bits() != b.to_bits()).count();
        assert_eq!(differing, 0, "{differing} of {} values changed in the round trip", x.len());
    }
}

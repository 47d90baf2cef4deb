//! `strider demo [--out DIR]`: the whole pipeline on the built-in quadruped
//! (optimize a trot, simulate it, run it on the emulated firmware, write a
//! report); see [`crate::demo`].

use std::path::PathBuf;

use clap::{Args, ValueEnum};

use crate::demo::{self, DemoOptions, DemoStart};

/// Where the optimization starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum StartArg {
    /// The shipped IPOPT solution, re-solved, if it fits the problem; else the heuristic guess.
    Auto,
    /// Strider's heuristic guess.
    Guess,
    /// The shipped IPOPT solution (examples/quadruped-trot-demo-solution.json), re-solved by the backend.
    Shipped,
}

/// Arguments of `strider demo`.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Output folder (created): report.md, report.json, plots, optimize/.
    #[arg(long, default_value = "demo-out")]
    pub out: PathBuf,
    /// NLP backend (`ripopt`; `ipopt` in a build with `--features ipopt`, its default there).
    #[arg(long)]
    pub backend: Option<String>,
    /// Where the optimization starts.
    #[arg(long, value_enum, default_value_t = StartArg::Auto)]
    pub start: StartArg,
    /// Gait cycles on the emulated firmware.
    #[arg(long, default_value_t = 10)]
    pub cycles: u32,
    /// Also write the optimized NLP variables to this file (the shipped solution's format).
    #[arg(long)]
    pub write_solution: Option<PathBuf>,
    /// Start from this solution file instead of the shipped one built into the binary
    /// (`examples/quadruped-trot-demo-solution.json` at build time); implies `--start shipped` unless `--start guess`.
    #[arg(long)]
    pub solution: Option<PathBuf>,
    /// Wall-time budget of each optimizer solve, s (the demo's stages after it
    /// run on the last point if it does not converge within it). The default
    /// ripopt re-solve of the shipped solution does not converge within 60 s
    /// either (it overran that budget to 107 s, 20 iterations, and the demo fell
    /// back to the shipped solution); with 20 s it stops after 26 s and the
    /// whole demo takes 47 s instead of 130 s (BENCHMARKS.md).
    #[arg(long, default_value_t = 20.0)]
    pub max_seconds: f64,
}

/// Run `strider demo`.
pub fn run(a: DemoArgs) -> anyhow::Result<i32> {
    if !(a.max_seconds > 0.0 && a.max_seconds.is_finite()) {
        anyhow::bail!("--max-seconds must be a positive number of seconds, not {}", a.max_seconds);
    }
    let o = DemoOptions {
        out: a.out.clone(),
        backend: a.backend,
        start: match a.start {
            StartArg::Auto => DemoStart::Auto,
            StartArg::Guess => DemoStart::Guess,
            StartArg::Shipped => DemoStart::Shipped,
        },
        cycles: a.cycles,
        write_solution: a.write_solution,
        max_optimize_seconds: a.max_seconds,
        solution: a.solution,
    };
    let t = std::time::Instant::now();
    let r = demo::run(&o, &mut |l| eprintln!("{l}"))?;
    println!("demo finished in {:.1} s: report in {}", t.elapsed().as_secs_f64(), a.out.join("report.md").display());
    let fell = r.emulation.as_ref().is_none_or(|e| e.fell);
    let ok = r.optimization.status == "optimal" || r.optimization.status == "acceptable";
    Ok(if ok && !fell { 0 } else { 2 })
}

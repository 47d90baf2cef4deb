//! The solver flags `strider optimize` and `strider sweep` share
//! (`--backend`, `--hessian`, `--option`), flattened into each command's
//! arguments.

use anyhow::Context;
use clap::Args;

use crate::optimize::problem::SolverSpec;

/// Overrides of the problem file's `[solver]` section.
#[derive(Debug, Clone, Default, Args)]
pub struct SolverOverrides {
    /// Override the problem's NLP backend (`ripopt`, or `ipopt` in a build with `--features ipopt`).
    #[arg(long)]
    pub backend: Option<String>,
    /// Override the problem's Hessian: `exact` (the exact Hessian of the Lagrangian) or `lbfgs`.
    #[arg(long)]
    pub hessian: Option<String>,
    /// A backend option `NAME=VALUE` (repeatable; IPOPT's option names, e.g.
    /// `print_timing_statistics=yes`, `linear_solver=ma27`).
    #[arg(long = "option", value_name = "NAME=VALUE")]
    pub options: Vec<String>,
}

impl SolverOverrides {
    /// Applies the overrides to `solver`; `Err` for a `--hessian` other than
    /// `exact` or `lbfgs` and for an `--option` without `=`.
    pub fn apply(&self, solver: &mut SolverSpec) -> anyhow::Result<()> {
        if let Some(b) = &self.backend {
            solver.backend = b.clone();
        }
        if let Some(h) = &self.hessian {
            anyhow::ensure!(matches!(h.as_str(), "exact" | "lbfgs"), "--hessian: `exact` or `lbfgs`, not `{h}`");
            solver.hessian = h.clone();
        }
        for o in &self.options {
            let (k, v) = o.split_once('=').with_context(|| format!("--option `{o}`: expected NAME=VALUE"))?;
            solver.options.insert(k.trim().to_string(), v.trim().to_string());
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Debug, Parser)]
    struct Cmd {
        #[command(flatten)]
        solver: SolverOverrides,
    }

    fn solver() -> SolverSpec {
        SolverSpec::default()
    }

    #[test]
    fn solver_overrides_apply_each_flag() {
        let c = Cmd::try_parse_from(["x", "--backend", "ipopt", "--hessian", "lbfgs", "--option", " tol = 1e-9 ", "--option", "a=b=c"]).unwrap();
        let mut s = solver();
        c.solver.apply(&mut s).unwrap();
        assert_eq!((s.backend.as_str(), s.hessian.as_str()), ("ipopt", "lbfgs"));
        assert_eq!(s.options.get("tol").map(String::as_str), Some("1e-9"));
        assert_eq!(s.options.get("a").map(String::as_str), Some("b=c"));
    }

    #[test]
    fn solver_overrides_keep_the_problem_without_flags() {
        let c = Cmd::try_parse_from(["x"]).unwrap();
        let (mut s, before) = (solver(), solver());
        c.solver.apply(&mut s).unwrap();
        assert_eq!((s.backend, s.hessian, s.options), (before.backend, before.hessian, before.options));
    }

    #[test]
    fn solver_overrides_refuse_bad_values() {
        let bad_hessian = Cmd::try_parse_from(["x", "--hessian", "bfgs"]).unwrap();
        assert!(bad_hessian.solver.apply(&mut solver()).unwrap_err().to_string().contains("--hessian"));
        let bad_option = Cmd::try_parse_from(["x", "--option", "tol"]).unwrap();
        assert!(bad_option.solver.apply(&mut solver()).unwrap_err().to_string().contains("NAME=VALUE"));
    }

    #[test]
    fn solver_overrides_are_flags_of_optimize_and_sweep() {
        use crate::cli::{Cli, Command};
        let flags = ["--backend", "ipopt", "--hessian", "lbfgs", "--option", "tol=1e-9"];
        let optimize = Cli::try_parse_from(["strider", "optimize", "p.toml"].into_iter().chain(flags)).unwrap();
        let sweep = Cli::try_parse_from(["strider", "sweep", "p.toml", "--speeds", "0.2,0.3"].into_iter().chain(flags)).unwrap();
        let (Command::Optimize(o), Command::Sweep(s)) = (optimize.command, sweep.command) else { panic!("not optimize and sweep") };
        for a in [o.solver, s.solver] {
            assert_eq!((a.backend.as_deref(), a.hessian.as_deref(), a.options.as_slice()), (Some("ipopt"), Some("lbfgs"), &["tol=1e-9".to_string()][..]));
        }
    }
}

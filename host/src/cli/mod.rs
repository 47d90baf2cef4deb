//! The `strider` command line: one module per subcommand.

pub mod dynamics;
pub mod optimize;
pub mod sweep;
pub mod solver_args;
pub mod link;
pub mod upload;
pub mod simulate;
pub mod emulate;
pub mod demo;
pub mod design;
pub mod compare;

use clap::{Parser, Subcommand};

/// Strider: dynamics, gait optimization and onboard tracking control for legged robots.
#[derive(Debug, Parser)]
#[command(name = "strider", version, about)]
pub struct Cli {
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// Every subcommand of `strider`.
#[derive(Debug, Subcommand)]
pub enum Command {
    // SUBCOMMANDS: one line per subcommand, each delegating to its module.
    /// The whole pipeline: optimize a quadruped trot, simulate it, run it on the emulated firmware, write a report.
    Demo(demo::DemoArgs),
    /// Optimized gaits side by side: speed, stride, energy, min S_H, Floquet; S_H over the cycle in one plot (Fig. 4).
    Compare(compare::CompareArgs),
    /// Design study: which motors and gears carry which optimized gaits (torque-speed lines, power limit, Fig. 8).
    Design(design::DesignArgs),
    /// Emulate: the firmware against the simulator over the wire protocol (software in the loop).
    Emulate(emulate::EmulateArgs),
    /// Optimize a gait by direct collocation: gait table, report, plots; `sweep` solves a range of speeds.
    Optimize(optimize::OptimizeArgs),
    /// Optimize a gait at a range of speeds, warm-started, in parallel.
    Sweep(sweep::SweepArgs),
    /// Simulate a robot (hybrid dynamics with contacts); write trajectory, indices, plots.
    Simulate(simulate::SimulateArgs),
    /// Upload a gait table to the firmware over serial or CAN.
    Upload(upload::UploadArgs),
    /// Talk to the firmware's link: `info` reads its identity.
    Link(link::LinkArgs),
    /// A robot's model and dynamics; `verify` against Pinocchio; `bench` the algorithms.
    Dynamics(dynamics::DynamicsArgs),
}

/// Run a parsed command line; the value is the process exit code.
pub fn run(cli: Cli) -> anyhow::Result<i32> {
    match cli.command {
        // DISPATCH
        Command::Demo(a) => demo::run(a),
        Command::Compare(a) => compare::run(a),
        Command::Design(a) => design::run(a),
        Command::Emulate(a) => emulate::run(a),
        Command::Optimize(a) => optimize::run(a),
        Command::Sweep(a) => sweep::run(a),
        Command::Simulate(a) => simulate::run(a),
        Command::Upload(a) => upload::run(a),
        Command::Link(a) => link::run(a),
        Command::Dynamics(a) => dynamics::run(a),
    }
}

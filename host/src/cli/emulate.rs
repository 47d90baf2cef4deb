//! `strider emulate`: the firmware (built for the host, or with `--pil` the
//! board firmware in QEMU) against the simulator, through the real wire
//! protocol over an emulated serial line.

use std::path::PathBuf;

use clap::{Args, ValueEnum};
use strider_firmware::control::Law;

use crate::emulate::pil::{self, PilOptions};
use crate::emulate::{run as emulate, EmuRobot, EmulateOptions, EmulateReport, InstructionStats, PlantKind};
use crate::gait::GaitTable;

/// The torque law.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum LawArg {
    /// Decentralized PD with the table's feed-forward torque (Fig. 5).
    Pd,
    /// Centralized computed torque with the model (Fig. 6).
    Ct,
}

/// `strider emulate --gait FILE [--pil [--board ELF]] [--cycles N] [--loss P] [--corrupt P] [--mode pd|ct] [--json]`.
#[derive(Debug, Args)]
pub struct EmulateArgs {
    /// The gait table (`.json` or postcard), e.g. examples/quadruped-trot.json.
    #[arg(long, value_name = "FILE")]
    pub gait: PathBuf,
    /// Gait cycles to track.
    #[arg(long, default_value_t = 20)]
    pub cycles: u32,
    /// Frame loss probability, each direction.
    #[arg(long, default_value_t = 0.0)]
    pub loss: f64,
    /// Frame corruption probability, each direction.
    #[arg(long, default_value_t = 0.0)]
    pub corrupt: f64,
    /// Torque law.
    #[arg(long, value_enum, default_value_t = LawArg::Ct)]
    pub mode: LawArg,
    /// Joint angle noise (std, rad).
    #[arg(long, default_value_t = 0.0)]
    pub noise_q: f64,
    /// Joint velocity noise (std, rad/s).
    #[arg(long, default_value_t = 0.0)]
    pub noise_v: f64,
    /// Measurement delay, control periods.
    #[arg(long, default_value_t = 0)]
    pub delay: usize,
    /// Seed of the noise and the fault injection.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Joint PD derivative gain, N·m·s/rad (the damping mode keeps the
    /// firmware's coefficient).
    #[arg(long, default_value_t = crate::emulate::STABLE_KD)]
    pub kd: f32,
    /// PD gains of the four knees, `KP,KD` (N·m/rad, N·m·s/rad), instead of
    /// the defaults; `2,0.006` keeps the swing legs stable with `--delay 1`
    /// (`control::config::DELAY_TOLERANT_KNEE`).
    #[arg(long, value_name = "KP,KD", value_parser = parse_gains)]
    pub knee_gains: Option<(f32, f32)>,
    /// Use the firmware's default gains (`ControlConfig::for_model`) instead of --kd.
    #[arg(long)]
    pub firmware_gains: bool,
    /// Give the controller the simulated foot contacts instead of the table's.
    #[arg(long)]
    pub measured_contacts: bool,
    /// Stand the robot in the default stand before Start, not in the table's
    /// first posture.
    #[arg(long)]
    pub default_stance: bool,
    /// Processor in the loop: the board firmware (firmware/board) in
    /// qemu-system-arm (mps2-an500, -icount shift=0) instead of the firmware
    /// built for the host; the report adds the board's instructions per step.
    #[arg(long)]
    pub pil: bool,
    /// With --pil: the board firmware's ELF (default: build firmware/board
    /// with cargo, or bring it up to date, and use its release binary).
    #[arg(long, value_name = "ELF", requires = "pil")]
    pub board: Option<PathBuf>,
    /// The simulator the robot runs on: time-stepping (rigid contacts with
    /// Coulomb friction, always at the control time) or the event-driven
    /// hybrid simulator.
    #[arg(long, value_enum, default_value_t = PlantKind::default())]
    pub plant: PlantKind,
    /// The drives' armature, kg·m² on every actuated joint (the rotor
    /// inertia of a geared motor, `J_rotor·N²`), in the simulated robot and
    /// in the controller's model; the table is used as it is.
    #[arg(long, value_name = "KG_M2", default_value_t = 0.0)]
    pub armature: f64,
    /// Emulate this URDF quadruped (12 joints, a free-flyer base) instead of
    /// the built-in one, its feet the table's foot frames: software in the
    /// loop only, e.g. `--urdf ../shared/reference/urdf/solo12.urdf` for a
    /// table of `examples/solo12-trot.toml`.
    #[arg(long, value_name = "FILE")]
    pub urdf: Option<PathBuf>,
    /// One JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// `KP,KD`: two finite, non-negative gains.
fn parse_gains(s: &str) -> Result<(f32, f32), String> {
    let (p, d) = s.split_once(',').ok_or_else(|| format!("expected KP,KD (two numbers and a comma), got {s:?}"))?;
    let num = |name: &str, x: &str| -> Result<f32, String> {
        let v: f32 = x.trim().parse().map_err(|e| format!("{name} {x:?}: {e}"))?;
        if v.is_finite() && v >= 0.0 {
            Ok(v)
        } else {
            Err(format!("{name} must be finite and not negative, got {v}"))
        }
    };
    Ok((num("KP", p)?, num("KD", d)?))
}

/// Runs `strider emulate`.
pub fn run(a: EmulateArgs) -> anyhow::Result<i32> {
    if !(a.kd.is_finite() && a.kd >= 0.0) {
        anyhow::bail!("--kd must be finite and not negative, got {}", a.kd);
    }
    for (name, p) in [("--loss", a.loss), ("--corrupt", a.corrupt)] {
        if !(0.0..=1.0).contains(&p) {
            anyhow::bail!("{name} must be a probability in [0, 1], got {p}");
        }
    }
    if !(a.armature.is_finite() && a.armature >= 0.0) {
        anyhow::bail!("--armature must be finite and not negative (kg·m²), got {}", a.armature);
    }
    let table = GaitTable::load(&a.gait)?;
    let opts = EmulateOptions {
        law: match a.mode {
            LawArg::Pd => Law::PdFeedForward,
            LawArg::Ct => Law::ComputedTorque,
        },
        cycles: a.cycles,
        loss: a.loss,
        corrupt: a.corrupt,
        noise_q: a.noise_q,
        noise_v: a.noise_v,
        delay_steps: a.delay,
        seed: a.seed,
        measured_contacts: a.measured_contacts,
        stand_in_table: !a.default_stance,
        kd: if a.firmware_gains { None } else { Some(a.kd) },
        knee_gains: a.knee_gains,
        plant: a.plant,
        armature: a.armature,
        robot: match &a.urdf {
            Some(path) => EmuRobot::Urdf { path: path.clone(), feet: table.feet.clone() },
            None => EmuRobot::Quadruped,
        },
        ..EmulateOptions::default()
    };
    let r = if a.pil {
        pil::check(&opts)?;
        pil::qemu_version("qemu-system-arm")?;
        let elf = match &a.board {
            Some(e) => e.clone(),
            None => pil::build_board()?,
        };
        let mut o = PilOptions::new(elf);
        // wall-clock limit: generous against the control time run
        let steps = (table.period as f64 * a.cycles as f64 + 1.0) * 1000.0;
        o.wall_limit = std::time::Duration::from_secs_f64(120.0 + 0.05 * steps);
        pil::run(Some(&table), &opts, &o)?
    } else {
        emulate(Some(&table), &opts)?
    };
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        print_report(&a, &table, &r);
    }
    Ok(if r.fell { 1 } else { 0 })
}

fn print_report(a: &EmulateArgs, table: &GaitTable, r: &EmulateReport) {
    let how = if a.pil { "processor in the loop, board firmware in QEMU" } else { "software in the loop" };
    println!("emulate ({how}) {} — {:?}, {} cycles", a.gait.display(), a.mode, a.cycles);
    println!("  plant:              {:?}, {}; robot time {:.3} s behind the control clock", r.plant, r.law, r.plant_lag_s);
    println!("  fell:               {}{}", r.fell, r.fall_reason.as_ref().map(|s| format!(" ({s})")).unwrap_or_default());
    println!("  distance walked:    {:.4} m (table: {:.4} m)", r.distance_m, r.planned_distance_m);
    println!("  cycles completed:   {} ({} tracking steps, final mode {})", r.cycles_completed, r.track_steps, r.final_mode);
    println!("  tracking RMS (all): {:.4} rad", r.tracking_rms_all_rad);
    println!("  fastest joint:      {:.2} × its speed limit, while tracking", r.fastest_joint_ratio());
    // the table's joint names: the firmware's for the built-in quadruped, the
    // URDF's for another robot
    for (j, n) in table.joints.iter().map(|j| j.name.as_str()).enumerate() {
        println!("    {n:<12} rms {:.4} rad  max {:.4} rad", r.tracking_rms_rad.get(j).unwrap_or(&0.0), r.tracking_max_rad.get(j).unwrap_or(&0.0));
    }
    match r.min_s_h {
        Some(s) => println!("  min S_H:            {s:.5} kg·m²/s"),
        None => println!("  min S_H:            -"),
    }
    println!("  frames sent:        {} (retransmitted {}; injected drops {}, corruptions {})", r.frames_sent, r.frames_retransmitted, r.injected_dropped, r.injected_corrupted);
    println!("  upload:             {:.3} s of control time", r.upload_s);
    let instr = |what: &str, s: &Option<InstructionStats>| {
        if let Some(s) = s {
            println!("  instructions/step:  {what} mean {:.0} min {} max {} ({} steps)", s.mean, s.min, s.max, s.steps);
        }
    };
    instr("Track", &r.instructions_per_step);
    instr("Hold ", &r.instructions_per_hold_step);
    println!("  transitions:");
    for t in &r.transitions {
        println!("    {:8.3} s  {} -> {}  ({})", t.t_s, t.from, t.to, t.cause);
    }
    if r.missed_transitions > 0 {
        println!("    and {} more the telemetry did not show (its transition counter skipped them)", r.missed_transitions);
    }
}

#[cfg(test)]
mod tests {
    use super::parse_gains;

    #[test]
    fn knee_gains_parse_and_bad_ones_are_named() {
        assert_eq!(parse_gains("2,0.006"), Ok((2.0, 0.006)));
        assert_eq!(parse_gains(" 3 , 0.01 "), Ok((3.0, 0.01)));
        for (bad, names) in [("2", "KP,KD"), ("x,0.1", "KP"), ("2,NaN", "KD"), ("-1,0.1", "KP"), ("2,inf", "KD")] {
            let e = parse_gains(bad).unwrap_err();
            assert!(e.contains(names), "{bad}: {e}");
        }
    }
}

//! The design study (the paper's Sect. 6): every motor × gear of a catalogue
//! against every solved gait; which combinations carry which speeds, the
//! fastest gait each carries, and the choice.

use super::catalogue::Catalogue;
use super::check::{check_gait, GaitVerdict};
use super::load::GaitLoad;
use super::work_point::Drive;

/// One motor × gear and its verdicts on the solved gaits.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Combination {
    /// Motor name.
    pub motor: String,
    /// Gear name.
    pub gear: String,
    /// The drive on the supply voltage.
    pub drive: Drive,
    /// One verdict per solved gait, in the study's gait order.
    pub gaits: Vec<GaitVerdict>,
    /// Speeds (m/s) of the gaits it carries, ascending.
    pub carried_speeds: Vec<f64>,
    /// The fastest gait it carries (m/s), if any.
    pub fastest_mps: Option<f64>,
}

/// A gait the study left out, and why.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Unsolved {
    /// Its folder.
    pub dir: String,
    /// Its speed (m/s).
    pub speed_mps: f64,
    /// The optimizer's status.
    pub status: String,
    /// The worst violated constraints (from report.json).
    pub violated: Vec<(String, f64)>,
    /// The binding actuator constraints (from report.json).
    pub binding: Vec<String>,
}

/// The required load of one solved gait (independent of the drive).
#[derive(Debug, Clone, serde::Serialize)]
pub struct Requirement {
    /// Gait speed (m/s).
    pub speed_mps: f64,
    /// Its folder.
    pub dir: String,
    /// Period (s).
    pub period_s: f64,
    /// Per joint: (name, peak |u| N·m, peak |θ̇| rad/s, peak |θ̇ u| W).
    pub joints: Vec<(String, f64, f64, f64)>,
}

/// The result of a design study.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Study {
    /// Supply voltage (V).
    pub supply_v: f64,
    /// The solved gaits' requirements, by ascending speed.
    pub requirements: Vec<Requirement>,
    /// The gaits left out (not solved).
    pub unsolved: Vec<Unsolved>,
    /// Every motor × gear, motors in catalogue order, gears within.
    pub combinations: Vec<Combination>,
    /// The fastest solved gait any combination carries (m/s).
    pub fastest_carried_mps: Option<f64>,
    /// The choice: among the combinations that carry the fastest carried gait,
    /// (motor, gear) with the least Joule loss per metre at that gait.
    pub choice: Option<(String, String)>,
}

impl Study {
    /// Check every combination of `cat` against the solved ones of `gaits`
    /// (the others are listed in [`Study::unsolved`]). The gaits are ordered
    /// by speed.
    pub fn run(cat: &Catalogue, gaits: &[GaitLoad]) -> Study {
        let mut solved: Vec<&GaitLoad> = gaits.iter().filter(|g| g.solved()).collect();
        solved.sort_by(|a, b| a.speed_mps.total_cmp(&b.speed_mps));
        let mut unsolved: Vec<Unsolved> = gaits
            .iter()
            .filter(|g| !g.solved())
            .map(|g| Unsolved {
                dir: g.dir.display().to_string(),
                speed_mps: g.speed_mps,
                status: g.status.clone(),
                violated: g.violated.clone(),
                binding: g.binding.clone(),
            })
            .collect();
        unsolved.sort_by(|a, b| a.speed_mps.total_cmp(&b.speed_mps));
        let requirements = solved
            .iter()
            .map(|g| Requirement {
                speed_mps: g.speed_mps,
                dir: g.dir.display().to_string(),
                period_s: g.period,
                joints: g.joints.iter().map(|j| (j.name.clone(), j.peak_torque(), j.peak_speed(), j.peak_power())).collect(),
            })
            .collect();
        let mut combinations = Vec::new();
        for m in &cat.motors {
            for g in &cat.gears {
                let drive = Drive::new(m, g, cat.supply.voltage_v);
                let verdicts: Vec<GaitVerdict> = solved.iter().map(|gl| check_gait(&drive, gl)).collect();
                let carried_speeds: Vec<f64> = verdicts.iter().filter(|v| v.carried).map(|v| v.speed_mps).collect();
                let fastest_mps = carried_speeds.last().copied();
                combinations.push(Combination {
                    motor: m.name.clone(),
                    gear: g.name.clone(),
                    drive,
                    gaits: verdicts,
                    carried_speeds,
                    fastest_mps,
                });
            }
        }
        let fastest_carried_mps = combinations.iter().filter_map(|c| c.fastest_mps).max_by(f64::total_cmp);
        let choice = fastest_carried_mps.and_then(|v| {
            combinations
                .iter()
                .filter_map(|c| {
                    let g = c.gaits.iter().find(|g| g.carried && g.speed_mps == v)?;
                    Some((c, g.joule_per_meter))
                })
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map(|(c, _)| (c.motor.clone(), c.gear.clone()))
        });
        Study { supply_v: cat.supply.voltage_v, requirements, unsolved, combinations, fastest_carried_mps, choice }
    }

    /// A plain-text summary: requirements, the carry table, the fastest gait
    /// per combination, the choice, and the gaits left out with their reasons.
    pub fn summary(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let _ = writeln!(s, "supply {:.1} V; {} solved gaits, {} left out", self.supply_v, self.requirements.len(), self.unsolved.len());
        let _ = writeln!(s, "\nrequired at the joints (peak |u| N·m / peak |θ̇| rad/s / peak |θ̇ u| W):");
        for r in &self.requirements {
            let j: Vec<String> = r.joints.iter().map(|(n, u, w, p)| format!("{n} {u:.2}/{w:.2}/{p:.1}")).collect();
            let _ = writeln!(s, "  {:.3} m/s ({:.2} km/h): {}", r.speed_mps, 3.6 * r.speed_mps, j.join(", "));
        }
        let _ = writeln!(s, "\nmotor × gear: fastest carried gait; carried speeds (m/s); worst line use and peak power at the fastest solved gait");
        for c in &self.combinations {
            let fastest = c.fastest_mps.map(|v| format!("{v:.3} m/s ({:.2} km/h)", 3.6 * v)).unwrap_or_else(|| "none".into());
            let speeds: Vec<String> = c.carried_speeds.iter().map(|v| format!("{v:.3}")).collect();
            let last = c.gaits.last();
            let _ = writeln!(
                s,
                "  {} × {}: {}; [{}]; line {:.0} %, {:.1} W",
                c.motor,
                c.gear,
                fastest,
                speeds.join(", "),
                100.0 * last.map(|g| g.line_use).unwrap_or(f64::NAN),
                last.map(|g| g.peak_power).unwrap_or(f64::NAN)
            );
            if let Some(g) = c.gaits.iter().find(|g| !g.carried) {
                let f = g.joints.iter().flat_map(|j| j.failures.first()).next();
                if let Some(f) = f {
                    let _ = writeln!(s, "      first refused {:.3} m/s: {f}", g.speed_mps);
                }
            }
        }
        match (&self.choice, self.fastest_carried_mps) {
            (Some((m, g)), Some(v)) => {
                let _ = writeln!(s, "\nchoice: {m} with {g}, carries up to {v:.3} m/s ({:.2} km/h) with the least Joule loss there", 3.6 * v);
            }
            _ => {
                let _ = writeln!(s, "\nchoice: no combination carries any solved gait");
            }
        }
        for u in &self.unsolved {
            let _ = writeln!(s, "left out {:.3} m/s ({}): status {}", u.speed_mps, u.dir, u.status);
            for (n, v) in u.violated.iter().take(3) {
                let _ = writeln!(s, "    violated {n}: {v:.3e}");
            }
            if !u.binding.is_empty() {
                let _ = writeln!(s, "    binding: {}", u.binding.join("; "));
            }
        }
        s
    }
}

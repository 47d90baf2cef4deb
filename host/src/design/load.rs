//! The joint load of an optimized gait: for each actuated joint, its torque
//! `u` (N·m) and speed `θ̇` (rad/s) over the cycle, read from an optimizer's
//! output folder (`gait.json`, the gait table of the full cycle, and
//! `report.json`).

use std::path::{Path, PathBuf};

use super::DesignError;
use crate::gait::GaitTable;

/// One joint over the cycle.
#[derive(Debug, Clone, serde::Serialize)]
pub struct JointLoad {
    /// Joint name (from the gait table).
    pub name: String,
    /// Sample times (s), ascending, in `[0, period)`.
    pub t: Vec<f64>,
    /// Joint torque `u` at each sample (N·m, joint side).
    pub torque: Vec<f64>,
    /// Joint speed `θ̇` at each sample (rad/s, joint side).
    pub speed: Vec<f64>,
}

impl JointLoad {
    /// Largest |u| (N·m).
    pub fn peak_torque(&self) -> f64 {
        self.torque.iter().fold(0.0, |m, u| m.max(u.abs()))
    }
    /// Largest |θ̇| (rad/s).
    pub fn peak_speed(&self) -> f64 {
        self.speed.iter().fold(0.0, |m, w| m.max(w.abs()))
    }
    /// Largest mechanical power `|θ̇ u|` (W), the left side of eq. 24.
    pub fn peak_power(&self) -> f64 {
        self.torque.iter().zip(&self.speed).fold(0.0, |m, (u, w)| m.max((u * w).abs()))
    }
}

/// A gait's load on its actuators.
#[derive(Debug, Clone, serde::Serialize)]
pub struct GaitLoad {
    /// The folder it was read from.
    pub dir: PathBuf,
    /// Problem name (report.json), else the folder name.
    pub name: String,
    /// Average forward speed (m/s), from report.json.
    pub speed_mps: f64,
    /// The optimizer's status (`optimal`, `acceptable`, `infeasible`, …).
    pub status: String,
    /// The worst violated constraints of an unconverged solve (name, violation).
    pub violated: Vec<(String, f64)>,
    /// The actuator constraints (eq. 9, 24) active at the solution.
    pub binding: Vec<String>,
    /// Period of the full cycle (s).
    pub period: f64,
    /// One entry per actuated joint, in the table's order.
    pub joints: Vec<JointLoad>,
}

impl GaitLoad {
    /// Whether the optimizer solved this gait (`optimal` or `acceptable`): only
    /// then is it a gait that a motor may have to carry.
    pub fn solved(&self) -> bool {
        matches!(self.status.as_str(), "optimal" | "acceptable")
    }

    /// Build from a gait table and the report's fields (for generated gaits
    /// and tests). `Err(BadGait)` for a table with no samples or mismatched
    /// vectors, or a non-finite value.
    pub fn from_table(dir: PathBuf, name: String, speed_mps: f64, status: String, table: &GaitTable) -> Result<Self, DesignError> {
        let bad = |reason: String| DesignError::BadGait { dir: dir.display().to_string(), reason };
        if table.samples.is_empty() || table.joints.is_empty() {
            return Err(bad("the gait table has no samples or no joints".into()));
        }
        if !speed_mps.is_finite() {
            return Err(bad(format!("speed {speed_mps} m/s is not finite")));
        }
        let nj = table.joints.len();
        let mut joints: Vec<JointLoad> = table
            .joints
            .iter()
            .map(|j| JointLoad { name: j.name.clone(), t: Vec::new(), torque: Vec::new(), speed: Vec::new() })
            .collect();
        for (k, s) in table.samples.iter().enumerate() {
            if s.qd.len() != nj || s.tau_ff.len() != nj {
                return Err(bad(format!("samples[{k}] has {} speeds and {} torques for {nj} joints", s.qd.len(), s.tau_ff.len())));
            }
            for (j, jl) in joints.iter_mut().enumerate() {
                let (u, w) = (f64::from(s.tau_ff[j]), f64::from(s.qd[j]));
                if !(u.is_finite() && w.is_finite()) {
                    return Err(bad(format!("samples[{k}] joint `{}`: torque or speed not finite", jl.name)));
                }
                jl.t.push(f64::from(s.t));
                jl.torque.push(u);
                jl.speed.push(w);
            }
        }
        Ok(GaitLoad {
            dir,
            name,
            speed_mps,
            status,
            violated: Vec::new(),
            binding: Vec::new(),
            period: f64::from(table.period),
            joints,
        })
    }

    /// Read an optimizer's output folder: `gait.json` (validated) and
    /// `report.json` (`name`, `status`, `speed_mps`, `violated`,
    /// `binding_actuator_constraints`).
    pub fn load(dir: &Path) -> Result<Self, DesignError> {
        let d = dir.display().to_string();
        let table = GaitTable::load(dir.join("gait.json")).map_err(|e| DesignError::BadGait { dir: d.clone(), reason: e.to_string() })?;
        let rp = dir.join("report.json");
        let text = std::fs::read_to_string(&rp).map_err(|e| DesignError::BadGait { dir: d.clone(), reason: format!("report.json: {e}") })?;
        let r: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| DesignError::BadGait { dir: d.clone(), reason: format!("report.json: {e}") })?;
        let speed = r
            .get("speed_mps")
            .and_then(|v| v.as_f64())
            .ok_or_else(|| DesignError::BadGait { dir: d.clone(), reason: "report.json has no number `speed_mps`".into() })?;
        let status = r.get("status").and_then(|v| v.as_str()).unwrap_or("unknown").to_string();
        let name = r
            .get("name")
            .and_then(|v| v.as_str())
            .map(String::from)
            .unwrap_or_else(|| dir.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default());
        let mut g = Self::from_table(dir.to_path_buf(), name, speed, status, &table)?;
        if let Some(v) = r.get("violated").and_then(|v| v.as_array()) {
            g.violated = v
                .iter()
                .filter_map(|p| Some((p.get(0)?.as_str()?.to_string(), p.get(1)?.as_f64()?)))
                .collect();
        }
        if let Some(v) = r.get("binding_actuator_constraints").and_then(|v| v.as_array()) {
            g.binding = v.iter().filter_map(|s| s.as_str().map(String::from)).collect();
        }
        Ok(g)
    }
}

/// The gait folders under `dir`: `dir` itself when it holds a `gait.json`
/// (one `strider optimize` output), else its sub-folders that do (a
/// `strider sweep` output), sorted by name. `Err(NoGaits)` when there is none.
pub fn gait_dirs(dir: &Path) -> Result<Vec<PathBuf>, DesignError> {
    if dir.join("gait.json").is_file() {
        return Ok(vec![dir.to_path_buf()]);
    }
    let rd = std::fs::read_dir(dir).map_err(|e| DesignError::NoGaits { dir: dir.display().to_string(), reason: e.to_string() })?;
    let mut out: Vec<PathBuf> = rd.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.join("gait.json").is_file()).collect();
    out.sort();
    if out.is_empty() {
        return Err(DesignError::NoGaits { dir: dir.display().to_string(), reason: "no gait.json in it or its sub-folders".into() });
    }
    Ok(out)
}

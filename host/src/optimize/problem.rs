//! The gait problem as a file: a TOML document parsed into [`GaitProblem`].
//!
//! Every table refuses unknown keys (`deny_unknown_fields`), so a misspelt
//! field is an error that names it, with its line. Units: SI (m, s, rad, N,
//! N·m, W). See `examples/biped-walk-*.toml` for complete problems.

use serde::{Deserialize, Serialize};
use std::path::Path;

/// A periodic gait optimization problem (the paper's Sect. 4.1).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GaitProblem {
    /// A free-form name, copied into the report.
    #[serde(default)]
    pub name: String,
    /// The robot and its feet.
    pub robot: RobotSpec,
    /// The contact schedule: the phases of the optimized (half) cycle, in order.
    pub phases: Vec<PhaseSpec>,
    /// Periodicity of the gait (eq. 2-3).
    pub periodicity: Periodicity,
    /// Average forward speed.
    pub speed: SpeedSpec,
    /// The objective (Sect. 3.3).
    pub objective: ObjectiveSpec,
    /// Bounds on states, controls and control rates (eq. 8).
    #[serde(default)]
    pub bounds: BoundsSpec,
    /// Actuator models: Joule loss (eq. 19), torque-speed line (eq. 9), power limit (eq. 24).
    #[serde(default)]
    pub actuators: ActuatorSpec,
    /// Ground contact: friction (eq. 5).
    #[serde(default)]
    pub contact: ContactSpec,
    /// Swing-foot clearance (eq. 4).
    #[serde(default)]
    pub clearance: ClearanceSpec,
    /// Collocation grid and its refinement.
    pub grid: GridSpec,
    /// The heuristic initial guess (Sect. 4.2).
    #[serde(default)]
    pub guess: GuessSpec,
    /// NLP solver options.
    #[serde(default)]
    pub solver: SolverSpec,
    /// The form of the dynamics in the transcription: the contact DAE, or
    /// the reduced ODE of Sect. 2.4.
    #[serde(default)]
    pub dynamics: DynamicsSpec,
}

/// The form of the dynamics in the transcription.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DynamicsSpec {
    /// `false` (default): the contact-constrained DAE, with `q`, `q̇`, `q̈` of
    /// every coordinate and the contact forces as variables at each point.
    /// `true`: the reduced dynamics of Sect. 2.4 (eq. 12-13), an ODE in the
    /// independent states only: in each phase the stance legs' joints are
    /// dependent states, found by the analytic leg inverse kinematics from
    /// the hip and the foot's contact point (two variables per stance foot
    /// and phase), and the contact forces are outputs of the constrained
    /// dynamics, not variables. Needs point feet on legs with a universal
    /// hip and a knee (the built-in quadruped); the legs' reach is a path
    /// constraint. The solution is reported in the full coordinates.
    #[serde(default)]
    pub reduced: bool,
}

/// The robot: a built-in model or a URDF file, and its foot frames.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// A built-in robot (`"biped"`, `"quadruped"`); exclusive with `urdf`.
    #[serde(default)]
    pub builtin: Option<String>,
    /// A URDF file (relative to the problem file); exclusive with `builtin`.
    #[serde(default)]
    pub urdf: Option<String>,
    /// The floating base of a URDF robot: `"planar"` or `"free_flyer_bryant"`
    /// (the optimizer needs `nq = nv`; quaternion bases are refused).
    #[serde(default)]
    pub base: Option<String>,
    /// Names of the foot frames (point contacts), e.g. `["left_foot", "right_foot"]`.
    pub feet: Vec<String>,
    /// An actuated ankle for each foot: a torque between the ground and the
    /// stance shank (about the lateral axis), one extra control per foot that is
    /// zero while the foot is in the air (Fig. 2, "with ankle torques").
    #[serde(default)]
    pub ankle_torque: bool,
    /// The drives' armature, kg·m² on every actuated joint: the rotor inertia
    /// a geared motor adds to its joint, `J_rotor·N²` (a rotor of 0.1 g·cm²
    /// behind a 100:1 gear is 1e-4 kg·m²). Zero (rigid links only) by
    /// default; the emulator's `--armature` gives the robot the same.
    #[serde(default)]
    pub armature: f64,
}

/// One phase of the contact schedule.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PhaseSpec {
    /// A label for the report.
    #[serde(default)]
    pub name: String,
    /// The feet on the ground during the phase (names from `robot.feet`).
    pub stance: Vec<String>,
    /// Lower bound on the phase duration (s).
    #[serde(default = "default_min_duration")]
    pub min_duration: f64,
    /// Upper bound on the phase duration (s).
    #[serde(default = "default_max_duration")]
    pub max_duration: f64,
    /// Share of the grid's intervals given to this phase (relative weight, > 0).
    #[serde(default = "one")]
    pub grid_share: f64,
}

fn default_min_duration() -> f64 {
    0.05
}
fn default_max_duration() -> f64 {
    3.0
}
fn one() -> f64 {
    1.0
}

/// Periodicity of the gait.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Periodicity {
    /// `"full"`: the phases are a whole cycle, the state at its end equals the
    /// state at its start (shifted forward); `"half"`: the phases are half a
    /// cycle, the end state equals the start state under the left/right `mirror`.
    pub kind: PeriodKind,
    /// Pairs of joint names that the mirror map swaps (half cycle).
    #[serde(default)]
    pub mirror_joints: Vec<[String; 2]>,
    /// Pairs of foot names that the mirror map swaps (half cycle).
    #[serde(default)]
    pub mirror_feet: Vec<[String; 2]>,
    /// Coordinates that the mirror map negates, as `"joint"` or `"joint[k]"`
    /// (e.g. `"root_joint[1]"` for the lateral position of a 3-D base).
    #[serde(default)]
    pub mirror_negate: Vec<String>,
    /// Also make the controls periodic (eq. 2 for the controls); default true.
    #[serde(default = "yes")]
    pub controls: bool,
}

fn yes() -> bool {
    true
}

/// Full or half cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PeriodKind {
    /// The phases form a whole gait cycle.
    Full,
    /// The phases form half a cycle; the other half is the mirror image.
    Half,
}

/// The average forward speed.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SpeedSpec {
    /// Fixed average speed (m/s) along world x; omit for a free speed.
    #[serde(default)]
    pub fixed: Option<f64>,
    /// Bounds on a free average speed (m/s).
    #[serde(default)]
    pub min: Option<f64>,
    /// Upper bound on a free average speed (m/s).
    #[serde(default)]
    pub max: Option<f64>,
}

/// The objective: one term or a weighted sum.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectiveSpec {
    /// Weight of the Joule loss per distance J_e1 (eq. 19-20), J/m.
    #[serde(default)]
    pub joule_per_distance: f64,
    /// Weight of the specific resistance J_e2 (eq. 21-22), dimensionless.
    #[serde(default)]
    pub specific_resistance: f64,
    /// Weight of the postural index J_s1 (eq. 15, CoP of the contact forces
    /// for the FRI of point feet), m²·s.
    #[serde(default)]
    pub postural: f64,
    /// Weight of the min-max S_H criterion J_s2 (eq. 17-18), (J/m) per
    /// kg·m²/s: the objective gets `− w σ` with the auxiliary parameter `σ`
    /// and the path constraint `S_H ≥ σ` at every grid point and interval
    /// midpoint with exactly two feet down (the paper's two-leg rule,
    /// `v_tip^max` 0.4 m/s). Needs four feet named for the quadruped's legs
    /// (FL…, FR…, HL…, HR…) and at least one two-foot phase.
    #[serde(default)]
    pub min_s_h: f64,
    /// Weight of `∫ uᵀu dt` (eq. 24's objective), N²·m²·s.
    #[serde(default)]
    pub torque_squared: f64,
}

/// Bounds (eq. 8). Missing entries come from the model's limits.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct BoundsSpec {
    /// Per-coordinate position bounds, `"name" = [lo, hi]` with a joint name or `"joint[k]"`.
    #[serde(default)]
    pub q: std::collections::BTreeMap<String, [f64; 2]>,
    /// Per-coordinate velocity bounds, as for `q`.
    #[serde(default)]
    pub v: std::collections::BTreeMap<String, [f64; 2]>,
    /// Largest |torque| of every actuated joint (N·m); default: the model's effort.
    #[serde(default)]
    pub torque: Option<f64>,
    /// Largest |torque rate| (N·m/s), eq. 8's control-rate bound; default none.
    #[serde(default)]
    pub torque_rate: Option<f64>,
    /// Largest |ankle torque| (N·m), with `robot.ankle_torque`.
    #[serde(default)]
    pub ankle_torque: Option<f64>,
    /// Bound on every |acceleration| variable (rad/s², m/s²); default 1000.
    #[serde(default)]
    pub acceleration: Option<f64>,
}

/// Actuator data, the same for every actuated joint.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorSpec {
    /// The motor-gear electrical model for the Joule loss (eq. 19).
    #[serde(default)]
    pub motor: Option<MotorSpec>,
    /// The torque-speed characteristic line (eq. 9).
    #[serde(default)]
    pub line: Option<LineSpec>,
    /// Largest mechanical power of one motor `M_W` (W), eq. 24.
    #[serde(default)]
    pub max_power: Option<f64>,
}

/// A DC motor behind a gear (eq. 19).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MotorSpec {
    /// Torque constant K (N·m/A).
    pub torque_constant: f64,
    /// Armature resistance R (Ω).
    pub resistance: f64,
    /// Gear ratio G.
    pub gear_ratio: f64,
}

/// The motor-gear characteristic line (eq. 9).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LineSpec {
    /// Gear ratio G.
    pub gear_ratio: f64,
    /// Gear efficiency η in (0, 1].
    pub efficiency: f64,
    /// Slope m of the motor line ((rad/s)/(N·m), motor side).
    pub slope: f64,
    /// Largest joint speed θ̇_max (rad/s).
    pub max_speed: f64,
}

/// Ground contact.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ContactSpec {
    /// Friction coefficient μ_t of eq. 5.
    #[serde(default = "default_mu")]
    pub friction: f64,
    /// The largest distance (m) a stance foot may move from where its phase
    /// started, at each later grid point of the phase (full DAE only; a
    /// path constraint `1 − |p_f(q_k) − p_f(q₀)|² / max_slide² ≥ 0`).
    /// Sect. 4.1 holds a stance foot at the acceleration level at every
    /// point and at the position and velocity level at the phase start
    /// only, so between them it may slide by the collocation error, which
    /// an optimum on a coarse grid exploits (the report's
    /// `max_stance_drift_m`); this bounds the slide. The reduced dynamics
    /// holds each foot exactly. Unset (the default): no bound, the paper's
    /// transcription.
    #[serde(default)]
    pub max_slide: Option<f64>,
    /// `true`: hold every stance foot exactly where its phase put it, at
    /// every grid point (full DAE only; excludes `max_slide`). Each later
    /// grid point of a stance phase gets the position and velocity of its
    /// stance feet as equality rows, the acceleration-level contact rows
    /// stay at the grid points only, and each interval gets a velocity
    /// correction `γ` in its Simpson rule for `q`
    /// (`q̇_m = v_m + J(q_m)ᵀ γ`), the projection of Posa, Kuindersma and
    /// Tedrake (ICRA 2016) that keeps this system square where the
    /// position rows alone would over-constrain it. `false` (the default):
    /// the paper's transcription.
    #[serde(default)]
    pub hold: bool,
}

impl Default for ContactSpec {
    fn default() -> Self {
        ContactSpec { friction: default_mu(), max_slide: None, hold: false }
    }
}

fn default_mu() -> f64 {
    0.8
}

/// Swing-foot clearance (eq. 4).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ClearanceSpec {
    /// Height (m) that a swing foot must clear at the middle of its phase; the
    /// bound is `height · 4 s (1 − s)` over the phase fraction `s` (0 at its ends),
    /// which with `height = 0` is eq. 4 (`z ≥ 0`).
    #[serde(default = "default_clearance")]
    pub height: f64,
}

impl Default for ClearanceSpec {
    fn default() -> Self {
        ClearanceSpec { height: default_clearance() }
    }
}

fn default_clearance() -> f64 {
    0.02
}

/// The collocation grid.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GridSpec {
    /// Number of intervals of the final grid, over all phases.
    pub intervals: usize,
    /// Intervals of the coarser grids solved first (continuation), ascending;
    /// each solution starts the next solve, which splits the intervals of the
    /// largest local error. Empty: solve on the final grid at once.
    #[serde(default)]
    pub refine_from: Vec<usize>,
}

/// The heuristic initial guess.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GuessSpec {
    /// Step length (m) of the guess; default from the speed (`0.1 + 0.5 (v − 0.2)`, at least 0.1).
    #[serde(default)]
    pub step_length: Option<f64>,
    /// Hip height below the straight-leg height, as a fraction of the leg (default 0.03).
    #[serde(default)]
    pub crouch: Option<f64>,
    /// The standing posture the guess starts from: joint angles (rad) by
    /// coordinate name (`"joint"` or `"joint[k]"`, as in `bounds.q`), the
    /// other joints as the built-in robot stands or, for a URDF robot, at the
    /// model's neutral configuration; the base is then lowered or raised until
    /// the lowest foot is on the ground. A URDF robot's neutral posture often
    /// has straight legs, where the guess's leg inverse kinematics is singular
    /// and may bend a knee either way: e.g. Solo-12 `FL_HFE = 0.8`,
    /// `FL_KFE = -1.6`.
    #[serde(default)]
    pub posture: std::collections::BTreeMap<String, f64>,
}

/// NLP solver options.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SolverSpec {
    /// `"ripopt"` (pure Rust, default) or `"ipopt"` (needs the `ipopt` feature).
    #[serde(default = "default_backend")]
    pub backend: String,
    /// `"exact"` (default: the exact Hessian of the Lagrangian) or `"lbfgs"`
    /// (the limited-memory approximation).
    #[serde(default = "default_hessian")]
    pub hessian: String,
    /// Convergence tolerance (scaled KKT error).
    #[serde(default = "default_tol")]
    pub tolerance: f64,
    /// Largest constraint violation accepted at convergence.
    #[serde(default = "default_viol")]
    pub constraint_tolerance: f64,
    /// Iteration limit per solve.
    #[serde(default = "default_iter")]
    pub max_iterations: usize,
    /// Wall-time limit per solve (s).
    #[serde(default = "default_time")]
    pub max_seconds: f64,
    /// Solver log verbosity (0 silent … 5 IPOPT's default).
    #[serde(default)]
    pub print_level: u8,
    /// The unit of the NLP's torque variables (N·m): the solver sees
    /// `u / torque_unit`. About a fifth of the largest torque keeps them of
    /// order one (default 50 N·m, for a human-sized robot; 0.2 for the
    /// 1.5 kg quadruped).
    #[serde(default = "default_torque_unit")]
    pub torque_unit: f64,
    /// Options passed through to the backend, name → value as a string
    /// (IPOPT's option names, e.g. `nlp_scaling_method = "none"`; a value
    /// that parses as an integer or a number is passed as one).
    #[serde(default)]
    pub options: std::collections::BTreeMap<String, String>,
}

impl Default for SolverSpec {
    fn default() -> Self {
        SolverSpec {
            backend: default_backend(),
            hessian: default_hessian(),
            tolerance: default_tol(),
            constraint_tolerance: default_viol(),
            max_iterations: default_iter(),
            max_seconds: default_time(),
            print_level: 0,
            torque_unit: default_torque_unit(),
            options: Default::default(),
        }
    }
}

fn default_backend() -> String {
    "ripopt".into()
}
fn default_hessian() -> String {
    "exact".into()
}
fn default_torque_unit() -> f64 {
    50.0
}
fn default_tol() -> f64 {
    1e-6
}
fn default_viol() -> f64 {
    1e-6
}
fn default_iter() -> usize {
    1000
}
fn default_time() -> f64 {
    300.0
}

/// A problem file that could not be read or is not a valid problem.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ProblemError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The TOML did not parse or has a bad field (the message names it).
    #[error("{path}: {message}")]
    Parse {
        /// The file.
        path: String,
        /// The parser's message, naming the field and its line.
        message: String,
    },
    /// A value is out of its range or inconsistent with the robot.
    #[error("problem field `{field}`: {reason}")]
    Invalid {
        /// The field at fault.
        field: String,
        /// Why.
        reason: String,
    },
}

pub(crate) fn invalid(field: impl Into<String>, reason: impl Into<String>) -> ProblemError {
    ProblemError::Invalid { field: field.into(), reason: reason.into() }
}

impl GaitProblem {
    /// Parse a problem from TOML text (`origin` names it in errors).
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, ProblemError> {
        let p: GaitProblem =
            toml::from_str(text).map_err(|e| ProblemError::Parse { path: origin.to_string(), message: e.to_string() })?;
        p.check()?;
        Ok(p)
    }

    /// Read and parse a problem file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, ProblemError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path)
            .map_err(|source| ProblemError::Io { path: path.display().to_string(), source })?;
        let mut p = Self::from_toml(&text, &path.display().to_string())?;
        if let (Some(u), Some(dir)) = (&p.robot.urdf, path.parent()) {
            if !Path::new(u).is_absolute() {
                p.robot.urdf = Some(dir.join(u).display().to_string());
            }
        }
        Ok(p)
    }

    /// Set `contact.hold`; holding also clears what excludes it
    /// (`contact.max_slide`, `dynamics.reduced`), so the problem stays valid.
    pub fn set_hold(&mut self, hold: bool) {
        self.contact.hold = hold;
        if hold {
            self.contact.max_slide = None;
            self.dynamics.reduced = false;
        }
    }

    /// The checks that need no robot: ranges and consistency of the fields.
    pub fn check(&self) -> Result<(), ProblemError> {
        match (&self.robot.builtin, &self.robot.urdf) {
            (Some(_), Some(_)) => return Err(invalid("robot", "give `builtin` or `urdf`, not both")),
            (None, None) => return Err(invalid("robot", "give `builtin` or `urdf`")),
            _ => {}
        }
        if self.robot.feet.is_empty() {
            return Err(invalid("robot.feet", "at least one foot frame"));
        }
        if !(self.robot.armature.is_finite() && self.robot.armature >= 0.0) {
            return Err(invalid("robot.armature", format!("must be finite and not negative (kg·m²), got {}", self.robot.armature)));
        }
        if self.phases.is_empty() {
            return Err(invalid("phases", "at least one phase"));
        }
        for (i, ph) in self.phases.iter().enumerate() {
            for f in &ph.stance {
                if !self.robot.feet.contains(f) {
                    return Err(invalid(format!("phases[{i}].stance"), format!("`{f}` is not in robot.feet")));
                }
            }
            if !(ph.min_duration > 0.0 && ph.max_duration >= ph.min_duration) {
                return Err(invalid(format!("phases[{i}].min_duration"), "need 0 < min_duration <= max_duration"));
            }
            if !(ph.grid_share > 0.0) {
                return Err(invalid(format!("phases[{i}].grid_share"), "must be > 0"));
            }
        }
        if self.periodicity.kind == PeriodKind::Half && self.periodicity.mirror_feet.is_empty() {
            return Err(invalid("periodicity.mirror_feet", "a half cycle needs the left/right foot pairs"));
        }
        for pair in &self.periodicity.mirror_feet {
            for f in pair {
                if !self.robot.feet.contains(f) {
                    return Err(invalid("periodicity.mirror_feet", format!("`{f}` is not in robot.feet")));
                }
            }
        }
        match self.speed.fixed {
            Some(v) if !(v > 0.0) => return Err(invalid("speed.fixed", "must be > 0")),
            None if self.speed.min.is_none() && self.speed.max.is_none() => {}
            _ => {}
        }
        let o = &self.objective;
        let w = [o.joule_per_distance, o.specific_resistance, o.postural, o.min_s_h, o.torque_squared];
        if w.iter().any(|x| !(x.is_finite() && *x >= 0.0)) || w.iter().all(|x| *x == 0.0) {
            return Err(invalid("objective", "give at least one weight > 0 (all >= 0)"));
        }
        if (o.joule_per_distance > 0.0) && self.actuators.motor.is_none() {
            return Err(invalid("actuators.motor", "J_e1 (joule_per_distance) needs the motor model"));
        }
        if !(self.contact.friction > 0.0) {
            return Err(invalid("contact.friction", "must be > 0"));
        }
        if let Some(m) = self.contact.max_slide {
            if !(m > 0.0 && m.is_finite()) {
                return Err(invalid("contact.max_slide", "must be a positive, finite length (m)"));
            }
        }
        if self.contact.hold && self.contact.max_slide.is_some() {
            return Err(invalid("contact.hold", "holds the feet exactly: leave contact.max_slide unset"));
        }
        if self.contact.hold && self.dynamics.reduced {
            return Err(invalid("contact.hold", "applies to the full DAE; the reduced dynamics holds the feet already"));
        }
        if !(self.clearance.height >= 0.0) {
            return Err(invalid("clearance.height", "must be >= 0"));
        }
        let total = self.grid.intervals;
        if total < self.phases.len() * 2 {
            return Err(invalid("grid.intervals", "at least 2 intervals per phase"));
        }
        let mut prev = 0;
        for &n in &self.grid.refine_from {
            if n < self.phases.len() * 2 || n <= prev || n >= total {
                return Err(invalid("grid.refine_from", "ascending, each >= 2 per phase and below grid.intervals"));
            }
            prev = n;
        }
        if !matches!(self.solver.backend.as_str(), "ripopt" | "ipopt") {
            return Err(invalid("solver.backend", "\"ripopt\" or \"ipopt\""));
        }
        if !(self.solver.torque_unit > 0.0 && self.solver.torque_unit.is_finite()) {
            return Err(invalid("solver.torque_unit", "must be > 0"));
        }
        if !matches!(self.solver.hessian.as_str(), "lbfgs" | "exact") {
            return Err(invalid("solver.hessian", "\"lbfgs\" or \"exact\""));
        }
        Ok(())
    }
}

//! The problem resolved against its robot: frame and coordinate indices,
//! actuated dofs, contact rows, mirror maps, bounds.

use super::problem::{invalid, GaitProblem, PeriodKind, ProblemError};
use crate::robots::{self, FloatingBase, RobotModel};
use strider_firmware::energy::{ActuatorLine, MotorGear, PowerLimit};
use std::sync::Arc;
use strider_firmware::model::Joint;
use strider_firmware::reduced::{KneeBend, LegChain};

/// A resolved phase.
#[derive(Debug, Clone)]
pub struct Phase {
    /// Label.
    pub name: String,
    /// Indices (into [`Setup::feet`]) of the stance feet.
    pub stance: Vec<usize>,
    /// Duration bounds (s).
    pub duration: [f64; 2],
}

/// The problem, resolved.
#[derive(Debug, Clone)]
pub struct Setup {
    /// The robot.
    pub model: RobotModel,
    /// The built-in robot's name (`robot.builtin`), `None` for a URDF robot.
    pub builtin: Option<String>,
    /// Foot names.
    pub feet: Vec<String>,
    /// The quadruped leg of each foot, by its name (FL…, FR…, HL…, HR…), for S_H.
    pub legs: Vec<Option<strider_firmware::stability::s_h::Leg>>,
    /// Foot frame indices.
    pub foot_frames: Vec<usize>,
    /// The world axes (0 = x, 1 = y, 2 = z) a point contact constrains: x, z for a planar robot.
    pub contact_axes: Vec<usize>,
    /// Velocity index of the forward base coordinate (world x).
    pub x_index: usize,
    /// Velocity index of the lateral base coordinate (world y) when nothing
    /// else fixes it: a 3-D base on a full-cycle gait. The gait's cost and
    /// constraints do not change when it is shifted sideways, so the
    /// transcription pins it at the start (as it pins x): otherwise the NLP
    /// has a null direction, which the solver must regularize and along
    /// which a solve wanders (the 44-interval amble ended 52.8 m to the
    /// side). `None` for a planar base, and for a half cycle, whose mirror
    /// map (`y → −y`) fixes it.
    pub y_index: Option<usize>,
    /// Velocity indices of the actuated joints, in control order.
    pub actuated: Vec<usize>,
    /// Names of the actuated joints (one per actuated dof).
    pub actuated_names: Vec<String>,
    /// Whether every foot has an ankle torque control.
    pub ankle: bool,
    /// Phases.
    pub phases: Vec<Phase>,
    /// Half-cycle mirror of the coordinates: `mirror(q)[i] = sign[i] · q[perm[i]]`.
    pub perm: Vec<usize>,
    /// Signs of the mirror map.
    pub sign: Vec<f64>,
    /// Mirror of the feet.
    pub foot_perm: Vec<usize>,
    /// Whether the gait is a half cycle.
    pub half: bool,
    /// Whether controls are periodic.
    pub periodic_controls: bool,
    /// Position bounds per coordinate.
    pub q_bounds: Vec<[f64; 2]>,
    /// Velocity bounds per coordinate.
    pub v_bounds: Vec<[f64; 2]>,
    /// Acceleration bound.
    pub a_bound: f64,
    /// Torque bound per actuated joint.
    pub u_bounds: Vec<f64>,
    /// Ankle torque bound.
    pub ankle_bound: f64,
    /// Torque-rate bound.
    pub rate_bound: Option<f64>,
    /// Motor model (eq. 19).
    pub motor: Option<MotorGear<f64>>,
    /// Characteristic line (eq. 9).
    pub line: Option<ActuatorLine<f64>>,
    /// Power limit (eq. 24).
    pub power: Option<PowerLimit<f64>>,
    /// Friction coefficient.
    pub mu: f64,
    /// `contact.max_slide` (m): the bound on a stance foot's slide within its phase.
    pub max_slide: Option<f64>,
    /// `contact.hold`: stance feet held at every grid point, with the
    /// velocity correction `γ` per interval (full DAE).
    pub hold: bool,
    /// Clearance height.
    pub clearance: f64,
    /// Fixed speed, or the bounds of a free one.
    pub speed: SpeedMode,
    /// Objective weights: J_e1, J_e2, J_s1, J_s2, ∫uᵀu.
    pub weights: [f64; 5],
    /// Total mass (kg).
    pub mass: f64,
    /// |gravity| (m/s²).
    pub g: f64,
    /// Unit of the NLP's torque variables (N·m), `solver.torque_unit`.
    pub u_scale: f64,
    /// With `dynamics.reduced`: the leg chain of each foot (in foot order),
    /// whose joints become dependent states while the foot is on the ground
    /// (Sect. 2.4). `None`: the full contact DAE.
    pub reduced: Option<Arc<Vec<LegChain<f64>>>>,
    /// The standing configuration (nq = nv) the heuristic guess starts from
    /// (`guess.posture`, lowest foot at z = 0).
    pub stand: Vec<f64>,
}

/// Fixed or free speed.
#[derive(Debug, Clone, Copy)]
pub enum SpeedMode {
    /// Fixed (m/s).
    Fixed(f64),
    /// Free within bounds (m/s).
    Free(f64, f64),
}

/// The index of a coordinate named `"joint"` or `"joint[k]"`.
fn coordinate(model: &RobotModel, name: &str, field: &str) -> Result<usize, ProblemError> {
    let (j, k) = match name.find('[') {
        Some(p) if name.ends_with(']') => {
            let k: usize = name[p + 1..name.len() - 1]
                .parse()
                .map_err(|_| invalid(field, format!("bad coordinate `{name}`")))?;
            (&name[..p], k)
        }
        _ => (name, 0),
    };
    let b = model.body_index(j).ok_or_else(|| invalid(field, format!("no joint `{j}` in the model")))?;
    let body = &model.bodies[b];
    if k >= body.nv() {
        return Err(invalid(field, format!("joint `{j}` has {} coordinates", body.nv())));
    }
    Ok(body.idx_v + k)
}

impl Setup {
    /// Resolve `p` against its robot.
    pub fn new(p: &GaitProblem) -> Result<Self, ProblemError> {
        p.check()?;
        let model = if let Some(b) = &p.robot.builtin {
            robots::builtin(b).map_err(|e| invalid("robot.builtin", e.to_string()))?
        } else {
            let path = p.robot.urdf.as_deref().unwrap_or_default();
            let base = match p.robot.base.as_deref() {
                Some("planar") => FloatingBase::Planar,
                Some("free_flyer_bryant") | None => FloatingBase::FreeFlyerBryant,
                Some(o) => return Err(invalid("robot.base", format!("`{o}`: \"planar\" or \"free_flyer_bryant\""))),
            };
            robots::urdf::load_urdf(path, base).map_err(|e| invalid("robot.urdf", e.to_string()))?
        };
        if model.nq() != model.nv() {
            return Err(invalid("robot", "the optimizer needs nq = nv (Bryant or planar base, no quaternions)"));
        }
        let mut model = model;
        model.set_drive_armature(p.robot.armature).map_err(|e| invalid("robot.armature", e.to_string()))?;
        let root = model.bodies.first().ok_or_else(|| invalid("robot", "empty model"))?;
        let (contact_axes, root_nv) = match root.joint {
            Joint::Planar => (vec![0, 2], 3),
            Joint::FreeFlyerBryant => (vec![0, 1, 2], 6),
            _ => return Err(invalid("robot", "the optimizer needs a floating base (planar or Bryant free-flyer)")),
        };
        let x_index = 0;
        let mut foot_frames = Vec::new();
        for f in &p.robot.feet {
            foot_frames.push(model.frame_index(f).ok_or_else(|| invalid("robot.feet", format!("no frame `{f}`")))?);
        }
        let nv = model.nv();
        let actuated: Vec<usize> = (root_nv..nv).collect();
        let mut actuated_names = Vec::new();
        for b in model.bodies.iter().skip(1) {
            for k in 0..b.nv() {
                actuated_names.push(if b.nv() == 1 { b.name.to_string() } else { format!("{}[{k}]", b.name) });
            }
        }
        let phases = p
            .phases
            .iter()
            .enumerate()
            .map(|(i, ph)| Phase {
                name: if ph.name.is_empty() { format!("phase {i}") } else { ph.name.clone() },
                stance: ph.stance.iter().map(|f| p.robot.feet.iter().position(|g| g == f).unwrap_or(0)).collect(),
                duration: [ph.min_duration, ph.max_duration],
            })
            .collect();
        let half = p.periodicity.kind == PeriodKind::Half;
        let mut perm: Vec<usize> = (0..nv).collect();
        let mut sign = vec![1.0; nv];
        let mut foot_perm: Vec<usize> = (0..p.robot.feet.len()).collect();
        if half {
            for [a, b] in &p.periodicity.mirror_joints {
                let ia = model.body_index(a).ok_or_else(|| invalid("periodicity.mirror_joints", format!("no joint `{a}`")))?;
                let ib = model.body_index(b).ok_or_else(|| invalid("periodicity.mirror_joints", format!("no joint `{b}`")))?;
                let (ba, bb) = (&model.bodies[ia], &model.bodies[ib]);
                if ba.nv() != bb.nv() {
                    return Err(invalid("periodicity.mirror_joints", format!("`{a}` and `{b}` differ in dofs")));
                }
                for k in 0..ba.nv() {
                    perm[ba.idx_v + k] = bb.idx_v + k;
                    perm[bb.idx_v + k] = ba.idx_v + k;
                }
            }
            for n in &p.periodicity.mirror_negate {
                sign[coordinate(&model, n, "periodicity.mirror_negate")?] = -1.0;
            }
            for [a, b] in &p.periodicity.mirror_feet {
                let ia = p.robot.feet.iter().position(|f| f == a).unwrap_or(0);
                let ib = p.robot.feet.iter().position(|f| f == b).unwrap_or(0);
                foot_perm[ia] = ib;
                foot_perm[ib] = ia;
            }
            for (i, &j) in perm.iter().enumerate() {
                if perm[j] != i {
                    return Err(invalid("periodicity.mirror_joints", "the mirror must be an involution"));
                }
            }
        }
        let mut q_bounds = vec![[-1e3, 1e3]; nv];
        let mut v_bounds = vec![[-1e2, 1e2]; nv];
        let mut u_bounds = vec![1e3; actuated.len()];
        for b in model.bodies.iter().skip(1) {
            for k in 0..b.nv() {
                let i = b.idx_v + k;
                if b.lower[k].is_finite() && b.upper[k].is_finite() && b.lower[k] < b.upper[k] {
                    q_bounds[i] = [b.lower[k], b.upper[k]];
                }
                if b.velocity[k] > 0.0 && b.velocity[k].is_finite() {
                    v_bounds[i] = [-b.velocity[k], b.velocity[k]];
                }
                if b.effort[k] > 0.0 && b.effort[k].is_finite() {
                    u_bounds[i - root_nv] = b.effort[k];
                }
            }
        }
        // the base: pitch (and roll) within ±60°, height above the ground
        if root_nv == 3 {
            q_bounds[1] = [0.0, 10.0];
            q_bounds[2] = [-1.0, 1.0];
        } else {
            q_bounds[2] = [0.0, 10.0];
            q_bounds[3] = [-1.0, 1.0];
            q_bounds[4] = [-1.0, 1.0];
        }
        for (name, lh) in &p.bounds.q {
            let i = coordinate(&model, name, "bounds.q")?;
            q_bounds[i] = *lh;
        }
        for (name, lh) in &p.bounds.v {
            let i = coordinate(&model, name, "bounds.v")?;
            v_bounds[i] = *lh;
        }
        if let Some(t) = p.bounds.torque {
            u_bounds.iter_mut().for_each(|u| *u = t);
        }
        let a = &p.actuators;
        let motor = a.motor.as_ref().map(|m| MotorGear {
            torque_constant: m.torque_constant,
            resistance: m.resistance,
            gear_ratio: m.gear_ratio,
        });
        if let Some(m) = &motor {
            if !m.is_valid() {
                return Err(invalid("actuators.motor", "K > 0, G > 0, R >= 0"));
            }
        }
        let line = a.line.as_ref().map(|l| ActuatorLine {
            gear_ratio: l.gear_ratio,
            efficiency: l.efficiency,
            slope: l.slope,
            max_speed: l.max_speed,
            peak_torque: None,
        });
        if let Some(l) = &a.line {
            if !(l.gear_ratio > 0.0 && l.efficiency > 0.0 && l.efficiency <= 1.0 && l.slope > 0.0 && l.max_speed > 0.0) {
                return Err(invalid("actuators.line", "G > 0, 0 < η <= 1, m > 0, θ̇_max > 0"));
            }
        }
        let power = match a.max_power {
            Some(w) if w > 0.0 => Some(PowerLimit { max_power: w }),
            Some(_) => return Err(invalid("actuators.max_power", "must be > 0")),
            None => None,
        };
        let speed = match p.speed.fixed {
            Some(v) => SpeedMode::Fixed(v),
            None => SpeedMode::Free(p.speed.min.unwrap_or(0.01), p.speed.max.unwrap_or(10.0)),
        };
        let o = &p.objective;
        if o.min_s_h > 0.0 {
            // S_H (eq. 16) is the quadruped's index: four legs named FL/FR/HL/HR…,
            // and at least one phase on exactly two of them
            if p.robot.feet.len() != 4 || p.robot.feet.iter().any(|f| crate::sim::indices::quadruped_leg(f).is_none()) {
                return Err(invalid("objective.min_s_h", "S_H needs four feet named for the quadruped's legs (FL…, FR…, HL…, HR…)"));
            }
            if !p.phases.iter().any(|ph| ph.stance.len() == 2) {
                return Err(invalid("objective.min_s_h", "no phase has two feet on the ground, where the path constraint applies"));
            }
        }
        let reduced = if p.dynamics.reduced { Some(Arc::new(leg_chains(&model, p)?)) } else { None };
        let gvec = model.gravity;
        let g = (gvec.x * gvec.x + gvec.y * gvec.y + gvec.z * gvec.z).sqrt();
        let mut posture = Vec::new();
        for (name, &angle) in &p.guess.posture {
            let i = coordinate(&model, name, "guess.posture")?;
            if i < root_nv {
                return Err(invalid("guess.posture", format!("`{name}`: the guess places the base itself; give joint angles")));
            }
            if !angle.is_finite() || angle < q_bounds[i][0] || angle > q_bounds[i][1] {
                return Err(invalid("guess.posture", format!("`{name}` = {angle}: a joint angle within its bounds")));
            }
            posture.push((i, angle));
        }
        let stand = super::guess::standing_posture(&model, p.robot.builtin.as_deref(), &foot_frames, contact_axes.len(), &posture);
        Ok(Setup {
            stand,
            legs: p.robot.feet.iter().map(|f| crate::sim::indices::quadruped_leg(f)).collect(),
            builtin: p.robot.builtin.clone(),
            u_scale: p.solver.torque_unit,
            mass: model.total_mass(),
            g,
            feet: p.robot.feet.clone(),
            foot_frames,
            contact_axes,
            x_index,
            y_index: (root_nv == 6 && !half).then_some(1),
            actuated,
            actuated_names,
            ankle: p.robot.ankle_torque,
            phases,
            perm,
            sign,
            foot_perm,
            half,
            periodic_controls: p.periodicity.controls,
            q_bounds,
            v_bounds,
            a_bound: p.bounds.acceleration.unwrap_or(1e3),
            u_bounds,
            ankle_bound: p.bounds.ankle_torque.unwrap_or(300.0),
            rate_bound: p.bounds.torque_rate,
            motor,
            line,
            power,
            mu: p.contact.friction,
            max_slide: p.contact.max_slide,
            hold: p.contact.hold,
            clearance: p.clearance.height,
            speed,
            weights: [o.joule_per_distance, o.specific_resistance, o.postural, o.min_s_h, o.torque_squared],
            model,
            reduced,
        })
    }

    /// The same problem with the full contact DAE (for the reduced dynamics'
    /// guess, refinement and the solution in full coordinates).
    pub fn full(&self) -> Setup {
        Setup { reduced: None, ..self.clone() }
    }

    /// Whether coordinate `i` (a position or velocity index, nq = nv) is a
    /// dependent state when the feet `stance` are on the ground: a joint of
    /// a stance leg, with the reduced dynamics.
    pub fn dependent(&self, stance: &[usize], i: usize) -> bool {
        self.reduced.as_ref().is_some_and(|legs| stance.iter().any(|&f| legs.get(f).is_some_and(|l| i >= l.idx_v && i < l.idx_v + 3)))
    }

    /// The independent coordinates (in model order) under `stance`.
    pub fn independent(&self, stance: &[usize]) -> Vec<usize> {
        (0..self.model.nv()).filter(|&i| !self.dependent(stance, i)).collect()
    }

    /// Number of controls at a grid point: actuated joints, then one ankle torque per foot.
    pub fn nu(&self) -> usize {
        self.actuated.len() + if self.ankle { self.feet.len() } else { 0 }
    }

    /// Contact rows of one foot.
    pub fn rows_per_foot(&self) -> usize {
        self.contact_axes.len()
    }

    /// The normal (z) row within a foot's contact rows.
    pub fn normal_row(&self) -> usize {
        self.contact_axes.iter().position(|&a| a == 2).unwrap_or(0)
    }

    /// The mirror of a velocity-like vector.
    pub fn mirror(&self, x: &[f64]) -> Vec<f64> {
        (0..x.len()).map(|i| self.sign[i] * x[self.perm[i]]).collect()
    }

    /// The mirror of a control vector (actuated joints permuted, ankle torques by foot).
    pub fn control_perm(&self) -> Vec<(usize, f64)> {
        let na = self.actuated.len();
        let root = self.actuated.first().copied().unwrap_or(0);
        let mut out: Vec<(usize, f64)> =
            self.actuated.iter().map(|&i| (self.perm[i] - root, self.sign[i])).collect();
        if self.ankle {
            for f in 0..self.feet.len() {
                out.push((na + self.foot_perm[f], 1.0));
            }
        }
        out
    }
}

/// The leg chain of every foot for the reduced dynamics: the foot's body is
/// the knee's, its parent the universal hip's; the knee bends toward the
/// middle of its range (the built-in quadruped's front knees negative, hind
/// knees positive).
fn leg_chains(model: &RobotModel, p: &GaitProblem) -> Result<Vec<LegChain<f64>>, ProblemError> {
    const FIELD: &str = "dynamics.reduced";
    if p.robot.ankle_torque {
        return Err(invalid(FIELD, "the reduced dynamics needs point feet without ankle torques"));
    }
    if p.robot.feet.len() != 4 {
        return Err(invalid(FIELD, format!("the reduced dynamics is built for four legs, not {}", p.robot.feet.len())));
    }
    let root = model.bodies.first().map(|b| b.joint);
    if !matches!(root, Some(Joint::FreeFlyerBryant)) {
        return Err(invalid(FIELD, "the reduced dynamics needs a 3-D floating base (Bryant free-flyer)"));
    }
    let mut legs = Vec::new();
    for f in &p.robot.feet {
        let fi = model.frame_index(f).ok_or_else(|| invalid(FIELD, format!("no frame `{f}`")))?;
        let knee = model.frames[fi].body;
        let hip = model.bodies[knee].parent;
        let kb = &model.bodies[knee];
        let mid = 0.5 * (kb.lower[0] + kb.upper[0]);
        let bend = if mid < 0.0 { KneeBend::Negative } else { KneeBend::Positive };
        let name = model.bodies[hip].name.to_string();
        let leg = LegChain::from_model(model, &name, f, bend).map_err(|e| invalid(FIELD, format!("foot `{f}`: {e:?}")))?;
        legs.push(leg);
    }
    Ok(legs)
}

//! What an optimization leaves behind: `report.json` ([`Report`]), the gait
//! table (the format of [`crate::gait`]) and the trajectory of the cycle.

use serde::Serialize;

use super::{Solution, Stage};
use crate::gait::{GaitTable, HostSample, JointSpec};
use strider_firmware::dynamics::{forward_kinematics, frame_placement};
use strider_firmware::spatial::Vec3;

/// The report of one optimization (`report.json`).
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// Problem name.
    pub name: String,
    /// `optimal`, `acceptable`, `infeasible`, `limit` or `failed: …`.
    pub status: String,
    /// Backend's own status.
    pub solver_detail: String,
    /// NLP variables (last grid).
    pub variables: usize,
    /// The dynamics in the transcription: `full` (the contact DAE),
    /// `held` (the contact DAE with the stance feet held at every grid
    /// point, `contact.hold`) or `reduced` (the ODE of Sect. 2.4).
    pub dynamics: String,
    /// With the reduced dynamics: the solution's largest constraint
    /// violation in the full DAE transcription on the same grid (the
    /// collocation error of the dependent states, which the reduced NLP
    /// does not collocate).
    pub full_dae_violation: Option<f64>,
    /// Equality constraints.
    pub equality_constraints: usize,
    /// Inequality constraints.
    pub inequality_constraints: usize,
    /// Nonzeros of the constraint Jacobian.
    pub jacobian_nonzeros: usize,
    /// Iterations, all stages.
    pub iterations: usize,
    /// Solver wall time, all stages (s).
    pub solve_seconds: f64,
    /// Of which in function and derivative evaluation (s).
    pub eval_seconds: f64,
    /// Objective.
    pub objective: f64,
    /// Largest constraint violation.
    pub max_violation: f64,
    /// The worst violated constraints (name, violation), when not converged.
    pub violated: Vec<(String, f64)>,
    /// Actuator constraints (eq. 9, eq. 24) active at the solution (at the
    /// actuator-margin optimum when the gait did not converge).
    pub binding_actuator_constraints: Vec<String>,
    /// The actuator-margin verdict when the gait did not converge: the
    /// excess over the actuators' capacity the walk needs (0.25 = 25 %),
    /// whether that makes it infeasible, and the binding limits
    /// ([`super::feasibility`]).
    pub actuator_margin: Option<super::feasibility::Margin>,
    /// Average speed (m/s).
    pub speed_mps: f64,
    /// Step length (m): the base's travel per step.
    pub step_length_m: f64,
    /// Gait period, a full cycle of both legs (s).
    pub period_s: f64,
    /// Joule loss per distance J_e1 (J/m).
    pub energy_per_meter: f64,
    /// Cost of transport from |mechanical power| (dimensionless).
    pub specific_resistance: f64,
    /// Peak-to-peak vertical motion of the base (hip) over the cycle (m).
    pub hip_amplitude_m: f64,
    /// Peak-to-peak vertical motion of each knee (frames `*_shank`) (m).
    pub knee_amplitude_m: Vec<(String, f64)>,
    /// The largest distance a stance foot moves from where its phase
    /// started, over the collocation points of the phase (m). The full DAE
    /// holds a stance foot at the acceleration level at every point and at
    /// the position and velocity level only at the phase start (Sect. 4.1),
    /// so its feet may slide by the collocation error: this measures how
    /// far, and so how fine the grid is. The reduced dynamics holds each
    /// foot at its contact point exactly (round-off); `contact.hold` at the
    /// grid points (to the constraint tolerance), so that what remains is
    /// its drift at the interval midpoints.
    pub max_stance_drift_m: f64,
    /// Smallest S_H over the cycle (kg·m²/s) at the grid points, `v_tip^max`
    /// = [`super::stability::DEFAULT_V_TIP_MAX`]; null for a robot that is not a quadruped.
    pub min_s_h: Option<f64>,
    /// Largest Floquet multiplier (modulus) of the optimized cycle simulated
    /// open loop with its own torques (`strider optimize --simulate`; null
    /// without it or when the analysis fails).
    pub max_floquet_multiplier: Option<f64>,
    /// The same multiplier with the motors driven open loop by their
    /// collocated voltages instead of their torques (eq. 19's motor: the
    /// back-EMF then damps each joint by `(G K)²/R` about its planned speed;
    /// see [`super::replay::Drive::Voltage`]). Null without `--simulate`,
    /// without `actuators.motor`, or when the analysis fails.
    pub max_floquet_multiplier_voltage: Option<f64>,
    /// Largest deviation of the actuated joints of that simulation from the
    /// collocated cycle at the grid points (rad; null without `--simulate`).
    pub simulated_max_joint_deviation_rad: Option<f64>,
    /// Stages of the continuation.
    pub stages: Vec<Stage>,
}

/// One sample of the optimized cycle.
#[derive(Debug, Clone, Serialize)]
pub struct TrajectoryPoint {
    /// Time (s).
    pub t: f64,
    /// Configuration.
    pub q: Vec<f64>,
    /// Velocity.
    pub v: Vec<f64>,
    /// Acceleration (the collocated `q̈`; in the velocity's coordinates).
    pub a: Vec<f64>,
    /// Controls (N·m): actuated joints then ankle torques.
    pub u: Vec<f64>,
    /// Contact flags per foot.
    pub contacts: Vec<bool>,
}

impl Solution {
    /// The grid points of the optimized (half) cycle, one per grid point of
    /// each phase, and with `full` the mirrored second half of a half cycle.
    pub fn trajectory(&self, full: bool) -> Vec<TrajectoryPoint> {
        let tr = &self.tr;
        let s = &*tr.s;
        let x = &self.x;
        let nv = s.model.nv();
        let nu = s.nu();
        let mut pts = Vec::new();
        let mut t0 = 0.0;
        for pv in &tr.phases {
            let tp = x[pv.t];
            for k in 0..=pv.n {
                let o = pv.q(2 * k);
                let uo = pv.u(k, nu);
                pts.push(TrajectoryPoint {
                    t: t0 + pv.s(2 * k) * tp,
                    q: x[o..o + nv].to_vec(),
                    v: x[o + nv..o + 2 * nv].to_vec(),
                    a: x[o + 2 * nv..o + 3 * nv].to_vec(),
                    u: x[uo..uo + nu].iter().map(|u| u * s.u_scale).collect(),
                    contacts: (0..s.feet.len()).map(|f| pv.stance.contains(&f)).collect(),
                });
            }
            t0 += tp;
        }
        if full && s.half {
            let d = tr.distance(x);
            let cp = s.control_perm();
            let half: Vec<TrajectoryPoint> = pts
                .iter()
                .map(|p| {
                    let mut q = s.mirror(&p.q);
                    q[s.x_index] += d;
                    TrajectoryPoint {
                        t: p.t + t0,
                        q,
                        v: s.mirror(&p.v),
                        a: s.mirror(&p.a),
                        u: cp.iter().map(|&(i, sg)| sg * p.u[i]).collect(),
                        contacts: (0..s.feet.len()).map(|f| p.contacts[s.foot_perm[f]]).collect(),
                    }
                })
                .collect();
            pts.extend(half);
        }
        pts
    }

    /// The report.
    pub fn report(&self, name: &str) -> Report {
        let tr = &self.tr;
        let s = &*tr.s;
        let x = &self.x;
        let (viol, _) = tr.max_violation(x);
        // with the reduced dynamics `tr` is the full DAE transcription of the
        // solution: the NLP's own violation is the last stage's
        let viol = match (self.full_dae_violation, self.stages.last()) {
            (Some(_), Some(st)) => st.max_violation,
            _ => viol,
        };
        let total: f64 = tr.phases.iter().map(|pv| x[pv.t]).sum();
        let d = tr.distance(x);
        let e = tr.eval(x, false);
        let integrals = e.integrals;
        drop(e);
        let converged = self.outcome.status.converged();
        let pts = self.trajectory(false);
        let zi = if s.contact_axes.len() == 2 { 1 } else { 2 };
        let amp = |v: &[f64]| v.iter().cloned().fold(f64::NEG_INFINITY, f64::max) - v.iter().cloned().fold(f64::INFINITY, f64::min);
        let hip: Vec<f64> = pts.iter().map(|p| p.q[zi]).collect();
        let mut data = Box::new(crate::robots::RobotData::new());
        let mut knees = Vec::new();
        for (fi, fr) in s.model.frames.iter().enumerate() {
            if fr.name.as_str().ends_with("_shank") {
                let z: Vec<f64> = pts
                    .iter()
                    .map(|p| {
                        let _ = forward_kinematics(&s.model, &mut data, &p.q, None, None);
                        frame_placement(&s.model, &data, fi).map(|m| m.trans.z).unwrap_or(0.0)
                    })
                    .collect();
                knees.push((fr.name.to_string(), amp(&z)));
            }
        }
        let status = match &self.outcome.status {
            super::Status::Failed(w) => format!("failed: {w}"),
            st => serde_json::to_value(st).ok().and_then(|v| v.as_str().map(String::from)).unwrap_or_default(),
        };
        let binding = match &self.margin {
            Some(m) if !converged => m.binding.iter().map(|(n, _)| n.clone()).collect(),
            _ => {
                let mut b = tr.active(x, 1e-3, "torque-speed line");
                b.extend(tr.active(x, 1e-3, "power limit"));
                b
            }
        };
        Report {
            name: name.to_string(),
            status,
            solver_detail: self.outcome.detail.clone(),
            variables: self.nlp.variables,
            equality_constraints: self.nlp.equality_constraints,
            inequality_constraints: self.nlp.inequality_constraints,
            jacobian_nonzeros: self.nlp.jacobian_nonzeros,
            dynamics: if self.nlp.reduced {
                "reduced"
            } else if self.nlp.held {
                "held"
            } else {
                "full"
            }
            .into(),
            full_dae_violation: self.full_dae_violation,
            iterations: self.stages.iter().map(|s| s.iterations).sum(),
            solve_seconds: self.stages.iter().map(|s| s.seconds).sum(),
            eval_seconds: self.eval_seconds,
            objective: self.outcome.objective,
            max_violation: viol,
            violated: match (&self.nlp_violated, converged) {
                (_, true) => Vec::new(),
                (Some(v), false) => v.clone(),
                (None, false) => tr.violated(x, 1e-6),
            },
            binding_actuator_constraints: binding,
            actuator_margin: self.margin.clone(),
            speed_mps: d / total,
            step_length_m: if s.half { d } else { 0.5 * d },
            period_s: self.period(),
            energy_per_meter: integrals[0] / d,
            specific_resistance: integrals[1] / (s.mass * s.g * d),
            hip_amplitude_m: amp(&hip),
            knee_amplitude_m: knees,
            max_stance_drift_m: self.max_stance_drift(),
            min_s_h: self.min_s_h(super::stability::DEFAULT_V_TIP_MAX),
            max_floquet_multiplier: None,
            max_floquet_multiplier_voltage: None,
            simulated_max_joint_deviation_rad: None,
            stages: self.stages.clone(),
        }
    }

    /// [`Report::max_stance_drift_m`]: the largest distance (m) of a stance
    /// foot from its position at its phase's first point, over the phase's
    /// collocation points (grid points and midpoints).
    pub fn max_stance_drift(&self) -> f64 {
        let (tr, x) = (&self.tr, &self.x);
        let s = &*tr.s;
        let nv = s.model.nv();
        let mut data = Box::new(crate::robots::RobotData::new());
        let mut worst: f64 = 0.0;
        for pv in &tr.phases {
            let mut start: Vec<Option<Vec3<f64>>> = vec![None; pv.stance.len()];
            for j in 0..=2 * pv.n {
                let Some(q) = x.get(pv.q(j)..pv.q(j) + nv) else { continue };
                if forward_kinematics(&s.model, &mut data, q, None, None).is_err() {
                    continue;
                }
                for (&f, p0) in pv.stance.iter().zip(start.iter_mut()) {
                    if let Ok(m) = frame_placement(&s.model, &data, s.foot_frames[f]) {
                        let p0 = *p0.get_or_insert(m.trans);
                        worst = worst.max((m.trans - p0).norm());
                    }
                }
            }
        }
        worst
    }

    /// The gait table of the full cycle: the actuated joints' positions,
    /// velocities and feed-forward torques at the grid points, and the feet's
    /// contact flags.
    ///
    /// The header's `model_hash` is what the firmware link compares with its
    /// own: for the built-in quadruped, the firmware's model description hash
    /// (`strider_firmware::control::quadruped::QUADRUPED.hash()`) with the
    /// firmware's joint names (`FL_HIP_ABD`, …) and its actuator limits
    /// (the table's limits are the problem's bounds clamped to those, so the
    /// link accepts it); for any other robot (no firmware description of it in
    /// this build), the hash of the joint names.
    pub fn gait_table(&self) -> GaitTable {
        let s = &*self.tr.s;
        let pts = self.trajectory(true);
        let period = pts.last().map(|p| p.t).unwrap_or(0.0);
        let fw = firmware_identity(s);
        let mut joints: Vec<JointSpec> = s
            .actuated
            .iter()
            .enumerate()
            .map(|(k, &i)| JointSpec {
                name: s.actuated_names[k].clone(),
                q_min: s.q_bounds[i][0] as f32,
                q_max: s.q_bounds[i][1] as f32,
                qd_max: s.v_bounds[i][1].max(-s.v_bounds[i][0]) as f32,
                tau_max: s.u_bounds[k] as f32,
            })
            .collect();
        let model_hash = match &fw {
            Some((hash, names, limits)) => {
                for ((j, n), l) in joints.iter_mut().zip(names).zip(limits) {
                    j.name = n.to_string();
                    j.q_min = j.q_min.max(l.q_min);
                    j.q_max = j.q_max.min(l.q_max);
                    j.qd_max = j.qd_max.min(l.qd_max);
                    j.tau_max = j.tau_max.min(l.tau_max);
                }
                *hash
            }
            None => strider_shared::hash::joint_names_hash(joints.iter().map(|j| j.name.as_str())),
        };
        let mut samples: Vec<HostSample> = Vec::new();
        for p in &pts {
            if samples.last().is_some_and(|l| (p.t as f32) <= l.t) {
                continue; // phase ends duplicate the next start
            }
            if p.t >= period - 1e-12 {
                continue; // the period's end is its start
            }
            // the solution meets its bounds to the solver's tolerance; clamp
            // the f32 values so that rounding does not put them outside
            samples.push(HostSample {
                t: p.t as f32,
                q: s.actuated.iter().zip(&joints).map(|(&i, j)| (p.q[i] as f32).clamp(j.q_min, j.q_max)).collect(),
                qd: s.actuated.iter().zip(&joints).map(|(&i, j)| (p.v[i] as f32).clamp(-j.qd_max, j.qd_max)).collect(),
                tau_ff: joints.iter().enumerate().map(|(k, j)| (p.u[k] as f32).clamp(-j.tau_max, j.tau_max)).collect(),
                kp: None,
                kd: None,
                contacts: p.contacts.clone(),
            });
        }
        GaitTable {
            format_version: strider_shared::FORMAT_VERSION,
            schema_hash: strider_shared::schema::SCHEMA_HASH,
            model_hash,
            period: period as f32,
            repeats: true,
            interpolation: "cubic_hermite".into(),
            joints,
            feet: s.feet.clone(),
            samples,
        }
    }
}

/// The firmware's identity of the robot of `s`, when the firmware has a
/// built-in description of it: its model hash, joint names and actuator
/// limits (in the optimizer's actuated-joint order). Only the built-in
/// quadruped (with its four feet, Bryant base) has one in this build.
pub fn firmware_identity(s: &super::Setup) -> Option<(u32, Vec<&'static str>, Vec<strider_shared::gait::JointLimits>)> {
    use strider_firmware::control::quadruped as fq;
    if s.builtin.as_deref() != Some("quadruped") || s.model.nv() != fq::NV || s.actuated.len() != fq::NJ {
        return None;
    }
    let cfg = strider_firmware::control::quadruped_link_config(0, [0, 0, 0]).ok()?;
    Some((cfg.model_hash, fq::JOINT_NAMES.to_vec(), cfg.actuator_limits[..fq::NJ].to_vec()))
}

impl Solution {
    /// The full cycle's period (s): the phase durations, twice for a half cycle.
    pub fn period(&self) -> f64 {
        let total: f64 = self.tr.phases.iter().map(|pv| self.x[pv.t]).sum();
        if self.tr.s.half {
            2.0 * total
        } else {
            total
        }
    }
}

/// S_H over an optimized cycle (`s_h.json`): what `strider compare` overlays.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct ShCurve {
    /// The cycle's period (s).
    pub period_s: f64,
    /// The swing tip's largest speed `v_tip^max` (m/s) of the index.
    pub v_tip_max: f64,
    /// `(t, S_H)`: time (s) from the cycle start and S_H (kg·m²/s) at every
    /// grid point, `None` where fewer than two feet are down.
    pub samples: Vec<(f64, Option<f64>)>,
}

impl ShCurve {
    /// The curve of `sol` with [`super::stability::DEFAULT_V_TIP_MAX`]
    /// (no samples unless the robot's four feet are quadruped legs).
    pub fn of(sol: &Solution) -> Self {
        let v_tip_max = super::stability::DEFAULT_V_TIP_MAX;
        let samples = sol.s_h_over_cycle(v_tip_max).iter().map(|x| (x.t, x.s_h.is_finite().then_some(x.s_h))).collect();
        ShCurve { period_s: sol.period(), v_tip_max, samples }
    }
}

/// Plots of the optimized cycle into `dir`: `heights.svg`/`.png` (hip and
/// knee heights over the cycle, as in Fig. 3), `torques.svg`/`.png`, and for
/// a quadruped `s_h.svg`/`.png` (S_H over the cycle, as in Fig. 4).
pub fn plot(sol: &Solution, dir: &std::path::Path) -> Result<(), Box<dyn std::error::Error>> {
    if !font_ready() {
        return Ok(()); // no font on this machine: no plots
    }
    let s = &*sol.tr.s;
    let pts = sol.trajectory(true);
    let zi = if s.contact_axes.len() == 2 { 1 } else { 2 };
    let mut data = Box::new(crate::robots::RobotData::new());
    let mut series: Vec<(String, Vec<(f64, f64)>)> = vec![("hip".into(), pts.iter().map(|p| (p.t, p.q[zi])).collect())];
    for (fi, fr) in s.model.frames.iter().enumerate() {
        if fr.name.as_str().ends_with("_shank") {
            let v = pts
                .iter()
                .map(|p| {
                    let _ = forward_kinematics(&s.model, &mut data, &p.q, None, None);
                    (p.t, frame_placement(&s.model, &data, fi).map(|m| m.trans.z).unwrap_or(0.0))
                })
                .collect();
            series.push((format!("{} (knee)", fr.name), v));
        }
    }
    let torques: Vec<(String, Vec<(f64, f64)>)> = (0..s.nu())
        .map(|k| {
            let name = if k < s.actuated.len() { s.actuated_names[k].clone() } else { format!("ankle {}", s.feet[k - s.actuated.len()]) };
            (name, pts.iter().map(|p| (p.t, p.u[k])).collect())
        })
        .collect();
    let t1 = pts.last().map(|p| p.t).unwrap_or(1.0).max(1e-6);
    for (file, title, ylabel, ser) in [("heights", "vertical positions over the cycle", "z (m)", &series), ("torques", "joint torques", "N·m", &torques)] {
        line_chart(dir, file, title, "t (s)", ylabel, t1, ser)?;
    }
    // a quadruped's S_H over the cycle (Fig. 4)
    let sh = sol.s_h_over_cycle(super::stability::DEFAULT_V_TIP_MAX);
    if !sh.is_empty() {
        let ser = [("S_H".to_string(), sh.iter().filter(|x| x.s_h.is_finite()).map(|x| (x.t, x.s_h)).collect())];
        line_chart(dir, "s_h", "angular-momentum index S_H over the cycle", "t (s)", "kg·m²/s", t1, &ser)?;
    }
    Ok(())
}

/// Named polylines `(name, [(x, y)])` of a chart.
pub type Series = [(String, Vec<(f64, f64)>)];

/// A line chart of `ser` over `0..x1` as `dir/file.svg` and `dir/file.png`
/// (nothing when the machine has no font for the labels).
pub fn line_chart(dir: &std::path::Path, file: &str, title: &str, xlabel: &str, ylabel: &str, x1: f64, ser: &Series) -> Result<(), Box<dyn std::error::Error>> {
    points_chart(dir, file, &Axes { title, xlabel, ylabel, x: (0.0, x1) }, &[], ser)
}

/// The caption, axis labels and x range of a chart.
pub struct Axes<'a> {
    /// The caption.
    pub title: &'a str,
    /// The x axis' label, with its unit.
    pub xlabel: &'a str,
    /// The y axis' label, with its unit.
    pub ylabel: &'a str,
    /// The x range shown, `(x0, x1)`.
    pub x: (f64, f64),
}

/// Measured points `(name, [(x, y)])` as markers and fitted curves as
/// lines, on `axes`, as `dir/file.svg` and `dir/file.png` (nothing when the
/// machine has no font for the labels).
pub fn points_chart(dir: &std::path::Path, file: &str, axes: &Axes<'_>, points: &Series, curves: &Series) -> Result<(), Box<dyn std::error::Error>> {
    use plotters::prelude::*;
    if !font_ready() {
        return Ok(());
    }
    let svg = dir.join(format!("{file}.svg"));
    chart(SVGBackend::new(&svg, (800, 450)).into_drawing_area(), axes, curves, points)?;
    let png = dir.join(format!("{file}.png"));
    chart(BitMapBackend::new(&png, (800, 450)).into_drawing_area(), axes, curves, points)?;
    Ok(())
}

fn chart<DB: plotters::prelude::DrawingBackend>(
    root: plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
    axes: &Axes<'_>,
    lines: &Series,
    points: &Series,
) -> Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    use plotters::prelude::*;
    root.fill(&WHITE)?;
    let (lo, hi) = lines
        .iter()
        .chain(points)
        .flat_map(|(_, v)| v.iter().map(|p| p.1))
        .filter(|y| y.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| (a.min(y), b.max(y)));
    let (lo, hi) = if lo.is_finite() && hi.is_finite() { (lo, hi) } else { (0.0, 1.0) };
    let pad = ((hi - lo) * 0.1).max(1e-3);
    let mut ch = ChartBuilder::on(&root)
        .caption(axes.title, ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(55)
        .build_cartesian_2d(axes.x.0..axes.x.1, (lo - pad)..(hi + pad))?;
    ch.configure_mesh().x_desc(axes.xlabel).y_desc(axes.ylabel).draw()?;
    for (i, (name, v)) in lines.iter().enumerate() {
        let c = Palette99::pick(i).to_rgba();
        ch.draw_series(LineSeries::new(v.iter().copied(), c.stroke_width(2)))?
            .label(name.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 15, y)], c));
    }
    for (i, (name, v)) in points.iter().enumerate() {
        let c = Palette99::pick(lines.len() + i).to_rgba();
        ch.draw_series(v.iter().map(|&p| Circle::new(p, 5, c.filled())))?
            .label(name.clone())
            .legend(move |(x, y)| Circle::new((x + 7, y), 5, c.filled()));
    }
    // measured points over a fit: the legend in the corner the points
    // of a rising relation leave free
    let at = if points.is_empty() { SeriesLabelPosition::MiddleRight } else { SeriesLabelPosition::UpperLeft };
    ch.configure_series_labels().position(at).background_style(WHITE.mix(0.8)).border_style(BLACK).draw()?;
    root.present()?;
    Ok(())
}

/// Register a system font for the plots' text (plotters' `ab_glyph` has none built in).
pub(crate) fn font_ready() -> bool {
    use std::sync::OnceLock;
    static READY: OnceLock<bool> = OnceLock::new();
    *READY.get_or_init(|| {
        for c in [
            "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
            "/usr/share/fonts/TTF/DejaVuSans.ttf",
            "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
        ] {
            if let Ok(bytes) = std::fs::read(c) {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font("sans-serif", plotters::style::FontStyle::Normal, bytes).is_ok() {
                    return true;
                }
            }
        }
        false
    })
}

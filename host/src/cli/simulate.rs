//! `strider simulate`: simulate a built-in or URDF robot from a standing (or
//! given) state with a PD hold or zero torque, and write the trajectory, the
//! stability indices, the contact events and plots into a folder.
//!
//! Files written into `--out`: `trajectory.csv` (t, q, v, tau, each foot's
//! mode and force), `indices.csv` (CoM, GCoM, ZMP, static margin, S_H, total
//! normal force, FRI, the J_s1 integrand and its running integral; the last
//! four only for flat feet, empty cells for point feet), `events.csv`,
//! `simulation.json` (all of it, with the settings and summary; undefined
//! values are null), and the plots `joint_angles`, `contact_forces`,
//! `support_polygon` (polygons with the GCoM, ZMP and FRI traces), `zmp`
//! (ZMP, FRI and GCoM over time) and `s_h`, each as `.svg` and `.png`.

use crate::optimize::output::font_ready;
use crate::robots::{self, FloatingBase, RobotModel};
use crate::sim::indices::{indices, Indices};
use crate::sim::{Flat, Integrator, PdHold, SimConfig, Simulator, Trajectory, ZeroTorque};
use anyhow::{anyhow, bail, Context};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use plotters::coord::Shift;
use plotters::prelude::*;
use serde::Deserialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use strider_firmware::dynamics::{forward_kinematics, frame_placement, ContactKind};
use strider_firmware::model::Data;

/// `strider simulate (--builtin NAME | --urdf FILE) --time T --out DIR`
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// A built-in robot (`quadruped`, `biped`).
    #[arg(long, default_value = "quadruped", conflicts_with = "urdf")]
    pub builtin: String,
    /// A URDF file instead (quaternion free-flyer base).
    #[arg(long)]
    pub urdf: Option<PathBuf>,
    /// Foot frames, comma separated (default: the built-in's feet, or every
    /// frame of the URDF whose name contains `foot`).
    #[arg(long, value_delimiter = ',')]
    pub feet: Vec<String>,
    /// Feet are flat (6-D sole contact) instead of points.
    #[arg(long)]
    pub flat_feet: bool,
    /// A JSON state file `{"q": [...], "v": [...]}` (`v` optional); default:
    /// standing on the ground.
    #[arg(long)]
    pub state: Option<PathBuf>,
    /// Raise the initial state by this much (m) and drop it.
    #[arg(long, default_value_t = 0.0)]
    pub drop: f64,
    /// Simulated time (s).
    #[arg(long, default_value_t = 2.0)]
    pub time: f64,
    /// The controller.
    #[arg(long, value_enum, default_value_t = ControllerArg::Pd)]
    pub controller: ControllerArg,
    /// PD stiffness (N·m/rad).
    #[arg(long)]
    pub kp: Option<f64>,
    /// PD damping (N·m·s/rad).
    #[arg(long)]
    pub kd: Option<f64>,
    /// The integrator.
    #[arg(long, value_enum, default_value_t = IntegratorArg::Rk4)]
    pub integrator: IntegratorArg,
    /// RK4 step, first adaptive step (s).
    #[arg(long, default_value_t = 1e-3)]
    pub dt: f64,
    /// Adaptive integrator: relative tolerance.
    #[arg(long, default_value_t = 1e-8)]
    pub rtol: f64,
    /// Coulomb friction coefficient.
    #[arg(long, default_value_t = 0.8)]
    pub mu: f64,
    /// Output sampling period (s).
    #[arg(long, default_value_t = 0.005)]
    pub output_dt: f64,
    /// Maximum swing-tip speed for S_H (m/s).
    #[arg(long, default_value_t = 1.0)]
    pub v_tip_max: f64,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
    /// Write no plots.
    #[arg(long)]
    pub no_plots: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// The controller of a simulation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ControllerArg {
    /// Decentralized PD hold of the joints at the initial posture.
    Pd,
    /// No actuation.
    Zero,
}

/// The integrator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum IntegratorArg {
    /// Fixed-step RK4 (real-time setting, controller sampled every step).
    Rk4,
    /// Adaptive Dormand-Prince 5(4) with event location to tolerance.
    Dopri,
}

#[derive(Debug, Deserialize)]
struct StateFile {
    q: Vec<f64>,
    #[serde(default)]
    v: Option<Vec<f64>>,
}

fn load_robot(a: &SimulateArgs) -> anyhow::Result<(RobotModel, Vec<String>, Option<Vec<f64>>)> {
    let (model, default_feet, standing): (RobotModel, Vec<String>, Option<Vec<f64>>) = match &a.urdf {
        Some(p) => {
            let m = robots::urdf::load_urdf(p, FloatingBase::FreeFlyer)
                .map_err(|e| anyhow!("{e}"))
                .with_context(|| format!("loading {}", p.display()))?;
            let feet = m
                .frames
                .iter()
                .filter(|f| f.name.to_ascii_lowercase().contains("foot"))
                .map(|f| f.name.to_string())
                .collect();
            (m, feet, None)
        }
        None => match a.builtin.as_str() {
            "quadruped" => (
                robots::quadruped::quadruped().map_err(|e| anyhow!("{e}"))?,
                robots::quadruped::FEET.iter().map(|s| s.to_string()).collect(),
                Some(robots::quadruped::standing_configuration().to_vec()),
            ),
            "biped" => (
                robots::biped::biped().map_err(|e| anyhow!("{e}"))?,
                vec!["left_foot".into(), "right_foot".into()],
                Some(robots::biped::standing_configuration().to_vec()),
            ),
            other => bail!("unknown built-in robot `{other}` (known: {})", robots::BUILTINS.join(", ")),
        },
    };
    let feet = if a.feet.is_empty() { default_feet } else { a.feet.clone() };
    if feet.is_empty() {
        bail!("no foot frames: name them with --feet");
    }
    Ok((model, feet, standing))
}

/// Lift `q` so that the lowest foot is `clearance` above z = 0.
fn lift(model: &RobotModel, q: &mut [f64], feet: &[String], clearance: f64) -> anyhow::Result<()> {
    let mut d: Box<Data<f64, 24, 32>> = Box::default();
    let mut qn = q.to_vec();
    model.normalize(&mut qn).map_err(|e| anyhow!("{e}"))?;
    forward_kinematics(model, &mut d, &qn, None, None).map_err(|e| anyhow!("{e}"))?;
    let mut zmin = f64::INFINITY;
    for f in feet {
        let i = model.frame_index(f).ok_or_else(|| anyhow!("no frame `{f}`"))?;
        zmin = zmin.min(frame_placement(model, &d, i).map_err(|e| anyhow!("{e}"))?.trans.z);
    }
    // the base's z coordinate: free-flyers and Bryant bases have it at index 2, planar at 1
    let iz = match model.bodies.first().map(|b| b.joint) {
        Some(strider_firmware::model::Joint::Planar) => 1,
        Some(strider_firmware::model::Joint::FreeFlyer) | Some(strider_firmware::model::Joint::FreeFlyerBryant) => 2,
        _ => bail!("the robot has no floating base to lift"),
    };
    q[iz] += clearance - zmin;
    Ok(())
}

/// Run `strider simulate`.
pub fn run(a: SimulateArgs) -> anyhow::Result<i32> {
    let (model, feet, standing) = load_robot(&a)?;
    let (nq, nv) = (model.nq(), model.nv());
    let (mut q0, v0) = match &a.state {
        Some(p) => {
            let text = std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            let s: StateFile = serde_json::from_str(&text).with_context(|| format!("parsing {}", p.display()))?;
            let v = s.v.unwrap_or_else(|| vec![0.0; nv]);
            (s.q, v)
        }
        None => {
            let q = match standing {
                Some(q) => q,
                None => {
                    let mut q = vec![0.0; nq];
                    model.neutral(&mut q).map_err(|e| anyhow!("{e}"))?;
                    lift(&model, &mut q, &feet, 0.0)?;
                    q
                }
            };
            (q, vec![0.0; nv])
        }
    };
    if q0.len() != nq || v0.len() != nv {
        bail!("state has |q| = {}, |v| = {}; the robot has nq = {nq}, nv = {nv}", q0.len(), v0.len());
    }
    if a.drop != 0.0 {
        lift(&model, &mut q0, &feet, a.drop)?;
    }
    let mut cfg = match a.integrator {
        IntegratorArg::Rk4 => SimConfig::rk4(a.dt),
        IntegratorArg::Dopri => SimConfig { dt: a.dt, ..SimConfig::adaptive(a.rtol, a.rtol * 1e-2) },
    };
    cfg.mu = a.mu;
    let kind = if a.flat_feet { ContactKind::Flat } else { ContactKind::Point };
    let feet_spec: Vec<(&str, ContactKind)> = feet.iter().map(|f| (f.as_str(), kind)).collect();
    let mut sim = Simulator::new(model.clone(), &feet_spec, cfg.clone())?;
    sim.set_terrain(Flat::level());
    // default gains scale with the robot's weight and size
    let weight = model.total_mass() * 9.81;
    let kp = a.kp.unwrap_or(weight * 0.15);
    let kd = a.kd.unwrap_or(kp * 0.03);
    match a.controller {
        ControllerArg::Pd => sim.set_controller(PdHold::new(&model, &q0, kp, kd)),
        ControllerArg::Zero => sim.set_controller(ZeroTorque),
    }
    sim.set_state(0.0, &q0, &v0)?;
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;

    let bar = if a.quiet { ProgressBar::hidden() } else { ProgressBar::new((a.time * 1000.0).ceil() as u64) };
    bar.set_style(
        ProgressStyle::with_template("simulating {bar:40} {pos}/{len} ms simulated, {elapsed} elapsed, eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let mut traj = Trajectory::new(feet.clone());
    let started = std::time::Instant::now();
    let first = sim.events().len();
    let res = sim.run_with(a.time, a.output_dt, |s| {
        bar.set_position((s.t * 1000.0) as u64);
        traj.samples.push(s.clone());
    });
    bar.finish_and_clear();
    traj.events = sim.events()[first..].to_vec();
    let wall = started.elapsed().as_secs_f64();
    let stopped = res.err().map(|e| e.to_string());

    let kinds = vec![kind; feet.len()];
    let ix = indices(&model, &traj, &kinds, 0.0, a.v_tip_max);
    write_outputs(&a, &model, &traj, &ix, &cfg, wall, stopped.as_deref(), sim.steps())?;
    if !a.no_plots {
        plots(&a.out, &model, &traj, &ix)?;
    }
    let last = traj.samples.last();
    println!(
        "simulated {:.3} s of `{}` in {:.3} s wall ({} steps, {} contact events); final contacts: {}",
        last.map(|s| s.t).unwrap_or(0.0),
        model.name,
        wall,
        sim.steps(),
        traj.events.len(),
        last.map(|s| {
            s.contacts.iter().zip(&feet).map(|(c, f)| format!("{f} {:?} Fz {:.2} N", c.mode, c.force[2])).collect::<Vec<_>>().join(", ")
        })
        .unwrap_or_default()
    );
    if let Some((v, t)) = ix.s_h_min {
        println!("S_H min {v:.4} kg·m²/s at t = {t:.3} s");
    }
    if let Some(j) = ix.js1 {
        println!("J_s1 {j:.6e} m²·s");
    }
    println!("wrote {}", a.out.display());
    match stopped {
        Some(e) => {
            eprintln!("error: the simulation stopped early: {e}");
            Ok(2)
        }
        None => Ok(0),
    }
}

fn csv_f(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.9e}")
    } else {
        String::new()
    }
}

#[allow(clippy::too_many_arguments)]
fn write_outputs(
    a: &SimulateArgs,
    model: &RobotModel,
    traj: &Trajectory,
    ix: &Indices,
    cfg: &SimConfig,
    wall: f64,
    stopped: Option<&str>,
    steps: u64,
) -> anyhow::Result<()> {
    let (nq, nv) = (model.nq(), model.nv());
    let mut s = String::from("t");
    for i in 0..nq {
        let _ = write!(s, ",q{i}");
    }
    for i in 0..nv {
        let _ = write!(s, ",v{i}");
    }
    for i in 0..nv {
        let _ = write!(s, ",tau{i}");
    }
    for f in &traj.feet {
        let _ = write!(s, ",{f}_mode,{f}_fx,{f}_fy,{f}_fz,{f}_x,{f}_y,{f}_z");
    }
    s.push('\n');
    for smp in &traj.samples {
        s.push_str(&csv_f(smp.t));
        for x in smp.q.iter().chain(&smp.v).chain(&smp.tau) {
            s.push(',');
            s.push_str(&csv_f(*x));
        }
        for c in &smp.contacts {
            let _ = write!(s, ",{:?}", c.mode);
            for x in c.force.iter().chain(&c.position) {
                s.push(',');
                s.push_str(&csv_f(*x));
            }
        }
        s.push('\n');
    }
    std::fs::write(a.out.join("trajectory.csv"), s)?;
    let mut s = String::from("t,com_x,com_y,com_z,gcom_x,gcom_y,zmp_x,zmp_y,static_margin,s_h,total_fz,fri_x,fri_y,js1_integrand,js1\n");
    let nan = f64::NAN;
    for x in &ix.samples {
        let fri = x.fri.unwrap_or([nan; 2]);
        let vals = [
            x.t,
            x.com[0],
            x.com[1],
            x.com[2],
            x.gcom[0],
            x.gcom[1],
            x.zmp[0],
            x.zmp[1],
            x.static_margin,
            x.s_h,
            x.total_fz,
            fri[0],
            fri[1],
            x.js1_integrand.unwrap_or(nan),
            x.js1.unwrap_or(nan),
        ];
        s.push_str(&vals.iter().map(|v| csv_f(*v)).collect::<Vec<_>>().join(","));
        s.push('\n');
    }
    std::fs::write(a.out.join("indices.csv"), s)?;
    let mut s = String::from("t,foot,event\n");
    for e in &traj.events {
        let _ = writeln!(s, "{},{},{:?}", csv_f(e.t), traj.feet.get(e.foot).map(String::as_str).unwrap_or("?"), e.kind);
    }
    std::fs::write(a.out.join("events.csv"), s)?;
    let json = serde_json::json!({
        "robot": model.name.as_str(),
        "nq": nq,
        "nv": nv,
        "feet": traj.feet,
        "config": cfg,
        "summary": {
            "wall_time_s": wall,
            "steps": steps,
            "stopped_early": stopped,
            "s_h_min": ix.s_h_min,
            "static_margin_min": ix.static_margin_min,
            "js1": ix.js1,
        },
        "events": traj.events,
        "samples": traj.samples,
        "indices": ix.samples,
    });
    std::fs::write(a.out.join("simulation.json"), serde_json::to_string(&json)?)?;
    Ok(())
}

type Series = (String, Vec<(f64, f64)>);

/// A line chart; text only where a font is available.
fn line_chart<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    xlabel: &str,
    ylabel: &str,
    series: &[Series],
    equal_axes: bool,
    polygons: &[Vec<(f64, f64)>],
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    area.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
    let pts = series.iter().flat_map(|s| s.1.iter()).chain(polygons.iter().flatten()).filter(|p| p.0.is_finite() && p.1.is_finite());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for p in pts {
        x0 = x0.min(p.0);
        x1 = x1.max(p.0);
        y0 = y0.min(p.1);
        y1 = y1.max(p.1);
    }
    if !x0.is_finite() {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    let pad = |a: f64, b: f64| {
        let w = (b - a).abs().max(1e-9);
        (a - 0.05 * w, b + 0.05 * w)
    };
    let (mut x0, mut x1) = pad(x0, x1);
    let (mut y0, mut y1) = pad(y0, y1);
    if equal_axes {
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        let h = 0.5 * (x1 - x0).max(y1 - y0);
        (x0, x1, y0, y1) = (cx - h, cx + h, cy - h, cy + h);
    }
    let text = font_ready();
    let mut b = ChartBuilder::on(area);
    b.margin(12);
    if text {
        b.caption(title, ("sans-serif", 20)).x_label_area_size(40).y_label_area_size(60);
    } else {
        b.x_label_area_size(4).y_label_area_size(4);
    }
    let mut chart = b.build_cartesian_2d(x0..x1, y0..y1).map_err(|e| anyhow!("{e}"))?;
    {
        let mut mesh = chart.configure_mesh();
        if text {
            mesh.x_desc(xlabel).y_desc(ylabel).label_style(("sans-serif", 13));
        } else {
            mesh.x_labels(0).y_labels(0).disable_x_mesh().disable_y_mesh();
        }
        mesh.draw().map_err(|e| anyhow!("{e}"))?;
    }
    for (k, poly) in polygons.iter().enumerate() {
        if poly.len() < 2 {
            continue;
        }
        let mut closed = poly.clone();
        closed.push(poly[0]);
        let c = RGBColor(150, 150, 150).mix(if k + 1 == polygons.len() { 1.0 } else { 0.35 });
        chart.draw_series(LineSeries::new(closed, c.stroke_width(1))).map_err(|e| anyhow!("{e}"))?;
    }
    for (k, (name, data)) in series.iter().enumerate() {
        let color = Palette99::pick(k).to_rgba();
        let clean: Vec<(f64, f64)> = data.iter().copied().filter(|p| p.0.is_finite() && p.1.is_finite()).collect();
        let s = chart.draw_series(LineSeries::new(clean, color.stroke_width(2))).map_err(|e| anyhow!("{e}"))?;
        if text {
            s.label(name.as_str()).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], color.stroke_width(2)));
        }
    }
    if text && !series.is_empty() {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 12))
            .draw()
            .map_err(|e| anyhow!("{e}"))?;
    }
    area.present().map_err(|e| anyhow!("{e}"))?;
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn plot_files(
    dir: &Path,
    name: &str,
    title: &str,
    xlabel: &str,
    ylabel: &str,
    series: &[Series],
    equal: bool,
    polys: &[Vec<(f64, f64)>],
) -> anyhow::Result<()> {
    let svg = dir.join(format!("{name}.svg"));
    let png = dir.join(format!("{name}.png"));
    {
        let root = SVGBackend::new(&svg, (900, 560)).into_drawing_area();
        line_chart(&root, title, xlabel, ylabel, series, equal, polys)?;
    }
    {
        let root = BitMapBackend::new(&png, (900, 560)).into_drawing_area();
        line_chart(&root, title, xlabel, ylabel, series, equal, polys)?;
    }
    Ok(())
}

fn plots(dir: &Path, model: &RobotModel, traj: &Trajectory, ix: &Indices) -> anyhow::Result<()> {
    // joint angles: the actuated joints' coordinates
    let mut joints: Vec<Series> = Vec::new();
    for (i, b) in model.bodies.iter().enumerate() {
        if !crate::sim::actuated(model, i) || b.nq() != b.nv() {
            continue;
        }
        for k in 0..b.nq() {
            let name = if b.nq() == 1 { b.name.to_string() } else { format!("{}[{k}]", b.name) };
            joints.push((name, traj.samples.iter().map(|s| (s.t, s.q[b.idx_q + k])).collect()));
        }
    }
    plot_files(dir, "joint_angles", "Joint angles", "t (s)", "q (rad)", &joints, false, &[])?;
    let forces: Vec<Series> = traj
        .feet
        .iter()
        .enumerate()
        .map(|(k, f)| (f.clone(), traj.samples.iter().map(|s| (s.t, s.contacts[k].force[2])).collect()))
        .collect();
    plot_files(dir, "contact_forces", "Normal contact forces", "t (s)", "Fz (N)", &forces, false, &[])?;
    // support polygons (every change, last one dark) with the GCoM and ZMP traces
    let mut polys: Vec<Vec<(f64, f64)>> = Vec::new();
    for x in &ix.samples {
        let p: Vec<(f64, f64)> = x.support_polygon.iter().map(|v| (v[0], v[1])).collect();
        let changed = polys.last().is_none_or(|l| {
            l.len() != p.len() || l.iter().zip(&p).any(|(a, b)| (a.0 - b.0).abs() + (a.1 - b.1).abs() > 1e-3)
        });
        if !p.is_empty() && changed {
            polys.push(p);
        }
    }
    let gcom: Vec<(f64, f64)> = ix.samples.iter().map(|x| (x.gcom[0], x.gcom[1])).collect();
    let zmp: Vec<(f64, f64)> = ix.samples.iter().map(|x| (x.zmp[0], x.zmp[1])).collect();
    let has_fri = ix.samples.iter().any(|x| x.fri.is_some());
    let fri_at = |k: usize| -> Vec<(f64, f64)> { ix.samples.iter().filter_map(|x| x.fri.map(|f| (x.t, f[k]))).collect() };
    let mut traces: Vec<Series> = vec![("GCoM".into(), gcom), ("ZMP".into(), zmp)];
    if has_fri {
        traces.push(("FRI".into(), ix.samples.iter().filter_map(|x| x.fri.map(|f| (f[0], f[1]))).collect()));
    }
    let title = if has_fri { "Support polygon, GCoM, ZMP and FRI" } else { "Support polygon, GCoM and ZMP" };
    plot_files(dir, "support_polygon", title, "x (m)", "y (m)", &traces, true, &polys)?;
    let mut series: Vec<Series> = vec![
        ("ZMP x".into(), ix.samples.iter().map(|x| (x.t, x.zmp[0])).collect()),
        ("ZMP y".into(), ix.samples.iter().map(|x| (x.t, x.zmp[1])).collect()),
    ];
    if has_fri {
        series.push(("FRI x".into(), fri_at(0)));
        series.push(("FRI y".into(), fri_at(1)));
    }
    series.push(("GCoM x".into(), ix.samples.iter().map(|x| (x.t, x.gcom[0])).collect()));
    series.push(("GCoM y".into(), ix.samples.iter().map(|x| (x.t, x.gcom[1])).collect()));
    let title = if has_fri { "ZMP, FRI and GCoM" } else { "ZMP and GCoM" };
    plot_files(dir, "zmp", title, "t (s)", "m", &series, false, &[])?;
    let sh: Vec<Series> = vec![
        ("S_H".into(), ix.samples.iter().map(|x| (x.t, x.s_h)).collect()),
    ];
    plot_files(dir, "s_h", "Angular-momentum stability index S_H", "t (s)", "kg m^2/s", &sh, false, &[])?;
    let _ = Integrator::Rk4;
    Ok(())
}

//! `strider dynamics`: a built-in robot's model and dynamics at a glance,
//! `verify` against a Pinocchio reference file, `bench` the algorithms.

use crate::bench::bench_table;
use crate::robots::{self, FloatingBase, RobotModel};
use crate::verify::{reference::ReferenceFile, verify};
use anyhow::{bail, Context};
use clap::{Args, Subcommand, ValueEnum};
use std::path::PathBuf;
use strider_firmware::dynamics::{self, Contact, ContactKind};
use strider_firmware::model::Data;

/// `strider dynamics [--builtin NAME | --urdf FILE] | verify … | bench …`
#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct DynamicsArgs {
    /// `verify` or `bench`; without one, a summary of a robot's dynamics.
    #[command(subcommand)]
    pub action: Option<DynamicsAction>,
    /// A built-in robot (`quadruped`, `biped`).
    #[arg(long, default_value = "quadruped", conflicts_with = "urdf")]
    pub builtin: String,
    /// A URDF file instead of a built-in robot (free-flyer base).
    #[arg(long)]
    pub urdf: Option<PathBuf>,
}

/// The actions of `strider dynamics`.
#[derive(Debug, Subcommand)]
pub enum DynamicsAction {
    /// Compare every quantity of a Pinocchio reference file; exit 0 only if all are within tolerance.
    Verify(VerifyArgs),
    /// Median time per call of ABA, RNEA, CRBA, Minv and constrained dynamics, f64 and f32.
    Bench(BenchArgs),
}

/// The floating base given to a URDF's root link.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum BaseArg {
    /// Pinocchio's quaternion free-flyer (the reference files use it).
    FreeFlyer,
    /// A free-flyer with Bryant angles.
    Bryant,
    /// The root link fixed to the world.
    Fixed,
}

impl From<BaseArg> for FloatingBase {
    fn from(b: BaseArg) -> Self {
        match b {
            BaseArg::FreeFlyer => FloatingBase::FreeFlyer,
            BaseArg::Bryant => FloatingBase::FreeFlyerBryant,
            BaseArg::Fixed => FloatingBase::Fixed,
        }
    }
}

/// `strider dynamics verify`.
#[derive(Debug, Args)]
pub struct VerifyArgs {
    /// The robot's URDF file.
    #[arg(long)]
    pub urdf: PathBuf,
    /// The reference JSON file (the format of `../shared/reference/README.md`).
    #[arg(long)]
    pub reference: PathBuf,
    /// Largest accepted relative error `‖Δ‖∞ / max(‖ref‖∞, 1)`.
    #[arg(long, default_value_t = 1e-9, allow_negative_numbers = true)]
    pub tolerance: f64,
    /// Print the report as one JSON object.
    #[arg(long)]
    pub json: bool,
    /// The floating base of the URDF's root link.
    #[arg(long, value_enum, default_value = "free-flyer")]
    pub base: BaseArg,
}

/// `strider dynamics bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// The robot's URDF file (or use --builtin).
    #[arg(long, conflicts_with = "builtin")]
    pub urdf: Option<PathBuf>,
    /// A built-in robot.
    #[arg(long)]
    pub builtin: Option<String>,
    /// Frames held as point contacts (default: every frame whose name contains "foot").
    #[arg(long, value_delimiter = ',')]
    pub contacts: Vec<String>,
    /// Number of random states.
    #[arg(long, default_value_t = 200)]
    pub states: usize,
    /// Calls timed per state.
    #[arg(long, default_value_t = 200)]
    pub reps: usize,
    /// Print one JSON object keyed by algorithm then scalar, in nanoseconds.
    #[arg(long)]
    pub json: bool,
}

/// Run `strider dynamics`.
pub fn run(args: DynamicsArgs) -> anyhow::Result<i32> {
    match args.action {
        Some(DynamicsAction::Verify(v)) => run_verify(v),
        Some(DynamicsAction::Bench(b)) => run_bench(b),
        None => run_summary(&args.builtin, args.urdf.as_deref()),
    }
}

fn load(builtin: Option<&str>, urdf: Option<&std::path::Path>, base: FloatingBase) -> anyhow::Result<RobotModel> {
    match (urdf, builtin) {
        (Some(p), _) => robots::urdf::load_urdf(p, base).with_context(|| format!("loading {}", p.display())),
        (None, Some(b)) => robots::builtin(b).with_context(|| format!("built-in robot `{b}`")),
        (None, None) => bail!("give --urdf FILE or --builtin NAME"),
    }
}

fn foot_contacts(model: &RobotModel, names: &[String]) -> anyhow::Result<Vec<Contact>> {
    if names.is_empty() {
        return Ok(model
            .frames
            .iter()
            .enumerate()
            .filter(|(_, f)| f.name.to_lowercase().contains("foot"))
            .map(|(frame, _)| Contact { frame, kind: ContactKind::Point })
            .collect());
    }
    names
        .iter()
        .map(|n| {
            model
                .frame_index(n)
                .map(|frame| Contact { frame, kind: ContactKind::Point })
                .ok_or_else(|| anyhow::anyhow!("--contacts: no frame named `{n}`"))
        })
        .collect()
}

fn run_verify(a: VerifyArgs) -> anyhow::Result<i32> {
    if !(a.tolerance > 0.0 && a.tolerance.is_finite()) {
        bail!("--tolerance must be a positive number, got {}", a.tolerance);
    }
    let mut model = load(None, Some(&a.urdf), a.base.into())?;
    let rf = ReferenceFile::load(&a.reference)?;
    // a reference made with rotor inertias (`model.armature`) describes a
    // robot with them: the URDF has no field for it
    crate::verify::apply_armature(&mut model, &rf)?;
    let rep = verify(&model, &rf, a.tolerance)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&rep)?);
    } else {
        println!("{} against {} ({} states), tolerance {:.1e} relative", rf.model.name, a.reference.display(), rf.states.len(), a.tolerance);
        println!("{:<26} {:>12} {:>12}  result", "quantity", "max abs", "max rel");
        for q in &rep.quantities {
            println!("{:<26} {:>12.3e} {:>12.3e}  {}", q.quantity, q.max_abs, q.max_rel, if q.pass { "ok" } else { "FAIL" });
        }
        println!("{}", if rep.pass { "all quantities within tolerance" } else { "some quantities exceed the tolerance" });
    }
    Ok(if rep.pass { 0 } else { 1 })
}

fn run_bench(a: BenchArgs) -> anyhow::Result<i32> {
    if a.states == 0 || a.reps == 0 {
        bail!("--states and --reps must be positive");
    }
    let model = load(a.builtin.as_deref(), a.urdf.as_deref(), FloatingBase::FreeFlyer)?;
    let contacts = foot_contacts(&model, &a.contacts)?;
    let table = bench_table(&model, &contacts, a.states, a.reps);
    if a.json {
        println!("{}", serde_json::to_string_pretty(&table)?);
    } else {
        println!("{}: nq {} nv {}, {} contacts; median ns per call over {} states", model.name, model.nq(), model.nv(), contacts.len(), a.states);
        println!("{:<10} {:>10} {:>10}", "algorithm", "f64 ns", "f32 ns");
        for (alg, t) in &table {
            println!("{:<10} {:>10.0} {:>10.0}", alg, t.get("f64").copied().unwrap_or(f64::NAN), t.get("f32").copied().unwrap_or(f64::NAN));
        }
    }
    Ok(0)
}

fn run_summary(builtin: &str, urdf: Option<&std::path::Path>) -> anyhow::Result<i32> {
    let model = load(Some(builtin), urdf, FloatingBase::FreeFlyer)?;
    println!("robot {}: {} bodies, nq {}, nv {}, mass {:.4} kg", model.name, model.nbodies(), model.nq(), model.nv(), model.total_mass());
    for (i, b) in model.bodies.iter().enumerate() {
        let parent = model.bodies.get(b.parent).map(|p| p.name.as_str()).unwrap_or("world");
        println!("  body {i:>2} {:<14} joint {:<16} parent {:<14} mass {:.4} kg", b.name.as_str(), joint_name(&b.joint), parent, b.inertia.mass);
    }
    let frames: Vec<&str> = model.frames.iter().map(|f| f.name.as_str()).collect();
    println!("  frames: {}", frames.join(", "));
    // one forward dynamics step from the standing pose with zero torque
    let q = match (urdf, builtin) {
        (None, "quadruped") => robots::quadruped::standing_configuration().to_vec(),
        (None, "biped") => robots::biped::standing_configuration().to_vec(),
        _ => resting_configuration(&model)?,
    };
    let v = vec![0.0; model.nv()];
    let tau = vec![0.0; model.nv()];
    let mut d: Box<Data<f64, { robots::NB }, { robots::NV }>> = Box::default();
    dynamics::aba(&model, &mut d, &q, &v, &tau)?;
    println!("forward dynamics at the standing pose, zero torque, no contact (free fall):");
    println!("  ddq = {:?}", d.ddq[..model.nv()].iter().map(|x| (x * 1e4).round() / 1e4).collect::<Vec<_>>());
    let contacts = foot_contacts(&model, &[])?;
    if !contacts.is_empty() {
        let mut cd: Box<dynamics::ContactData<f64, 24, { robots::NV }>> = Box::default();
        match standing_torques(&model, &contacts, &q) {
            Ok((tau_s, _lambda)) => {
                dynamics::constrained_dynamics(&model, &mut d, &mut cd, &contacts, &q, &v, &tau_s)?;
                let amax = cd.ddq[..model.nv()].iter().fold(0.0f64, |a, x| a.max(x.abs()));
                println!("standing still: joint torques that hold the pose with the feet on the ground (N m):");
                println!("  tau = {:?}", tau_s.iter().map(|x| (x * 1e4).round() / 1e4).collect::<Vec<_>>());
                println!("constrained dynamics with those torques: max |ddq| = {amax:.2e}; contact forces (N, world):");
                let mut fz = 0.0;
                for (k, c) in contacts.iter().enumerate() {
                    let f = &cd.lambda[3 * k..3 * k + 3];
                    fz += f[2];
                    println!("  {:<10} [{:>8.4} {:>8.4} {:>8.4}]", model.frames[c.frame].name.as_str(), f[0], f[1], f[2]);
                }
                println!("  sum of normal forces {fz:.4} N = m g {:.4} N", model.total_mass() * -model.gravity.z);
            }
            Err(e) => println!("feet held: no static standing solution at this pose ({e})"),
        }
    }
    let table = bench_table(&model, &contacts, 50, 100);
    println!("median time per call (50 random states):");
    for (alg, t) in &table {
        println!("  {:<8} f64 {:>8.0} ns   f32 {:>8.0} ns", alg, t.get("f64").copied().unwrap_or(f64::NAN), t.get("f32").copied().unwrap_or(f64::NAN));
    }
    Ok(0)
}

/// The neutral configuration with the base lifted or lowered so that the lowest
/// foot frame touches the ground `z = 0` (for a robot without foot frames, the
/// neutral configuration).
pub fn resting_configuration(model: &RobotModel) -> anyhow::Result<Vec<f64>> {
    use strider_firmware::model::Joint;
    let mut q = vec![0.0; model.nq()];
    model.neutral(&mut q)?;
    let mut d: Box<Data<f64, { robots::NB }, { robots::NV }>> = Box::default();
    dynamics::forward_kinematics(model, &mut d, &q, None, None)?;
    let mut zmin = f64::INFINITY;
    for (k, f) in model.frames.iter().enumerate() {
        if f.name.to_lowercase().contains("foot") {
            zmin = zmin.min(dynamics::frame_placement(model, &d, k)?.trans.z);
        }
    }
    if zmin.is_finite() {
        let height_index = match model.bodies.first().map(|b| b.joint) {
            Some(Joint::FreeFlyer) | Some(Joint::FreeFlyerBryant) => Some(2),
            Some(Joint::Planar) => Some(1),
            _ => None,
        };
        if let Some(k) = height_index {
            q[k] -= zmin;
        }
    }
    Ok(q)
}

fn joint_name(j: &strider_firmware::model::Joint<f64>) -> String {
    use strider_firmware::model::Joint;
    match j {
        Joint::RevoluteX => "revolute x".into(),
        Joint::RevoluteY => "revolute y".into(),
        Joint::RevoluteZ => "revolute z".into(),
        Joint::Revolute { axis } => format!("revolute ({:.2},{:.2},{:.2})", axis.x, axis.y, axis.z),
        Joint::Prismatic { .. } => "prismatic".into(),
        Joint::Universal { .. } => "universal".into(),
        Joint::Spherical => "spherical".into(),
        Joint::Planar => "planar x-z-pitch".into(),
        Joint::FreeFlyer => "free-flyer quat".into(),
        Joint::FreeFlyerBryant => "free-flyer Bryant".into(),
    }
}

/// Joint torques and point-contact forces that hold a floating-base robot still
/// at `q` with `contacts` on the ground: the base rows of `g(q) = Sᵀ τ + Jᵀ λ`
/// fix `λ` (the minimum-norm solution), the joint rows give `τ`. Returns the
/// full-size `τ` (zero on the base) and `λ`.
pub fn standing_torques(model: &RobotModel, contacts: &[Contact], q: &[f64]) -> anyhow::Result<(Vec<f64>, Vec<f64>)> {
    use strider_firmware::dynamics::linalg::spd_inverse;
    let nv = model.nv();
    let nb = match model.bodies.first().map(|b| b.joint) {
        Some(strider_firmware::model::Joint::FreeFlyer) | Some(strider_firmware::model::Joint::FreeFlyerBryant) => 6,
        Some(strider_firmware::model::Joint::Planar) => 3,
        _ => bail!("the robot has no floating base"),
    };
    let mut d: Box<Data<f64, { robots::NB }, { robots::NV }>> = Box::default();
    let mut cd: Box<dynamics::ContactData<f64, 24, { robots::NV }>> = Box::default();
    dynamics::forward_kinematics(model, &mut d, q, None, None)?;
    dynamics::compute_joint_jacobians(model, &mut d);
    let k = dynamics::contact::contact_jacobian(model, &d, &mut cd, contacts)?;
    dynamics::generalized_gravity(model, &mut d, q)?;
    // A = J_baseᵀ (nb × k); λ = Aᵀ (A Aᵀ)⁻¹ g_base
    let mut aat = [[0.0; 6]; 6];
    for r in 0..nb {
        for c in 0..nb {
            aat[r][c] = (0..k).map(|i| cd.j[i][r] * cd.j[i][c]).sum();
        }
    }
    let mut inv = [[0.0; 6]; 6];
    spd_inverse(&aat, nb, &mut inv).map_err(|e| anyhow::anyhow!("contacts cannot hold the base: {e}"))?;
    let y: Vec<f64> = (0..nb).map(|r| (0..nb).map(|c| inv[r][c] * d.g[c]).sum()).collect();
    let lambda: Vec<f64> = (0..k).map(|i| (0..nb).map(|r| cd.j[i][r] * y[r]).sum()).collect();
    let mut tau = vec![0.0; nv];
    for (c, t) in tau.iter_mut().enumerate().skip(nb) {
        *t = d.g[c] - (0..k).map(|i| cd.j[i][c] * lambda[i]).sum::<f64>();
    }
    Ok((tau, lambda))
}

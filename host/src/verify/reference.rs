//! The Pinocchio reference files (`../shared/reference/*_reference.json`): their
//! format, a loader, and a model built from their `model` section.

use serde::Deserialize;
use std::path::Path;
use strider_firmware::model::{Joint, Model, ModelError};
use strider_firmware::spatial::{Inertia, Mat3, Se3, Vec3};

/// A reference file: the model description and the sampled states.
#[derive(Debug, Clone, Deserialize)]
pub struct ReferenceFile {
    /// Which program made the file.
    #[serde(default)]
    pub generator: serde_json::Value,
    /// The layouts, in words.
    #[serde(default)]
    pub conventions: serde_json::Value,
    /// The model as Pinocchio built it.
    pub model: RefModel,
    /// Random states with every quantity Pinocchio computed for them.
    pub states: Vec<RefState>,
}

/// The `model` section.
#[derive(Debug, Clone, Deserialize)]
pub struct RefModel {
    /// Robot name.
    pub name: String,
    /// Configuration dimension.
    pub nq: usize,
    /// Velocity dimension.
    pub nv: usize,
    /// Total mass (kg).
    pub total_mass: f64,
    /// Joint names in Pinocchio's order (without the universe).
    pub joint_order: Vec<String>,
    /// The frames used as feet.
    pub contact_frames: Vec<String>,
    /// `point3d` or `6d`.
    pub contact_kind: String,
    /// One entry per joint.
    pub joints: Vec<RefJoint>,
    /// Pinocchio's `model.armature` in its `v` order (kg·m²; zero on the
    /// free-flyer's rows), where the file was made with one; empty: none.
    #[serde(default)]
    pub armature: Vec<f64>,
}

/// A placement in the reference files.
#[derive(Debug, Clone, Deserialize)]
pub struct RefPlacement {
    /// Rotation matrix, by rows.
    pub rotation: [[f64; 3]; 3],
    /// Translation (m).
    pub translation: [f64; 3],
}

/// A body inertia in the reference files.
#[derive(Debug, Clone, Deserialize)]
pub struct RefInertia {
    /// Mass (kg).
    pub mass: f64,
    /// Centre of mass in the joint frame (m).
    pub com_in_joint_frame: [f64; 3],
    /// Rotational inertia about the centre of mass (kg·m²).
    pub rotational_inertia_about_com: [[f64; 3]; 3],
}

/// One joint of the reference model.
#[derive(Debug, Clone, Deserialize)]
pub struct RefJoint {
    /// 1-based Pinocchio joint index.
    pub index: usize,
    /// Joint name.
    pub name: String,
    /// Pinocchio type name (`JointModelFreeFlyer`, `JointModelRX`, …).
    #[serde(rename = "type")]
    pub kind: String,
    /// Parent joint index (0 = universe).
    pub parent: usize,
    /// First index in q.
    pub idx_q: usize,
    /// Configuration size.
    pub nq: usize,
    /// First index in v.
    pub idx_v: usize,
    /// Velocity size.
    pub nv: usize,
    /// Joint placement in the parent joint frame.
    pub placement_in_parent: RefPlacement,
    /// Body inertia (fixed children merged).
    pub body_inertia: RefInertia,
    /// Revolute axis, where it has one.
    #[serde(default)]
    pub axis: Option<[f64; 3]>,
    /// Lower position limits.
    #[serde(default)]
    pub lower_position_limit: Vec<f64>,
    /// Upper position limits.
    #[serde(default)]
    pub upper_position_limit: Vec<f64>,
    /// Effort limits.
    #[serde(default)]
    pub effort_limit: Vec<f64>,
    /// Velocity limits.
    #[serde(default)]
    pub velocity_limit: Vec<f64>,
}

/// The contact quantities of one state.
#[derive(Debug, Clone, Deserialize)]
pub struct RefContact {
    /// Stacked contact jacobian (rows × nv).
    pub jacobian: Vec<Vec<f64>>,
    /// Drift `J̇ v`.
    pub drift: Vec<f64>,
    /// Constrained accelerations.
    pub ddq: Vec<f64>,
    /// Contact forces.
    pub forces: Vec<f64>,
    /// Velocity after the inelastic impact.
    pub impulse_v_after: Vec<f64>,
    /// Impulses.
    pub impulses: Vec<f64>,
}

/// One sampled state and everything computed at it.
#[derive(Debug, Clone, Deserialize)]
#[allow(missing_docs)]
pub struct RefState {
    pub q: Vec<f64>,
    pub v: Vec<f64>,
    pub tau: Vec<f64>,
    pub ddq_aba: Vec<f64>,
    pub a: Vec<f64>,
    pub tau_rnea: Vec<f64>,
    pub mass_matrix: Vec<Vec<f64>>,
    /// `M(q)⁻¹` (`pin.computeMinverse`), where the file has it.
    #[serde(default)]
    pub minv: Option<Vec<Vec<f64>>>,
    pub nonlinear_effects: Vec<f64>,
    pub generalized_gravity: Vec<f64>,
    pub com: Vec<f64>,
    pub com_velocity: Vec<f64>,
    pub com_acceleration: Vec<f64>,
    pub centroidal_momentum: Vec<f64>,
    pub centroidal_momentum_rate: Vec<f64>,
    pub zmp_flat_ground: Vec<f64>,
    pub contact: Option<RefContact>,
    pub integrate_dt: Option<f64>,
    pub q_next: Option<Vec<f64>>,
}

impl ReferenceFile {
    /// Read and parse a reference file.
    pub fn load(path: &Path) -> anyhow::Result<Self> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| anyhow::anyhow!("cannot read reference file {}: {e}", path.display()))?;
        let r: ReferenceFile = serde_json::from_str(&text)
            .map_err(|e| anyhow::anyhow!("reference file {} is malformed: {e}", path.display()))?;
        r.check()?;
        Ok(r)
    }

    /// Check the sizes of every state against the model's nq and nv.
    pub fn check(&self) -> anyhow::Result<()> {
        let (nq, nv) = (self.model.nq, self.model.nv);
        for (k, s) in self.states.iter().enumerate() {
            let bad = |what: &str, n: usize, want: usize| -> anyhow::Result<()> {
                if n != want {
                    anyhow::bail!("reference state {k}: `{what}` has length {n}, expected {want}");
                }
                Ok(())
            };
            bad("q", s.q.len(), nq)?;
            bad("v", s.v.len(), nv)?;
            bad("tau", s.tau.len(), nv)?;
            bad("ddq_aba", s.ddq_aba.len(), nv)?;
            bad("a", s.a.len(), nv)?;
            bad("tau_rnea", s.tau_rnea.len(), nv)?;
            bad("mass_matrix", s.mass_matrix.len(), nv)?;
            for r in &s.mass_matrix {
                bad("mass_matrix row", r.len(), nv)?;
            }
            if let Some(q1) = &s.q_next {
                bad("q_next", q1.len(), nq)?;
            }
        }
        Ok(())
    }
}

fn se3(p: &RefPlacement) -> Se3<f64> {
    Se3::new(Mat3::from_rows(p.rotation), Vec3::from_array(p.translation))
}

/// Build a model from the reference file's own `model` section (joints,
/// placements and merged inertias as Pinocchio had them). It has no frames:
/// contacts need the URDF.
pub fn model_from_reference<const NB: usize, const NV: usize>(m: &RefModel) -> anyhow::Result<Model<f64, NB, NV>> {
    let mut model = Model::new(&m.name).map_err(|e| anyhow::anyhow!("{e}"))?;
    for j in &m.joints {
        let joint = match j.kind.as_str() {
            "JointModelFreeFlyer" => Joint::FreeFlyer,
            "JointModelRX" => Joint::RevoluteX,
            "JointModelRY" => Joint::RevoluteY,
            "JointModelRZ" => Joint::RevoluteZ,
            "JointModelRevoluteUnaligned" => Joint::Revolute {
                axis: Vec3::from_array(j.axis.ok_or_else(|| anyhow::anyhow!("joint {} has no axis", j.name))?),
            },
            other => anyhow::bail!("joint {}: unsupported reference joint type {other}", j.name),
        };
        let parent = if j.parent == 0 { None } else { Some(j.parent - 1) };
        let bi = &j.body_inertia;
        let inertia = Inertia::new(
            bi.mass,
            Vec3::from_array(bi.com_in_joint_frame),
            Mat3::from_rows(bi.rotational_inertia_about_com),
        );
        let idx = model
            .add_body(&j.name, parent, joint, se3(&j.placement_in_parent), inertia)
            .map_err(|e: ModelError| anyhow::anyhow!("joint {}: {e}", j.name))?;
        model
            .set_limits(idx, &j.lower_position_limit, &j.upper_position_limit, &j.effort_limit, &j.velocity_limit)
            .map_err(|e| anyhow::anyhow!("{e}"))?;
    }
    apply_armature(&mut model, m)?;
    Ok(model)
}

/// Give `model` the armature of `m` (`model.armature`, Pinocchio's `v`
/// order), joint by joint through the joints' names; a file without one
/// leaves the model as it is.
pub fn apply_armature<const NB: usize, const NV: usize>(model: &mut Model<f64, NB, NV>, m: &RefModel) -> anyhow::Result<()> {
    let arm = &m.armature;
    if arm.is_empty() {
        return Ok(());
    }
    if arm.len() != m.nv {
        anyhow::bail!("model.armature has {} entries, the reference's nv is {}", arm.len(), m.nv);
    }
    for j in &m.joints {
        let b = model.body_index(&j.name).ok_or_else(|| anyhow::anyhow!("reference joint `{}` has no joint of that name in the model", j.name))?;
        let a = arm.get(j.idx_v..j.idx_v + j.nv).ok_or_else(|| anyhow::anyhow!("joint `{}`: its rows are past model.armature", j.name))?;
        model.set_armature(b, a).map_err(|e| anyhow::anyhow!("joint `{}`: {e}", j.name))?;
    }
    Ok(())
}

//! `strider dynamics verify`: every quantity of a Pinocchio reference file,
//! recomputed by Strider's dynamics on a model of the same robot and compared.

pub mod reference;

use anyhow::{anyhow, bail, Context};
use reference::{RefState, ReferenceFile};
use serde::Serialize;
use strider_firmware::dynamics::{
    self, center_of_mass, centroidal_momentum_rate, compute_joint_jacobians, constrained_dynamics, crba,
    forward_kinematics, generalized_gravity, impulse_dynamics, nonlinear_effects, rnea, Contact, ContactData,
    ContactKind,
};
use strider_firmware::model::{Data, Model};
use strider_firmware::stability::centre_of_pressure_point;

/// The largest error of one quantity over all states.
#[derive(Debug, Clone, Serialize)]
pub struct QuantityError {
    /// The quantity's name (`aba`, `rnea`, `mass_matrix`, …).
    pub quantity: String,
    /// Largest absolute difference over all entries and states.
    pub max_abs: f64,
    /// Largest relative difference `‖Δ‖∞ / max(‖ref‖∞, 1)` over all states.
    pub max_rel: f64,
    /// Number of states compared.
    pub states: usize,
    /// Whether `max_rel` is within the tolerance.
    pub pass: bool,
}

/// The result of verifying a model against a reference file.
#[derive(Debug, Clone, Serialize)]
pub struct VerifyReport {
    /// The robot's name.
    pub robot: String,
    /// The tolerance on the relative error.
    pub tolerance: f64,
    /// One entry per quantity.
    pub quantities: Vec<QuantityError>,
    /// Whether every quantity passed.
    pub pass: bool,
}

/// Maps coordinates of the reference's joint order onto the model's.
struct IndexMap {
    q: Vec<usize>,
    v: Vec<usize>,
}

impl IndexMap {
    fn new<const NB: usize, const NV: usize>(model: &Model<f64, NB, NV>, rf: &ReferenceFile) -> anyhow::Result<Self> {
        let m = &rf.model;
        if m.nq != model.nq() || m.nv != model.nv() {
            bail!(
                "model has nq={} nv={}, reference {} has nq={} nv={}",
                model.nq(),
                model.nv(),
                m.name,
                m.nq,
                m.nv
            );
        }
        let mut q = vec![usize::MAX; m.nq];
        let mut v = vec![usize::MAX; m.nv];
        for j in &m.joints {
            let b = model
                .body_index(&j.name)
                .ok_or_else(|| anyhow!("reference joint `{}` has no joint of that name in the model", j.name))?;
            let body = &model.bodies[b];
            if body.nq() != j.nq || body.nv() != j.nv {
                bail!("joint `{}`: model nq/nv {}/{} but reference {}/{}", j.name, body.nq(), body.nv(), j.nq, j.nv);
            }
            for k in 0..j.nq {
                q[j.idx_q + k] = body.idx_q + k;
            }
            for k in 0..j.nv {
                v[j.idx_v + k] = body.idx_v + k;
            }
        }
        if q.contains(&usize::MAX) || v.contains(&usize::MAX) {
            bail!("reference joints do not cover every coordinate");
        }
        Ok(IndexMap { q, v })
    }
    fn to_model_q(&self, x: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; x.len()];
        for (r, &m) in self.q.iter().enumerate() {
            out[m] = x[r];
        }
        out
    }
    fn to_model_v(&self, x: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; x.len()];
        for (r, &m) in self.v.iter().enumerate() {
            out[m] = x[r];
        }
        out
    }
    fn from_model_v(&self, x: &[f64]) -> Vec<f64> {
        self.v.iter().map(|&m| x[m]).collect()
    }
    fn from_model_q(&self, x: &[f64]) -> Vec<f64> {
        self.q.iter().map(|&m| x[m]).collect()
    }
}

#[derive(Default)]
struct Acc {
    max_abs: f64,
    max_rel: f64,
    states: usize,
}

impl Acc {
    fn add(&mut self, got: &[f64], want: &[f64]) {
        let mut abs = 0.0f64;
        let mut scale = 0.0f64;
        if got.len() != want.len() {
            abs = f64::INFINITY;
        }
        for (g, w) in got.iter().zip(want) {
            let d = (g - w).abs();
            abs = if d.is_nan() { f64::INFINITY } else { abs.max(d) };
            scale = scale.max(w.abs());
        }
        self.max_abs = self.max_abs.max(abs);
        self.max_rel = self.max_rel.max(abs / scale.max(1.0));
        self.states += 1;
    }
}

/// Give `model` the armature of `rf` ([`reference::apply_armature`]).
pub fn apply_armature<const NB: usize, const NV: usize>(model: &mut Model<f64, NB, NV>, rf: &ReferenceFile) -> anyhow::Result<()> {
    reference::apply_armature(model, &rf.model)
}

/// Verify `model` against every quantity that `rf` holds. The model's joints
/// are matched to the reference's by name; contacts use the frames named in
/// the reference (`contact_frames`), which the model must have.
pub fn verify<const NB: usize, const NV: usize>(
    model: &Model<f64, NB, NV>,
    rf: &ReferenceFile,
    tolerance: f64,
) -> anyhow::Result<VerifyReport> {
    let map = IndexMap::new(model, rf)?;
    let kind = match rf.model.contact_kind.as_str() {
        "point3d" => ContactKind::Point,
        "6d" => ContactKind::Flat,
        other => bail!("unknown contact_kind `{other}` (expected point3d or 6d)"),
    };
    let mut contacts = Vec::new();
    for name in &rf.model.contact_frames {
        let frame = model.frame_index(name).ok_or_else(|| anyhow!("contact frame `{name}` is not a frame of the model"))?;
        contacts.push(Contact { frame, kind });
    }
    let names = [
        "aba",
        "rnea",
        "mass_matrix",
        "nonlinear_effects",
        "generalized_gravity",
        "com",
        "com_velocity",
        "com_acceleration",
        "centroidal_momentum",
        "centroidal_momentum_rate",
        "zmp_flat_ground",
        "contact_jacobian",
        "contact_drift",
        "contact_ddq",
        "contact_forces",
        "impulse_v_after",
        "impulses",
        "integrate",
        "total_mass",
        "minv",
    ];
    let mut accs: Vec<Acc> = names.iter().map(|_| Acc::default()).collect();
    let mut data: Box<Data<f64, NB, NV>> = Box::default();
    let mut cd: Box<ContactData<f64, 24, NV>> = Box::default();
    for (k, s) in rf.states.iter().enumerate() {
        verify_state(model, &map, &contacts, s, &mut data, &mut cd, &mut accs)
            .with_context(|| format!("reference state {k}"))?;
    }
    accs[18].add(&[model.total_mass()], &[rf.model.total_mass]);
    let quantities: Vec<QuantityError> = names
        .iter()
        .zip(accs)
        .filter(|(_, a)| a.states > 0)
        .map(|(n, a)| QuantityError {
            quantity: n.to_string(),
            max_abs: a.max_abs,
            max_rel: a.max_rel,
            states: a.states,
            pass: a.max_rel <= tolerance,
        })
        .collect();
    let pass = quantities.iter().all(|q| q.pass);
    Ok(VerifyReport { robot: rf.model.name.clone(), tolerance, quantities, pass })
}

fn verify_state<const NB: usize, const NV: usize>(
    model: &Model<f64, NB, NV>,
    map: &IndexMap,
    contacts: &[Contact],
    s: &RefState,
    data: &mut Data<f64, NB, NV>,
    cd: &mut ContactData<f64, 24, NV>,
    accs: &mut [Acc],
) -> anyhow::Result<()> {
    let nv = model.nv();
    let q = map.to_model_q(&s.q);
    let v = map.to_model_v(&s.v);
    let tau = map.to_model_v(&s.tau);
    let a = map.to_model_v(&s.a);
    let e = |e: strider_firmware::model::ModelError| anyhow!("{e}");

    dynamics::aba(model, data, &q, &v, &tau).map_err(e)?;
    accs[0].add(&map.from_model_v(&data.ddq[..nv]), &s.ddq_aba);
    rnea(model, data, &q, Some(&v), Some(&a)).map_err(e)?;
    accs[1].add(&map.from_model_v(&data.tau[..nv]), &s.tau_rnea);
    crba(model, data, &q).map_err(e)?;
    for (r, row) in s.mass_matrix.iter().enumerate() {
        let mr = map.v[r];
        let got: Vec<f64> = (0..nv).map(|c| data.m[mr][map.v[c]]).collect();
        accs[2].add(&got, row);
    }
    nonlinear_effects(model, data, &q, &v).map_err(e)?;
    accs[3].add(&map.from_model_v(&data.nle[..nv]), &s.nonlinear_effects);
    generalized_gravity(model, data, &q).map_err(e)?;
    accs[4].add(&map.from_model_v(&data.g[..nv]), &s.generalized_gravity);

    forward_kinematics(model, data, &q, Some(&v), Some(&a)).map_err(e)?;
    center_of_mass(model, data).map_err(e)?;
    accs[5].add(&data.com.to_array(), &s.com);
    accs[6].add(&data.vcom.to_array(), &s.com_velocity);
    accs[7].add(&data.acom.to_array(), &s.com_acceleration);
    centroidal_momentum_rate(model, data).map_err(e)?;
    accs[8].add(&data.hg.to_array(), &s.centroidal_momentum);
    accs[9].add(&data.dhg.to_array(), &s.centroidal_momentum_rate);
    if let Some(z) = centre_of_pressure_point(data.com, &data.dhg, model.total_mass(), model.gravity, 0.0) {
        accs[10].add(&z.to_array(), &s.zmp_flat_ground);
    }

    if let Some(c) = &s.contact {
        constrained_dynamics(model, data, cd, contacts, &q, &v, &tau).map_err(e)?;
        for (r, row) in c.jacobian.iter().enumerate() {
            let got: Vec<f64> = map.from_model_v(&cd.j[r][..nv]);
            accs[11].add(&got, row);
        }
        accs[12].add(&cd.drift[..cd.rows], &c.drift);
        accs[13].add(&map.from_model_v(&cd.ddq[..nv]), &c.ddq);
        accs[14].add(&cd.lambda[..cd.rows], &c.forces);
        impulse_dynamics(model, data, cd, contacts, &q, &v).map_err(e)?;
        accs[15].add(&map.from_model_v(&cd.v_after[..nv]), &c.impulse_v_after);
        accs[16].add(&cd.lambda[..cd.rows], &c.impulses);
    }
    if let (Some(dt), Some(q1)) = (s.integrate_dt, &s.q_next) {
        let mut out = vec![0.0; model.nq()];
        model.integrate(&q, &v, dt, &mut out).map_err(e)?;
        accs[17].add(&map.from_model_q(&out), q1);
    }
    if let Some(mi) = &s.minv {
        dynamics::minv(model, data, &q).map_err(e)?;
        for (r, row) in mi.iter().enumerate() {
            let mr = map.v.get(r).copied().ok_or_else(|| anyhow!("minv has more rows than nv"))?;
            let got: Vec<f64> = (0..nv).map(|c| data.minv[mr][map.v[c]]).collect();
            accs[19].add(&got, row);
        }
    }
    let _ = compute_joint_jacobians::<f64, NB, NV>;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The dynamics (everything but contacts, which need the URDF's frames) on
    /// the model rebuilt from the reference file's own description.
    #[test]
    fn reference_model_section_matches_pinocchio() {
        let Ok(dir) = std::env::var("STRIDER_REFERENCE_DIR") else {
            eprintln!("skipped: STRIDER_REFERENCE_DIR is not set");
            return;
        };
        for name in ["solo12", "bolt"] {
            let path = std::path::Path::new(&dir).join(format!("{name}_reference.json"));
            let mut rf = ReferenceFile::load(&path).unwrap();
            let model = reference::model_from_reference::<24, 32>(&rf.model).unwrap();
            rf.model.contact_frames.clear();
            for s in rf.states.iter_mut() {
                s.contact = None;
            }
            let rep = verify(&model, &rf, 1e-9).unwrap();
            for q in &rep.quantities {
                eprintln!("{name} {:<26} abs {:.3e} rel {:.3e}", q.quantity, q.max_abs, q.max_rel);
            }
            assert!(rep.pass, "{name}: {rep:#?}");
        }
    }
}

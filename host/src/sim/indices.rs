//! The stability indices of a simulated trajectory, sample by sample, from
//! the firmware's `stability` module: the CoM and its ground projection
//! (GCoM), the support polygon of the feet in contact and the static
//! stability margin, the ZMP from the contact forces, and for a quadruped
//! the angular-momentum index S_H (eq. 16) and its minimum over the run
//! (eq. 17); for flat feet the foot-rotation indicator FRI (eq. 14) and the
//! postural index J_s1 (eq. 15: its integrand and its running integral).
//! The FRI is defined for feet in flat contact only: for point feet (a
//! quadruped's leg tips) it and J_s1 are `None` (empty CSV cells, JSON null).

use super::contact_mode::ContactState;
use super::trajectory::Trajectory;
use serde::Serialize;
use strider_firmware::dynamics::{center_of_mass, centroidal_momentum, forward_kinematics, ContactKind};
use strider_firmware::model::{Data, Model};
use strider_firmware::spatial::{Force, Vec3};
use strider_firmware::stability::fri::{foot_load, fri_from_foot_loads, FootLoad};
use strider_firmware::stability::js1::js1_integrand;
use strider_firmware::stability::s_h::{s_h, Leg, ShParams, SupportLeg};
use strider_firmware::stability::support_polygon::{static_stability_margin, SupportPolygon};
use strider_firmware::stability::zmp::{zmp_from_point_forces, zmp_from_wrench};

/// The indices at one sample (NaN where an index is undefined: no support, no
/// vertical force, fewer than two legs for S_H).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct IndexSample {
    /// Time (s).
    pub t: f64,
    /// Centre of mass (world, m).
    pub com: [f64; 3],
    /// Ground-projected CoM (world x, y; m).
    pub gcom: [f64; 2],
    /// Zero-moment point on the ground (world x, y; m) from the contact forces.
    pub zmp: [f64; 2],
    /// Static stability margin: signed distance of the GCoM to the support
    /// polygon's boundary (m, positive inside).
    pub static_margin: f64,
    /// The support polygon's vertices (world x, y; m), counter-clockwise.
    pub support_polygon: Vec<[f64; 2]>,
    /// S_H (kg·m²/s), quadrupeds only.
    pub s_h: f64,
    /// Total normal (vertical) contact force (N).
    pub total_fz: f64,
    /// The foot-rotation indicator FRI (eq. 14) on the ground (world x, y;
    /// m); `None` for point feet, without a flat foot on the ground, or when
    /// the feet are not pressed onto it.
    pub fri: Option<[f64; 2]>,
    /// The integrand of J_s1 (eq. 15): `|GCoM − FRI|²` in the ground plane
    /// (m²); `None` where the FRI is.
    pub js1_integrand: Option<f64>,
    /// J_s1 (eq. 15) so far: the trapezoidal integral of the integrand from
    /// the start to this sample over the intervals where it is defined at
    /// both ends (m²·s); `None` before the first defined integrand.
    pub js1: Option<f64>,
}

/// The indices of a whole trajectory.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Indices {
    /// One entry per trajectory sample.
    pub samples: Vec<IndexSample>,
    /// The gait index: min of S_H over the run (eq. 17), and when (s).
    pub s_h_min: Option<(f64, f64)>,
    /// The smallest static margin over the run (m).
    pub static_margin_min: Option<f64>,
    /// J_s1 (eq. 15) over the run (m²·s); `None` for point feet.
    pub js1: Option<f64>,
}

/// Which quadruped leg a foot is, from its name (`FL`/`LF`, `FR`/`RF`,
/// `HL`/`LH`/`RL`/`BL`, `HR`/`RH`/`RR`/`BR` prefixes, any case).
pub fn quadruped_leg(name: &str) -> Option<Leg> {
    let n = name.to_ascii_uppercase();
    let p = n.get(..2)?;
    match p {
        "FL" | "LF" => Some(Leg::LeftFront),
        "FR" | "RF" => Some(Leg::RightFront),
        "HL" | "LH" | "RL" | "BL" => Some(Leg::LeftHind),
        "HR" | "RH" | "RR" | "BR" => Some(Leg::RightHind),
        _ => None,
    }
}

/// The FRI (eq. 14) of the feet in contact in `contacts` (world x, y; m) on
/// the plane `z = ground`, from the contact forces and moments of the sample
/// (world axes, about each foot frame's origin) and the motion of the feet in
/// `data` (forward kinematics with the sample's `q`, `v` and `ddq`). Each body
/// that carries a foot frame (`bodies`, one per foot) is one foot of eq. 14.
/// `None` without a foot on the ground or when the feet are not pressed
/// onto it.
pub fn fri_of_contacts<const NB: usize, const NV: usize>(
    model: &Model<f64, NB, NV>,
    data: &Data<f64, NB, NV>,
    bodies: &[usize],
    contacts: &[ContactState],
    ground: f64,
) -> Option<[f64; 2]> {
    let mut feet: Vec<(usize, Force<f64>)> = Vec::new();
    for (c, &body) in contacts.iter().zip(bodies) {
        if !c.in_contact() {
            continue;
        }
        let (p, f, m) = (Vec3::from_array(c.position), Vec3::from_array(c.force), Vec3::from_array(c.moment));
        // the ground's wrench about the world origin
        let w = Force::new(f, m + p.cross(f));
        match feet.iter_mut().find(|(b, _)| *b == body) {
            Some((_, acc)) => *acc += w,
            None => feet.push((body, w)),
        }
    }
    let loads: Vec<FootLoad<f64>> = feet.iter().map(|(b, w)| foot_load(model, data, *b, w)).collect::<Result<_, _>>().ok()?;
    fri_from_foot_loads(&loads, model.gravity, ground).ok().map(|p| [p.x, p.y])
}

/// Compute the indices of `traj` for `model` (level ground at `ground`);
/// S_H with the swing tip speed `v_tip_max` (m/s) and travel direction +x;
/// the FRI and J_s1 when every foot is flat (`kinds`: the contact kind of
/// each foot of `traj.feet`).
pub fn indices<const NB: usize, const NV: usize>(
    model: &Model<f64, NB, NV>,
    traj: &Trajectory,
    kinds: &[ContactKind],
    ground: f64,
    v_tip_max: f64,
) -> Indices {
    let mut data: Box<Data<f64, NB, NV>> = Box::default();
    let flat = !kinds.is_empty() && kinds.len() == traj.feet.len() && kinds.iter().all(|k| *k == ContactKind::Flat);
    let bodies: Option<Vec<usize>> =
        traj.feet.iter().map(|f| model.frame_index(f).and_then(|i| model.frames.get(i)).map(|fr| fr.body)).collect();
    let fri_bodies = if flat { bodies } else { None };
    let mut js1_run: Option<f64> = None;
    let mut last_integrand: Option<(f64, f64)> = None;
    let legs: Vec<Option<Leg>> = traj.feet.iter().map(|f| quadruped_leg(f)).collect();
    let quadruped = traj.feet.len() == 4 && legs.iter().all(|l| l.is_some());
    let params = ShParams::for_model(model, Vec3::new(1.0, 0.0, 0.0), v_tip_max);
    let mut out = Vec::new();
    for s in &traj.samples {
        let mut q = s.q.clone();
        let _ = model.normalize(&mut q);
        let ddq = (s.ddq.len() == s.v.len()).then_some(s.ddq.as_slice());
        let ok = forward_kinematics(model, &mut data, &q, Some(&s.v), ddq).is_ok()
            && center_of_mass(model, &mut data).is_ok()
            && centroidal_momentum(model, &mut data).is_ok();
        let nan = f64::NAN;
        let com = if ok { data.com.to_array() } else { [nan; 3] };
        let on: Vec<&ContactState> = s.contacts.iter().filter(|c| c.in_contact()).collect();
        let pts: Vec<Vec3<f64>> = on.iter().map(|c| Vec3::from_array(c.position)).collect();
        let fs: Vec<Vec3<f64>> = on.iter().map(|c| Vec3::from_array(c.force)).collect();
        let gcom = Vec3::new(com[0], com[1], ground);
        let zmp = if flat {
            // flat feet carry moments too: the centre of pressure of the net wrench
            let w = on.iter().fold(Force::zeros(), |w, c| {
                let (p, f) = (Vec3::from_array(c.position), Vec3::from_array(c.force));
                w + Force::new(f, Vec3::from_array(c.moment) + p.cross(f))
            });
            if on.is_empty() { None } else { zmp_from_wrench(&w, ground) }
        } else {
            zmp_from_point_forces(&pts, &fs, ground)
        };
        let zmp = zmp.map(|z| [z.x, z.y]).unwrap_or([nan; 2]);
        let margin = static_stability_margin(&pts, gcom).unwrap_or(nan);
        let poly = SupportPolygon::new(&pts)
            .map(|p| p.vertices().iter().map(|v| [v.point.x, v.point.y]).collect())
            .unwrap_or_default();
        let mut sh = nan;
        if quadruped && ok {
            let support: Vec<SupportLeg<f64>> = s
                .contacts
                .iter()
                .zip(&legs)
                .filter(|(c, _)| c.in_contact())
                .filter_map(|(c, l)| l.map(|leg| SupportLeg { leg, foot: Vec3::from_array(c.position) }))
                .collect();
            if let Ok(ix) = s_h(&support, data.com, &data.hg, &params) {
                sh = ix.value;
            }
        }
        let fri = match (&fri_bodies, ok) {
            (Some(b), true) => fri_of_contacts(model, &data, b, &s.contacts, ground),
            _ => None,
        };
        let integrand = fri.map(|f| js1_integrand(Vec3::new(com[0], com[1], ground), Vec3::new(f[0], f[1], ground)));
        if let Some(i1) = integrand {
            let add = match last_integrand {
                Some((t0, i0)) => 0.5 * (s.t - t0) * (i0 + i1),
                None => 0.0,
            };
            js1_run = Some(js1_run.unwrap_or(0.0) + add);
        }
        last_integrand = integrand.map(|i| (s.t, i));
        out.push(IndexSample {
            t: s.t,
            com,
            gcom: [com[0], com[1]],
            zmp,
            static_margin: margin,
            support_polygon: poly,
            s_h: sh,
            total_fz: s.contacts.iter().map(|c| c.force[2]).sum(),
            fri,
            js1_integrand: integrand,
            js1: js1_run,
        });
    }
    let s_h_min = out
        .iter()
        .filter(|x| x.s_h.is_finite())
        .map(|x| (x.s_h, x.t))
        .reduce(|a, b| if b.0 < a.0 { b } else { a });
    let static_margin_min = out.iter().map(|x| x.static_margin).filter(|m| m.is_finite()).reduce(f64::min);
    Indices { samples: out, s_h_min, static_margin_min, js1: js1_run }
}

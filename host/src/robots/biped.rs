//! The paper's planar five-link biped: a torso, two thighs and two shanks
//! walking in the sagittal (x-z) plane on point feet.
//!
//! # Structure
//!
//! | body | joint | parent | q |
//! |---|---|---|---|
//! | torso | `root_joint`, [`Joint::Planar`] (x, z, pitch) | world | 0, 1, 2 |
//! | left thigh | `left_hip`, [`Joint::RevoluteY`] | torso | 3 |
//! | left shank | `left_knee`, [`Joint::RevoluteY`] | left thigh | 4 |
//! | right thigh | `right_hip`, [`Joint::RevoluteY`] | torso | 5 |
//! | right shank | `right_knee`, [`Joint::RevoluteY`] | right thigh | 6 |
//!
//! nq = nv = 7; 4 actuated joints. The torso frame has its origin at the hip
//! joint, z up along the trunk; both hips sit at that origin (the model is
//! strictly planar: the lateral hip distance does not enter the sagittal
//! dynamics). A thigh frame has its origin at the hip and the knee at
//! `(0, 0, -THIGH_LENGTH)`; a shank frame its origin at the knee and the point
//! foot at `(0, 0, -SHANK_LENGTH)`. Frames: `torso`, `left_thigh`,
//! `left_shank`, `left_foot`, `right_thigh`, `right_shank`, `right_foot`.
//!
//! Signs: all three rotations are about +y. A positive torso pitch leans the
//! trunk forward (its z axis towards +x); a positive hip angle swings the leg
//! backward (hip extension); a positive knee angle bends the knee (flexion,
//! the shank swings back). All angles zero: upright, legs straight down.
//!
//! # Segment data
//!
//! For a body mass [`BODY_MASS`] = 70 kg and height [`BODY_HEIGHT`] = 1.75 m,
//! from D. A. Winter, *Biomechanics and Motor Control of Human Movement*,
//! 4th ed., Wiley 2009, Table 4.1 (segment mass / body mass, CoM position /
//! segment length from the proximal end, radius of gyration about the CoM /
//! segment length) and Fig. 4.1 (segment lengths as fractions of height, after
//! Drillis & Contini):
//!
//! | segment (Winter's row) | mass | CoM from proximal | k about CoM | length |
//! |---|---|---|---|---|
//! | torso = HAT, greater trochanter – glenohumeral joint | 0.678 M | 0.626 L | 0.496 L | 0.818 H − 0.530 H = 0.288 H |
//! | thigh, greater trochanter – femoral condyles | 0.100 M | 0.433 L | 0.323 L | 0.530 H − 0.285 H = 0.245 H |
//! | shank = "foot and leg", femoral condyles – medial malleolus | 0.061 M | 0.606 L | 0.416 L | 0.285 H − 0.039 H = 0.246 H |
//!
//! The masses add up to M (0.678 + 2 · 0.100 + 2 · 0.061 = 1). The shank
//! carries the foot's mass (Winter's "foot and leg" row, whose fractions refer
//! to the knee–ankle length 0.246 H); its kinematic length runs on to the sole
//! (knee height 0.285 H) so that the point foot touches the ground and the leg
//! is as long as the hip is high (0.530 H).
//!
//! Moments of inertia: Winter's radius of gyration gives the sagittal moment
//! `I_yy = m k²`. Not in the table, and not entering the planar dynamics (all
//! rotations are about y): the frontal moment is taken equal, `I_xx = I_yy`,
//! and the moment about the segment's long axis `I_zz = I_yy / 10` (estimates,
//! there only so that the 3-D inertia is valid).
//!
//! [`biped_scaled`] applies the same fractions to another height and mass
//! (the constants below are the 1.75 m / 70 kg values): the 70 cm, 18 kg
//! humanoid of the paper's Sect. 6 is the built-in name
//! `"biped(height=0.7,mass=18)"`.
//!
//! Joint limits, efforts and speeds are estimates for a human (hip 120°
//! flexion to 30° extension, knee 0° to 140° flexion, 250 N·m, 15 rad/s), not
//! from Winter.

use super::{RobotError, RobotModel, ROOT_JOINT};
use strider_firmware::model::Joint;
use strider_firmware::spatial::{Inertia, Mat3, Se3, Vec3};

/// Body mass M (kg) the segment data are scaled to.
pub const BODY_MASS: f64 = 70.0;
/// Body height H (m) the segment lengths are scaled to.
pub const BODY_HEIGHT: f64 = 1.75;

/// Torso (HAT) length, hip to shoulder (m): 0.288 H.
pub const TORSO_LENGTH: f64 = (0.818 - 0.530) * BODY_HEIGHT;
/// Thigh length, hip to knee (m): 0.245 H.
pub const THIGH_LENGTH: f64 = (0.530 - 0.285) * BODY_HEIGHT;
/// Shank length, knee to the point foot on the sole (m): 0.285 H.
pub const SHANK_LENGTH: f64 = 0.285 * BODY_HEIGHT;
/// The knee–ankle length that Winter's "foot and leg" fractions refer to (m): 0.246 H.
pub const SHANK_REFERENCE_LENGTH: f64 = (0.285 - 0.039) * BODY_HEIGHT;
/// Hip height with straight legs (m).
pub const LEG_LENGTH: f64 = THIGH_LENGTH + SHANK_LENGTH;

/// Torso (HAT) mass (kg): 0.678 M.
pub const TORSO_MASS: f64 = 0.678 * BODY_MASS;
/// Thigh mass (kg): 0.100 M.
pub const THIGH_MASS: f64 = 0.100 * BODY_MASS;
/// Shank mass, foot included (kg): 0.061 M.
pub const SHANK_MASS: f64 = 0.061 * BODY_MASS;

/// Torso CoM above the hip (m): 0.626 of its length.
pub const TORSO_COM: f64 = 0.626 * TORSO_LENGTH;
/// Thigh CoM below the hip (m): 0.433 of its length.
pub const THIGH_COM: f64 = 0.433 * THIGH_LENGTH;
/// Shank CoM below the knee (m): 0.606 of the knee–ankle length.
pub const SHANK_COM: f64 = 0.606 * SHANK_REFERENCE_LENGTH;

/// Torso radius of gyration about its CoM (m): 0.496 of its length.
pub const TORSO_GYRATION: f64 = 0.496 * TORSO_LENGTH;
/// Thigh radius of gyration about its CoM (m): 0.323 of its length.
pub const THIGH_GYRATION: f64 = 0.323 * THIGH_LENGTH;
/// Shank radius of gyration about its CoM (m): 0.416 of the knee–ankle length.
pub const SHANK_GYRATION: f64 = 0.416 * SHANK_REFERENCE_LENGTH;

/// Configuration dimension (x, z, pitch, 4 joints).
pub const NQ: usize = 7;
/// Knee flexion of [`standing_configuration`] (rad), away from the straight-knee singularity.
pub const STANDING_KNEE: f64 = 0.2;

const HIP_LOWER: f64 = -120.0 * core::f64::consts::PI / 180.0;
const HIP_UPPER: f64 = 30.0 * core::f64::consts::PI / 180.0;
const KNEE_LOWER: f64 = 0.0;
const KNEE_UPPER: f64 = 140.0 * core::f64::consts::PI / 180.0;
const EFFORT: f64 = 250.0;
const SPEED: f64 = 15.0;

fn segment(mass: f64, com_z: f64, gyration: f64) -> Inertia<f64> {
    let i = mass * gyration * gyration;
    Inertia::new(mass, Vec3::new(0.0, 0.0, com_z), Mat3::diag(Vec3::new(i, i, 0.1 * i)))
}

/// The five-link planar biped (see the module documentation): 1.75 m, 70 kg,
/// model name `"biped"`.
pub fn biped() -> Result<RobotModel, RobotError> {
    build("biped", BODY_HEIGHT, BODY_MASS)
}

/// The same biped with Winter's fractions applied to another body height
/// `height` (m) and mass `mass` (kg): every length scales with `height`, every
/// mass with `mass`, the moments of inertia with `mass · height²`; joint
/// limits, efforts and speeds stay those of [`biped`]. The model is named
/// `biped(height=H,mass=M)` (the name [`parse_builtin`] reads back).
/// `BadNumber` unless both are finite and positive.
pub fn biped_scaled(height: f64, mass: f64) -> Result<RobotModel, RobotError> {
    if !(height.is_finite() && height > 0.0 && mass.is_finite() && mass > 0.0) {
        return Err(RobotError::BadNumber {
            element: "built-in robot `biped`".into(),
            value: format!("height={height},mass={mass}"),
            expected: "a finite height > 0 (m) and mass > 0 (kg)",
        });
    }
    if height == BODY_HEIGHT && mass == BODY_MASS {
        return biped();
    }
    build(&format!("biped(height={height},mass={mass})"), height, mass)
}

/// A built-in name of the scaled biped, `"biped(height=H,mass=M)"` (H in m,
/// M in kg, either key may be left out for its default; spaces allowed):
/// `None` when `name` is not of this form, else the model or the error of
/// [`biped_scaled`] (`BadNumber` for a value that does not parse).
pub fn parse_builtin(name: &str) -> Option<Result<RobotModel, RobotError>> {
    let inner = name.trim().strip_prefix("biped(")?.strip_suffix(')')?;
    let bad = |v: &str| RobotError::BadNumber {
        element: format!("built-in robot `{name}`"),
        value: v.to_string(),
        expected: "`height=H` (m) or `mass=M` (kg), comma separated",
    };
    let (mut h, mut m) = (BODY_HEIGHT, BODY_MASS);
    for kv in inner.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let Some((k, v)) = kv.split_once('=') else { return Some(Err(bad(kv))) };
        let Ok(x) = v.trim().parse::<f64>() else { return Some(Err(bad(kv))) };
        match k.trim() {
            "height" => h = x,
            "mass" => m = x,
            _ => return Some(Err(bad(kv))),
        }
    }
    Some(biped_scaled(h, m))
}

/// The hip height with straight legs (m) of a biped of body height `height` (m): 0.530 H.
pub fn leg_length(height: f64) -> f64 {
    LEG_LENGTH * height / BODY_HEIGHT
}

fn build(name: &str, height: f64, mass: f64) -> Result<RobotModel, RobotError> {
    let (ls, ms) = (height / BODY_HEIGHT, mass / BODY_MASS);
    let err = |what: &str| {
        let what = what.to_string();
        move |e| RobotError::model(format!("biped: {what}"), e)
    };
    let mut m = RobotModel::new(name).map_err(err("model"))?;
    let torso = m
        .add_body(
            ROOT_JOINT,
            None,
            Joint::Planar,
            Se3::identity(),
            segment(TORSO_MASS * ms, TORSO_COM * ls, TORSO_GYRATION * ls),
        )
        .map_err(err(ROOT_JOINT))?;
    m.add_frame("torso", torso, Se3::identity()).map_err(err("torso"))?;
    for side in ["left", "right"] {
        let hip_name = format!("{side}_hip");
        let knee_name = format!("{side}_knee");
        let hip = m
            .add_body(
                &hip_name,
                Some(torso),
                Joint::RevoluteY,
                Se3::identity(),
                segment(THIGH_MASS * ms, -THIGH_COM * ls, THIGH_GYRATION * ls),
            )
            .map_err(err(&hip_name))?;
        m.set_limits(hip, &[HIP_LOWER], &[HIP_UPPER], &[EFFORT], &[SPEED]).map_err(err(&hip_name))?;
        m.add_frame(&format!("{side}_thigh"), hip, Se3::identity()).map_err(err(&hip_name))?;
        let knee = m
            .add_body(
                &knee_name,
                Some(hip),
                Joint::RevoluteY,
                Se3::translation(Vec3::new(0.0, 0.0, -THIGH_LENGTH * ls)),
                segment(SHANK_MASS * ms, -SHANK_COM * ls, SHANK_GYRATION * ls),
            )
            .map_err(err(&knee_name))?;
        m.set_limits(knee, &[KNEE_LOWER], &[KNEE_UPPER], &[EFFORT], &[SPEED]).map_err(err(&knee_name))?;
        m.add_frame(&format!("{side}_shank"), knee, Se3::identity()).map_err(err(&knee_name))?;
        m.add_frame(&format!("{side}_foot"), knee, Se3::translation(Vec3::new(0.0, 0.0, -SHANK_LENGTH * ls)))
            .map_err(err(&knee_name))?;
    }
    Ok(m)
}

/// The hip angle (rad) that puts the foot straight below the hip for a knee
/// flexion `knee`, and the hip height (m) it gives.
pub fn leg_below_hip(knee: f64) -> (f64, f64) {
    let (l1, l2) = (THIGH_LENGTH, SHANK_LENGTH);
    // foot x = -(l1 sin h + l2 sin(h + k)) = 0
    let hip = (-l2 * knee.sin()).atan2(l1 + l2 * knee.cos());
    let height = l1 * hip.cos() + l2 * (hip + knee).cos();
    (hip, height)
}

/// Standing on both feet, torso upright, both knees bent by
/// [`STANDING_KNEE`], each foot straight below the hip on the ground z = 0:
/// `q = [x = 0, z, pitch = 0, left hip, left knee, right hip, right knee]`.
pub fn standing_configuration() -> [f64; NQ] {
    let (hip, height) = leg_below_hip(STANDING_KNEE);
    [0.0, height, 0.0, hip, STANDING_KNEE, hip, STANDING_KNEE]
}

#[cfg(test)]
mod tests {
    use super::super::{check_inertias, RobotData};
    use super::*;
    use strider_firmware::dynamics::{forward_kinematics, frame_placement};

    #[test]
    fn dimensions_and_mass() {
        let m = biped().unwrap();
        assert_eq!((m.nq(), m.nv(), m.nbodies()), (7, 7, 5));
        assert!((m.total_mass() - BODY_MASS).abs() < 1e-12, "{}", m.total_mass());
        assert_eq!(m.bodies[0].joint, Joint::Planar);
        let order: Vec<&str> = m.bodies.iter().map(|b| b.name.as_str()).collect();
        assert_eq!(order, [ROOT_JOINT, "left_hip", "left_knee", "right_hip", "right_knee"]);
        assert!((LEG_LENGTH - 0.530 * BODY_HEIGHT).abs() < 1e-12);
        check_inertias(&m).unwrap();
        for f in ["left_foot", "right_foot", "torso"] {
            assert!(m.frame_index(f).is_some(), "{f}");
        }
    }

    #[test]
    fn winter_numbers() {
        // spot values for 70 kg, 1.75 m
        assert!((TORSO_MASS - 47.46).abs() < 1e-9);
        assert!((THIGH_MASS - 7.0).abs() < 1e-9);
        assert!((SHANK_MASS - 4.27).abs() < 1e-9);
        assert!((THIGH_LENGTH - 0.42875).abs() < 1e-12);
        assert!((SHANK_COM - 0.606 * 0.4305).abs() < 1e-12);
    }

    #[test]
    fn scaled_biped() {
        let m = biped_scaled(0.7, 18.0).unwrap();
        assert_eq!(m.name.as_str(), "biped(height=0.7,mass=18)");
        assert!((m.total_mass() - 18.0).abs() < 1e-12);
        check_inertias(&m).unwrap();
        let p = parse_builtin(" biped( height = 0.7, mass=18 ) ").unwrap().unwrap();
        assert_eq!(p.name, m.name);
        // lengths scale with the height: the straight leg reaches 0.530 H
        let mut d = Box::new(RobotData::new());
        let mut q = [0.0; NQ];
        q[1] = leg_length(0.7);
        forward_kinematics(&m, &mut d, &q, None, None).unwrap();
        let f = frame_placement(&m, &d, m.frame_index("right_foot").unwrap()).unwrap().trans;
        assert!(f.amax() < 1e-12, "{f:?}");
        // thigh moment of inertia about its CoM: 0.1·18 · (0.323 · 0.245 · 0.7)²
        let want = 1.8 * (0.323 * 0.245 * 0.7f64).powi(2);
        assert!((m.bodies[1].inertia.inertia_com.m[1][1] - want).abs() < 1e-12);
        assert_eq!(biped_scaled(BODY_HEIGHT, BODY_MASS).unwrap().name.as_str(), "biped");
        assert!(parse_builtin("biped").is_none());
        assert!(parse_builtin("biped(height=-1)").unwrap().is_err());
        assert!(parse_builtin("biped(size=1)").unwrap().unwrap_err().to_string().contains("size=1"));
        assert!(parse_builtin("biped(height=x)").unwrap().is_err());
    }

    #[test]
    fn standing_puts_feet_on_the_ground() {
        let m = biped().unwrap();
        let mut d = Box::new(RobotData::new());
        let q = standing_configuration();
        forward_kinematics(&m, &mut d, &q, None, None).unwrap();
        let hip = d.o_m_i[0].trans;
        for f in ["left_foot", "right_foot"] {
            let p = frame_placement(&m, &d, m.frame_index(f).unwrap()).unwrap().trans;
            assert!(p.z.abs() < 1e-9, "{f} at {p:?}");
            assert!((p.x - hip.x).abs() < 1e-9, "{f} not below the hip: {p:?}");
        }
        let b = &m.bodies[1];
        assert!(q[3] >= b.lower[0] && q[3] <= b.upper[0]);
        assert!(q[4] >= m.bodies[2].lower[0] && q[4] <= m.bodies[2].upper[0]);
        // straight legs: hip at the leg length
        let mut q0 = [0.0; NQ];
        q0[1] = LEG_LENGTH;
        forward_kinematics(&m, &mut d, &q0, None, None).unwrap();
        let p = frame_placement(&m, &d, m.frame_index("left_foot").unwrap()).unwrap().trans;
        assert!(p.amax() < 1e-12, "{p:?}");
    }
}

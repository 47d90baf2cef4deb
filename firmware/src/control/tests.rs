//! Unit tests of the control pieces that need no link: interpolation, the
//! gait clock, the contact-force solve, the base conversion, clamping.

use super::base::{bryant_base_from_quaternion, bryant_from_rotation};
use super::computed_torque::{computed_torque, placements_from_rnea};
use super::interpolate::Interpolator;
use super::phase::{Advance, GaitClock};
use super::reference::Reference;
use super::{quadruped, ControlConfig};
use crate::dynamics::{forward_kinematics, rnea};
use crate::model::Data;
use crate::spatial::Mat3;
use heapless::Vec;
use strider_shared::gait::{GaitTable, Interpolation, JointLimits, JointSample, Sample, TableHeader};
use strider_shared::MAX_JOINTS;

fn table(samples: &[(f32, f32, f32)], period: f32, repeats: bool) -> GaitTable {
    let lim = JointLimits { q_min: -10.0, q_max: 10.0, qd_max: 100.0, tau_max: 5.0 };
    let mut s = Vec::new();
    for &(t, q, qd) in samples {
        let mut joints = Vec::new();
        joints.push(JointSample { q, qd, tau_ff: 2.0 * t, gains: None }).unwrap();
        s.push(Sample { t, contacts: 1, joints }).unwrap();
    }
    let mut limits = Vec::new();
    limits.push(lim).unwrap();
    GaitTable {
        header: TableHeader {
            format_version: 1,
            schema_hash: 0,
            model_hash: 0,
            joint_names_hash: 0,
            joint_count: 1,
            foot_count: 1,
            sample_count: samples.len() as u16,
            period,
            repeats,
            interpolation: Interpolation::CubicHermite,
            limits,
        },
        samples: s,
    }
}

#[test]
fn hermite_reproduces_a_cubic_and_its_derivatives() {
    // q = t³ − t, sampled with exact slopes: Hermite is exact for a cubic
    let f = |t: f32| (t * t * t - t, 3.0 * t * t - 1.0, 6.0 * t);
    let knots: [f32; 4] = [0.0, 0.3, 0.5, 0.9];
    let samples: [(f32, f32, f32); 4] = knots.map(|t| (t, f(t).0, f(t).1));
    let t = table(&samples, 1.0, false);
    let mut it = Interpolator::new();
    let mut r = Reference::new();
    let g = [0.0; MAX_JOINTS];
    for k in 0..90 {
        let x = k as f32 * 0.01;
        assert!(it.sample(&t, x, &g, &g, &mut r));
        let (q, qd, qdd) = f(x);
        assert!((r.q[0] - q).abs() < 1e-5, "{x}: {} vs {q}", r.q[0]);
        assert!((r.qd[0] - qd).abs() < 1e-4, "{x}: {} vs {qd}", r.qd[0]);
        assert!((r.qdd[0] - qdd).abs() < 1e-3, "{x}: {} vs {qdd}", r.qdd[0]);
        assert!((r.tau_ff[0] - 2.0 * x).abs() < 1e-5, "linear tau_ff");
    }
    // past the end of a non-repeating table: the last sample, at rest
    assert!(it.sample(&t, 0.95, &g, &g, &mut r));
    assert_eq!((r.q[0], r.qd[0], r.qdd[0]), (f(0.9).0, 0.0, 0.0));
}

#[test]
fn periodic_table_wraps_in_phase() {
    // q = sin(2π t / T) sampled at 4 knots, T = 1: the wrap segment (0.75 → 1.0)
    // joins the last sample to the first of the next period
    let w = 2.0 * core::f32::consts::PI;
    let knots = [0.1f32, 0.35, 0.6, 0.85];
    let samples: [(f32, f32, f32); 4] = knots.map(|t| (t, libm::sinf(w * t), w * libm::cosf(w * t)));
    let t = table(&samples, 1.0, true);
    let mut it = Interpolator::new();
    let (mut a, mut b) = (Reference::new(), Reference::new());
    let g = [0.0; MAX_JOINTS];
    // continuity across the period end and before the first knot
    it.sample(&t, 0.999_9, &g, &g, &mut a);
    it.sample(&t, 0.0, &g, &g, &mut b);
    assert!((a.q[0] - b.q[0]).abs() < 1e-3 && (a.qd[0] - b.qd[0]).abs() < 0.05, "{:?} {:?}", a.q[0], b.q[0]);
    for k in 0..100 {
        let x = k as f32 * 0.01;
        it.sample(&t, x, &g, &g, &mut a);
        assert!((a.q[0] - libm::sinf(w * x)).abs() < 0.03, "{x}: {}", a.q[0]);
    }
    // the clock
    let mut c = GaitClock::new();
    let mut wraps = 0;
    for k in 1..=2500 {
        if c.advance(1000, 0.05, true) == Advance::Wrapped {
            wraps += 1;
            assert_eq!(k % 50, 0, "a 50-step period wraps every 50 steps, exactly");
        }
    }
    assert_eq!((wraps, c.cycles()), (50, 50));
    assert_eq!(c.phase(), 0.0);
    let mut c = GaitClock::new();
    assert_eq!(c.advance(600_000, 1.0, false), Advance::Within);
    assert_eq!(c.advance(600_000, 1.0, false), Advance::Ended);
    assert_eq!(c.phase(), 1.0);
}

fn standing() -> [f32; quadruped::NV] {
    let mut q = [0.0f32; quadruped::NV];
    q[2] = quadruped::STANDING_HEIGHT as f32;
    q[6..].copy_from_slice(&quadruped::standing_joint_angles());
    q
}

/// Two hip joints moving (rad/s): the velocity of the base-row tests.
fn hips_moving() -> [f32; quadruped::NV] {
    let mut v = [0.0f32; quadruped::NV];
    v[7] = 0.5;
    v[10] = -0.3;
    v
}

/// A held reference at `q`'s joints with hip 1 moved by `hip` rad.
fn held_reference(config: &ControlConfig, q: &[f32; quadruped::NV], contacts: u8, hip: f32) -> Reference {
    let mut r = Reference::hold(&[0.0; MAX_JOINTS], 12, &config.kp, &config.kd, contacts);
    r.q[..12].copy_from_slice(&q[6..]);
    r.q[1] += hip;
    r
}

/// `Jᵀ λ` of the contact forces `f` (all `nv` rows).
fn jt_lambda(model: &crate::model::Model<f32, { quadruped::NB }, { quadruped::NV }>, data: &Data<f32, { quadruped::NB }, { quadruped::NV }>, f: &super::contact_forces::ContactForces) -> [f32; quadruped::NV] {
    let mut out = [0.0f32; quadruped::NV];
    for (p, l) in f.iter() {
        crate::dynamics::jacobian::point_columns(model, data, p.body, p.point, |c, lin, _| out[c] += lin.dot(*l));
    }
    out
}

#[test]
fn computed_torque_respects_the_base_rows() {
    // M a + nle − Jᵀλ has (nearly) zero base rows: the contact forces carry the
    // base; with four feet the residual is the regularization's only (the
    // model part alone: no parallel joint PD)
    let model = quadruped::model::<f32>().unwrap();
    let mut config = ControlConfig::for_model(&model);
    config.ct_joint_pd = 0.0;
    // the level base: this test's large joint error (45 rad/s² on one hip)
    // with the contact-consistent base makes one of three feet pull, and the
    // forces are then a least-squares fit (tested below)
    config.ct_base = super::BaseAcceleration::Level;
    let mut data = Data::new();
    let q = standing();
    let v = hips_moving();
    for contacts in [0b1111u8, 0b1001, 0b0111] {
        let r = held_reference(&config, &q, contacts, 0.05);
        let mut tau = [0.0f32; MAX_JOINTS];
        let f = computed_torque(&model, &mut data, &config, &r, &q, &v, &quadruped::FOOT_FRAMES, &mut tau).unwrap();
        assert_eq!(f.count, contacts.count_ones() as usize);
        // the whole generalized force the robot gets: τ_joints on the joints, Jᵀλ everywhere
        let full = data.tau;
        let jt_lambda = jt_lambda(&model, &data, &f);
        let scale = full[..6].iter().fold(0.0f32, |m, x| m.max(x.abs()));
        let tol = if contacts == 0b1001 { 0.05 } else { 1e-3 };
        for k in 0..6 {
            assert!((full[k] - jt_lambda[k]).abs() <= tol * scale + 1e-4, "{contacts:b} row {k}: {} vs {} {:?}", full[k], jt_lambda[k], f.lambda);
        }
        for j in 0..12 {
            assert!((tau[j] - (full[6 + j] - jt_lambda[6 + j])).abs() < 1e-4);
        }
        // the parallel joint PD adds exactly kp e + kd ė
        let with_pd = ControlConfig { ct_joint_pd: 1.0, ..config };
        let mut tau_pd = [0.0f32; MAX_JOINTS];
        computed_torque(&model, &mut data, &with_pd, &r, &q, &v, &quadruped::FOOT_FRAMES, &mut tau_pd).unwrap();
        for j in 0..12 {
            let pd = r.kp[j] * (r.q[j] - q[6 + j]) + r.kd[j] * (r.qd[j] - v[6 + j]);
            assert!((tau_pd[j] - tau[j] - pd).abs() < 1e-4, "joint {j}: {} vs {pd}", tau_pd[j] - tau[j]);
        }
    }
    // the chained placements equal forward kinematics'
    let mut d2 = Data::new();
    forward_kinematics(&model, &mut d2, &q, Some(&v), None).unwrap();
    rnea(&model, &mut data, &q, Some(&v), None).unwrap();
    placements_from_rnea(&model, &mut data);
    for i in 0..model.nbodies() {
        assert!((data.o_m_i[i].trans - d2.o_m_i[i].trans).norm() < 1e-6);
        assert!((data.o_m_i[i].rot.m[1][2] - d2.o_m_i[i].rot.m[1][2]).abs() < 1e-6);
    }
}

/// Classical accelerations (world axes, m/s²) of the quadruped's feet under
/// `(q, v, a)`, by forward kinematics: independent of the RNEA read-out.
fn foot_accelerations(q: &[f32; quadruped::NV], v: &[f32; quadruped::NV], a: &[f32; quadruped::NV]) -> [crate::spatial::Vec3<f32>; 4] {
    let model = quadruped::model::<f32>().unwrap();
    let mut d = Data::new();
    forward_kinematics(&model, &mut d, q, Some(v), Some(a)).unwrap();
    let mut out = [crate::spatial::Vec3::zeros(); 4];
    for (o, f) in out.iter_mut().zip(quadruped::FOOT_FRAMES) {
        *o = crate::dynamics::frame_drift(&model, &d, f, crate::dynamics::ReferenceFrame::LocalWorldAligned).unwrap().lin;
    }
    out
}

#[test]
fn contact_consistent_base_keeps_the_stance_feet_still() {
    use super::computed_torque::{contact_consistent_base, contact_points, desired_acceleration};
    use crate::dynamics::compute_joint_jacobians;
    let model = quadruped::model::<f32>().unwrap();
    let config = ControlConfig::for_model(&model);
    let mut data = Data::new();
    let mut q = standing();
    q[3] = 0.05; // rolled and pitched: the levelling feedback asks for something
    q[4] = -0.04;
    let mut v = hips_moving();
    v[0] = 0.15;
    v[4] = 0.3;
    v[13] = 0.2;
    for contacts in [0b1001u8, 0b0110, 0b0111, 0b1111] {
        let mut r = held_reference(&config, &q, contacts, 0.05);
        r.qdd[4] = 3.0;
        let mut a = [0.0f32; quadruped::NV];
        desired_acceleration(&config, &r, &q, &v, &mut a);
        rnea(&model, &mut data, &q, Some(&v), Some(&a)).unwrap();
        placements_from_rnea(&model, &mut data);
        compute_joint_jacobians(&model, &mut data);
        let mut feet = [super::contact_forces::FootPoint { foot: 0, body: 0, point: crate::spatial::Vec3::zeros() }; 4];
        let k = contact_points(&model, &data, &quadruped::FOOT_FRAMES, contacts, &mut feet).unwrap();
        let b: [f32; 6] = core::array::from_fn(|c| data.tau[c]);
        let mut composite = [crate::spatial::Inertia::zeros(); quadruped::NB];
        super::computed_torque::composite_inertias(&model, &data, &mut composite);
        let delta = contact_consistent_base(&model, &data, &feet[..k], &b, &composite, 0.0).unwrap();
        let mut corrected = a;
        for (x, d) in corrected.iter_mut().zip(delta) {
            *x += d;
        }
        // the residual the base can remove is removed: J_bᵀ r = 0 (normal
        // equations); with two feet what is left is the feet's relative
        // acceleration along the line through them, which no base motion changes
        let normal = |acc: [crate::spatial::Vec3<f32>; 4]| {
            let mut g = [0.0f32; 6];
            for f in &feet[..k] {
                crate::dynamics::jacobian::point_columns(&model, &data, f.body, f.point, |c, lin, _| {
                    if c < 6 {
                        g[c] += lin.dot(acc[f.foot]);
                    }
                });
            }
            g.iter().map(|x| x * x).sum::<f32>().sqrt()
        };
        let before = normal(foot_accelerations(&q, &v, &a));
        let after = normal(foot_accelerations(&q, &v, &corrected));
        assert!(before > 0.5, "{contacts:b}: the uncorrected feet accelerate ({before})");
        assert!(after < 5e-3 * before, "{contacts:b}: J_bᵀ r {before} -> {after}");
        if contacts == 0b1001 {
            let acc = foot_accelerations(&q, &v, &corrected);
            let line = (feet[1].point - feet[0].point).scale(1.0 / (feet[1].point - feet[0].point).norm());
            let rel = acc[3] - acc[0];
            let across = (rel - line.scale(rel.dot(line))).norm();
            // (to the bias of the regularization, 1e-4 of the largest diagonal entry)
            assert!(across < 3e-2 * rel.norm() + 1e-3, "relative acceleration off the line: {across} of {}", rel.norm());
        }
    }
    // at rest on four feet with a level torso nothing accelerates: no correction
    // (this checks the −g that RNEA's accelerations carry)
    let q = standing();
    let v = [0.0f32; quadruped::NV];
    let r = held_reference(&config, &q, 0b1111, 0.0);
    let mut a = [0.0f32; quadruped::NV];
    desired_acceleration(&config, &r, &q, &v, &mut a);
    rnea(&model, &mut data, &q, Some(&v), Some(&a)).unwrap();
    placements_from_rnea(&model, &mut data);
    compute_joint_jacobians(&model, &mut data);
    let mut feet = [super::contact_forces::FootPoint { foot: 0, body: 0, point: crate::spatial::Vec3::zeros() }; 4];
    let k = contact_points(&model, &data, &quadruped::FOOT_FRAMES, 0b1111, &mut feet).unwrap();
    let b: [f32; 6] = core::array::from_fn(|c| data.tau[c]);
    let mut composite = [crate::spatial::Inertia::zeros(); quadruped::NB];
    super::computed_torque::composite_inertias(&model, &data, &mut composite);
    let delta = contact_consistent_base(&model, &data, &feet[..k], &b, &composite, 0.0).unwrap();
    assert!(delta.iter().all(|d| d.abs() < 1e-3), "{delta:?}");
}

#[test]
fn base_columns_from_composite_inertias_equal_a_second_rnea() {
    use super::computed_torque::{add_base_columns, composite_inertias};
    use crate::dynamics::compute_joint_jacobians;
    let model = quadruped::model::<f32>().unwrap();
    let mut data = Data::new();
    let mut q = standing();
    q[3] = 0.1;
    q[5] = -0.4;
    q[7] += 0.3;
    let mut v = [0.0f32; quadruped::NV];
    v[1] = 0.2;
    v[4] = -0.5;
    v[9] = 1.0;
    let mut a = [0.0f32; quadruped::NV];
    a[8] = 4.0;
    a[2] = -1.0;
    let delta = [0.3f32, -0.2, 0.5, 1.5, -0.7, 2.0];
    rnea(&model, &mut data, &q, Some(&v), Some(&a)).unwrap();
    placements_from_rnea(&model, &mut data);
    compute_joint_jacobians(&model, &mut data);
    let mut composite = [crate::spatial::Inertia::zeros(); quadruped::NB];
    composite_inertias(&model, &data, &mut composite);
    add_base_columns(&model, &mut data, &composite, &delta);
    let fast = data.tau;
    for (x, d) in a.iter_mut().zip(delta) {
        *x += d;
    }
    let mut d2 = Data::new();
    rnea(&model, &mut d2, &q, Some(&v), Some(&a)).unwrap();
    let scale = d2.tau.iter().fold(0.0f32, |m, x| m.max(x.abs()));
    for k in 0..quadruped::NV {
        assert!((fast[k] - d2.tau[k]).abs() < 1e-5 * scale + 1e-6, "row {k}: {} vs {}", fast[k], d2.tau[k]);
    }
}

#[test]
fn contact_consistent_base_meets_the_base_rows() {
    // the directions the feet leave free take the base's dynamics: in flight
    // RNEA's base rows vanish (nothing pushes the base), and on two feet the
    // contact forces meet all six base rows, the moment about the line
    // through the feet included (the level base leaves 5 % there)
    let model = quadruped::model::<f32>().unwrap();
    let mut config = ControlConfig::for_model(&model);
    config.ct_joint_pd = 0.0;
    let mut data = Data::new();
    let mut q = standing();
    q[3] = 0.05;
    let v = hips_moving();
    for contacts in [0u8, 0b1001, 0b0110] {
        let r = held_reference(&config, &q, contacts, 0.01);
        let mut tau = [0.0f32; MAX_JOINTS];
        let f = computed_torque(&model, &mut data, &config, &r, &q, &v, &quadruped::FOOT_FRAMES, &mut tau).unwrap();
        let full = data.tau;
        for (p, l) in f.iter() {
            assert!(l.z > 0.0, "{contacts:b}: foot {} pulls", p.foot);
        }
        let jt_lambda = jt_lambda(&model, &data, &f);
        let scale = full[..6].iter().fold(0.0f32, |m, x| m.max(x.abs())).max(model.total_mass() * 9.81);
        for k in 0..6 {
            assert!((full[k] - jt_lambda[k]).abs() <= 2e-3 * scale, "{contacts:b} row {k}: {} vs {}", full[k], jt_lambda[k]);
        }
    }
}

#[test]
fn quaternion_base_converts_to_bryant() {
    let (phi, theta, psi) = (0.2f32, -0.3f32, 1.1f32);
    let r = Mat3::rot_x(phi).mul_mat(&Mat3::rot_y(theta).mul_mat(&Mat3::rot_z(psi)));
    let [a, b, c] = bryant_from_rotation(&r);
    assert!((a - phi).abs() < 1e-5 && (b - theta).abs() < 1e-5 && (c - psi).abs() < 1e-5);
    let [qx, qy, qz, qw] = r.to_quaternion();
    // body twist of a Bryant-rate motion: ω = c1 φ̇ + c2 θ̇ + c3 ψ̇, v_lin = Rᵀ ṗ
    let rates = [0.4f32, -0.7, 0.25];
    let ryz = Mat3::rot_y(theta).mul_mat(&Mat3::rot_z(psi));
    let w = ryz.row(0).scale(rates[0]) + Mat3::rot_z(psi).row(1).scale(rates[1]) + crate::spatial::Vec3::new(0.0, 0.0, rates[2]);
    let pd = crate::spatial::Vec3::new(0.1, -0.2, 0.05);
    let vl = r.tr_mul_vec(pd);
    let (qb, vb) = bryant_base_from_quaternion(&[1.0, 2.0, 0.3, qx, qy, qz, qw], &[vl.x, vl.y, vl.z, w.x, w.y, w.z]);
    assert_eq!(&qb[..3], &[1.0, 2.0, 0.3]);
    for (x, y) in qb[3..].iter().zip([phi, theta, psi]) {
        assert!((x - y).abs() < 1e-5);
    }
    for (x, y) in vb.iter().zip([0.1, -0.2, 0.05, rates[0], rates[1], rates[2]]) {
        assert!((x - y).abs() < 1e-5, "{vb:?}");
    }
}

#[test]
fn torques_are_clamped_by_the_line_and_the_limits() {
    let model = quadruped::model::<f32>().unwrap();
    let c = ControlConfig::for_model(&model);
    let mut tau = [5.0f32; MAX_JOINTS];
    tau[1] = -0.2;
    let qd = [0.0f32, 0.0, 5.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let effort = [1.0f32; MAX_JOINTS];
    let mut tmax = [f32::INFINITY; MAX_JOINTS];
    tmax[3] = 0.5;
    let m = super::limits::clamp_torques(&mut tau, 12, &qd, &c.actuators, &effort, &tmax);
    assert_eq!(tau[0], 1.0, "effort cap");
    assert_eq!(tau[1], -0.2, "inside: untouched");
    assert!(tau[2] < 0.1 && tau[2] >= 0.0, "the line at 5.5 rad/s (max 5.67): {}", tau[2]);
    assert_eq!(tau[3], 0.5, "the table's limit");
    assert_eq!(m & 0b1111, 0b1101);
}

#[test]
fn robot_bus_frames_round_trip() {
    use super::robot_bus::*;
    use super::{ControlMode, Measurement};
    let mut m = Measurement::at_rest(123_456_789, standing());
    m.v[3] = -0.5;
    m.contacts = Some(0b1010);
    let mut buf = [0u8; state_len(quadruped::NV)];
    let n = encode_state(&m, &mut buf).unwrap();
    assert_eq!(n, buf.len());
    assert_eq!(decode_state::<{ quadruped::NV }>(&buf), Ok(m));
    buf[10] ^= 1;
    assert_eq!(decode_state::<{ quadruped::NV }>(&buf), Err(BusError::Crc));
    assert_eq!(decode_state::<{ quadruped::NV }>(&buf[..20]), Err(BusError::Malformed));
    let t = TorqueFrame::<12> { step: 7, mode: ControlMode::Track, tau: [0.25; 12], instructions: 30_640, cycles: 2, phase: 0.125, approaching: false };
    let mut tb = [0u8; torque_len(12)];
    encode_torques(&t, &mut tb).unwrap();
    assert_eq!(decode_torques::<12>(&tb), Ok(t));
    assert_eq!(encode_torques(&t, &mut tb[..10]), Err(BusError::TooShort));
}

#[test]
fn no_foot_pulls_on_the_ground() {
    // a torso rolled 0.3 rad: the level-keeping base acceleration asks for a
    // strong roll moment, which unconstrained least squares would make with
    // one side pulling; the active set drops the pulling feet
    let model = quadruped::model::<f32>().unwrap();
    let mut config = ControlConfig::for_model(&model);
    config.base_kp = 2000.0;
    // (the level base: the contact-consistent one lets four feet fix the
    // base, and nothing asks for that moment)
    config.ct_base = super::BaseAcceleration::Level;
    let mut data = Data::new();
    let mut q = standing();
    q[3] = 0.3;
    let v = [0.0f32; quadruped::NV];
    let r = held_reference(&config, &q, 0b1111, 0.0);
    let mut tau = [0.0f32; MAX_JOINTS];
    let f = computed_torque(&model, &mut data, &config, &r, &q, &v, &quadruped::FOOT_FRAMES, &mut tau).unwrap();
    assert!(f.iter().all(|(_, l)| l.z >= 0.0), "{:?}", f.lambda);
    assert!(f.iter().any(|(_, l)| l.z == 0.0 && l.x == 0.0), "a foot was dropped: {:?}", f.lambda);
    assert!(tau.iter().all(|t| t.is_finite()));
}

type M3 = [[f64; 3]; 3];

/// `M⁻¹ x` for a symmetric positive definite `M` (the crate's Cholesky).
fn spd_solve(m: &M3, x: [f64; 3]) -> [f64; 3] {
    let mut l = *m;
    crate::dynamics::linalg::cholesky(&mut l, 3).unwrap();
    let mut y = x;
    crate::dynamics::linalg::cholesky_solve(&l, 3, &mut y);
    y
}

fn norm3(x: [f64; 3]) -> f64 {
    crate::spatial::Vec3::new(x[0], x[1], x[2]).norm()
}

/// The smallest eigenvalue of a symmetric positive definite 3 × 3 matrix
/// (power iteration on its inverse).
fn smallest_eigenvalue(m: &M3) -> f64 {
    let mut x = [1.0, 0.7, -0.4];
    let mut l = 0.0;
    for _ in 0..500 {
        let y = spd_solve(m, x);
        l = norm3(y) / norm3(x);
        x = y.map(|v| v / norm3(y));
    }
    1.0 / l
}

/// Growth over `steps` control periods of the joint PD loop of one swing leg
/// (3 joints, base fixed), linearized: `M q̈ = −Kp q − Kd q̇` with the
/// torques held over each period (exact zero-order hold for constant `M`)
/// and computed from the state `delay` (≤ 3) periods old. Returns
/// `‖x_steps‖ / ‖x_0‖`, `x = (q, dt·q̇)`, and `‖q̇_steps‖ / ‖q̇_0‖`, from an
/// error in angle and rate on every joint.
fn swing_leg_growth(m: &M3, kp: [f64; 3], kd: [f64; 3], dt: f64, delay: usize, steps: usize) -> (f64, f64) {
    let (mut q, mut v) = ([1e-3, -1e-3, 1e-3], [0.1, 0.1, -0.1]);
    let mut past = [(q, v); 4];
    let (n0, v0) = (norm3(q) + dt * norm3(v), norm3(v));
    for n in 0..steps {
        past[n % 4] = (q, v);
        let (qo, vo) = past[(n + 4 - delay) % 4];
        let a = spd_solve(m, core::array::from_fn(|i| -(kp[i] * qo[i] + kd[i] * vo[i])));
        for i in 0..3 {
            q[i] += v[i] * dt + a[i] * (0.5 * dt * dt);
            v[i] += a[i] * dt;
        }
    }
    ((norm3(q) + dt * norm3(v)) / n0, norm3(v) / v0)
}

/// The fastest mode of a swing leg is not the shank about the knee
/// (`M_kk ≈ 3.3·10⁻⁵ kg·m²`) but the knee against hip flexion, the smallest
/// eigenvalue of the leg's joint-space inertia: `1.9·10⁻⁵ kg·m²` at the
/// standing posture (CRBA), down to `1.1·10⁻⁵` in the optimized trots'
/// postures. The default PD (`kp = 6`, `kd = 0.02` on every
/// joint) is stable there at 1 kHz without delay and unstable with one
/// period of measurement delay; knee gains of 2 N·m/rad and 0.006
/// N·m·s/rad make it stable with one period (config.rs, `DEFAULT_KD`,
/// `DELAY_TOLERANT_KNEE`, `DEFAULT_DAMPING`;
/// the emulator shows the same, `tests/tests/emulate_optimized.rs`).
#[test]
fn the_swing_leg_under_default_pd_needs_soft_knees_for_one_period_of_delay() {
    use crate::dynamics::crba;
    let model = quadruped::model::<f64>().unwrap();
    let config = ControlConfig::for_model(&quadruped::model::<f32>().unwrap());
    let mut data: Data<f64, { quadruped::NB }, { quadruped::NV }> = Data::default();
    let q = standing().map(|x| x as f64);
    crba(&model, &mut data, &q).unwrap();
    let dt = config.dt() as f64;
    let mut smallest = f64::INFINITY;
    for leg in 0..4 {
        let j = 6 + 3 * leg;
        let m: [[f64; 3]; 3] = core::array::from_fn(|r| core::array::from_fn(|c| data.m[j + r][j + c]));
        smallest = smallest.min(smallest_eigenvalue(&m));
        assert!((m[2][2] - 3.3e-5).abs() < 0.2e-5, "knee M_kk = {}", m[2][2]);
        let gains = |k: &[f32; MAX_JOINTS]| -> [f64; 3] { core::array::from_fn(|i| k[3 * leg + i] as f64) };
        let (kp, kd) = (gains(&config.kp), gains(&config.kd));
        // 2 s of control periods: decays by > 10⁶ or grows by > 10⁶
        let steps = 2000;
        let g0 = swing_leg_growth(&m, kp, kd, dt, 0, steps).0;
        let g1 = swing_leg_growth(&m, kp, kd, dt, 1, steps).0;
        assert!(g0 < 1e-6, "leg {leg}: the default PD without delay grows by {g0:e}");
        assert!(g1 > 1e6, "leg {leg}: the default PD with one period of delay decays ({g1:e}): update the notes");
        assert_eq!(quadruped::KNEES[leg], 3 * leg + 2);
        assert!(quadruped::JOINT_NAMES[quadruped::KNEES[leg]].ends_with("_KNEE"));
        let soft = |k: [f64; 3], knee: f64| [k[0], k[1], knee];
        let (knee_kp, knee_kd) = super::config::DELAY_TOLERANT_KNEE;
        let (skp, skd) = (soft(kp, knee_kp as f64), soft(kd, knee_kd as f64));
        let g1s = swing_leg_growth(&m, skp, skd, dt, 1, steps).0;
        assert!(g1s < 1e-6, "leg {leg}: soft knees with one period of delay grow by {g1s:e}");
        let g2s = swing_leg_growth(&m, skp, skd, dt, 2, steps).0;
        assert!(g2s > 1.0, "leg {leg}: two periods of delay are beyond even the soft knees ({g2s:e})");
    }
    assert!((smallest - 1.88e-5).abs() < 0.1e-5, "smallest leg inertia {smallest}");
    // the damping mode alone (−d q̇, no stiffness) with one period of delay
    let mut worst_old = 0.0f64;
    for leg in 0..4 {
        let j = 6 + 3 * leg;
        let m: [[f64; 3]; 3] = core::array::from_fn(|r| core::array::from_fn(|c| data.m[j + r][j + c]));
        let d = config.damping as f64;
        for delay in [0, 1] {
            let g = swing_leg_growth(&m, [0.0; 3], [d; 3], dt, delay, 2000).1;
            // no stiffness: the rates die out, the angles stay where they end
            assert!(g < 1e-6, "leg {leg}: damping mode with {delay} periods of delay grows by {g:e}");
        }
        worst_old = worst_old.max(swing_leg_growth(&m, [0.0; 3], [0.02; 3], dt, 1, 2000).1);
    }
    // the former d = 0.02 grows on some leg at this posture (on FL; HL decays)
    assert!(worst_old > 1e6, "the former d = 0.02 with one period of delay: {worst_old:e}");
}

/// Foot placement: a torso drifting sideways at 0.2 m/s with kv = 0.1 s
/// moves the swing feet 2 cm sideways (in the world, to first order through
/// the leg jacobian) once the lag has settled, leaves the stance feet alone;
/// a torso rolled by 0.05 rad gets its swing feet levelled (back to where
/// the level plan has them in the world), stance feet untouched.
#[test]
fn foot_placement_moves_swing_feet_by_the_velocity_error_and_levels_them() {
    use super::foot_placement::FootPlacement;
    use crate::dynamics::frame_placement;
    let model = quadruped::model::<f32>().unwrap();
    let mut data: Data<f32, { quadruped::NB }, { quadruped::NV }> = Data::default();
    let feet_at = |q: &[f32; quadruped::NV], data: &mut Data<f32, { quadruped::NB }, { quadruped::NV }>| {
        forward_kinematics(&model, data, q, None, None).unwrap();
        quadruped::FOOT_FRAMES.map(|f| frame_placement(&model, data, f).unwrap().trans)
    };
    let q = standing();
    let plan = || {
        let mut r = Reference::new();
        r.n = 12;
        r.q[..12].copy_from_slice(&quadruped::standing_joint_angles());
        r.contacts = 0b1001; // FL, HR stance; FR, HL swing
        r
    };
    // 1. velocity error (the plan's stance feet are at rest: planned velocity 0)
    let mut c = ControlConfig::for_model(&model);
    (c.placement_gain, c.placement_tau, c.placement_speed, c.placement_max) = (0.1, 0.01, 10.0, 0.05);
    let mut v = [0.0f32; quadruped::NV];
    v[1] = 0.2;
    let mut p = FootPlacement::default();
    let mut r = plan();
    for _ in 0..200 {
        r = plan();
        p.apply(&model, &mut data, &c, &quadruped::FOOT_FRAMES, &q, &v, &mut r, 0).unwrap();
    }
    let mut moved = q;
    moved[6..].copy_from_slice(&r.q[..12]);
    let (before, after) = (feet_at(&q, &mut data), feet_at(&moved, &mut data));
    for k in [1, 2] {
        let d = after[k] - before[k];
        assert!((d.y - 0.02).abs() < 2e-3 && d.x.abs() < 2e-3 && d.z.abs() < 2e-3, "swing foot {k}: {d:?}");
        assert!((p.offset(k).y - 0.02).abs() < 1e-4, "{:?}", p.offset(k));
    }
    for k in [0, 3] {
        assert!((after[k] - before[k]).norm() < 1e-6, "stance foot {k} moved");
    }
    // 2. levelling of a rolled torso: the swing feet return to their
    //    level-torso world positions relative to the torso origin
    let mut c = ControlConfig::for_model(&model);
    (c.placement_level, c.placement_tau, c.placement_speed) = (1.0, 0.01, 10.0);
    let mut rolled = q;
    rolled[3] = 0.05;
    let mut p = FootPlacement::default();
    let v = [0.0f32; quadruped::NV];
    for _ in 0..200 {
        r = plan();
        p.apply(&model, &mut data, &c, &quadruped::FOOT_FRAMES, &rolled, &v, &mut r, 0).unwrap();
    }
    let mut levelled = rolled;
    levelled[6..].copy_from_slice(&r.q[..12]);
    let (level, tilted, fixed) = (feet_at(&q, &mut data), feet_at(&rolled, &mut data), feet_at(&levelled, &mut data));
    for k in [1, 2] {
        let (want, was, got) = (level[k], tilted[k], fixed[k]);
        assert!((got - want).norm() < 0.25 * (was - want).norm(), "swing foot {k}: {got:?} vs level {want:?} (tilted {was:?})");
    }
    for k in [0, 3] {
        assert!((fixed[k] - tilted[k]).norm() < 1e-6, "stance foot {k} moved");
    }
}

/// The contact flags one step ahead: those of the last sample at or before
/// the phase, wrapping a repeating table past its period, holding the first
/// sample's before a non-repeating table starts.
#[test]
fn contacts_at_looks_ahead_and_wraps() {
    let mut t = table(&[(0.0, 0.0, 0.0), (0.2, 0.0, 0.0), (0.5, 0.0, 0.0)], 1.0, true);
    for (s, c) in t.samples.iter_mut().zip([0b1001u8, 0b1111, 0b0110]) {
        s.contacts = c;
    }
    let mut it = Interpolator::new();
    let mut r = Reference::new();
    let g = [0.0; MAX_JOINTS];
    assert!(it.sample(&t, 0.3, &g, &g, &mut r));
    assert_eq!(r.contacts, 0b1111);
    assert_eq!(it.contacts_at(&t, 0.3), 0b1111);
    assert_eq!(it.contacts_at(&t, 0.5), 0b0110);
    assert_eq!(it.contacts_at(&t, 0.999), 0b0110);
    // past the period: the next cycle's first sample
    assert_eq!(it.contacts_at(&t, 1.0005), 0b1001);
    assert_eq!(Interpolator::new().contacts_at(&t, 0.1), 0b1001);
    // a table that starts late: a repeating one holds the last sample's
    // flags before its first sample, a non-repeating one its first's
    let mut late = t.clone();
    for s in late.samples.iter_mut() {
        s.t += 0.1;
    }
    assert_eq!(Interpolator::new().contacts_at(&late, 0.05), 0b0110);
    late.header.repeats = false;
    assert_eq!(Interpolator::new().contacts_at(&late, 0.05), 0b1001);
}

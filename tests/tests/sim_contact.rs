//! Contacts: a quadruped dropped on level ground comes to rest standing on a
//! PD hold with each foot's normal force at its static share; no foot sinks
//! into the ground beyond the tolerance; the impact map zeroes the normal
//! velocity of the touching feet and conserves the generalized momentum off
//! the contact directions (and matches Pinocchio's impulse references).

mod sim_common;

use strider_host::sim::nalgebra::{DMatrix, DVector};
use sim_common::{point_feet, solo12, SOLO_FEET};
use strider_firmware::dynamics::{
    compute_joint_jacobians, crba, forward_kinematics, frame_jacobian, frame_placement, ReferenceFrame,
};
use strider_firmware::model::Data;
use strider_host::robots::{quadruped, RobotModel};
use strider_host::sim::{ContactMode, PdHold, SimConfig, Simulator};

/// Solo-12 standing posture with the base raised so that the lowest foot is
/// `clearance` above the ground.
fn solo_posture(m: &RobotModel, clearance: f64) -> Vec<f64> {
    let mut q = vec![0.0; m.nq()];
    m.neutral(&mut q).unwrap();
    for leg in 0..4 {
        let front = leg < 2;
        q[7 + 3 * leg + 1] = if front { 0.8 } else { -0.8 };
        q[7 + 3 * leg + 2] = if front { -1.6 } else { 1.6 };
    }
    lift_to(m, &mut q, &SOLO_FEET, clearance);
    q
}

fn lift_to(m: &RobotModel, q: &mut [f64], feet: &[&str], clearance: f64) {
    let mut d: Box<Data<f64, 24, 32>> = Box::default();
    forward_kinematics(m, &mut d, q, None, None).unwrap();
    let zmin = feet
        .iter()
        .map(|f| frame_placement(m, &d, m.frame_index(f).unwrap()).unwrap().trans.z)
        .fold(f64::INFINITY, f64::min);
    q[2] += clearance - zmin;
}

/// The static share of each foot: the least-norm vertical forces with
/// `Σ f = m g` and moments about the CoM zero (for a symmetric robot: m g / 4).
fn static_shares(xy: &[[f64; 2]], com: [f64; 2], weight: f64) -> Vec<f64> {
    let n = xy.len();
    let a = DMatrix::from_fn(3, n, |r, c| match r {
        0 => 1.0,
        1 => xy[c][0],
        _ => xy[c][1],
    });
    let b = DVector::from_vec(vec![weight, weight * com[0], weight * com[1]]);
    let aat = &a * a.transpose();
    let y = aat.lu().solve(&b).unwrap();
    (a.transpose() * y).iter().copied().collect()
}

fn drop_and_settle(m: RobotModel, feet: &[&'static str], q0: Vec<f64>, kp: f64, kd: f64, t_end: f64) -> (f64, f64) {
    let nv = m.nv();
    let mass = m.total_mass();
    let cfg = SimConfig { h_max: 2e-3, ..SimConfig::adaptive(1e-9, 1e-11) };
    let tol = cfg.contact_tolerance;
    let pd = PdHold::new(&m, &q0, kp, kd);
    let mut sim = Simulator::new(m, &point_feet(feet), cfg).unwrap();
    sim.set_controller(pd);
    sim.set_state(0.0, &q0, &vec![0.0; nv]).unwrap();
    let mut min_h = f64::INFINITY;
    let mut t = 0.0;
    while t < t_end {
        t += 0.002;
        while sim.time() < t {
            sim.step(t).unwrap();
            for c in sim.contacts() {
                min_h = min_h.min(c.position[2]);
            }
        }
    }
    let touchdowns = sim.events().iter().filter(|e| e.kind == strider_host::sim::EventKind::Touchdown).count();
    assert!(touchdowns >= 4, "{:?}", sim.events());
    // at rest
    let vmax = sim.v().iter().fold(0.0f64, |a, x| a.max(x.abs()));
    assert!(vmax < 1e-4, "not at rest: |v|max = {vmax:e}");
    for c in sim.contacts() {
        assert_eq!(c.mode, ContactMode::Stick, "{:?}", sim.contacts());
    }
    let (_h, com) = sim.centroidal().unwrap();
    let xy: Vec<[f64; 2]> = sim.contacts().iter().map(|c| [c.position[0], c.position[1]]).collect();
    let w = mass * 9.81;
    let shares = static_shares(&xy, [com[0], com[1]], w);
    let fz: Vec<f64> = sim.contacts().iter().map(|c| c.force[2]).collect();
    let sum: f64 = fz.iter().sum();
    eprintln!("fz {fz:?} shares {shares:?} sum {sum} mg {w} min height {min_h:e} events {}", sim.events().len());
    assert!(((sum - w) / w).abs() < 1e-3, "sum {sum} vs m g {w}");
    let worst = fz.iter().zip(&shares).map(|(f, s)| ((f - s) / s).abs()).fold(0.0, f64::max);
    assert!(min_h > -10.0 * tol, "a foot sank {min_h:e} m into the ground");
    (worst, min_h)
}

#[test]
fn solo12_dropped_comes_to_rest_with_static_shares() {
    let Some((m, _)) = solo12() else { return };
    let q0 = solo_posture(&m, 0.05);
    let (worst, _) = drop_and_settle(m, &SOLO_FEET, q0, 20.0, 0.6, 3.0);
    assert!(worst < 0.01, "normal force off its static share by {:.3} %", worst * 100.0);
}

#[test]
fn builtin_quadruped_dropped_comes_to_rest() {
    let m = quadruped::quadruped_quaternion().unwrap();
    let mut q0 = vec![0.0; m.nq()];
    q0.copy_from_slice(&quadruped::standing_configuration_quaternion());
    lift_to(&m, &mut q0, &quadruped::FEET, 0.02);
    let (worst, _) = drop_and_settle(m, &quadruped::FEET, q0, 2.0, 0.05, 3.0);
    eprintln!("builtin quadruped: worst share error {:.3} %", worst * 100.0);
    assert!(worst < 0.05, "normal force off its static share by {:.3} %", worst * 100.0);
}

#[test]
fn impact_map_zeroes_normal_velocity_and_conserves_projected_momentum() {
    let Some((m, rf)) = solo12() else { return };
    let nv = m.nv();
    let feet = point_feet(&SOLO_FEET);
    let mut sim = Simulator::new(m.clone(), &feet, SimConfig::default()).unwrap();
    let mut d: Box<Data<f64, 24, 32>> = Box::default();
    for (k, s) in rf.states.iter().enumerate() {
        let Some(c) = &s.contact else { continue };
        // all four feet close: Pinocchio's impulse reference
        let (va, _) = sim.impact_map(&s.q, &s.v, &[0, 1, 2, 3]).unwrap();
        let err = va.iter().zip(&c.impulse_v_after).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        let scale = c.impulse_v_after.iter().fold(1.0f64, |a, x| a.max(x.abs()));
        assert!(err / scale < 1e-9, "state {k}: v_after differs from Pinocchio by {err:e}");
        // one foot closes: its velocity vanishes, momentum off its directions is kept
        for foot in 0..4 {
            let (va, _imp) = sim.impact_map(&s.q, &s.v, &[foot]).unwrap();
            let fr = m.frame_index(SOLO_FEET[foot]).unwrap();
            forward_kinematics(&m, &mut d, &s.q, None, None).unwrap();
            compute_joint_jacobians(&m, &mut d);
            let mut jf = [[0.0; 32]; 6];
            frame_jacobian(&m, &d, fr, ReferenceFrame::LocalWorldAligned, &mut jf).unwrap();
            let j = DMatrix::from_fn(3, nv, |r, c| jf[r][c]);
            let vpost = DVector::from_column_slice(&va);
            let vpre = DVector::from_column_slice(&s.v);
            let foot_v = &j * &vpost;
            assert!(foot_v.amax() < 1e-10, "foot velocity after impact {foot_v}");
            crba(&m, &mut d, &s.q).unwrap();
            let mm = DMatrix::from_fn(nv, nv, |r, c| d.m[r][c]);
            let dp = &mm * (&vpost - &vpre);
            // the part of the momentum change off the contact directions:
            // (I - Jᵀ (J Jᵀ)⁻¹ J) M Δv must vanish
            let jjt = &j * j.transpose();
            let proj = DMatrix::<f64>::identity(nv, nv) - j.transpose() * jjt.lu().try_inverse().unwrap() * &j;
            let off = proj * &dp;
            let pscale = (&mm * &vpre).amax().max(1.0);
            assert!(off.amax() / pscale < 1e-10, "momentum off the contact changed by {}", off.amax());
        }
    }
}

/// A torque step that makes a held foot pull releases it at once: the forces
/// change with every controller sample, and a foot whose normal force is
/// already negative at the start of a step (no zero crossing inside it) is
/// released before the step, never held pulling (before the fix the trot's
/// swing feet stayed glued to the ground in the emulator).
#[test]
fn a_torque_step_that_pulls_a_foot_releases_it() {
    use strider_host::sim::{Controller, ContactState};
    let m = quadruped::quadruped_quaternion().unwrap();
    let q0 = quadruped::standing_configuration_quaternion().to_vec();
    let feet: Vec<(&str, strider_firmware::dynamics::ContactKind)> =
        quadruped::FEET.iter().map(|f| (*f, strider_firmware::dynamics::ContactKind::Point)).collect();
    let mut released_any = false;
    for sign in [1.0, -1.0] {
        let mut pd = PdHold::new(&m, &q0, 2.0, 0.05);
        let mut sim: Simulator<24, 32> = Simulator::new(m.clone(), &feet, SimConfig::rk4(1e-3)).unwrap();
        sim.set_controller(move |t: f64, q: &[f64], v: &[f64], c: &[ContactState], out: &mut [f64]| {
            pd.torques(t, q, v, c, out);
            if t >= 0.1 {
                // the front-left hip flexion and knee (dofs 7 and 8) at their 1 N·m limit
                out[7] += sign;
                out[8] += sign;
            }
        });
        sim.set_state(0.0, &q0, &vec![0.0; m.nv()]).unwrap();
        let mut released_at = None;
        while sim.time() < 0.15 - 1e-12 {
            sim.step(0.15).unwrap();
            for (i, c) in sim.contacts().iter().enumerate() {
                if c.mode != ContactMode::Free {
                    assert!(c.force[2] >= -1e-6, "sign {sign}: foot {i} held pulling ({} N) at t = {}", c.force[2], sim.time());
                }
            }
            if released_at.is_none() && sim.contacts()[0].mode == ContactMode::Free {
                released_at = Some(sim.time());
            }
        }
        eprintln!("sign {sign}: FL released at {released_at:?}");
        released_any |= released_at.is_some();
    }
    assert!(released_any, "one of the two torque steps lifts the front-left foot");
}

/// A foot released inside the ground (a held foot sits below it by the
/// integration error) still touches down when it is pushed further in:
/// before the fix its touchdown function started negative and never crossed
/// zero, and the robot fell through the ground (the demo trot's open-loop
/// replay sank the torso to z = −0.37 m).
#[test]
fn a_foot_released_inside_the_ground_touches_down_again() {
    let m = quadruped::quadruped_quaternion().unwrap();
    let mut q0 = quadruped::standing_configuration_quaternion().to_vec();
    let depth = 5e-8;
    q0[2] -= depth;
    let feet: Vec<(&str, strider_firmware::dynamics::ContactKind)> =
        quadruped::FEET.iter().map(|f| (*f, strider_firmware::dynamics::ContactKind::Point)).collect();
    // every touchdown an impact (the default takes touchdowns slower than
    // 1 mm/s without one, and this one is at 10 µm/s)
    let cfg = SimConfig { impact_velocity: 0.0, ..SimConfig::rk4(1e-3) };
    let mut sim: Simulator<24, 32> = Simulator::new(m.clone(), &feet, cfg).unwrap();
    sim.set_controller(PdHold::new(&m, &q0, 2.0, 0.05));
    // the feet 50 nm inside the ground, the robot rising at 10 µm/s: the
    // impact releases every foot (its impulse would pull), gravity turns the
    // robot round 1 µs later, 1e-11 m higher: back into the ground
    let mut v0 = vec![0.0; m.nv()];
    v0[2] = 1e-5;
    sim.set_state(0.0, &q0, &v0).unwrap();
    assert!(sim.contacts().iter().all(|c| c.mode == ContactMode::Free), "{:?}", sim.contacts());
    while sim.time() < 0.2 - 1e-12 {
        sim.step(0.2).unwrap();
    }
    let held = sim.contacts().iter().filter(|c| c.mode != ContactMode::Free).count();
    let lowest = sim.contacts().iter().map(|c| c.position[2]).fold(f64::INFINITY, f64::min);
    eprintln!("after 0.2 s: {held} feet held, lowest foot at {lowest:e} m, base z {}", sim.q()[2]);
    assert_eq!(held, 4, "every foot touched down again: {:?}", sim.contacts());
    assert!(lowest > -1e-6, "no foot sank: {lowest}");
    assert!((sim.q()[2] - q0[2]).abs() < 5e-3, "base z {} vs {}", sim.q()[2], q0[2]);
}

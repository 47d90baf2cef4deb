//! Conservation in flight: no contacts (no ground), no damping, no actuation.
//! The adaptive integrator keeps the energy to 1e-8 relative over 10 s of
//! tumbling, the linear momentum changes only by gravity, the angular
//! momentum about the CoM is constant, and the quaternion stays unit.

mod sim_common;

use sim_common::{point_feet, solo12, Rng, SOLO_FEET};
use strider_host::robots::{quadruped, RobotModel};
use strider_host::sim::{Flat, SimConfig, Simulator};

fn tumble(model: RobotModel, feet: &[&'static str], seed: u64) -> (f64, f64, f64, f64) {
    let nq = model.nq();
    let nv = model.nv();
    let mass = model.total_mass();
    let g = model.gravity.to_array();
    let cfg = SimConfig { h_max: 0.05, ..SimConfig::adaptive(1e-12, 1e-13) };
    let mut sim = Simulator::new(model, &point_feet(feet), cfg).unwrap();
    sim.set_terrain(Flat::none());
    let mut q = vec![0.0; nq];
    sim.model().neutral(&mut q).unwrap();
    let mut rng = Rng(seed);
    // a tilted base and bent joints
    let (a, b) = (0.3f64, -0.5f64);
    q[3] = (a / 2.0).sin();
    q[4] = (b / 2.0).sin() * 0.3;
    q[6] = (a / 2.0).cos();
    for x in q.iter_mut().skip(7) {
        *x = 0.5 * rng.next();
    }
    q[2] = 1.0;
    let v: Vec<f64> = (0..nv).map(|i| if i < 6 { 1.0 * rng.next() } else { 2.0 * rng.next() }).collect();
    sim.set_state(0.0, &q, &v).unwrap();
    let e0 = sim.energy().unwrap();
    let (h0, c0) = sim.centroidal().unwrap();
    let (mut de, mut dp, mut dl, mut dquat) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let lscale = h0[3..].iter().map(|x| x * x).sum::<f64>().sqrt().max(1e-3);
    let pscale = (h0[..3].iter().map(|x| x * x).sum::<f64>().sqrt()).max(mass * 9.81 * 10.0);
    for k in 1..=100 {
        let t = 0.1 * k as f64;
        while sim.time() < t {
            sim.step(t).unwrap();
        }
        let e = sim.energy().unwrap();
        let (h, _c) = sim.centroidal().unwrap();
        de = de.max(((e - e0) / e0.abs().max(1e-12)).abs());
        for i in 0..3 {
            let want = h0[i] + mass * g[i] * t;
            dp = dp.max((h[i] - want).abs() / pscale);
            dl = dl.max((h[3 + i] - h0[3 + i]).abs() / lscale);
        }
        let qq = sim.q();
        let n = (qq[3] * qq[3] + qq[4] * qq[4] + qq[5] * qq[5] + qq[6] * qq[6]).sqrt();
        dquat = dquat.max((n - 1.0).abs());
    }
    let _ = c0;
    eprintln!("steps {} energy {de:.3e} lin {dp:.3e} ang {dl:.3e} quat {dquat:.3e}", sim.steps());
    (de, dp, dl, dquat)
}

#[test]
fn solo12_tumbling_conserves_energy_and_momentum() {
    let Some((m, _)) = solo12() else { return };
    let (de, dp, dl, dq) = tumble(m, &SOLO_FEET, 7);
    assert!(de < 1e-8, "energy drift {de:e}");
    assert!(dp < 1e-8, "linear momentum {dp:e}");
    assert!(dl < 1e-8, "angular momentum {dl:e}");
    assert!(dq < 1e-12, "quaternion norm {dq:e}");
}

#[test]
fn builtin_quadruped_tumbling_conserves_energy_and_momentum() {
    let m = quadruped::quadruped_quaternion().unwrap();
    let (de, dp, dl, dq) = tumble(m, &quadruped::FEET, 11);
    assert!(de < 1e-8, "energy drift {de:e}");
    assert!(dp < 1e-8, "linear momentum {dp:e}");
    assert!(dl < 1e-8, "angular momentum {dl:e}");
    assert!(dq < 1e-12, "quaternion norm {dq:e}");
}

/// With the drives' armature (`J_rotor·N²` on every joint) the energy, now
/// with the rotors' `½ armature·q̇²`, is still conserved, and so are the
/// momenta: the armature term depends on the joint rates only, not on the
/// base's motion, so the momentum conjugate to the base is the links' alone
/// (the armature model has no rotor momentum, as Pinocchio's has none).
#[test]
fn builtin_quadruped_with_armature_conserves_energy_and_momentum() {
    let mut m = quadruped::quadruped_quaternion().unwrap();
    m.set_drive_armature(1e-4).unwrap();
    let (de, dp, dl, dq) = tumble(m, &quadruped::FEET, 11);
    assert!(de < 1e-8, "energy drift {de:e}");
    assert!(dp < 1e-8, "linear momentum {dp:e}");
    assert!(dl < 1e-8, "angular momentum {dl:e}");
    assert!(dq < 1e-12, "quaternion norm {dq:e}");
}

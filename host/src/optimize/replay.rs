//! The open-loop replay of an optimized gait: the full cycle simulated by
//! the hybrid simulator with its own feed-forward torques, its distance from
//! the collocated cycle, and the largest Floquet multiplier of the cycle map
//! (used by `strider optimize --simulate` and `strider demo`).

use serde::Serialize;

use super::stability::DEFAULT_V_TIP_MAX;
use super::Solution;
use crate::sim::floquet::{max_floquet_multiplier, monodromy_fd};
use crate::sim::{ContactState, SimConfig, Simulator};
use strider_firmware::dynamics::ContactKind;

/// The open-loop simulation of one optimized cycle.
#[derive(Debug, Clone, Serialize)]
pub struct SimCheck {
    /// Period simulated (s).
    pub period_s: f64,
    /// Largest |q_sim − q_opt| over the actuated joints at the grid points of the cycle (rad).
    pub max_joint_deviation_rad: f64,
    /// Base height difference after one cycle (m).
    pub end_height_deviation_m: f64,
    /// Largest Floquet multiplier (modulus) of the simulated cycle map, open loop.
    pub max_floquet_multiplier: Option<f64>,
    /// Why the Floquet analysis failed, if it did.
    pub floquet_error: Option<String>,
    /// Smallest S_H of the simulated cycle (kg·m²/s).
    pub min_s_h_simulated: Option<f64>,
    /// Wall time of the simulation and the monodromy matrix (s).
    pub seconds: f64,
}

/// Simulate the optimized full cycle open loop (its own feed-forward torques,
/// linear between grid points) and compute the largest Floquet multiplier of
/// the cycle map by central differences.
pub fn simulate(sol: &Solution) -> anyhow::Result<SimCheck> {
    let t0 = std::time::Instant::now();
    let s = &*sol.tr.s;
    let pts = sol.trajectory(true);
    let period = pts.last().map(|p| p.t).unwrap_or(0.0);
    anyhow::ensure!(period > 0.0, "empty cycle");
    let times: Vec<f64> = pts.iter().map(|p| p.t).collect();
    let torques: Vec<Vec<f64>> = pts.iter().map(|p| p.u.clone()).collect();
    let actuated = s.actuated.clone();
    let na = actuated.len();
    let feet: Vec<(&str, ContactKind)> = s.feet.iter().map(|f| (f.as_str(), ContactKind::Point)).collect();
    let cfg = SimConfig { mu: s.mu, ..SimConfig::default() };
    let mut sim = Simulator::new(s.model.clone(), &feet, cfg)?;
    sim.set_controller(move |t: f64, _q: &[f64], _v: &[f64], _c: &[ContactState], out: &mut [f64]| {
        let t = t.rem_euclid(period);
        let k = times.partition_point(|&x| x <= t).clamp(1, times.len() - 1);
        let (ta, tb) = (times[k - 1], times[k]);
        let w = if tb > ta { ((t - ta) / (tb - ta)).clamp(0.0, 1.0) } else { 0.0 };
        for (c, &i) in actuated.iter().enumerate().take(na) {
            out[i] = torques[k - 1][c] * (1.0 - w) + torques[k][c] * w;
        }
    });
    let (q0, v0) = (pts[0].q.clone(), pts[0].v.clone());
    // one cycle, sampled at the grid times
    sim.set_state(0.0, &q0, &v0)?;
    let mut dev: f64 = 0.0;
    let mut traj = crate::sim::Trajectory::new(s.feet.clone());
    for p in pts.iter().skip(1) {
        while sim.time() < p.t - 1e-12 {
            sim.step(p.t)?;
        }
        for &i in &s.actuated {
            dev = dev.max((sim.q()[i] - p.q[i]).abs());
        }
        traj.samples.push(sim.sample()?);
    }
    let end_dz = sim.q()[2] - q0[2];
    let kinds = vec![ContactKind::Point; s.feet.len()];
    let ix = crate::sim::indices::indices(&s.model, &traj, &kinds, 0.0, DEFAULT_V_TIP_MAX);
    // perturbations that keep the stance feet on the ground (sim::on_ground)
    let stance = sim.feet_on_ground(&q0)?;
    let cycle = |q: &[f64], v: &[f64]| {
        let (q, v) = sim.onto_ground(&stance, q, v)?;
        sim.cycle_map(&q, &v, 0.0, period)
    };
    let (mult, err) = match monodromy_fd(&s.model, cycle, &q0, &v0, 1e-6) {
        Ok(phi) => (Some(max_floquet_multiplier(&phi)), None),
        Err(e) => (None, Some(e.to_string())),
    };
    Ok(SimCheck {
        period_s: period,
        max_joint_deviation_rad: dev,
        end_height_deviation_m: end_dz,
        max_floquet_multiplier: mult,
        floquet_error: err,
        min_s_h_simulated: ix.s_h_min.map(|(v, _)| v),
        seconds: t0.elapsed().as_secs_f64(),
    })
}

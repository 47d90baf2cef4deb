//! Stability and contact data along an optimized quadruped cycle: the
//! angular-momentum index S_H (eq. 16, `strider_firmware::stability::s_h`) at
//! every grid point, and the contact forces of the stance feet.

use super::Solution;
use crate::sim::indices::quadruped_leg;
use strider_firmware::dynamics::{center_of_mass, centroidal_momentum, forward_kinematics, frame_placement};
use strider_firmware::spatial::Vec3;
use strider_firmware::stability::s_h::{s_h, ShParams, SupportLeg};

/// The swing tip's largest speed `v_tip^max` (m/s) used for S_H when a caller
/// gives none: the foot speed of the built-in quadruped's fastest joint
/// (2.8 rad/s) on its 13 cm leg, rounded.
pub const DEFAULT_V_TIP_MAX: f64 = 0.4;

/// S_H (kg·m²/s) at time `t` (s) of a cycle.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct ShSample {
    /// Time (s).
    pub t: f64,
    /// S_H (kg·m²/s); NaN where it is not defined (fewer than two feet down).
    pub s_h: f64,
}

impl Solution {
    /// S_H over the full cycle at the grid points (the paper's two-leg rule,
    /// forward = world x, `v_tip_max` in m/s). Empty unless every foot is a
    /// quadruped leg (`FL…`, `FR…`, `HL…`, `HR…`).
    pub fn s_h_over_cycle(&self, v_tip_max: f64) -> Vec<ShSample> {
        let s = &*self.tr.s;
        let legs: Vec<_> = s.feet.iter().map(|f| quadruped_leg(f)).collect();
        if s.feet.len() != 4 || legs.iter().any(|l| l.is_none()) {
            return Vec::new();
        }
        let params = ShParams::for_model(&s.model, Vec3::new(1.0, 0.0, 0.0), v_tip_max);
        let mut data = Box::new(crate::robots::RobotData::new());
        self.trajectory(true)
            .iter()
            .map(|p| {
                let ok = forward_kinematics(&s.model, &mut data, &p.q, Some(&p.v), None).is_ok()
                    && center_of_mass(&s.model, &mut data).is_ok()
                    && centroidal_momentum(&s.model, &mut data).is_ok();
                let support: Vec<SupportLeg<f64>> = (0..4)
                    .filter(|&f| p.contacts[f])
                    .filter_map(|f| {
                        let foot = frame_placement(&s.model, &data, s.foot_frames[f]).ok()?.trans;
                        legs[f].map(|leg| SupportLeg { leg, foot })
                    })
                    .collect();
                let v = if ok { s_h(&support, data.com, &data.hg, &params).map(|i| i.value).unwrap_or(f64::NAN) } else { f64::NAN };
                ShSample { t: p.t, s_h: v }
            })
            .collect()
    }

    /// The smallest S_H over the cycle (kg·m²/s), `None` if it is nowhere defined.
    pub fn min_s_h(&self, v_tip_max: f64) -> Option<f64> {
        self.s_h_over_cycle(v_tip_max).iter().map(|x| x.s_h).filter(|x| x.is_finite()).reduce(f64::min)
    }

    /// The contact forces (N, world axes as in [`super::Setup::contact_axes`])
    /// of each foot at the grid points of the optimized (half) cycle, zero in
    /// the air: `(t, forces[foot][axis])`.
    pub fn contact_forces(&self) -> Vec<(f64, Vec<Vec<f64>>)> {
        let tr = &self.tr;
        let s = &*tr.s;
        let nv = s.model.nv();
        let nr = s.rows_per_foot();
        let fs = s.mass * s.g;
        let mut out = Vec::new();
        let mut t0 = 0.0;
        for pv in &tr.phases {
            let tp = self.x[pv.t];
            for k in 0..=pv.n {
                let o = pv.q(2 * k) + 3 * nv;
                let mut f = vec![vec![0.0; nr]; s.feet.len()];
                for (si, &foot) in pv.stance.iter().enumerate() {
                    for r in 0..nr {
                        f[foot][r] = self.x[o + si * nr + r] * fs;
                    }
                }
                out.push((t0 + pv.s(2 * k) * tp, f));
            }
            t0 += tp;
        }
        out
    }
}

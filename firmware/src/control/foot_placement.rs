//! Foot placement: the balance feedback of a trot (Raibert's velocity rule).
//!
//! A gait table fixes where each swing foot lands relative to its hip. With
//! point feet and two feet down (a trot) the contact forces make no moment
//! about the line through the two feet, so no torque law can stop the torso
//! from tipping about that diagonal: an error grows like `cosh(t/√(h/g))`,
//! about 10× in a 0.25 s stance of the built-in quadruped (`h` = 0.12 m).
//! What stops a fall is where the next feet land: under the point the centre
//! of mass is heading for. With `e` the horizontal velocity error of the
//! torso (world axes, m/s) — measured minus planned — each swing foot's
//! landing point moves by
//!
//! `o = k_v · e`  (m, world x and y; `|o|` ≤ `placement_max`),
//!
//! with `k_v` ([`ControlConfig::placement_gain`], s) near `√(h/g)` (the
//! capture-point gain). The planned velocity is what the table's stance feet
//! say: minus the mean velocity of the planned stance feet relative to the
//! torso, `−mean_k J_k,leg q̇_ref`.
//!
//! Levelling: the table's legs are planned under a level torso. Tilted by
//! the small rotation `θ = (φ, θ, 0)` (measured roll and pitch), a leg held
//! at its planned joint angles puts its foot `θ × r` away from where the
//! plan has it (`r` the foot's offset from the torso origin, world), so the
//! feet of the side that dipped reach the ground early and the others too
//! late: measured in the emulator, a trot's new stance pair hung 1–3 mm
//! above the ground after a 0.02 rad tilt while the old pair, planned in
//! swing, still carried the robot, which fell. A swing foot's target
//! therefore also moves by `−λ θ × r` (`λ` =
//! [`ControlConfig::placement_level`]), so it lands where the plan has it in
//! the world.
//!
//! Each foot keeps a world offset `o` (m). In swing it moves towards
//! `k_v e − λ θ × r` through a first-order lag
//! ([`ControlConfig::placement_tau`], s), no faster than
//! [`ControlConfig::placement_speed`] (an impact makes the measured velocity
//! jump; an unlimited lag then whipped a swing knee to 20 rad/s). In stance
//! its horizontal part stays (the foot stays where it landed, the hip passes
//! over it as planned) and its vertical part fades with the same lag, so the
//! stance leg's own angles right the torso (levelling stance legs too
//! cancelled that and doubled the roll rate). Entering Hold or Track resets
//! the offsets. They reach the joints through the leg's 3 × 3 jacobian at
//! the measured posture, `Δq_leg = J_leg⁻¹ o`, `Δq̇_leg = J_leg⁻¹ ȯ`, added to
//! the reference before either torque law. A leg that does not have exactly
//! three joints, or whose jacobian is singular, is left as the table says.
//!
//! **Measured, and why it is off by default.** Until the sixth session
//! every constructed trot fell within one or two cycles, and this did not
//! change that (`k_v` = 0.1 s and `λ` = 1 moved the time to the fall by
//! −0.19 to +0.28 s). Those falls were mostly a simulator fault (swing feet
//! released a few nanometres inside the ground never touched down again;
//! fixed in `strider_host::sim`). On the trots that survive 20 cycles since
//! then, `k_v` = 0.1 s or `λ` = 1 made them end sooner (the overspeed check
//! after a scuff; BENCHMARKS.md, "Emulator"), so both stay 0.

use super::config::ControlConfig;
use super::reference::Reference;
use crate::dynamics::jacobian::point_columns;
use crate::dynamics::{compute_joint_jacobians, forward_kinematics, frame_placement};
use crate::model::{Data, Model, ModelError};
use crate::spatial::{Mat3, Vec3};
use strider_shared::MAX_FEET;

/// An offset this close to its target (m) is at it: the lags end, and with
/// no offset left the placement stops running.
const SNAP: f32 = 1.0e-6;

/// The placement offsets of the feet (world axes, m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FootPlacement {
    offset: [Vec3<f32>; MAX_FEET],
}

impl Default for FootPlacement {
    fn default() -> Self {
        FootPlacement { offset: [Vec3::zeros(); MAX_FEET] }
    }
}

/// One leg's 3 × 3 block: the joint indices (into the reference) and the
/// jacobian columns (world, m/rad) of its foot point.
struct Leg {
    joints: [usize; 3],
    cols: [Vec3<f32>; 3],
    /// The foot point (world, m).
    foot: Vec3<f32>,
}

impl FootPlacement {
    /// No offsets (on entering Hold or Track).
    pub fn reset(&mut self) {
        *self = FootPlacement::default();
    }

    /// The offset of foot `k` (world axes, m).
    pub fn offset(&self, k: usize) -> Vec3<f32> {
        self.offset.get(k).copied().unwrap_or(Vec3::zeros())
    }

    /// One control step: updates the offsets for the measured `q`, `v`
    /// (Bryant base, [`super::Measurement`]) and the table's reference `r`
    /// (its `contacts`: the planned ones), and adds them to `r.q`, `r.qd`.
    /// The feet of `reach` (bit `i`: foot `i`; [`super::touchdown`]) move
    /// down at `reach_speed`, to `reach_max`, instead. Returns whether it
    /// ran (it is off when both its gains are zero, nothing reaches and no
    /// offset is left); then `data` holds the forward kinematics (with `v`)
    /// and joint jacobians at `q`.
    #[allow(clippy::too_many_arguments)]
    pub fn apply<const NB: usize, const NV: usize>(
        &mut self,
        model: &Model<f32, NB, NV>,
        data: &mut Data<f32, NB, NV>,
        config: &ControlConfig,
        foot_frames: &[usize],
        q: &[f32; NV],
        v: &[f32; NV],
        r: &mut Reference,
        reach: u8,
    ) -> Result<bool, ModelError> {
        let left = self.offset.iter().any(|o| o.norm() > 0.0);
        if !(config.placement_gain > 0.0 || config.placement_level > 0.0 || reach != 0 || left) {
            return Ok(false);
        }
        let nv = model.nv();
        forward_kinematics(model, data, q.get(..nv).unwrap_or(&[]), Some(v.get(..nv).unwrap_or(&[])), None)?;
        compute_joint_jacobians(model, data);
        let mut legs: [Option<Leg>; MAX_FEET] = [const { None }; MAX_FEET];
        for (leg, &frame) in legs.iter_mut().zip(foot_frames.iter()) {
            *leg = leg_block(model, data, frame, r.n)?;
        }
        // the planned torso velocity: minus the stance feet's mean velocity
        // relative to the torso under the reference joint rates
        let (mut sum, mut count) = (Vec3::zeros(), 0u32);
        for (k, leg) in legs.iter().enumerate().take(foot_frames.len()) {
            if let (Some(l), true) = (leg, r.contacts & (1 << k) != 0) {
                sum += l.velocity(&r.qd);
                count += 1;
            }
        }
        let g = |x: &[f32; NV], i: usize| x.get(i).copied().unwrap_or(0.0);
        let planned = if count > 0 { sum.scale(-1.0 / count as f32) } else { Vec3::new(g(v, 0), g(v, 1), 0.0) };
        let mut step = Vec3::new(g(v, 0) - planned.x, g(v, 1) - planned.y, 0.0).scale(config.placement_gain.max(0.0));
        let norm = step.norm();
        if norm > config.placement_max && norm > 0.0 {
            step = step.scale(config.placement_max / norm);
        }
        let dt = 1.0 / config.rate_hz.max(1) as f32;
        let lag = config.placement_tau.max(dt);
        let max_move = config.placement_speed.max(0.0) * dt;
        let tilt = Vec3::new(g(q, 3), g(q, 4), 0.0).scale(config.placement_level.max(0.0));
        let base = Vec3::new(g(q, 0), g(q, 1), g(q, 2));
        for (k, (o, leg)) in self.offset.iter_mut().zip(legs.iter()).enumerate().take(foot_frames.len()) {
            let Some(l) = leg else { continue };
            let before = *o;
            if reach & (1 << k) != 0 {
                // a late touchdown: straight down, to `reach_max`
                o.z = (o.z - config.reach_speed.max(0.0) * dt).max(-config.reach_max.max(0.0));
            } else if r.contacts & (1 << k) == 0 {
                // swing: towards the placement step and the levelled height,
                // at most `placement_speed`
                let target = step - tilt.cross(l.foot - base);
                let mut d = (target - *o).scale(dt / lag);
                let n = d.norm();
                if n > max_move && n > 0.0 {
                    d = d.scale(max_move / n);
                }
                *o = if (target - *o).norm() < SNAP { target } else { *o + d };
            } else {
                // stance: the landing point stays; the levelling (or
                // reaching) height fades, so the leg's own angles right the
                // torso again
                o.z = if libm::fabsf(o.z) < SNAP { 0.0 } else { o.z - o.z * (dt / lag).min(1.0) };
            }
            l.add(r, *o, (*o - before).scale(1.0 / dt));
        }
        Ok(true)
    }
}

/// The 3 × 3 leg block of the foot frame `frame`: its joints (indices below
/// `n` into the reference) and their world jacobian columns at the foot.
fn leg_block<const NB: usize, const NV: usize>(model: &Model<f32, NB, NV>, data: &Data<f32, NB, NV>, frame: usize, n: usize) -> Result<Option<Leg>, ModelError> {
    let body = model.frames.get(frame).ok_or(ModelError::NoSuchFrame)?.body;
    let p = frame_placement(model, data, frame)?.trans;
    let mut leg = Leg { joints: [0; 3], cols: [Vec3::zeros(); 3], foot: p };
    let mut found = 0usize;
    let mut ok = true;
    point_columns(model, data, body, p, |c, lin, _| {
        if c < 6 {
            return;
        }
        match (leg.joints.get_mut(found), leg.cols.get_mut(found)) {
            (Some(j), Some(col)) if c - 6 < n => {
                *j = c - 6;
                *col = lin;
                found += 1;
            }
            _ => ok = false,
        }
    });
    Ok(if ok && found == 3 { Some(leg) } else { None })
}

impl Leg {
    fn matrix(&self) -> Mat3<f32> {
        let [a, b, c] = self.cols;
        Mat3::from_cols(a, b, c)
    }

    /// The foot's velocity relative to the torso for the joint rates `qd`.
    fn velocity(&self, qd: &[f32]) -> Vec3<f32> {
        self.joints.iter().zip(self.cols.iter()).fold(Vec3::zeros(), |acc, (j, c)| acc + c.scale(qd.get(*j).copied().unwrap_or(0.0)))
    }

    /// Adds `J⁻¹ dp` to the leg's reference positions and `J⁻¹ dv` to its
    /// rates (nothing if the block is near singular).
    fn add(&self, r: &mut Reference, dp: Vec3<f32>, dv: Vec3<f32>) {
        let m = self.matrix();
        let det = m.det();
        let scale = self.cols.iter().map(|c| c.dot(*c)).fold(0.0f32, f32::max);
        if !(libm::fabsf(det) > 1e-6 * scale * libm::sqrtf(scale)) {
            return;
        }
        let inv = m.adjugate().scale(1.0 / det);
        let (x, xd) = (inv.mul_vec(dp), inv.mul_vec(dv));
        for ((j, dq), dqd) in self.joints.iter().zip([x.x, x.y, x.z]).zip([xd.x, xd.y, xd.z]) {
            if let Some(o) = r.q.get_mut(*j) {
                *o += dq;
            }
            if let Some(o) = r.qd.get_mut(*j) {
                *o += dqd;
            }
        }
    }
}

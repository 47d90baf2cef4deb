//! The generator of `examples/quadruped-trot.json`: a trot for the built-in
//! quadruped, constructed (not optimized) by leg inverse kinematics.
//!
//! Construction: diagonal pairs FL+HR and FR+HL, half a period apart, each
//! leg on the ground for the fraction `duty` of the period (0.5: one diagonal
//! at a time; more: both diagonals down for `(duty − 0.5)·period` twice a
//! cycle); per leg, the foot moves in the sagittal plane of its hip,
//! relative to the hip: in stance straight back from `+stride/2` to
//! `−stride/2` at the standing height (so the body moves forward at
//! `stride / (duty·period)`, `stride / duty` per cycle, if the feet do not
//! slip), in swing forward again along a sin² arch `clearance` high. The flexion and knee angles come from
//! [`leg_below_hip`] (the leg's length hip-to-foot) plus the rotation of the
//! hip that puts the foot at its `x`; abduction stays zero. `qd` is the exact
//! derivative by a central difference of the same continuous curve. The
//! feed-forward torque is the inverse dynamics of the planned motion with the
//! stance feet's forces ([`feed_forward`]), so PD need not carry the weight by
//! its error. Limits are the firmware's actuator limits.

use crate::gait::{GaitTable, HostSample, JointSpec};
use crate::robots::quadruped::{legs, leg_below_hip, STANDING_HEIGHT};
use strider_firmware::control::computed_torque::computed_torque;
use strider_firmware::control::{quadruped, quadruped_link_config, ControlConfig, Reference};
use strider_firmware::model::Data;
use strider_shared::schema::SCHEMA_HASH;
use strider_shared::FORMAT_VERSION;

/// The knobs of the constructed trot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrotParams {
    /// Gait period, s.
    pub period: f64,
    /// Samples per period.
    pub samples: usize,
    /// Foot travel relative to the hip during one stance, m (the body
    /// walks `stride / duty` per cycle).
    pub stride: f64,
    /// Duty factor: the fraction of the period each foot is on the ground
    /// (0.5 ≤ duty < 1; 0.5: the two diagonals alternate with no overlap).
    pub duty: f64,
    /// Foot lift at mid-swing, m.
    pub clearance: f64,
    /// Hip height, m.
    pub height: f64,
    /// Centre of each foot's path ahead of its hip, m. 0 by default: the
    /// centre of mass is 1 cm ahead of the hips' centre (the head), and
    /// moving the feet under it (so the diagonals' support lines pass through
    /// it) made the trot fall in the emulator within 1-2 s under both laws
    /// (measured with `emulate_tune`), against 8+ cycles without it.
    pub foot_x: f64,
    /// Feed-forward torques from the inverse dynamics of the planned motion
    /// ([`feed_forward`]); `false`: zero.
    pub feed_forward: bool,
    /// All four feet stay down the whole period (no swing: a standing table,
    /// with `stride` and `clearance` unused); with `bob` the torso moves up
    /// and down on them.
    pub stand: bool,
    /// Vertical torso oscillation of a standing table, amplitude (m): the
    /// hips at `height + bob · sin(2π t / period)`.
    pub bob: f64,
}

impl TrotParams {
    /// A standing table: four feet down, the torso bobbing by `bob` m at
    /// `period` s (a motion the feet allow: every leg only changes length).
    pub fn standing(bob: f64, period: f64) -> Self {
        TrotParams { stand: true, bob, period, stride: 0.0, clearance: 0.0, ..TrotParams::default() }
    }

    /// The planned forward speed of the torso, m/s.
    pub fn speed(&self) -> f64 {
        if self.stand {
            0.0
        } else {
            self.stride / (self.duty * self.period)
        }
    }

    /// The hip height at time `t`, m, and its rate, m/s.
    fn hip_height(&self, t: f64) -> (f64, f64) {
        let w = 2.0 * std::f64::consts::PI / self.period;
        (self.height + self.bob * (w * t).sin(), self.bob * w * (w * t).cos())
    }
}

/// The example trot: 0.46 s period, 1 cm stride, 4.5 mm clearance, duty
/// 0.5. Chosen by measurement (`emulate_tune` in
/// `tests/tests/emulate_sil.rs`, 20 cycles, both laws) among 45 tables
/// (periods 0.30–0.46 s, clearances 4–5 mm, strides 8–10 mm; see
/// BENCHMARKS.md, "Emulator"): computed torque trotted 20 cycles on 17 of
/// them, PD on 25, both on 6, and this is the one of those 6 on which both
/// walked furthest. The outcome flips between neighbouring tables, and on
/// the same table with round-off-sized changes to the simulator (a search
/// before the last simulator speed-up gave 22, 22 and 14), so it is a
/// working point, not a robust gait.
impl Default for TrotParams {
    fn default() -> Self {
        TrotParams {
            period: 0.46,
            samples: 50,
            stride: 0.01,
            duty: 0.5,
            clearance: 0.0045,
            height: STANDING_HEIGHT,
            foot_x: 0.0,
            feed_forward: true,
            stand: false,
            bob: 0.0,
        }
    }
}

/// The phase offset of each leg (FL, FR, HL, HR): FL+HR together, FR+HL half a period later.
pub const PHASE_OFFSET: [f64; 4] = [0.0, 0.5, 0.5, 0.0];

/// Foot position `(x, z)` relative to the hip, and whether in stance, at the
/// gait phase `s` in [0, 1) of a leg.
pub fn foot_path(p: &TrotParams, s: f64) -> (f64, f64, bool) {
    let s = s.rem_euclid(1.0);
    let duty = p.duty.clamp(0.05, 0.95);
    if s < duty {
        let u = s / duty;
        (p.foot_x + p.stride * (0.5 - u), -p.height, true)
    } else {
        let u = (s - duty) / (1.0 - duty);
        // forward swing: in x the cubic Hermite from −stride/2 to +stride/2
        // whose end slopes are the stance's (−stride per stance, in units of
        // the swing's parameter u: −stride·(1 − duty)/duty), so the foot's
        // velocity is continuous at lift-off and touchdown (finite joint
        // accelerations for the feed-forward); in z a sin² arch (zero
        // vertical speed at lift-off and touchdown)
        let (h00, h10, h01, h11) = (2.0 * u * u * u - 3.0 * u * u + 1.0, u * u * u - 2.0 * u * u + u, -2.0 * u * u * u + 3.0 * u * u, u * u * u - u * u);
        let m = -p.stride * (1.0 - duty) / duty;
        let x = p.foot_x + p.stride * (-0.5 * h00 + 0.5 * h01) + m * (h10 + h11);
        (x, -p.height + p.clearance * (std::f64::consts::PI * u).sin().powi(2), false)
    }
}

/// The 12 joint angles at time `t` in the period.
pub fn joint_angles(p: &TrotParams, t: f64) -> [f64; 12] {
    let mut q = [0.0; 12];
    for (k, leg) in legs().iter().enumerate() {
        let (x, z) = if p.stand { (p.foot_x, -p.hip_height(t).0) } else { let (x, z, _) = foot_path(p, t / p.period + PHASE_OFFSET[k]); (x, z) };
        let r = (x * x + z * z).sqrt();
        let (hip0, knee) = leg_below_hip(leg, r).unwrap_or((0.0, 0.0));
        // rotating the hip by β about y moves a foot below it to x = −r sin β
        let beta = (-x).atan2(-z);
        q[3 * k + 1] = hip0 + beta;
        q[3 * k + 2] = knee;
    }
    q
}

/// Planned contacts at time `t` in the period (bit `k`: foot `k`).
pub fn contacts(p: &TrotParams, t: f64) -> u8 {
    if p.stand {
        return 0b1111;
    }
    (0..4).filter(|k| foot_path(p, t / p.period + PHASE_OFFSET[*k]).2).fold(0u8, |a, k| a | (1 << k))
}

/// The feed-forward joint torques (N·m) at time `t` in the period: the
/// inverse dynamics of the planned motion — the torso level at `height`,
/// moving forward at [`TrotParams::speed`] (what the stance feet's travel
/// relative to the hips means when they do not slip), the joints on the
/// table's `q`, `q̇`, `q̈` (central differences of [`joint_angles`]) — with
/// the stance feet's forces from the firmware's own minimum-norm solve of
/// the base rows ([`computed_torque`] with every feedback gain zero). With
/// two feet down the moment about the line through them is not carried (no
/// pair of point forces makes it): that residual is what [`TrotParams::foot_x`]
/// keeps small.
pub fn feed_forward(p: &TrotParams, t: f64) -> [f64; 12] {
    let h = 1e-4;
    let (q0, qa, qb) = (joint_angles(p, t), joint_angles(p, t + h), joint_angles(p, t - h));
    let Ok(model) = quadruped::model::<f32>() else { return [0.0; 12] };
    let mut config = ControlConfig::for_model(&model);
    (config.ct_kp, config.ct_kd, config.base_kp, config.base_kd, config.ct_joint_pd) = (0.0, 0.0, 0.0, 0.0, 0.0);
    // the table's base moves by the formula above, not by the dynamics
    config.ct_base = strider_firmware::control::BaseAcceleration::Level;
    let mut r = Reference::new();
    r.n = 12;
    r.contacts = contacts(p, t);
    let mut q = [0.0f32; quadruped::NV];
    let mut v = [0.0f32; quadruped::NV];
    let (z, zd) = p.hip_height(t);
    q[0] = (p.speed() * t) as f32;
    q[2] = z as f32;
    v[0] = p.speed() as f32;
    v[2] = zd as f32;
    for j in 0..12 {
        r.q[j] = q0[j] as f32;
        r.qd[j] = ((qa[j] - qb[j]) / (2.0 * h)) as f32;
        r.qdd[j] = ((qa[j] - 2.0 * q0[j] + qb[j]) / (h * h)) as f32;
        q[6 + j] = r.q[j];
        v[6 + j] = r.qd[j];
    }
    let mut data: Box<Data<f32, { quadruped::NB }, { quadruped::NV }>> = Box::default();
    let mut tau = [0.0f32; strider_shared::MAX_JOINTS];
    if computed_torque(&model, &mut data, &config, &r, &q, &v, &quadruped::FOOT_FRAMES, &mut tau).is_err() {
        return [0.0; 12];
    }
    std::array::from_fn(|j| tau[j] as f64)
}

/// The trot table with `p`.
pub fn trot_table(p: &TrotParams) -> GaitTable {
    let cfg = quadruped_link_config(0, [0, 1, 0]).expect("the built-in quadruped builds");
    let joints = quadruped::JOINT_NAMES
        .iter()
        .zip(cfg.actuator_limits.iter())
        .map(|(n, l)| JointSpec { name: n.to_string(), q_min: l.q_min, q_max: l.q_max, qd_max: l.qd_max, tau_max: l.tau_max })
        .collect();
    let h = 1e-5;
    let samples = (0..p.samples)
        .map(|i| {
            let t = p.period * i as f64 / p.samples as f64;
            let q = joint_angles(p, t);
            let (a, b) = (joint_angles(p, t + h), joint_angles(p, t - h));
            let c = contacts(p, t);
            let ff = if p.feed_forward { feed_forward(p, t) } else { [0.0; 12] };
            let limit = |j: usize| cfg.actuator_limits.get(j).map_or(f32::INFINITY, |l| l.tau_max);
            HostSample {
                t: t as f32,
                q: q.iter().map(|x| *x as f32).collect(),
                qd: a.iter().zip(b.iter()).map(|(a, b)| ((a - b) / (2.0 * h)) as f32).collect(),
                tau_ff: ff.iter().enumerate().map(|(j, x)| (*x as f32).clamp(-limit(j), limit(j))).collect(),
                kp: None,
                kd: None,
                contacts: (0..4).map(|k| c & (1 << k) != 0).collect(),
            }
        })
        .collect();
    GaitTable {
        format_version: FORMAT_VERSION,
        schema_hash: SCHEMA_HASH,
        model_hash: quadruped::QUADRUPED.hash(),
        period: p.period as f32,
        repeats: true,
        interpolation: "cubic_hermite".into(),
        joints,
        feet: quadruped::FEET.iter().map(|s| s.to_string()).collect(),
        samples,
    }
}

/// The note written into the example file's `generator` field (ignored by the loader).
pub const GENERATOR_NOTE: &str = "constructed by strider_host::emulate::trot_table::trot_table(&TrotParams::default()) \
(regenerate: STRIDER_WRITE_EXAMPLES=1 cargo test -p strider-host --lib emulate::trot_table): diagonal trot FL+HR / FR+HL, \
duty 0.5, period 0.46 s (50 samples), stride 0.01 m per stance (0.02 m per cycle), 0.0045 m swing clearance (sin² arch), \
swing x a cubic Hermite matching the stance foot speed at lift-off and touchdown, feet placed by leg IK (robots::quadruped::leg_below_hip), \
tau_ff the inverse dynamics of the planned motion (torso level at 0.12 m moving at stride/(duty*period)) with the stance feet's minimum-norm contact forces (firmware computed_torque, gains zero)";

/// The example file's JSON: the table plus a `generator` field.
pub fn example_json() -> String {
    let t = trot_table(&TrotParams::default());
    let mut v = serde_json::to_value(&t).expect("a table serializes");
    if let Some(o) = v.as_object_mut() {
        o.insert("generator".into(), serde_json::Value::String(GENERATOR_NOTE.into()));
    }
    serde_json::to_string_pretty(&v).expect("json") + "\n"
}

#[cfg(test)]
mod tests {
    use super::*;

    fn example_path() -> std::path::PathBuf {
        std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../examples/quadruped-trot.json")
    }

    #[test]
    fn emulate_trot_table_is_valid_and_the_example_file_is_its_output() {
        let t = trot_table(&TrotParams::default());
        let worst = t.samples.iter().flat_map(|s| s.qd.iter().zip(t.joints.iter()).map(|(v, j)| v.abs() / j.qd_max)).fold(0.0f32, f32::max);
        eprintln!("largest |qd| / qd_max = {worst}");
        t.validate().expect("valid");
        t.to_wire().expect("wire");
        let json = example_json();
        if std::env::var("STRIDER_WRITE_EXAMPLES").is_ok() {
            std::fs::write(example_path(), &json).unwrap();
        }
        let on_disk = GaitTable::load(example_path()).expect("examples/quadruped-trot.json loads");
        assert_eq!(on_disk, t, "examples/quadruped-trot.json is stale: regenerate it");
    }

    #[test]
    fn emulate_trot_feed_forward_carries_the_stance_and_stays_within_limits() {
        let p = TrotParams::default();
        let t = trot_table(&p);
        // nothing clamped: every feed-forward strictly inside its limit
        for s in &t.samples {
            for (ff, j) in s.tau_ff.iter().zip(t.joints.iter()) {
                assert!(ff.abs() < 0.9 * j.tau_max, "{ff} at t = {}", s.t);
            }
        }
        // at t = period/8 FL and HR stand, FR and HL swing: the stance knees
        // carry the weight (~0.1 N·m each on this 1.5 kg robot), a swing
        // knee only its light shank
        let ff = feed_forward(&p, p.period / 8.0);
        assert_eq!(contacts(&p, p.period / 8.0), 0b1001);
        for k in [2, 11] {
            assert!(ff[k].abs() > 0.05, "stance knee {k}: {}", ff[k]);
        }
        for k in [5, 8] {
            assert!(ff[k].abs() < 0.2 * ff[2].abs().min(ff[11].abs()), "swing knee {k}: {} vs {:?}", ff[k], ff);
        }
    }

    #[test]
    fn emulate_standing_table_keeps_four_feet_down_and_bobs() {
        let p = TrotParams::standing(0.01, 1.0);
        let t = trot_table(&p);
        t.validate().expect("valid");
        assert!(t.samples.iter().all(|s| s.contacts.iter().all(|c| *c)));
        // a quarter period in, the hips are 1 cm higher: straighter knees
        let (q0, q1) = (joint_angles(&p, 0.0), joint_angles(&p, 0.25));
        for k in [2, 5, 8, 11] {
            assert!(q1[k].abs() < q0[k].abs(), "knee {k}: {} vs {}", q1[k], q0[k]);
        }
        assert!((p.hip_height(0.25).0 - (p.height + 0.01)).abs() < 1e-12);
    }

    #[test]
    fn emulate_trot_feet_follow_the_path() {
        let p = TrotParams::default();
        // at t = 0 FL is at the start of stance: foot x = +stride/2, z = −height
        let q = joint_angles(&p, 0.0);
        let leg = legs()[0];
        let (h, k) = (q[1], q[2]);
        let l1 = 0.0695;
        let x = -(l1 * h.sin() + leg.shank_length * (h + k).sin());
        let z = -(l1 * h.cos() + leg.shank_length * (h + k).cos());
        assert!((x - p.stride / 2.0).abs() < 1e-9, "x {x}");
        assert!((z + p.height).abs() < 1e-9, "z {z}");
    }
}

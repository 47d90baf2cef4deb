//! The built-in quadruped (the host's `robots::quadruped`, AIBO ERS-210 class,
//! 1.5 kg) as constant data, and the controller's numbers for it.
//!
//! The numbers are the host model's own formulas evaluated in `const` context,
//! item for item in the host builder's order (bodies, merged head, frames), so
//! the built model equals the host's; `tests/tests/control_model.rs` checks
//! that against `strider_host::robots::quadruped::quadruped()`.
//!
//! Nine bodies (Bryant free-flyer torso, per leg a universal hip and a knee),
//! `nq = nv = 18`, 12 actuated joints in the order FL, FR, HL, HR ×
//! (abduction, flexion, knee); feet `FL_FOOT`, `FR_FOOT`, `HL_FOOT`, `HR_FOOT`
//! (frames 4, 7, 10, 13).

use super::description::{InertiaDescription, Item, JointKind, LimitsDescription, ModelDescription};
use crate::model::{Model, ModelError};
use crate::scalar::Real;
use core::f64::consts::PI;

/// Moving bodies of the quadruped (the model's body capacity).
pub const NB: usize = 9;
/// Velocity (and, with Bryant angles, configuration) dimension.
pub const NV: usize = 18;
/// Actuated joints.
pub const NJ: usize = 12;
/// Feet.
pub const NFEET: usize = 4;
/// Foot frame names in model (and contact-flag bit) order.
pub const FEET: [&str; NFEET] = ["FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT"];
/// Foot frame indices in the built model, in [`FEET`] order.
pub const FOOT_FRAMES: [usize; NFEET] = [4, 7, 10, 13];
/// Actuated joint names (one per coordinate), in the order of `q[6..]`.
pub const JOINT_NAMES: [&str; NJ] = [
    "FL_HIP_ABD", "FL_HIP_FLEX", "FL_KNEE", "FR_HIP_ABD", "FR_HIP_FLEX", "FR_KNEE", "HL_HIP_ABD", "HL_HIP_FLEX", "HL_KNEE",
    "HR_HIP_ABD", "HR_HIP_FLEX", "HR_KNEE",
];
/// The knees' indices among the actuated joints ([`JOINT_NAMES`] order).
pub const KNEES: [usize; NFEET] = [2, 5, 8, 11];
/// Hip height of the standing posture (m), the host's `STANDING_HEIGHT`.
pub const STANDING_HEIGHT: f64 = 0.12;

const TOTAL_MASS: f64 = 1.5;
const HEAD_MASS: f64 = 0.20;
const THIGH_MASS: f64 = 0.07;
const SHANK_MASS: f64 = 0.03;
const TORSO_MASS: f64 = TOTAL_MASS - HEAD_MASS - 4.0 * (THIGH_MASS + SHANK_MASS);
const HIP_X: f64 = 0.065;
const HIP_Y: f64 = 0.0625;
const THIGH_LENGTH: f64 = 0.0695;
const FRONT_SHANK_LENGTH: f64 = 0.065434;
const HIND_SHANK_LENGTH: f64 = 0.067647;
const HEAD_COM: [f64; 3] = [0.075, 0.0, 0.098];
const TORSO_BOX: [f64; 3] = [0.18, 0.10, 0.08];

const fn deg(d: f64) -> f64 {
    d * PI / 180.0
}
const FLEX_RANGE: (f64, f64) = (deg(-117.0), deg(117.0));
const ABD_RANGE_LEFT: (f64, f64) = (deg(-11.0), deg(89.0));
const KNEE_RANGE_HIND: (f64, f64) = (deg(-27.0), deg(147.0));
const FLEX_SPEED: f64 = 2.8143434;
const ABD_SPEED: f64 = 2.4980025;
const KNEE_SPEED: f64 = 2.8361600;
const EFFORT: f64 = 1.0;

const fn diag(a: f64, b: f64, c: f64) -> [[f64; 3]; 3] {
    [[a, 0.0, 0.0], [0.0, b, 0.0], [0.0, 0.0, c]]
}

const fn cylinder(mass: f64, radius: f64, length: f64, com_z: f64) -> InertiaDescription {
    let t = mass * (3.0 * radius * radius + length * length) / 12.0;
    let a = mass * radius * radius / 2.0;
    InertiaDescription { mass, com: [0.0, 0.0, com_z], inertia: diag(t, t, a) }
}

const TORSO: InertiaDescription = {
    let [bx, by, bz] = TORSO_BOX;
    let s = TORSO_MASS / 12.0;
    InertiaDescription { mass: TORSO_MASS, com: [0.0; 3], inertia: diag((by * by + bz * bz) * s, (bx * bx + bz * bz) * s, (bx * bx + by * by) * s) }
};

const HEAD: InertiaDescription = {
    let r = 0.04;
    let s = 0.4 * HEAD_MASS * r * r;
    InertiaDescription { mass: HEAD_MASS, com: [0.0; 3], inertia: diag(s, s, s) }
};

const UNIVERSAL_XY: JointKind = JointKind::Universal { axis1: [1.0, 0.0, 0.0], axis2: [0.0, 1.0, 0.0] };

/// The five items of one leg: hip body, thigh frame, knee body, shank frame, foot frame.
const fn leg(names: [&'static str; 5], hip_body: usize, front: bool, left: bool) -> [Item; 5] {
    let shank = if front { FRONT_SHANK_LENGTH } else { HIND_SHANK_LENGTH };
    let hip = [if front { HIP_X } else { -HIP_X }, if left { HIP_Y } else { -HIP_Y }, 0.0];
    let abd = if left { ABD_RANGE_LEFT } else { (-ABD_RANGE_LEFT.1, -ABD_RANGE_LEFT.0) };
    let kr = if front { (-KNEE_RANGE_HIND.1, -KNEE_RANGE_HIND.0) } else { KNEE_RANGE_HIND };
    let [hip_name, thigh, knee_name, shank_name, foot] = names;
    [
        Item::Body {
            name: hip_name,
            parent: Some(0),
            joint: UNIVERSAL_XY,
            placement: hip,
            inertia: cylinder(THIGH_MASS, 0.015, THIGH_LENGTH, -0.4 * THIGH_LENGTH),
            limits: Some(LimitsDescription {
                lower: [abd.0, FLEX_RANGE.0],
                upper: [abd.1, FLEX_RANGE.1],
                effort: [EFFORT, EFFORT],
                velocity: [ABD_SPEED, FLEX_SPEED],
            }),
        },
        Item::Frame { name: thigh, body: hip_body, placement: [0.0; 3] },
        Item::Body {
            name: knee_name,
            parent: Some(hip_body),
            joint: JointKind::RevoluteY,
            placement: [0.0, 0.0, -THIGH_LENGTH],
            inertia: cylinder(SHANK_MASS, 0.010, shank, -0.4 * shank),
            limits: Some(LimitsDescription { lower: [kr.0, 0.0], upper: [kr.1, 0.0], effort: [EFFORT, 0.0], velocity: [KNEE_SPEED, 0.0] }),
        },
        Item::Frame { name: shank_name, body: hip_body + 1, placement: [0.0; 3] },
        Item::Frame { name: foot, body: hip_body + 1, placement: [0.0, 0.0, -shank] },
    ]
}

const FL: [Item; 5] = leg(["FL_HIP", "FL_THIGH", "FL_KNEE", "FL_SHANK", "FL_FOOT"], 1, true, true);
const FR: [Item; 5] = leg(["FR_HIP", "FR_THIGH", "FR_KNEE", "FR_SHANK", "FR_FOOT"], 3, true, false);
const HL: [Item; 5] = leg(["HL_HIP", "HL_THIGH", "HL_KNEE", "HL_SHANK", "HL_FOOT"], 5, false, true);
const HR: [Item; 5] = leg(["HR_HIP", "HR_THIGH", "HR_KNEE", "HR_SHANK", "HR_FOOT"], 7, false, false);

const ITEMS: [Item; 23] = {
    let base = [
        Item::Body { name: "root_joint", parent: None, joint: JointKind::FreeFlyerBryant, placement: [0.0; 3], inertia: TORSO, limits: None },
        Item::Frame { name: "torso", body: 0, placement: [0.0; 3] },
        Item::Fixed { name: "head", parent: 0, placement: HEAD_COM, inertia: HEAD },
    ];
    let [b0, b1, b2] = base;
    let [a0, a1, a2, a3, a4] = FL;
    let [c0, c1, c2, c3, c4] = FR;
    let [d0, d1, d2, d3, d4] = HL;
    let [e0, e1, e2, e3, e4] = HR;
    [b0, b1, b2, a0, a1, a2, a3, a4, c0, c1, c2, c3, c4, d0, d1, d2, d3, d4, e0, e1, e2, e3, e4]
};

/// The quadruped's description.
pub const QUADRUPED: ModelDescription = ModelDescription { name: "quadruped", items: &ITEMS };

/// The quadruped model in scalar `T` with exactly its capacities.
pub fn model<T: Real>() -> Result<Model<T, NB, NV>, ModelError> {
    QUADRUPED.build()
}

/// The standing posture's 12 joint angles (rad) in `f32`: no abduction, feet
/// below the hips at [`STANDING_HEIGHT`] (the host's `standing_joint_angles`).
pub fn standing_joint_angles() -> [f32; NJ] {
    let mut q = [0.0f32; NJ];
    for (k, c) in q.chunks_exact_mut(3).enumerate() {
        let front = k < 2;
        let (l1, l2) = (THIGH_LENGTH, if front { FRONT_SHANK_LENGTH } else { HIND_SHANK_LENGTH });
        let h = STANDING_HEIGHT;
        let cos_k = (h * h - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
        let knee = if front { -libm::acos(cos_k) } else { libm::acos(cos_k) };
        let hip = libm::atan2(-l2 * libm::sin(knee), l1 + l2 * libm::cos(knee));
        if let [_, f, kn] = c {
            *f = hip as f32;
            *kn = knee as f32;
        }
    }
    q
}

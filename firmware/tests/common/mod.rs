//! Random models and states for the property tests.
#![allow(dead_code, clippy::indexing_slicing, clippy::unwrap_used, clippy::needless_range_loop)]

use proptest::prelude::*;
use strider_firmware::model::{Joint, Model, NO_PARENT};
use strider_firmware::spatial::{Inertia, Mat3, Se3, Vec3};

pub const NB: usize = 10;
pub const NV: usize = 64;

/// Joint kinds by index, for the generator.
pub fn joint_of(k: u8, axis: Vec3<f64>, axis2: Vec3<f64>) -> Joint<f64> {
    match k % 10 {
        0 => Joint::RevoluteX,
        1 => Joint::RevoluteY,
        2 => Joint::RevoluteZ,
        3 => Joint::Revolute { axis },
        4 => Joint::Prismatic { axis },
        5 => Joint::Universal { axis1: axis, axis2 },
        6 => Joint::Spherical,
        7 => Joint::Planar,
        8 => Joint::FreeFlyer,
        _ => Joint::FreeFlyerBryant,
    }
}

fn unit(v: [f64; 3]) -> Vec3<f64> {
    let a = Vec3::from_array(v);
    let n = a.norm();
    if n < 1e-3 {
        Vec3::new(0.0, 0.0, 1.0)
    } else {
        a.scale(1.0 / n)
    }
}

/// A description of a random body: (parent choice, joint kind, axis, axis2,
/// rotation vector, translation, mass, com, principal moments, inertia rotation,
/// armature of a driven joint, kg·m² or kg: zero for half the bodies).
pub type BodySpec = (u8, u8, [f64; 3], [f64; 3], [f64; 3], [f64; 3], f64, [f64; 3], [f64; 3], [f64; 3], f64);

pub fn body_spec() -> impl Strategy<Value = BodySpec> {
    let v3 = || prop::array::uniform3(-1.0f64..1.0);
    (
        any::<u8>(),
        any::<u8>(),
        v3(),
        v3(),
        v3(),
        v3(),
        0.1f64..3.0,
        v3(),
        prop::array::uniform3(0.01f64..0.2),
        v3(),
        prop_oneof![Just(0.0), 0.0f64..0.3],
    )
}

fn rot(v: [f64; 3]) -> Mat3<f64> {
    let w = Vec3::from_array(v);
    let n = w.norm();
    if n < 1e-9 {
        Mat3::identity()
    } else {
        Mat3::axis_angle(w.scale(1.0 / n), n * 2.0)
    }
}

/// Build a random model in depth-first order from body specs.
pub fn build(specs: &[BodySpec]) -> Model<f64, NB, NV> {
    let mut m = Model::new("random").unwrap();
    let mut path: Vec<usize> = Vec::new(); // current root-to-last path
    for (i, s) in specs.iter().enumerate() {
        let (pc, jk, ax, ax2, rv, tr, mass, com, pm, ir, armature) = *s;
        let parent = if i == 0 || path.is_empty() {
            None
        } else {
            // choose a node on the current path (keeps depth-first order)
            let k = (pc as usize) % (path.len() + 1);
            if k == path.len() {
                None
            } else {
                Some(path[path.len() - 1 - k])
            }
        };
        // principal moments satisfying the triangle inequality
        let (a, b, c) = (pm[0], pm[1], pm[2]);
        let diag = Vec3::new(b + c, a + c, a + b);
        let r = rot(ir);
        let ic = r.congruence(&Mat3::diag(diag));
        let inertia = Inertia::new(mass, Vec3::from_array(com).scale(0.3), ic.symmetrize());
        let a1 = unit(ax);
        // second universal axis orthogonal-ish to the first
        let a2 = unit(a1.cross(unit(ax2)).to_array());
        let mut joint = joint_of(jk, a1, a2);
        if m.nv() + joint.nv() > NV {
            joint = Joint::RevoluteX;
        }
        let placement = Se3::new(rot(rv), Vec3::from_array(tr).scale(0.5));
        let idx = m.add_body(&format!("j{i}"), parent, joint, placement, inertia).unwrap();
        if joint.nv() <= 2 {
            // a second dof's drive a little lighter than the first's
            m.set_armature(idx, &[armature, 0.7 * armature]).unwrap();
        }
        // update the path
        match parent {
            None => path.clear(),
            Some(p) => {
                while let Some(&last) = path.last() {
                    if last == p {
                        break;
                    }
                    path.pop();
                }
            }
        }
        path.push(idx);
        let _ = NO_PARENT;
    }
    m
}

/// A random configuration (unit quaternions where needed), velocity-sized
/// vectors from `x`.
pub fn config(m: &Model<f64, NB, NV>, x: &[f64]) -> Vec<f64> {
    let mut q = vec![0.0; m.nq()];
    m.neutral(&mut q).unwrap();
    let mut v = vec![0.0; m.nv()];
    for (k, vi) in v.iter_mut().enumerate() {
        *vi = x[k % x.len()];
    }
    let mut out = vec![0.0; m.nq()];
    m.integrate(&q, &v, 1.0, &mut out).unwrap();
    out
}

pub fn vecn(m: usize, x: &[f64], off: usize) -> Vec<f64> {
    (0..m).map(|k| x[(k + off) % x.len()]).collect()
}

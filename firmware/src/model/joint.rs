//! Joint types: their configuration spaces, motion subspaces and bias terms.
//!
//! For a joint between a parent body P and its child C, with the joint's
//! placement `X_T` in P (fixed) and the joint transform `M_J(q)`, the child frame
//! is `X_T · M_J(q)`. In the child frame the joint's relative twist is
//! `v_J = S(q) q̇` and its bias acceleration `c_J = Ṡ(q) q̇` (zero for joints
//! whose subspace `S` does not depend on `q`).

use crate::scalar::Real;
use crate::spatial::{Mat3, Motion, Se3, Vec3};

/// The largest `nq` of any joint (the quaternion free-flyer).
pub const MAX_JOINT_NQ: usize = 7;
/// The largest `nv` of any joint (the free-flyers).
pub const MAX_JOINT_NV: usize = 6;

/// A joint type. Axes are unit vectors in the joint frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Joint<T> {
    /// Revolute about x (rad). nq = nv = 1.
    RevoluteX,
    /// Revolute about y (rad). nq = nv = 1.
    RevoluteY,
    /// Revolute about z (rad). nq = nv = 1.
    RevoluteZ,
    /// Revolute about a unit axis (rad). nq = nv = 1.
    Revolute {
        /// Unit axis in the joint frame.
        axis: Vec3<T>,
    },
    /// Prismatic along a unit axis (m). nq = nv = 1.
    Prismatic {
        /// Unit axis in the joint frame.
        axis: Vec3<T>,
    },
    /// Universal (Cardan) joint: a rotation `q₀` about `axis1` (in the parent
    /// joint frame), then `q₁` about `axis2` (in the rotated frame). nq = nv = 2.
    Universal {
        /// First axis, in the joint frame.
        axis1: Vec3<T>,
        /// Second axis, in the frame after the first rotation.
        axis2: Vec3<T>,
    },
    /// Spherical joint: `q` a unit quaternion `(x, y, z, w)`, `v` the angular
    /// velocity in the child frame. nq = 4, nv = 3.
    Spherical,
    /// Planar joint in the sagittal x-z plane: `q = (x, z, θ)` with the child
    /// at `(x, 0, z)` rotated by `θ` about y; `v = q̇`. nq = nv = 3.
    Planar,
    /// Free-flyer, Pinocchio's: `q = (x, y, z, qx, qy, qz, qw)` (position in the
    /// parent, unit quaternion child→parent), `v = [linear; angular]` velocity in
    /// the child frame. nq = 7, nv = 6.
    FreeFlyer,
    /// Free-flyer with Bryant (x-y-z Cardan) angles: `q = (x, y, z, φ, θ, ψ)`,
    /// `R = Rx(φ) Ry(θ) Rz(ψ)`, `v = q̇`. nq = nv = 6. Singular at `θ = ±π/2`.
    FreeFlyerBryant,
}

/// A joint's configuration-dependent quantities, computed by [`Joint::calc`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointState<T> {
    /// The joint transform `M_J(q)` (child in the joint frame).
    pub m: Se3<T>,
    /// The motion subspace: columns `0..nv` of `S(q)`, in the child frame.
    pub s: [Motion<T>; MAX_JOINT_NV],
    /// The joint twist `S q̇` in the child frame.
    pub vj: Motion<T>,
    /// The bias acceleration `Ṡ q̇` in the child frame.
    pub c: Motion<T>,
}

impl<T: Real> JointState<T> {
    /// The state of a joint at rest at the identity.
    pub fn new() -> Self {
        JointState { m: Se3::identity(), s: [Motion::zeros(); MAX_JOINT_NV], vj: Motion::zeros(), c: Motion::zeros() }
    }
}

impl<T: Real> Default for JointState<T> {
    fn default() -> Self {
        Self::new()
    }
}

/// The index (0, 1, 2) of the coordinate axis that `axis` is, if it is one.
#[inline(always)]
fn coordinate_axis<T: Real>(axis: Vec3<T>) -> Option<usize> {
    let (o, z) = (T::one(), T::zero());
    if axis == Vec3::new(o, z, z) {
        Some(0)
    } else if axis == Vec3::new(z, o, z) {
        Some(1)
    } else if axis == Vec3::new(z, z, o) {
        Some(2)
    } else {
        None
    }
}

/// The rotation by `angle` about the unit `axis`: [`Mat3::coordinate_rotation`]
/// when the axis is a coordinate axis (the common case of a universal hip,
/// whose entries then need no products), [`Mat3::axis_angle`] otherwise.
#[inline(always)]
fn axis_rotation<T: Real>(axis: Vec3<T>, angle: T) -> Mat3<T> {
    match coordinate_axis(axis) {
        Some(k) => {
            let (s, c) = angle.sin_cos();
            Mat3::coordinate_rotation(k, s, c)
        }
        None => Mat3::axis_angle(axis, angle),
    }
}

#[inline(always)]
fn at<T: Real>(x: &[T], k: usize) -> T {
    x.get(k).copied().unwrap_or_else(T::zero)
}

impl<T: Real> Joint<T> {
    /// Number of configuration coordinates.
    pub const fn nq(&self) -> usize {
        match self {
            Joint::RevoluteX | Joint::RevoluteY | Joint::RevoluteZ | Joint::Revolute { .. } | Joint::Prismatic { .. } => 1,
            Joint::Universal { .. } => 2,
            Joint::Spherical => 4,
            Joint::Planar => 3,
            Joint::FreeFlyer => 7,
            Joint::FreeFlyerBryant => 6,
        }
    }
    /// Number of velocity coordinates (degrees of freedom).
    pub const fn nv(&self) -> usize {
        match self {
            Joint::RevoluteX | Joint::RevoluteY | Joint::RevoluteZ | Joint::Revolute { .. } | Joint::Prismatic { .. } => 1,
            Joint::Universal { .. } => 2,
            Joint::Spherical => 3,
            Joint::Planar => 3,
            Joint::FreeFlyer | Joint::FreeFlyerBryant => 6,
        }
    }
    /// Whether the joint's subspace is constant and one-dimensional about a
    /// coordinate axis: returns the index (0..6) of `S`'s single nonzero entry.
    #[inline(always)]
    pub fn axis_index(&self) -> Option<usize> {
        match self {
            Joint::RevoluteX => Some(3),
            Joint::RevoluteY => Some(4),
            Joint::RevoluteZ => Some(5),
            _ => None,
        }
    }
    /// A revolute joint about `axis`, choosing the fast path for x, y and z.
    pub fn revolute(axis: Vec3<T>) -> Self {
        let (o, z) = (T::one(), T::zero());
        if axis == Vec3::new(o, z, z) {
            Joint::RevoluteX
        } else if axis == Vec3::new(z, o, z) {
            Joint::RevoluteY
        } else if axis == Vec3::new(z, z, o) {
            Joint::RevoluteZ
        } else {
            Joint::Revolute { axis }
        }
    }
    /// Convert the scalar type through `f64` values.
    pub fn cast<U: Real>(&self) -> Joint<U> {
        match *self {
            Joint::RevoluteX => Joint::RevoluteX,
            Joint::RevoluteY => Joint::RevoluteY,
            Joint::RevoluteZ => Joint::RevoluteZ,
            Joint::Revolute { axis } => Joint::Revolute { axis: axis.cast() },
            Joint::Prismatic { axis } => Joint::Prismatic { axis: axis.cast() },
            Joint::Universal { axis1, axis2 } => Joint::Universal { axis1: axis1.cast(), axis2: axis2.cast() },
            Joint::Spherical => Joint::Spherical,
            Joint::Planar => Joint::Planar,
            Joint::FreeFlyer => Joint::FreeFlyer,
            Joint::FreeFlyerBryant => Joint::FreeFlyerBryant,
        }
    }
    /// The axes of the joint, to validate them (unit length, finite).
    pub(crate) fn axes_ok(&self) -> bool {
        let ok = |a: &Vec3<T>| a.is_finite() && (a.norm() - T::one()).abs() < T::from_f64(1e-6);
        match self {
            Joint::Revolute { axis } | Joint::Prismatic { axis } => ok(axis),
            Joint::Universal { axis1, axis2 } => ok(axis1) && ok(axis2),
            _ => true,
        }
    }

    /// Compute the joint transform, subspace, twist and bias for the joint's
    /// slice of `q` (length `nq`) and of `v` (length `nv`). Missing entries read
    /// as zero; callers check lengths once at the algorithm's entry.
    pub fn calc(&self, q: &[T], v: &[T], js: &mut JointState<T>) {
        self.calc_inline(q, v, js);
    }

    /// [`Joint::calc`] inlined into its caller (the world placements' loop,
    /// which reads the state back at once: its values stay in registers).
    #[inline(always)]
    pub(crate) fn calc_inline(&self, q: &[T], v: &[T], js: &mut JointState<T>) {
        let z = T::zero();
        match *self {
            Joint::RevoluteX | Joint::RevoluteY | Joint::RevoluteZ => {
                let a = at(q, 0);
                let (rot, k) = match self {
                    Joint::RevoluteX => (Mat3::rot_x(a), 0),
                    Joint::RevoluteY => (Mat3::rot_y(a), 1),
                    _ => (Mat3::rot_z(a), 2),
                };
                js.m = Se3::new(rot, Vec3::zeros());
                let e = Vec3::unit(k);
                js.s[0] = Motion::new(Vec3::zeros(), e);
                js.vj = Motion::new(Vec3::zeros(), e.scale(at(v, 0)));
                js.c = Motion::zeros();
            }
            Joint::Revolute { axis } => {
                js.m = Se3::new(Mat3::axis_angle(axis, at(q, 0)), Vec3::zeros());
                js.s[0] = Motion::new(Vec3::zeros(), axis);
                js.vj = Motion::new(Vec3::zeros(), axis.scale(at(v, 0)));
                js.c = Motion::zeros();
            }
            Joint::Prismatic { axis } => {
                js.m = Se3::new(Mat3::identity(), axis.scale(at(q, 0)));
                js.s[0] = Motion::new(axis, Vec3::zeros());
                js.vj = Motion::new(axis.scale(at(v, 0)), Vec3::zeros());
                js.c = Motion::zeros();
            }
            Joint::Universal { axis1, axis2 } => {
                let r1 = axis_rotation(axis1, at(q, 0));
                let (r2, rot) = match coordinate_axis(axis2) {
                    Some(k) => {
                        let (s, c) = at(q, 1).sin_cos();
                        (Mat3::coordinate_rotation(k, s, c), r1.mul_coordinate_rotation(k, s, c))
                    }
                    None => {
                        let r2 = Mat3::axis_angle(axis2, at(q, 1));
                        (r2, r1.mul_mat(&r2))
                    }
                };
                js.m = Se3::new(rot, Vec3::zeros());
                let a1c = r2.tr_mul_vec(axis1);
                js.s[0] = Motion::new(Vec3::zeros(), a1c);
                js.s[1] = Motion::new(Vec3::zeros(), axis2);
                let w1 = a1c.scale(at(v, 0));
                let w2 = axis2.scale(at(v, 1));
                js.vj = Motion::new(Vec3::zeros(), w1 + w2);
                js.c = Motion::new(Vec3::zeros(), w1.cross(w2));
            }
            Joint::Spherical => {
                let rot = Mat3::from_quaternion(at(q, 0), at(q, 1), at(q, 2), at(q, 3));
                js.m = Se3::new(rot, Vec3::zeros());
                for k in 0..3 {
                    if let Some(s) = js.s.get_mut(k) {
                        *s = Motion::new(Vec3::zeros(), Vec3::unit(k));
                    }
                }
                js.vj = Motion::new(Vec3::zeros(), Vec3::new(at(v, 0), at(v, 1), at(v, 2)));
                js.c = Motion::zeros();
            }
            Joint::Planar => {
                let rot = Mat3::rot_y(at(q, 2));
                js.m = Se3::new(rot, Vec3::new(at(q, 0), z, at(q, 1)));
                let ex = rot.tr_mul_vec(Vec3::unit(0));
                let ez = rot.tr_mul_vec(Vec3::unit(2));
                js.s[0] = Motion::new(ex, Vec3::zeros());
                js.s[1] = Motion::new(ez, Vec3::zeros());
                js.s[2] = Motion::new(Vec3::zeros(), Vec3::unit(1));
                let lin = ex.scale(at(v, 0)) + ez.scale(at(v, 1));
                let w = Vec3::unit(1).scale(at(v, 2));
                js.vj = Motion::new(lin, w);
                js.c = Motion::new(-w.cross(lin), Vec3::zeros());
            }
            Joint::FreeFlyer => {
                let rot = Mat3::from_quaternion(at(q, 3), at(q, 4), at(q, 5), at(q, 6));
                js.m = Se3::new(rot, Vec3::new(at(q, 0), at(q, 1), at(q, 2)));
                for (k, s) in js.s.iter_mut().enumerate() {
                    *s = if k < 3 {
                        Motion::new(Vec3::unit(k), Vec3::zeros())
                    } else {
                        Motion::new(Vec3::zeros(), Vec3::unit(k - 3))
                    };
                }
                js.vj = Motion::new(
                    Vec3::new(at(v, 0), at(v, 1), at(v, 2)),
                    Vec3::new(at(v, 3), at(v, 4), at(v, 5)),
                );
                js.c = Motion::zeros();
            }
            Joint::FreeFlyerBryant => {
                let ((sx, cx), (sy, cy), (sz, cz)) = (at(q, 3).sin_cos(), at(q, 4).sin_cos(), at(q, 5).sin_cos());
                // Ry Rz and Rx (Ry Rz) in closed form (Rx mixes rows 1 and 2)
                let ryz = Mat3 { m: [[cy * cz, -(cy * sz), sy], [sz, cz, z], [-(sy * cz), sy * sz, cy]] };
                let (r1, r2) = (ryz.row(1), ryz.row(2));
                let (a1, a2) = (r1.scale(cx) - r2.scale(sx), r1.scale(sx) + r2.scale(cx));
                let rot = Mat3 { m: [ryz.m[0], [a1.x, a1.y, a1.z], [a2.x, a2.y, a2.z]] };
                js.m = Se3::new(rot, Vec3::new(at(q, 0), at(q, 1), at(q, 2)));
                // linear columns: Rᵀ e_k; angular columns: the three rotation axes
                // seen from the child frame.
                for k in 0..3 {
                    if let Some(s) = js.s.get_mut(k) {
                        *s = Motion::new(rot.row(k), Vec3::zeros());
                    }
                }
                let c1 = ryz.row(0); // (Ry Rz)ᵀ e_x
                let c2 = Vec3::new(sz, cz, z); // Rzᵀ e_y
                let c3 = Vec3::unit(2);
                js.s[3] = Motion::new(Vec3::zeros(), c1);
                js.s[4] = Motion::new(Vec3::zeros(), c2);
                js.s[5] = Motion::new(Vec3::zeros(), c3);
                let pd = Vec3::new(at(v, 0), at(v, 1), at(v, 2));
                let lin = rot.tr_mul_vec(pd);
                let w1 = c1.scale(at(v, 3));
                let w2 = c2.scale(at(v, 4));
                let w3 = c3.scale(at(v, 5));
                let w = w1 + w2 + w3;
                js.vj = Motion::new(lin, w);
                js.c = Motion::new(-w.cross(lin), w1.cross(w2 + w3) + w2.cross(w3));
            }
        }
    }

    /// The neutral configuration (zeros; identity quaternions) into `q` (length `nq`).
    pub fn neutral(&self, q: &mut [T]) {
        for x in q.iter_mut() {
            *x = T::zero();
        }
        let w = match self {
            Joint::Spherical => Some(3),
            Joint::FreeFlyer => Some(6),
            _ => None,
        };
        if let Some(x) = w.and_then(|k| q.get_mut(k)) {
            *x = T::one();
        }
    }

    /// `out = q ⊕ v·dt`: move along `v` for `dt` seconds (the SE(3) exponential
    /// of the body twist, right composition, for the quaternion free-flyer; the
    /// SO(3) one for the spherical joint; addition otherwise). Slices of this
    /// joint: `q`, `out` of length `nq`, `v` of length `nv`.
    pub fn integrate(&self, q: &[T], v: &[T], dt: T, out: &mut [T]) {
        match self {
            Joint::Spherical => {
                let w = Vec3::new(at(v, 0), at(v, 1), at(v, 2)).scale(dt);
                let r = quat_mul([at(q, 0), at(q, 1), at(q, 2), at(q, 3)], quat_exp(w));
                write_quat(out, 0, quat_normalize(r));
            }
            Joint::FreeFlyer => {
                let quat = [at(q, 3), at(q, 4), at(q, 5), at(q, 6)];
                let rot = Mat3::from_quaternion(quat[0], quat[1], quat[2], quat[3]);
                let nu = Motion::new(
                    Vec3::new(at(v, 0), at(v, 1), at(v, 2)).scale(dt),
                    Vec3::new(at(v, 3), at(v, 4), at(v, 5)).scale(dt),
                );
                let step = Se3::exp6(&nu);
                let p = Vec3::new(at(q, 0), at(q, 1), at(q, 2)) + rot.mul_vec(step.trans);
                let r = quat_normalize(quat_mul(quat, quat_exp(nu.ang)));
                for (k, o) in out.iter_mut().enumerate().take(3) {
                    *o = p.get(k);
                }
                write_quat(out, 3, r);
            }
            _ => {
                for ((o, qi), vi) in out.iter_mut().zip(q.iter()).zip(v.iter()) {
                    *o = *qi + *vi * dt;
                }
            }
        }
    }

    /// `out = q1 ⊖ q0`: the velocity that [`Joint::integrate`] turns `q0` into
    /// `q1` with in unit time. `out` has length `nv`.
    pub fn difference(&self, q0: &[T], q1: &[T], out: &mut [T]) {
        match self {
            Joint::Spherical => {
                let r0 = Mat3::from_quaternion(at(q0, 0), at(q0, 1), at(q0, 2), at(q0, 3));
                let r1 = Mat3::from_quaternion(at(q1, 0), at(q1, 1), at(q1, 2), at(q1, 3));
                let w = crate::spatial::log3_of(&r0.tr_mul_mat(&r1));
                for (k, o) in out.iter_mut().enumerate().take(3) {
                    *o = w.get(k);
                }
            }
            Joint::FreeFlyer => {
                let m0 = Se3::new(
                    Mat3::from_quaternion(at(q0, 3), at(q0, 4), at(q0, 5), at(q0, 6)),
                    Vec3::new(at(q0, 0), at(q0, 1), at(q0, 2)),
                );
                let m1 = Se3::new(
                    Mat3::from_quaternion(at(q1, 3), at(q1, 4), at(q1, 5), at(q1, 6)),
                    Vec3::new(at(q1, 0), at(q1, 1), at(q1, 2)),
                );
                let nu = m0.inv_compose(&m1).log6().to_array();
                for (o, n) in out.iter_mut().zip(nu.iter()) {
                    *o = *n;
                }
            }
            _ => {
                for ((o, a), b) in out.iter_mut().zip(q0.iter()).zip(q1.iter()) {
                    *o = *b - *a;
                }
            }
        }
    }
}

/// Hamilton product of quaternions `(x, y, z, w)`.
pub fn quat_mul<T: Real>(a: [T; 4], b: [T; 4]) -> [T; 4] {
    let [ax, ay, az, aw] = a;
    let [bx, by, bz, bw] = b;
    [
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ]
}

/// The unit quaternion of the rotation vector `w` (axis × angle).
pub fn quat_exp<T: Real>(w: Vec3<T>) -> [T; 4] {
    let t2 = w.norm_sq();
    let t = t2.sqrt();
    let half = T::from_f64(0.5);
    let (s, c) = if t2 < T::from_f64(1e-12) {
        // sin(t/2)/t ≈ 1/2 - t²/48
        (half - t2 / T::from_f64(48.0), T::one() - t2 / T::from_f64(8.0))
    } else {
        let (sh, ch) = (t * half).sin_cos();
        (sh / t, ch)
    };
    [w.x * s, w.y * s, w.z * s, c]
}

/// Normalize a quaternion to unit length.
pub fn quat_normalize<T: Real>(q: [T; 4]) -> [T; 4] {
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    let inv = T::one() / n;
    [q[0] * inv, q[1] * inv, q[2] * inv, q[3] * inv]
}

fn write_quat<T: Real>(out: &mut [T], at: usize, q: [T; 4]) {
    for (o, v) in out.iter_mut().skip(at).zip(q.iter()) {
        *o = *v;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `c = Ṡ q̇` must equal the finite-difference time derivative of `S(q) q̇`
    /// along `q̇` (with `q̇` held fixed), for every joint with a varying subspace.
    #[test]
    fn bias_is_time_derivative_of_subspace() {
        let joints = [
            Joint::Universal { axis1: Vec3::new(1.0, 0.0, 0.0), axis2: Vec3::new(0.0, 0.6, 0.8) },
            Joint::Planar,
            Joint::FreeFlyerBryant,
        ];
        for j in joints {
            let q = [0.3, -0.4, 0.5, 0.2, -0.7, 0.9];
            let v = [0.7, 0.2, -0.5, 1.1, -0.3, 0.6];
            let (nq, nv) = (j.nq(), j.nv());
            let mut s0 = JointState::new();
            j.calc(&q[..nq], &v[..nv], &mut s0);
            let h = 1e-6;
            let mut qp = [0.0; 6];
            let mut qm = [0.0; 6];
            for k in 0..nq {
                qp[k] = q[k] + h * v[k];
                qm[k] = q[k] - h * v[k];
            }
            let (mut sp, mut sm) = (JointState::new(), JointState::new());
            j.calc(&qp[..nq], &v[..nv], &mut sp);
            j.calc(&qm[..nq], &v[..nv], &mut sm);
            let d = (sp.vj - sm.vj).scale(1.0 / (2.0 * h));
            let e = d - s0.c;
            assert!(e.lin.amax() < 1e-8 && e.ang.amax() < 1e-8, "{j:?}: {d:?} vs {:?}", s0.c);
        }
    }

    #[test]
    fn integrate_then_difference_is_identity() {
        let joints = [Joint::FreeFlyer, Joint::Spherical, Joint::FreeFlyerBryant, Joint::RevoluteY];
        for j in joints {
            let mut q0 = [0.0; 7];
            j.neutral(&mut q0[..j.nq()]);
            if j != Joint::Spherical {
                q0[0] += 0.2;
            }
            let v = [0.3, -0.2, 0.5, 0.4, 0.1, -0.7];
            let mut q1 = [0.0; 7];
            j.integrate(&q0[..j.nq()], &v[..j.nv()], 0.8, &mut q1[..j.nq()]);
            let mut d = [0.0; 6];
            j.difference(&q0[..j.nq()], &q1[..j.nq()], &mut d[..j.nv()]);
            for k in 0..j.nv() {
                assert!((d[k] - 0.8 * v[k]).abs() < 1e-10, "{j:?} {d:?}");
            }
        }
    }
}

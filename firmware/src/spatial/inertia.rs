//! Rigid-body spatial inertia.

use super::{Force, Inertia6, Mat3, Motion, Se3, Vec3};
use crate::scalar::Real;

/// The spatial inertia of a rigid body in some frame: its mass (kg), the
/// position of its centre of mass in that frame (m), and its rotational inertia
/// about the centre of mass in that frame's axes (kg·m²).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertia<T> {
    /// Mass (kg).
    pub mass: T,
    /// Centre of mass (m), in the frame of the inertia.
    pub com: Vec3<T>,
    /// Rotational inertia about the centre of mass (kg·m²), symmetric.
    pub inertia_com: Mat3<T>,
}

impl<T: Real> Inertia<T> {
    /// From mass, centre of mass and rotational inertia about it.
    #[inline]
    pub const fn new(mass: T, com: Vec3<T>, inertia_com: Mat3<T>) -> Self {
        Inertia { mass, com, inertia_com }
    }
    /// The zero inertia (a massless body).
    #[inline]
    pub fn zeros() -> Self {
        Inertia::new(T::zero(), Vec3::zeros(), Mat3::zeros())
    }
    /// `I m`: the momentum of the body moving with the twist `m`.
    #[inline(always)]
    pub fn mul_motion(&self, m: &Motion<T>) -> Force<T> {
        let lin = (m.lin - self.com.cross(m.ang)).scale(self.mass);
        let ang = self.inertia_com.mul_vec(m.ang) + self.com.cross(lin);
        Force::new(lin, ang)
    }
    /// The kinetic energy `½ mᵀ I m` (J) of the body moving with the twist `m`.
    #[inline]
    pub fn kinetic_energy(&self, m: &Motion<T>) -> T {
        m.dot(&self.mul_motion(m)) * T::from_f64(0.5)
    }
    /// The same inertia expressed in the parent frame A, for the placement
    /// `x` of this inertia's frame B in A.
    #[inline]
    pub fn transform_to_parent(&self, x: &Se3<T>) -> Self {
        let i = &self.inertia_com.m;
        // (principal axes along the frame's, as for most link shapes: a third
        // of the products)
        let rot = if i[1][0] == T::zero() && i[2][0] == T::zero() && i[2][1] == T::zero() {
            x.rot.congruence_diag(Vec3::new(i[0][0], i[1][1], i[2][2]))
        } else {
            x.rot.congruence_sym(&self.inertia_com)
        };
        Inertia::new(self.mass, x.act_point(self.com), rot)
    }
    /// The inertia of the union of two bodies (both in the same frame).
    ///
    /// With `d = c₁ − c₂` the parallel-axis terms of both parts about the joint
    /// centre of mass combine into one: `I = I₁ + I₂ + (m₁m₂/m)(|d|² 1 − d dᵀ)`.
    #[inline]
    pub fn add(&self, o: &Self) -> Self {
        let m = self.mass + o.mass;
        if m <= T::zero() {
            // massless parts: only their rotational inertias add
            return Inertia::new(T::zero(), Vec3::zeros(), self.inertia_com + o.inertia_com);
        }
        let inv = T::one() / m;
        let c = (self.com.scale(self.mass) + o.com.scale(o.mass)).scale(inv);
        let d = self.com - o.com;
        let mu = self.mass * o.mass * inv;
        let (dx, dy, dz) = (d.x * mu, d.y * mu, d.z * mu);
        let (xx, yy, zz) = (dx * d.x, dy * d.y, dz * d.z);
        let (xy, xz, yz) = (dx * d.y, dx * d.z, dy * d.z);
        let mut ic = self.inertia_com + o.inertia_com;
        let im = &mut ic.m;
        im[0][0] += yy + zz;
        im[1][1] += xx + zz;
        im[2][2] += xx + yy;
        im[0][1] -= xy;
        im[1][0] -= xy;
        im[0][2] -= xz;
        im[2][0] -= xz;
        im[1][2] -= yz;
        im[2][1] -= yz;
        Inertia::new(m, c, ic)
    }
    /// The general 6×6 block form.
    #[inline]
    pub fn to_inertia6(&self) -> Inertia6<T> {
        let cx = Mat3::skew(self.com);
        Inertia6 {
            m: Mat3::identity().scale(self.mass),
            h: cx.scale(-self.mass),
            j: self.inertia_com - cx.mul_mat(&cx).scale(self.mass),
        }
    }
    /// The rotational inertia about the frame origin (kg·m²).
    pub fn inertia_origin(&self) -> Mat3<T> {
        let cx = Mat3::skew(self.com);
        self.inertia_com - cx.mul_mat(&cx).scale(self.mass)
    }
    /// Whether the inertia is that of a real rigid body: a positive, finite mass
    /// and a symmetric, positive-definite rotational inertia (Sylvester's
    /// criterion). The triangle inequality of the principal moments is not
    /// checked here (the host's `robots::check_inertias` does).
    pub fn is_positive_definite(&self) -> bool {
        if !(self.mass.is_finite() && self.com.is_finite() && self.inertia_com.is_finite()) {
            return false;
        }
        if self.mass <= T::zero() {
            return false;
        }
        let i = &self.inertia_com.m;
        let asym = (i[0][1] - i[1][0]).abs() + (i[0][2] - i[2][0]).abs() + (i[1][2] - i[2][1]).abs();
        let scale = self.inertia_com.amax();
        if asym > scale * T::from_f64(1e-9) {
            return false;
        }
        // Sylvester's criterion.
        let d1 = i[0][0];
        let d2 = i[0][0] * i[1][1] - i[0][1] * i[1][0];
        let d3 = self.inertia_com.det();
        d1 > T::zero() && d2 > T::zero() && d3 > T::zero()
    }
    /// Whether the inertia is valid for a part that is merged into another
    /// body: finite, a non-negative mass and a symmetric positive-semidefinite
    /// rotational inertia (so point masses and massless tensors are accepted).
    pub fn is_positive_semidefinite(&self) -> bool {
        if !(self.mass.is_finite() && self.com.is_finite() && self.inertia_com.is_finite()) {
            return false;
        }
        if self.mass < T::zero() {
            return false;
        }
        let i = &self.inertia_com.m;
        let scale = self.inertia_com.amax();
        let tol = scale * T::from_f64(1e-9);
        let asym = (i[0][1] - i[1][0]).abs() + (i[0][2] - i[2][0]).abs() + (i[1][2] - i[2][1]).abs();
        if asym > tol {
            return false;
        }
        // all principal minors of a PSD matrix are non-negative
        let t2 = tol * scale;
        let m01 = i[0][0] * i[1][1] - i[0][1] * i[1][0];
        let m02 = i[0][0] * i[2][2] - i[0][2] * i[2][0];
        let m12 = i[1][1] * i[2][2] - i[1][2] * i[2][1];
        i[0][0] >= -tol
            && i[1][1] >= -tol
            && i[2][2] >= -tol
            && m01 >= -t2
            && m02 >= -t2
            && m12 >= -t2
            && self.inertia_com.det() >= -t2 * scale
    }
    /// Whether the inertia is exactly zero (a massless placeholder body).
    pub fn is_zero(&self) -> bool {
        self.mass == T::zero() && self.inertia_com.amax() == T::zero()
    }
    /// Convert the scalar type through `f64` values.
    pub fn cast<U: Real>(&self) -> Inertia<U> {
        let mut m = Mat3::<U>::zeros();
        for (ro, ri) in m.m.iter_mut().zip(self.inertia_com.m.iter()) {
            for (o, i) in ro.iter_mut().zip(ri.iter()) {
                *o = U::from_f64(i.to_f64());
            }
        }
        Inertia::new(U::from_f64(self.mass.to_f64()), self.com.cast(), m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn block_form_matches_rigid_product() {
        let i = Inertia::new(
            2.0,
            Vec3::new(0.1, -0.2, 0.3),
            Mat3::from_rows([[0.3, 0.01, 0.02], [0.01, 0.4, -0.03], [0.02, -0.03, 0.5]]),
        );
        let m = Motion::new(Vec3::new(0.3, 1.0, -2.0), Vec3::new(0.5, -0.4, 0.2));
        let a = i.mul_motion(&m);
        let b = i.to_inertia6().mul_motion(&m);
        assert!((a - b).lin.amax() < 1e-14 && (a - b).ang.amax() < 1e-14);
        assert!(i.is_positive_definite());
    }

    #[test]
    fn union_matches_sum_of_block_forms() {
        let a = Inertia::new(1.5, Vec3::new(0.1, -0.2, 0.3), Mat3::from_rows([[0.3, 0.01, 0.02], [0.01, 0.4, -0.03], [0.02, -0.03, 0.5]]));
        let b = Inertia::new(0.7, Vec3::new(-0.4, 0.5, 0.1), Mat3::diag(Vec3::new(0.1, 0.2, 0.25)));
        let u = a.add(&b).to_inertia6();
        let s = a.to_inertia6() + b.to_inertia6();
        assert!((u.m - s.m).amax() < 1e-14 && (u.h - s.h).amax() < 1e-14 && (u.j - s.j).amax() < 1e-14);
    }

    #[test]
    fn transform_matches_block_transform() {
        let i = Inertia::new(
            1.5,
            Vec3::new(0.1, -0.2, 0.3),
            Mat3::from_rows([[0.3, 0.01, 0.02], [0.01, 0.4, -0.03], [0.02, -0.03, 0.5]]),
        );
        let x = Se3::new(Mat3::axis_angle(Vec3::new(0.0, 0.6, 0.8), 0.7), Vec3::new(0.5, 0.2, -0.1));
        let a = i.transform_to_parent(&x).to_inertia6();
        let b = i.to_inertia6().transform_to_parent(&x);
        assert!((a.m - b.m).amax() < 1e-13 && (a.h - b.h).amax() < 1e-13 && (a.j - b.j).amax() < 1e-13);
    }
}

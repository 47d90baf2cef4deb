//! 3×3 matrices (rotations, inertia tensors, cross-product matrices).

use super::Vec3;
use crate::scalar::Real;
use core::ops::{Add, Mul, Neg, Sub};

/// A 3×3 matrix stored by rows: `m[r][c]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mat3<T> {
    /// Rows.
    pub m: [[T; 3]; 3],
}

impl<T: Real> Mat3<T> {
    /// From rows.
    #[inline(always)]
    pub const fn from_rows(m: [[T; 3]; 3]) -> Self {
        Mat3 { m }
    }
    /// From `f64` rows.
    pub fn from_f64(m: [[f64; 3]; 3]) -> Self {
        let mut out = Self::zeros();
        for (ro, ri) in out.m.iter_mut().zip(m.iter()) {
            for (o, i) in ro.iter_mut().zip(ri.iter()) {
                *o = T::from_f64(*i);
            }
        }
        out
    }
    /// The zero matrix.
    #[inline(always)]
    pub fn zeros() -> Self {
        let z = T::zero();
        Mat3 { m: [[z; 3]; 3] }
    }
    /// The identity.
    #[inline(always)]
    pub fn identity() -> Self {
        let (o, z) = (T::one(), T::zero());
        Mat3 { m: [[o, z, z], [z, o, z], [z, z, o]] }
    }
    /// A diagonal matrix.
    #[inline]
    pub fn diag(d: Vec3<T>) -> Self {
        let z = T::zero();
        Mat3 { m: [[d.x, z, z], [z, d.y, z], [z, z, d.z]] }
    }
    /// Row `r` as a vector.
    #[inline(always)]
    pub fn row(&self, r: usize) -> Vec3<T> {
        let [a, b, c] = match r {
            0 => self.m[0],
            1 => self.m[1],
            _ => self.m[2],
        };
        Vec3::new(a, b, c)
    }
    /// Column `c` as a vector.
    #[inline(always)]
    pub fn col(&self, c: usize) -> Vec3<T> {
        let c = if c > 2 { 2 } else { c };
        #[allow(clippy::indexing_slicing)] // c <= 2 by the line above
        Vec3::new(self.m[0][c], self.m[1][c], self.m[2][c])
    }
    /// From three columns.
    #[inline(always)]
    pub fn from_cols(a: Vec3<T>, b: Vec3<T>, c: Vec3<T>) -> Self {
        Mat3 { m: [[a.x, b.x, c.x], [a.y, b.y, c.y], [a.z, b.z, c.z]] }
    }
    /// The skew-symmetric cross-product matrix `[v]×` with `[v]× w = v × w`.
    #[inline(always)]
    pub fn skew(v: Vec3<T>) -> Self {
        let z = T::zero();
        Mat3 { m: [[z, -v.z, v.y], [v.z, z, -v.x], [-v.y, v.x, z]] }
    }
    /// Transpose.
    #[inline(always)]
    pub fn transpose(&self) -> Self {
        let m = &self.m;
        Mat3 {
            m: [[m[0][0], m[1][0], m[2][0]], [m[0][1], m[1][1], m[2][1]], [m[0][2], m[1][2], m[2][2]]],
        }
    }
    /// Matrix times vector.
    #[inline(always)]
    pub fn mul_vec(&self, v: Vec3<T>) -> Vec3<T> {
        let m = &self.m;
        Vec3::new(
            m[0][0] * v.x + m[0][1] * v.y + m[0][2] * v.z,
            m[1][0] * v.x + m[1][1] * v.y + m[1][2] * v.z,
            m[2][0] * v.x + m[2][1] * v.y + m[2][2] * v.z,
        )
    }
    /// Transpose times vector, `selfᵀ v`.
    #[inline(always)]
    pub fn tr_mul_vec(&self, v: Vec3<T>) -> Vec3<T> {
        let m = &self.m;
        Vec3::new(
            m[0][0] * v.x + m[1][0] * v.y + m[2][0] * v.z,
            m[0][1] * v.x + m[1][1] * v.y + m[2][1] * v.z,
            m[0][2] * v.x + m[1][2] * v.y + m[2][2] * v.z,
        )
    }
    /// Matrix product.
    #[inline]
    pub fn mul_mat(&self, o: &Self) -> Self {
        let mut r = Self::zeros();
        for i in 0..3 {
            for j in 0..3 {
                #[allow(clippy::indexing_slicing)] // i, j < 3
                {
                    r.m[i][j] = self.m[i][0] * o.m[0][j] + self.m[i][1] * o.m[1][j] + self.m[i][2] * o.m[2][j];
                }
            }
        }
        r
    }
    /// `selfᵀ o`.
    #[inline]
    pub fn tr_mul_mat(&self, o: &Self) -> Self {
        self.transpose().mul_mat(o)
    }
    /// `R S Rᵀ` for a rotation `R = self` (a change of basis of a tensor).
    #[inline]
    pub fn congruence(&self, s: &Self) -> Self {
        self.mul_mat(s).mul_mat(&self.transpose())
    }
    /// `self · S · selfᵀ` for a symmetric `S` (only its lower triangle and
    /// diagonal are read): the six distinct entries, mirrored, so the result
    /// is exactly symmetric (45 products instead of the 54 of
    /// [`Mat3::congruence`]).
    #[inline]
    pub fn congruence_sym(&self, s: &Self) -> Self {
        let [[s00, _, _], [s10, s11, _], [s20, s21, s22]] = s.m;
        let cols = [Vec3::new(s00, s10, s20), Vec3::new(s10, s11, s21), Vec3::new(s20, s21, s22)];
        let [r0, r1, r2] = [self.row(0), self.row(1), self.row(2)];
        // the rows of a = R S (S symmetric: its rows are its columns)
        let a = |r: Vec3<T>| Vec3::new(r.dot(cols[0]), r.dot(cols[1]), r.dot(cols[2]));
        let (a0, a1, a2) = (a(r0), a(r1), a(r2));
        // (a Rᵀ)_ij = a_i · r_j, for i ≥ j
        let (m00, m10, m11) = (a0.dot(r0), a1.dot(r0), a1.dot(r1));
        let (m20, m21, m22) = (a2.dot(r0), a2.dot(r1), a2.dot(r2));
        Mat3 { m: [[m00, m10, m20], [m10, m11, m21], [m20, m21, m22]] }
    }
    /// [`Mat3::congruence_sym`] for a diagonal `S = diag(d)`: the rows of
    /// `R S` are those of `R` scaled entry by entry (9 products instead of 27;
    /// the same numbers, as the products with the zeros of `S` only added
    /// zeros).
    #[inline]
    pub fn congruence_diag(&self, d: Vec3<T>) -> Self {
        let [r0, r1, r2] = [self.row(0), self.row(1), self.row(2)];
        let a = |r: Vec3<T>| Vec3::new(r.x * d.x, r.y * d.y, r.z * d.z);
        let (a0, a1, a2) = (a(r0), a(r1), a(r2));
        let (m00, m10, m11) = (a0.dot(r0), a1.dot(r0), a1.dot(r1));
        let (m20, m21, m22) = (a2.dot(r0), a2.dot(r1), a2.dot(r2));
        Mat3 { m: [[m00, m10, m20], [m10, m11, m21], [m20, m21, m22]] }
    }
    /// `Rᵀ S R` for a rotation `R = self`.
    #[inline]
    pub fn congruence_tr(&self, s: &Self) -> Self {
        self.transpose().mul_mat(s).mul_mat(self)
    }
    /// Scale every entry.
    #[inline]
    pub fn scale(&self, s: T) -> Self {
        let mut r = *self;
        for row in r.m.iter_mut() {
            for e in row.iter_mut() {
                *e *= s;
            }
        }
        r
    }
    /// Trace.
    #[inline]
    pub fn trace(&self) -> T {
        self.m[0][0] + self.m[1][1] + self.m[2][2]
    }
    /// Determinant.
    #[inline]
    pub fn det(&self) -> T {
        let m = &self.m;
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    }
    /// The adjugate `adj(M) = det(M) M⁻¹`: with the columns `c₁, c₂, c₃`, its
    /// rows are `c₂ × c₃`, `c₃ × c₁`, `c₁ × c₂` (Cramer's rule for all right
    /// sides at once: `M x = b` is `x = adj(M) b / det(M)`).
    #[inline]
    pub fn adjugate(&self) -> Self {
        let (a, b, c) = (self.col(0), self.col(1), self.col(2));
        Mat3::from_cols(b.cross(c), c.cross(a), a.cross(b)).transpose()
    }
    /// The symmetric part `(S + Sᵀ)/2`.
    #[inline]
    pub fn symmetrize(&self) -> Self {
        let half = T::from_f64(0.5);
        (*self + self.transpose()).scale(half)
    }
    /// Rotation by `angle` (rad) about the unit axis `axis` (Rodrigues).
    pub fn axis_angle(axis: Vec3<T>, angle: T) -> Self {
        let (s, c) = angle.sin_cos();
        let t = T::one() - c;
        let (x, y, z) = (axis.x, axis.y, axis.z);
        Mat3 {
            m: [
                [t * x * x + c, t * x * y - s * z, t * x * z + s * y],
                [t * x * y + s * z, t * y * y + c, t * y * z - s * x],
                [t * x * z - s * y, t * y * z + s * x, t * z * z + c],
            ],
        }
    }
    /// The rotation about the coordinate axis `k` (0 = x, 1 = y, anything
    /// else = z) by the angle whose sine and cosine are `s` and `c`.
    #[inline(always)]
    pub fn coordinate_rotation(k: usize, s: T, c: T) -> Self {
        let (o, z) = (T::one(), T::zero());
        match k {
            0 => Mat3 { m: [[o, z, z], [z, c, -s], [z, s, c]] },
            1 => Mat3 { m: [[c, z, s], [z, o, z], [-s, z, c]] },
            _ => Mat3 { m: [[c, -s, z], [s, c, z], [z, z, o]] },
        }
    }
    /// `self · R_k` for the rotation [`Mat3::coordinate_rotation`]`(k, s, c)`:
    /// two columns of `self` rotate into each other (12 products instead of
    /// the 27 of [`Mat3::mul_mat`]).
    #[inline(always)]
    pub fn mul_coordinate_rotation(&self, k: usize, s: T, c: T) -> Self {
        let [c0, c1, c2] = [self.col(0), self.col(1), self.col(2)];
        // R_k maps e_a to c e_a + s e_b and e_b to −s e_a + c e_b, (a, b) the
        // axes after k in cyclic order
        let rot = |pa: Vec3<T>, pb: Vec3<T>| (pa.scale(c) + pb.scale(s), pb.scale(c) - pa.scale(s));
        match k {
            0 => {
                let (a, b) = rot(c1, c2);
                Mat3::from_cols(c0, a, b)
            }
            1 => {
                let (a, b) = rot(c2, c0);
                Mat3::from_cols(b, c1, a)
            }
            _ => {
                let (a, b) = rot(c0, c1);
                Mat3::from_cols(a, b, c2)
            }
        }
    }
    /// Rotation about x by `angle` (rad).
    #[inline]
    pub fn rot_x(angle: T) -> Self {
        let (s, c) = angle.sin_cos();
        let (o, z) = (T::one(), T::zero());
        Mat3 { m: [[o, z, z], [z, c, -s], [z, s, c]] }
    }
    /// Rotation about y by `angle` (rad).
    #[inline]
    pub fn rot_y(angle: T) -> Self {
        let (s, c) = angle.sin_cos();
        let (o, z) = (T::one(), T::zero());
        Mat3 { m: [[c, z, s], [z, o, z], [-s, z, c]] }
    }
    /// Rotation about z by `angle` (rad).
    #[inline]
    pub fn rot_z(angle: T) -> Self {
        let (s, c) = angle.sin_cos();
        let (o, z) = (T::one(), T::zero());
        Mat3 { m: [[c, -s, z], [s, c, z], [z, z, o]] }
    }
    /// The rotation of a unit quaternion `(x, y, z, w)`.
    pub fn from_quaternion(x: T, y: T, z: T, w: T) -> Self {
        let two = T::from_f64(2.0);
        let o = T::one();
        Mat3 {
            m: [
                [o - two * (y * y + z * z), two * (x * y - z * w), two * (x * z + y * w)],
                [two * (x * y + z * w), o - two * (x * x + z * z), two * (y * z - x * w)],
                [two * (x * z - y * w), two * (y * z + x * w), o - two * (x * x + y * y)],
            ],
        }
    }
    /// The unit quaternion `(x, y, z, w)` of a rotation matrix, with `w >= 0` (Shepperd).
    pub fn to_quaternion(&self) -> [T; 4] {
        let m = &self.m;
        let tr = self.trace();
        let (o, h, q) = (T::one(), T::from_f64(0.5), T::from_f64(0.25));
        let mut r = if tr > T::zero() {
            let s = (tr + o).sqrt() * T::from_f64(2.0);
            [(m[2][1] - m[1][2]) / s, (m[0][2] - m[2][0]) / s, (m[1][0] - m[0][1]) / s, q * s]
        } else if m[0][0] > m[1][1] && m[0][0] > m[2][2] {
            let s = (o + m[0][0] - m[1][1] - m[2][2]).sqrt() * T::from_f64(2.0);
            [q * s, (m[0][1] + m[1][0]) / s, (m[0][2] + m[2][0]) / s, (m[2][1] - m[1][2]) / s]
        } else if m[1][1] > m[2][2] {
            let s = (o + m[1][1] - m[0][0] - m[2][2]).sqrt() * T::from_f64(2.0);
            [(m[0][1] + m[1][0]) / s, q * s, (m[1][2] + m[2][1]) / s, (m[0][2] - m[2][0]) / s]
        } else {
            let s = (o + m[2][2] - m[0][0] - m[1][1]).sqrt() * T::from_f64(2.0);
            [(m[0][2] + m[2][0]) / s, (m[1][2] + m[2][1]) / s, q * s, (m[1][0] - m[0][1]) / s]
        };
        let _ = h;
        if r[3] < T::zero() {
            for e in r.iter_mut() {
                *e = -*e;
            }
        }
        r
    }
    /// Whether every entry is finite.
    pub fn is_finite(&self) -> bool {
        self.m.iter().all(|r| r.iter().all(|e| e.is_finite()))
    }
    /// Largest absolute entry.
    pub fn amax(&self) -> T {
        let mut a = T::zero();
        for r in self.m.iter() {
            for e in r.iter() {
                a = a.max(e.abs());
            }
        }
        a
    }
}

impl<T: Real> Add for Mat3<T> {
    type Output = Self;
    #[inline(always)]
    fn add(mut self, o: Self) -> Self {
        for (ra, rb) in self.m.iter_mut().zip(o.m.iter()) {
            for (a, b) in ra.iter_mut().zip(rb.iter()) {
                *a += *b;
            }
        }
        self
    }
}
impl<T: Real> Sub for Mat3<T> {
    type Output = Self;
    #[inline(always)]
    fn sub(mut self, o: Self) -> Self {
        for (ra, rb) in self.m.iter_mut().zip(o.m.iter()) {
            for (a, b) in ra.iter_mut().zip(rb.iter()) {
                *a -= *b;
            }
        }
        self
    }
}
impl<T: Real> Neg for Mat3<T> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.scale(-T::one())
    }
}
impl<T: Real> Mul<Vec3<T>> for Mat3<T> {
    type Output = Vec3<T>;
    #[inline(always)]
    fn mul(self, v: Vec3<T>) -> Vec3<T> {
        self.mul_vec(v)
    }
}
impl<T: Real> Mul for Mat3<T> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        self.mul_mat(&o)
    }
}

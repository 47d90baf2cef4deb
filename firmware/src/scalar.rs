//! The one generic axis of the dynamics core: the scalar type.
//!
//! Every algorithm is generic over [`Real`], which `f32` (the robot), `f64` (the
//! host) and [`Dual`] (forward-mode automatic differentiation, nestable for second
//! derivatives) implement. The trait is deliberately small: field operations,
//! comparisons on the value part, and the handful of elementary functions the
//! dynamics needs. Transcendental functions come from `libm`, except the `f32`
//! sine and cosine ([`sincosf`], single precision throughout), so the same code
//! computes the same numbers with and without `std`.

pub mod sincosf;

use core::fmt::Debug;
use core::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

/// A real scalar: `f32`, `f64` or a dual number over one of them.
///
/// Comparisons (`PartialOrd`) compare value parts only, so branches taken on a
/// dual number are the branches taken on its value.
pub trait Real:
    Copy
    + Debug
    + PartialEq
    + PartialOrd
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + DivAssign
    + 'static
{
    /// Additive identity.
    fn zero() -> Self;
    /// Multiplicative identity.
    fn one() -> Self;
    /// A constant (the derivative part of a dual number is zero).
    fn from_f64(x: f64) -> Self;
    /// The value part as `f64` (the derivative part is dropped).
    fn to_f64(self) -> f64;
    /// Sine (radians).
    fn sin(self) -> Self;
    /// Cosine (radians).
    fn cos(self) -> Self;
    /// Sine and cosine together.
    fn sin_cos(self) -> (Self, Self) {
        (self.sin(), self.cos())
    }
    /// Square root; the derivative at 0 is infinite.
    fn sqrt(self) -> Self;
    /// Absolute value.
    fn abs(self) -> Self;
    /// Four-quadrant arctangent of `self / x`.
    fn atan2(self, x: Self) -> Self;
    /// Arc cosine, argument in [-1, 1].
    fn acos(self) -> Self;
    /// Natural exponential.
    fn exp(self) -> Self;
    /// Natural logarithm.
    fn ln(self) -> Self;
    /// Whether the value (and for dual numbers every derivative) is finite.
    fn is_finite(self) -> bool;
    /// The larger of two values (by value part).
    #[inline]
    fn max(self, other: Self) -> Self {
        if self >= other {
            self
        } else {
            other
        }
    }
    /// The smaller of two values (by value part).
    #[inline]
    fn min(self, other: Self) -> Self {
        if self <= other {
            self
        } else {
            other
        }
    }
    /// The machine epsilon of the underlying floating-point type.
    fn epsilon() -> Self;
    /// `self * self`.
    #[inline]
    fn sq(self) -> Self {
        self * self
    }
}

macro_rules! impl_real_float {
    ($t:ty, $sincos:path, $sin:path, $cos:path, $sqrt:path, $fabs:path, $atan2:path, $acos:path, $exp:path, $ln:path) => {
        impl Real for $t {
            #[inline(always)]
            fn zero() -> Self {
                0.0
            }
            #[inline(always)]
            fn one() -> Self {
                1.0
            }
            #[inline(always)]
            fn from_f64(x: f64) -> Self {
                x as $t
            }
            #[inline(always)]
            fn to_f64(self) -> f64 {
                self as f64
            }
            #[inline(always)]
            fn sin(self) -> Self {
                $sin(self)
            }
            #[inline(always)]
            fn cos(self) -> Self {
                $cos(self)
            }
            #[inline(always)]
            fn sin_cos(self) -> (Self, Self) {
                $sincos(self)
            }
            #[inline(always)]
            fn sqrt(self) -> Self {
                $sqrt(self)
            }
            #[inline(always)]
            fn abs(self) -> Self {
                $fabs(self)
            }
            #[inline(always)]
            fn atan2(self, x: Self) -> Self {
                $atan2(self, x)
            }
            #[inline(always)]
            fn acos(self) -> Self {
                $acos(self)
            }
            #[inline(always)]
            fn exp(self) -> Self {
                $exp(self)
            }
            #[inline(always)]
            fn ln(self) -> Self {
                $ln(self)
            }
            #[inline(always)]
            fn is_finite(self) -> bool {
                <$t>::is_finite(self)
            }
            #[inline(always)]
            fn epsilon() -> Self {
                <$t>::EPSILON
            }
        }
    };
}

impl_real_float!(
    f64,
    libm::sincos,
    libm::sin,
    libm::cos,
    libm::sqrt,
    libm::fabs,
    libm::atan2,
    libm::acos,
    libm::exp,
    libm::log
);
// f32: sine and cosine in single precision (libm's are f64 inside, which a
// Cortex-M4F runs in software); the rest from libm
impl_real_float!(
    f32,
    sincosf::sincosf,
    sincosf::sinf,
    sincosf::cosf,
    libm::sqrtf,
    libm::fabsf,
    libm::atan2f,
    libm::acosf,
    libm::expf,
    libm::logf
);

/// A dual number `re + Σ eps[k] ε_k` with `N` independent infinitesimal
/// directions (`ε_j ε_k = 0`): forward-mode automatic differentiation.
///
/// Seed direction `k` of an input with `eps[k] = 1`; after any computation the
/// output's `eps[k]` is its exact partial derivative along that direction.
/// `Dual<Dual<f64, 1>, N>` gives exact second derivatives (Hessian-vector
/// products) because `Dual<T, N>` is itself [`Real`] for any [`Real`] `T`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual<T, const N: usize> {
    /// The value part.
    pub re: T,
    /// The derivative along each of the `N` directions.
    pub eps: [T; N],
}

impl<T: Real, const N: usize> Dual<T, N> {
    /// A constant: every derivative is zero.
    #[inline]
    pub fn constant(re: T) -> Self {
        Dual { re, eps: [T::zero(); N] }
    }
    /// An independent variable, seeded along direction `k` (`k >= N` seeds nothing).
    #[inline]
    pub fn variable(re: T, k: usize) -> Self {
        let mut d = Self::constant(re);
        if let Some(e) = d.eps.get_mut(k) {
            *e = T::one();
        }
        d
    }
    /// The chain rule for a function with value `f` and derivative `df` at `re`.
    #[inline(always)]
    fn chain(self, f: T, df: T) -> Self {
        let mut eps = self.eps;
        for e in eps.iter_mut() {
            *e *= df;
        }
        Dual { re: f, eps }
    }
}

impl<T: Real, const N: usize> PartialOrd for Dual<T, N> {
    #[inline]
    fn partial_cmp(&self, other: &Self) -> Option<core::cmp::Ordering> {
        self.re.partial_cmp(&other.re)
    }
}

impl<T: Real, const N: usize> Add for Dual<T, N> {
    type Output = Self;
    #[inline(always)]
    fn add(mut self, o: Self) -> Self {
        self.re += o.re;
        for (a, b) in self.eps.iter_mut().zip(o.eps.iter()) {
            *a += *b;
        }
        self
    }
}
impl<T: Real, const N: usize> Sub for Dual<T, N> {
    type Output = Self;
    #[inline(always)]
    fn sub(mut self, o: Self) -> Self {
        self.re -= o.re;
        for (a, b) in self.eps.iter_mut().zip(o.eps.iter()) {
            *a -= *b;
        }
        self
    }
}
impl<T: Real, const N: usize> Mul for Dual<T, N> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        let mut eps = self.eps;
        for (a, b) in eps.iter_mut().zip(o.eps.iter()) {
            *a = *a * o.re + self.re * *b;
        }
        Dual { re: self.re * o.re, eps }
    }
}
impl<T: Real, const N: usize> Div for Dual<T, N> {
    type Output = Self;
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        let inv = T::one() / o.re;
        let re = self.re * inv;
        let mut eps = self.eps;
        for (a, b) in eps.iter_mut().zip(o.eps.iter()) {
            *a = (*a - re * *b) * inv;
        }
        Dual { re, eps }
    }
}
impl<T: Real, const N: usize> Neg for Dual<T, N> {
    type Output = Self;
    #[inline(always)]
    fn neg(mut self) -> Self {
        self.re = -self.re;
        for a in self.eps.iter_mut() {
            *a = -*a;
        }
        self
    }
}
impl<T: Real, const N: usize> AddAssign for Dual<T, N> {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}
impl<T: Real, const N: usize> SubAssign for Dual<T, N> {
    #[inline(always)]
    fn sub_assign(&mut self, o: Self) {
        *self = *self - o;
    }
}
impl<T: Real, const N: usize> MulAssign for Dual<T, N> {
    #[inline(always)]
    fn mul_assign(&mut self, o: Self) {
        *self = *self * o;
    }
}
impl<T: Real, const N: usize> DivAssign for Dual<T, N> {
    #[inline(always)]
    fn div_assign(&mut self, o: Self) {
        *self = *self / o;
    }
}

impl<T: Real, const N: usize> Real for Dual<T, N> {
    #[inline(always)]
    fn zero() -> Self {
        Self::constant(T::zero())
    }
    #[inline(always)]
    fn one() -> Self {
        Self::constant(T::one())
    }
    #[inline(always)]
    fn from_f64(x: f64) -> Self {
        Self::constant(T::from_f64(x))
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self.re.to_f64()
    }
    #[inline]
    fn sin(self) -> Self {
        let (s, c) = self.re.sin_cos();
        self.chain(s, c)
    }
    #[inline]
    fn cos(self) -> Self {
        let (s, c) = self.re.sin_cos();
        self.chain(c, -s)
    }
    #[inline]
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = self.re.sin_cos();
        (self.chain(s, c), self.chain(c, -s))
    }
    #[inline]
    fn sqrt(self) -> Self {
        let r = self.re.sqrt();
        let two = T::one() + T::one();
        self.chain(r, T::one() / (two * r))
    }
    #[inline]
    fn abs(self) -> Self {
        if self.re < T::zero() {
            -self
        } else {
            self
        }
    }
    #[inline]
    fn atan2(self, x: Self) -> Self {
        // d atan2(y, x) = (x dy - y dx) / (x² + y²)
        let re = self.re.atan2(x.re);
        let inv = T::one() / (x.re * x.re + self.re * self.re);
        let mut eps = self.eps;
        for (a, b) in eps.iter_mut().zip(x.eps.iter()) {
            *a = (x.re * *a - self.re * *b) * inv;
        }
        Dual { re, eps }
    }
    #[inline]
    fn acos(self) -> Self {
        let d = -T::one() / (T::one() - self.re * self.re).sqrt();
        self.chain(self.re.acos(), d)
    }
    #[inline]
    fn exp(self) -> Self {
        let e = self.re.exp();
        self.chain(e, e)
    }
    #[inline]
    fn ln(self) -> Self {
        self.chain(self.re.ln(), T::one() / self.re)
    }
    #[inline]
    fn is_finite(self) -> bool {
        self.re.is_finite() && self.eps.iter().all(|e| e.is_finite())
    }
    #[inline(always)]
    fn epsilon() -> Self {
        Self::constant(T::epsilon())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    type D = Dual<f64, 2>;

    #[test]
    fn product_and_quotient_rules() {
        let x = D::variable(1.5, 0);
        let y = D::variable(-0.7, 1);
        let f = x * y / (x + y.sin());
        // finite differences
        let g = |a: f64, b: f64| a * b / (a + libm::sin(b));
        let h = 1e-6;
        let dx = (g(1.5 + h, -0.7) - g(1.5 - h, -0.7)) / (2.0 * h);
        let dy = (g(1.5, -0.7 + h) - g(1.5, -0.7 - h)) / (2.0 * h);
        assert!((f.eps[0] - dx).abs() < 1e-8);
        assert!((f.eps[1] - dy).abs() < 1e-8);
    }

    #[test]
    fn elementary_functions_match_finite_differences() {
        type Pair = (fn(D) -> D, fn(f64) -> f64);
        let funcs: [Pair; 6] = [
            (|x| x.sqrt(), libm::sqrt),
            (|x| x.exp(), libm::exp),
            (|x| x.ln(), libm::log),
            (|x| (x * D::from_f64(0.3)).acos(), |x| libm::acos(0.3 * x)),
            (|x| x.cos(), libm::cos),
            (|x| x.atan2(D::from_f64(0.4)), |x| libm::atan2(x, 0.4)),
        ];
        for (fd, ff) in funcs {
            let x0 = 0.8;
            let d = fd(D::variable(x0, 0)).eps[0];
            let h = 1e-6;
            let fdiff = (ff(x0 + h) - ff(x0 - h)) / (2.0 * h);
            assert!((d - fdiff).abs() < 1e-7, "{d} vs {fdiff}");
        }
    }

    #[test]
    fn nested_duals_give_second_derivatives() {
        type DD = Dual<Dual<f64, 1>, 1>;
        // f(x) = x³ sin x ; f'' = 6x sin x + 6x² cos x - x³ sin x
        let x0 = 0.9;
        let x = DD { re: Dual { re: x0, eps: [1.0] }, eps: [Dual { re: 1.0, eps: [0.0] }] };
        let f = x * x * x * x.sin();
        let exact = 6.0 * x0 * libm::sin(x0) + 6.0 * x0 * x0 * libm::cos(x0)
            - x0 * x0 * x0 * libm::sin(x0);
        assert!((f.eps[0].eps[0] - exact).abs() < 1e-12);
    }
}

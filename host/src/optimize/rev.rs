//! Forward-over-reverse automatic differentiation for the Hessian of the
//! Lagrangian: a scalar [`Rev`] whose operations are recorded on a
//! thread-local tape, with values and partial derivatives in [`D8`] dual
//! numbers.
//!
//! One evaluation of a block's function on [`Rev`] inputs, whose dual parts
//! seed up to [`CHUNK`] directions `e_k`, records the tape; one reverse sweep
//! from the weighted outputs `Σ_r w_r f_r` then gives, in every input's
//! adjoint, the gradient of the weighted sum (value part) and the Hessian
//! columns `H e_k` (dual parts). A block with `n` nonlinear inputs needs
//! `⌈c / 8⌉` such passes, where `c` is the size of a vertex cover of the
//! Hessian's nonzero pattern (every nonzero `H_ij` has `i` or `j` in the
//! cover), instead of one `Dual<Dual<f64, 8>, 8>` pass per pair of 8-input
//! chunks.
//!
//! The firmware's dynamics are generic over [`Real`], so the same code runs on
//! [`Rev`] unchanged. Constants (model parameters, `T::zero()`, and products
//! with an exact zero) are not recorded. The tape belongs to the thread: each
//! Hessian worker has its own.

use super::ad::{CHUNK, D8};
use core::cmp::Ordering;
use core::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};
use std::cell::RefCell;
use strider_firmware::scalar::Real;

/// The index of a value that is not on the tape (a constant).
const NONE: u32 = u32::MAX;

/// A recorded scalar: its value (with up to [`CHUNK`] forward tangents) and
/// its node on the thread's tape ([`NONE`] for a constant).
#[derive(Clone, Copy, Debug)]
pub struct Rev {
    /// The value and its forward tangents.
    pub v: D8,
    i: u32,
}

/// One operation: up to two operands and the partial derivatives of the
/// result with respect to them (themselves dual numbers, so that the reverse
/// sweep carries the tangents).
#[derive(Clone, Copy)]
struct Node {
    p: [u32; 2],
    d: [D8; 2],
}

thread_local! {
    static TAPE: RefCell<Vec<Node>> = const { RefCell::new(Vec::new()) };
}

#[inline(always)]
fn record(v: D8, p: [u32; 2], d: [D8; 2]) -> Rev {
    let i = TAPE.with(|t| {
        let mut t = t.borrow_mut();
        t.push(Node { p, d });
        t.len() - 1
    });
    Rev { v, i: i as u32 }
}

#[inline(always)]
fn is_zero(x: &D8) -> bool {
    x.re == 0.0 && x.eps.iter().all(|e| *e == 0.0)
}

impl Rev {
    /// A constant: not recorded, no adjoint.
    #[inline(always)]
    pub fn constant(v: D8) -> Self {
        Rev { v, i: NONE }
    }

    /// Whether the value is recorded (depends on an input).
    #[inline(always)]
    pub fn is_recorded(self) -> bool {
        self.i != NONE
    }

    /// A unary operation with value `v` and derivative `d`.
    #[inline(always)]
    fn unary(self, v: D8, d: D8) -> Self {
        if self.i == NONE {
            Rev::constant(v)
        } else {
            record(v, [self.i, NONE], [d, D8::zero()])
        }
    }

    /// A binary operation with value `v` and partials `da`, `db`.
    #[inline(always)]
    fn binary(self, o: Self, v: D8, da: D8, db: D8) -> Self {
        match (self.i == NONE, o.i == NONE) {
            (true, true) => Rev::constant(v),
            (false, true) => record(v, [self.i, NONE], [da, D8::zero()]),
            (true, false) => record(v, [o.i, NONE], [db, D8::zero()]),
            (false, false) => record(v, [self.i, o.i], [da, db]),
        }
    }
}

/// The thread's tape: start a recording, create its inputs, and sweep back.
pub struct Tape;

impl Tape {
    /// Forget the thread's recording (values of an earlier recording must not
    /// be used after this).
    pub fn clear() {
        TAPE.with(|t| t.borrow_mut().clear());
    }

    /// A new independent input with value (and seeded tangents) `v`; inputs
    /// created first, right after [`Tape::clear`], have tape indices
    /// `0, 1, 2, …` in their order of creation.
    pub fn input(v: D8) -> Rev {
        record(v, [NONE, NONE], [D8::zero(), D8::zero()])
    }

    /// The number of operations recorded.
    pub fn len() -> usize {
        TAPE.with(|t| t.borrow().len())
    }

    /// The reverse sweep from `Σ_r w[r] out[r]`: `adj[i]` (one per tape node,
    /// resized here) is the derivative of the weighted sum with respect to
    /// node `i`, carrying the forward tangents. For an input node, the value
    /// part is the gradient's component and `eps[k]` the Hessian column of
    /// the seeded direction `k`.
    pub fn sweep(out: &[Rev], w: &[f64], adj: &mut Vec<D8>) {
        TAPE.with(|t| {
            let t = t.borrow();
            let n = t.len();
            adj.clear();
            adj.resize(n, D8::zero());
            for (o, &wr) in out.iter().zip(w) {
                if let Some(a) = adj.get_mut(o.i as usize) {
                    a.re += wr;
                }
            }
            for k in (0..n).rev() {
                let a = adj[k];
                if is_zero(&a) {
                    continue;
                }
                let node = &t[k];
                for j in 0..2 {
                    let p = node.p[j] as usize;
                    // NONE, and (defensively) indices of an older recording
                    if p < k {
                        adj[p] += node.d[j] * a;
                    }
                }
            }
        });
    }
}

/// Inputs of a block as [`Rev`] numbers for one forward-over-reverse pass:
/// `vars` (positions into `z`) become tape inputs, in order, so that input
/// `vars[p]` has tape index `p`; those at the positions `seeds[k]` (indices
/// into `vars`) carry tangent direction `k`; every other input is a constant.
pub fn seeded_inputs(z: &[f64], vars: &[usize], seeds: &[usize], zr: &mut Vec<Rev>) {
    Tape::clear();
    zr.clear();
    zr.extend(z.iter().map(|&x| Rev::constant(D8::constant(x))));
    for (p, &i) in vars.iter().enumerate() {
        let mut v = D8::constant(z[i]);
        for (k, &s) in seeds.iter().enumerate().take(CHUNK) {
            if s == p {
                v.eps[k] = 1.0;
            }
        }
        zr[i] = Tape::input(v);
    }
}

impl PartialEq for Rev {
    #[inline]
    fn eq(&self, o: &Self) -> bool {
        self.v == o.v
    }
}

impl PartialOrd for Rev {
    #[inline]
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        self.v.re.partial_cmp(&o.v.re)
    }
}

impl Add for Rev {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        self.binary(o, self.v + o.v, D8::one(), D8::one())
    }
}

impl Sub for Rev {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        self.binary(o, self.v - o.v, D8::one(), -D8::one())
    }
}

impl Mul for Rev {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        let v = self.v * o.v;
        // a product with an exact constant zero is the constant zero
        if (self.i == NONE && is_zero(&self.v)) || (o.i == NONE && is_zero(&o.v)) {
            return Rev::constant(v);
        }
        self.binary(o, v, o.v, self.v)
    }
}

impl Div for Rev {
    type Output = Self;
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        let inv = D8::one() / o.v;
        let v = self.v * inv;
        if self.i == NONE && is_zero(&self.v) {
            return Rev::constant(v);
        }
        self.binary(o, v, inv, -(v * inv))
    }
}

impl Neg for Rev {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.unary(-self.v, -D8::one())
    }
}

impl AddAssign for Rev {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}
impl SubAssign for Rev {
    #[inline(always)]
    fn sub_assign(&mut self, o: Self) {
        *self = *self - o;
    }
}
impl MulAssign for Rev {
    #[inline(always)]
    fn mul_assign(&mut self, o: Self) {
        *self = *self * o;
    }
}
impl DivAssign for Rev {
    #[inline(always)]
    fn div_assign(&mut self, o: Self) {
        *self = *self / o;
    }
}

impl Real for Rev {
    #[inline(always)]
    fn zero() -> Self {
        Rev::constant(D8::zero())
    }
    #[inline(always)]
    fn one() -> Self {
        Rev::constant(D8::one())
    }
    #[inline(always)]
    fn from_f64(x: f64) -> Self {
        Rev::constant(D8::from_f64(x))
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self.v.re
    }
    #[inline]
    fn sin(self) -> Self {
        let (s, c) = self.v.sin_cos();
        self.unary(s, c)
    }
    #[inline]
    fn cos(self) -> Self {
        let (s, c) = self.v.sin_cos();
        self.unary(c, -s)
    }
    #[inline]
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = self.v.sin_cos();
        (self.unary(s, c), self.unary(c, -s))
    }
    #[inline]
    fn sqrt(self) -> Self {
        let r = self.v.sqrt();
        self.unary(r, D8::from_f64(0.5) / r)
    }
    #[inline]
    fn abs(self) -> Self {
        if self.v.re < 0.0 {
            -self
        } else {
            self
        }
    }
    #[inline]
    fn atan2(self, x: Self) -> Self {
        // d atan2(y, x) = (x dy − y dx) / (x² + y²)
        let inv = D8::one() / (x.v * x.v + self.v * self.v);
        self.binary(x, self.v.atan2(x.v), x.v * inv, -(self.v * inv))
    }
    #[inline]
    fn acos(self) -> Self {
        let d = -(D8::one() / (D8::one() - self.v * self.v).sqrt());
        self.unary(self.v.acos(), d)
    }
    #[inline]
    fn exp(self) -> Self {
        let e = self.v.exp();
        self.unary(e, e)
    }
    #[inline]
    fn ln(self) -> Self {
        self.unary(self.v.ln(), D8::one() / self.v)
    }
    #[inline]
    fn is_finite(self) -> bool {
        self.v.is_finite()
    }
    #[inline(always)]
    fn epsilon() -> Self {
        Rev::constant(D8::epsilon())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `f(x, y, z)` of every elementary operation; its Hessian by the tape
    /// against central differences of its analytic gradient.
    fn f<T: Real>(x: T, y: T, z: T) -> T {
        let a = x * y.sin() + (z * z + T::one()).sqrt() / (x - T::from_f64(3.0));
        let b = (y * T::from_f64(0.3)).atan2(z + T::from_f64(2.0)) * x.cos().exp();
        let c = ((x * T::from_f64(0.2)).acos() - (y * y + T::one()).ln()).abs() * (-z);
        a + b * c - T::zero() * x
    }

    #[test]
    fn hessian_of_elementary_operations_matches_second_order_duals() {
        use strider_firmware::scalar::Dual;
        type D2 = Dual<Dual<f64, 3>, 3>;
        let p = [0.7, -0.4, 1.3];
        // second-order forward duals: the reference
        let dv = |i: usize| {
            let mut d = D2::constant(Dual::constant(p[i]));
            d.re.eps[i] = 1.0;
            d.eps[i].re = 1.0;
            d
        };
        let h2 = f(dv(0), dv(1), dv(2));
        // the tape: one pass, all three directions seeded
        let mut zr = Vec::new();
        seeded_inputs(&p, &[0, 1, 2], &[0, 1, 2], &mut zr);
        let out = f(zr[0], zr[1], zr[2]);
        assert!(Tape::len() > 3, "operations were recorded");
        let mut adj = Vec::new();
        Tape::sweep(&[out], &[2.0], &mut adj);
        for (i, a) in adj.iter().enumerate().take(3) {
            let g = a.re;
            assert!((g - 2.0 * h2.re.eps[i]).abs() < 1e-12, "gradient {i}: {g} vs {}", 2.0 * h2.re.eps[i]);
            for k in 0..3 {
                let h = a.eps[k];
                let r = 2.0 * h2.eps[k].eps[i];
                assert!((h - r).abs() < 1e-12 * (1.0 + r.abs()), "H[{i}][{k}]: {h} vs {r}");
            }
        }
        assert!((out.v.re - h2.re.re).abs() < 1e-15);
    }

    #[test]
    fn constants_and_exact_zero_products_are_not_recorded() {
        let mut zr = Vec::new();
        seeded_inputs(&[1.0, 2.0], &[0], &[0], &mut zr);
        let before = Tape::len();
        let c = zr[1] * zr[1] + Rev::from_f64(3.0);
        assert!(!c.is_recorded());
        let z = zr[0] * Rev::zero();
        assert!(!z.is_recorded());
        assert_eq!(Tape::len(), before);
        let y = zr[0] * zr[1];
        assert!(y.is_recorded());
        assert_eq!(Tape::len(), before + 1);
    }
}

//! Dispatch on a small run-time length to code unrolled for that length, and
//! the dense Cholesky factor and solve of the Delassus matrix built on it.
//!
//! The dense pieces of the held-contact solve (the rows of the sparse
//! factor, a foot's chain of dofs, the Delassus matrix of a few feet) are a
//! handful of entries long. A loop of a few iterations spends more
//! instructions on its control, bounds and vector prologue than on its
//! arithmetic; [`with_len!`] instead calls a body that is compiled once per
//! length with the length a constant, so the compiler unrolls it completely.

/// `with_len!(n, N => body, _ => fallback)`: evaluates `body` with the
/// constant `N` equal to `n` for `n` in `1..=12`, `fallback` otherwise.
macro_rules! with_len {
    ($n:expr, $N:ident => $body:expr, _ => $fallback:expr) => {
        match $n {
            1 => {
                const $N: usize = 1;
                $body
            }
            2 => {
                const $N: usize = 2;
                $body
            }
            3 => {
                const $N: usize = 3;
                $body
            }
            4 => {
                const $N: usize = 4;
                $body
            }
            5 => {
                const $N: usize = 5;
                $body
            }
            6 => {
                const $N: usize = 6;
                $body
            }
            7 => {
                const $N: usize = 7;
                $body
            }
            8 => {
                const $N: usize = 8;
                $body
            }
            9 => {
                const $N: usize = 9;
                $body
            }
            10 => {
                const $N: usize = 10;
                $body
            }
            11 => {
                const $N: usize = 11;
                $body
            }
            12 => {
                const $N: usize = 12;
                $body
            }
            _ => $fallback,
        }
    };
}

pub(crate) use with_len;

/// The length of a kernel's loop: the constant `N`, or the run-time `n` for
/// `N = 0` (a kernel compiled once per `N` of [`with_len!`] or of a fixed
/// shape, and once with `N = 0` for other lengths), at most the capacity `C`.
#[inline(always)]
pub(crate) const fn len<const N: usize, const C: usize>(n: usize) -> usize {
    let l = if N == 0 { n } else { N };
    if l < C {
        l
    } else {
        C
    }
}

use strider_firmware::model::ModelError;

/// The Cholesky factor `L` (`a = L Lᵀ`) of the leading `n×n` block of the SPD
/// matrix `a`, in place, from its lower triangle only (the firmware's
/// [`strider_firmware::dynamics::linalg::cholesky`], the same arithmetic with
/// the dot products unrolled). [`ModelError::Singular`] for a pivot below
/// `64 ε` times the largest diagonal entry.
pub(crate) fn cholesky_lower<const M: usize>(a: &mut [[f64; M]; M], n: usize) -> Result<(), ModelError> {
    if n > M {
        return Err(ModelError::TooManyContacts);
    }
    let scale = (0..n).fold(0.0f64, |s, j| s.max(a[j][j].abs()));
    let tiny = scale * f64::EPSILON * 64.0;
    for j in 0..n {
        let rj = &mut a[j];
        let d = rj[j] - dot_prefix(rj, rj, j);
        if !(d > tiny) || !d.is_finite() {
            return Err(ModelError::Singular);
        }
        let l = d.sqrt();
        rj[j] = l;
        let inv = 1.0 / l;
        let (upper, lower) = a.split_at_mut(j + 1);
        let rj = &upper[j];
        for ri in lower.iter_mut().take(n - j - 1) {
            ri[j] = (ri[j] - dot_prefix(ri, rj, j)) * inv;
        }
    }
    Ok(())
}

/// `Σ_{k<len} a[k] b[k]`, unrolled for `len ≤ 12`.
#[inline(always)]
fn dot_prefix<const M: usize>(a: &[f64; M], b: &[f64; M], len: usize) -> f64 {
    #[inline(always)]
    fn dot<const N: usize, const M: usize>(a: &[f64; M], b: &[f64; M]) -> f64 {
        let mut s = 0.0;
        for k in 0..N.min(M) {
            s += a[k] * b[k];
        }
        s
    }
    match len {
        0 => 0.0,
        _ => with_len!(len, N => dot::<N, M>(a, b), _ => a.iter().zip(b).take(len).map(|(x, y)| x * y).sum()),
    }
}

/// Solve `L Lᵀ x = b` in place with the factor of [`cholesky_lower`]: the
/// firmware's [`cholesky_solve`](strider_firmware::dynamics::linalg::cholesky_solve)
/// with the size a constant for `n ≤ 12` (its loops then unroll).
pub(crate) fn cholesky_solve<const M: usize>(l: &[[f64; M]; M], n: usize, b: &mut [f64]) {
    use strider_firmware::dynamics::linalg::cholesky_solve as solve;
    let n = n.min(b.len());
    with_len!(n, N => solve(l, N, &mut b[..N]), _ => solve(l, n, b))
}

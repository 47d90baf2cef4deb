//! Small dense linear algebra on fixed-capacity arrays: Cholesky factorization,
//! solves and inverses of symmetric positive-definite matrices.
#![allow(clippy::indexing_slicing)] // n <= N is checked at entry

use crate::model::ModelError;
use crate::scalar::Real;

/// Factor the leading `n×n` block of the SPD matrix `a` in place into its
/// Cholesky factor `L` (lower triangle, `a = L Lᵀ`). The strict upper triangle
/// is left untouched. Fails with [`ModelError::Singular`] if `a` is not
/// positive definite (a pivot below `64 ε` times the largest diagonal entry).
pub fn cholesky<T: Real, const N: usize>(a: &mut [[T; N]; N], n: usize) -> Result<(), ModelError> {
    if n > N {
        return Err(ModelError::TooManyContacts);
    }
    // a pivot below this (relative to the largest diagonal entry) means the
    // matrix is singular to working precision: rank-deficient contacts
    let mut scale = T::zero();
    for j in 0..n {
        scale = scale.max(a[j][j].abs());
    }
    let tiny = scale * T::epsilon() * T::from_f64(64.0);
    for j in 0..n {
        let mut d = a[j][j];
        for k in 0..j {
            d -= a[j][k] * a[j][k];
        }
        if !(d > tiny) || !d.is_finite() {
            return Err(ModelError::Singular);
        }
        let l = d.sqrt();
        a[j][j] = l;
        let inv = T::one() / l;
        for i in j + 1..n {
            let mut s = a[i][j];
            for k in 0..j {
                s -= a[i][k] * a[j][k];
            }
            a[i][j] = s * inv;
        }
    }
    Ok(())
}

/// Solve `L Lᵀ x = b` in place (`b` becomes `x`) with a factor from [`cholesky`].
#[inline]
pub fn cholesky_solve<T: Real, const N: usize>(l: &[[T; N]; N], n: usize, b: &mut [T]) {
    let n = n.min(N).min(b.len());
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i][k] * b[k];
        }
        b[i] = s / l[i][i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= l[k][i] * b[k];
        }
        b[i] = s / l[i][i];
    }
}

/// The inverse of the leading `n×n` block of an SPD matrix, into `out`.
pub fn spd_inverse<T: Real, const N: usize>(a: &[[T; N]; N], n: usize, out: &mut [[T; N]; N]) -> Result<(), ModelError> {
    let mut l = *a;
    cholesky(&mut l, n)?;
    let mut col = [T::zero(); N];
    for j in 0..n {
        for (i, c) in col.iter_mut().enumerate().take(n) {
            *c = if i == j { T::one() } else { T::zero() };
        }
        cholesky_solve(&l, n, &mut col[..n]);
        for i in 0..n {
            out[i][j] = col[i];
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_of_spd() {
        let a = [[4.0, 1.0, 0.5], [1.0, 3.0, -0.2], [0.5, -0.2, 2.0]];
        let mut inv = [[0.0; 3]; 3];
        spd_inverse(&a, 3, &mut inv).unwrap();
        for i in 0..3 {
            for j in 0..3 {
                let p: f64 = (0..3).map(|k| a[i][k] * inv[k][j]).sum();
                assert!((p - if i == j { 1.0 } else { 0.0 }).abs() < 1e-14);
            }
        }
        let bad = [[1.0, 2.0], [2.0, 1.0]];
        let mut o = [[0.0; 2]; 2];
        assert_eq!(spd_inverse(&bad, 2, &mut o), Err(ModelError::Singular));
    }
}

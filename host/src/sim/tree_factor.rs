//! The sparse `Lᵀ D L` factorization of the joint-space inertia matrix that
//! the branches of the tree induce (Featherstone, *Rigid Body Dynamics
//! Algorithms*, sect. 6.5): `L` is unit lower triangular with nonzeros only
//! where a dof's ancestor dofs are, so for a legged robot the factor and its
//! solves cost a few hundred flops. The held-contact fast path of
//! [`super::mode_dynamics`] uses it to form the Delassus matrix
//! `J M⁻¹ Jᵀ = Y D⁻¹ Yᵀ` with `Yᵀ = L⁻ᵀ Jᵀ`, whose rows keep the sparsity of
//! the foot jacobians.
#![allow(clippy::needless_range_loop)]

use strider_firmware::model::{Model, ModelError, NO_PARENT};

/// No parent dof.
const NONE: usize = usize::MAX;

/// The factor of `M = Lᵀ D L` for a model of at most `NV` dofs.
#[derive(Clone, Debug)]
pub struct TreeFactor<const NV: usize> {
    /// The parent dof of each dof (`usize::MAX`: a root dof).
    pub parent: [usize; NV],
    /// Strictly lower part: `L`; diagonal: `D`.
    pub h: [[f64; NV]; NV],
    n: usize,
    /// The ancestor dofs of each dof, nearest first.
    anc: Vec<Vec<usize>>,
}

impl<const NV: usize> TreeFactor<NV> {
    /// The dof tree of `model`.
    pub fn new<const NB: usize>(model: &Model<f64, NB, NV>) -> Self {
        let mut parent = [NONE; NV];
        for b in model.bodies.iter() {
            for k in 0..b.nv() {
                let d = b.idx_v + k;
                parent[d] = if k > 0 {
                    d - 1
                } else if b.parent == NO_PARENT {
                    NONE
                } else {
                    let p = &model.bodies[b.parent];
                    p.idx_v + p.nv() - 1
                };
            }
        }
        let n = model.nv();
        let anc = (0..n)
            .map(|k| {
                let mut a = Vec::new();
                let mut i = parent[k];
                while i != NONE {
                    a.push(i);
                    i = parent[i];
                }
                a
            })
            .collect();
        TreeFactor { parent, h: [[0.0; NV]; NV], n, anc }
    }

    /// The dofs that move dof `k`'s body and `k` itself, ascending (the
    /// nonzero pattern of a jacobian row of a point on that body).
    pub fn support(&self, k: usize) -> Vec<usize> {
        let mut s: Vec<usize> = self.anc.get(k).cloned().unwrap_or_default();
        s.push(k);
        s.sort_unstable();
        s
    }

    /// Factor the (full, symmetric) matrix `m`.
    pub fn factor(&mut self, m: &[[f64; NV]; NV]) -> Result<(), ModelError> {
        let n = self.n;
        for k in 0..n {
            // copy row k at the ancestors and the diagonal
            self.h[k][k] = m[k][k];
            let mut i = self.parent[k];
            while i != NONE {
                self.h[k][i] = m[k][i];
                i = self.parent[i];
            }
        }
        for k in (0..n).rev() {
            let d = self.h[k][k];
            if !(d > 0.0) || !d.is_finite() {
                return Err(ModelError::Singular);
            }
            let ak = &self.anc[k];
            // row k at k's ancestors: the entries the loop reads are never the
            // ones it has already overwritten (those are nearer ancestors)
            let (above, below) = self.h.split_at_mut(k);
            let hk = &mut below[0];
            for (p, &i) in ak.iter().enumerate() {
                let a = hk[i] / d;
                // j runs over i and its ancestors: the tail of k's ancestor list
                let hi = &mut above[i];
                for &j in &ak[p..] {
                    hi[j] -= a * hk[j];
                }
                hk[i] = a;
            }
        }
        Ok(())
    }

    /// `b ← L⁻ᵀ b` for a `b` whose nonzeros lie in `support` (ascending and
    /// closed under ancestors, as [`TreeFactor::support`] gives).
    #[inline]
    pub fn solve_lt_sparse(&self, b: &mut [f64], support: &[usize]) {
        for &i in support.iter().rev() {
            let bi = b[i];
            if bi != 0.0 {
                for &j in &self.anc[i] {
                    b[j] -= self.h[i][j] * bi;
                }
            }
        }
    }

    /// `b ← L⁻ᵀ b`.
    #[inline]
    pub fn solve_lt(&self, b: &mut [f64]) {
        for i in (0..self.n).rev() {
            let bi = b[i];
            if bi != 0.0 {
                let mut j = self.parent[i];
                while j != NONE {
                    b[j] -= self.h[i][j] * bi;
                    j = self.parent[j];
                }
            }
        }
    }

    /// `b ← L⁻¹ b`.
    #[inline]
    pub fn solve_l(&self, b: &mut [f64]) {
        for i in 0..self.n {
            let mut s = b[i];
            let mut j = self.parent[i];
            while j != NONE {
                s -= self.h[i][j] * b[j];
                j = self.parent[j];
            }
            b[i] = s;
        }
    }

    /// `D[i]`.
    #[inline]
    pub fn d(&self, i: usize) -> f64 {
        self.h[i][i]
    }

    /// `b ← M⁻¹ b`.
    pub fn solve(&self, b: &mut [f64]) {
        self.solve_lt(b);
        for i in 0..self.n {
            b[i] /= self.h[i][i];
        }
        self.solve_l(b);
    }
}

//! The sparse `Lᵀ D L` factorization of the joint-space inertia matrix that
//! the branches of the tree induce (Featherstone, *Rigid Body Dynamics
//! Algorithms*, sect. 6.5): `L` is unit lower triangular with nonzeros only
//! where a dof's ancestor dofs are, so for a legged robot the factor and its
//! solves cost a few hundred flops. The held-contact fast path of
//! [`super::mode_dynamics`] uses it to form the Delassus matrix
//! `J M⁻¹ Jᵀ = Y D⁻¹ Yᵀ` with `Yᵀ = L⁻ᵀ Jᵀ`, whose rows keep the sparsity of
//! the foot jacobians.
//!
//! Storage is by depth: the ancestors of a dof form a chain from a root, and
//! every ancestor `i` of `k` has the same ancestors as `k` at the depths above
//! its own. So row `k` of `L` is kept compact, `h[k][p]` being the entry at
//! the ancestor of depth `p` (`chain[k][p]`), and the elimination of `k` from
//! an ancestor `i` of depth `d` is the dense update
//! `h[i][..=d] -= a · h[k][..=d]`: no index lists in the inner loops. A
//! vector whose nonzeros lie on one chain (a foot jacobian row) is kept
//! compact the same way; [`super::held`] solves such rows along their chain
//! with [`TreeFactor::factor_rows`].

use super::unrolled::with_len;
use strider_firmware::model::{Model, ModelError, NO_PARENT};

/// No parent dof.
const NONE: usize = usize::MAX;

/// Eliminate dof `k` (its row `hk` of depth `DK`, pivot `d = hk[DK]`, its
/// ancestors `ck[..DK]` among the rows `above`) from its ancestors: the
/// ancestor of depth `i` gets `h[i][..=i] -= (hk[i] / d) · hk[..=i]`, and
/// `hk[i]` becomes the entry `hk[i] / d` of `L`. Ancestors nearest first, so
/// the entries of `hk` an update reads are not yet divided.
#[inline(always)]
fn eliminate<const DK: usize, const NV: usize>(above: &mut [[f64; NV]], hk: &mut [f64; NV], ck: &[usize; NV], d: f64) {
    let inv = 1.0 / d;
    for i in (0..DK.min(NV)).rev() {
        let a = hk[i] * inv;
        if let Some(row) = above.get_mut(ck[i]) {
            for p in 0..=i {
                row[p] -= a * hk[p];
            }
        }
        hk[i] = a;
    }
}

/// [`eliminate`] for any depth `dk`.
fn eliminate_any<const NV: usize>(above: &mut [[f64; NV]], hk: &mut [f64; NV], ck: &[usize; NV], d: f64, dk: usize) {
    let inv = 1.0 / d;
    for i in (0..dk.min(NV)).rev() {
        let a = hk[i] * inv;
        if let Some(row) = above.get_mut(ck[i]) {
            for (x, y) in row.iter_mut().zip(hk.iter()).take(i + 1) {
                *x -= a * y;
            }
        }
        hk[i] = a;
    }
}

/// `h[p] = m[c[p]]` for `p < N` (a row of `M` at a dof's ancestors).
#[inline(always)]
fn gather<const N: usize, const NV: usize>(h: &mut [f64; NV], c: &[usize; NV], m: &[f64; NV]) {
    for p in 0..N.min(NV) {
        h[p] = m[c[p].min(NV - 1)];
    }
}

/// `b[c[p]] -= h[p] x` for `p < N` (the column of `Lᵀ` of one dof).
#[inline(always)]
fn scatter_sub<const N: usize, const NV: usize>(b: &mut [f64], h: &[f64; NV], c: &[usize; NV], x: f64) {
    for p in 0..N.min(NV) {
        if let Some(bj) = b.get_mut(c[p]) {
            *bj -= h[p] * x;
        }
    }
}

/// `Σ_{p<N} h[p] b[c[p]]` (the row of `L` of one dof times `b`).
#[inline(always)]
fn gather_dot<const N: usize, const NV: usize>(b: &[f64], h: &[f64; NV], c: &[usize; NV]) -> f64 {
    let mut s = 0.0;
    for p in 0..N.min(NV) {
        s += h[p] * b.get(c[p]).copied().unwrap_or(0.0);
    }
    s
}

/// The factor of `M = Lᵀ D L` for a model of at most `NV` dofs.
#[derive(Clone, Debug)]
pub struct TreeFactor<const NV: usize> {
    /// The parent dof of each dof (`usize::MAX`: a root dof).
    pub parent: [usize; NV],
    /// The number of ancestor dofs of each dof.
    depth: [usize; NV],
    /// Per dof `k`: its ancestor dofs, root first, then `k` itself
    /// (`chain[k][..=depth[k]]`, ascending).
    chain: [[usize; NV]; NV],
    /// Per dof `k`, by depth: `h[k][p]` (`p < depth[k]`) is the entry of `L`
    /// at the ancestor `chain[k][p]`, `h[k][depth[k]]` is `D[k]`; the entries
    /// after it are padding of the factorization, never read.
    h: [[f64; NV]; NV],
    n: usize,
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
        let mut depth = [0; NV];
        let mut chain = [[0; NV]; NV];
        for k in 0..n {
            // parents come before their children
            let p = parent[k];
            if p != NONE {
                depth[k] = depth[p] + 1;
                chain[k] = chain[p];
            }
            chain[k][depth[k]] = k;
        }
        TreeFactor { parent, depth, chain, h: [[0.0; NV]; NV], n }
    }

    /// The dofs that move dof `k`'s body and `k` itself, ascending (the
    /// nonzero pattern of a jacobian row of a point on that body): root
    /// first, each the parent of the next. Empty for `k` out of range.
    #[inline]
    pub fn chain(&self, k: usize) -> &[usize] {
        match (self.chain.get(k), self.depth.get(k)) {
            (Some(c), Some(&d)) if k < self.n => &c[..=d],
            _ => &[],
        }
    }

    /// The whole row of [`TreeFactor::chain`] of dof `k` (entries past its
    /// depth unused), for kernels of a fixed chain length. `None` for `k` out
    /// of range.
    #[inline]
    pub fn chain_array(&self, k: usize) -> Option<&[usize; NV]> {
        self.chain.get(k).filter(|_| k < self.n)
    }

    /// [`TreeFactor::chain`] as a vector.
    pub fn support(&self, k: usize) -> Vec<usize> {
        self.chain(k).to_vec()
    }

    /// Factor the (full, symmetric) matrix `m` (only the diagonal and the
    /// entries `m[k][i]` with `i` an ancestor of `k` are read).
    pub fn factor(&mut self, m: &[[f64; NV]; NV]) -> Result<(), ModelError> {
        let n = self.n.min(NV);
        for k in 0..n {
            let dk = self.depth[k].min(NV - 1);
            let (hk, ck, mk) = (&mut self.h[k], &self.chain[k], &m[k]);
            with_len!(dk + 1, N => gather::<N, NV>(hk, ck, mk), _ => gather::<NV, NV>(hk, ck, mk))
        }
        for k in (0..n).rev() {
            let dk = self.depth[k].min(NV - 1);
            let (above, below) = self.h.split_at_mut(k);
            let Some(hk) = below.first_mut() else { break };
            let d = hk[dk];
            // not positive, or not finite (then 1/d is 0 or NaN)
            if !(d > 0.0 && 1.0 / d > 0.0) {
                return Err(ModelError::Singular);
            }
            let ck = &self.chain[k];
            // one unrolled body per depth (see `super::unrolled`)
            with_len!(dk, N => eliminate::<N, NV>(above, hk, ck, d), _ => eliminate_any(above, hk, ck, d, dk))
        }
        Ok(())
    }

    /// `b ← L⁻ᵀ b`.
    pub fn solve_lt(&self, b: &mut [f64]) {
        let n = self.n.min(b.len());
        for i in (0..n).rev() {
            let bi = b[i];
            let (hi, ci) = (&self.h[i], &self.chain[i]);
            with_len!(self.depth[i], N => scatter_sub::<N, NV>(b, hi, ci, bi), _ => {
                for (&l, &j) in hi.iter().zip(ci).take(self.depth[i]) {
                    if let Some(x) = b.get_mut(j) {
                        *x -= l * bi;
                    }
                }
            })
        }
    }

    /// `b ← L⁻¹ b`.
    pub fn solve_l(&self, b: &mut [f64]) {
        let n = self.n.min(b.len());
        for i in 0..n {
            let (hi, ci) = (&self.h[i], &self.chain[i]);
            let s = with_len!(self.depth[i], N => gather_dot::<N, NV>(b, hi, ci), _ => {
                hi.iter().zip(ci).take(self.depth[i]).map(|(&l, &j)| l * b.get(j).copied().unwrap_or(0.0)).sum::<f64>()
            });
            b[i] -= s;
        }
    }

    /// The rows of the factor: row `k` holds the entries of `L` at `k`'s
    /// ancestors by depth (entry `p` at the dof `chain(k)[p]`), then `D[k]`.
    #[inline]
    pub fn factor_rows(&self) -> &[[f64; NV]; NV] {
        &self.h
    }

    /// `D[i]`.
    #[inline]
    pub fn d(&self, i: usize) -> f64 {
        self.h[i][self.depth[i]]
    }

    /// `b ← M⁻¹ b`.
    pub fn solve(&self, b: &mut [f64]) {
        self.solve_lt(b);
        for (i, x) in b.iter_mut().enumerate().take(self.n) {
            *x /= self.d(i);
        }
        self.solve_l(b);
    }
}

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
//! compact the same way and solved by [`TreeFactor::solve_lt_chain`].

use strider_firmware::model::{Model, ModelError, NO_PARENT};

/// No parent dof.
const NONE: usize = usize::MAX;

/// The width of the fixed-size chunks of [`sub_prefix`].
const W: usize = 4;

/// `n` rounded up to a multiple of [`W`].
#[inline]
const fn padded(n: usize) -> usize {
    n.div_ceil(W) * W
}

/// `x[..n] -= a · y[..n]`, by whole chunks of [`W`] where the rows have room
/// (the entries of `x` past `n` up to the next multiple of `W` then take
/// values too: the factor keeps them as padding and never reads them). Fixed
/// chunks instead of a loop of a few iterations with its vector prologue and
/// epilogue: the rows are a handful of entries long.
#[inline]
fn sub_prefix<const NV: usize>(x: &mut [f64; NV], y: &[f64; NV], a: f64, n: usize) {
    let m = padded(n);
    if m <= NV {
        for (xc, yc) in x[..m].chunks_exact_mut(W).zip(y[..m].chunks_exact(W)) {
            for (xi, yi) in xc.iter_mut().zip(yc) {
                *xi -= a * yi;
            }
        }
    } else {
        for (xi, yi) in x[..n].iter_mut().zip(&y[..n]) {
            *xi -= a * yi;
        }
    }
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

    /// [`TreeFactor::chain`] as a vector.
    pub fn support(&self, k: usize) -> Vec<usize> {
        self.chain(k).to_vec()
    }

    /// Factor the (full, symmetric) matrix `m` (only the diagonal and the
    /// entries `m[k][i]` with `i` an ancestor of `k` are read).
    pub fn factor(&mut self, m: &[[f64; NV]; NV]) -> Result<(), ModelError> {
        let n = self.n;
        for ((hk, ck), (mk, &dk)) in self.h.iter_mut().zip(&self.chain).zip(m.iter().zip(&self.depth)).take(n) {
            for (x, &c) in hk[..=dk].iter_mut().zip(&ck[..=dk]) {
                *x = mk[c];
            }
            // zero the padding up to a multiple of W (see `sub_prefix`)
            let end = padded(dk + 1).min(NV);
            for x in &mut hk[dk + 1..end] {
                *x = 0.0;
            }
        }
        for k in (0..n).rev() {
            let dk = self.depth[k];
            let ck = &self.chain[k];
            let (above, below) = self.h.split_at_mut(k);
            let hk = &mut below[0];
            let d = hk[dk];
            if !(d > 0.0) || !d.is_finite() {
                return Err(ModelError::Singular);
            }
            // ancestors nearest first: the entries of row k the update reads
            // (depths up to di) are not yet divided by d
            for di in (0..dk).rev() {
                let a = hk[di] / d;
                sub_prefix(&mut above[ck[di]], hk, a, di + 1);
                hk[di] = a;
            }
        }
        Ok(())
    }

    /// `y ← L⁻ᵀ y` for a `y` whose nonzeros lie on the chain of dof `last`,
    /// given compact (`y[p]` at the dof `chain(last)[p]`; `y.len()` at most
    /// the chain's length).
    #[inline]
    pub fn solve_lt_chain(&self, last: usize, y: &mut [f64]) {
        let ch = self.chain(last);
        for q in (0..y.len().min(ch.len())).rev() {
            let yq = y[q];
            if yq != 0.0 {
                let hi = &self.h[ch[q]];
                for (x, &l) in y[..q].iter_mut().zip(&hi[..q]) {
                    *x -= l * yq;
                }
            }
        }
    }

    /// [`TreeFactor::solve_lt_chain`] for three vectors on the same chain
    /// (the rows of a point foot), in one pass.
    #[inline]
    pub fn solve_lt_chain3(&self, last: usize, y: [&mut [f64]; 3]) {
        let ch = self.chain(last);
        let [y0, y1, y2] = y;
        let n = ch.len().min(y0.len()).min(y1.len()).min(y2.len());
        for q in (0..n).rev() {
            let (a, b, c) = (y0[q], y1[q], y2[q]);
            let hi = &self.h[ch[q]];
            for (((x0, x1), x2), &l) in y0[..q].iter_mut().zip(y1[..q].iter_mut()).zip(y2[..q].iter_mut()).zip(&hi[..q]) {
                *x0 -= l * a;
                *x1 -= l * b;
                *x2 -= l * c;
            }
        }
    }

    /// `b ← L⁻ᵀ b`.
    #[inline]
    pub fn solve_lt(&self, b: &mut [f64]) {
        let n = self.n.min(b.len());
        for i in (0..n).rev() {
            let bi = b[i];
            if bi != 0.0 {
                let di = self.depth[i];
                for (&l, &j) in self.h[i][..di].iter().zip(&self.chain[i][..di]) {
                    b[j] -= l * bi;
                }
            }
        }
    }

    /// `b ← L⁻¹ b`.
    #[inline]
    pub fn solve_l(&self, b: &mut [f64]) {
        let n = self.n.min(b.len());
        for i in 0..n {
            let di = self.depth[i];
            let mut s = b[i];
            for (&l, &j) in self.h[i][..di].iter().zip(&self.chain[i][..di]).rev() {
                s -= l * b[j];
            }
            b[i] = s;
        }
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

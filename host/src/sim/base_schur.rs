//! The held-contact system of a floating base with legs, solved through the
//! base: a Schur complement of the KKT system onto the base's dofs.
//!
//! With every body but the root in one branch (a leg: a subtree hanging from
//! the root), `M` is block-arrowhead, `[M_bb M_bi; M_ib M_ii]` with no
//! coupling between two branches, and every foot's constraint rows
//! `J = [J_ib J_i]` touch only the base and its own branch. With `f = τ −
//! nle`, `β = −γ − k_d J q̇ − k_p e` and the unknown base accelerations `a_b`,
//! each branch's accelerations and multipliers follow from its own small
//! system
//!
//! `M_ib a_b + M_ii a_i = f_i + J_iᵀ λ_i`, `J_ib a_b + J_i a_i = β_i`:
//!
//! with `u_i = M_ii⁻¹ f_i`, `P_i = M_ii⁻¹ M_ib`, `W_i = M_ii⁻¹ J_iᵀ`,
//! `S_i = J_i W_i = L_S L_Sᵀ`, `E_i = J_ib − J_i P_i` and `F_i = L_S⁻¹ E_i`,
//!
//! `λ_i = L_S⁻ᵀ (g_i − F_i a_b)` with `g_i = L_S⁻¹ (β_i − J_i u_i)`,
//! `a_i = u_i − P_i a_b + W_i λ_i`,
//!
//! and the base rows reduce to the 6×6 SPD system
//!
//! `(M_bb − Σ M_bi P_i + Σ F_iᵀ F_i) a_b = f_b − Σ M_bi u_i + Σ F_iᵀ g_i`.
//!
//! The base rows are taken in spatial form (the congruence of the system by
//! `diag(S_b⁻¹, 1)`, with `S_b` the root's six world-frame subspace columns
//! and `ψ = S_b a_b` the base's spatial acceleration): `M_bb` becomes the
//! composite inertia of the whole tree `Iᶜ`, the row of `M_ib` of a dof `c`
//! its composite momentum `Iᶜ_c S_c` (`data.f_crb`), the base columns of a
//! contact row `J_ib` its spatial row `r` (`J_ib a_b = r · ψ`), and `f_b`
//! becomes `S_b⁻ᵀ f_b`: the CRBA's products for the root's rows
//! ([`dynamics_terms_without_root_rows`]) are not needed, and `a_b = S_b⁻¹ ψ`
//! at the end.
//!
//! For a quadruped on four point feet this is four 3×3 factors of `M_ii`,
//! four 3×3 factors of `S_i` and one 6×6 factor, about 2 000 flops to prepare
//! and 600 to solve, instead of the sparse factor of the whole `M`, the
//! 12×12 Delassus matrix and its factor. It needs every foot in contact to
//! sit on a branch (not on the root body) with `S_i` positive definite (the
//! foot's rows independent on its branch's dofs: e.g. a point foot on a
//! 3-dof leg away from its singular postures, not a flat foot on one), and a
//! 6-dof root whose first three subspace columns are translations (a
//! free-flyer, quaternion or Bryant) with `S_b` invertible, and at most 8
//! branches of at most 6 dofs and 6 contact rows each;
//! [`super::held::HeldContacts`] uses the general sparse path otherwise.
#![allow(clippy::needless_range_loop)]

use super::unrolled::len;
use strider_firmware::model::{Model, NO_PARENT};
use strider_firmware::spatial::{Force, Inertia, Motion};

#[cfg(doc)]
use strider_firmware::dynamics::dynamics_terms_without_root_rows;

/// The base's dofs (a free-flyer) and the size of a spatial vector.
const BB: usize = 6;
/// The most dofs of one branch.
const BN: usize = 6;
/// The most contact rows on one branch.
const BR: usize = 6;
/// The most branches.
const NBR: usize = 8;
/// The dofs and rows of a square branch ([`prepare_square`]).
const SQ: usize = 3;

/// Why the base Schur complement does not apply: the caller takes the
/// general path.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Unsupported;

/// One branch (a subtree hanging from the root) and its factored system.
#[derive(Clone, Copy, Debug)]
struct Branch {
    /// Its first dof and number of dofs (a contiguous range).
    start: usize,
    n: usize,
    /// Its contact rows in the prepared state and their global row indices.
    r: usize,
    rows: [usize; BR],
    /// The spatial rows `r` of the contact rows (`J_ib a_b = r · ψ`).
    jb: [[f64; BB]; BR],
    /// `J_iᵀ` (branch dofs × rows), then `V = L⁻¹ J_iᵀ`.
    v: [[f64; BR]; BN],
    /// Cholesky factor `L` of `M_ii` (lower) and its reciprocal diagonal.
    lm: [[f64; BN]; BN],
    lm_inv: [f64; BN],
    /// `M_ib` in spatial form (the composite momenta of the branch's dofs),
    /// then `Q = L⁻¹ M_ib`.
    q: [[f64; BB]; BN],
    /// Cholesky factor of `S_i = Vᵀ V` (lower) and its reciprocal diagonal.
    ls: [[f64; BR]; BR],
    ls_inv: [f64; BR],
    /// `F_i = L_S⁻¹ (J_ib − Vᵀ Q)` (rows × base dofs).
    f: [[f64; BB]; BR],
    /// Whether the branch was prepared by [`prepare_square`] (then `jinv`,
    /// `g`, `k`, `mii` and `q` hold its system, not the factors above).
    square: bool,
    /// `J_i⁻¹` (dofs × rows).
    jinv: [[f64; SQ]; SQ],
    /// `G = J_i⁻¹ J_ib` (dofs × base dofs).
    g: [[f64; BB]; SQ],
    /// `K = M_ii G − M_ib` (dofs × base dofs).
    k: [[f64; BB]; SQ],
    /// `M_ii`.
    mii: [[f64; SQ]; SQ],
}

impl Branch {
    fn new(start: usize, n: usize) -> Self {
        Branch {
            start,
            n,
            r: 0,
            rows: [0; BR],
            jb: [[0.0; BB]; BR],
            v: [[0.0; BR]; BN],
            lm: [[0.0; BN]; BN],
            lm_inv: [0.0; BN],
            q: [[0.0; BB]; BN],
            ls: [[0.0; BR]; BR],
            ls_inv: [0.0; BR],
            f: [[0.0; BB]; BR],
            square: false,
            jinv: [[0.0; SQ]; SQ],
            g: [[0.0; BB]; SQ],
            k: [[0.0; BB]; SQ],
            mii: [[0.0; SQ]; SQ],
        }
    }
}

/// The held-contact system through the base (see the module doc).
#[derive(Clone, Debug)]
pub struct BaseSchur {
    /// The root's dofs `0..nb`; `None` when the model's tree does not have
    /// the structure (one root with at most 6 dofs, branches of at most 6).
    nb: Option<usize>,
    branches: Vec<Branch>,
    /// The branch of each foot (`None`: on the root, or a body without a
    /// branch).
    foot_branch: Vec<Option<usize>>,
    /// Cholesky factor of the reduced base matrix (lower) and its
    /// reciprocal diagonal.
    a: [[f64; BB]; BB],
    a_inv: [f64; BB],
    /// The root's subspace columns `S_b`.
    sb: BaseColumns,
}

/// Lower Cholesky factor of the leading `n×n` block of `a` in place (lower
/// triangle read), with the reciprocals of its diagonal into `inv`. Fails on
/// a pivot below `64 ε` times the largest diagonal entry (or not finite).
///
/// Computed as `L D Lᵀ` first (the columns `u_j = l_j l_jj`, the pivots
/// `d_j = l_jj²`), so that the chain from one pivot to the next holds one
/// division and no square root; the square roots (`l_jj = √d_j`,
/// `1/l_jj = √d_j / d_j`) and the scaling of the columns come after, all
/// independent of one another. The same factor as the textbook order up to
/// round-off, which waits for a square root and a division per pivot.
#[inline(always)]
fn cholesky<const N: usize, const C: usize>(a: &mut [[f64; C]; C], inv: &mut [f64; C], n: usize) -> Result<(), Unsupported> {
    let n = len::<N, C>(n);
    let mut scale = 0.0f64;
    for j in 0..n {
        scale = scale.max(a[j][j].abs());
    }
    let tiny = scale * f64::EPSILON * 64.0;
    // pivots d_j and their reciprocals
    let mut d = [0.0f64; C];
    let mut rd = [0.0f64; C];
    for j in 0..n {
        // w_k = u_jk / d_k: row j of the unit factor
        let mut w = [0.0f64; C];
        let mut dj = a[j][j];
        for k in 0..j {
            w[k] = a[j][k] * rd[k];
            dj -= w[k] * a[j][k];
        }
        if !(dj > tiny) || !dj.is_finite() {
            return Err(Unsupported);
        }
        d[j] = dj;
        rd[j] = 1.0 / dj;
        for i in j + 1..n {
            let mut s = a[i][j];
            for k in 0..j {
                s -= a[i][k] * w[k];
            }
            a[i][j] = s;
        }
    }
    for j in 0..n {
        let l = d[j].sqrt();
        let r = l * rd[j];
        a[j][j] = l;
        inv[j] = r;
        for i in j + 1..n {
            a[i][j] *= r;
        }
    }
    Ok(())
}

/// `X ← L⁻¹ X` for the lower factor `l` (leading `n×n`, reciprocal diagonal
/// `inv`) and the `n` rows of `x`, of which the first `w` columns are used
/// (`WC`: `w` as a constant, 0 for the run-time `w`; one vector operation
/// per row).
#[inline(always)]
fn forward_rows<const N: usize, const C: usize, const WC: usize, const W: usize>(
    l: &[[f64; C]; C],
    inv: &[f64; C],
    x: &mut [[f64; W]; C],
    n: usize,
    w: usize,
) {
    let (n, w) = (len::<N, C>(n), len::<WC, W>(w));
    for i in 0..n {
        let mut s = x[i];
        for k in 0..i {
            let f = l[i][k];
            for c in 0..w {
                s[c] -= f * x[k][c];
            }
        }
        for c in 0..w {
            x[i][c] = s[c] * inv[i];
        }
    }
}

/// `x ← L⁻¹ x` for one vector.
#[inline(always)]
fn forward<const N: usize, const C: usize>(l: &[[f64; C]; C], inv: &[f64; C], x: &mut [f64; C], n: usize) {
    let n = len::<N, C>(n);
    for i in 0..n {
        let mut s = x[i];
        for k in 0..i {
            s -= l[i][k] * x[k];
        }
        x[i] = s * inv[i];
    }
}

/// `x ← L⁻ᵀ x` for one vector.
#[inline(always)]
fn backward<const N: usize, const C: usize>(l: &[[f64; C]; C], inv: &[f64; C], x: &mut [f64; C], n: usize) {
    let n = len::<N, C>(n);
    for i in (0..n).rev() {
        let mut s = x[i];
        for k in i + 1..n {
            s -= l[k][i] * x[k];
        }
        x[i] = s * inv[i];
    }
}

/// Factor one branch and add its part `−M_bi M_ii⁻¹ M_ib + F_iᵀ F_i` to the
/// reduced base matrix `a` (full). With `M_ii = L Lᵀ`: `Q = L⁻¹ M_ib`
/// (so `M_bi P_i = Qᵀ Q`), `V = L⁻¹ J_iᵀ` (so `S_i = Vᵀ V` and
/// `E_i = J_ib − Vᵀ Q`), `F_i = L_S⁻¹ E_i`. `B`, `N`, `R`: the base dofs,
/// branch dofs and rows, constants for the common shapes (0: the run-time
/// `nb`, `br.n`, `br.r`).
#[inline(always)]
fn prepare_branch<const B: usize, const N: usize, const R: usize, const NV: usize>(
    br: &mut Branch,
    m: &[[f64; NV]; NV],
    f_crb: &[Force<f64>; NV],
    nb: usize,
    a: &mut [[f64; BB]; BB],
) -> Result<(), Unsupported> {
    let (nb, n, r) = (len::<B, BB>(nb), len::<N, BN>(br.n), len::<R, BR>(br.r));
    let s0 = br.start;
    for i in 0..n {
        let mi = &m[(s0 + i).min(NV - 1)];
        for j in 0..=i {
            br.lm[i][j] = mi[(s0 + j).min(NV - 1)];
        }
        br.q[i] = force6(&f_crb[(s0 + i).min(NV - 1)]);
    }
    cholesky::<N, BN>(&mut br.lm, &mut br.lm_inv, n)?;
    forward_rows::<N, BN, B, BB>(&br.lm, &br.lm_inv, &mut br.q, n, nb);
    forward_rows::<N, BN, R, BR>(&br.lm, &br.lm_inv, &mut br.v, n, r);
    // S = Vᵀ V (lower triangle), E = J_ib − Vᵀ Q (into f)
    for k in 0..r {
        for l in 0..=k {
            let mut s = 0.0;
            for i in 0..n {
                s += br.v[i][k] * br.v[i][l];
            }
            br.ls[k][l] = s;
        }
        let mut e = br.jb[k];
        for i in 0..n {
            let w = br.v[i][k];
            for c in 0..BB {
                e[c] -= w * br.q[i][c];
            }
        }
        br.f[k] = e;
    }
    cholesky::<R, BR>(&mut br.ls, &mut br.ls_inv, r)?;
    forward_rows::<R, BR, B, BB>(&br.ls, &br.ls_inv, &mut br.f, r, nb);
    // a −= Qᵀ Q, a += Fᵀ F (whole rows: they vectorize)
    for x in 0..nb {
        let mut row = a[x];
        for i in 0..n {
            let w = br.q[i][x];
            for y in 0..BB {
                row[y] -= w * br.q[i][y];
            }
        }
        for k in 0..r {
            let w = br.f[k][x];
            for y in 0..BB {
                row[y] += w * br.f[k][y];
            }
        }
        a[x] = row;
    }
    Ok(())
}

/// The first half of a branch's solve: `y = L⁻¹ f_i` (into `y`),
/// `g_i = L_S⁻¹ (β_i − Vᵀ y)` (into `g`, as `J_i u_i = Vᵀ y`), and
/// `−Qᵀ y + F_iᵀ g_i` (`−M_bi u_i + F_iᵀ g_i`) added to the base
/// right-hand side `rb`.
#[inline(always)]
fn solve_branch_down<const B: usize, const N: usize, const R: usize>(
    br: &Branch,
    f: &[f64],
    beta: &[f64],
    y: &mut [f64; BN],
    g: &mut [f64; BR],
    rb: &mut [f64; BB],
) {
    let (n, r) = (len::<N, BN>(br.n), len::<R, BR>(br.r));
    for i in 0..n {
        y[i] = f.get(br.start + i).copied().unwrap_or(0.0);
    }
    forward::<N, BN>(&br.lm, &br.lm_inv, y, n);
    for k in 0..r {
        let mut s = beta.get(br.rows[k]).copied().unwrap_or(0.0);
        for i in 0..n {
            s -= br.v[i][k] * y[i];
        }
        g[k] = s;
    }
    forward::<R, BR>(&br.ls, &br.ls_inv, g, r);
    for i in 0..n {
        let w = y[i];
        for c in 0..BB {
            rb[c] -= w * br.q[i][c];
        }
    }
    for k in 0..r {
        let w = g[k];
        for c in 0..BB {
            rb[c] += w * br.f[k][c];
        }
    }
}

/// The second half: `λ_i = L_S⁻ᵀ (g_i − F_i a_b)` (into `lambda` at the
/// branch's rows) and `a_i = L⁻ᵀ (y − Q a_b + V λ_i)` (`u_i − P_i a_b +
/// W_i λ_i`, into `ddq`).
#[inline(always)]
fn solve_branch_up<const B: usize, const N: usize, const R: usize>(
    br: &Branch,
    ab: &[f64; BB],
    y: &mut [f64; BN],
    g: &mut [f64; BR],
    lambda: &mut [f64],
    ddq: &mut [f64],
) {
    let (n, r) = (len::<N, BN>(br.n), len::<R, BR>(br.r));
    for k in 0..r {
        let mut s = g[k];
        for c in 0..BB {
            s -= br.f[k][c] * ab[c];
        }
        g[k] = s;
    }
    backward::<R, BR>(&br.ls, &br.ls_inv, g, r);
    for k in 0..r {
        if let Some(l) = lambda.get_mut(br.rows[k]) {
            *l = g[k];
        }
    }
    for i in 0..n {
        let mut s = y[i];
        for c in 0..BB {
            s -= br.q[i][c] * ab[c];
        }
        for k in 0..r {
            s += br.v[i][k] * g[k];
        }
        y[i] = s;
    }
    backward::<N, BN>(&br.lm, &br.lm_inv, y, n);
    for i in 0..n {
        if let Some(x) = ddq.get_mut(br.start + i) {
            *x = y[i];
        }
    }
}

/// A square branch (as many contact rows as dofs, [`SQ`]: a point foot at
/// the end of a 3-dof leg) with `J_i` invertible: the branch's
/// accelerations follow from the base's, `a_i = J_i⁻¹ (β_i − J_ib a_b)`, and
/// with `G = J_i⁻¹ J_ib` its part of the reduced base matrix,
/// `Gᵀ M_ii G − M_bi G − Gᵀ M_ib` (the `F_iᵀ F_i − Q_iᵀ Q_i` of
/// [`prepare_branch`], without its two factors and three triangular
/// solves), is the symmetric part of `Gᵀ (K − M_ib)` with
/// `K = M_ii G − M_ib`: that product is added to `x` (the caller adds the
/// symmetric part of the sum to the base matrix). Keeps `J_i⁻¹`, `G`, `K`
/// and `M_ii` for the solve. Fails when `J_i` is singular ([`inverse3`]).
#[inline(always)]
fn prepare_square<const NV: usize>(
    br: &mut Branch,
    m: &[[f64; NV]; NV],
    f_crb: &[Force<f64>; NV],
    x: &mut [[f64; BB]; BB],
) -> Result<(), Unsupported> {
    let s0 = br.start;
    // (one foot's rows: consecutive, as the solve reads them)
    if br.rows[1] != br.rows[0] + 1 || br.rows[2] != br.rows[0] + 2 {
        return Err(Unsupported);
    }
    // J_i (rows × dofs) from Jᵀ
    let mut j = [[0.0; SQ]; SQ];
    for (d, vd) in br.v.iter().take(SQ).enumerate() {
        for (k, jk) in j.iter_mut().enumerate() {
            jk[d] = vd[k];
        }
    }
    let jinv = inverse3(&j)?;
    for i in 0..SQ {
        let mi = &m[(s0 + i).min(NV - 1)];
        for l in 0..SQ {
            br.mii[i][l] = mi[(s0 + l).min(NV - 1)];
        }
        br.q[i] = force6(&f_crb[(s0 + i).min(NV - 1)]);
    }
    // G = J⁻¹ J_ib
    for i in 0..SQ {
        let mut row = [0.0; BB];
        for k in 0..SQ {
            let w = jinv[i][k];
            for c in 0..BB {
                row[c] += w * br.jb[k][c];
            }
        }
        br.g[i] = row;
    }
    // K = M_ii G − M_ib and N = K − M_ib
    let mut n = [[0.0; BB]; SQ];
    for i in 0..SQ {
        let mut row = [0.0; BB];
        for c in 0..BB {
            row[c] = -br.q[i][c];
        }
        for l in 0..SQ {
            let w = br.mii[i][l];
            for c in 0..BB {
                row[c] += w * br.g[l][c];
            }
        }
        br.k[i] = row;
        for c in 0..BB {
            n[i][c] = row[c] - br.q[i][c];
        }
    }
    // x += Gᵀ N (whole rows: they vectorize)
    for a in 0..BB {
        let mut row = x[a];
        for i in 0..SQ {
            let w = br.g[i][a];
            for c in 0..BB {
                row[c] += w * n[i][c];
            }
        }
        x[a] = row;
    }
    br.jinv = jinv;
    Ok(())
}

/// The `SQ` entries of `x` from `at` (zeros past its end).
#[inline(always)]
fn take3(x: &[f64], at: usize) -> [f64; SQ] {
    match x.get(at..at + SQ) {
        Some(&[a, b, c]) => [a, b, c],
        _ => [0.0; SQ],
    }
}

/// The first half of a square branch's solve: `w = J_i⁻¹ β_i` (into `y`)
/// and `Kᵀ w − Gᵀ f_i` added to the base right-hand side `rb`
/// (`f_b − M_bi w + Gᵀ (M_ii w − f_i)` is the base row with
/// `a_i = w − G a_b` and the multipliers eliminated).
#[inline(always)]
fn solve_square_down(br: &Branch, f: &[f64], beta: &[f64], y: &mut [f64; BN], rb: &mut [f64; BB]) {
    // the rows of a square branch are consecutive (one foot's)
    let b = take3(beta, br.rows[0]);
    let fi = take3(f, br.start);
    for i in 0..SQ {
        let w = br.jinv[i][0] * b[0] + br.jinv[i][1] * b[1] + br.jinv[i][2] * b[2];
        y[i] = w;
        for c in 0..BB {
            rb[c] += w * br.k[i][c] - fi[i] * br.g[i][c];
        }
    }
}

/// The second half: `a_i = w − G a_b` (into `ddq`) and
/// `λ_i = J_i⁻ᵀ (M_ib a_b + M_ii a_i − f_i)` (the branch's rows of the
/// dynamics solved for the multipliers, into `lambda` at the branch's rows).
#[inline(always)]
fn solve_square_up(br: &Branch, ab: &[f64; BB], f: &[f64], y: &[f64; BN], lambda: &mut [f64], ddq: &mut [f64]) {
    let fi = take3(f, br.start);
    let mut acc = [0.0; SQ];
    for i in 0..SQ {
        let mut s = y[i];
        for c in 0..BB {
            s -= br.g[i][c] * ab[c];
        }
        acc[i] = s;
    }
    let mut t = [0.0; SQ];
    for i in 0..SQ {
        let mut s = -fi[i];
        for c in 0..BB {
            s += br.q[i][c] * ab[c];
        }
        for l in 0..SQ {
            s += br.mii[i][l] * acc[l];
        }
        t[i] = s;
    }
    if let Some([d0, d1, d2]) = ddq.get_mut(br.start..br.start + SQ) {
        [*d0, *d1, *d2] = acc;
    }
    if let Some([l0, l1, l2]) = lambda.get_mut(br.rows[0]..br.rows[0] + SQ) {
        let l = |k: usize| br.jinv[0][k] * t[0] + br.jinv[1][k] * t[1] + br.jinv[2][k] * t[2];
        [*l0, *l1, *l2] = [l(0), l(1), l(2)];
    }
}

/// A force as `[lin; ang]`.
#[inline(always)]
fn force6(f: &Force<f64>) -> [f64; 6] {
    [f.lin.x, f.lin.y, f.lin.z, f.ang.x, f.ang.y, f.ang.z]
}

/// The 6×6 matrix (motion `[lin; ang]` to force `[lin; ang]`, at the frame
/// origin) of a rigid-body inertia: `[m 1, −m [c]×; m [c]×, I_c − m [c]×²]`.
fn inertia6(i: &Inertia<f64>) -> [[f64; BB]; BB] {
    let (m, c) = (i.mass, i.com);
    let (x, y, z) = (m * c.x, m * c.y, m * c.z);
    let ic = &i.inertia_com.m;
    // I_c − m [c]×² = I_c + m (|c|² 1 − c cᵀ)
    let (xx, yy, zz) = (x * c.x, y * c.y, z * c.z);
    let (xy, xz, yz) = (x * c.y, x * c.z, y * c.z);
    [
        [m, 0.0, 0.0, 0.0, z, -y],
        [0.0, m, 0.0, -z, 0.0, x],
        [0.0, 0.0, m, y, -x, 0.0],
        [0.0, -z, y, ic[0][0] + yy + zz, ic[0][1] - xy, ic[0][2] - xz],
        [z, 0.0, -x, ic[1][0] - xy, ic[1][1] + xx + zz, ic[1][2] - yz],
        [-y, x, 0.0, ic[2][0] - xz, ic[2][1] - yz, ic[2][2] + xx + yy],
    ]
}

/// The root's world subspace columns `S_b = [A B; 0 C]` (3×3 blocks: the
/// first three columns pure translations, as a free-flyer's and a Bryant
/// base's are), kept as `A⁻¹`, `B`, `C⁻¹` for the solves with `S_b` and
/// `S_bᵀ`.
#[derive(Clone, Copy, Debug, Default)]
struct BaseColumns {
    a_inv: [[f64; 3]; 3],
    b: [[f64; 3]; 3],
    c_inv: [[f64; 3]; 3],
}

/// The inverse of a 3×3 matrix by cofactors; fails when the determinant is
/// below `1e-10` times the cube of the largest entry.
#[inline]
fn inverse3(m: &[[f64; 3]; 3]) -> Result<[[f64; 3]; 3], Unsupported> {
    let c = |i: usize, j: usize| {
        let (i1, i2, j1, j2) = ((i + 1) % 3, (i + 2) % 3, (j + 1) % 3, (j + 2) % 3);
        m[i1][j1] * m[i2][j2] - m[i1][j2] * m[i2][j1]
    };
    let cof = [[c(0, 0), c(0, 1), c(0, 2)], [c(1, 0), c(1, 1), c(1, 2)], [c(2, 0), c(2, 1), c(2, 2)]];
    let det = m[0][0] * cof[0][0] + m[0][1] * cof[0][1] + m[0][2] * cof[0][2];
    let scale = m.iter().flatten().fold(0.0f64, |s, x| s.max(x.abs()));
    if !(det.abs() > 1e-10 * scale * scale * scale) || !det.is_finite() {
        return Err(Unsupported);
    }
    let r = 1.0 / det;
    // the inverse is the transposed cofactor matrix over the determinant
    Ok([
        [cof[0][0] * r, cof[1][0] * r, cof[2][0] * r],
        [cof[0][1] * r, cof[1][1] * r, cof[2][1] * r],
        [cof[0][2] * r, cof[1][2] * r, cof[2][2] * r],
    ])
}

/// `m v` and `mᵀ v` for 3×3 `m`.
#[inline(always)]
fn mul3(m: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| m[i][0] * v[0] + m[i][1] * v[1] + m[i][2] * v[2])
}
#[inline(always)]
fn tr_mul3(m: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| m[0][i] * v[0] + m[1][i] * v[1] + m[2][i] * v[2])
}

impl BaseColumns {
    /// From the six columns; fails unless the first three are pure
    /// translations and both diagonal blocks are invertible.
    fn new(s: &[Motion<f64>]) -> Result<Self, Unsupported> {
        if s.len() != BB || s[..3].iter().any(|c| c.ang.x != 0.0 || c.ang.y != 0.0 || c.ang.z != 0.0) {
            return Err(Unsupported);
        }
        let (mut a, mut b, mut c) = ([[0.0; 3]; 3], [[0.0; 3]; 3], [[0.0; 3]; 3]);
        for j in 0..3 {
            let (l, w) = (s[j].lin.to_array(), s[j + 3]);
            let (bl, cw) = (w.lin.to_array(), w.ang.to_array());
            for i in 0..3 {
                a[i][j] = l[i];
                b[i][j] = bl[i];
                c[i][j] = cw[i];
            }
        }
        Ok(BaseColumns { a_inv: inverse3(&a)?, b, c_inv: inverse3(&c)? })
    }

    /// `S_b⁻ᵀ f`: `y_l = A⁻ᵀ f_l`, `y_a = C⁻ᵀ (f_a − Bᵀ y_l)`.
    #[inline(always)]
    fn solve_tr(&self, f: [f64; 6]) -> [f64; 6] {
        let yl = tr_mul3(&self.a_inv, [f[0], f[1], f[2]]);
        let bt = tr_mul3(&self.b, yl);
        let ya = tr_mul3(&self.c_inv, [f[3] - bt[0], f[4] - bt[1], f[5] - bt[2]]);
        [yl[0], yl[1], yl[2], ya[0], ya[1], ya[2]]
    }

    /// `S_b⁻¹ ψ`: `x_a = C⁻¹ ψ_a`, `x_l = A⁻¹ (ψ_l − B x_a)`.
    #[inline(always)]
    fn solve(&self, p: [f64; 6]) -> [f64; 6] {
        let xa = mul3(&self.c_inv, [p[3], p[4], p[5]]);
        let bx = mul3(&self.b, xa);
        let xl = mul3(&self.a_inv, [p[0] - bx[0], p[1] - bx[1], p[2] - bx[2]]);
        [xl[0], xl[1], xl[2], xa[0], xa[1], xa[2]]
    }
}

/// Call `$f::<B, N, R>` with constants for the quadruped's shapes (a 6-dof
/// base, 3-dof legs with a point foot or none), the run-time sizes otherwise.
macro_rules! by_shape {
    ($nb:expr, $br:expr, $f:ident $(:: <$g:ident>)? ( $($arg:expr),* )) => {
        match ($nb, $br.n, $br.r) {
            (6, 3, 3) => $f::<6, 3, 3 $(, $g)?>($($arg),*),
            (6, 3, 0) => $f::<6, 3, 0 $(, $g)?>($($arg),*),
            _ => $f::<0, 0, 0 $(, $g)?>($($arg),*),
        }
    };
}

impl BaseSchur {
    /// The structure of `model`'s tree for the feet on the bodies of
    /// `foot_bodies`; unsupported structures (several roots, a root with
    /// more than 6 dofs, a branch with more than 6) make every
    /// [`BaseSchur::prepare`] fail.
    pub fn new<const NB: usize, const NV: usize>(model: &Model<f64, NB, NV>, foot_bodies: &[usize]) -> Self {
        let none = |nf: usize| BaseSchur { nb: None, branches: Vec::new(), foot_branch: vec![None; nf], a: [[0.0; BB]; BB], a_inv: [0.0; BB], sb: BaseColumns::default() };
        let roots = model.bodies.iter().filter(|b| b.parent == NO_PARENT).count();
        let Some(root) = model.bodies.first() else { return none(foot_bodies.len()) };
        if roots != 1 || root.parent != NO_PARENT || root.idx_v != 0 || root.nv() != BB {
            return none(foot_bodies.len());
        }
        let nb = root.nv();
        // the branches: the subtrees of the root's children (depth-first
        // order makes each a contiguous range of dofs)
        let mut branches = Vec::new();
        let mut branch_of_body = vec![None; model.nbodies()];
        for (i, b) in model.bodies.iter().enumerate().skip(1) {
            if b.parent == 0 {
                if b.nv_subtree > BN || branches.len() >= NBR {
                    return none(foot_bodies.len());
                }
                branch_of_body[i] = Some(branches.len());
                branches.push(Branch::new(b.idx_v, b.nv_subtree));
            } else {
                branch_of_body[i] = branch_of_body.get(b.parent).copied().flatten();
            }
        }
        let covered: usize = nb + branches.iter().map(|b| b.n).sum::<usize>();
        if covered != model.nv() {
            return none(foot_bodies.len());
        }
        let foot_branch = foot_bodies.iter().map(|&b| branch_of_body.get(b).copied().flatten()).collect();
        BaseSchur { nb: Some(nb), branches, foot_branch, a: [[0.0; BB]; BB], a_inv: [0.0; BB], sb: BaseColumns::default() }
    }

    /// Whether the structure fits the feet in contact in `modes` (before the
    /// numbers: [`BaseSchur::prepare`] can still fail).
    pub fn fits(&self, feet: &[super::contact_mode::Foot], modes: &[super::contact_mode::ContactState]) -> bool {
        self.nb.is_some()
            && feet.len() == self.foot_branch.len()
            && modes.iter().zip(&self.foot_branch).all(|(m, b)| !m.in_contact() || b.is_some())
    }

    /// Forget the rows of the last state.
    pub fn clear_rows(&mut self) {
        for b in &mut self.branches {
            b.r = 0;
        }
    }

    /// Add the `rows` rows of foot `foot` (global rows from `row`), given
    /// by their spatial rows `spatial` (`[lin; ang]`, force-like: a row of
    /// `J` at a dof with the world subspace column `s` is `r · s`) and along
    /// the foot's chain of dofs `chain` (`jr[p][d]`: row `d` at the dof
    /// `chain[p]`; only the entries past the base's dofs are read, and of a
    /// row `jr[p]` only the first `spatial.len()` entries are used).
    pub fn add_rows(
        &mut self,
        foot: usize,
        row: usize,
        spatial: &[[f64; BB]],
        chain: &[usize],
        jr: &[[f64; BR]],
    ) -> Result<(), Unsupported> {
        let nb = self.nb.ok_or(Unsupported)?;
        let bi = self.foot_branch.get(foot).copied().flatten().ok_or(Unsupported)?;
        let br = self.branches.get_mut(bi).ok_or(Unsupported)?;
        let rows = spatial.len();
        if br.r + rows > BR || chain.len() < nb || jr.len() < chain.len() {
            return Err(Unsupported);
        }
        let (leg, jr_leg) = (&chain[nb..], &jr[nb..chain.len()]);
        // the common case, the branch's first rows along the whole branch
        // (a foot at the end of a serial leg): `Jᵀ` is the rows as given
        if br.r == 0 && leg.len() == br.n && leg.iter().enumerate().all(|(i, &d)| d == br.start + i) {
            if br.n == SQ && rows == SQ {
                // the square shape with constant lengths: moves, not memcpy
                // calls (which `copy_from_slice` of these 144 bytes makes)
                #[allow(clippy::manual_memcpy)]
                for i in 0..SQ {
                    br.v[i] = jr_leg[i];
                    br.jb[i] = spatial[i];
                }
            } else {
                br.v[..br.n].copy_from_slice(jr_leg);
                br.jb[..rows].copy_from_slice(spatial);
            }
            for (d, r) in br.rows[..rows].iter_mut().enumerate() {
                *r = row + d;
            }
            br.r = rows;
            return Ok(());
        }
        for (d, r) in spatial.iter().enumerate() {
            let k = br.r + d;
            br.rows[k] = row + d;
            br.jb[k] = *r;
            for vi in br.v.iter_mut() {
                vi[k] = 0.0;
            }
        }
        for (&dof, jp) in leg.iter().zip(jr_leg) {
            let i = dof.checked_sub(br.start).filter(|&i| i < br.n).ok_or(Unsupported)?;
            let vi = &mut br.v[i];
            for d in 0..rows {
                vi[br.r + d] = jp[d];
            }
        }
        br.r += rows;
        Ok(())
    }

    /// Factor every branch and the reduced base matrix, with the rows added
    /// since [`BaseSchur::clear_rows`], from the terms of
    /// [`dynamics_terms_without_root_rows`]: the branches' blocks of `m`, the
    /// composite momenta `f_crb` of their dofs, the composite inertia of the
    /// whole tree `ic` and the root's world subspace columns `s_b`.
    pub fn prepare<const NV: usize>(
        &mut self,
        m: &[[f64; NV]; NV],
        f_crb: &[Force<f64>; NV],
        ic: &Inertia<f64>,
        s_b: &[Motion<f64>],
    ) -> Result<(), Unsupported> {
        let nb = self.nb.ok_or(Unsupported)?;
        let mut a = inertia6(ic);
        // the square branches' parts, before their symmetric part is taken
        let mut x = [[0.0; BB]; BB];
        let mut any_square = false;
        for br in &mut self.branches {
            br.square = nb == BB && br.n == SQ && br.r == SQ && prepare_square::<NV>(br, m, f_crb, &mut x).is_ok();
            if br.square {
                any_square = true;
            } else {
                by_shape!(nb, br, prepare_branch::<NV>(br, m, f_crb, nb, &mut a))?;
            }
        }
        if any_square {
            // the lower triangle (all that the factor reads)
            for i in 0..BB {
                for j in 0..=i {
                    a[i][j] += 0.5 * (x[i][j] + x[j][i]);
                }
            }
        }
        let mut inv = [0.0; BB];
        cholesky::<BB, BB>(&mut a, &mut inv, nb)?;
        self.sb = BaseColumns::new(s_b)?;
        self.a = a;
        self.a_inv = inv;
        Ok(())
    }

    /// The accelerations (into `ddq`, length nv) and multipliers (into
    /// `lambda`, by global row) of the prepared system for `f = τ − nle` and
    /// the constraint right-hand sides `beta` (by global row).
    pub fn solve(&self, f: &[f64], beta: &[f64], lambda: &mut [f64], ddq: &mut [f64]) {
        let Some(nb) = self.nb else { return };
        let mut fb = [0.0; BB];
        for (x, y) in fb.iter_mut().zip(f) {
            *x = *y;
        }
        let mut rb = self.sb.solve_tr(fb);
        let mut y = [[0.0; BN]; NBR];
        let mut g = [[0.0; BR]; NBR];
        for ((br, y), g) in self.branches.iter().zip(y.iter_mut()).zip(g.iter_mut()) {
            if br.square {
                solve_square_down(br, f, beta, y, &mut rb);
            } else {
                by_shape!(nb, br, solve_branch_down(br, f, beta, y, g, &mut rb));
            }
        }
        forward::<BB, BB>(&self.a, &self.a_inv, &mut rb, nb);
        backward::<BB, BB>(&self.a, &self.a_inv, &mut rb, nb);
        for ((br, y), g) in self.branches.iter().zip(y.iter_mut()).zip(g.iter_mut()) {
            if br.square {
                solve_square_up(br, &rb, f, y, lambda, ddq);
            } else {
                by_shape!(nb, br, solve_branch_up(br, &rb, y, g, lambda, ddq));
            }
        }
        // a_b = S_b⁻¹ ψ
        for (x, a) in ddq.iter_mut().zip(self.sb.solve(rb)) {
            *x = a;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::config::Baumgarte;
    use super::super::contact_mode::{ContactMode, ContactState, Foot};
    use super::super::held::HeldContacts;
    use crate::robots::{quadruped, RobotData, RobotModel};
    use strider_firmware::dynamics::ContactKind;

    /// A small deterministic generator in `[-1, 1)`.
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        }
    }

    fn feet(model: &RobotModel, kinds: [ContactKind; 4]) -> Vec<Foot> {
        quadruped::FEET
            .iter()
            .zip(kinds)
            .map(|(n, kind)| Foot { name: n.to_string(), frame: model.frame_index(n).unwrap(), kind })
            .collect()
    }

    /// Prepare and solve one state both ways; `None` when the general path
    /// is singular. Returns (ddq, lambda) of the Schur path and of the
    /// general path and whether the Schur path was taken.
    #[allow(clippy::type_complexity)]
    fn both(
        model: &RobotModel,
        feet: &[Foot],
        modes: &[ContactState],
        q: &[f64],
        v: &[f64],
        tau: &[f64],
    ) -> Option<((Vec<f64>, Vec<f64>), (Vec<f64>, Vec<f64>), bool)> {
        let nv = model.nv();
        let mut data: Box<RobotData> = Box::default();
        let bg = Some(Baumgarte { kp: 400.0, kd: 40.0 });
        let mut run = |schur: bool| {
            let mut h = HeldContacts::new(model, feet);
            h.set_base_schur(schur);
            h.prepare(model, &mut data, feet, modes, q, v, bg).ok()?;
            let mut ddq = vec![0.0; nv];
            h.solve(tau, &mut ddq);
            Some(((ddq, h.lambda.to_vec()), h.solves_through_base()))
        };
        let (fast, through) = run(true)?;
        let (general, g_through) = run(false)?;
        assert!(!g_through);
        Some((fast, general, through))
    }

    fn assert_close(a: &[f64], b: &[f64], what: &str) {
        assert_close_to(a, b, 1e-12, what);
    }

    /// `a = b` to `tol` times the largest entry of `b` (at least 1).
    fn assert_close_to(a: &[f64], b: &[f64], tol: f64, what: &str) {
        let scale = b.iter().fold(1.0f64, |s, x| s.max(x.abs()));
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            assert!((x - y).abs() <= tol * scale, "{what}[{i}]: {x} vs {y} (scale {scale})");
        }
    }

    /// The textbook Cholesky order (a square root and a division per pivot,
    /// each column scaled as it is made), the reference for `cholesky`.
    fn textbook_cholesky<const C: usize>(a: &[[f64; C]; C], n: usize) -> Option<[[f64; C]; C]> {
        let mut l = [[0.0; C]; C];
        for j in 0..n {
            let mut d = a[j][j];
            for k in 0..j {
                d -= l[j][k] * l[j][k];
            }
            if !(d > 0.0) {
                return None;
            }
            l[j][j] = d.sqrt();
            for i in j + 1..n {
                let mut s = a[i][j];
                for k in 0..j {
                    s -= l[i][k] * l[j][k];
                }
                l[i][j] = s / l[j][j];
            }
        }
        Some(l)
    }

    /// `cholesky` (pivots first, square roots after) gives the textbook
    /// factor to round-off on random symmetric positive definite matrices
    /// of every size up to 6 (entries above the diagonal ignored, the
    /// reciprocal diagonal returned), and fails on singular and indefinite
    /// ones.
    #[test]
    fn cholesky_matches_the_textbook_order() {
        let mut rng = Lcg(11);
        for n in 1..=6 {
            for trial in 0..50 {
                // A = G Gᵀ + δ 1 with a spread of conditioning
                let mut g = [[0.0; 6]; 6];
                for row in g.iter_mut().take(n) {
                    for x in row.iter_mut().take(n) {
                        *x = rng.next();
                    }
                }
                let delta = [1.0, 1e-3, 1e-6][trial % 3];
                let mut a = [[0.0; 6]; 6];
                for i in 0..n {
                    for j in 0..n {
                        a[i][j] = (0..n).map(|k| g[i][k] * g[j][k]).sum::<f64>() + if i == j { delta } else { 0.0 };
                    }
                }
                let want = textbook_cholesky(&a, n).unwrap();
                let mut got = a;
                // garbage above the diagonal must not be read
                for i in 0..n {
                    for j in i + 1..n {
                        got[i][j] = f64::NAN;
                    }
                }
                let mut inv = [0.0; 6];
                super::cholesky::<0, 6>(&mut got, &mut inv, n).unwrap();
                // the textbook factor's own sensitivity: cond(A) ε
                let tol = 1e-13 / delta;
                for i in 0..n {
                    assert_close_to(&got[i][..=i], &want[i][..=i], tol, &format!("n {n} trial {trial} row {i}"));
                    let r = 1.0 / want[i][i];
                    assert!((inv[i] - r).abs() <= tol * r, "n {n} trial {trial}: 1/l[{i}][{i}] {} vs {r}", inv[i]);
                }
            }
        }
        // singular (rank one) and indefinite matrices fail
        let mut a = [[0.0; 3]; 3];
        let u = [1.0, 2.0, -0.5];
        for i in 0..3 {
            for j in 0..3 {
                a[i][j] = u[i] * u[j];
            }
        }
        let mut inv = [0.0; 3];
        assert!(super::cholesky::<3, 3>(&mut a.clone(), &mut inv, 3).is_err());
        // pivots 2, 3/2, then −1 − 2/3
        let mut a = [[2.0, 0.0, 0.0], [1.0, 2.0, 0.0], [0.0, 1.0, -1.0]];
        assert!(super::cholesky::<3, 3>(&mut a, &mut inv, 3).is_err());
        // and a positive definite one succeeds: 4 = 2², L = [2 0; 1 √2]
        let mut a = [[4.0, 0.0], [2.0, 3.0]];
        let mut inv = [0.0; 2];
        super::cholesky::<2, 2>(&mut a, &mut inv, 2).unwrap();
        assert_close_to(&[a[0][0], a[1][0], a[1][1], inv[1]], &[2.0, 1.0, 2f64.sqrt(), 0.5f64.sqrt()], 1e-15, "2×2");
    }

    /// The solve through the base equals the sparse factor and Delassus
    /// path on random states, torques, anchors and sets of feet in contact,
    /// for both bases.
    #[test]
    fn through_the_base_matches_the_sparse_path() {
        let mut rng = Lcg(7);
        for model in [quadruped::quadruped().unwrap(), quadruped::quadruped_quaternion().unwrap()] {
            let feet = feet(&model, [ContactKind::Point; 4]);
            let (nq, nv) = (model.nq(), model.nv());
            let q0: Vec<f64> = if nq == 19 {
                quadruped::standing_configuration_quaternion().to_vec()
            } else {
                quadruped::standing_configuration().to_vec()
            };
            let mut checked = 0;
            for trial in 0..40 {
                let mut q: Vec<f64> = q0.iter().map(|x| x + 0.3 * rng.next()).collect();
                model.normalize(&mut q).unwrap();
                let v: Vec<f64> = (0..nv).map(|_| 2.0 * rng.next()).collect();
                let tau: Vec<f64> = (0..nv).map(|i| if i < 6 { 0.0 } else { 0.5 * rng.next() }).collect();
                let mut modes = vec![ContactState::free(); 4];
                for (i, m) in modes.iter_mut().enumerate() {
                    // every foot in contact in half of the trials, a random set otherwise
                    let on = trial % 2 == 0 || rng.next() > 0.0;
                    m.mode = if on { ContactMode::Stick } else { ContactMode::Free };
                    m.anchor = [0.02 * rng.next() + 0.01 * i as f64, 0.02 * rng.next(), 0.01 * rng.next()];
                }
                let Some(((ddq, lam), (ddq_ref, lam_ref), through)) = both(&model, &feet, &modes, &q, &v, &tau) else {
                    continue;
                };
                assert!(through, "trial {trial}: the quadruped's point feet go through the base");
                assert_close(&ddq, &ddq_ref, "ddq");
                assert_close(&lam, &lam_ref, "lambda");
                checked += 1;
            }
            assert!(checked >= 30, "only {checked} states checked");
        }
    }

    /// Feet that do not end their branch (a point foot on the third body of
    /// a 4-dof leg, one leg with a second point foot at its tip) take the
    /// general row placement, and match the sparse path too.
    #[test]
    fn feet_inside_their_branch_match_the_sparse_path() {
        use strider_firmware::model::{Joint, Model};
        use strider_firmware::spatial::{Inertia, Mat3, Se3, Vec3};
        let mut m: RobotModel = Model::new("two long legs").unwrap();
        let inertia = |mass: f64, c: [f64; 3]| {
            let i = [[0.03, 0.001, -0.002], [0.001, 0.02, 0.0015], [-0.002, 0.0015, 0.025]];
            Inertia::new(mass, Vec3::from_array(c), Mat3::from_f64(i))
        };
        let at = |x: f64, y: f64, z: f64| Se3::translation(Vec3::new(x, y, z));
        let base = m.add_body("base", None, Joint::FreeFlyer, Se3::identity(), inertia(3.0, [0.01, -0.02, 0.03])).unwrap();
        let axis = Vec3::new(0.3, 0.9, -0.2).scale(1.0 / (0.09f64 + 0.81 + 0.04).sqrt());
        let mut names = Vec::new();
        for (leg, y) in [("l", 0.12), ("r", -0.12)] {
            let hip = m.add_body(&format!("hip_{leg}"), Some(base), Joint::RevoluteX, at(0.2, y, -0.05), inertia(0.5, [0.0, 0.01, -0.04]));
            let thigh = m.add_body(&format!("thigh_{leg}"), hip.ok(), Joint::RevoluteY, at(0.0, 0.03, -0.1), inertia(0.4, [0.01, 0.0, -0.08]));
            let shank = m
                .add_body(&format!("shank_{leg}"), thigh.ok(), Joint::revolute(axis), at(0.01, 0.0, -0.16), inertia(0.2, [0.0, -0.005, -0.07]))
                .unwrap();
            let toe = m.add_body(&format!("toe_{leg}"), Some(shank), Joint::RevoluteY, at(0.0, 0.0, -0.15), inertia(0.05, [0.02, 0.0, -0.01])).unwrap();
            m.add_frame(&format!("ankle_{leg}"), shank, at(0.0, 0.01, -0.14)).unwrap();
            m.add_frame(&format!("tip_{leg}"), toe, at(0.05, 0.0, -0.02)).unwrap();
            names.push(format!("ankle_{leg}"));
            if leg == "r" {
                names.push(format!("tip_{leg}"));
            }
        }
        let feet: Vec<Foot> =
            names.iter().map(|n| Foot { name: n.clone(), frame: m.frame_index(n).unwrap(), kind: ContactKind::Point }).collect();
        let (nq, nv) = (m.nq(), m.nv());
        let mut rng = Lcg(11);
        let mut checked = 0;
        for _ in 0..20 {
            let mut q: Vec<f64> = (0..nq).map(|_| 0.4 * rng.next()).collect();
            m.normalize(&mut q).unwrap();
            let v: Vec<f64> = (0..nv).map(|_| rng.next()).collect();
            let tau: Vec<f64> = (0..nv).map(|i| if i < 6 { 0.0 } else { 0.3 * rng.next() }).collect();
            let mut modes = vec![ContactState::free(); feet.len()];
            for (i, md) in modes.iter_mut().enumerate() {
                md.mode = ContactMode::Stick;
                md.anchor = [0.02 * rng.next(), 0.1 * i as f64, -0.3];
            }
            let Some(((ddq, lam), (ddq_ref, lam_ref), through)) = both(&m, &feet, &modes, &q, &v, &tau) else { continue };
            // the right leg's 6 rows on its 4 dofs are dependent: the sparse path
            assert!(!through);
            assert_eq!(ddq, ddq_ref);
            assert_eq!(lam, lam_ref);
            // without the tip, every foot goes through the base
            modes[2].mode = ContactMode::Free;
            let Some(((ddq, lam), (ddq_ref, lam_ref), through)) = both(&m, &feet, &modes, &q, &v, &tau) else { continue };
            assert!(through);
            // rounding only: these random legs come near singular postures
            // (up to ~1e-11 relative seen), a wrong term would show at O(1)
            assert_close_to(&ddq, &ddq_ref, 1e-10, "ddq");
            assert_close_to(&lam, &lam_ref, 1e-10, "lambda");
            checked += 1;
        }
        assert!(checked >= 15, "only {checked} states checked");
    }

    /// A flat foot has 6 rows on a 3-dof leg: its branch system is singular,
    /// so the sparse path solves it (and gives the same as with the base
    /// path switched off).
    #[test]
    fn a_flat_foot_on_a_three_dof_leg_takes_the_sparse_path() {
        let model = quadruped::quadruped().unwrap();
        let feet = feet(&model, [ContactKind::Flat, ContactKind::Point, ContactKind::Point, ContactKind::Point]);
        let q = quadruped::standing_configuration();
        let v = vec![0.1; model.nv()];
        let tau = vec![0.0; model.nv()];
        let mut modes = vec![ContactState::free(); 4];
        modes[0].mode = ContactMode::Stick;
        modes[2].mode = ContactMode::Stick;
        let (fast, general, through) = both(&model, &feet, &modes, &q, &v, &tau).expect("prepared");
        assert!(!through);
        assert_eq!(fast, general);
    }
}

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
//! For a quadruped on four point feet this is four 3×3 factors of `M_ii`,
//! four 3×3 factors of `S_i` and one 6×6 factor, about 2 000 flops to prepare
//! and 600 to solve, instead of the sparse factor of the whole `M`, the
//! 12×12 Delassus matrix and its factor. It needs every foot in contact to
//! sit on a branch (not on the root body) with `S_i` positive definite (the
//! foot's rows independent on its branch's dofs: e.g. a point foot on a
//! 3-dof leg away from its singular postures, not a flat foot on one);
//! [`super::held::HeldContacts`] uses the general sparse path otherwise.
#![allow(clippy::needless_range_loop)]

use strider_firmware::model::{Model, NO_PARENT};

/// The most base dofs (a free-flyer).
const BB: usize = 6;
/// The most dofs of one branch.
const BN: usize = 6;
/// The most contact rows on one branch.
const BR: usize = 6;
/// The most branches.
const NBR: usize = 8;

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
    /// `J_ib` (rows × base dofs) and `J_i` (rows × branch dofs).
    jb: [[f64; BB]; BR],
    jl: [[f64; BN]; BR],
    /// Cholesky factor of `M_ii` (lower).
    lm: [[f64; BN]; BN],
    /// `M_ib` (branch dofs × base dofs).
    mib: [[f64; BB]; BN],
    /// `P_i = M_ii⁻¹ M_ib`.
    p: [[f64; BB]; BN],
    /// `W_i = M_ii⁻¹ J_iᵀ` (branch dofs × rows).
    w: [[f64; BR]; BN],
    /// Cholesky factor of `S_i = J_i W_i` (lower).
    ls: [[f64; BR]; BR],
    /// `F_i = L_S⁻¹ (J_ib − J_i P_i)` (rows × base dofs).
    f: [[f64; BB]; BR],
}

impl Branch {
    fn new(start: usize, n: usize) -> Self {
        Branch {
            start,
            n,
            r: 0,
            rows: [0; BR],
            jb: [[0.0; BB]; BR],
            jl: [[0.0; BN]; BR],
            lm: [[0.0; BN]; BN],
            mib: [[0.0; BB]; BN],
            p: [[0.0; BB]; BN],
            w: [[0.0; BR]; BN],
            ls: [[0.0; BR]; BR],
            f: [[0.0; BB]; BR],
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
    /// Cholesky factor of the reduced base matrix (lower).
    a: [[f64; BB]; BB],
}

/// The length of a kernel's loop: the constant `N`, or the run-time `n` for
/// `N = 0`, at most the capacity `C`.
#[inline(always)]
const fn len<const N: usize, const C: usize>(n: usize) -> usize {
    let l = if N == 0 { n } else { N };
    if l < C {
        l
    } else {
        C
    }
}

/// Lower Cholesky factor of the leading `n×n` block of `a` in place (lower
/// triangle read). Fails on a pivot below `64 ε` times the largest diagonal
/// entry (or not finite).
#[inline(always)]
fn cholesky<const N: usize, const C: usize>(a: &mut [[f64; C]; C], n: usize) -> Result<(), Unsupported> {
    let n = len::<N, C>(n);
    let mut scale = 0.0f64;
    for j in 0..n {
        scale = scale.max(a[j][j].abs());
    }
    let tiny = scale * f64::EPSILON * 64.0;
    for j in 0..n {
        let mut d = a[j][j];
        for k in 0..j {
            d -= a[j][k] * a[j][k];
        }
        if !(d > tiny) || !d.is_finite() {
            return Err(Unsupported);
        }
        let l = d.sqrt();
        a[j][j] = l;
        let inv = 1.0 / l;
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

/// `x ← L⁻¹ x` for the lower factor `l` (leading `n×n`).
#[inline(always)]
fn forward<const N: usize, const C: usize>(l: &[[f64; C]; C], x: &mut [f64; C], n: usize) {
    let n = len::<N, C>(n);
    for i in 0..n {
        let mut s = x[i];
        for k in 0..i {
            s -= l[i][k] * x[k];
        }
        x[i] = s / l[i][i];
    }
}

/// `x ← L⁻ᵀ x` for the lower factor `l` (leading `n×n`).
#[inline(always)]
fn backward<const N: usize, const C: usize>(l: &[[f64; C]; C], x: &mut [f64; C], n: usize) {
    let n = len::<N, C>(n);
    for i in (0..n).rev() {
        let mut s = x[i];
        for k in i + 1..n {
            s -= l[k][i] * x[k];
        }
        x[i] = s / l[i][i];
    }
}

/// Factor one branch: `M_ii`, `P_i`, `W_i`, `S_i`, `F_i`, and add its part
/// `−M_bi P_i + F_iᵀ F_i` to the lower triangle of the reduced base matrix
/// `a`. `B`, `N`, `R`: the base dofs, branch dofs and rows, constants for the
/// common shapes (0: the run-time `nb`, `br.n`, `br.r`).
#[inline(always)]
fn prepare_branch<const B: usize, const N: usize, const R: usize, const NV: usize>(
    br: &mut Branch,
    m: &[[f64; NV]; NV],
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
        for c in 0..nb {
            br.mib[i][c] = mi[c];
        }
    }
    cholesky::<N, BN>(&mut br.lm, n)?;
    // P = M_ii⁻¹ M_ib, W = M_ii⁻¹ J_iᵀ, column by column
    for c in 0..nb {
        let mut x = [0.0; BN];
        for i in 0..n {
            x[i] = br.mib[i][c];
        }
        forward::<N, BN>(&br.lm, &mut x, n);
        backward::<N, BN>(&br.lm, &mut x, n);
        for i in 0..n {
            br.p[i][c] = x[i];
        }
    }
    for k in 0..r {
        let mut x = [0.0; BN];
        x[..n].copy_from_slice(&br.jl[k][..n]);
        forward::<N, BN>(&br.lm, &mut x, n);
        backward::<N, BN>(&br.lm, &mut x, n);
        for i in 0..n {
            br.w[i][k] = x[i];
        }
    }
    // S = J_i W (lower triangle), E = J_ib − J_i P
    for k in 0..r {
        for l in 0..=k {
            let mut s = 0.0;
            for i in 0..n {
                s += br.jl[k][i] * br.w[i][l];
            }
            br.ls[k][l] = s;
        }
        for c in 0..nb {
            let mut s = br.jb[k][c];
            for i in 0..n {
                s -= br.jl[k][i] * br.p[i][c];
            }
            br.f[k][c] = s;
        }
    }
    cholesky::<R, BR>(&mut br.ls, r)?;
    // F = L_S⁻¹ E, column by column
    for c in 0..nb {
        let mut x = [0.0; BR];
        for k in 0..r {
            x[k] = br.f[k][c];
        }
        forward::<R, BR>(&br.ls, &mut x, r);
        for k in 0..r {
            br.f[k][c] = x[k];
        }
    }
    // a −= M_bi P, a += Fᵀ F (lower triangle)
    for x in 0..nb {
        for y in 0..=x {
            let mut s = 0.0;
            for i in 0..n {
                s -= br.mib[i][x] * br.p[i][y];
            }
            for k in 0..r {
                s += br.f[k][x] * br.f[k][y];
            }
            a[x][y] += s;
        }
    }
    Ok(())
}

/// The first half of a branch's solve: `u_i = M_ii⁻¹ f_i` (into `u`),
/// `g_i = L_S⁻¹ (β_i − J_i u_i)` (into `g`), and `− M_bi u_i + F_iᵀ g_i`
/// added to the base right-hand side `rb`.
#[inline(always)]
fn solve_branch_down<const B: usize, const N: usize, const R: usize>(
    br: &Branch,
    nb: usize,
    f: &[f64],
    beta: &[f64],
    u: &mut [f64; BN],
    g: &mut [f64; BR],
    rb: &mut [f64; BB],
) {
    let (nb, n, r) = (len::<B, BB>(nb), len::<N, BN>(br.n), len::<R, BR>(br.r));
    for i in 0..n {
        u[i] = f.get(br.start + i).copied().unwrap_or(0.0);
    }
    forward::<N, BN>(&br.lm, u, n);
    backward::<N, BN>(&br.lm, u, n);
    for k in 0..r {
        let mut s = beta.get(br.rows[k]).copied().unwrap_or(0.0);
        for i in 0..n {
            s -= br.jl[k][i] * u[i];
        }
        g[k] = s;
    }
    forward::<R, BR>(&br.ls, g, r);
    for c in 0..nb {
        let mut s = 0.0;
        for i in 0..n {
            s -= br.mib[i][c] * u[i];
        }
        for k in 0..r {
            s += br.f[k][c] * g[k];
        }
        rb[c] += s;
    }
}

/// The second half: `λ_i = L_S⁻ᵀ (g_i − F_i a_b)` (into `lambda` at the
/// branch's rows) and `a_i = u_i − P_i a_b + W_i λ_i` (into `ddq`).
#[inline(always)]
fn solve_branch_up<const B: usize, const N: usize, const R: usize>(
    br: &Branch,
    nb: usize,
    ab: &[f64; BB],
    u: &[f64; BN],
    g: &mut [f64; BR],
    lambda: &mut [f64],
    ddq: &mut [f64],
) {
    let (nb, n, r) = (len::<B, BB>(nb), len::<N, BN>(br.n), len::<R, BR>(br.r));
    for k in 0..r {
        let mut s = g[k];
        for c in 0..nb {
            s -= br.f[k][c] * ab[c];
        }
        g[k] = s;
    }
    backward::<R, BR>(&br.ls, g, r);
    for k in 0..r {
        if let Some(l) = lambda.get_mut(br.rows[k]) {
            *l = g[k];
        }
    }
    for i in 0..n {
        let mut s = u[i];
        for c in 0..nb {
            s -= br.p[i][c] * ab[c];
        }
        for k in 0..r {
            s += br.w[i][k] * g[k];
        }
        if let Some(x) = ddq.get_mut(br.start + i) {
            *x = s;
        }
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
        let none = |nf: usize| BaseSchur { nb: None, branches: Vec::new(), foot_branch: vec![None; nf], a: [[0.0; BB]; BB] };
        let roots = model.bodies.iter().filter(|b| b.parent == NO_PARENT).count();
        let Some(root) = model.bodies.first() else { return none(foot_bodies.len()) };
        if roots != 1 || root.parent != NO_PARENT || root.idx_v != 0 || root.nv() > BB {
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
        BaseSchur { nb: Some(nb), branches, foot_branch, a: [[0.0; BB]; BB] }
    }

    /// Forget the rows of the last state.
    pub fn clear_rows(&mut self) {
        for b in &mut self.branches {
            b.r = 0;
        }
    }

    /// Add the `rows` rows of foot `foot` (global rows from `row`), given
    /// along its chain of dofs `chain` (`jr[p][d]`: row `d` at the dof
    /// `chain[p]`).
    pub fn add_rows(
        &mut self,
        foot: usize,
        row: usize,
        rows: usize,
        chain: &[usize],
        jr: &[[f64; BR]],
    ) -> Result<(), Unsupported> {
        let nb = self.nb.ok_or(Unsupported)?;
        let bi = self.foot_branch.get(foot).copied().flatten().ok_or(Unsupported)?;
        let br = self.branches.get_mut(bi).ok_or(Unsupported)?;
        if br.r + rows > BR {
            return Err(Unsupported);
        }
        for d in 0..rows {
            let k = br.r + d;
            br.rows[k] = row + d;
            br.jb[k] = [0.0; BB];
            br.jl[k] = [0.0; BN];
            for (&dof, jp) in chain.iter().zip(jr) {
                if dof < nb {
                    br.jb[k][dof] = jp[d];
                } else {
                    let i = dof.checked_sub(br.start).filter(|&i| i < br.n).ok_or(Unsupported)?;
                    br.jl[k][i] = jp[d];
                }
            }
        }
        br.r += rows;
        Ok(())
    }

    /// Factor every branch and the reduced base matrix from the (full,
    /// symmetric) mass matrix `m`, with the rows added since
    /// [`BaseSchur::clear_rows`].
    pub fn prepare<const NV: usize>(&mut self, m: &[[f64; NV]; NV]) -> Result<(), Unsupported> {
        let nb = self.nb.ok_or(Unsupported)?;
        let mut a = [[0.0; BB]; BB];
        for x in 0..nb {
            for y in 0..=x {
                a[x][y] = m[x][y];
            }
        }
        for br in &mut self.branches {
            by_shape!(nb, br, prepare_branch::<NV>(br, m, nb, &mut a))?;
        }
        match nb {
            6 => cholesky::<6, BB>(&mut a, nb)?,
            _ => cholesky::<0, BB>(&mut a, nb)?,
        }
        self.a = a;
        Ok(())
    }

    /// The accelerations (into `ddq`, length nv) and multipliers (into
    /// `lambda`, by global row) of the prepared system for `f = τ − nle` and
    /// the constraint right-hand sides `beta` (by global row).
    pub fn solve(&self, f: &[f64], beta: &[f64], lambda: &mut [f64], ddq: &mut [f64]) {
        let Some(nb) = self.nb else { return };
        let mut rb = [0.0; BB];
        for c in 0..nb {
            rb[c] = f.get(c).copied().unwrap_or(0.0);
        }
        let mut u = [[0.0; BN]; NBR];
        let mut g = [[0.0; BR]; NBR];
        for ((br, u), g) in self.branches.iter().zip(u.iter_mut()).zip(g.iter_mut()) {
            by_shape!(nb, br, solve_branch_down(br, nb, f, beta, u, g, &mut rb));
        }
        match nb {
            6 => {
                forward::<6, BB>(&self.a, &mut rb, nb);
                backward::<6, BB>(&self.a, &mut rb, nb);
            }
            _ => {
                forward::<0, BB>(&self.a, &mut rb, nb);
                backward::<0, BB>(&self.a, &mut rb, nb);
            }
        }
        for ((br, u), g) in self.branches.iter().zip(u.iter()).zip(g.iter_mut()) {
            by_shape!(nb, br, solve_branch_up(br, nb, &rb, u, g, lambda, ddq));
        }
        for (x, a) in ddq.iter_mut().zip(&rb[..nb]) {
            *x = *a;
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
        let scale = b.iter().fold(1.0f64, |s, x| s.max(x.abs()));
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            assert!((x - y).abs() <= 1e-12 * scale, "{what}[{i}]: {x} vs {y} (scale {scale})");
        }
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

//! The transcription of a gait problem into a sparse NLP by Hermite-Simpson
//! direct collocation (DIRCOL's scheme, Sect. 4.1).
//!
//! Variables, per phase: at each of the `2n + 1` collocation points (grid
//! points and interval midpoints) `q`, `q̇`, `q̈` and the contact forces `λ`
//! of the phase's stance feet; at each of the `n + 1` grid points the controls
//! `u` (piecewise linear: a midpoint's control is the mean of its neighbours);
//! the phase duration `T`. At each impact, the impulses `Λ`.
//!
//! The dynamics are imposed at every collocation point as the inverse-dynamics
//! residual (RNEA) with `q̈` a variable, not as `q̈ = FD(q, q̇, u, λ)`: every
//! constraint then depends on the variables of one point only, RNEA is O(N)
//! without the mass matrix factorization and Delassus solve of the constrained
//! forward dynamics, and its dual-number Jacobian is cheap and block sparse;
//! the price, `nv` more variables and equations per point, is paid by a sparse
//! KKT factorization that does not care.
//!
//! With the reduced dynamics (`dynamics.reduced`, [`super::reduced`]) a
//! phase's points hold only the independent `q₁`, `q̇₁`, `q̈₁` (no contact
//! forces), the phase its stance feet's contact points, and every phase
//! boundary is one [`super::reduced::LinkFn`] in place of the linear
//! continuity rows, the impact and the start conditions.
//!
//! The exact Hessian of the Lagrangian is a sum over independent blocks and
//! is evaluated on all cores (`STRIDER_HESSIAN_THREADS` to override).
//!
//! Scaling: forces are variables in units of the robot's weight, torques in
//! units of `Setup::u_scale` N·m (`solver.torque_unit`, default [`U_SCALE`]), impulses in units of mass × 1 m/s.

use std::cell::RefCell;
use std::sync::Arc;

use rand::{Rng, SeedableRng};

use super::ad::{Ad, Ad2};
use super::funcs::{DefectFn, HoldFn, ImpactFn, Kind, LinFn, PointFn, RateFn, SlideFn, StartFn, INTEGRANDS};
use super::setup::{Setup, SpeedMode};

/// Torque unit of the control variables (N·m).
pub const U_SCALE: f64 = 50.0;
// (the default of `solver.torque_unit`; the transcription uses `s.u_scale`)

/// Bound of the velocity corrections `γ` of `contact.hold` (the
/// coefficients of `J(q_m)ᵀ γ`, which adds to `q̇_m` in rad/s and m/s): far
/// above the collocation error they absorb.
pub const GAMMA_BOUND: f64 = 1e3;

/// Bound of the J_s2 parameter `σ` (kg·m²/s).
pub const S_H_BOUND: f64 = 1e3;

/// The bound on a reduced phase's contact point coordinates (`x, y`, m,
/// world frame): as far as the base's own default bounds, so that a gait
/// anywhere on the plane has its contact points inside them (the lateral
/// position is free, and a solve can end metres from where it started).
pub const CONTACT_POINT_BOUND: f64 = 1e3;

/// Variable indices of one phase.
#[derive(Debug, Clone)]
pub struct PhaseVars {
    /// Intervals.
    pub n: usize,
    /// Interval shares of the phase duration (sum 1).
    pub frac: Vec<f64>,
    /// Stance feet.
    pub stance: Vec<usize>,
    /// First variable of the point blocks.
    pub p0: usize,
    /// Variables per point.
    pub psz: usize,
    /// First control variable.
    pub u0: usize,
    /// The duration variable.
    pub t: usize,
    /// Positions (and velocities, accelerations) per point: `nv`, or with the
    /// reduced dynamics the independent ones (`q` of point `j` at `q(j)`,
    /// `q̇` at `q(j) + nx`, `q̈` at `q(j) + 2 nx`).
    pub nx: usize,
    /// With the reduced dynamics: the first of the stance feet's contact
    /// points (`x, y` per stance foot, m; the phase's own variables).
    pub pc: Option<usize>,
    /// Per-interval copies of the duration (`tk[0] = t`), chained by
    /// `tk[k] = tk[k-1]`: each defect then reads a local variable, which keeps
    /// the KKT matrix banded instead of giving it a dense column per phase.
    pub tk: Vec<usize>,
    /// Under `contact.hold`, in a phase with feet down: the first velocity
    /// correction `γ` ([`DefectFn::hold`]), [`Setup::rows_per_foot`] per
    /// stance foot per interval (interval `k`'s at `gamma + k · rows`).
    pub gamma: Option<usize>,
}

impl PhaseVars {
    /// First variable of point `j` (`q`; then `q̇`, `q̈`, and in the full DAE `λ`).
    pub fn q(&self, j: usize) -> usize {
        self.p0 + j * self.psz
    }
    /// Start of the control block of grid point `k`.
    pub fn u(&self, k: usize, nu: usize) -> usize {
        self.u0 + k * nu
    }
    /// The phase fraction at point `j` (0 at the start, 1 at the end).
    pub fn s(&self, j: usize) -> f64 {
        let k = j / 2;
        let before: f64 = self.frac[..k.min(self.n)].iter().sum();
        if j % 2 == 1 {
            before + 0.5 * self.frac[k]
        } else {
            before
        }
    }
}

/// One block: a function, where its inputs come from and where its outputs go.
struct Block {
    f: F,
    label: String,
    inputs: Vec<Vec<(usize, f64)>>,
    kinds: Vec<Kind>,
    rows: Vec<usize>,
    /// (duration variable, quadrature weight) pairs for integrand outputs: an
    /// integrand contributes `Σ wq·T · out` to its integral.
    quad: Vec<(usize, f64)>,
    /// (output, input, coefficient, triplet).
    jmap: Vec<(usize, usize, f64, usize)>,
    /// Nonzero (integrand output, input) pairs of the Jacobian.
    ijac: Vec<(usize, usize)>,
    /// Hessian: the inputs that enter nonlinearly (positions into `inputs`).
    hvars: Vec<usize>,
    /// Hessian: the positions in `hvars` whose columns are computed, a
    /// vertex cover of the nonzero pattern (every nonzero entry has a row or
    /// a column in it).
    hcols: Vec<usize>,

    /// Hessian: (position i, position j ≤ i in `hvars`, coefficient, triplet).
    hmap: Vec<(usize, usize, f64, usize)>,
    /// Hessian cross terms duration × integrand: (output, input, coefficient
    /// including the quadrature weight, triplet).
    tmap: Vec<(usize, usize, f64, usize)>,
    /// Where the sparsity patterns are sampled (inputs), if not at random:
    /// the reduced dynamics' functions are defined near a standing robot only.
    center: Option<Vec<f64>>,
}

impl Block {
    fn new(label: String, f: F, inputs: Vec<Vec<(usize, f64)>>, kinds: Vec<Kind>, quad: Vec<(usize, f64)>) -> Self {
        Block {
            f,
            label,
            inputs,
            kinds,
            rows: Vec::new(),
            quad,
            jmap: Vec::new(),
            ijac: Vec::new(),
            hvars: Vec::new(),
            hcols: Vec::new(),
            hmap: Vec::new(),
            tmap: Vec::new(),
            center: None,
        }
    }

    /// A random point of the inputs at which to sample the sparsity patterns:
    /// within ±0.005 of [`Self::center`] if there is one, else in `[-0.5, 0.7)`.
    fn sample(&self, rng: &mut rand_chacha::ChaCha8Rng) -> Vec<f64> {
        match &self.center {
            Some(c) => c.iter().map(|x| x + rng.gen_range(-0.005..0.005)).collect(),
            None => (0..self.inputs.len()).map(|_| rng.gen_range(-0.6..0.6) + 0.1).collect(),
        }
    }

    /// A key for the structure of the function (blocks with equal keys have
    /// equal Hessian sparsity in input space), or `None` if it is linear.
    fn structure_key(&self) -> Option<String> {
        let nin = self.inputs.len();
        match &self.f {
            F::Point(f) => Some(format!("point {:?} {nin}", f.stance)),
            F::Defect(f) => Some(format!("defect {:?} {nin}", f.hold.as_ref().map(|h| &h.1))),
            F::Rate(_) => Some(format!("rate {nin}")),
            F::Start(f) => Some(format!("start {:?} {:?} {nin}", f.new_feet, f.still_feet)),
            F::Slide(f) => Some(format!("slide {:?} {nin}", f.feet)),
            F::Hold(f) => Some(format!("hold {:?} {nin}", f.feet)),
            F::Impact(f) => Some(format!("impact {:?} {nin}", f.feet)),
            F::Link(f) => Some(format!("link {:?} {:?} {:?} {} {} {} {nin}", f.prev, f.this, f.new_feet, f.wrap, f.mirror, f.impact)),
            F::Lin(_) => None,
        }
    }
}

enum F {
    Point(PointFn),
    Defect(DefectFn),
    Rate(RateFn),
    Start(StartFn),
    Slide(SlideFn),
    Hold(HoldFn),
    Impact(ImpactFn),
    Link(super::reduced::LinkFn),
    Lin(LinFn),
}

macro_rules! with_f {
    ($f:expr, $g:ident => $body:expr) => {
        match $f {
            F::Point($g) => $body,
            F::Defect($g) => $body,
            F::Rate($g) => $body,
            F::Start($g) => $body,
            F::Slide($g) => $body,
            F::Hold($g) => $body,
            F::Impact($g) => $body,
            F::Link($g) => $body,
            F::Lin($g) => $body,
        }
    };
}

/// Everything one evaluation produces.
#[derive(Debug, Clone, Default)]
pub struct Eval {
    /// The point.
    pub x: Vec<f64>,
    /// Objective.
    pub f: f64,
    /// Constraints.
    pub g: Vec<f64>,
    /// The integrals of the integrands (Joule loss J, ∫|P| J, postural m²s, ∫uᵀu).
    pub integrals: [f64; INTEGRANDS],
    /// Whether the derivatives are filled.
    pub has_deriv: bool,
    /// Objective gradient.
    pub grad: Vec<f64>,
    /// Jacobian values (triplet order).
    pub jac: Vec<f64>,
    /// Per block, the Jacobian rows of its integrand outputs (`outputs × inputs`,
    /// row-major over all outputs; empty for blocks without integrands).
    pub bjac: Vec<Vec<f64>>,
    /// The gradients of the integrals (dense, one per integrand).
    pub dint: Vec<Vec<f64>>,
}

/// The transcribed NLP.
pub struct Transcription {
    /// The problem.
    pub s: Arc<Setup>,
    /// Per-phase variables.
    pub phases: Vec<PhaseVars>,
    /// Impulse variables per phase start (first variable, rows), if an impact.
    pub impulses: Vec<Option<(usize, usize)>>,
    /// Number of variables.
    pub n: usize,
    /// Variable bounds.
    pub xl: Vec<f64>,
    /// Variable bounds.
    pub xu: Vec<f64>,
    /// Constraint bounds.
    pub gl: Vec<f64>,
    /// Constraint bounds.
    pub gu: Vec<f64>,
    /// Jacobian rows.
    pub jrow: Vec<usize>,
    /// Jacobian columns.
    pub jcol: Vec<usize>,
    /// Hessian of the Lagrangian: rows (lower triangle, `row >= col`).
    pub hrow: Vec<usize>,
    /// Hessian of the Lagrangian: columns.
    pub hcol: Vec<usize>,
    /// The auxiliary parameter `σ` of J_s2 (the smallest S_H, kg·m²/s), when
    /// the objective has one.
    pub sigma: Option<usize>,
    blocks: Vec<Block>,
    x_first: usize,
    x_last: usize,
    /// Hessian entries of the distance division: (row, column, triplet).
    dmap: Vec<(usize, usize, usize)>,
    ad: RefCell<Ad>,
    /// One second-order workspace per Hessian worker thread (the first is
    /// the pattern's; the others are made at the first Hessian).
    ad2: RefCell<Vec<Ad2>>,
    cache: RefCell<Eval>,
    /// Seconds spent in function and derivative evaluation.
    pub eval_seconds: RefCell<f64>,
}

impl Transcription {
    /// Transcribe `s` on a grid of `fracs[p]` interval shares per phase.
    pub fn new(s: Arc<Setup>, fracs: &[Vec<f64>]) -> Self {
        let nv = s.model.nv();
        let nu = s.nu();
        let nr = s.rows_per_foot();
        let nrow = s.normal_row();
        let fs = s.mass * s.g;
        let is = s.mass;
        let np = s.phases.len();
        let mut n = 0;
        let mut xl = Vec::new();
        let mut xu = Vec::new();
        let mut push = |n: &mut usize, lo: f64, hi: f64| {
            xl.push(lo);
            xu.push(hi);
            *n += 1;
        };
        let mut phases = Vec::new();
        let red = s.reduced.is_some();
        for (p, ph) in s.phases.iter().enumerate() {
            let nint = fracs[p].len();
            let ind = s.independent(&ph.stance);
            let nx = ind.len();
            let psz = 3 * nx + if red { 0 } else { nr * ph.stance.len() };
            let p0 = n;
            for j in 0..=2 * nint {
                for &i in &ind {
                    let [lo, hi] = s.q_bounds[i];
                    let pinned = p == 0 && j == 0 && (i == s.x_index || Some(i) == s.y_index);
                    if pinned {
                        push(&mut n, 0.0, 0.0);
                    } else {
                        push(&mut n, lo, hi);
                    }
                }
                for &i in &ind {
                    push(&mut n, s.v_bounds[i][0], s.v_bounds[i][1]);
                }
                for _ in 0..nx {
                    push(&mut n, -s.a_bound, s.a_bound);
                }
                if !red {
                    for _ in &ph.stance {
                        for r in 0..nr {
                            if r == nrow {
                                push(&mut n, 0.0, 20.0);
                            } else {
                                push(&mut n, -20.0, 20.0);
                            }
                        }
                    }
                }
            }
            let u0 = n;
            for _ in 0..=nint {
                for k in 0..s.actuated.len() {
                    push(&mut n, -s.u_bounds[k] / s.u_scale, s.u_bounds[k] / s.u_scale);
                }
                if s.ankle {
                    for f in 0..s.feet.len() {
                        let b = if ph.stance.contains(&f) { s.ankle_bound / s.u_scale } else { 0.0 };
                        push(&mut n, -b, b);
                    }
                }
            }
            let t = n;
            push(&mut n, ph.duration[0], ph.duration[1]);
            let mut tk = vec![t];
            for _ in 1..nint {
                tk.push(n);
                push(&mut n, ph.duration[0], ph.duration[1]);
            }
            let pc = if red && !ph.stance.is_empty() {
                let first = n;
                for _ in 0..2 * ph.stance.len() {
                    push(&mut n, -CONTACT_POINT_BOUND, CONTACT_POINT_BOUND);
                }
                Some(first)
            } else {
                None
            };
            let gamma = if s.hold && !red && !ph.stance.is_empty() {
                let first = n;
                for _ in 0..nint * nr * ph.stance.len() {
                    push(&mut n, -GAMMA_BOUND, GAMMA_BOUND);
                }
                Some(first)
            } else {
                None
            };
            phases.push(PhaseVars { n: nint, frac: fracs[p].clone(), stance: ph.stance.clone(), p0, psz, nx, pc, u0, t, tk, gamma });
        }
        // feet and coordinate maps from the previous phase's frame into this one's
        let map_foot = |p: usize, f: usize| if p == 0 && s.half { s.foot_perm[f] } else { f };
        let mut impulses = vec![None; np];
        let mut new_feet_of = vec![Vec::new(); np];
        for p in 0..np {
            let prev = if p == 0 { np - 1 } else { p - 1 };
            let before: Vec<usize> = s.phases[prev].stance.iter().map(|&f| map_foot(p, f)).collect();
            let new: Vec<usize> = s.phases[p].stance.iter().copied().filter(|f| !before.contains(f)).collect();
            if !new.is_empty() {
                let rows = nr * s.phases[p].stance.len();
                let first = n;
                for _ in &s.phases[p].stance {
                    for r in 0..nr {
                        if r == nrow {
                            push(&mut n, 0.0, 10.0);
                        } else {
                            push(&mut n, -10.0, 10.0);
                        }
                    }
                }
                impulses[p] = Some((first, rows));
            }
            new_feet_of[p] = new;
        }
        // the auxiliary parameter σ of J_s2 (eq. 17-18), kg·m²/s
        let sigma = if s.weights[3] > 0.0 {
            let i = n;
            push(&mut n, -S_H_BOUND, S_H_BOUND);
            Some(i)
        } else {
            None
        };
        let last = &phases[np - 1];
        let x_last = last.q(2 * last.n) + s.x_index;
        let x_first = phases[0].q(0) + s.x_index;

        let mut blocks = Vec::new();
        let one = |i: usize| vec![(i, 1.0)];
        let range = |a: usize, k: usize| (a..a + k).map(|i| vec![(i, 1.0)]).collect::<Vec<_>>();
        // each phase's centre of the reduced functions' pattern samples
        let centres: Vec<(Vec<f64>, Vec<f64>)> =
            if red { phases.iter().map(|pv| super::reduced::sample_state(&s, &pv.stance)).collect() } else { Vec::new() };
        for (p, pv) in phases.iter().enumerate() {
            let clearance = s.clearance;
            for j in 0..=2 * pv.n {
                let sf = pv.s(j);
                let with_s_h = sigma.is_some() && pv.stance.len() == 2;
                let f = PointFn {
                    s: s.clone(),
                    stance: pv.stance.clone(),
                    clearance: clearance * 4.0 * sf * (1.0 - sf),
                    s_h: with_s_h,
                    contact_rows: !(s.hold && j % 2 == 1),
                };
                let mut inputs = range(pv.q(j), 3 * pv.nx);
                let k = j / 2;
                for c in 0..nu {
                    if j % 2 == 0 {
                        inputs.push(vec![(pv.u(k, nu) + c, s.u_scale)]);
                    } else {
                        inputs.push(vec![(pv.u(k, nu) + c, 0.5 * s.u_scale), (pv.u(k + 1, nu) + c, 0.5 * s.u_scale)]);
                    }
                }
                match pv.pc {
                    Some(pc) => inputs.extend(range(pc, 2 * pv.stance.len())),
                    None if !red => {
                        for r in 0..nr * pv.stance.len() {
                            inputs.push(vec![(pv.q(j) + 3 * nv + r, fs)]);
                        }
                    }
                    None => {}
                }
                if let (true, Some(i)) = (with_s_h, sigma) {
                    inputs.push(one(i));
                }
                // Simpson weights on the interval's own duration copy (equal
                // to the phase duration at a feasible point): keeps the
                // Hessian's duration rows local
                let quad = if j % 2 == 1 {
                    vec![(pv.tk[k], 4.0 * pv.frac[k] / 6.0)]
                } else {
                    let mut q = Vec::new();
                    if k > 0 {
                        q.push((pv.tk[k - 1], pv.frac[k - 1] / 6.0));
                    }
                    if k < pv.n {
                        q.push((pv.tk[k], pv.frac[k] / 6.0));
                    }
                    q
                };
                let kinds = f.kinds();
                let mut b = Block::new(format!("{} point {j}", s.phases[p].name), F::Point(f), inputs, kinds, quad);
                if red {
                    let (x, pc) = &centres[p];
                    let mut c = x.clone();
                    c.extend(std::iter::repeat_n(0.0, nu));
                    c.extend_from_slice(pc);
                    if with_s_h {
                        c.push(0.0);
                    }
                    b.center = Some(c);
                }
                blocks.push(b);
            }
            if let (Some(max_slide), false, false) = (s.max_slide, red, pv.stance.is_empty()) {
                // `contact.max_slide`: each stance foot near where it was at
                // the phase's first point, at every later grid point
                for j in (2..=2 * pv.n).step_by(2) {
                    let mut inputs = range(pv.q(0), nv);
                    inputs.extend(range(pv.q(j), nv));
                    let f = SlideFn { s: s.clone(), feet: pv.stance.clone(), max_slide };
                    let rows = pv.stance.len();
                    blocks.push(Block::new(format!("{} point {j}: stance-foot slide", s.phases[p].name), F::Slide(f), inputs, vec![Kind::Ineq; rows], Vec::new()));
                }
            }
            if pv.gamma.is_some() {
                // `contact.hold`: each stance foot where it was at the
                // phase's first point, and still, at every later grid point
                for j in (2..=2 * pv.n).step_by(2) {
                    let mut inputs = range(pv.q(0), nv);
                    inputs.extend(range(pv.q(j), 2 * nv));
                    let f = HoldFn { s: s.clone(), feet: pv.stance.clone() };
                    let rows = 2 * nr * pv.stance.len();
                    blocks.push(Block::new(format!("{} point {j}: stance feet held", s.phases[p].name), F::Hold(f), inputs, vec![Kind::Eq; rows], Vec::new()));
                }
            }
            for k in 0..pv.n {
                let mut inputs = Vec::new();
                for j in [2 * k, 2 * k + 1, 2 * k + 2] {
                    inputs.extend(range(pv.q(j), 3 * pv.nx));
                }
                inputs.push(one(pv.tk[k]));
                let ng = nr * pv.stance.len();
                if let Some(g0) = pv.gamma {
                    inputs.extend(range(g0 + k * ng, ng));
                }
                if k > 0 {
                    blocks.push(lin_block(
                        format!("{} interval {k}: duration copy", s.phases[p].name),
                        vec![one(pv.tk[k]), one(pv.tk[k - 1])],
                        vec![vec![(0, 1.0), (1, -1.0)]],
                        Kind::Eq,
                    ));
                }
                let f = DefectFn { nv: pv.nx, frac: pv.frac[k], hold: pv.gamma.map(|_| (s.clone(), pv.stance.clone())) };
                blocks.push(Block::new(format!("{} interval {k}: collocation defect", s.phases[p].name), F::Defect(f), inputs, vec![Kind::Eq; 4 * pv.nx], Vec::new()));
                if let Some(rate) = s.rate_bound {
                    let mut inputs = range(pv.u(k, nu), nu);
                    inputs.extend(range(pv.u(k + 1, nu), nu));
                    inputs.push(one(pv.tk[k]));
                    blocks.push(Block::new(format!("{} interval {k}: torque rate", s.phases[p].name), F::Rate(RateFn { nu, frac: pv.frac[k], rate: rate / s.u_scale }), inputs, vec![Kind::Ineq; 2 * nu], Vec::new()));
                }
            }
        }
        // phase boundaries
        let cperm = s.control_perm();
        for p in 0..np {
            let wrap = p == 0;
            let prev = if wrap { np - 1 } else { p - 1 };
            let (pv, qv) = (&phases[p], &phases[prev]);
            let end = 2 * qv.n;
            let mirror = wrap && s.half;
            let (perm, sign): (Vec<usize>, Vec<f64>) =
                if mirror { (s.perm.clone(), s.sign.clone()) } else { ((0..nv).collect(), vec![1.0; nv]) };
            if red {
                let f = super::reduced::LinkFn {
                    s: s.clone(),
                    prev: qv.stance.clone(),
                    this: pv.stance.clone(),
                    new_feet: new_feet_of[p].clone(),
                    wrap,
                    mirror,
                    impact: impulses[p].is_some(),
                };
                let mut inputs = range(qv.q(end), 2 * qv.nx);
                let ((xp, pcp), (xt, pct)) = (&centres[prev], &centres[p]);
                let mut c = xp[..2 * qv.nx].to_vec();
                c.extend_from_slice(pcp);
                c.extend_from_slice(&xt[..2 * pv.nx]);
                c.extend_from_slice(pct);
                if let Some(pc) = qv.pc {
                    inputs.extend(range(pc, 2 * qv.stance.len()));
                }
                inputs.extend(range(pv.q(0), 2 * pv.nx));
                if let Some(pc) = pv.pc {
                    inputs.extend(range(pc, 2 * pv.stance.len()));
                }
                if let Some((first, nrows)) = impulses[p] {
                    for r in 0..nrows {
                        inputs.push(vec![(first + r, is)]);
                    }
                    c.extend(std::iter::repeat_n(0.0, nrows));
                }
                let kinds = vec![Kind::Eq; f.n_out()];
                let mut b = Block::new(format!("{}: start (continuity, touchdown, impact)", s.phases[p].name), F::Link(f), inputs, kinds, Vec::new());
                b.center = Some(c);
                blocks.push(b);
            }
            if !red {
            // q continuity / periodicity: q0_i − sign_i · qN_perm(i)
            let mut rows = Vec::new();
            let mut inputs = Vec::new();
            for i in 0..nv {
                if wrap && i == s.x_index {
                    continue;
                }
                inputs.push(one(pv.q(0) + i));
                inputs.push(one(qv.q(end) + perm[i]));
                let m = inputs.len();
                rows.push(vec![(m - 2, 1.0), (m - 1, -sign[i])]);
            }
            blocks.push(lin_block(format!("{}: position continuity/periodicity", s.phases[p].name), inputs, rows, Kind::Eq));
            if let Some((first, nrows)) = impulses[p] {
                // impact in the previous phase's frame; v⁺ is this phase's v0 mapped back
                let feet: Vec<usize> = pv.stance.iter().map(|&f| map_foot(p, f)).collect();
                let mut inputs = range(qv.q(end), nv);
                inputs.extend(range(qv.q(end) + nv, nv));
                for i in 0..nv {
                    inputs.push(vec![(pv.q(0) + nv + perm[i], sign[i])]);
                }
                for r in 0..nrows {
                    inputs.push(vec![(first + r, is)]);
                }
                let f = ImpactFn { s: s.clone(), feet };
                blocks.push(Block::new(format!("impact at the start of {}", s.phases[p].name), F::Impact(f), inputs, vec![Kind::Eq; nv], Vec::new()));
                let f = StartFn { s: s.clone(), new_feet: new_feet_of[p].clone(), still_feet: pv.stance.clone() };
                let nout = new_feet_of[p].len() + nr * pv.stance.len();
                blocks.push(Block::new(
                    format!("{} start: touchdown height and stance-foot velocity", s.phases[p].name),
                    F::Start(f),
                    range(pv.q(0), 2 * nv),
                    vec![Kind::Eq; nout],
                    Vec::new(),
                ));
            } else {
                let mut rows = Vec::new();
                let mut inputs = Vec::new();
                for i in 0..nv {
                    inputs.push(one(pv.q(0) + nv + i));
                    inputs.push(one(qv.q(end) + nv + perm[i]));
                    let m = inputs.len();
                    rows.push(vec![(m - 2, 1.0), (m - 1, -sign[i])]);
                }
                blocks.push(lin_block(format!("{}: velocity continuity/periodicity", s.phases[p].name), inputs, rows, Kind::Eq));
            }
            }
            if s.periodic_controls {
                let mut rows = Vec::new();
                let mut inputs = Vec::new();
                for c in 0..s.actuated.len() {
                    let (pc, sg) = if mirror { cperm[c] } else { (c, 1.0) };
                    inputs.push(one(pv.u(0, nu) + c));
                    inputs.push(one(qv.u(qv.n, nu) + pc));
                    let m = inputs.len();
                    rows.push(vec![(m - 2, 1.0), (m - 1, -sg)]);
                }
                blocks.push(lin_block(format!("{}: control continuity/periodicity", s.phases[p].name), inputs, rows, Kind::Eq));
            }
        }
        // average speed
        {
            let mut inputs = vec![one(x_last), one(x_first)];
            inputs.extend(phases.iter().map(|pv| one(pv.t)));
            let nt = phases.len();
            match s.speed {
                SpeedMode::Fixed(v) => {
                    let mut row = vec![(0, 1.0), (1, -1.0)];
                    row.extend((0..nt).map(|k| (2 + k, -v)));
                    blocks.push(lin_block("average speed".into(), inputs, vec![row], Kind::Eq));
                }
                SpeedMode::Free(lo, hi) => {
                    let mut r1 = vec![(0, 1.0), (1, -1.0)];
                    r1.extend((0..nt).map(|k| (2 + k, -lo)));
                    let mut r2 = vec![(0, -1.0), (1, 1.0)];
                    r2.extend((0..nt).map(|k| (2 + k, hi)));
                    blocks.push(lin_block("average speed bounds".into(), inputs, vec![r1, r2], Kind::Ineq));
                }
            }
        }
        // rows, bounds, and the Jacobian pattern (from two random evaluations per block)
        let mut ad = Ad::new(&s.model);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut gl = Vec::new();
        let mut gu = Vec::new();
        let mut jrow = Vec::new();
        let mut jcol = Vec::new();
        let mut trip = std::collections::HashMap::<(usize, usize), usize>::new();
        let (mut out, mut jac) = (Vec::new(), Vec::new());
        for b in blocks.iter_mut() {
            for k in &b.kinds {
                match k {
                    Kind::Eq => {
                        b.rows.push(gl.len());
                        gl.push(0.0);
                        gu.push(0.0);
                    }
                    Kind::Ineq => {
                        b.rows.push(gl.len());
                        gl.push(0.0);
                        gu.push(f64::INFINITY);
                    }
                    Kind::Integrand(_) => b.rows.push(usize::MAX),
                }
            }
            let nin = b.inputs.len();
            let mut nz = vec![false; b.kinds.len() * nin];
            for _ in 0..2 {
                let z = b.sample(&mut rng);
                with_f!(&b.f, g => ad.jacobian(g, &z, &mut out, &mut jac));
                assert_eq!(out.len(), b.kinds.len(), "{}: output count", b.label);
                // a function undefined at the sample (NaN outputs carry no
                // derivatives) gets the dense pattern: never a missing entry
                let defined = out.iter().all(|v| v.is_finite());
                for (k, x) in jac.iter().enumerate() {
                    if *x != 0.0 || !defined {
                        nz[k] = true;
                    }
                }
            }
            for r in 0..b.kinds.len() {
                if b.rows[r] == usize::MAX {
                    for i in 0..nin {
                        if nz[r * nin + i] {
                            b.ijac.push((r, i));
                        }
                    }
                    continue;
                }
                for i in 0..nin {
                    if !nz[r * nin + i] {
                        continue;
                    }
                    for &(var, c) in &b.inputs[i] {
                        let key = (b.rows[r], var);
                        let t = *trip.entry(key).or_insert_with(|| {
                            jrow.push(key.0);
                            jcol.push(key.1);
                            jrow.len() - 1
                        });
                        b.jmap.push((r, i, c, t));
                    }
                }
            }
            // integrand rows keep their full dense pattern (used only for the gradient)
        }
        let mut ad2 = Ad2::new(&s.model);
        let (hrow, hcol, dmap) = hessian_pattern(&mut blocks, &mut ad2, &mut rng, x_first, x_last);
        Transcription {
            s,
            phases,
            impulses,
            n,
            xl,
            xu,
            gl,
            gu,
            jrow,
            jcol,
            hrow,
            hcol,
            sigma,
            blocks,
            x_first,
            x_last,
            dmap,
            ad: RefCell::new(ad),
            ad2: RefCell::new(vec![ad2]),
            cache: RefCell::new(Eval::default()),
            eval_seconds: RefCell::new(0.0),
        }
    }

    /// Number of constraints.
    pub fn m(&self) -> usize {
        self.gl.len()
    }

    /// The variables of the velocity corrections `γ` (`contact.hold`), one
    /// range per phase that has them, in order.
    pub fn gamma_vars(&self) -> Vec<std::ops::Range<usize>> {
        let nr = self.s.rows_per_foot();
        self.phases.iter().filter_map(|pv| pv.gamma.map(|g| g..g + pv.n * nr * pv.stance.len())).collect()
    }

    /// Counts of equality and inequality constraints.
    pub fn counts(&self) -> (usize, usize) {
        let eq = self.gl.iter().zip(&self.gu).filter(|(l, u)| l == u).count();
        (eq, self.m() - eq)
    }

    /// The forward distance of the optimized (half) cycle, `x_end − x_0` (m).
    pub fn distance(&self, x: &[f64]) -> f64 {
        x[self.x_last] - x[self.x_first]
    }

    /// The name of constraint row `row`.
    pub fn row_name(&self, row: usize) -> String {
        for b in &self.blocks {
            if let Some(k) = b.rows.iter().position(|&r| r == row) {
                let what = match &b.f {
                    F::Point(f) => f.output_name(k),
                    _ => format!("row {k}"),
                };
                return format!("{}: {what}", b.label);
            }
        }
        format!("row {row}")
    }

    /// Set the J_s2 parameter `σ` of `x` (if the objective has one) just
    /// below the smallest S_H term of the point `x`, so that a start from a
    /// guess or from a solution of an energy-only problem meets the path
    /// constraint (eq. 18) with a little slack.
    pub fn seed_sigma(&self, x: &mut [f64]) {
        let Some(i) = self.sigma else { return };
        let e = self.eval(x, false);
        let mut lo = f64::INFINITY;
        for b in &self.blocks {
            let F::Point(f) = &b.f else { continue };
            if !f.s_h {
                continue;
            }
            for &r in &b.rows[f.layout().s_h] {
                lo = lo.min(e.g[r] + x[i]);
            }
        }
        drop(e);
        if lo.is_finite() {
            x[i] = (lo - 1e-3 * lo.abs()).clamp(-S_H_BOUND, S_H_BOUND);
        }
    }

    /// Intervals of the grid, all phases.
    pub fn intervals(&self) -> usize {
        self.phases.iter().map(|pv| pv.n).sum()
    }

    /// The actuator rows (the torque-speed line of eq. 9 and the power limit
    /// of eq. 24 at every point) with each one's capacity: the stall torque at
    /// the joint (N·m) for the line, `M_W` (W) for the power limit.
    pub fn actuator_rows(&self) -> Vec<(usize, f64)> {
        let s = &*self.s;
        let mut out = Vec::new();
        for b in &self.blocks {
            let F::Point(f) = &b.f else { continue };
            let l = f.layout();
            if let Some(line) = &s.line {
                let w = line.stall_torque();
                out.extend(b.rows[l.line].iter().map(|&r| (r, w)));
            }
            if let Some(p) = &s.power {
                out.extend(b.rows[l.power].iter().map(|&r| (r, p.max_power)));
            }
        }
        out
    }

    /// Evaluate at `x` (values, and derivatives if `deriv`), reusing the cache.
    pub fn eval(&self, x: &[f64], deriv: bool) -> std::cell::Ref<'_, Eval> {
        {
            let c = self.cache.borrow();
            if c.x == x && (c.has_deriv || !deriv) {
                return c;
            }
        }
        let t0 = std::time::Instant::now();
        let e = self.compute(x, deriv);
        *self.eval_seconds.borrow_mut() += t0.elapsed().as_secs_f64();
        *self.cache.borrow_mut() = e;
        self.cache.borrow()
    }

    /// The weights of the integrands in the objective, `W_t / d^p_t`, and
    /// their first and second derivatives with respect to the distance `d`.
    fn objective_weights(&self, x: &[f64]) -> [[f64; INTEGRANDS]; 3] {
        let s = &self.s;
        let d = self.distance(x);
        let dsafe = if d.abs() > 1e-6 { d } else { 1e-6 };
        let base = [s.weights[0], s.weights[1] / (s.mass * s.g), s.weights[2], s.weights[4]];
        let per_distance = [true, true, false, false];
        let mut w = [[0.0; INTEGRANDS]; 3];
        for t in 0..INTEGRANDS {
            if per_distance[t] {
                w[0][t] = base[t] / dsafe;
                w[1][t] = -base[t] / (dsafe * dsafe);
                w[2][t] = 2.0 * base[t] / (dsafe * dsafe * dsafe);
            } else {
                w[0][t] = base[t];
            }
        }
        w
    }

    fn compute(&self, x: &[f64], deriv: bool) -> Eval {
        let mut ad = self.ad.borrow_mut();
        let mut e = Eval { x: x.to_vec(), g: vec![0.0; self.m()], has_deriv: deriv, ..Default::default() };
        let [w, dw, _] = self.objective_weights(x);
        if deriv {
            e.grad = vec![0.0; self.n];
            e.jac = vec![0.0; self.jrow.len()];
            e.dint = (0..INTEGRANDS).map(|t| if w[t] != 0.0 { vec![0.0; self.n] } else { Vec::new() }).collect();
            e.bjac = Vec::with_capacity(self.blocks.len());
        }
        let (mut z, mut out, mut jac) = (Vec::new(), Vec::new(), Vec::new());
        for b in &self.blocks {
            z.clear();
            z.extend(b.inputs.iter().map(|inp| inp.iter().map(|&(v, c)| c * x[v]).sum::<f64>()));
            if deriv {
                with_f!(&b.f, g => ad.jacobian(g, &z, &mut out, &mut jac));
            } else {
                with_f!(&b.f, g => ad.value(g, &z, &mut out));
            }
            let nin = z.len();
            for (r, k) in b.kinds.iter().enumerate() {
                match k {
                    Kind::Integrand(t) => {
                        let q: f64 = b.quad.iter().map(|&(tv, wq)| wq * x[tv]).sum();
                        e.integrals[*t] += q * out[r];
                        if deriv && w[*t] != 0.0 {
                            let di = &mut e.dint[*t];
                            for &(tv, wq) in &b.quad {
                                di[tv] += wq * out[r];
                            }
                            for (i, inp) in b.inputs.iter().enumerate() {
                                let dj = jac[r * nin + i];
                                if dj != 0.0 {
                                    for &(v, c) in inp {
                                        di[v] += q * c * dj;
                                    }
                                }
                            }
                        }
                    }
                    _ => e.g[b.rows[r]] = out[r],
                }
            }
            if deriv {
                for &(r, i, c, t) in &b.jmap {
                    e.jac[t] += c * jac[r * nin + i];
                }
                e.bjac.push(if b.ijac.is_empty() { Vec::new() } else { jac.clone() });
            }
        }
        e.f = (0..INTEGRANDS).map(|t| w[t] * e.integrals[t]).sum();
        // J_s2: maximize the smallest S_H, σ (eq. 17-18)
        if let Some(i) = self.sigma {
            e.f -= self.s.weights[3] * x[i];
        }
        if deriv {
            if let Some(i) = self.sigma {
                e.grad[i] -= self.s.weights[3];
            }
            for t in 0..INTEGRANDS {
                if w[t] != 0.0 {
                    for (g, d) in e.grad.iter_mut().zip(&e.dint[t]) {
                        *g += w[t] * d;
                    }
                }
            }
            let dd: f64 = (0..INTEGRANDS).map(|t| dw[t] * e.integrals[t]).sum();
            e.grad[self.x_last] += dd;
            e.grad[self.x_first] -= dd;
        }
        e
    }

    /// The Hessian of the Lagrangian `σ ∇²f + Σ_r λ_r ∇²g_r` at `x`, in the
    /// order of the pattern ([`Self::hrow`], [`Self::hcol`], lower triangle),
    /// into `out`. Per block, a weighted Hessian of its function from
    /// forward-over-reverse passes on its nonlinear inputs only
    /// ([`super::rev`]), 8 columns of its vertex cover per pass, mapped through
    /// the block's linear input map; plus the duration × integrand terms of the
    /// quadrature and the terms of the division by the distance.
    pub fn hessian(&self, x: &[f64], sigma: f64, lambda: &[f64], out: &mut [f64]) {
        let e = self.eval(x, true);
        let t0 = std::time::Instant::now();
        let mut ads = self.ad2.borrow_mut();
        out.iter_mut().for_each(|v| *v = 0.0);
        let [w, dw, ddw] = self.objective_weights(x);
        // the blocks are independent: dealt round-robin to one worker per
        // core (each with its own workspace); each block's terms are kept
        // and added into `out` in block order, exactly as a serial pass
        // would, so the Hessian does not depend on the number of threads
        let workers = hessian_workers().min(self.blocks.len().max(1));
        while ads.len() < workers {
            ads.push(Ad2::new(&self.s.model));
        }
        let blocks = &self.blocks;
        let ev = &*e;
        // the terms of block `bi`: `c · h` in `hmap` order, then the `tmap` terms
        let terms = |bi: usize, ad2: &mut Ad2, z: &mut Vec<f64>, wr: &mut Vec<f64>, h: &mut Vec<f64>, vals: &mut Vec<f64>| {
            vals.clear();
            let b = &blocks[bi];
            if b.hvars.is_empty() && b.tmap.is_empty() {
                return;
            }
            let q: f64 = b.quad.iter().map(|&(tv, wq)| wq * x[tv]).sum();
            wr.clear();
            wr.extend(b.kinds.iter().enumerate().map(|(r, kd)| match kd {
                Kind::Integrand(t) => sigma * w[*t] * q,
                _ => lambda[b.rows[r]],
            }));
            if !b.hvars.is_empty() && wr.iter().any(|&v| v != 0.0) {
                z.clear();
                z.extend(b.inputs.iter().map(|inp| inp.iter().map(|&(v, c)| c * x[v]).sum::<f64>()));
                with_f!(&b.f, g => ad2.hessian(g, z, wr, &b.hvars, &b.hcols, h));
                let na = b.hvars.len();
                vals.extend(b.hmap.iter().map(|&(pi, pj, c, _)| c * h[pi * na + pj]));
            } else {
                // all weights zero: the terms are zero (kept, so that `add`
                // lines them up with `hmap`)
                vals.resize(b.hmap.len(), 0.0);
            }
            if !b.tmap.is_empty() {
                let nin = b.inputs.len();
                let bj = &ev.bjac[bi];
                vals.extend(b.tmap.iter().map(|&(r, i, c, _)| match b.kinds[r] {
                    Kind::Integrand(kk) => sigma * w[kk] * c * bj[r * nin + i],
                    _ => 0.0,
                }));
            }
        };
        let add = |bi: usize, vals: &[f64], out: &mut [f64]| {
            let b = &blocks[bi];
            let targets = b.hmap.iter().map(|m| m.3).chain(b.tmap.iter().map(|m| m.3));
            for (t, v) in targets.zip(vals) {
                out[t] += v;
            }
        };
        if workers <= 1 {
            let (mut z, mut wr, mut h, mut vals) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
            for bi in 0..blocks.len() {
                terms(bi, &mut ads[0], &mut z, &mut wr, &mut h, &mut vals);
                add(bi, &vals, out);
            }
        } else {
            let nb = blocks.len();
            let run = |k: usize, ad2: &mut Ad2| -> Vec<(usize, Vec<f64>)> {
                let (mut z, mut wr, mut h) = (Vec::new(), Vec::new(), Vec::new());
                (k..nb)
                    .step_by(workers)
                    .map(|bi| {
                        let mut vals = Vec::new();
                        terms(bi, ad2, &mut z, &mut wr, &mut h, &mut vals);
                        (bi, vals)
                    })
                    .collect()
            };
            let mut all: Vec<Vec<(usize, Vec<f64>)>> = Vec::new();
            std::thread::scope(|sc| {
                let (first, rest) = ads.split_at_mut(1);
                let mut handles = Vec::new();
                for (k, ad2) in rest.iter_mut().enumerate() {
                    let run = &run;
                    // dual-number workspaces need a large stack
                    handles.push(std::thread::Builder::new().stack_size(64 << 20).spawn_scoped(sc, move || run(k + 1, ad2)));
                }
                all.push(run(0, &mut first[0]));
                for h in handles {
                    match h {
                        Ok(h) => match h.join() {
                            Ok(v) => all.push(v),
                            Err(p) => std::panic::resume_unwind(p),
                        },
                        Err(e) => panic!("spawning a Hessian worker: {e}"),
                    }
                }
            });
            let mut by_block: Vec<Vec<f64>> = vec![Vec::new(); nb];
            for (bi, vals) in all.into_iter().flatten() {
                by_block[bi] = vals;
            }
            for (bi, vals) in by_block.iter().enumerate() {
                add(bi, vals, out);
            }
        }
        drop(ads);
        // f = Σ_t c_t(d) I_t: the terms c_t' (∇I_t ∇dᵀ + ∇d ∇I_tᵀ) + c_t'' I_t ∇d ∇dᵀ
        let grad_d = |v: usize| -> f64 {
            (if v == self.x_last { 1.0 } else { 0.0 }) - (if v == self.x_first { 1.0 } else { 0.0 })
        };
        let kk: f64 = (0..INTEGRANDS).map(|t| ddw[t] * e.integrals[t]).sum();
        let gsum = |v: usize| -> f64 {
            (0..INTEGRANDS).filter(|&t| dw[t] != 0.0 && !e.dint[t].is_empty()).map(|t| dw[t] * e.dint[t][v]).sum()
        };
        for &(a, b, t) in &self.dmap {
            let (ea, eb) = (grad_d(a), grad_d(b));
            out[t] += sigma * (gsum(a) * eb + ea * gsum(b) + kk * ea * eb);
        }
        *self.eval_seconds.borrow_mut() += t0.elapsed().as_secs_f64();
    }

    /// The largest violation of the constraints and bounds at `x`, and the row
    /// (or `None` for a variable bound).
    pub fn max_violation(&self, x: &[f64]) -> (f64, Option<usize>) {
        let e = self.eval(x, false);
        let mut worst = (0.0, None);
        for (r, g) in e.g.iter().enumerate() {
            let v = (self.gl[r] - g).max(g - self.gu[r]).max(0.0);
            if v > worst.0 || !v.is_finite() {
                worst = (v, Some(r));
            }
        }
        for (i, xi) in x.iter().enumerate() {
            let v = (self.xl[i] - xi).max(xi - self.xu[i]).max(0.0);
            if v > worst.0 {
                worst = (v, None);
            }
        }
        worst
    }

    /// The rows violated by more than `tol`, worst first, named.
    pub fn violated(&self, x: &[f64], tol: f64) -> Vec<(String, f64)> {
        let e = self.eval(x, false);
        let mut v: Vec<(usize, f64)> = e
            .g
            .iter()
            .enumerate()
            .map(|(r, g)| (r, (self.gl[r] - g).max(g - self.gu[r])))
            .filter(|(_, v)| *v > tol)
            .collect();
        drop(e);
        v.sort_by(|a, b| b.1.total_cmp(&a.1));
        v.into_iter().take(12).map(|(r, x)| (self.row_name(r), x)).collect()
    }

    /// Rows of the point constraints whose inequality is active (within `tol`)
    /// at `x`, named: for reports of which actuator limits bind.
    pub fn active(&self, x: &[f64], tol: f64, contains: &str) -> Vec<String> {
        let e = self.eval(x, false);
        let rows: Vec<usize> =
            (0..self.m()).filter(|&r| self.gu[r].is_infinite() && e.g[r] - self.gl[r] < tol).collect();
        drop(e);
        let mut names: Vec<String> = rows.into_iter().map(|r| self.row_name(r)).filter(|n| n.contains(contains)).collect();
        names.dedup();
        names
    }
}

/// Threads of the Hessian evaluation: the machine's cores (at most 8), or
/// `STRIDER_HESSIAN_THREADS`.
fn hessian_workers() -> usize {
    std::env::var("STRIDER_HESSIAN_THREADS")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
        .unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1))
        .clamp(1, 8)
}

/// A small vertex cover of the graph on `n` vertices whose edges are the
/// nonzero entries `(i, j)` of a symmetric matrix's lower triangle: every
/// vertex with a nonzero diagonal, then greedily the vertex that covers the
/// most uncovered edges. Returned in increasing order.
fn vertex_cover(n: usize, nz: &[(usize, usize)]) -> Vec<usize> {
    let mut inc = vec![false; n];
    for &(i, j) in nz {
        if i == j {
            inc[i] = true;
        }
    }
    loop {
        let mut deg = vec![0usize; n];
        for &(i, j) in nz {
            if !inc[i] && !inc[j] {
                deg[i] += 1;
                deg[j] += 1;
            }
        }
        // the first of the largest degree, for a deterministic cover
        let best = (0..n).filter(|&v| deg[v] > 0).max_by_key(|&v| (deg[v], std::cmp::Reverse(v)));
        match best {
            Some(v) => inc[v] = true,
            None => break,
        }
    }
    (0..n).filter(|&v| inc[v]).collect()
}

/// The sparsity of the Hessian of the Lagrangian, computed once: per block,
/// the input pairs with a nonzero second derivative (from the dense weighted
/// Hessian at two random points with random weights, shared between blocks of
/// equal structure) and a vertex cover of those above 1e-12 of the largest
/// (the columns computed), mapped to lower-triangle triplets; the duration × integrand cross terms; and the terms of the
/// division by the distance `x_last − x_first` (a dense row and column). Returns rows, columns and the
/// distance map.
fn hessian_pattern(
    blocks: &mut [Block],
    ad2: &mut Ad2,
    rng: &mut rand_chacha::ChaCha8Rng,
    x_first: usize,
    x_last: usize,
) -> (Vec<usize>, Vec<usize>, Vec<(usize, usize, usize)>) {
    type Pattern = (Vec<usize>, Vec<usize>, Vec<(usize, usize)>);
    let mut by_key = std::collections::HashMap::<String, Pattern>::new();
    let mut hrow = Vec::new();
    let mut hcol = Vec::new();
    let mut trip = std::collections::HashMap::<(usize, usize), usize>::new();
    let mut entry = |a: usize, b: usize, hrow: &mut Vec<usize>, hcol: &mut Vec<usize>| -> usize {
        let key = (a.max(b), a.min(b));
        *trip.entry(key).or_insert_with(|| {
            hrow.push(key.0);
            hcol.push(key.1);
            hrow.len() - 1
        })
    };
    let mut h = Vec::new();
    let mut dense_support = std::collections::BTreeSet::new();
    for b in blocks.iter_mut() {
        let Some(key) = b.structure_key() else { continue };
        let nin = b.inputs.len();
        let (vars, cols, nzp) = by_key
            .entry(key)
            .or_insert_with(|| {
                let all: Vec<usize> = (0..nin).collect();
                let mut nz = vec![false; nin * nin];
                let mut big = vec![false; nin * nin];
                for _ in 0..2 {
                    let z = b.sample(rng);
                    let w: Vec<f64> = b.kinds.iter().map(|_| rng.gen_range(0.5..1.5)).collect();
                    with_f!(&b.f, g => ad2.hessian(g, &z, &w, &all, &all, &mut h));
                    let defined = h.iter().all(|v| v.is_finite());
                    // every nonzero is in the pattern, but the columns
                    // computed need to cover only the entries above the
                    // round-off of cancelling terms (the base's horizontal
                    // position, on which little depends, mixes in at 1e-16);
                    // the others are left zero
                    let tiny = 1e-12 * h.iter().fold(1.0f64, |m, v| m.max(v.abs()));
                    for (k, x) in h.iter().enumerate() {
                        if *x != 0.0 || !defined {
                            nz[k] = true;
                        }
                        if x.abs() > tiny || !defined {
                            big[k] = true;
                        }
                    }
                }
                let vars: Vec<usize> = (0..nin).filter(|&i| (0..nin).any(|j| nz[i * nin + j])).collect();
                let mut nzp = Vec::new();
                for (pi, &i) in vars.iter().enumerate() {
                    for (pj, &j) in vars.iter().enumerate().take(pi + 1) {
                        if nz[i * nin + j] {
                            nzp.push((pi, pj));
                        }
                    }
                }
                let bigp: Vec<(usize, usize)> = nzp.iter().copied().filter(|&(pi, pj)| big[vars[pi] * nin + vars[pj]]).collect();
                let cols = vertex_cover(vars.len(), &bigp);
                (vars, cols, nzp)
            })
            .clone();
        for &(pi, pj) in &nzp {
            let (i, j) = (vars[pi], vars[pj]);
            for &(v1, c1) in &b.inputs[i] {
                for &(v2, c2) in &b.inputs[j] {
                    let coef = if i == j {
                        if v1 < v2 {
                            continue;
                        }
                        c1 * c2
                    } else if v1 == v2 {
                        2.0 * c1 * c2
                    } else {
                        c1 * c2
                    };
                    let t = entry(v1, v2, &mut hrow, &mut hcol);
                    b.hmap.push((pi, pj, coef, t));
                }
            }
        }
        b.hvars = vars;
        b.hcols = cols;
        for &(r, i) in &b.ijac {
            for &(v, c) in &b.inputs[i] {
                dense_support.insert(v);
                for &(tv, wq) in &b.quad {
                    let coef = if v == tv { 2.0 * c * wq } else { c * wq };
                    let t = entry(v, tv, &mut hrow, &mut hcol);
                    b.tmap.push((r, i, coef, t));
                }
            }
        }
        for &(tv, _) in &b.quad {
            dense_support.insert(tv);
        }
    }
    dense_support.insert(x_last);
    dense_support.insert(x_first);
    let mut dmap = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for &v in &dense_support {
        for l in [x_last, x_first] {
            let t = entry(v, l, &mut hrow, &mut hcol);
            if seen.insert(t) {
                dmap.push((v.max(l), v.min(l), t));
            }
        }
    }
    (hrow, hcol, dmap)
}

fn lin_block(label: String, inputs: Vec<Vec<(usize, f64)>>, rows: Vec<Vec<(usize, f64)>>, kind: Kind) -> Block {
    let n = inputs.len();
    let kinds = vec![kind; rows.len()];
    Block::new(label, F::Lin(LinFn { n, rows }), inputs, kinds, Vec::new())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optimize::ad::Ad2Forward;
    use crate::optimize::{guess, GaitProblem};

    /// Every block's weighted Hessian from the tape (on its vertex cover of
    /// columns) against second-order forward dual numbers on every pair, at
    /// random inputs and weights: the biped (with and without an ankle
    /// torque), the 3-D trot with the S_H objective, and the amble with the
    /// reduced dynamics.
    #[test]
    fn tape_hessians_match_second_order_forward_duals() {
        let cases = [
            (include_str!("../../../examples/biped-walk-20mpm.toml"), false, 2),
            (include_str!("../../../examples/biped-walk-20mpm.toml"), true, 2),
            (include_str!("../../../examples/quadruped-trot-stability-demo.toml"), false, 3),
            (include_str!("../../../examples/quadruped-amble.toml"), false, 8),
            (include_str!("../../../examples/quadruped-amble.toml"), true, 8),
        ];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for (text, flag, intervals) in cases {
            let mut p = GaitProblem::from_toml(text, "case.toml").unwrap();
            p.grid.intervals = intervals;
            p.grid.refine_from.clear();
            // the biped's ankle torque; the quadruped's reduced dynamics
            if p.robot.builtin.as_deref() == Some("biped") {
                p.robot.ankle_torque = flag;
            } else {
                p.dynamics.reduced = flag;
            }
            let s = Arc::new(Setup::new(&p).unwrap());
            let fr = guess::uniform(&vec![1.0; s.phases.len()], intervals);
            let tr = Transcription::new(s.clone(), &fr);
            let mut rev = Ad2::new(&s.model);
            let mut fwd = Ad2Forward::new(&s.model);
            let (mut hr, mut hf) = (Vec::new(), Vec::new());
            let mut checked = 0;
            let mut saved = 0;
            for b in &tr.blocks {
                if b.hvars.is_empty() {
                    continue;
                }
                let z = b.sample(&mut rng);
                let w: Vec<f64> = b.kinds.iter().map(|_| rng.gen_range(-1.5..1.5)).collect();
                with_f!(&b.f, g => rev.hessian(g, &z, &w, &b.hvars, &b.hcols, &mut hr));
                with_f!(&b.f, g => fwd.hessian(g, &z, &w, &b.hvars, &mut hf));
                let scale = hf.iter().fold(1.0f64, |m, v| m.max(v.abs()));
                for (k, (a, r)) in hr.iter().zip(&hf).enumerate() {
                    assert!(
                        (a - r).abs() <= 1e-11 * scale,
                        "{}: H[{}][{}] tape {a} vs forward {r} (scale {scale})",
                        b.label,
                        k / b.hvars.len(),
                        k % b.hvars.len()
                    );
                }
                checked += 1;
                saved += b.hvars.len() - b.hcols.len();
            }
            assert!(checked > 0);
            eprintln!("{checked} blocks agree; the vertex covers leave out {saved} columns in all");
        }
    }
}

#[cfg(test)]
mod determinism {
    use super::*;
    use crate::optimize::{guess, GaitProblem};

    /// The Hessian at a point does not depend on what was evaluated before
    /// it (no value of an earlier tape is read) nor on the number of worker
    /// threads: bit for bit.
    #[test]
    fn hessian_is_a_function_of_its_point_alone() {
        for text in [include_str!("../../../examples/biped-walk-50mpm.toml"), include_str!("../../../examples/quadruped-trot-demo.toml")] {
            let mut p = GaitProblem::from_toml(text, "case.toml").unwrap();
            p.grid.intervals = 6;
            p.grid.refine_from.clear();
            let s = Arc::new(Setup::new(&p).unwrap());
            let tr = Transcription::new(s.clone(), &guess::uniform(&vec![1.0; s.phases.len()], 6));
            let x1 = guess::heuristic(&tr, &guess::GuessParams { step_length: None, crouch: None });
            let x2: Vec<f64> = x1.iter().enumerate().map(|(i, v)| v * (1.0 + 0.01 * ((i % 7) as f64 - 3.0))).collect();
            let lam: Vec<f64> = (0..tr.m()).map(|r| ((r * 37 % 11) as f64 - 5.0) / 3.0).collect();
            let mut a = vec![0.0; tr.hrow.len()];
            let mut b = vec![0.0; tr.hrow.len()];
            let mut c = vec![0.0; tr.hrow.len()];
            tr.hessian(&x1, 1.0, &lam, &mut a);
            tr.hessian(&x2, 0.5, &lam, &mut b);
            tr.hessian(&x1, 1.0, &lam, &mut c);
            assert!(a.iter().zip(&c).all(|(u, v)| u.to_bits() == v.to_bits()), "the same point after another");
            assert!(a.iter().zip(&b).any(|(u, v)| u != v));
            // a fresh transcription, one worker
            std::env::set_var("STRIDER_HESSIAN_THREADS", "1");
            let tr1 = Transcription::new(s.clone(), &guess::uniform(&vec![1.0; s.phases.len()], 6));
            tr1.hessian(&x2, 0.5, &lam, &mut c);
            tr1.hessian(&x1, 1.0, &lam, &mut c);
            std::env::remove_var("STRIDER_HESSIAN_THREADS");
            assert!(a.iter().zip(&c).all(|(u, v)| u.to_bits() == v.to_bits()), "one worker against two");
        }
    }
}

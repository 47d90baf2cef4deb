//! The reduced dynamics of Sect. 2.4 in the transcription
//! (`dynamics.reduced`): the amble's NLP has 24 states per point instead of
//! 36; a reduced point expanded into the full DAE transcription satisfies
//! the full model's inverse dynamics (RNEA) and contact constraints, so the
//! two transcriptions describe the same dynamics; restriction inverts the
//! expansion; the exact derivatives match finite differences.

use std::sync::Arc;

use strider_host::optimize::{guess, reduced, GaitProblem, Setup, Transcription};

fn amble(intervals: usize, reduced: bool) -> GaitProblem {
    let text = include_str!("../../examples/quadruped-amble.toml");
    let mut p = GaitProblem::from_toml(text, "quadruped-amble.toml").unwrap();
    p.grid.intervals = intervals;
    p.grid.refine_from.clear();
    p.dynamics.reduced = reduced;
    p
}

/// The full and the reduced transcription of the amble on `intervals`
/// intervals, and the heuristic guess on the full one restricted.
fn pair(intervals: usize) -> (Transcription, Vec<f64>, Transcription, Vec<f64>) {
    let pf = amble(intervals, false);
    let sf = Arc::new(Setup::new(&pf).unwrap());
    let fr = guess::uniform(&[1.0; 4], intervals);
    let full = Transcription::new(sf, &fr);
    let xf = guess::heuristic(&full, &guess::GuessParams { step_length: pf.guess.step_length, crouch: pf.guess.crouch });
    let sr = Arc::new(Setup::new(&amble(intervals, true)).unwrap());
    let red = Transcription::new(sr, &fr);
    let xr = reduced::restrict(&full, &xf, &red);
    (full, xf, red, xr)
}

#[test]
fn the_amble_has_24_states_instead_of_36() {
    let (full, _, red, _) = pair(8);
    for (pf, pr) in full.phases.iter().zip(&red.phases) {
        assert_eq!(pr.stance.len(), 2);
        assert_eq!((2 * pf.nx, 2 * pr.nx), (36, 24), "states per point");
        // full: q, q̇, q̈ and six contact forces per point; reduced: q₁, q̇₁, q̈₁
        assert_eq!((pf.psz, pr.psz), (3 * 18 + 6, 3 * 12));
    }
    let (ef, inf) = full.counts();
    let (er, inr) = red.counts();
    eprintln!("amble, 8 intervals: full DAE {} variables, {ef} + {inf} constraints; reduced {} variables, {er} + {inr}", full.n, red.n);
    assert!(red.n < full.n && er < ef);
}

#[test]
fn an_expanded_reduced_point_satisfies_the_full_dynamics() {
    let (_, _, red, xr) = pair(8);
    let (full, xe) = reduced::expand(&red, &xr);
    let e = full.eval(&xe, false);
    let s = &full.s;
    let fs = s.mass * s.g;
    let mut worst: f64 = 0.0;
    let mut rows = 0;
    for r in 0..full.m() {
        let name = full.row_name(r);
        if name.contains("point") && (name.contains("dynamics residual") || name.contains("contact acceleration")) {
            // residuals in N·m (relative to the weight) and m/s²
            let scale = if name.contains("dynamics residual") { fs } else { 1.0 };
            worst = worst.max(e.g[r].abs() / scale);
            rows += 1;
        }
    }
    eprintln!("{rows} dynamics and contact rows of the full DAE at the expanded point: worst {worst:.2e}");
    assert_eq!(rows, 20 * 24, "4 phases × 5 points × (18 + 6) rows");
    assert!(worst < 1e-9, "worst residual {worst:e}");
    // and the restriction of the expansion is the point itself, but for the
    // accelerations: the expansion's are the dynamics' (eq. 13), the guess's
    // are not
    let back = reduced::restrict(&full, &xe, &red);
    let mut acc = vec![false; red.n];
    for pv in &red.phases {
        for j in 0..=2 * pv.n {
            acc[pv.q(j) + 2 * pv.nx..pv.q(j) + 3 * pv.nx].iter_mut().for_each(|a| *a = true);
        }
    }
    let mut diff: f64 = 0.0;
    for (i, (a, b)) in back.iter().zip(&xr).enumerate() {
        if !acc[i] {
            diff = diff.max((a - b).abs());
        }
    }
    assert!(diff < 1e-9, "restrict(expand(x)) differs from x by {diff:e}");
    // the reduced transcription's own dynamics rows (the implicit form by
    // RNEA, eq. 13) vanish at that point too: the two forms of the reduced
    // dynamics agree
    let er = red.eval(&back, false);
    let mut worst_red: f64 = 0.0;
    let mut rows_red = 0;
    for r in 0..red.m() {
        if red.row_name(r).contains("dynamics residual") {
            worst_red = worst_red.max(er.g[r].abs() / fs);
            rows_red += 1;
        }
    }
    eprintln!("{rows_red} reduced dynamics rows at the restricted point: worst {worst_red:.2e}");
    assert_eq!(rows_red, 20 * 12);
    assert!(worst_red < 1e-9, "worst reduced residual {worst_red:e}");
}

#[test]
fn reduced_jacobian_matches_finite_differences() {
    let (_, _, tr, x) = pair(8);
    assert!(tr.eval(&x, false).g.iter().all(|g| g.is_finite()), "the guess is inside the legs' reach");
    let worst = check_jacobian(&tr, &x, 1e-5, |_, _, _| {});
    eprintln!("reduced amble: jacobian vs central differences, worst relative error {worst:.2e} ({} nonzeros)", tr.jrow.len());
}

use strider_tests::{check_jacobian, dense_hessian, lagrangian_gradient};

#[test]
fn reduced_hessian_matches_finite_differences() {
    let (_, _, tr, x) = pair(8);
    let lam: Vec<f64> = (0..tr.m()).map(|r| ((r * 7919 % 113) as f64 / 56.0 - 1.0) * (1.0 + (r % 5) as f64)).collect();
    let sigma = 0.7;
    let n = tr.n;
    let dense = dense_hessian(&tr, &x, sigma, &lam);
    let (mut worst, mut scale): (f64, f64) = (0.0, 0.0);
    // every third column: the first phase's points, controls, contact
    // points and a boundary's impulses are all among them
    // central differences with Richardson extrapolation (steps h and h/2):
    // some rows are strongly curved (the base position through the legs'
    // inverse kinematics), and plain differences there converge to the
    // exact value only as h → 1e-7
    let grad_diff = |c: usize, h: f64| -> Vec<f64> {
        let mut xp = x.clone();
        xp[c] += h;
        let mut xm = x.clone();
        xm[c] -= h;
        let gp = lagrangian_gradient(&tr, &xp, sigma, &lam);
        let gm = lagrangian_gradient(&tr, &xm, sigma, &lam);
        gp.iter().zip(&gm).map(|(a, b)| (a - b) / (2.0 * h)).collect()
    };
    for c in (0..n).step_by(3) {
        let h = 2e-6 * (1.0 + x[c].abs());
        let (d1, d2) = (grad_diff(c, h), grad_diff(c, 0.5 * h));
        for r in 0..n {
            let fd = (4.0 * d2[r] - d1[r]) / 3.0;
            let ad = dense[r * n + c];
            let err = (fd - ad).abs() / (1.0 + fd.abs());
            assert!(err < 2e-5, "H[{r}][{c}]: fd {fd} vs exact {ad}");
            worst = worst.max(err);
            scale = scale.max(ad.abs());
        }
    }
    assert!(scale > 1.0, "a Hessian that is not trivially zero");
    eprintln!("reduced amble: hessian vs central differences, worst relative error {worst:.2e}; n {n}, {} nonzeros (lower)", tr.hrow.len());
}

#[test]
fn reduced_dynamics_refuses_a_robot_without_leg_chains() {
    let text = include_str!("../../examples/biped-walk-20mpm.toml");
    let mut p = GaitProblem::from_toml(text, "biped-walk-20mpm.toml").unwrap();
    p.dynamics.reduced = true;
    let e = Setup::new(&p).err().map(|e| e.to_string()).unwrap_or_default();
    assert!(e.contains("dynamics.reduced"), "{e}");
}



/// The trot at the paper's 44 grid points with the reduced dynamics: its
/// NLP next to the paper's (1621 variables, 1100 equality and 264
/// inequality constraints), printed for BENCHMARKS.md.
#[test]
fn trot_nlp_size_at_44_grid_points() {
    let text = include_str!("../../examples/quadruped-trot.toml");
    let mut sizes = Vec::new();
    for reduced in [false, true] {
        let mut p = GaitProblem::from_toml(text, "quadruped-trot.toml").unwrap();
        p.dynamics.reduced = reduced;
        let s = Arc::new(Setup::new(&p).unwrap());
        let tr = Transcription::new(s, &guess::uniform(&[1.0], p.grid.intervals));
        let grid_points: usize = tr.phases.iter().map(|pv| pv.n + 1).sum();
        assert_eq!(grid_points, 44);
        let (eq, ineq) = tr.counts();
        eprintln!("trot, 44 grid points, reduced {reduced}: {} variables, {eq} equality, {ineq} inequality constraints, {} jacobian nonzeros", tr.n, tr.jrow.len());
        sizes.push((tr.n, eq));
    }
    // 24 instead of 36 states and no contact forces at each of the 87 points
    assert_eq!(sizes[0].0 - sizes[1].0, 87 * (3 * 6 + 6) - 4);
}


/// `contact.max_slide`: the full DAE with a bound on how far its stance
/// feet slide within a phase. An expanded reduced point (whose feet stay at
/// their contact points exactly) meets it with the rows at their maximum, 1;
/// moved off it, the feet slide and the rows fall; the rows' Jacobian and
/// their Hessian terms match finite differences.
#[test]
fn the_stance_slide_rows_are_one_on_a_reduced_point_and_match_finite_differences() {
    let (_, _, red, xr) = pair(8);
    let (_, xe) = reduced::expand(&red, &xr);
    let mut ph = amble(8, false);
    let max_slide = 0.002;
    ph.contact.max_slide = Some(max_slide);
    let sh = Arc::new(Setup::new(&ph).unwrap());
    let tr = Transcription::new(sh, &guess::uniform(&[1.0; 4], 8));
    assert_eq!(tr.n, xe.len(), "the bound adds rows, not variables");
    let slide: Vec<usize> = (0..tr.m()).filter(|&r| tr.row_name(r).contains("stance-foot slide")).collect();
    assert_eq!(slide.len(), 4 * 2 * 2, "4 phases × 2 later grid points × 2 feet");
    let e = tr.eval(&xe, false).clone();
    let worst = slide.iter().fold(0.0f64, |a, &r| a.max((e.g[r] - 1.0).abs()));
    assert!(worst < 1e-9, "held feet: rows differ from 1 by {worst:e}");
    // the heuristic guess holds its feet too; moved off it (every variable
    // by up to 0.01), they slide, and the rows see it
    let pf = amble(8, false);
    let xh = guess::heuristic(&tr, &guess::GuessParams { step_length: pf.guess.step_length, crouch: pf.guess.crouch });
    assert!(slide.iter().all(|&r| (tr.eval(&xh, false).g[r] - 1.0).abs() < 1e-9), "the guess holds its feet");
    let xg: Vec<f64> = xh.iter().enumerate().map(|(i, v)| v + 0.01 * (1.3 * i as f64).sin()).collect();
    let eg = tr.eval(&xg, false).clone();
    assert!(slide.iter().any(|&r| eg.g[r] < 0.0), "a foot slid further than {max_slide} m");
    // Jacobian of the rows against central differences there
    let is_slide: Vec<bool> = (0..tr.m()).map(|r| slide.contains(&r)).collect();
    let eg = tr.eval(&xg, true).clone();
    let mut dense = std::collections::HashMap::new();
    for (k, (&r, &c)) in tr.jrow.iter().zip(&tr.jcol).enumerate() {
        if is_slide[r] {
            *dense.entry((r, c)).or_insert(0.0) += eg.jac[k];
        }
    }
    let cols: std::collections::BTreeSet<usize> = dense.keys().map(|&(_, c)| c).collect();
    let mut worst: f64 = 0.0;
    for &c in &cols {
        let h = 1e-6 * (1.0 + xg[c].abs());
        let mut xp = xg.clone();
        xp[c] += h;
        let mut xm = xg.clone();
        xm[c] -= h;
        let gp = tr.eval(&xp, false).g.clone();
        let gm = tr.eval(&xm, false).g.clone();
        for &r in &slide {
            let fd = (gp[r] - gm[r]) / (2.0 * h);
            let ad = dense.get(&(r, c)).copied().unwrap_or(0.0);
            let err = (fd - ad).abs() / (1.0 + fd.abs());
            assert!(err < 1e-6, "d g[{r}] ({}) / d x[{c}]: fd {fd} vs ad {ad}", tr.row_name(r));
            worst = worst.max(err);
        }
    }
    assert!(cols.len() > 100 && dense.values().any(|v| v.abs() > 1.0));
    eprintln!("slide rows: jacobian vs central differences over {} columns, worst {worst:.2e}", cols.len());
    // their Hessian terms (multipliers on the slide rows only)
    let lam: Vec<f64> = (0..tr.m()).map(|r| if is_slide[r] { 1.0 + (r % 7) as f64 } else { 0.0 }).collect();
    let mut hv = vec![0.0; tr.hrow.len()];
    tr.hessian(&xg, 0.0, &lam, &mut hv);
    let n = tr.n;
    let mut hd = std::collections::HashMap::new();
    for (k, (&r, &c)) in tr.hrow.iter().zip(&tr.hcol).enumerate() {
        *hd.entry((r, c)).or_insert(0.0) += hv[k];
        if r != c {
            *hd.entry((c, r)).or_insert(0.0) += hv[k];
        }
    }
    let (mut worst, mut scale): (f64, f64) = (0.0, 0.0);
    for &c in cols.iter().step_by(2) {
        let h = 1e-5 * (1.0 + xg[c].abs());
        let mut xp = xg.clone();
        xp[c] += h;
        let mut xm = xg.clone();
        xm[c] -= h;
        let (gp, gm) = (lagrangian_gradient(&tr, &xp, 0.0, &lam), lagrangian_gradient(&tr, &xm, 0.0, &lam));
        for r in 0..n {
            let fd = (gp[r] - gm[r]) / (2.0 * h);
            let ad = hd.get(&(r, c)).copied().unwrap_or(0.0);
            let err = (fd - ad).abs() / (1.0 + fd.abs());
            assert!(err < 1e-5, "H[{r}][{c}]: fd {fd} vs exact {ad}");
            worst = worst.max(err);
            scale = scale.max(ad.abs());
        }
    }
    assert!(scale > 1.0, "a Hessian that is not trivially zero ({scale})");
    eprintln!("slide rows: hessian vs central differences, worst {worst:.2e}");
}

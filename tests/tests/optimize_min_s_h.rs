//! The min-max S_H criterion J_s2 (eq. 17-18) in the transcription: the
//! auxiliary parameter σ, the path constraint `S_H term − σ ≥ 0` at every
//! point with two feet down, and its exact derivatives against finite
//! differences, on the demo trot with a small grid.

use std::sync::Arc;
use strider_host::demo::TROT_TOML;
use strider_host::optimize::{guess, GaitProblem, Setup, Transcription};

fn weighted(intervals: usize, w: f64) -> GaitProblem {
    let mut p = GaitProblem::from_toml(TROT_TOML, "trot").expect("parses");
    p.objective.min_s_h = w;
    p.grid.intervals = intervals;
    p.grid.refine_from.clear();
    p
}

fn setup(p: &GaitProblem) -> (Transcription, Vec<f64>) {
    let s = Arc::new(Setup::new(p).expect("resolves"));
    let shares: Vec<f64> = p.phases.iter().map(|ph| ph.grid_share).collect();
    let tr = Transcription::new(s, &guess::uniform(&shares, p.grid.intervals));
    let mut x = guess::heuristic(&tr, &guess::GuessParams { step_length: p.guess.step_length, crouch: p.guess.crouch });
    tr.seed_sigma(&mut x);
    (tr, x)
}

fn s_h_rows(tr: &Transcription) -> Vec<usize> {
    (0..tr.m()).filter(|&r| tr.row_name(r).contains("S_H path constraint")).collect()
}

#[test]
fn sigma_and_path_rows_are_there_and_seeded() {
    let (tr, x) = setup(&weighted(2, 10.0));
    let i = tr.sigma.expect("σ with a J_s2 weight");
    let rows = s_h_rows(&tr);
    // two diagonal feet down at every point of the half cycle: 2 rows per point, 5 points
    assert_eq!(rows.len(), 2 * 5, "{}", rows.len());
    let e = tr.eval(&x, false);
    let lo = rows.iter().map(|&r| e.g[r]).fold(f64::INFINITY, f64::min);
    assert!(lo >= 0.0 && lo <= 1.01e-3 * x[i].abs(), "seeded σ {} leaves a slack of {lo}", x[i]);
    // without the weight, no σ and no rows
    let (tr0, _) = setup(&weighted(2, 0.0));
    assert!(tr0.sigma.is_none() && s_h_rows(&tr0).is_empty());
    assert_eq!(tr0.n + 1, tr.n);
    // the objective is J_e1 − w σ
    drop(e);
    let f0 = tr.eval(&x, false).f;
    let mut x1 = x.clone();
    x1[i] += 0.01;
    let f1 = tr.eval(&x1, false).f;
    assert!((f1 - (f0 - 10.0 * 0.01)).abs() < 1e-12, "{f0} {f1}");
}

#[test]
fn s_h_rows_derivatives_match_finite_differences() {
    let (tr, x) = setup(&weighted(2, 10.0));
    let rows = s_h_rows(&tr);
    let e = tr.eval(&x, true).clone();
    let n = tr.n;
    let mut dense = std::collections::HashMap::new();
    for (k, (&r, &c)) in tr.jrow.iter().zip(&tr.jcol).enumerate() {
        *dense.entry((r, c)).or_insert(0.0) += e.jac[k];
    }
    // the Lagrangian with multipliers on the S_H rows only (the Hessian part
    // J_s2 adds)
    let lam: Vec<f64> = (0..tr.m()).map(|r| if rows.contains(&r) { 0.5 + (r % 3) as f64 } else { 0.0 }).collect();
    let lag_grad = |x: &[f64]| {
        let e = tr.eval(x, true);
        let mut g = vec![0.0; n];
        for (k, (&r, &c)) in tr.jrow.iter().zip(&tr.jcol).enumerate() {
            g[c] += lam[r] * e.jac[k];
        }
        g
    };
    let mut hv = vec![0.0; tr.hrow.len()];
    tr.hessian(&x, 0.0, &lam, &mut hv);
    let mut hd = std::collections::HashMap::new();
    for (k, (&r, &c)) in tr.hrow.iter().zip(&tr.hcol).enumerate() {
        *hd.entry((r, c)).or_insert(0.0) += hv[k];
    }
    let (mut worst_j, mut worst_h, mut scale_h): (f64, f64, f64) = (0.0, 0.0, 0.0);
    for c in 0..n {
        let h = 1e-6 * (1.0 + x[c].abs());
        let (mut xp, mut xm) = (x.clone(), x.clone());
        xp[c] += h;
        xm[c] -= h;
        let gp = tr.eval(&xp, false).g.clone();
        let gm = tr.eval(&xm, false).g.clone();
        for &r in &rows {
            let fd = (gp[r] - gm[r]) / (2.0 * h);
            let ad = dense.get(&(r, c)).copied().unwrap_or(0.0);
            let err = (fd - ad).abs() / (1e-3 + fd.abs());
            assert!(err < 1e-4, "d g[{r}] ({}) / d x[{c}]: fd {fd} vs ad {ad}", tr.row_name(r));
            worst_j = worst_j.max(err);
        }
        let (lp, lm) = (lag_grad(&xp), lag_grad(&xm));
        for r in c..n {
            let fd = (lp[r] - lm[r]) / (2.0 * h);
            let ad = hd.get(&(r, c)).copied().unwrap_or(0.0);
            let err = (fd - ad).abs() / (1e-2 + fd.abs());
            assert!(err < 1e-3, "H[{r}][{c}]: fd {fd} vs exact {ad}");
            worst_h = worst_h.max(err);
            scale_h = scale_h.max(ad.abs());
        }
    }
    assert!(scale_h > 1e-3, "a Hessian that is not trivially zero: {scale_h}");
    eprintln!("S_H rows: jacobian worst {worst_j:.2e}, hessian worst {worst_h:.2e} (largest entry {scale_h:.3e}); n {n}");
}

/// The Fig. 4 example is the demo trot with the J_s2 weight, on the same
/// grid, so that the energy-optimal solution warm-starts it.
#[test]
fn the_stability_weighted_example_is_the_demo_trot_with_j_s2() {
    let text = include_str!("../../examples/quadruped-trot-stability-demo.toml");
    let p = GaitProblem::from_toml(text, "quadruped-trot-stability-demo.toml").expect("parses");
    assert_eq!(p.objective.min_s_h, 100.0);
    let mut base = p.clone();
    base.objective.min_s_h = 0.0;
    let demo = GaitProblem::from_toml(TROT_TOML, "trot").expect("parses");
    assert_eq!(serde_json::to_value(&base.phases).ok(), serde_json::to_value(&demo.phases).ok());
    assert_eq!((p.grid.intervals, &p.grid.refine_from), (demo.grid.intervals, &demo.grid.refine_from));
    // a quadruped without leg-named feet cannot have J_s2
    let bad = text.replace("\"FL_FOOT\"", "\"front_left\"").replace("[\"FL_FOOT\"", "[\"front_left\"");
    if let Ok(q) = GaitProblem::from_toml(&bad, "bad.toml") {
        let e = Setup::new(&q).err().map(|e| e.to_string()).unwrap_or_default();
        assert!(e.contains("objective.min_s_h") || e.contains("front_left"), "{e}");
    }
}

/// A stability-weighted solve's own `solution.json` carries σ; `--warm` on
/// it (the J_s2 problem again, e.g. with another weight) drops σ and seeds it
/// afresh, and a file of another size is still refused.
#[test]
fn warm_start_from_a_solution_that_carries_sigma() {
    use strider_host::cli::optimize::load_warm;
    use strider_host::demo::{ShippedSolution, TROT_SOLUTION};
    let mut p = GaitProblem::from_toml(TROT_TOML, "trot").expect("parses");
    p.objective.min_s_h = 100.0;
    let shipped: ShippedSolution = serde_json::from_str(TROT_SOLUTION).unwrap();
    let tr = shipped.transcription(&p).unwrap();
    let i = tr.sigma.expect("J_s2 has σ");
    assert_eq!(tr.n, shipped.x.len() + 1);
    let mut with = shipped.clone();
    with.x.insert(i, 0.004);
    with.variables = with.x.len();
    let dir = std::env::temp_dir().join(format!("strider-warm-sigma-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("solution.json");
    std::fs::write(&file, serde_json::to_string(&with).unwrap()).unwrap();
    let sol = load_warm(&p, &file).unwrap_or_else(|e| panic!("{e:#}"));
    assert_eq!(sol.x, shipped.x, "σ dropped, every other variable kept");
    // the energy solution (no σ) warm-starts it too
    std::fs::write(&file, TROT_SOLUTION).unwrap();
    assert_eq!(load_warm(&p, &file).unwrap().x, shipped.x);
    // one variable too many, without J_s2 in the problem: refused
    let mut plain = p.clone();
    plain.objective.min_s_h = 0.0;
    std::fs::write(&file, serde_json::to_string(&with).unwrap()).unwrap();
    let e = load_warm(&plain, &file).err().map(|e| format!("{e:#}")).unwrap_or_default();
    assert!(e.contains("2739 variables") && e.contains("2738"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

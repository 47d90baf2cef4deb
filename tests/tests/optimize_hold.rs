//! `contact.hold`: the full DAE with its stance feet held at every grid
//! point, the velocity correction `γ` of Posa, Kuindersma and Tedrake keeping
//! the system square. The transcription adds as many equality rows as
//! variables; a point whose feet stay put (an expanded reduced-dynamics
//! point) meets the hold rows exactly; the rows that a random point breaks
//! are the ones the hold adds; the exact Jacobian and Hessian of the
//! Lagrangian match finite differences, `γ` columns included.

use std::sync::Arc;

use strider_host::optimize::{guess, reduced, GaitProblem, NlpSize, Setup, Transcription};
use strider_tests::{check_hessian, check_jacobian};

fn amble(intervals: usize) -> GaitProblem {
    let text = include_str!("../../examples/quadruped-amble.toml");
    let mut p = GaitProblem::from_toml(text, "quadruped-amble.toml").unwrap();
    p.grid.intervals = intervals;
    p.grid.refine_from.clear();
    p
}

fn transcribe(p: &GaitProblem) -> Transcription {
    let shares = vec![1.0; p.phases.len()];
    Transcription::new(Arc::new(Setup::new(p).unwrap()), &guess::uniform(&shares, p.grid.intervals))
}

fn hold_rows(tr: &Transcription) -> Vec<usize> {
    (0..tr.m()).filter(|&r| tr.row_name(r).contains("stance feet held")).collect()
}

#[test]
fn hold_adds_as_many_equalities_as_variables_and_a_held_point_meets_it() {
    let intervals = 8;
    let plain = transcribe(&amble(intervals));
    let mut p = amble(intervals);
    p.contact.hold = true;
    let held = transcribe(&p);
    let (eq0, in0) = plain.counts();
    let (eq1, in1) = held.counts();
    eprintln!("amble, {intervals} intervals: {} variables, {eq0} + {in0} rows; held {} variables, {eq1} + {in1}", plain.n, held.n);
    // γ: 3 rows per foot, 2 feet, per interval
    assert_eq!(held.n - plain.n, intervals * 3 * 2);
    assert_eq!(eq1 - eq0, held.n - plain.n, "the hold keeps the equality system square");
    assert_eq!(in1, in0);
    assert!(NlpSize::of(&held).held && !NlpSize::of(&plain).held, "the report says `held`");
    let rows = hold_rows(&held);
    // 4 phases × 2 later grid points × 2 feet × (3 position + 3 velocity)
    assert_eq!(rows.len(), 4 * 2 * 2 * 6);
    // a reduced-dynamics point, expanded: its feet stay at their contact
    // points, so it meets the hold with γ = 0
    let mut pr = amble(intervals);
    pr.dynamics.reduced = true;
    let red = transcribe(&pr);
    let xf = guess::heuristic(&plain, &guess::GuessParams { step_length: p.guess.step_length, crouch: p.guess.crouch });
    let xr = reduced::restrict(&plain, &xf, &red);
    let (full, xe) = reduced::expand(&red, &xr);
    assert_eq!(full.n, plain.n);
    let xh = guess::across_hold(&full, &xe, &held).expect("the same layout but for γ");
    assert_eq!(guess::across_hold(&held, &xh, &full).as_deref(), Some(&xe[..]), "and back");
    let e = held.eval(&xh, false).clone();
    let worst = rows.iter().fold(0.0f64, |a, &r| a.max(e.g[r].abs()));
    eprintln!("hold rows at the expanded reduced point: worst {worst:.2e}");
    assert!(worst < 1e-9, "a held point breaks the hold rows by {worst:e}");
    // and its collocation defects are those of the plain transcription
    let ep = full.eval(&xe, false).clone();
    let defects = |tr: &Transcription, g: &[f64]| -> Vec<f64> {
        (0..tr.m()).filter(|&r| tr.row_name(r).contains("collocation defect")).map(|r| g[r]).collect()
    };
    let (dh, dp) = (defects(&held, &e.g), defects(&full, &ep.g));
    assert_eq!(dh.len(), dp.len());
    let diff = dh.iter().zip(&dp).fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
    assert!(diff < 1e-12, "with γ = 0 the defects are the plain ones (differ by {diff:e})");
    // moved off it, the feet leave their places and the rows see it
    let xg: Vec<f64> = xh.iter().enumerate().map(|(i, v)| v + 0.01 * (1.3 * i as f64).sin()).collect();
    let eg = held.eval(&xg, false).clone();
    let moved = rows.iter().fold(0.0f64, |a, &r| a.max(eg.g[r].abs()));
    assert!(moved > 1e-3, "moved feet: hold rows only {moved:e}");
}

#[test]
fn hold_is_refused_with_max_slide_or_the_reduced_dynamics() {
    let mut p = amble(8);
    p.contact.hold = true;
    assert!(p.check().is_ok());
    p.contact.max_slide = Some(0.001);
    let e = p.check().unwrap_err().to_string();
    assert!(e.contains("contact.hold") && e.contains("max_slide"), "{e}");
    p.contact.max_slide = None;
    p.dynamics.reduced = true;
    let e = p.check().unwrap_err().to_string();
    assert!(e.contains("contact.hold") && e.contains("reduced"), "{e}");
    let text = include_str!("../../examples/quadruped-amble.toml").replace("friction = 0.8\n", "friction = 0.8\nhold = 1\n");
    let e = GaitProblem::from_toml(&text, "bad.toml").unwrap_err().to_string();
    assert!(e.contains("hold"), "{e}");
}

/// The biped walk (one stance foot, planar: 2 contact rows per foot) with
/// the hold, at a point off the guess with every `γ` nonzero.
fn biped_held(intervals: usize) -> (Transcription, Vec<f64>) {
    let text = include_str!("../../examples/biped-walk-20mpm.toml");
    let mut p = GaitProblem::from_toml(text, "biped-walk-20mpm.toml").unwrap();
    p.grid.intervals = intervals;
    p.grid.refine_from.clear();
    p.contact.hold = true;
    let tr = transcribe(&p);
    let pv = &tr.phases[0];
    let g0 = pv.gamma.expect("a stance phase has γ under contact.hold");
    let ng = intervals * 2;
    let mut x = guess::heuristic(&tr, &guess::GuessParams { step_length: None, crouch: None });
    for (i, v) in x.iter_mut().enumerate() {
        *v += 1e-3 * (0.7 * i as f64).sin();
    }
    for (i, v) in x[g0..g0 + ng].iter_mut().enumerate() {
        *v = 0.05 * (1.0 + i as f64).cos();
    }
    (tr, x)
}

#[test]
fn hold_jacobian_matches_finite_differences() {
    let (tr, x) = biped_held(4);
    let g0 = tr.phases[0].gamma.unwrap();
    let mut gamma_col: f64 = 0.0;
    let worst = check_jacobian(&tr, &x, 1e-5, |c, _, fd| {
        if (g0..g0 + 8).contains(&c) {
            gamma_col = gamma_col.max(fd.abs());
        }
    });
    assert!(gamma_col > 1e-3, "γ enters the defects");
    eprintln!("held biped: jacobian vs central differences, worst relative error {worst:.2e} ({} nonzeros)", tr.jrow.len());
}

#[test]
fn hold_hessian_matches_finite_differences() {
    let (tr, x) = biped_held(3);
    let lam: Vec<f64> = (0..tr.m()).map(|r| ((r * 7919 % 113) as f64 / 56.0 - 1.0) * (1.0 + (r % 5) as f64)).collect();
    let sigma = 0.6;
    let n = tr.n;
    let g0 = tr.phases[0].gamma.unwrap();
    let mut gamma_scale: f64 = 0.0;
    let (worst, scale) = check_hessian(&tr, &x, sigma, &lam, 2e-5, |c, _, ad| {
        if (g0..g0 + 6).contains(&c) {
            gamma_scale = gamma_scale.max(ad.abs());
        }
    });
    assert!(scale > 1.0, "a Hessian that is not trivially zero");
    assert!(gamma_scale > 1e-3, "γ couples with the midpoint configuration");
    eprintln!("held biped: hessian vs central differences, worst relative error {worst:.2e}; n {n}, {} nonzeros (lower)", tr.hrow.len());
}

/// `--warm` across the hold: the shipped demo trot (solved without it)
/// starts the held problem, its variables kept and `γ` at 0; the held
/// start's own solution file starts the plain problem again, `γ` dropped.
#[test]
fn warm_start_across_the_hold() {
    use strider_host::cli::optimize::load_warm;
    use strider_host::demo::{ShippedSolution, TROT_SOLUTION, TROT_TOML};
    let plain = GaitProblem::from_toml(TROT_TOML, "trot").expect("parses");
    let mut held = plain.clone();
    held.contact.hold = true;
    let shipped: ShippedSolution = serde_json::from_str(TROT_SOLUTION).unwrap();
    let dir = std::env::temp_dir().join(format!("strider-warm-hold-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("solution.json");
    std::fs::write(&file, TROT_SOLUTION).unwrap();
    let sol = load_warm(&held, &file).unwrap_or_else(|e| panic!("{e:#}"));
    let gamma = sol.tr.gamma_vars();
    let ng: usize = gamma.iter().map(|g| g.len()).sum();
    assert!(ng > 0 && sol.x.len() == shipped.x.len() + ng, "{} = {} + {ng}", sol.x.len(), shipped.x.len());
    assert!(gamma.iter().all(|g| sol.x[g.clone()].iter().all(|&v| v == 0.0)), "γ starts at 0");
    let file_held = ShippedSolution::of(&sol, "test".into(), "trot, held");
    std::fs::write(&file, serde_json::to_string(&file_held).unwrap()).unwrap();
    let back = load_warm(&plain, &file).unwrap_or_else(|e| panic!("{e:#}"));
    assert_eq!(back.x, shipped.x, "every variable but γ kept both ways");
    let _ = std::fs::remove_dir_all(&dir);
}

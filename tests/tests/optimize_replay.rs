//! The open-loop replay of an optimized gait (`optimize::replay`) on the
//! shipped trot solution (`examples/quadruped-trot-demo-solution.json`, an
//! IPOPT optimum on 20 intervals): span by span the simulator follows the
//! collocated cycle to within the collocation's error; the transition
//! matrices' product agrees with direct differences over a short horizon; the
//! largest Floquet multiplier is finite and far above 1 (the open-loop trot is
//! unstable, as the paper found).

use strider_host::demo::{ShippedSolution, TROT_SOLUTION, TROT_TOML};
use strider_host::optimize::replay::{simulate, span_product_and_direct};
use strider_host::optimize::{GaitProblem, Solution};
use strider_host::sim::floquet::max_floquet_multiplier;

fn shipped() -> Solution {
    let sh: ShippedSolution = serde_json::from_str(TROT_SOLUTION).expect("shipped solution parses");
    sh.solution(&GaitProblem::from_toml(TROT_TOML, "trot").expect("problem parses")).expect("fits its problem")
}

/// Each span between interval midpoints, simulated from the collocated state,
/// ends within the tolerance the grid allows: 10 (h_max/T)³ times the joints'
/// largest range of motion, with h_max the longest interval and T the period.
/// The cube is the measured order of Hermite-Simpson's span error with these
/// piecewise-linear torques (biped walk at 20 m/min: 9.1e-5 rad on 20
/// intervals, 5.1e-7 rad on 100, order 3.2). Measured here: 2.7e-4 rad
/// against a tolerance of 7.0e-4 rad.
#[test]
fn spans_follow_the_collocated_cycle_and_the_cycle_is_unstable() {
    let sol = shipped();
    let c = simulate(&sol).expect("replays");
    eprintln!("{c:?}");
    assert_eq!(c.segment_error, None);
    assert_eq!(c.segments, 40, "two halves of 20 intervals");
    let pts = sol.trajectory(true);
    let period = c.period_s;
    let h_max = pts.windows(2).map(|w| w[1].t - w[0].t).fold(0.0, f64::max);
    let s = &*sol.tr.s;
    let range = s
        .actuated
        .iter()
        .map(|&j| {
            let v: Vec<f64> = pts.iter().map(|p| p.q[j]).collect();
            v.iter().cloned().fold(f64::MIN, f64::max) - v.iter().cloned().fold(f64::MAX, f64::min)
        })
        .fold(0.0, f64::max);
    let tol = 10.0 * (h_max / period).powi(3) * range;
    let dj = c.segment_max_joint_deviation_rad.expect("segment replay ran");
    eprintln!("span error {dj:.3e} rad, tolerance {tol:.3e} rad (h_max {h_max:.4} s, T {period:.4} s, range {range:.3} rad)");
    assert!(dj < tol, "span error {dj:e} above the grid's tolerance {tol:e}");
    assert!(c.segment_max_base_deviation_m.expect("ran") < 1e-5);
    let m = c.max_floquet_multiplier.expect("multiplier");
    assert!(m.is_finite() && m > 1e3, "{m}");
}

/// The product of the first three spans' matrices and the direct central
/// differences over the same horizon (about 55 ms) give the same largest
/// multiplier-like growth: the largest eigenvalue moduli within 5 %.
#[test]
fn span_product_agrees_with_direct_differences() {
    let sol = shipped();
    let (product, direct) = span_product_and_direct(&sol, 3).expect("both");
    let (a, b) = (max_floquet_multiplier(&product), max_floquet_multiplier(&direct));
    eprintln!("largest eigenvalue modulus over 3 spans: product {a:.6}, direct {b:.6}");
    assert!(a > 1.0 && ((a - b) / b).abs() < 0.05, "product {a}, direct {b}");
}

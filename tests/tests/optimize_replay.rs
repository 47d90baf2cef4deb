//! The open-loop replay of an optimized gait (`optimize::replay`) on the
//! shipped trot solution (`examples/quadruped-trot-demo-solution.json`, an
//! IPOPT optimum on 20 intervals): span by span the simulator follows the
//! collocated cycle to within the collocation's error; the transition
//! matrices' product agrees with direct differences over a short horizon; the
//! largest Floquet multiplier is finite and far above 1 (the open-loop trot is
//! unstable, as the paper found); with the motors held at their voltages
//! instead of their torques it is of the paper's order, and smaller for the
//! stability-weighted trot (`examples/quadruped-trot-stability-demo-solution.json`).

use strider_host::demo::{ShippedSolution, TROT_SOLUTION, TROT_TOML, WEIGHTED_SOLUTION, WEIGHTED_TOML};
use strider_host::optimize::replay::{simulate, span_product_and_direct, span_transitions, voltage_check, Drive};
use strider_host::optimize::{GaitProblem, Solution};
use strider_host::sim::floquet::{floquet_multipliers, max_floquet_multiplier};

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
    // what diverges: a stance knee with its hip flexion (see the next test)
    eprintln!("fastest divergence {}", c.growth_summary().expect("ran"));
    let rate = c.max_growth_rate_per_s.expect("rate");
    assert!((80.0..95.0).contains(&rate), "{rate} /s");
    let names: Vec<&str> = c.growth_mode.iter().map(|(n, _)| n.as_str()).collect();
    assert!(names.len() >= 2 && names[0].ends_with("_KNEE") && names[1].ends_with("_HIP[1]"), "{names:?}");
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

/// Why the open-loop trot is so unstable: its stance legs buckle. The
/// energy-optimal trot stands on nearly straight knees (0.01–0.04 rad), where
/// a leg's jacobian is singular: bending the knee by `δk` while the thigh
/// turns by `δk·l₂/(l₁+l₂)` keeps the foot and the hip in place to first
/// order, so the torso does not take part and only the light leg's inertia
/// resists. Under the leg's axial load `F` with the joint torques fixed (the
/// open-loop replay), that motion has the negative stiffness `F l₁l₂/(l₁+l₂)`
/// (the hip-to-foot distance shortens by `δk²·l₁l₂/(2(l₁+l₂))`) against the
/// inertia `I_thigh,hip a² + I_shank,foot b²` (`a = l₂/(l₁+l₂)`,
/// `b = l₁/(l₁+l₂)`): it grows at `σ = √(k/I)`, about 80 /s for these 70 g
/// thighs and 30 g shanks. The simulator's transition matrix of the first span
/// must show exactly that: its two largest eigenvalues are the two stance
/// legs' buckling, at the rates the formula gives from the model's inertias and
/// the collocated normal forces, with the dominant mode in one stance leg's
/// knee and hip flexion, the torso still.
#[test]
fn the_open_loop_trot_diverges_by_its_stance_legs_buckling() {
    let sol = shipped();
    let s = &*sol.tr.s;
    let m = &s.model;
    let nv = m.nv();
    let spans = span_transitions(&sol, Drive::Torque).expect("span matrices");
    let span = &spans[1];
    let forces = sol.contact_forces();
    let mut predicted = Vec::new();
    for &foot in &span.stance {
        let leg = s.feet[foot].trim_end_matches("_FOOT");
        // the mean normal force over the grid points the span covers
        let fz: Vec<f64> = forces
            .iter()
            .filter(|(t, _)| *t >= span.t - 1e-9 && *t <= span.t + span.h + 1e-9)
            .map(|(_, f)| *f[foot].last().expect("axes"))
            .collect();
        assert!(!fz.is_empty(), "no grid point in the span");
        let f = fz.iter().sum::<f64>() / fz.len() as f64;
        let thigh = &m.bodies[m.body_index(&format!("{leg}_HIP")).expect("thigh")];
        let shank_i = m.body_index(&format!("{leg}_KNEE")).expect("shank");
        let shank = &m.bodies[shank_i];
        let foot_frame = &m.frames[m.frame_index(&s.feet[foot]).expect("foot frame")];
        assert_eq!(foot_frame.body, shank_i);
        let (l1, l2) = (shank.placement.trans.norm(), foot_frame.placement.trans.norm());
        // rotational inertia about the flexion axis (y) through a point of the body
        let about = |b: &strider_firmware::model::Body<f64>, p: strider_firmware::spatial::Vec3<f64>| {
            let d = b.inertia.com - p;
            b.inertia.inertia_com.m[1][1] + b.inertia.mass * (d.x * d.x + d.z * d.z)
        };
        let (a, b) = (l2 / (l1 + l2), l1 / (l1 + l2));
        let inertia = about(thigh, strider_firmware::spatial::Vec3::zeros()) * a * a + about(shank, foot_frame.placement.trans) * b * b;
        let k = f * l1 * l2 / (l1 + l2);
        eprintln!("{leg}: F {f:.2} N, l1 {l1:.4} m, l2 {l2:.4} m, I {inertia:.3e} kg·m², k {k:.3} N·m/rad: σ {:.1} /s", (k / inertia).sqrt());
        assert!(f > 1.0, "{leg} carries {f} N");
        predicted.push((k / inertia).sqrt());
    }
    predicted.sort_by(|x, y| y.total_cmp(x));
    let ev = floquet_multipliers(&span.phi);
    let rates: Vec<f64> = ev.iter().take(3).map(|c| c.norm().ln() / span.h).collect();
    eprintln!("span at t = {:.4} s, h = {:.4} s: largest rates {rates:.1?} /s, predicted {predicted:.1?} /s", span.t, span.h);
    for (r, p) in rates.iter().zip(&predicted) {
        assert!((r / p - 1.0).abs() < 0.05, "rate {r:.1} /s against the buckling rate {p:.1} /s");
    }
    // the third mode (the torso's) is far slower: the legs set the multiplier
    assert!(rates[2] < 0.3 * rates[1], "{rates:?}");
    // the dominant mode by power iteration: one stance leg's flexion, torso still
    let n = 2 * nv;
    let mut v = vec![1.0; n];
    for _ in 0..200 {
        let w: Vec<f64> = (0..n).map(|i| (0..n).map(|j| span.phi[(i, j)] * v[j]).sum()).collect();
        let top = w.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        v = w.iter().map(|x| x / top).collect();
    }
    let big = (0..n).max_by(|&i, &j| v[i].abs().total_cmp(&v[j].abs())).expect("not empty");
    let names: Vec<String> = (0..nv).map(|i| format!("v{i}")).collect();
    let knee = |leg: &str| m.bodies[m.body_index(&format!("{leg}_KNEE")).unwrap()].idx_v;
    let stance_knees: Vec<usize> = span.stance.iter().map(|&f| knee(s.feet[f].trim_end_matches("_FOOT"))).collect();
    assert!(big >= nv && stance_knees.contains(&(big - nv)), "dominant component {} is not a stance knee's velocity", names[big % nv]);
    let kv = big - nv;
    let hip_flex = kv - 1; // the universal hip's second axis precedes the knee
    let ratio = (v[nv + hip_flex] / v[big]).abs();
    let base = (0..6).map(|i| v[nv + i].abs()).fold(0.0, f64::max);
    eprintln!("dominant mode: knee v{kv}, hip flexion / knee {ratio:.3}, largest torso velocity {base:.3}");
    assert!((0.4..0.6).contains(&ratio), "hip flexion / knee {ratio}");
    assert!(base < 0.1, "the torso moves in the mode: {base}");
}

/// With the motors held at their collocated voltages instead of their torques
/// ([`Drive::Voltage`]) the back-EMF of the problem's motors (K = 0.01 N·m/A,
/// R = 5 Ω, G = 100: `d = (G K)²/R = 0.2 N·m·s/rad`) damps every joint about
/// its planned speed. Against that damping the buckling of the test above
/// (87 /s with the torques held) no longer sets the pace: what diverges
/// fastest is the torso, rolling and pitching over its diagonal support, and
/// the largest multiplier falls from 10²³ to the order of the paper's (664
/// and 630). As in the paper, the stability-weighted trot of Fig. 4 has the
/// smaller one. Measured: energy-optimal 41.2, weighted 5.46; both 7.58 /s
/// in base[4] and base[3]; span errors 2.6e-4 rad.
#[test]
fn held_motor_voltages_damp_the_buckling_and_the_weighted_trot_is_more_stable() {
    let sh: ShippedSolution = serde_json::from_str(WEIGHTED_SOLUTION).expect("shipped solution parses");
    let weighted = sh.solution(&GaitProblem::from_toml(WEIGHTED_TOML, "weighted").expect("problem parses")).expect("fits its problem");
    let mut multipliers = Vec::new();
    for (name, sol) in [("energy-optimal", shipped()), ("weighted", weighted)] {
        let v = voltage_check(&sol);
        eprintln!("{name}: {}", v.summary());
        assert_eq!(v.error, None);
        assert!((v.damping_nm_s_per_rad - 0.2).abs() < 1e-12, "{}", v.damping_nm_s_per_rad);
        // the same cycle: along the plan the voltages give the planned
        // torques, so the spans end within the grid's tolerance of the first
        // test (7.0e-4 rad there)
        let dj = v.segment_max_joint_deviation_rad.expect("span replay ran");
        assert!(dj < 7e-4, "{name}: span error {dj:e} rad");
        let rate = v.max_growth_rate_per_s.expect("rate");
        assert!(rate > 0.0 && rate < 20.0, "{name}: fastest divergence {rate} /s");
        let names: Vec<&str> = v.growth_mode.iter().map(|(n, _)| n.as_str()).collect();
        assert!(!names.is_empty() && names.iter().all(|n| *n == "base[3]" || *n == "base[4]"), "{name}: {names:?}");
        let m = v.max_floquet_multiplier.expect("multiplier");
        assert!(m > 1.0 && m < 1e3, "{name}: {m}");
        multipliers.push(m);
    }
    assert!(multipliers[1] < multipliers[0], "weighted {} against energy-optimal {}", multipliers[1], multipliers[0]);
}

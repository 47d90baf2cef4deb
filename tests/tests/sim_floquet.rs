//! Floquet analysis: exact multipliers for linear periodic systems through the
//! same integrator, and for simulated motions the finite-difference monodromy
//! of the simulator's cycle map agrees with the variational equations (exact
//! jacobians by dual numbers).

mod sim_common;

use sim_common::{point_feet, solo12, SOLO_FEET};
use strider_firmware::model::{Joint, Model};
use strider_firmware::spatial::{Inertia, Mat3, Se3, Vec3};
use strider_host::sim::floquet::{
    floquet_multipliers, max_floquet_multiplier, monodromy_fd, monodromy_fd_flat, monodromy_variational,
};
use strider_host::sim::integrator::{integrate_ode, Integrator, Ode, StepControl};
use strider_host::sim::nalgebra::{Complex, DMatrix};
use strider_host::sim::{Flat, PdHold, SimConfig, SimError, Simulator};

/// `ẋ = A(t) x` with `A(t) = A0 + cos(ω t) A1`.
struct Linear {
    a0: DMatrix<f64>,
    a1: DMatrix<f64>,
    w: f64,
}
impl Ode for Linear {
    fn dim(&self) -> usize {
        self.a0.nrows()
    }
    fn rhs(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), SimError> {
        let n = self.dim();
        let c = (self.w * t).cos();
        for i in 0..n {
            dx[i] = (0..n).map(|j| (self.a0[(i, j)] + c * self.a1[(i, j)]) * x[j]).sum();
        }
        Ok(())
    }
}

fn ctl() -> StepControl {
    StepControl { rtol: 1e-12, atol: 1e-14, h_min: 1e-14, h_max: 0.05 }
}

fn flow(sys: &mut Linear, period: f64, method: Integrator, x: &[f64]) -> Result<Vec<f64>, SimError> {
    let mut x = x.to_vec();
    integrate_ode(sys, method, 0.0, period, &mut x, 1e-3, &ctl())?;
    Ok(x)
}

#[test]
fn constant_coefficients_multipliers_are_exp_lambda_t() {
    // damped oscillator (ω0 = 3, ζ = 0.1) and a decoupled unstable mode
    let (w0, z) = (3.0, 0.1);
    let a0 = DMatrix::from_row_slice(3, 3, &[0.0, 1.0, 0.0, -w0 * w0, -2.0 * z * w0, 0.0, 0.0, 0.0, 0.2]);
    let mut sys = Linear { a0, a1: DMatrix::zeros(3, 3), w: 0.0 };
    let period = 1.7;
    for method in [Integrator::DormandPrince, Integrator::Rk4] {
        let phi = monodromy_fd_flat(|x| flow(&mut sys, period, method, x), &[0.0; 3], 1e-3).unwrap();
        let mu = floquet_multipliers(&phi);
        let wd = w0 * (1.0f64 - z * z).sqrt();
        let want = [
            Complex::new(0.0, 0.0) + (0.2 * period as f64).exp(),
            Complex::from_polar((-z * w0 * period).exp(), wd * period),
            Complex::from_polar((-z * w0 * period).exp(), -wd * period),
        ];
        let tol = if method == Integrator::Rk4 { 1e-9 } else { 1e-10 };
        for w in want {
            let best = mu.iter().map(|m| (m - w).norm()).fold(f64::INFINITY, f64::min);
            assert!(best < tol, "{method:?}: multiplier {w} not found in {mu:?} (off by {best:e})");
        }
        assert!((max_floquet_multiplier(&phi) - (0.2 * period).exp()).abs() < tol);
    }
}

#[test]
fn mathieu_monodromy_is_symplectic_and_matches_its_flow() {
    // x'' + (a + 2 b cos 2t) x = 0, period π: det Φ = 1 (Liouville), and the
    // multipliers are μ, 1/μ: stable (on the unit circle) inside the first
    // tongue's complement, a real pair μ > 1 > 1/μ inside it.
    let period = std::f64::consts::PI;
    for (a, b, unstable) in [(0.5, 0.1, false), (1.0, 0.2, true), (2.0, 0.1, false)] {
        let a0 = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -a, 0.0]);
        let a1 = DMatrix::from_row_slice(2, 2, &[0.0, 0.0, -2.0 * b, 0.0]);
        let mut sys = Linear { a0, a1, w: 2.0 };
        let phi = monodromy_fd_flat(|x| flow(&mut sys, period, Integrator::DormandPrince, x), &[0.0, 0.0], 1e-2).unwrap();
        // columns are the solutions from the unit initial states
        let c0 = flow(&mut sys, period, Integrator::DormandPrince, &[1.0, 0.0]).unwrap();
        assert!((phi[(0, 0)] - c0[0]).abs() < 1e-11 && (phi[(1, 0)] - c0[1]).abs() < 1e-11);
        let det = phi.determinant();
        assert!((det - 1.0).abs() < 1e-10, "det {det}");
        let mu = floquet_multipliers(&phi);
        let m = max_floquet_multiplier(&phi);
        if unstable {
            assert!(m > 1.0 + 1e-3 && mu[0].im.abs() < 1e-9, "{mu:?}");
        } else {
            assert!((m - 1.0).abs() < 1e-9, "{mu:?}");
        }
        assert!((mu[0] * mu[1] - 1.0).norm() < 1e-9);
    }
}

/// A physical pendulum (one revolute joint about y, fixed base).
fn pendulum() -> Model<f64, 24, 32> {
    let mut m = Model::new("pendulum").unwrap();
    let inertia = Inertia::new(1.0, Vec3::new(0.0, 0.0, -0.5), Mat3::diag(Vec3::new(0.01, 0.01, 0.001)));
    m.add_body("hinge", None, Joint::RevoluteY, Se3::identity(), inertia).unwrap();
    m
}

/// Complete elliptic integral of the first kind, K(k), by the AGM.
fn ellip_k(k: f64) -> f64 {
    let (mut a, mut b) = (1.0f64, (1.0 - k * k).sqrt());
    for _ in 0..30 {
        let (an, bn) = (0.5 * (a + b), (a * b).sqrt());
        a = an;
        b = bn;
    }
    std::f64::consts::PI / (2.0 * a)
}

#[test]
fn swinging_pendulum_has_multipliers_one_and_fd_matches_variational() {
    let m = pendulum();
    let theta0: f64 = 1.2;
    let (mass, l, i_com): (f64, f64, f64) = (1.0, 0.5, 0.01);
    let w0 = (mass * 9.81 * l / (i_com + mass * l * l)).sqrt();
    let period = 4.0 * ellip_k((theta0 / 2.0).sin()) / w0;
    let cfg = SimConfig { h_max: 0.01, ..SimConfig::adaptive(1e-12, 1e-14) };
    let mut sim = Simulator::new(m.clone(), &[], cfg).unwrap();
    sim.set_terrain(Flat::none());
    // the motion is periodic
    let (q1, v1) = sim.cycle_map(&[theta0], &[0.0], 0.0, period).unwrap();
    assert!((q1[0] - theta0).abs() < 1e-9 && v1[0].abs() < 1e-8, "{q1:?} {v1:?}");
    let fd = monodromy_fd(&m, |q, v| sim.cycle_map(q, v, 0.0, period), &[theta0], &[0.0], 1e-5).unwrap();
    let var = monodromy_variational(&m, None, &[theta0], &[0.0], period, 1e-12).unwrap();
    let diff = (&fd - &var).amax();
    eprintln!("pendulum period {period:.6} s\nFD {fd}\nvariational {var}\n|diff| {diff:e}");
    assert!(diff < 1e-6 * var.amax(), "FD and variational monodromy differ by {diff:e}");
    // conservative 1-dof periodic orbit: trace 2, det 1 (both multipliers 1), and a
    // nonzero shear (the period depends on the amplitude)
    assert!((var.trace() - 2.0).abs() < 1e-8 && (var.determinant() - 1.0).abs() < 1e-8, "{var}");
    assert!(var[(0, 1)].abs().max(var[(1, 0)].abs()) > 1e-2);
    let mu = floquet_multipliers(&var);
    assert!(mu.iter().all(|z| (z - 1.0).norm() < 1e-3), "{mu:?}");
}

#[test]
fn solo12_flight_sensitivity_fd_matches_variational_with_quaternion_base() {
    let Some((m, _)) = solo12() else { return };
    let nv = m.nv();
    let mut q0 = vec![0.0; m.nq()];
    m.neutral(&mut q0).unwrap();
    q0[3] = 0.1;
    q0[6] = (1.0f64 - 0.01).sqrt();
    for k in 0..12 {
        q0[7 + k] = 0.3 * ((k as f64) * 1.3).sin();
    }
    let v0: Vec<f64> = (0..nv).map(|i| 0.5 * ((i as f64) * 0.7).cos()).collect();
    let pd = PdHold::new(&m, &q0, 3.0, 0.1);
    let period = 0.05;
    let cfg = SimConfig { h_max: 0.01, ..SimConfig::adaptive(1e-10, 1e-12) };
    let mut sim = Simulator::new(m.clone(), &point_feet(&SOLO_FEET), cfg).unwrap();
    sim.set_terrain(Flat::none());
    sim.set_controller(pd.clone());
    let t0 = std::time::Instant::now();
    let fd = monodromy_fd(&m, |q, v| sim.cycle_map(q, v, 0.0, period), &q0, &v0, 1e-5).unwrap();
    let t1 = std::time::Instant::now();
    let var = monodromy_variational(&m, Some(&pd), &q0, &v0, period, 1e-9).unwrap();
    eprintln!("fd {:?} variational {:?} steps per cycle {}", t1 - t0, t1.elapsed(), sim.steps() / 72);
    let diff = (&fd - &var).amax();
    eprintln!("solo12 flight: |Φ| {:.3e} |FD − variational| {diff:.3e}", var.amax());
    assert!(diff < 1e-5 * var.amax(), "FD and variational sensitivity differ by {diff:e}");
}

/// A gait that starts with feet on the ground: the built-in quadruped held
/// standing on its four point feet by a PD hold, one cycle of 0.2 s. Plain
/// finite differences fail (a perturbation puts a stance foot 1e-6 m into
/// the ground, which `set_state` refuses); through `onto_ground` every
/// perturbed state respects the contacts. The standing hold is a stable
/// equilibrium with neutral directions (the stuck feet can stand anywhere),
/// and the standing configuration is not exactly its rest state (the torso
/// is still settling by ~0.5 mm in the cycle): no multiplier more than 1 %
/// above 1 (measured 1.0046), and the 8 directions the projection removes
/// (four foot heights, four normal velocities) give at least 8 multipliers
/// near zero (measured 14 below 1e-4).
#[test]
fn standing_quadruped_monodromy_through_the_contact_projection() {
    use strider_host::robots::quadruped;
    let m = quadruped::quadruped_quaternion().unwrap();
    let q0 = quadruped::standing_configuration_quaternion().to_vec();
    let v0 = vec![0.0; m.nv()];
    let pd = PdHold::new(&m, &q0, 6.0, 0.05);
    let mut sim = Simulator::new(m.clone(), &point_feet(&quadruped::FEET), SimConfig::rk4(1e-3)).unwrap();
    sim.set_controller(pd);
    let period = 0.2;
    let plain = monodromy_fd(&m, |q, v| sim.cycle_map(q, v, 0.0, period), &q0, &v0, 1e-6);
    assert!(matches!(plain, Err(SimError::InitialPenetration { .. })), "{plain:?}");
    let feet = sim.feet_on_ground(&q0).unwrap();
    assert_eq!(feet, vec![0, 1, 2, 3]);
    // the projection keeps a state that already respects the contacts
    let (qp, vp) = sim.onto_ground(&feet, &q0, &v0).unwrap();
    let moved = qp.iter().zip(&q0).chain(vp.iter().zip(&v0)).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(moved < 1e-12, "{moved}");
    let phi = monodromy_fd(
        &m,
        |q, v| {
            let (q, v) = sim.onto_ground(&feet, q, v)?;
            sim.cycle_map(&q, &v, 0.0, period)
        },
        &q0,
        &v0,
        1e-6,
    )
    .unwrap();
    let mu = floquet_multipliers(&phi);
    let largest = max_floquet_multiplier(&phi);
    let near_zero = mu.iter().filter(|z| z.norm() < 1e-4).count();
    eprintln!("standing quadruped: largest |μ| {largest:.6}, {near_zero} of {} below 1e-4: {:?}", mu.len(), mu.iter().map(|z| z.norm()).collect::<Vec<_>>());
    assert!(largest < 1.01, "{largest}");
    assert!(near_zero >= 8, "{near_zero}");
}

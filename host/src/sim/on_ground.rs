//! States on the contact manifold: perturbations for the Floquet analysis of
//! gaits that start with feet on the ground.
//!
//! A finite-difference monodromy matrix ([`super::floquet::monodromy_fd`])
//! perturbs the initial state along each tangent direction. With feet on the
//! ground most of those directions move a stance foot into the ground (which
//! [`Simulator::set_state`] refuses beyond [`INITIAL_CONTACT_DISTANCE`]) or
//! off it, and its velocity into or away from it (an impact at `t₀` for one
//! sign of the step, a liftoff for the other: the cycle map is not smooth
//! there). The cycle map of a gait is a map on the states that respect the
//! contacts, so each perturbed state is first projected onto them
//! ([`Simulator::onto_ground`]): the configuration by Gauss-Newton steps of
//! least norm (tangent coordinates) until the feet's heights above the ground
//! are zero, the velocity by the least-norm change that zeroes their normal
//! velocities. The finite-difference matrix is then the derivative of the
//! cycle map composed with that projection; its nonzero eigenvalues are the
//! multipliers of the gait on the contact manifold, and the directions the
//! projection removes give eigenvalues near zero.
//!
//! The constraint is the height of each foot frame's origin (point feet; for
//! a flat foot only its origin, not the sole's tilt) and its vertical
//! velocity; on uneven ground the height above the local ground with the
//! vertical jacobian row (exact for level ground, first order on slopes).

use super::error::{check_finite, check_len, SimError};
use super::simulator::{Simulator, INITIAL_CONTACT_DISTANCE};
use nalgebra::{DMatrix, DVector};
use strider_firmware::dynamics::{compute_joint_jacobians, forward_kinematics, frame_jacobian, frame_placement, ReferenceFrame};

/// Newton iterations of the configuration projection (it converges in 2-4
/// from a perturbation of 1e-6).
const MAX_ITERATIONS: usize = 20;
/// The feet's heights are zero to this, m.
const HEIGHT_TOLERANCE: f64 = 1e-13;

impl<const NB: usize, const NV: usize> Simulator<NB, NV> {
    /// The feet whose height above the ground at `q` is within
    /// [`INITIAL_CONTACT_DISTANCE`] (the ones [`Simulator::set_state`] puts
    /// in contact).
    pub fn feet_on_ground(&mut self, q: &[f64]) -> Result<Vec<usize>, SimError> {
        let nv = self.model().nv();
        let mut kin = Vec::new();
        self.plant_mut().foot_kinematics(q, &vec![0.0; nv], &mut kin)?;
        let mut out = Vec::new();
        for (i, k) in kin.iter().enumerate() {
            let h = k.p[2] - self.plant_mut().ground(k.p[0], k.p[1])?;
            if h.abs() <= INITIAL_CONTACT_DISTANCE {
                out.push(i);
            }
        }
        Ok(out)
    }

    /// `(q, v)` projected so that the feet `feet` (indices) are on the ground
    /// with zero normal velocity (see the module). `q` comes back normalized.
    pub fn onto_ground(&mut self, feet: &[usize], q: &[f64], v: &[f64]) -> Result<(Vec<f64>, Vec<f64>), SimError> {
        let t = self.time();
        let p = self.plant_mut();
        let (nq, nv) = (p.model.nq(), p.model.nv());
        check_len("q", q.len(), nq)?;
        check_len("v", v.len(), nv)?;
        check_finite("q", q)?;
        check_finite("v", v)?;
        if let Some(&i) = feet.iter().find(|&&i| i >= p.feet.len()) {
            return Err(SimError::BadConfig(format!("foot index {i} out of range ({} feet)", p.feet.len())));
        }
        let mut q = q.to_vec();
        p.model.normalize(&mut q)?;
        let mut v = v.to_vec();
        if feet.is_empty() {
            return Ok((q, v));
        }
        let k = feet.len();
        let mut jac = [[0.0f64; NV]; 6];
        let mut a = DMatrix::zeros(k, nv);
        let mut r = DVector::zeros(k);
        let mut next = vec![0.0; nq];
        for iteration in 0..=MAX_ITERATIONS {
            forward_kinematics(&p.model, &mut p.data, &q, None, None)?;
            compute_joint_jacobians(&p.model, &mut p.data);
            for (row, &i) in feet.iter().enumerate() {
                let frame = p.feet[i].frame;
                let m = frame_placement(&p.model, &p.data, frame)?;
                r[row] = m.trans.z - p.ground(m.trans.x, m.trans.y)?;
                frame_jacobian(&p.model, &p.data, frame, ReferenceFrame::LocalWorldAligned, &mut jac)?;
                for c in 0..nv {
                    a[(row, c)] = jac[2][c];
                }
            }
            if r.amax() <= HEIGHT_TOLERANCE || iteration == MAX_ITERATIONS {
                break;
            }
            let dq = -(a.transpose() * least_norm(&a, &r, t)?);
            p.model.integrate(&q, dq.as_slice(), 1.0, &mut next)?;
            std::mem::swap(&mut q, &mut next);
        }
        if r.amax() > 1e3 * HEIGHT_TOLERANCE.max(f64::EPSILON) {
            return Err(SimError::BadConfig(format!("the feet {feet:?} cannot all be put on the ground (height residual {:.3e} m)", r.amax())));
        }
        let w = &a * DVector::from_column_slice(&v);
        let dv = a.transpose() * least_norm(&a, &w, t)?;
        for (x, d) in v.iter_mut().zip(dv.iter()) {
            *x -= d;
        }
        Ok((q, v))
    }
}

/// `(A Aᵀ)⁻¹ b` (the multipliers of the least-norm solution `Aᵀ (A Aᵀ)⁻¹ b`
/// of `A x = b`); `A` of full row rank.
fn least_norm(a: &DMatrix<f64>, b: &DVector<f64>, t: f64) -> Result<DVector<f64>, SimError> {
    let g = a * a.transpose();
    let chol = g.cholesky().ok_or(SimError::SingularContacts { t })?;
    Ok(chol.solve(b))
}

//! Floquet analysis of periodic motions (Sect. 3.1): the monodromy matrix —
//! the sensitivity of the state after one cycle to the initial state — its
//! eigenvalues (the Floquet multipliers) and the largest in modulus.
//!
//! States live on the manifold of `(q, v)`; perturbations are tangent
//! vectors `δ = [δq; δv]` of dimension `2 nv`, `q ⊕ δq` by
//! [`Model::integrate`] and `q₁ ⊖ q₀` by [`Model::difference`], so the
//! monodromy matrix is `2nv × 2nv` even with a quaternion base.
//!
//! Two ways to the matrix:
//! * [`monodromy_fd`]: central finite differences of any cycle map (the
//!   hybrid simulator's included, with its events and impacts);
//! * [`monodromy_variational`]: the variational equations `δẋ = ∂f/∂x δx` of
//!   the smooth flight dynamics (no contacts) integrated alongside the motion,
//!   with `∂f/∂x δx` exact from the firmware's ABA on dual numbers.

use super::error::{check_finite, check_len, SimError};
use super::integrator::{integrate_ode, Integrator, Ode, StepControl};
use super::mode_dynamics::configuration_rate;
use super::controller::PdHold;
use nalgebra::{Complex, DMatrix};
use strider_firmware::dynamics::aba;
use strider_firmware::model::{Data, Joint, Model};
use strider_firmware::scalar::{Dual, Real};

/// A cycle map: the state `(q, v)` after one period from the state given.
pub type CycleResult = Result<(Vec<f64>, Vec<f64>), SimError>;

/// The monodromy matrix of `cycle` at `(q0, v0)` by central differences with
/// step `eps` along each tangent direction (`2nv` columns, two cycles each).
pub fn monodromy_fd<const NB: usize, const NV: usize>(
    model: &Model<f64, NB, NV>,
    mut cycle: impl FnMut(&[f64], &[f64]) -> CycleResult,
    q0: &[f64],
    v0: &[f64],
    eps: f64,
) -> Result<DMatrix<f64>, SimError> {
    let (nq, nv) = (model.nq(), model.nv());
    check_len("q", q0.len(), nq)?;
    check_len("v", v0.len(), nv)?;
    check_finite("q", q0)?;
    check_finite("v", v0)?;
    if !(eps > 0.0 && eps.is_finite()) {
        return Err(SimError::BadConfig(format!("finite-difference step {eps} must be positive")));
    }
    let n = 2 * nv;
    let mut phi = DMatrix::zeros(n, n);
    let mut dq = vec![0.0; nv];
    for j in 0..n {
        let mut ends = Vec::new();
        for s in [-1.0, 1.0] {
            let mut q = vec![0.0; nq];
            let mut v = v0.to_vec();
            if j < nv {
                let mut e = vec![0.0; nv];
                e[j] = 1.0;
                model.integrate(q0, &e, s * eps, &mut q)?;
            } else {
                q.copy_from_slice(q0);
                v[j - nv] += s * eps;
            }
            ends.push(cycle(&q, &v)?);
        }
        let ((qm, vm), (qp, vp)) = (&ends[0], &ends[1]);
        model.difference(qm, qp, &mut dq)?;
        for i in 0..nv {
            phi[(i, j)] = dq[i] / (2.0 * eps);
            phi[(nv + i, j)] = (vp[i] - vm[i]) / (2.0 * eps);
        }
    }
    Ok(phi)
}

/// The monodromy matrix of a flow on `R^n` (a plain ODE), by central differences.
pub fn monodromy_fd_flat(mut flow: impl FnMut(&[f64]) -> Result<Vec<f64>, SimError>, x0: &[f64], eps: f64) -> Result<DMatrix<f64>, SimError> {
    let n = x0.len();
    let mut phi = DMatrix::zeros(n, n);
    for j in 0..n {
        let mut xp = x0.to_vec();
        let mut xm = x0.to_vec();
        xp[j] += eps;
        xm[j] -= eps;
        let (fp, fm) = (flow(&xp)?, flow(&xm)?);
        for i in 0..n {
            phi[(i, j)] = (fp[i] - fm[i]) / (2.0 * eps);
        }
    }
    Ok(phi)
}

/// The Floquet multipliers: the eigenvalues of the monodromy matrix (by
/// nalgebra's real Schur decomposition), largest modulus first.
pub fn floquet_multipliers(phi: &DMatrix<f64>) -> Vec<Complex<f64>> {
    let mut ev: Vec<Complex<f64>> = phi.clone().complex_eigenvalues().iter().copied().collect();
    ev.sort_by(|a, b| b.norm().total_cmp(&a.norm()));
    ev
}

/// The largest Floquet multiplier in modulus (below 1: the periodic motion
/// is open-loop asymptotically stable, apart from the multiplier 1 along the
/// orbit of an autonomous system).
pub fn max_floquet_multiplier(phi: &DMatrix<f64>) -> f64 {
    floquet_multipliers(phi).first().map(|c| c.norm()).unwrap_or(0.0)
}

/// The flight dynamics `ẋ = f(x)` (ABA, no contacts), optionally under a
/// PD hold, for any scalar.
fn flight_rhs<T: Real, const NB: usize, const NV: usize>(
    model: &Model<T, NB, NV>,
    data: &mut Data<T, NB, NV>,
    pd: Option<&PdHold>,
    x: &[T],
    dx: &mut [T],
) -> Result<(), SimError> {
    let (nq, nv) = (model.nq(), model.nv());
    let (q, v) = x.split_at(nq);
    let mut qn = q.to_vec();
    model.normalize(&mut qn)?;
    let mut tau = vec![T::zero(); nv];
    if let Some(pd) = pd {
        for (iv, t) in tau.iter_mut().enumerate() {
            if let Some(iq) = pd.map.get(iv).copied().flatten() {
                let qr = T::from_f64(pd.q_ref.get(iq).copied().unwrap_or(0.0));
                *t = T::from_f64(pd.kp) * (qr - qn[iq]) - T::from_f64(pd.kd) * v[iv]
                    + T::from_f64(pd.tau_ff.get(iv).copied().unwrap_or(0.0));
            }
        }
    }
    aba(model, data, &qn, v, &tau)?;
    let (dq, dv) = dx.split_at_mut(nq);
    configuration_rate(model, q, &qn, v, dq);
    dv.copy_from_slice(&data.ddq[..nv]);
    Ok(())
}

/// The motion and one tangent direction carried along by the variational equation.
struct Variational<'a, const NB: usize, const NV: usize> {
    model: &'a Model<Dual<f64, 1>, NB, NV>,
    data: Box<Data<Dual<f64, 1>, NB, NV>>,
    pd: Option<&'a PdHold>,
    n: usize,
    nq: usize,
}

impl<const NB: usize, const NV: usize> Ode for Variational<'_, NB, NV> {
    fn dim(&self) -> usize {
        2 * self.n
    }
    fn rhs(&mut self, _t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), SimError> {
        let n = self.n;
        let xd: Vec<Dual<f64, 1>> = (0..n).map(|i| Dual { re: x[i], eps: [x[n + i]] }).collect();
        let mut fd = vec![Dual::<f64, 1>::zero(); n];
        flight_rhs(self.model, &mut self.data, self.pd, &xd, &mut fd)?;
        for i in 0..n {
            dx[i] = fd[i].re;
            dx[n + i] = fd[i].eps[0];
        }
        Ok(())
    }
    fn project(&self, x: &mut [f64]) {
        // normalize the motion's quaternions; keep the direction tangent to them
        let nq = self.nq;
        let before = x[..nq].to_vec();
        let mut q = before.clone();
        let _ = normalize_f64(self.model, &mut q);
        x[..nq].copy_from_slice(&q);
    }
}

fn normalize_f64<const NB: usize, const NV: usize>(m: &Model<Dual<f64, 1>, NB, NV>, q: &mut [f64]) -> Result<(), SimError> {
    let mut d: Vec<Dual<f64, 1>> = q.iter().map(|x| Dual::constant(*x)).collect();
    m.normalize(&mut d)?;
    for (o, x) in q.iter_mut().zip(d) {
        *o = x.re;
    }
    Ok(())
}

/// The sensitivity `∂x(T)/∂x(0)` of the flight dynamics (no contacts, zero
/// torque or the PD hold `pd`) over `period` seconds from `(q0, v0)`, by the
/// variational equations with exact jacobian-vector products (dual numbers
/// through ABA), integrated by Dormand-Prince at `rtol`. For a periodic
/// motion of that period this is the monodromy matrix. Same tangent
/// coordinates as [`monodromy_fd`].
pub fn monodromy_variational<const NB: usize, const NV: usize>(
    model: &Model<f64, NB, NV>,
    pd: Option<&PdHold>,
    q0: &[f64],
    v0: &[f64],
    period: f64,
    rtol: f64,
) -> Result<DMatrix<f64>, SimError> {
    let (nq, nv) = (model.nq(), model.nv());
    check_len("q", q0.len(), nq)?;
    check_len("v", v0.len(), nv)?;
    check_finite("q", q0)?;
    check_finite("v", v0)?;
    super::error::check_time("period", period)?;
    let md: Model<Dual<f64, 1>, NB, NV> = model.cast();
    let n = nq + nv;
    let mut ode = Variational { model: &md, data: Box::default(), pd, n, nq };
    let ctl = StepControl { rtol, atol: rtol * 1e-2, h_min: 1e-14, h_max: period / 4.0 };
    let mut phi = DMatrix::zeros(2 * nv, 2 * nv);
    let mut qn0 = q0.to_vec();
    model.normalize(&mut qn0)?;
    for j in 0..2 * nv {
        // the embedding direction of tangent direction j: δq = G(q) e_j
        let mut x = vec![0.0; 2 * n];
        x[..nq].copy_from_slice(&qn0);
        x[nq..n].copy_from_slice(v0);
        let mut e = vec![0.0; nv];
        if j < nv {
            e[j] = 1.0;
            let mut dq = vec![0.0; nq];
            configuration_rate(model, &qn0, &qn0, &e, &mut dq);
            x[n..n + nq].copy_from_slice(&dq);
        } else {
            x[n + nq + (j - nv)] = 1.0;
        }
        integrate_ode(&mut ode, Integrator::DormandPrince, 0.0, period, &mut x, period / 100.0, &ctl)?;
        let col = embedding_to_tangent(model, &x[..nq], &x[n..n + nq]);
        for i in 0..nv {
            phi[(i, j)] = col[i];
            phi[(nv + i, j)] = x[n + nq + i];
        }
    }
    Ok(phi)
}

/// Map a perturbation `δq` of the embedding coordinates at `q` to tangent
/// coordinates (the inverse of `configuration_rate` on its range): a
/// free-flyer's `[Rᵀ δp; 2 vec(q̄ ⊗ δq)]`, other joints unchanged.
fn embedding_to_tangent<const NB: usize, const NV: usize>(model: &Model<f64, NB, NV>, q: &[f64], dq: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; model.nv()];
    for b in model.bodies.iter() {
        let (iq, iv) = (b.idx_q, b.idx_v);
        let quat_part = |qq: &[f64], d: &[f64], o: &mut [f64]| {
            let (x, y, z, w) = (qq[0], qq[1], qq[2], qq[3]);
            let (dx, dy, dz, dw) = (d[0], d[1], d[2], d[3]);
            // 2 vec(conj(q) ⊗ δq)
            o[0] = 2.0 * (w * dx - x * dw - y * dz + z * dy);
            o[1] = 2.0 * (w * dy - y * dw - z * dx + x * dz);
            o[2] = 2.0 * (w * dz - z * dw - x * dy + y * dx);
        };
        match b.joint {
            Joint::FreeFlyer => {
                let r = strider_firmware::spatial::Mat3::from_quaternion(q[iq + 3], q[iq + 4], q[iq + 5], q[iq + 6]);
                let p = r.tr_mul_vec(strider_firmware::spatial::Vec3::new(dq[iq], dq[iq + 1], dq[iq + 2]));
                out[iv] = p.x;
                out[iv + 1] = p.y;
                out[iv + 2] = p.z;
                quat_part(&q[iq + 3..iq + 7], &dq[iq + 3..iq + 7], &mut out[iv + 3..iv + 6]);
            }
            Joint::Spherical => quat_part(&q[iq..iq + 4], &dq[iq..iq + 4], &mut out[iv..iv + 3]),
            _ => out[iv..iv + b.nv()].copy_from_slice(&dq[iq..iq + b.nv()]),
        }
    }
    out
}

impl<const NB: usize, const NV: usize> super::Simulator<NB, NV> {
    /// The step budget of a run over `horizon` seconds: 10 × the steps of
    /// `dt` it needs plus 100 for events (a gait has a few per foot per
    /// cycle). It bounds runs on sliding feet, where the general contact path
    /// takes many short adaptive steps (a stability-weighted trot's replay ran
    /// for minutes).
    pub fn step_budget(&self, horizon: f64) -> usize {
        let dt = self.config().dt.max(1e-9);
        10 * (horizon / dt).ceil().clamp(0.0, 1e9) as usize + 100
    }

    /// The cycle map of the hybrid simulator: from `(q, v)` at time `t0`, the
    /// state after `period` seconds (events and impacts included), or
    /// [`SimError::StepBudget`] past [`Self::step_budget`] steps. The
    /// simulator's state is replaced.
    pub fn cycle_map(&mut self, q: &[f64], v: &[f64], t0: f64, period: f64) -> CycleResult {
        super::error::check_time("period", period)?;
        self.set_state(t0, q, v)?;
        let mut budget = (self.step_budget(period), 0);
        self.step_to(t0 + period, 0.0, &mut budget)?;
        Ok((self.q().to_vec(), self.v().to_vec()))
    }

    /// Step to `t_end` (done within `slack` seconds of it) against a step
    /// budget `(limit, steps taken so far)` shared by the calls of one run:
    /// [`SimError::StepBudget`] past it.
    pub fn step_to(&mut self, t_end: f64, slack: f64, budget: &mut (usize, usize)) -> Result<(), SimError> {
        while self.time() < t_end - slack {
            self.step(t_end)?;
            budget.1 += 1;
            if budget.1 > budget.0 {
                return Err(SimError::StepBudget { t: self.time(), t_end, steps: budget.0 });
            }
        }
        Ok(())
    }
}

//! Coordinate partitioning (Sect. 2.4, eq. 12-13): the contact-constrained
//! dynamics as an ODE in the independent states only.
//!
//! With the legs in [`Stance`] held at their contact points `p_c` (world, m),
//! the position vector splits into independent states `q₁ = Z q` (everything
//! but the stance legs' joints) and dependent states `q₂ = i(p_h(q₁), p_c)`
//! (the stance legs' joints, from [`LegChain::inverse`]). The velocity
//! constraint `J_c,1 q̇₁ + J_c,2 q̇₂ = 0` gives `q̇₂ = −J_c,2⁻¹ J_c,1 q̇₁`
//! (eq. 12), and the reduced dynamics are the `Z` rows of the constrained
//! accelerations (eq. 13): `q̈₁ = Z M⁻¹ (B u − C − G + J_cᵀ f_c)`, evaluated
//! here by the recursive algorithms of [`crate::dynamics::constrained_dynamics`]
//! without forming the reduced matrices, as the paper does after [21].
//!
//! The ODE has `nq − 3 n_stance` position and `nv − 3 n_stance` velocity
//! states: for the quadruped in an amble (always two feet down) 12 + 12 = 24
//! instead of 18 + 18 = 36. It is exact, not an approximation; it holds while
//! every stance foot stays inside its leg's reach ([`Partition::reach`]).
#![allow(clippy::indexing_slicing)] // indices from LegChain::from_model on the same model; lengths checked at entry

use super::leg_ik::{IkError, LegChain};
use crate::dynamics::jacobian::{compute_joint_jacobians, frame_jacobian, ReferenceFrame};
use crate::dynamics::{constrained_dynamics, forward_kinematics, Contact, ContactData, ContactKind};
use crate::model::{Data, Model, ModelError};
use crate::scalar::Real;
use crate::spatial::{Mat3, Vec3};

/// For each leg of a [`Partition`]: `Some(p_c)`, its foot held at `p_c`
/// (world frame, m), or `None`, the leg swings (its joints are independent).
pub type Stance<T, const L: usize> = [Option<Vec3<T>>; L];

/// Why the reduced dynamics could not be evaluated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReducedError {
    /// A stance foot outside its leg's region, or a malformed leg (with which leg).
    Ik {
        /// The leg (index into the partition).
        leg: usize,
        /// What went wrong.
        error: IkError,
    },
    /// An error of the multibody algorithms (sizes, non-finite input, singular).
    Model(ModelError),
    /// `q₁`/`v₁`/`q̈₁` or `q`/`v` of the wrong length for this stance.
    WrongSize,
    /// The stance leg's jacobian `J_c,2` is singular (stretched or folded knee).
    SingularLeg(usize),
}

impl From<ModelError> for ReducedError {
    fn from(e: ModelError) -> Self {
        ReducedError::Model(e)
    }
}

/// The legs that can be dependent states, and the partition they define.
#[derive(Clone, Debug, PartialEq)]
pub struct Partition<T, const L: usize> {
    /// The legs, each found by [`LegChain::from_model`] on the model used here.
    pub legs: [LegChain<T>; L],
}

fn solve3<T: Real>(a: &Mat3<T>, b: Vec3<T>) -> Option<Vec3<T>> {
    let det = a.det();
    let scale = a.amax();
    if !(det.abs() > T::from_f64(1e-12) * scale * scale * scale) {
        return None;
    }
    let (c0, c1, c2) = (a.col(0), a.col(1), a.col(2));
    Some(Vec3::new(
        Mat3::from_cols(b, c1, c2).det() / det,
        Mat3::from_cols(c0, b, c2).det() / det,
        Mat3::from_cols(c0, c1, b).det() / det,
    ))
}

/// `part = Z full`: the entries of `full` whose index is not dependent, in
/// order (`part` has exactly that many entries, checked by the callers).
fn gather<T: Copy>(full: &[T], part: &mut [T], dependent: impl Fn(usize) -> bool) {
    let independent = full.iter().enumerate().filter(|(i, _)| !dependent(*i));
    for (dst, (_, &x)) in part.iter_mut().zip(independent) {
        *dst = x;
    }
}

/// The inverse of [`gather`]: `full = Zᵀ part`, zero at the dependent indices.
fn scatter<T: Real>(part: &[T], full: &mut [T], dependent: impl Fn(usize) -> bool) {
    let mut src = part.iter();
    for (i, x) in full.iter_mut().enumerate() {
        *x = if dependent(i) { T::zero() } else { src.next().copied().unwrap_or_else(T::zero) };
    }
}

impl<T: Real, const L: usize> Partition<T, L> {
    /// A partition over these legs.
    pub fn new(legs: [LegChain<T>; L]) -> Self {
        Partition { legs }
    }

    fn stance_leg_of_q(&self, stance: &Stance<T, L>, i: usize) -> bool {
        self.legs.iter().zip(stance.iter()).any(|(l, s)| s.is_some() && i >= l.idx_q && i < l.idx_q + 3)
    }

    fn stance_leg_of_v(&self, stance: &Stance<T, L>, i: usize) -> bool {
        self.legs.iter().zip(stance.iter()).any(|(l, s)| s.is_some() && i >= l.idx_v && i < l.idx_v + 3)
    }

    /// Sizes `(dim q₁, dim v₁)` of the reduced state under `stance`.
    pub fn reduced_sizes<const NB: usize, const NV: usize>(&self, model: &Model<T, NB, NV>, stance: &Stance<T, L>) -> (usize, usize) {
        let n = stance.iter().filter(|s| s.is_some()).count();
        (model.nq() - 3 * n, model.nv() - 3 * n)
    }

    /// `q₁ = Z q` and `v₁ = Z v`: the independent entries, in model order.
    pub fn restrict<const NB: usize, const NV: usize>(
        &self,
        model: &Model<T, NB, NV>,
        stance: &Stance<T, L>,
        q: &[T],
        v: &[T],
        q1: &mut [T],
        v1: &mut [T],
    ) -> Result<(), ReducedError> {
        model.check_qv(q, v)?;
        let (n1, m1) = self.reduced_sizes(model, stance);
        if q1.len() != n1 || v1.len() != m1 {
            return Err(ReducedError::WrongSize);
        }
        gather(q, q1, |i| self.stance_leg_of_q(stance, i));
        gather(v, v1, |i| self.stance_leg_of_v(stance, i));
        Ok(())
    }

    /// The smallest [`LegChain::reach`] margin of the stance feet at the
    /// configuration left in `data` by the last [`Self::expand`]: the state
    /// monitor of Sect. 2.4 (keep it positive). `None` without stance legs.
    pub fn reach<const NB: usize, const NV: usize>(&self, data: &Data<T, NB, NV>, stance: &Stance<T, L>) -> Option<T> {
        let mut out: Option<T> = None;
        for (leg, s) in self.legs.iter().zip(stance.iter()) {
            if let Some(pc) = s {
                let p = data.o_m_i[leg.parent_body].act_inv_point(*pc);
                let r = leg.reach(p);
                out = Some(out.map_or(r, |o| o.min(r)));
            }
        }
        out
    }

    /// Eq. 12: the full `q` and `v` from the independent `q₁`, `v₁`, with the
    /// stance legs solved by inverse kinematics and their rates from the
    /// velocity constraint. Leaves forward kinematics (with `v`) and the joint
    /// jacobians in `data`.
    #[allow(clippy::too_many_arguments)]
    pub fn expand<const NB: usize, const NV: usize>(
        &self,
        model: &Model<T, NB, NV>,
        data: &mut Data<T, NB, NV>,
        stance: &Stance<T, L>,
        q1: &[T],
        v1: &[T],
        q: &mut [T],
        v: &mut [T],
    ) -> Result<(), ReducedError> {
        self.expand_state(model, data, stance, q1, v1, q, v)?;
        forward_kinematics(model, data, q, Some(v), None)?;
        compute_joint_jacobians(model, data);
        Ok(())
    }

    /// [`Self::expand`] without its last kinematics pass (`data` then holds
    /// the kinematics with the stance rates still zero): for callers that run
    /// their own, as [`Self::reduced_dynamics`] does.
    #[allow(clippy::too_many_arguments)]
    fn expand_state<const NB: usize, const NV: usize>(
        &self,
        model: &Model<T, NB, NV>,
        data: &mut Data<T, NB, NV>,
        stance: &Stance<T, L>,
        q1: &[T],
        v1: &[T],
        q: &mut [T],
        v: &mut [T],
    ) -> Result<(), ReducedError> {
        let (n1, m1) = self.reduced_sizes(model, stance);
        if q1.len() != n1 || v1.len() != m1 || q.len() != model.nq() || v.len() != model.nv() {
            return Err(ReducedError::WrongSize);
        }
        if !q1.iter().chain(v1.iter()).all(|x| x.is_finite()) {
            return Err(ReducedError::Model(ModelError::NotFinite));
        }
        scatter(q1, q, |i| self.stance_leg_of_q(stance, i));
        scatter(v1, v, |i| self.stance_leg_of_v(stance, i));
        // The hips' placements do not depend on the stance legs' own angles.
        forward_kinematics(model, data, q, None, None)?;
        for (li, (leg, s)) in self.legs.iter().zip(stance.iter()).enumerate() {
            if let Some(pc) = s {
                let p = data.o_m_i[leg.parent_body].act_inv_point(*pc);
                let ql = leg.inverse(p).map_err(|error| ReducedError::Ik { leg: li, error })?;
                q[leg.idx_q..leg.idx_q + 3].copy_from_slice(&ql);
            }
        }
        // q̇₂ = −J_c,2⁻¹ J_c,1 q̇₁, with J_c,1 q̇₁ = J v while the stance rates are zero.
        forward_kinematics(model, data, q, Some(v), None)?;
        compute_joint_jacobians(model, data);
        let mut jf = [[T::zero(); NV]; 6];
        let nv = model.nv();
        for (li, (leg, s)) in self.legs.iter().zip(stance.iter()).enumerate() {
            if s.is_none() {
                continue;
            }
            frame_jacobian(model, data, leg.foot_frame, ReferenceFrame::LocalWorldAligned, &mut jf)?;
            let mut b = Vec3::zeros();
            for c in 0..nv {
                b += Vec3::new(jf[0][c], jf[1][c], jf[2][c]).scale(v[c]);
            }
            let c = leg.idx_v;
            let col = |k: usize| Vec3::new(jf[0][c + k], jf[1][c + k], jf[2][c + k]);
            let j2 = Mat3::from_cols(col(0), col(1), col(2));
            let vl = solve3(&j2, -b).ok_or(ReducedError::SingularLeg(li))?;
            v[c..c + 3].copy_from_slice(&vl.to_array());
        }
        Ok(())
    }

    /// Eq. 13: the reduced accelerations `q̈₁ = Z q̈` for independent states
    /// `(q₁, v₁)` and joint forces `tau` (length nv; N·m, N), with the stance
    /// feet held as point contacts. Leaves the full `q`, `v` (eq. 12), the
    /// contact forces `cd.lambda` (N, world axes, three per stance foot in leg
    /// order) and the full `cd.ddq`.
    #[allow(clippy::too_many_arguments)]
    pub fn reduced_dynamics<const NB: usize, const NV: usize, const NC: usize>(
        &self,
        model: &Model<T, NB, NV>,
        data: &mut Data<T, NB, NV>,
        cd: &mut ContactData<T, NC, NV>,
        stance: &Stance<T, L>,
        q1: &[T],
        v1: &[T],
        tau: &[T],
        q: &mut [T],
        v: &mut [T],
        qdd1: &mut [T],
    ) -> Result<(), ReducedError> {
        let (_, m1) = self.reduced_sizes(model, stance);
        if qdd1.len() != m1 {
            return Err(ReducedError::WrongSize);
        }
        // constrained_dynamics redoes the kinematics with the full v.
        self.expand_state(model, data, stance, q1, v1, q, v)?;
        let mut contacts: heapless::Vec<Contact, L> = heapless::Vec::new();
        for (leg, s) in self.legs.iter().zip(stance.iter()) {
            if s.is_some() {
                // Cannot fail: at most L entries.
                let _ = contacts.push(Contact { frame: leg.foot_frame, kind: ContactKind::Point });
            }
        }
        constrained_dynamics(model, data, cd, &contacts, q, v, tau)?;
        gather(&cd.ddq[..model.nv()], qdd1, |i| self.stance_leg_of_v(stance, i));
        Ok(())
    }
}

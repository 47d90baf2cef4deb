//! Analytic inverse kinematics of a leg with a universal hip and a knee: the
//! function `i(p_h, p_c)` of Sect. 2.4 that gives the dependent (contact-leg)
//! joint angles from the hip position and the foot contact position.
//!
//! The leg, as the built-in quadruped has it (and as the paper's Sony model
//! does): a universal hip at `h` in its parent (base) frame, abduction `a`
//! about the parent's x axis, then flexion `f` about the rotated y axis; a
//! knee `k` about y at `(0, 0, −L₁)` in the thigh frame; the foot at
//! `(0, 0, −L₂)` in the shank frame. In the parent frame the foot is at
//!
//! `p = h + Rx(a) Ry(f) ((0, 0, −L₁) + Ry(k) (0, 0, −L₂))`.
//!
//! Abduction puts the foot in the thigh's x-z plane: `a = atan2(d_y, −d_z)`
//! for `d = p − h`. In that plane the two-link chain gives the knee from the
//! law of cosines, its sign from the knee's bend ([`KneeBend`]), and the
//! flexion from the direction of `d`. Of the two abduction branches this is
//! the one with `|a| < π/2`, the foot below the hip in the leg plane, as in
//! walking; a foot above the hip gets the other, equally valid, posture.
//! The solution is defined while the foot
//! is strictly inside the annulus `|L₁ − L₂| < |d| < L₁ + L₂` and off the
//! abduction axis; [`LegChain::reach`] is the margin an optimizer or a
//! monitor keeps positive.

use crate::model::{Joint, Model};
use crate::scalar::Real;
use crate::spatial::{Mat3, Vec3};

/// Which way the knee bends: the sign of the knee angle in the solution.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum KneeBend {
    /// Knee angle ≤ 0 (the quadruped's front legs: elbows pointing backward).
    Negative,
    /// Knee angle ≥ 0 (the quadruped's hind legs: knees pointing forward).
    Positive,
}

/// Why a leg could not be solved or described.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum IkError {
    /// The model's chain is not a universal (x, y) hip, a y knee and a foot
    /// frame straight below the knee on the shank; the text says which part.
    NotALeg(&'static str),
    /// The foot is outside the annulus the leg can reach (too far from or
    /// too close to the hip): outside the region where `i(·)` is defined.
    OutOfReach,
    /// The foot is on the abduction axis (the hip's x axis): the abduction
    /// angle is undefined there.
    OnAbductionAxis,
    /// A non-finite input.
    NonFinite,
}

/// One leg of the model, found and checked by [`LegChain::from_model`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LegChain<T> {
    /// The body of the universal hip joint (the thigh).
    pub hip_body: usize,
    /// The body of the knee joint (the shank).
    pub knee_body: usize,
    /// The body the hip is attached to (the base).
    pub parent_body: usize,
    /// The foot frame.
    pub foot_frame: usize,
    /// The hip joint's position in the parent body frame, m.
    pub hip: Vec3<T>,
    /// Hip to knee, m.
    pub thigh: T,
    /// Knee to foot, m.
    pub shank: T,
    /// Sign of the knee angle.
    pub bend: KneeBend,
    /// Index of the abduction angle in `q` (flexion, knee follow).
    pub idx_q: usize,
    /// Index of the abduction rate in `v` (flexion, knee follow).
    pub idx_v: usize,
}

fn close<T: Real>(a: T, b: f64) -> bool {
    (a - T::from_f64(b)).abs() < T::from_f64(1e-9)
}

fn is_axis<T: Real>(v: Vec3<T>, k: usize) -> bool {
    (0..3).all(|i| close(v.get(i), if i == k { 1.0 } else { 0.0 }))
}

fn is_identity<T: Real>(r: &Mat3<T>) -> bool {
    (*r - Mat3::identity()).amax() < T::from_f64(1e-9)
}

impl<T: Real> LegChain<T> {
    /// Find the leg whose hip is the body named `hip_joint` and whose foot is
    /// the frame named `foot_frame`, and check that it has the shape above.
    pub fn from_model<const NB: usize, const NV: usize>(
        model: &Model<T, NB, NV>,
        hip_joint: &str,
        foot_frame: &str,
        bend: KneeBend,
    ) -> Result<Self, IkError> {
        let hip_body = model.body_index(hip_joint).ok_or(IkError::NotALeg("no such hip joint"))?;
        let hip = model.bodies.get(hip_body).ok_or(IkError::NotALeg("no such hip joint"))?;
        match hip.joint {
            Joint::Universal { axis1, axis2 } if is_axis(axis1, 0) && is_axis(axis2, 1) => {}
            _ => return Err(IkError::NotALeg("hip is not a universal joint about x then y")),
        }
        if !is_identity(&hip.placement.rot) {
            return Err(IkError::NotALeg("hip joint frame is rotated in its parent"));
        }
        let foot = model.frame_index(foot_frame).ok_or(IkError::NotALeg("no such foot frame"))?;
        let frame = model.frames.get(foot).ok_or(IkError::NotALeg("no such foot frame"))?;
        let knee_body = frame.body;
        let knee = model.bodies.get(knee_body).ok_or(IkError::NotALeg("foot frame on no body"))?;
        if knee.parent != hip_body {
            return Err(IkError::NotALeg("foot frame is not on the child of the hip"));
        }
        if !matches!(knee.joint, Joint::RevoluteY) {
            return Err(IkError::NotALeg("knee is not a revolute joint about y"));
        }
        let kp = &knee.placement;
        if !is_identity(&kp.rot) || !close(kp.trans.x, 0.0) || !close(kp.trans.y, 0.0) || !(kp.trans.z < T::zero()) {
            return Err(IkError::NotALeg("knee is not straight below the hip on the thigh"));
        }
        let fp = &frame.placement;
        if !close(fp.trans.x, 0.0) || !close(fp.trans.y, 0.0) || !(fp.trans.z < T::zero()) {
            return Err(IkError::NotALeg("foot is not straight below the knee on the shank"));
        }
        if knee.idx_q != hip.idx_q + 2 || knee.idx_v != hip.idx_v + 2 {
            return Err(IkError::NotALeg("hip and knee coordinates are not contiguous"));
        }
        Ok(LegChain {
            hip_body,
            knee_body,
            parent_body: hip.parent,
            foot_frame: foot,
            hip: hip.placement.trans,
            thigh: -kp.trans.z,
            shank: -fp.trans.z,
            bend,
            idx_q: hip.idx_q,
            idx_v: hip.idx_v,
        })
    }

    /// The foot position in the parent (base) frame for leg angles
    /// `(abduction, flexion, knee)`, rad → m.
    pub fn foot_position(&self, q: [T; 3]) -> Vec3<T> {
        let [a, f, k] = q;
        let (l1, l2) = (self.thigh, self.shank);
        let (sf, cf) = f.sin_cos();
        let (sfk, cfk) = (f + k).sin_cos();
        // In the thigh's x-z plane (after abduction).
        let w = Vec3::new(-(l1 * sf + l2 * sfk), T::zero(), -(l1 * cf + l2 * cfk));
        self.hip + Mat3::rot_x(a).mul_vec(w)
    }

    /// `∂p/∂(a, f, k)`: the 3 × 3 jacobian of [`Self::foot_position`] in the
    /// parent frame (columns: abduction, flexion, knee), m/rad.
    pub fn jacobian(&self, q: [T; 3]) -> Mat3<T> {
        let [a, f, k] = q;
        let (l1, l2) = (self.thigh, self.shank);
        let (sf, cf) = f.sin_cos();
        let (sfk, cfk) = (f + k).sin_cos();
        let rx = Mat3::rot_x(a);
        let w = Vec3::new(-(l1 * sf + l2 * sfk), T::zero(), -(l1 * cf + l2 * cfk));
        // ∂/∂a of Rx(a) w = x̂ × (Rx(a) w).
        let da = Vec3::new(T::one(), T::zero(), T::zero()).cross(rx.mul_vec(w));
        let df = rx.mul_vec(Vec3::new(-(l1 * cf + l2 * cfk), T::zero(), l1 * sf + l2 * sfk));
        let dk = rx.mul_vec(Vec3::new(-l2 * cfk, T::zero(), l2 * sfk));
        Mat3::from_cols(da, df, dk)
    }

    /// The reach margin of a foot position `p` (parent frame, m): positive
    /// inside the region where [`Self::inverse`] is defined, the smaller of
    /// `1 − |d|/(L₁+L₂)` (stretched leg) and `|d|/|L₁−L₂| − 1` (folded leg),
    /// dimensionless. A smooth path constraint `reach ≥ ε` keeps an optimizer
    /// inside the region.
    pub fn reach(&self, p: Vec3<T>) -> T {
        let d = (p - self.hip).norm();
        let outer = T::one() - d / (self.thigh + self.shank);
        let diff = (self.thigh - self.shank).abs();
        if diff > T::zero() {
            outer.min(d / diff - T::one())
        } else {
            outer
        }
    }

    /// The leg angles `(abduction, flexion, knee)` that put the foot at `p`
    /// (parent frame, m), with the knee bent as [`Self::bend`] says.
    pub fn inverse(&self, p: Vec3<T>) -> Result<[T; 3], IkError> {
        if !p.is_finite() {
            return Err(IkError::NonFinite);
        }
        if !(self.reach(p) > T::zero()) {
            return Err(IkError::OutOfReach);
        }
        let d = p - self.hip;
        let r_yz = (d.y * d.y + d.z * d.z).sqrt();
        if !(r_yz > T::from_f64(1e-9) * (self.thigh + self.shank)) {
            return Err(IkError::OnAbductionAxis);
        }
        let a = d.y.atan2(-d.z);
        // In the thigh's x-z plane: w = Rx(a)ᵀ d = (d_x, 0, −r_yz).
        let (wx, wz) = (d.x, -r_yz);
        let (l1, l2) = (self.thigh, self.shank);
        let two = T::from_f64(2.0);
        let c = ((wx * wx + wz * wz - l1 * l1 - l2 * l2) / (two * l1 * l2)).max(-T::one()).min(T::one());
        let k_abs = c.acos();
        let k = match self.bend {
            KneeBend::Negative => -k_abs,
            KneeBend::Positive => k_abs,
        };
        // (−w_x, −w_z) points at angle f + atan2(L₂ sin k, L₁ + L₂ cos k) from −z toward −x.
        let f = (-wx).atan2(-wz) - (l2 * k.sin()).atan2(l1 + l2 * k.cos());
        Ok([a, f, k])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::quadruped;

    fn legs() -> [LegChain<f64>; 4] {
        let m = quadruped::model::<f64>().unwrap();
        let leg = |hip, foot, bend| LegChain::from_model(&m, hip, foot, bend).unwrap();
        [
            leg("FL_HIP", "FL_FOOT", KneeBend::Negative),
            leg("FR_HIP", "FR_FOOT", KneeBend::Negative),
            leg("HL_HIP", "HL_FOOT", KneeBend::Positive),
            leg("HR_HIP", "HR_FOOT", KneeBend::Positive),
        ]
    }

    #[test]
    fn inverse_inverts_the_forward_map_on_a_grid() {
        for leg in legs() {
            let sign = if leg.bend == KneeBend::Negative { -1.0 } else { 1.0 };
            for ia in -3..=3 {
                for iff in -4..=4 {
                    for ik in 1..=5 {
                        let q = [0.15 * ia as f64, 0.3 * iff as f64, sign * 0.45 * ik as f64];
                        let p = leg.foot_position(q);
                        let back = leg.inverse(p).unwrap();
                        // Always a solution: the foot lands where it was.
                        assert!((leg.foot_position(back) - p).amax() < 1e-12, "{q:?} → {back:?}");
                        // The angles themselves come back while the foot is
                        // below the hip in the leg plane (|a| < π/2).
                        let below = leg.thigh * q[1].cos() + leg.shank * (q[1] + q[2]).cos() > 0.0;
                        if below {
                            for i in 0..3 {
                                assert!((back[i] - q[i]).abs() < 1e-9, "{q:?} → {back:?}");
                            }
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn jacobian_matches_central_differences() {
        let leg = legs()[2];
        let q = [0.2, -0.4, 0.9];
        let j = leg.jacobian(q);
        let h = 1e-6;
        for c in 0..3 {
            let (mut qp, mut qm) = (q, q);
            qp[c] += h;
            qm[c] -= h;
            let d = (leg.foot_position(qp) - leg.foot_position(qm)).scale(0.5 / h);
            assert!((d - j.col(c)).amax() < 1e-8);
        }
    }

    #[test]
    fn outside_the_region_is_an_error() {
        let leg = legs()[0];
        let far = leg.hip + Vec3::new(0.0, 0.0, -(leg.thigh + leg.shank) * 1.01);
        assert_eq!(leg.inverse(far), Err(IkError::OutOfReach));
        let on_axis = leg.hip + Vec3::new(0.1, 0.0, 0.0);
        assert_eq!(leg.inverse(on_axis), Err(IkError::OnAbductionAxis));
        assert_eq!(leg.inverse(Vec3::new(f64::NAN, 0.0, 0.0)), Err(IkError::NonFinite));
        assert!(leg.reach(far) < 0.0);
        assert!(leg.reach(leg.foot_position([0.0, 0.2, -1.0])) > 0.0);
    }

    #[test]
    fn a_non_leg_is_refused_with_its_reason() {
        let m = quadruped::model::<f64>().unwrap();
        assert_eq!(
            LegChain::from_model(&m, "FL_KNEE", "FL_FOOT", KneeBend::Negative),
            Err(IkError::NotALeg("hip is not a universal joint about x then y"))
        );
        assert_eq!(
            LegChain::from_model(&m, "FL_HIP", "HR_FOOT", KneeBend::Negative),
            Err(IkError::NotALeg("foot frame is not on the child of the hip"))
        );
    }
}

//! Reduced dynamics (Sect. 2.4 of the paper): the contact legs' joints as
//! dependent states, solved by analytic leg inverse kinematics
//! ([`leg_ik`]), and the contact-constrained DAE as an ODE in the
//! independent states ([`partition`], eq. 12-13).

pub mod leg_ik;
pub mod partition;

pub use leg_ik::{IkError, KneeBend, LegChain};
pub use partition::{Partition, ReducedError, Stance};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::quadruped::{self, NB, NV};
    use crate::dynamics::{kinetic_energy, potential_energy, ContactData};
    use crate::model::{Data, Model};
    use crate::spatial::Vec3;

    type M = Model<f64, NB, NV>;

    fn setup() -> (M, Partition<f64, 4>) {
        let m = quadruped::model::<f64>().unwrap();
        let leg = |hip, foot, bend| LegChain::from_model(&m, hip, foot, bend).unwrap();
        let p = Partition::new([
            leg("FL_HIP", "FL_FOOT", KneeBend::Negative),
            leg("FR_HIP", "FR_FOOT", KneeBend::Negative),
            leg("HL_HIP", "HL_FOOT", KneeBend::Positive),
            leg("HR_HIP", "HR_FOOT", KneeBend::Positive),
        ]);
        (m, p)
    }

    /// An amble-like stance: FL and HR on the ground (a diagonal pair).
    fn two_leg_stance(m: &M, p: &Partition<f64, 4>) -> (Stance<f64, 4>, [f64; 12], [f64; 12]) {
        let standing = quadruped::standing_joint_angles();
        let mut q = [0.0; NV];
        q[2] = quadruped::STANDING_HEIGHT;
        for (i, a) in standing.iter().enumerate() {
            q[6 + i] = *a as f64;
        }
        let mut d = Data::<f64, NB, NV>::new();
        crate::dynamics::forward_kinematics(m, &mut d, &q, None, None).unwrap();
        let foot = |leg: usize| crate::dynamics::frame_placement(m, &d, p.legs[leg].foot_frame).unwrap().trans;
        let stance = [Some(foot(0)), None, None, Some(foot(3))];
        let mut q1 = [0.0; 12];
        let mut v1 = [0.0; 12];
        let v = [0.0; NV];
        p.restrict(m, &stance, &q, &v, &mut q1, &mut v1).unwrap();
        // Lean and sway a little, and move: a generic state of the reduced system.
        q1[0] += 0.01;
        q1[1] -= 0.005;
        q1[3] = 0.05;
        q1[4] = -0.04;
        v1[0] = 0.1;
        v1[1] = -0.05;
        v1[2] = 0.02;
        v1[3] = 0.3;
        v1[4] = -0.2;
        v1[5] = 0.1;
        v1[6] = 0.5;
        v1[11] = -0.4;
        (stance, q1, v1)
    }

    #[test]
    fn sizes_of_the_amble_are_24_states_instead_of_36() {
        let (m, p) = setup();
        let (stance, _, _) = two_leg_stance(&m, &p);
        assert_eq!(p.reduced_sizes(&m, &stance), (12, 12));
        assert_eq!(p.reduced_sizes(&m, &[None; 4]), (18, 18));
    }

    #[test]
    fn expand_keeps_the_stance_feet_fixed_and_still() {
        let (m, p) = setup();
        let (stance, q1, v1) = two_leg_stance(&m, &p);
        let mut d = Data::<f64, NB, NV>::new();
        let (mut q, mut v) = ([0.0; NV], [0.0; NV]);
        p.expand(&m, &mut d, &stance, &q1, &v1, &mut q, &mut v).unwrap();
        for (leg, s) in p.legs.iter().zip(stance.iter()) {
            if let Some(pc) = s {
                let at = crate::dynamics::frame_placement(&m, &d, leg.foot_frame).unwrap().trans;
                assert!((at - *pc).amax() < 1e-12, "foot at {at:?}, held at {pc:?}");
                // The frame's own axes: a still origin has zero linear velocity in any axes.
                let vel = crate::dynamics::frame_velocity(&m, &d, leg.foot_frame).unwrap();
                assert!(vel.lin.amax() < 1e-12, "foot velocity {:?}", vel.lin);
            }
        }
        // Restricting the expansion gives back the independent state.
        let (mut r1, mut s1) = ([0.0; 12], [0.0; 12]);
        p.restrict(&m, &stance, &q, &v, &mut r1, &mut s1).unwrap();
        assert_eq!(r1, q1);
        assert_eq!(s1, v1);
        assert!(p.reach(&d, &stance).unwrap() > 0.0);
    }

    fn rhs(m: &M, p: &Partition<f64, 4>, stance: &Stance<f64, 4>, x: &[f64; 24]) -> [f64; 24] {
        let mut d = Data::<f64, NB, NV>::new();
        let mut cd = ContactData::<f64, 12, NV>::new();
        let (mut q, mut v) = ([0.0; NV], [0.0; NV]);
        let mut a1 = [0.0; 12];
        let tau = [0.0; NV];
        p.reduced_dynamics(m, &mut d, &mut cd, stance, &x[..12], &x[12..], &tau, &mut q, &mut v, &mut a1).unwrap();
        let mut out = [0.0; 24];
        out[..12].copy_from_slice(&x[12..]);
        out[12..].copy_from_slice(&a1);
        out
    }

    fn energy(m: &M, p: &Partition<f64, 4>, stance: &Stance<f64, 4>, x: &[f64; 24]) -> f64 {
        let mut d = Data::<f64, NB, NV>::new();
        let (mut q, mut v) = ([0.0; NV], [0.0; NV]);
        p.expand(m, &mut d, stance, &x[..12], &x[12..], &mut q, &mut v).unwrap();
        kinetic_energy(m, &d, &v) + potential_energy(m, &d)
    }

    /// With no joint torques the held contacts do no work: the reduced ODE
    /// (24 states) must conserve the full robot's energy. A wrong eq. 12 or
    /// 13 (a sign, a missing drift term) breaks this at first order.
    #[test]
    fn the_reduced_ode_conserves_energy() {
        let (m, p) = setup();
        let (stance, q1, v1) = two_leg_stance(&m, &p);
        let mut x = [0.0; 24];
        x[..12].copy_from_slice(&q1);
        x[12..].copy_from_slice(&v1);
        let e0 = energy(&m, &p, &stance, &x);
        let h = 1e-4;
        for _ in 0..1000 {
            let k1 = rhs(&m, &p, &stance, &x);
            let k2 = rhs(&m, &p, &stance, &core::array::from_fn(|i| x[i] + 0.5 * h * k1[i]));
            let k3 = rhs(&m, &p, &stance, &core::array::from_fn(|i| x[i] + 0.5 * h * k2[i]));
            let k4 = rhs(&m, &p, &stance, &core::array::from_fn(|i| x[i] + h * k3[i]));
            for i in 0..24 {
                x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
        let e1 = energy(&m, &p, &stance, &x);
        // 0.1 s of falling on two legs: the base has moved, energy has moved
        // between kinetic and potential, the total has not.
        assert!((x[2] - q1[2]).abs() > 1e-4);
        assert!((e1 - e0).abs() < 1e-9 * e0.abs(), "E {e0} → {e1}");
    }

    /// The dependent accelerations implied by eq. 12 along the reduced flow
    /// (central differences of the expanded velocity) are those of the full
    /// constrained dynamics.
    #[test]
    fn dependent_accelerations_match_the_full_dae() {
        let (m, p) = setup();
        let (stance, q1, v1) = two_leg_stance(&m, &p);
        let mut d = Data::<f64, NB, NV>::new();
        let mut cd = ContactData::<f64, 12, NV>::new();
        let (mut q, mut v) = ([0.0; NV], [0.0; NV]);
        let mut a1 = [0.0; 12];
        let tau: [f64; NV] = core::array::from_fn(|i| if i >= 6 { 0.05 * (i as f64 - 11.0) } else { 0.0 });
        p.reduced_dynamics(&m, &mut d, &mut cd, &stance, &q1, &v1, &tau, &mut q, &mut v, &mut a1).unwrap();
        let ddq = cd.ddq;
        let h = 1e-5;
        let shifted = |s: f64| {
            let q1s: [f64; 12] = core::array::from_fn(|i| q1[i] + s * h * v1[i] + 0.5 * h * h * a1[i]);
            let v1s: [f64; 12] = core::array::from_fn(|i| v1[i] + s * h * a1[i]);
            let mut d = Data::<f64, NB, NV>::new();
            let (mut q, mut v) = ([0.0; NV], [0.0; NV]);
            p.expand(&m, &mut d, &stance, &q1s, &v1s, &mut q, &mut v).unwrap();
            v
        };
        let (vp, vm) = (shifted(1.0), shifted(-1.0));
        for i in 0..NV {
            let fd = (vp[i] - vm[i]) / (2.0 * h);
            assert!((fd - ddq[i]).abs() < 1e-5 * (1.0 + ddq[i].abs()), "dof {i}: {fd} vs {}", ddq[i]);
        }
    }

    #[test]
    fn a_foot_out_of_reach_is_reported_with_its_leg() {
        let (m, p) = setup();
        let (mut stance, q1, v1) = two_leg_stance(&m, &p);
        stance[3] = stance[3].map(|pc| pc + Vec3::new(0.0, 0.0, -0.2));
        let mut d = Data::<f64, NB, NV>::new();
        let (mut q, mut v) = ([0.0; NV], [0.0; NV]);
        assert_eq!(
            p.expand(&m, &mut d, &stance, &q1, &v1, &mut q, &mut v),
            Err(ReducedError::Ik { leg: 3, error: IkError::OutOfReach })
        );
        let mut bad = q1;
        bad[0] = f64::NAN;
        assert!(p.expand(&m, &mut d, &stance, &bad, &v1, &mut q, &mut v).is_err());
        assert_eq!(p.expand(&m, &mut d, &stance, &q1[..11], &v1, &mut q, &mut v), Err(ReducedError::WrongSize));
    }
}

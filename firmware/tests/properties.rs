//! The algorithms checked against each other on random models and states, with
//! every joint type (as Pinocchio's unit tests do).
#![allow(clippy::indexing_slicing, clippy::unwrap_used, clippy::needless_range_loop)]

mod common;

use common::*;
use proptest::prelude::*;
use strider_firmware::dynamics::{
    aba, compute_joint_jacobians, constrained_dynamics, crba, forward_kinematics, frame_drift, frame_jacobian,
    frame_velocity, impulse_dynamics, kinetic_energy, minv, nonlinear_effects, rnea, Contact, ContactData, ContactKind,
    ReferenceFrame,
};
use strider_firmware::model::{Data, Model};
use strider_firmware::scalar::{Dual, Real};
use strider_firmware::spatial::{Se3, Vec3};

fn inputs() -> impl Strategy<Value = (Vec<BodySpec>, Vec<f64>)> {
    (prop::collection::vec(body_spec(), 1..NB), prop::collection::vec(-1.0f64..1.0, 24))
}

fn close(a: &[f64], b: &[f64], tol: f64) -> Result<(), TestCaseError> {
    let scale = b.iter().fold(1.0f64, |s, x| s.max(x.abs()));
    for (x, y) in a.iter().zip(b) {
        prop_assert!((x - y).abs() <= tol * scale, "{a:?}\n vs\n{b:?}");
    }
    Ok(())
}

/// Models whose joint-space inertia is well conditioned enough for 1e-8 checks.
fn conditioned(m: &Model<f64, NB, NV>, d: &mut Data<f64, NB, NV>, q: &[f64]) -> bool {
    crba(m, d, q).unwrap();
    let n = m.nv();
    let mut mm = [[0.0; NV]; NV];
    for r in 0..n {
        mm[r][..n].copy_from_slice(&d.m[r][..n]);
    }
    let mut l = mm;
    strider_firmware::dynamics::linalg::cholesky(&mut l, n).is_ok()
        && (0..n).map(|i| l[i][i]).fold(f64::INFINITY, f64::min) > 1e-3
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn aba_inverts_rnea((specs, x) in inputs()) {
        let m = build(&specs);
        let mut d: Box<Data<f64, NB, NV>> = Box::default();
        let q = config(&m, &x);
        prop_assume!(conditioned(&m, &mut d, &q));
        let v = vecn(m.nv(), &x, 3);
        let a = vecn(m.nv(), &x, 7);
        rnea(&m, &mut d, &q, Some(&v), Some(&a)).unwrap();
        let tau = d.tau[..m.nv()].to_vec();
        aba(&m, &mut d, &q, &v, &tau).unwrap();
        close(&d.ddq[..m.nv()], &a, 1e-8)?;
    }

    #[test]
    fn mass_matrix_times_aba_plus_nle_is_tau((specs, x) in inputs()) {
        let m = build(&specs);
        let mut d: Box<Data<f64, NB, NV>> = Box::default();
        let q = config(&m, &x);
        prop_assume!(conditioned(&m, &mut d, &q));
        let n = m.nv();
        let v = vecn(n, &x, 5);
        let tau = vecn(n, &x, 11);
        aba(&m, &mut d, &q, &v, &tau).unwrap();
        let ddq = d.ddq;
        crba(&m, &mut d, &q).unwrap();
        nonlinear_effects(&m, &mut d, &q, &v).unwrap();
        let lhs: Vec<f64> = (0..n).map(|r| (0..n).map(|c| d.m[r][c] * ddq[c]).sum::<f64>() + d.nle[r]).collect();
        close(&lhs, &tau, 1e-9)?;
        // and the mass matrix is symmetric
        for r in 0..n { for c in 0..n { prop_assert!((d.m[r][c] - d.m[c][r]).abs() < 1e-12); } }
    }

    #[test]
    fn minv_times_crba_is_identity((specs, x) in inputs()) {
        let m = build(&specs);
        let mut d: Box<Data<f64, NB, NV>> = Box::default();
        let q = config(&m, &x);
        prop_assume!(conditioned(&m, &mut d, &q));
        let n = m.nv();
        crba(&m, &mut d, &q).unwrap();
        let mm = d.m;
        // a first call at another configuration must leave nothing behind
        let q_other = config(&m, &vecn(24, &x, 5));
        minv(&m, &mut d, &q_other).unwrap();
        minv(&m, &mut d, &q).unwrap();
        for r in 0..n {
            let row: Vec<f64> = (0..n).map(|c| (0..n).map(|k| d.minv[r][k] * mm[k][c]).sum()).collect();
            let want: Vec<f64> = (0..n).map(|c| if c == r { 1.0 } else { 0.0 }).collect();
            close(&row, &want, 1e-8)?;
        }
    }

    /// The drives' armature is the diagonal of `M` and nothing else: with
    /// it removed, CRBA loses exactly that diagonal, RNEA exactly
    /// `armature · q̈`, and the nonlinear effects nothing.
    #[test]
    fn armature_is_the_diagonal_of_the_mass_matrix((specs, x) in inputs()) {
        let m = build(&specs);
        prop_assume!(m.has_armature());
        let mut bare = m.clone();
        for b in 0..bare.nbodies() {
            bare.set_armature(b, &[0.0; 6]).unwrap();
        }
        prop_assert!(!bare.has_armature());
        let arm: Vec<f64> = m.armature().to_vec();
        prop_assert_eq!(arm.len(), m.nv());
        let mut d: Box<Data<f64, NB, NV>> = Box::default();
        let mut e: Box<Data<f64, NB, NV>> = Box::default();
        let q = config(&m, &x);
        let n = m.nv();
        let (v, a) = (vecn(n, &x, 2), vecn(n, &x, 9));
        crba(&m, &mut d, &q).unwrap();
        crba(&bare, &mut e, &q).unwrap();
        for r in 0..n {
            for c in 0..n {
                let want = if r == c { arm[r] } else { 0.0 };
                prop_assert!((d.m[r][c] - e.m[r][c] - want).abs() < 1e-12, "M[{r}][{c}]");
            }
        }
        rnea(&m, &mut d, &q, Some(&v), Some(&a)).unwrap();
        rnea(&bare, &mut e, &q, Some(&v), Some(&a)).unwrap();
        let diff: Vec<f64> = (0..n).map(|r| d.tau[r] - e.tau[r]).collect();
        let want: Vec<f64> = (0..n).map(|r| arm[r] * a[r]).collect();
        close(&diff, &want, 1e-10)?;
        nonlinear_effects(&m, &mut d, &q, &v).unwrap();
        nonlinear_effects(&bare, &mut e, &q, &v).unwrap();
        close(&d.nle[..n], &e.nle[..n], 1e-12)?;
        // and the kinetic energy gains ½ Σ armature·v²
        forward_kinematics(&m, &mut d, &q, Some(&v), None).unwrap();
        let rotor = 0.5 * (0..n).map(|r| arm[r] * v[r] * v[r]).sum::<f64>();
        let (t, t0) = (kinetic_energy(&m, &d, &v), kinetic_energy(&bare, &d, &v));
        prop_assert!((t - t0 - rotor).abs() <= 1e-12 * (1.0 + t), "{t} - {t0} vs {rotor}");
        crba(&m, &mut d, &q).unwrap();
        let vmv = 0.5 * (0..n).map(|r| (0..n).map(|c| v[r] * d.m[r][c] * v[c]).sum::<f64>()).sum::<f64>();
        prop_assert!((t - vmv).abs() <= 1e-9 * (1.0 + t), "{t} vs ½vᵀMv {vmv}");
    }

    #[test]
    fn frame_jacobian_gives_frame_velocity_and_drift_gives_acceleration((specs, x) in inputs()) {
        let mut m = build(&specs);
        let body = m.nbodies() - 1;
        let f = m.add_frame("tip", body, Se3::translation(Vec3::new(0.1, -0.2, 0.3))).unwrap();
        let mut d: Box<Data<f64, NB, NV>> = Box::default();
        let q = config(&m, &x);
        let n = m.nv();
        let v = vecn(n, &x, 2);
        let a = vecn(n, &x, 9);
        forward_kinematics(&m, &mut d, &q, Some(&v), None).unwrap();
        compute_joint_jacobians(&m, &mut d);
        let mut j = [[0.0; NV]; 6];
        frame_jacobian(&m, &d, f, ReferenceFrame::Local, &mut j).unwrap();
        let vf = frame_velocity(&m, &d, f).unwrap().to_array();
        let jv: Vec<f64> = (0..6).map(|r| (0..n).map(|c| j[r][c] * v[c]).sum()).collect();
        close(&jv, &vf, 1e-10)?;
        // local spatial acceleration = J a + drift
        let drift = frame_drift(&m, &d, f, ReferenceFrame::Local).unwrap().to_array();
        forward_kinematics(&m, &mut d, &q, Some(&v), Some(&a)).unwrap();
        let af = {
            let fr = &m.frames[f];
            fr.placement.act_inv_motion(&d.a[fr.body]).to_array()
        };
        let ja: Vec<f64> = (0..6).map(|r| (0..n).map(|c| j[r][c] * a[c]).sum::<f64>() + drift[r]).collect();
        close(&ja, &af, 1e-10)?;
    }

    #[test]
    fn constrained_dynamics_and_impulses_satisfy_their_equations((specs, x) in inputs(), flat in any::<bool>()) {
        let mut m = build(&specs);
        let last = m.nbodies() - 1;
        let kind = if flat { ContactKind::Flat } else { ContactKind::Point };
        let f = m.add_frame("foot", last, Se3::translation(Vec3::new(0.0, 0.1, -0.2))).unwrap();
        let contacts = [Contact { frame: f, kind }];
        let mut d: Box<Data<f64, NB, NV>> = Box::default();
        let mut cd: Box<ContactData<f64, 12, NV>> = Box::default();
        let q = config(&m, &x);
        prop_assume!(conditioned(&m, &mut d, &q));
        let n = m.nv();
        let v = vecn(n, &x, 4);
        let tau = vecn(n, &x, 13);
        // contacts must be independent: skip rank-deficient cases
        prop_assume!(constrained_dynamics(&m, &mut d, &mut cd, &contacts, &q, &v, &tau).is_ok());
        let k = cd.rows;
        prop_assume!(k <= n);
        // well-conditioned contacts only (pivots of the Cholesky factor)
        let piv: Vec<f64> = (0..k).map(|i| cd.delassus[i][i] * cd.delassus[i][i]).collect();
        let (lo, hi) = piv.iter().fold((f64::INFINITY, 0.0f64), |(l, h), &p| (l.min(p), h.max(p)));
        prop_assume!(lo > 1e-6 * hi);
        let ddq = cd.ddq;
        let lam = cd.lambda;
        let (j, drift) = (cd.j, cd.drift);
        crba(&m, &mut d, &q).unwrap();
        nonlinear_effects(&m, &mut d, &q, &v).unwrap();
        let lhs: Vec<f64> = (0..n).map(|r| (0..n).map(|c| d.m[r][c] * ddq[c]).sum::<f64>() + d.nle[r]).collect();
        let rhs: Vec<f64> = (0..n).map(|r| tau[r] + (0..k).map(|i| j[i][r] * lam[i]).sum::<f64>()).collect();
        close(&lhs, &rhs, 1e-7)?;
        let cons: Vec<f64> = (0..k).map(|i| (0..n).map(|c| j[i][c] * ddq[c]).sum::<f64>() + drift[i]).collect();
        close(&cons, &vec![0.0; k], 1e-7)?;
        // impulses: M (v+ - v) = Jᵀ Λ and J v+ = 0: generalized momentum is
        // conserved in every direction that does not move the contact
        impulse_dynamics(&m, &mut d, &mut cd, &contacts, &q, &v).unwrap();
        let vp = cd.v_after;
        let jump: Vec<f64> = (0..n).map(|r| (0..n).map(|c| d.m[r][c] * (vp[c] - v[c])).sum()).collect();
        let jl: Vec<f64> = (0..n).map(|r| (0..k).map(|i| cd.j[i][r] * cd.lambda[i]).sum()).collect();
        close(&jump, &jl, 1e-7)?;
        let jvp: Vec<f64> = (0..k).map(|i| (0..n).map(|c| cd.j[i][c] * vp[c]).sum()).collect();
        close(&jvp, &vec![0.0; k], 1e-8)?;
    }
}

type D1 = Dual<f64, 1>;

/// ABA on dual numbers: the derivative of `ddq` along a direction of `q`
/// (through `integrate`), `v` or `tau` equals a central finite difference.
#[test]
fn dual_number_derivative_of_aba_equals_finite_difference() {
    let mut runner = proptest::test_runner::TestRunner::new(ProptestConfig { cases: 60, ..ProptestConfig::default() });
    runner
        .run(&(inputs(), 0usize..3, 0usize..64), |((specs, x), which, dir)| {
            let m = build(&specs);
            let md: Model<D1, NB, NV> = m.cast();
            let mut d: Box<Data<f64, NB, NV>> = Box::default();
            let mut dd: Box<Data<D1, NB, NV>> = Box::default();
            let n = m.nv();
            let q = config(&m, &x);
            prop_assume!(conditioned(&m, &mut d, &q));
            let v = vecn(n, &x, 6);
            let tau = vecn(n, &x, 1);
            let k = dir % n;
            let eval = |eps: f64| -> Vec<f64> {
                let mut dir_v = vec![0.0; n];
                dir_v[k] = 1.0;
                let (mut qq, mut vv, mut tt) = (q.clone(), v.clone(), tau.clone());
                match which {
                    0 => {
                        let mut o = vec![0.0; m.nq()];
                        m.integrate(&q, &dir_v, eps, &mut o).unwrap();
                        qq = o;
                    }
                    1 => vv[k] += eps,
                    _ => tt[k] += eps,
                }
                let mut d2: Box<Data<f64, NB, NV>> = Box::default();
                aba(&m, &mut d2, &qq, &vv, &tt).unwrap();
                d2.ddq[..n].to_vec()
            };
            // dual evaluation
            let c = |x: &[f64]| -> Vec<D1> { x.iter().map(|&y| D1::constant(y)).collect() };
            let (mut qd, mut vd, mut td) = (c(&q), c(&v), c(&tau));
            match which {
                0 => {
                    let mut dir_v = vec![D1::constant(0.0); n];
                    dir_v[k] = D1::constant(1.0);
                    let mut o = vec![D1::zero(); m.nq()];
                    md.integrate(&qd, &dir_v, D1::variable(0.0, 0), &mut o).unwrap();
                    qd = o;
                }
                1 => vd[k] = D1::variable(v[k], 0),
                _ => td[k] = D1::variable(tau[k], 0),
            }
            aba(&md, &mut dd, &qd, &vd, &td).unwrap();
            let h = 1e-6;
            let (p, mm) = (eval(h), eval(-h));
            let fd: Vec<f64> = p.iter().zip(&mm).map(|(a, b)| (a - b) / (2.0 * h)).collect();
            let ad: Vec<f64> = dd.ddq[..n].iter().map(|z| z.eps[0]).collect();
            let scale = fd.iter().fold(1.0f64, |s, x| s.max(x.abs()));
            for (a, b) in ad.iter().zip(&fd) {
                prop_assert!((a - b).abs() <= 1e-5 * scale, "which {which} dir {k}: {ad:?} vs {fd:?}");
            }
            Ok(())
        })
        .unwrap();
}

/// Model construction errors are values, never panics.
#[test]
fn bad_models_are_errors() {
    use strider_firmware::model::{Joint, ModelError};
    use strider_firmware::spatial::{Inertia, Mat3};
    let good = Inertia::new(1.0, Vec3::zeros(), Mat3::identity().scale(0.1));
    let mut m: Model<f64, 2, 6> = Model::new("m").unwrap();
    assert_eq!(m.add_body("a", Some(0), Joint::RevoluteX, Se3::identity(), good), Err(ModelError::ParentAfterChild));
    let bad = Inertia::new(1.0, Vec3::zeros(), Mat3::diag(Vec3::new(1.0, -1.0, 1.0)));
    assert_eq!(m.add_body("a", None, Joint::RevoluteX, Se3::identity(), bad), Err(ModelError::InertiaNotPositiveDefinite));
    let nan = Inertia::new(f64::NAN, Vec3::zeros(), Mat3::identity());
    assert_eq!(m.add_body("a", None, Joint::RevoluteX, Se3::identity(), nan), Err(ModelError::InertiaNotPositiveDefinite));
    assert_eq!(
        m.add_body("a", None, Joint::Revolute { axis: Vec3::zeros() }, Se3::identity(), good),
        Err(ModelError::BadAxis)
    );
    m.add_body("a", None, Joint::RevoluteX, Se3::identity(), good).unwrap();
    m.add_body("b", Some(0), Joint::RevoluteX, Se3::identity(), good).unwrap();
    assert_eq!(m.add_body("c", Some(1), Joint::RevoluteX, Se3::identity(), good), Err(ModelError::TooManyBodies));
    let mut small: Model<f64, 4, 6> = Model::new("s").unwrap();
    small.add_body("ff", None, Joint::FreeFlyer, Se3::identity(), good).unwrap();
    assert_eq!(small.add_body("x", Some(0), Joint::RevoluteX, Se3::identity(), good), Err(ModelError::TooManyDofs));
    // depth-first order: siblings' subtrees must be contiguous
    let mut t: Model<f64, 4, 6> = Model::new("t").unwrap();
    t.add_body("r", None, Joint::RevoluteX, Se3::identity(), good).unwrap();
    t.add_body("a", Some(0), Joint::RevoluteX, Se3::identity(), good).unwrap();
    t.add_body("b", Some(0), Joint::RevoluteX, Se3::identity(), good).unwrap();
    assert_eq!(t.add_body("c", Some(1), Joint::RevoluteX, Se3::identity(), good), Err(ModelError::NotDepthFirst));
    // armature: finite, not negative, and only on a driven joint
    assert_eq!(t.set_armature(1, &[-1e-4]), Err(ModelError::BadArmature));
    assert_eq!(t.set_armature(1, &[f64::NAN]), Err(ModelError::BadArmature));
    assert_eq!(t.set_armature(9, &[1e-4]), Err(ModelError::NoSuchBody));
    assert_eq!(small.set_armature(0, &[1e-4; 6]), Err(ModelError::BadArmature));
    assert!(!t.has_armature());
    t.set_armature(1, &[1e-4]).unwrap();
    assert!(t.has_armature() && t.armature() == [0.0, 1e-4, 0.0]);
    // wrong input sizes
    let mut d: Data<f64, 4, 6> = Data::new();
    assert_eq!(aba(&t, &mut d, &[0.0; 2], &[0.0; 3], &[0.0; 3]), Err(ModelError::WrongConfigurationSize));
    assert_eq!(rnea(&t, &mut d, &[0.0; 3], Some(&[0.0; 2]), None), Err(ModelError::WrongVelocitySize));
}

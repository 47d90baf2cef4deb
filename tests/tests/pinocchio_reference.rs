//! Every quantity of the Pinocchio reference files, on the models imported from
//! the robots' URDFs, to 1e-9 relative: ABA, RNEA, the mass matrix, nonlinear
//! effects, gravity, CoM and its derivatives, centroidal momentum and its rate,
//! the ZMP, contact jacobian and drift, constrained dynamics and forces,
//! impulses, and `integrate`. And Solo-12 with a rotor inertia on every
//! joint (Pinocchio's `model.armature`), from the project's own Pinocchio
//! file `tests/data/solo12_armature_reference.json`
//! (`scripts/make_armature_reference.py`), with the inverse mass matrix too.
//!
//! Reads `STRIDER_REFERENCE_DIR` (CI sets it to `../shared/reference`); without
//! it the test says it was skipped. With it, a missing or wrong file fails.

use std::path::PathBuf;
use strider_host::robots::urdf::load_urdf;
use strider_host::robots::FloatingBase;
use strider_host::verify::{apply_armature, reference::ReferenceFile, verify};

fn check(robot: &str) {
    let Some(dir) = std::env::var_os("STRIDER_REFERENCE_DIR").map(PathBuf::from) else {
        println!("skipped: STRIDER_REFERENCE_DIR is not set");
        return;
    };
    let model = load_urdf(dir.join("urdf").join(format!("{robot}.urdf")), FloatingBase::FreeFlyer).unwrap();
    let rf = ReferenceFile::load(&dir.join(format!("{robot}_reference.json"))).unwrap();
    let rep = verify(&model, &rf, 1e-9).unwrap();
    for q in &rep.quantities {
        println!("{robot} {:<26} abs {:.3e} rel {:.3e} over {} states", q.quantity, q.max_abs, q.max_rel, q.states);
    }
    // every quantity of the file was compared, over every state
    assert_eq!(rep.quantities.len(), 19, "{rep:#?}");
    for q in &rep.quantities {
        if q.quantity != "total_mass" {
            assert_eq!(q.states % rf.states.len(), 0, "{}", q.quantity);
        }
    }
    assert!(rep.pass, "{rep:#?}");
}

#[test]
fn solo12_matches_pinocchio() {
    check("solo12");
}

#[test]
fn bolt_matches_pinocchio() {
    check("bolt");
}

/// The armature changes ABA, RNEA, the mass matrix and its inverse, the
/// constrained dynamics and the impulses; Strider's agree with Pinocchio's to
/// 1e-9, and without the armature they do not.
#[test]
fn solo12_with_armature_matches_pinocchio() {
    let Some(dir) = std::env::var_os("STRIDER_REFERENCE_DIR").map(PathBuf::from) else {
        println!("skipped: STRIDER_REFERENCE_DIR is not set (the URDF is there)");
        return;
    };
    let mut model = load_urdf(dir.join("urdf").join("solo12.urdf"), FloatingBase::FreeFlyer).unwrap();
    let file = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/solo12_armature_reference.json");
    let rf = ReferenceFile::load(&file).unwrap();
    assert_eq!(rf.model.armature.len(), 18);
    let rigid = verify(&model, &rf, 1e-9).unwrap();
    apply_armature(&mut model, &rf).unwrap();
    assert!(model.has_armature());
    let rep = verify(&model, &rf, 1e-9).unwrap();
    for q in &rep.quantities {
        println!("solo12+armature {:<26} abs {:.3e} rel {:.3e} over {} states", q.quantity, q.max_abs, q.max_rel, q.states);
    }
    assert_eq!(rep.quantities.len(), 20, "{rep:#?}");
    assert!(rep.pass, "{rep:#?}");
    // the rigid model misses exactly the quantities the armature enters
    let failed: Vec<&str> = rigid.quantities.iter().filter(|q| !q.pass).map(|q| q.quantity.as_str()).collect();
    assert_eq!(failed, ["aba", "rnea", "mass_matrix", "contact_ddq", "contact_forces", "impulse_v_after", "impulses", "minv"], "{rigid:#?}");
}

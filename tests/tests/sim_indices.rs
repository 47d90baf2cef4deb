//! The flat-foot indices of `strider simulate`: the FRI (eq. 14) and J_s1
//! (eq. 15) of a simulated trajectory. The built-in planar biped stands on
//! its two flat feet under a PD hold: the feet are held (they do not rotate),
//! so the FRI is the centre of pressure of the ground wrench (the ZMP), and
//! J_s1 is the trapezoidal integral of `|GCoM − FRI|²`. For point feet
//! the FRI is undefined: `None` (null in the JSON).

use strider_firmware::dynamics::ContactKind;
use strider_firmware::spatial::Vec3;
use strider_firmware::stability::js1::js1;
use strider_host::robots::{biped, quadruped};
use strider_host::sim::indices::indices;
use strider_host::sim::{PdHold, SimConfig, Simulator};

#[test]
fn fri_and_js1_of_a_biped_on_flat_feet() {
    let m = biped::biped().unwrap();
    let q = biped::standing_configuration().to_vec();
    let feet = [("left_foot", ContactKind::Flat), ("right_foot", ContactKind::Flat)];
    let mut sim: Simulator<24, 32> = Simulator::new(m.clone(), &feet, SimConfig::rk4(1e-3)).unwrap();
    let w = m.total_mass() * 9.81;
    sim.set_controller(PdHold::new(&m, &q, 0.15 * w, 0.0045 * w));
    sim.set_state(0.0, &q, &vec![0.0; m.nv()]).unwrap();
    let tr = sim.run(0.3, 0.01).unwrap();
    let ix = indices(&m, &tr, &[ContactKind::Flat; 2], 0.0, 1.0);
    assert_eq!(ix.samples.len(), tr.samples.len());
    let mut defined = 0;
    for x in &ix.samples {
        let Some(f) = x.fri else { continue };
        defined += 1;
        // held flat feet do not rotate: the FRI is the centre of pressure
        assert!((f[0] - x.zmp[0]).abs() < 1e-6 && (f[1] - x.zmp[1]).abs() < 1e-6, "t {} FRI {f:?} ZMP {:?}", x.t, x.zmp);
        let d = (x.gcom[0] - f[0]).powi(2) + (x.gcom[1] - f[1]).powi(2);
        assert!((x.js1_integrand.unwrap() - d).abs() < 1e-15);
    }
    assert_eq!(defined, ix.samples.len(), "both feet are on the ground throughout");
    // the running integral is the trapezoid of the firmware's J_s1
    let want = js1(ix.samples.iter().map(|x| {
        let f = x.fri.unwrap();
        (x.t, Vec3::new(x.gcom[0], x.gcom[1], 0.0), Vec3::new(f[0], f[1], 0.0))
    }))
    .unwrap();
    let got = ix.js1.unwrap();
    assert!((got - want).abs() <= 1e-12 * want.abs().max(1e-12), "{got} vs {want}");
    assert_eq!(ix.samples.last().unwrap().js1, Some(got));
    let mut last = 0.0;
    for x in &ix.samples {
        let j = x.js1.unwrap();
        assert!(j >= last, "J_s1 decreased");
        last = j;
    }
    // the JSON of a sample has the fields
    let json = serde_json::to_value(&ix.samples[0]).unwrap();
    assert!(json["fri"].is_array() && json["js1"].is_number() && json["js1_integrand"].is_number(), "{json}");
}

#[test]
fn fri_is_undefined_for_point_feet() {
    let m = quadruped::quadruped().unwrap();
    let q = quadruped::standing_configuration().to_vec();
    let feet: Vec<(&str, ContactKind)> = quadruped::FEET.iter().map(|f| (*f, ContactKind::Point)).collect();
    let mut sim: Simulator<24, 32> = Simulator::new(m.clone(), &feet, SimConfig::rk4(1e-3)).unwrap();
    sim.set_controller(PdHold::new(&m, &q, 2.0, 0.05));
    sim.set_state(0.0, &q, &vec![0.0; m.nv()]).unwrap();
    let tr = sim.run(0.05, 0.01).unwrap();
    let ix = indices(&m, &tr, &[ContactKind::Point; 4], 0.0, 1.0);
    assert!(ix.samples.iter().all(|x| x.fri.is_none() && x.js1_integrand.is_none() && x.js1.is_none()));
    assert!(ix.js1.is_none());
    assert!(ix.samples.iter().all(|x| x.zmp[0].is_finite()), "the ZMP is defined");
    let json = serde_json::to_value(&ix.samples[0]).unwrap();
    assert!(json["fri"].is_null() && json["js1"].is_null(), "{json}");
}

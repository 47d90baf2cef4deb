//! The motor catalogue: the shipped example parses; every bad field is an
//! error that names it.

use strider_host::design::{Catalogue, CatalogueError};

const EXAMPLE: &str = include_str!("../../examples/motors.toml");

#[test]
fn example_parses() {
    let c = Catalogue::from_toml(EXAMPLE, "motors.toml").unwrap();
    assert!(c.motors.len() >= 3 && c.gears.len() >= 3);
    assert_eq!(c.supply.voltage_v, 38.0);
    // the given slope and the derived R / K² agree for the 30 V winding (2643 (rad/s)/(N·m))
    let m = &c.motors[0];
    let derived = m.terminal_resistance_ohm / m.torque_constant_nm_per_a.powi(2);
    assert!((m.slope() - derived).abs() / derived < 1e-3, "{} {derived}", m.slope());
    // n_mV = n_m V_s / V_m
    let w = m.no_load_speed_at(38.0) * 60.0 / std::f64::consts::TAU;
    assert!((w - 9420.0 * 38.0 / 30.0).abs() < 1e-9);
}

fn err(text: &str) -> String {
    Catalogue::from_toml(text, "bad.toml").unwrap_err().to_string()
}

#[test]
fn unknown_and_missing_fields_are_named() {
    let e = err(&EXAMPLE.replacen("rated_power_w = 20.0", "rated_power_w = 20.0\nrated_pwr = 3", 1));
    assert!(e.contains("bad.toml") && e.contains("rated_pwr"), "{e}");
    let e = err(&EXAMPLE.replacen("torque_constant_nm_per_a = 0.0295\n", "", 1));
    assert!(e.contains("torque_constant_nm_per_a"), "{e}");
    let e = err(&EXAMPLE.replacen("voltage_v = 38.0", "voltage_v = \"high\"", 1));
    assert!(e.contains("voltage_v"), "{e}");
    let e = err(&EXAMPLE.replacen("[supply]\nvoltage_v = 38.0", "", 1));
    assert!(e.contains("supply"), "{e}");
}

#[test]
fn out_of_range_values_are_named() {
    let cases = [
        ("terminal_resistance_ohm = 2.3", "terminal_resistance_ohm = -2.3", "motors[0].terminal_resistance_ohm"),
        ("efficiency = 0.81", "efficiency = 1.2", "gears[0].efficiency"),
        ("ratio = 19.0", "ratio = 0.5", "gears[0].ratio"),
        ("rated_voltage_v = 42.0", "rated_voltage_v = 0.0", "motors[1].rated_voltage_v"),
        ("voltage_v = 38.0", "voltage_v = nan", "supply.voltage_v"),
        ("slope_rpm_per_nm = 25240.0", "slope_rpm_per_nm = -1.0", "motors[0].slope_rpm_per_nm"),
    ];
    for (from, to, field) in cases {
        let text = EXAMPLE.replacen(from, to, 1);
        assert_ne!(text, EXAMPLE, "{from}");
        match Catalogue::from_toml(&text, "bad.toml") {
            Err(CatalogueError::Invalid { field: f, .. }) => assert_eq!(f, field),
            other => panic!("{to}: {other:?}"),
        }
    }
    let e = Catalogue::from_toml(&EXAMPLE.replacen("name = \"DC25-20W-42V\"", "name = \"DC25-20W-30V\"", 1), "x").unwrap_err();
    assert!(matches!(e, CatalogueError::DuplicateName { kind: "motors", .. }), "{e}");
    let no_gears: String = EXAMPLE.split("[[gears]]").next().unwrap_or_default().to_string();
    assert!(err(&no_gears).contains("gears"));
}

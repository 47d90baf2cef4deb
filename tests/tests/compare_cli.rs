//! `strider compare` end to end: the shipped energy-optimal demo trot, written
//! by `strider optimize`'s own output step (with its `s_h.json`), beside a
//! second gait folder whose smallest S_H is higher; the table carries each
//! report's numbers, names the gait with the higher min S_H, and the S_H
//! curves are plotted. Bad folders and labels are clear errors.

use std::path::PathBuf;

use strider_host::cli::compare::{run, CompareArgs};
use strider_host::cli::optimize::write_outputs;
use strider_host::demo::{ShippedSolution, TROT_SOLUTION, TROT_TOML};
use strider_host::optimize::output::ShCurve;
use strider_host::optimize::GaitProblem;

fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("strider-compare-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn compare_two_trots() {
    let root = tmp("two");
    let energy = root.join("energy");
    let sh: ShippedSolution = serde_json::from_str(TROT_SOLUTION).unwrap();
    let sol = sh.solution(&GaitProblem::from_toml(TROT_TOML, "trot").unwrap()).unwrap();
    let report = write_outputs(&sol, "energy-optimal trot", &energy).unwrap();

    // s_h.json: the whole cycle (both halves) at the grid points, and its
    // smallest value is the report's min S_H
    let curve: ShCurve = serde_json::from_str(&std::fs::read_to_string(energy.join("s_h.json")).unwrap()).unwrap();
    assert!((curve.period_s - report.period_s).abs() < 1e-12);
    assert_eq!(curve.samples.len(), 2 * (20 + 1), "two halves of 21 grid points");
    let min = curve.samples.iter().filter_map(|s| s.1).fold(f64::INFINITY, f64::min);
    let want = report.min_s_h.unwrap();
    assert!((min - want).abs() < 1e-12, "{min} vs {want}");
    assert!(curve.samples.iter().all(|s| s.0 >= 0.0 && s.0 <= curve.period_s + 1e-12));

    // a second folder: the same trot with every S_H raised by 1e-3 (a
    // stand-in for a stability-weighted one) and a longer period
    let other = root.join("weighted");
    std::fs::create_dir_all(&other).unwrap();
    let mut r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(energy.join("report.json")).unwrap()).unwrap();
    r["min_s_h"] = (want + 1e-3).into();
    r["period_s"] = (report.period_s * 1.25).into();
    r["max_floquet_multiplier"] = 630.0.into();
    std::fs::write(other.join("report.json"), r.to_string()).unwrap();
    let raised = ShCurve {
        period_s: report.period_s * 1.25,
        v_tip_max: curve.v_tip_max,
        samples: curve.samples.iter().map(|&(t, y)| (1.25 * t, y.map(|y| y + 1e-3))).collect(),
    };
    std::fs::write(other.join("s_h.json"), serde_json::to_string(&raised).unwrap()).unwrap();

    let out = root.join("out");
    let code = run(CompareArgs { gaits: vec![energy.clone(), other.clone()], labels: vec!["energy".into(), "weighted".into()], out: out.clone() }).unwrap();
    assert_eq!(code, 0);
    let rows: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("compare.json")).unwrap()).unwrap();
    let rows = rows.as_array().unwrap();
    assert_eq!(rows.len(), 2);
    assert!((rows[0]["speed_mps"].as_f64().unwrap() - report.speed_mps).abs() < 1e-12);
    assert!((rows[0]["stride_m"].as_f64().unwrap() - report.speed_mps * report.period_s).abs() < 1e-12);
    assert!((rows[0]["energy_per_meter"].as_f64().unwrap() - report.energy_per_meter).abs() < 1e-12);
    assert!(rows[0]["max_floquet_multiplier"].is_null());
    assert_eq!(rows[1]["max_floquet_multiplier"].as_f64(), Some(630.0));
    assert!((rows[1]["stride_m"].as_f64().unwrap() - 1.25 * report.speed_mps * report.period_s).abs() < 1e-12);
    let md = std::fs::read_to_string(out.join("compare.md")).unwrap();
    assert!(md.contains("Highest min S_H: weighted"), "{md}");
    assert!(md.contains("| energy | optimal |"), "{md}");
    let svg = out.join("s_h.svg");
    if svg.exists() {
        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(text.contains("energy") && text.contains("weighted"), "both curves in the legend");
    }
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn compare_refuses_bad_folders_and_labels() {
    let root = tmp("bad");
    std::fs::create_dir_all(root.join("a")).unwrap();
    std::fs::create_dir_all(root.join("b")).unwrap();
    let args = |labels: Vec<String>| CompareArgs { gaits: vec![root.join("a"), root.join("b")], labels, out: root.join("out") };
    let e = run(args(vec![])).unwrap_err().to_string();
    assert!(e.contains("report.json"), "{e}");
    let e = run(args(vec!["one".into()])).unwrap_err().to_string();
    assert!(e.contains("--labels") && e.contains("1 labels for 2 gaits"), "{e}");
    std::fs::write(root.join("a/report.json"), r#"{"name": "x", "speed_mps": 0.1}"#).unwrap();
    std::fs::write(root.join("b/report.json"), r#"{"name": "y", "speed_mps": 0.1, "period_s": 0.5, "energy_per_meter": 1.0}"#).unwrap();
    let e = format!("{:#}", run(args(vec![])).unwrap_err());
    assert!(e.contains("period_s"), "{e}");
    assert!(!root.join("out").exists(), "nothing written on an error");
    let _ = std::fs::remove_dir_all(&root);
}

//! `strider design` end to end on two committed optimized gaits of the
//! 70 cm, 18 kg humanoid (`examples/humanoid-walk-20w.toml` at 0.3 and
//! 0.6 m/s, IPOPT, 20 intervals) and one gait marked unsolved: the study
//! reads the folders, leaves out the unsolved one with its reason, refuses
//! the 6 W motor at the gait that needs 20 W, and writes its files.

use std::path::{Path, PathBuf};

use strider_host::cli::design::{run, DesignArgs};
use strider_host::design::{load, Catalogue, GaitLoad, Study};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/design_data").join(name)
}

fn catalogue() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/motors.toml")
}

/// A sweep-like folder: the two committed gaits and a copy of the slow one
/// whose report says the solve was infeasible.
fn sweep_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("strider-design-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    for v in ["0.3000", "0.6000"] {
        let d = dir.join(format!("v{v}"));
        std::fs::create_dir_all(&d).unwrap();
        for f in ["gait.json", "report.json"] {
            std::fs::copy(data(&format!("humanoid-20w-v{v}")).join(f), d.join(f)).unwrap();
        }
    }
    let bad = dir.join("v9.0000");
    std::fs::create_dir_all(&bad).unwrap();
    std::fs::copy(data("humanoid-20w-v0.3000").join("gait.json"), bad.join("gait.json")).unwrap();
    let mut r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(data("humanoid-20w-v0.3000").join("report.json")).unwrap()).unwrap();
    r["status"] = "infeasible".into();
    r["speed_mps"] = 9.0.into();
    r["violated"] = serde_json::json!([["point 3: power limit (eq. 24) of left_knee", 4.5]]);
    std::fs::write(bad.join("report.json"), r.to_string()).unwrap();
    dir
}

#[test]
fn study_of_committed_gaits() {
    let dir = sweep_dir("study");
    let dirs = load::gait_dirs(&dir).unwrap();
    assert_eq!(dirs.len(), 3);
    let gaits: Vec<GaitLoad> = dirs.iter().map(|d| GaitLoad::load(d).unwrap()).collect();
    let cat = Catalogue::load(catalogue()).unwrap();
    let s = Study::run(&cat, &gaits);
    assert_eq!(s.requirements.len(), 2);
    assert_eq!(s.unsolved.len(), 1);
    assert_eq!(s.unsolved[0].status, "infeasible");
    assert!(s.unsolved[0].violated[0].0.contains("power limit"));
    assert_eq!(s.combinations.len(), cat.motors.len() * cat.gears.len());
    // the 0.6 m/s gait is at the optimizer's 20 W limit on some joint
    let fast = &s.requirements[1];
    assert!((fast.speed_mps - 0.6).abs() < 1e-6);
    let p = fast.joints.iter().map(|j| j.3).fold(0.0, f64::max);
    assert!(p > 19.0 && p < 20.0 + 1e-3, "{p}");
    // so no drive with the 6 W motor carries it, and the reason is eq. 24
    for c in s.combinations.iter().filter(|c| c.motor == "DC22-6W-24V") {
        let g = &c.gaits[1];
        assert!(!g.carried);
        assert!(g.joints.iter().flat_map(|j| &j.failures).any(|f| f.contains("eq. 24")), "{:?}", g.joints);
    }
    // every carried gait has all its work points under the line and within the power bound
    for c in &s.combinations {
        for g in c.gaits.iter().filter(|g| g.carried) {
            assert!(g.line_use <= 1.0 + 1e-6 && g.peak_power <= c.drive.max_power * (1.0 + 1e-6));
        }
        assert_eq!(c.fastest_mps, c.gaits.iter().filter(|g| g.carried).map(|g| g.speed_mps).last());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn strider_design_writes_its_report() {
    let dir = sweep_dir("cli");
    let out = dir.join("out");
    let args = |gaits: Vec<PathBuf>, catalogue: PathBuf| DesignArgs { gaits, catalogue, out: out.clone(), json: false };
    let code = run(args(vec![dir.clone(), data("humanoid-20w-v0.3000")], catalogue())).unwrap();
    assert_eq!(code, 0);
    let j: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("design.json")).unwrap()).unwrap();
    assert_eq!(j["requirements"].as_array().unwrap().len(), 3); // the slow gait twice
    assert!(j["choice"].is_array(), "{}", j["choice"]);
    let summary = std::fs::read_to_string(out.join("summary.txt")).unwrap();
    assert!(summary.contains("choice:") && summary.contains("left out 9.000 m/s"), "{summary}");
    // plots when the machine has a font (CI has DejaVu)
    if Path::new("/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf").exists() {
        for f in ["motor-GP26-66.svg", "motor-GP26-66.png", "joint-load.svg"] {
            assert!(out.join(f).is_file(), "{f}");
        }
    }
    // a bad catalogue is an error, not a panic
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[supply]\nvoltage_v = -1\n").unwrap();
    let e = run(args(vec![dir.clone()], bad)).unwrap_err().to_string();
    assert!(e.contains("motors") || e.contains("voltage_v"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

//! `strider compare DIR DIR… --out DIR`: optimized gaits side by side, as in
//! the paper's Fig. 4 (an energy-optimal and a stability-weighted trot): a
//! table of speed, stride, energy per metre, min S_H and the largest Floquet
//! multiplier from each folder's `report.json`, and S_H over the cycle of
//! every gait in one plot from its `s_h.json` (both written by
//! `strider optimize`), over the cycle phase `t / T` so that gaits of
//! different periods overlay.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use clap::Args;
use serde::Serialize;

use crate::optimize::output::{line_chart, ShCurve};

/// Arguments of `strider compare`.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// `strider optimize` output folders (each with `report.json`; `s_h.json`
    /// for the S_H plot), at least two.
    #[arg(required = true, num_args = 2..)]
    pub gaits: Vec<PathBuf>,
    /// A label per gait, comma separated (default: each report's problem name).
    #[arg(long, value_delimiter = ',')]
    pub labels: Vec<String>,
    /// Output directory (created): `compare.json`, `compare.md`, `s_h.svg`/`.png`.
    #[arg(long, default_value = "compare-out")]
    pub out: PathBuf,
}

/// One gait of the comparison.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// Label.
    pub label: String,
    /// The folder it was read from.
    pub dir: String,
    /// The optimizer's status.
    pub status: String,
    /// Average forward speed (m/s).
    pub speed_mps: f64,
    /// Stride: distance per full cycle (m).
    pub stride_m: f64,
    /// Period (s).
    pub period_s: f64,
    /// Joule loss per distance J_e1 (J/m).
    pub energy_per_meter: f64,
    /// Smallest S_H over the cycle (kg·m²/s).
    pub min_s_h: Option<f64>,
    /// Largest Floquet multiplier (modulus), if `--simulate` computed it.
    pub max_floquet_multiplier: Option<f64>,
    /// The same with the motors held at their collocated voltages
    /// (`max_floquet_multiplier_voltage` of the report), if computed.
    pub max_floquet_multiplier_voltage: Option<f64>,
}

fn number(v: &serde_json::Value, key: &str, dir: &Path) -> anyhow::Result<f64> {
    v.get(key).and_then(|x| x.as_f64()).with_context(|| format!("{}: report.json has no number `{key}`", dir.display()))
}

/// Read one folder's report.
pub fn row(dir: &Path, label: Option<&str>) -> anyhow::Result<Row> {
    let path = dir.join("report.json");
    let text = std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let v: serde_json::Value = serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
    let name = v.get("name").and_then(|x| x.as_str()).unwrap_or_default().to_string();
    let period = number(&v, "period_s", dir)?;
    let speed = number(&v, "speed_mps", dir)?;
    Ok(Row {
        label: label.map(String::from).unwrap_or(name),
        dir: dir.display().to_string(),
        status: v.get("status").and_then(|x| x.as_str()).unwrap_or_default().to_string(),
        speed_mps: speed,
        stride_m: speed * period,
        period_s: period,
        energy_per_meter: number(&v, "energy_per_meter", dir)?,
        min_s_h: v.get("min_s_h").and_then(|x| x.as_f64()),
        max_floquet_multiplier: v.get("max_floquet_multiplier").and_then(|x| x.as_f64()),
        max_floquet_multiplier_voltage: v.get("max_floquet_multiplier_voltage").and_then(|x| x.as_f64()),
    })
}

/// The comparison as a Markdown table.
pub fn markdown(rows: &[Row]) -> String {
    let opt = |x: Option<f64>, f: &dyn Fn(f64) -> String| x.map_or("—".to_string(), f);
    let mut s = String::from(
        "| gait | status | speed (m/s) | stride (m) | period (s) | J_e1 (J/m) | min S_H (kg·m²/s) | largest Floquet multiplier (torques) | (motor voltages) |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        s += &format!(
            "| {} | {} | {:.3} | {:.4} | {:.3} | {:.4} | {} | {} | {} |\n",
            r.label,
            r.status,
            r.speed_mps,
            r.stride_m,
            r.period_s,
            r.energy_per_meter,
            opt(r.min_s_h, &|x| format!("{x:.6}")),
            opt(r.max_floquet_multiplier, &|x| format!("{x:.3e}")),
            opt(r.max_floquet_multiplier_voltage, &|x| format!("{x:.3e}")),
        );
    }
    if let Some(best) = rows.iter().filter(|r| r.min_s_h.is_some()).max_by(|a, b| a.min_s_h.partial_cmp(&b.min_s_h).unwrap_or(std::cmp::Ordering::Equal)) {
        s += &format!("\nHighest min S_H: {} (the larger the smallest S_H over the cycle, the more the gait can recover; eq. 16-18).\n", best.label);
    }
    s
}

/// The S_H curve of one folder's `s_h.json` over the cycle phase `t / T`
/// (`None` without the file).
pub fn curve(dir: &Path) -> anyhow::Result<Option<Vec<(f64, f64)>>> {
    let sh = dir.join("s_h.json");
    if !sh.exists() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(&sh).with_context(|| format!("reading {}", sh.display()))?;
    let c: ShCurve = serde_json::from_str(&text).with_context(|| format!("parsing {}", sh.display()))?;
    if !(c.period_s.is_finite() && c.period_s > 0.0) {
        bail!("{}: period_s must be a positive number, not {}", sh.display(), c.period_s);
    }
    Ok(Some(c.samples.iter().filter_map(|&(t, y)| y.filter(|y| y.is_finite()).map(|y| (t / c.period_s, y))).collect()))
}

/// Write the comparison into `out` (created): `compare.json`, `compare.md`
/// and, with curves, `<plot>.svg`/`.png`. Returns the Markdown table.
pub fn write(out: &Path, rows: &[Row], curves: &[(String, Vec<(f64, f64)>)], plot: &str) -> anyhow::Result<String> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    std::fs::write(out.join("compare.json"), serde_json::to_string_pretty(rows)?)?;
    let md = markdown(rows);
    std::fs::write(out.join("compare.md"), &md)?;
    if !curves.is_empty() {
        line_chart(out, plot, "S_H over the cycle (Fig. 4)", "t / T", "S_H (kg·m²/s)", 1.0, curves).map_err(|e| anyhow::anyhow!("writing plots: {e}"))?;
    }
    Ok(md)
}

/// Run `strider compare`.
pub fn run(a: CompareArgs) -> anyhow::Result<i32> {
    if !a.labels.is_empty() && a.labels.len() != a.gaits.len() {
        bail!("--labels: {} labels for {} gaits", a.labels.len(), a.gaits.len());
    }
    let mut rows = Vec::new();
    let mut curves = Vec::new();
    for (k, dir) in a.gaits.iter().enumerate() {
        let r = row(dir, a.labels.get(k).map(String::as_str))?;
        if let Some(c) = curve(dir)? {
            curves.push((r.label.clone(), c));
        }
        rows.push(r);
    }
    let md = write(&a.out, &rows, &curves, "s_h")?;
    print!("{md}");
    println!("wrote {}", a.out.display());
    Ok(0)
}

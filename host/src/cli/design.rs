//! `strider design --gaits DIR[,DIR…] --catalogue motors.toml --out DIR`: the
//! actuator design study (Sect. 6) over optimized gaits; writes `design.json`,
//! `summary.txt` and the plots (`motor-<gear>.svg/.png`, `joint-load.svg/.png`).

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;

use crate::design::{load, Catalogue, GaitLoad, Study};

/// Arguments of `strider design`.
#[derive(Debug, Args)]
pub struct DesignArgs {
    /// Gait folders, comma separated: a `strider optimize` output (with
    /// `gait.json` and `report.json`) or a `strider sweep` output (its sub-folders).
    #[arg(long, value_delimiter = ',', required = true)]
    pub gaits: Vec<PathBuf>,
    /// The motor and gear catalogue (TOML; see `examples/motors.toml`).
    #[arg(long)]
    pub catalogue: PathBuf,
    /// Output directory (created).
    #[arg(long, default_value = "design-out")]
    pub out: PathBuf,
    /// Print the study as JSON on stdout instead of the summary.
    #[arg(long)]
    pub json: bool,
}

/// Run `strider design`. Exit code 0 when some combination carries a gait, 2 when none does.
pub fn run(a: DesignArgs) -> anyhow::Result<i32> {
    let cat = Catalogue::load(&a.catalogue)?;
    let mut gaits = Vec::new();
    for d in &a.gaits {
        for g in load::gait_dirs(d)? {
            gaits.push(GaitLoad::load(&g)?);
        }
    }
    let study = Study::run(&cat, &gaits);
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let json = serde_json::to_string_pretty(&study)?;
    std::fs::write(a.out.join("design.json"), &json)?;
    let summary = study.summary();
    std::fs::write(a.out.join("summary.txt"), &summary)?;
    let files = crate::design::plot::plot(&study, &a.out).map_err(|e| anyhow::anyhow!("writing plots: {e}"))?;
    if a.json {
        println!("{json}");
    } else {
        print!("{summary}");
        for f in files.iter().filter(|f| f.extension().is_some_and(|e| e == "svg")) {
            println!("plot {}", f.display());
        }
        println!("wrote {}", a.out.display());
    }
    Ok(if study.choice.is_some() { 0 } else { 2 })
}

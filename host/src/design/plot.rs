//! The plots of the design study (the paper's Fig. 8): for each gear, motor
//! torque against motor speed, the work points of every solved gait (all
//! joints, |T_m| against |n_r|) and the characteristic line of every motor on
//! the supply voltage, with the power limit `T_m = M_W / (η ω_m)` of eq. 24.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use super::study::Study;
use super::work_point::rpm;
use crate::optimize::output::font_ready;

/// One chart's content: lines `(label, points)` and point clouds `(label, points)`.
struct Chart {
    title: String,
    x_desc: &'static str,
    y_desc: &'static str,
    lines: Vec<(String, Vec<(f64, f64)>)>,
    dashed: Vec<(String, Vec<(f64, f64)>)>,
    clouds: Vec<(String, Vec<(f64, f64)>)>,
    x_max: f64,
    y_max: f64,
}

/// Write the plots into `dir`: `motor-<gear>.svg`/`.png` per gear and
/// `joint-load.svg`/`.png` (|u| against |θ̇| at the joints). Returns the
/// files written; none when the machine has no font for the labels.
pub fn plot(study: &Study, dir: &Path) -> Result<Vec<PathBuf>, Box<dyn std::error::Error>> {
    if !font_ready() {
        return Ok(Vec::new());
    }
    let mut charts: Vec<(String, Chart)> = Vec::new();
    let mut gears: Vec<&str> = Vec::new();
    for c in &study.combinations {
        if !gears.contains(&c.gear.as_str()) {
            gears.push(&c.gear);
        }
    }
    for gear in gears {
        let combos: Vec<_> = study.combinations.iter().filter(|c| c.gear == gear).collect();
        let Some(first) = combos.first() else { continue };
        // the work points do not depend on the motor: take them from the first
        let clouds: Vec<(String, Vec<(f64, f64)>)> = first
            .gaits
            .iter()
            .map(|g| {
                let pts = g
                    .joints
                    .iter()
                    .flat_map(|j| j.points.iter().map(|p| (rpm(p.motor_speed.abs()), 1e3 * p.motor_torque.abs())))
                    .collect();
                (format!("{:.2} km/h", 3.6 * g.speed_mps), pts)
            })
            .collect();
        let x_pts = clouds.iter().flat_map(|c| c.1.iter().map(|p| p.0)).fold(0.0, f64::max);
        let y_pts = clouds.iter().flat_map(|c| c.1.iter().map(|p| p.1)).fold(0.0, f64::max);
        let x_max = combos.iter().map(|c| rpm(c.drive.no_load_speed)).fold(x_pts, f64::max) * 1.05;
        let y_max = (1.6 * y_pts).max(1e-3);
        let lines = combos
            .iter()
            .map(|c| {
                let d = &c.drive;
                let n0 = rpm(d.no_load_speed);
                let stall = 1e3 * d.stall_torque();
                // the line from (0, stall) to (n0, 0), clipped at the chart's top
                let start = if stall > y_max { (n0 * (1.0 - y_max / stall), y_max) } else { (0.0, stall) };
                (format!("{} (n0 {:.0} rpm at {:.0} V)", c.motor, n0, study.supply_v), vec![start, (n0, 0.0)])
            })
            .collect();
        let mut dashed = Vec::new();
        for c in &combos {
            let (p, eta) = (c.drive.max_power, c.drive.efficiency);
            let label = format!("M_W = {p:.0} W");
            if dashed.iter().any(|(l, _): &(String, _)| *l == label) {
                continue;
            }
            // T_m = M_W / (η ω_m) in mN·m over rpm, above the chart's top left out
            let pts: Vec<(f64, f64)> = (1..=200)
                .map(|k| x_max * k as f64 / 200.0)
                .map(|n| (n, 1e3 * p / (eta * n * super::catalogue::RAD_S_PER_RPM)))
                .filter(|(_, t)| *t <= y_max)
                .collect();
            dashed.push((label, pts));
        }
        charts.push((
            format!("motor-{}", file_safe(gear)),
            Chart {
                title: format!("motor work points through {gear} (N = {}, η = {})", first.drive.ratio, first.drive.efficiency),
                x_desc: "motor speed |n_r| (rpm)",
                y_desc: "motor torque |T_m| (mN·m)",
                lines,
                dashed,
                clouds,
                x_max,
                y_max,
            },
        ));
    }
    let clouds: Vec<(String, Vec<(f64, f64)>)> = study
        .combinations
        .first()
        .map(|c| {
            c.gaits
                .iter()
                .map(|g| {
                    let pts = g
                        .joints
                        .iter()
                        .flat_map(|j| j.points.iter().map(|p| (p.joint_speed.abs(), p.joint_torque.abs())))
                        .collect();
                    (format!("{:.2} km/h", 3.6 * g.speed_mps), pts)
                })
                .collect()
        })
        .unwrap_or_default();
    let x_max = clouds.iter().flat_map(|c| c.1.iter().map(|p| p.0)).fold(1e-3, f64::max) * 1.1;
    let y_max = clouds.iter().flat_map(|c| c.1.iter().map(|p| p.1)).fold(1e-3, f64::max) * 1.1;
    charts.push((
        "joint-load".into(),
        Chart {
            title: "required joint torque against joint speed".into(),
            x_desc: "|θ̇| (rad/s)",
            y_desc: "|u| (N·m)",
            lines: Vec::new(),
            dashed: Vec::new(),
            clouds,
            x_max,
            y_max,
        },
    ));
    let mut files = Vec::new();
    for (stem, ch) in &charts {
        let svg = dir.join(format!("{stem}.svg"));
        draw(SVGBackend::new(&svg, (900, 560)).into_drawing_area(), ch)?;
        let png = dir.join(format!("{stem}.png"));
        draw(BitMapBackend::new(&png, (900, 560)).into_drawing_area(), ch)?;
        files.push(svg);
        files.push(png);
    }
    Ok(files)
}

fn file_safe(s: &str) -> String {
    s.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect()
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, ch: &Chart) -> Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let mut c = ChartBuilder::on(&root)
        .caption(&ch.title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..ch.x_max, 0.0..ch.y_max)?;
    c.configure_mesh().x_desc(ch.x_desc).y_desc(ch.y_desc).draw()?;
    for (i, (name, pts)) in ch.lines.iter().enumerate() {
        let col = Palette99::pick(i).to_rgba();
        c.draw_series(LineSeries::new(pts.iter().copied(), col.stroke_width(2)))?
            .label(name.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], col.stroke_width(2)));
    }
    for (name, pts) in &ch.dashed {
        let col = RGBColor(120, 120, 120);
        c.draw_series(DashedLineSeries::new(pts.iter().copied(), 6, 4, col.stroke_width(1)))?
            .label(name.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], col));
    }
    let n = ch.clouds.len().max(1);
    for (i, (name, pts)) in ch.clouds.iter().enumerate() {
        // blue (slow) to red (fast)
        let f = if n > 1 { i as f64 / (n - 1) as f64 } else { 0.0 };
        let col = RGBColor((40.0 + 215.0 * f) as u8, 60, (255.0 - 215.0 * f) as u8);
        c.draw_series(pts.iter().map(|&p| Circle::new(p, 2, col.filled())))?
            .label(name.clone())
            .legend(move |(x, y)| Circle::new((x + 8, y), 3, col.filled()));
    }
    c.configure_series_labels().background_style(WHITE.mix(0.85)).border_style(BLACK).position(SeriesLabelPosition::UpperRight).draw()?;
    root.present()?;
    Ok(())
}

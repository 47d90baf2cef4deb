//! Runs the simulator benchmark's workload (the built-in quadruped standing on
//! four held point feet, PD hold sampled at 1 kHz, fixed-step RK4 at 1 kHz) for
//! `N` simulated seconds in a plain process, for instruction counters and
//! profilers (`valgrind --tool=callgrind`, `perf record`).
//!
//! `cargo run --release -p strider-host --example sim_loop -- [bryant|quaternion] N`

use strider_firmware::dynamics::ContactKind;
use strider_host::robots::quadruped;
use strider_host::sim::{PdHold, SimConfig, Simulator};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let base = args.get(1).map(String::as_str).unwrap_or("bryant");
    let seconds: u32 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1);
    let (m, q) = match base {
        "quaternion" => (quadruped::quadruped_quaternion()?, quadruped::standing_configuration_quaternion().to_vec()),
        "bryant" => (quadruped::quadruped()?, quadruped::standing_configuration().to_vec()),
        other => anyhow::bail!("unknown base {other} (bryant or quaternion)"),
    };
    let feet: Vec<(&str, ContactKind)> = quadruped::FEET.iter().map(|f| (*f, ContactKind::Point)).collect();
    let pd = PdHold::new(&m, &q, 2.0, 0.05);
    let mut sim: Simulator<24, 32> = Simulator::new(m, &feet, SimConfig::rk4(1e-3))?;
    sim.set_controller(pd);
    let v = vec![0.0; sim.model().nv()];
    let t0 = std::time::Instant::now();
    for _ in 0..seconds {
        sim.set_state(0.0, &q, &v)?;
        while sim.time() < 1.0 - 1e-12 {
            sim.step(1.0)?;
        }
    }
    let fz: f64 = sim.contacts().iter().map(|c| c.force[2]).sum();
    println!(
        "{base}: {:.2} ms per simulated second over {seconds} s; total normal force {fz:.6} N, steps {}",
        t0.elapsed().as_secs_f64() * 1e3 / f64::from(seconds.max(1)),
        sim.steps()
    );
    Ok(())
}

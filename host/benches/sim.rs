//! Simulator benchmarks: one simulated second of the built-in quadruped
//! standing on level ground under a PD hold, fixed-step RK4 at 1 kHz (the
//! real-time emulation setting), with the Bryant-angle base of
//! `builtin("quadruped")` and with the quaternion base; and the same second
//! on the emulator's time-stepping plant (rigid contacts with Coulomb
//! friction, four 0.25 ms steps per 1 ms control period, the PD torques
//! computed once per period and held).

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use strider_firmware::dynamics::ContactKind;
use strider_host::robots::{quadruped, RobotModel};
use strider_host::sim::{PdHold, SimConfig, Simulator, TimeStepping, TimeSteppingConfig};

fn standing_sim(m: RobotModel, q: Vec<f64>) -> (Simulator<24, 32>, Vec<f64>) {
    let feet: Vec<(&str, ContactKind)> = quadruped::FEET.iter().map(|f| (*f, ContactKind::Point)).collect();
    let pd = PdHold::new(&m, &q, 2.0, 0.05);
    let mut sim = Simulator::new(m, &feet, SimConfig::rk4(1e-3)).expect("simulator");
    sim.set_controller(pd);
    (sim, q)
}

fn one_second(sim: &mut Simulator<24, 32>, q: &[f64]) -> f64 {
    let v = vec![0.0; sim.model().nv()];
    sim.set_state(0.0, q, &v).expect("state");
    while sim.time() < 1.0 - 1e-12 {
        sim.step(1.0).expect("step");
    }
    sim.contacts().iter().map(|c| c.force[2]).sum()
}

/// On-CPU time of this thread (ns), from `/proc/thread-self/schedstat`: a
/// figure that other processes on a loaded machine do not inflate.
fn cpu_ns() -> Option<u64> {
    std::fs::read_to_string("/proc/thread-self/schedstat").ok()?.split_whitespace().next()?.parse().ok()
}

fn cpu_time_per_second(name: &str, sim: &mut Simulator<24, 32>, q: &[f64]) {
    let n = 20;
    if let (Some(a), _) = (cpu_ns(), one_second(sim, q)) {
        for _ in 0..n {
            black_box(one_second(sim, q));
        }
        if let Some(b) = cpu_ns() {
            println!("{name}: on-CPU time per simulated second {:.2} ms (mean of {n})", (b - a) as f64 / 1e6 / (n as f64 + 1.0));
        }
    }
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("sim");
    g.sample_size(20);
    let (mut sim, q) =
        standing_sim(quadruped::quadruped().expect("model"), quadruped::standing_configuration().to_vec());
    cpu_time_per_second("quadruped_standing_1s_rk4_1khz", &mut sim, &q);
    g.bench_function("quadruped_standing_1s_rk4_1khz", |b| b.iter(|| black_box(one_second(&mut sim, &q))));
    let (mut sim, q) = standing_sim(
        quadruped::quadruped_quaternion().expect("model"),
        quadruped::standing_configuration_quaternion().to_vec(),
    );
    cpu_time_per_second("quadruped_quaternion_standing_1s_rk4_1khz", &mut sim, &q);
    g.bench_function("quadruped_quaternion_standing_1s_rk4_1khz", |b| b.iter(|| black_box(one_second(&mut sim, &q))));
    let mut ts = TimeStepping::<24, 32>::new(
        quadruped::quadruped_quaternion().expect("model"),
        &quadruped::FEET,
        TimeSteppingConfig { dt: 2.5e-4, ..TimeSteppingConfig::default() },
    )
    .expect("time stepping");
    let q = quadruped::standing_configuration_quaternion().to_vec();
    g.bench_function("quadruped_quaternion_standing_1s_time_stepping_4khz", |b| b.iter(|| black_box(stepping_second(&mut ts, &q))));
    g.finish();
}

/// One second on the time-stepping plant under a joint PD hold (kp 2,
/// kd 0.05, as `PdHold` above), sampled at 1 kHz.
fn stepping_second(ts: &mut TimeStepping<24, 32>, q0: &[f64]) -> f64 {
    let nv = ts.model().nv();
    ts.set_state(0.0, q0, &vec![0.0; nv]).expect("state");
    let mut tau = vec![0.0; nv];
    for k in 1..=1000 {
        for j in 6..nv {
            tau[j] = 2.0 * (q0[j + 1] - ts.q()[j + 1]) - 0.05 * ts.v()[j];
        }
        ts.set_torques(&tau).expect("torques");
        ts.step_to(k as f64 * 1e-3).expect("step");
    }
    ts.contacts().iter().map(|c| c.force[2]).sum()
}

criterion_group!(benches, bench);
criterion_main!(benches);

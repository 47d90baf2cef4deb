#!/usr/bin/env bash
# Measures the simulator benchmark's workload (host/examples/sim_loop.rs: the
# built-in quadruped standing on four held point feet, PD hold sampled at
# 1 kHz, fixed-step RK4 at 1 kHz) without the 30-minute release build of the
# whole strider-host crate: a scratch crate outside the workspace compiles the
# simulator's sources (host/src/sim) and the quadruped (host/src/robots/
# quadruped.rs) by #[path], against strider-firmware, with the workspace's
# release profile (debug = 1, codegen-units = 4, lto = "thin") and the
# workspace's Cargo.lock. A minute or two to build.
#
#   scripts/sim-scratch-bench.sh [DIR]     # DIR: where the crate goes (default /tmp/strider-sim-scratch)
#
# Prints the wall time per simulated second (3 runs of 5 s per base) and,
# when valgrind is installed, the instructions per simulated second
# (callgrind, 1 s per base). Set SIM_SCRATCH_BUILD_ONLY=1 to only build.
set -euo pipefail

repo=$(cd "$(dirname "$0")/.." && pwd)
dir=${1:-/tmp/strider-sim-scratch}
mkdir -p "$dir/src/bin"
cp "$repo/Cargo.lock" "$dir/Cargo.lock"

cat > "$dir/Cargo.toml" <<EOF
[package]
name = "sim-scratch"
version = "0.1.0"
edition = "2021"

[workspace]

[dependencies]
strider-firmware = { path = "$repo/firmware", features = ["std"] }
anyhow = "1"
thiserror = "2"
serde = { version = "1", features = ["derive"] }
nalgebra = "0.33"

# the workspace's release profile
[profile.release]
debug = 1
codegen-units = 4
lto = "thin"
EOF

# FloatingBase and ROOT_JOINT, taken from host/src/robots/mod.rs as they are
floating_base() {
  echo '#[derive(Clone, Copy, Debug, PartialEq, Eq)]'
  sed -n '/^pub enum FloatingBase/,/^}/p; /^impl FloatingBase/,/^}/p; /^pub const ROOT_JOINT/p' "$repo/host/src/robots/mod.rs"
}

cat > "$dir/src/lib.rs" <<EOF
//! The simulator and the quadruped of strider-host, compiled by path.
#![allow(dead_code, unused_imports)]
#[path = "$repo/host/src/sim/mod.rs"]
pub mod sim;
pub mod robots {
    //! The few items of strider_host::robots that the quadruped uses.
    use strider_firmware::model::{Data, Joint, Model, ModelError};
    pub const NB: usize = 24;
    pub const NV: usize = 32;
    pub type RobotModel = Model<f64, NB, NV>;
    pub type RobotData = Data<f64, NB, NV>;
$(floating_base)
    #[derive(Debug, thiserror::Error)]
    #[error("{what}: {source:?}")]
    pub struct RobotError { what: String, source: ModelError }
    impl RobotError {
        pub fn model(what: String, source: ModelError) -> Self { RobotError { what, source } }
    }
    pub fn check_inertias(model: &RobotModel) -> Result<(), String> {
        for b in model.bodies.iter() {
            if !b.inertia.is_positive_definite() { return Err(b.name.to_string()); }
        }
        Ok(())
    }
    #[path = "$repo/host/src/robots/quadruped.rs"]
    pub mod quadruped;
}
EOF

sed -e 's/strider_host::/sim_scratch::/' "$repo/host/examples/sim_loop.rs" > "$dir/src/bin/sim_loop.rs"

export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$dir/target}
(cd "$dir" && { cargo build --release --offline -j 1 || cargo build --release -j 1; })
bin=$CARGO_TARGET_DIR/release/sim_loop
[ "${SIM_SCRATCH_BUILD_ONLY:-0}" = 1 ] && { echo "built $bin"; exit 0; }

echo "load: $(cut -d' ' -f1-3 /proc/loadavg)"
for i in 1 2 3; do
  for base in bryant quaternion; do
    "$bin" "$base" 5
  done
done
echo "load: $(cut -d' ' -f1-3 /proc/loadavg)"
if command -v valgrind >/dev/null 2>&1; then
  for base in bryant quaternion; do
    n=$(valgrind --tool=callgrind --dump-instr=no --callgrind-out-file=/dev/null "$bin" "$base" 1 2>&1 |
      sed -n 's/.*Collected : \([0-9]*\).*/\1/p')
    echo "$base: $n instructions per simulated second (callgrind)"
  done
fi

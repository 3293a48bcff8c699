//! The closed loop of `benches/closed_loop.rs` once, without the benchmark
//! harness, for instruction counts:
//!
//! ```sh
//! cargo xtask fmu && cargo build --release -p analysis --example closed_loop_profile
//! valgrind --tool=callgrind target/release/examples/closed_loop_profile 2
//! ```
//!
//! The argument is the simulated time in s (default 2). Prints the number of
//! communication steps, the hip position at the end and the stepping's wall
//! time (a rough figure; the benchmark is `benches/closed_loop.rs`).

use analysis::walking::walking_options;
use cosim::{CoSim, StepStatus};
use plant::WALKING_GAIT_X0;
use std::path::PathBuf;

fn main() {
    let seconds: f64 = std::env::args().nth(1).map_or(2.0, |s| s.parse().expect("simulated time in s"));
    let dir = std::env::var_os("BIPED_FMU_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../target/fmu"));
    let opts = walking_options();
    let mut sim = CoSim::new(&dir.join("biped_plant.fmu"), Some(&dir.join("biped_controller.fmu")), opts)
        .expect("load the FMUs (run `cargo xtask fmu`)");
    sim.initialize(Some(WALKING_GAIT_X0.as_slice())).expect("initialise");
    let n = (seconds / 1e-3).round() as u64;
    let start = std::time::Instant::now();
    for _ in 0..n {
        assert_eq!(sim.step().expect("step"), StepStatus::Ok, "the robot fell at t = {}", sim.time());
    }
    let wall = start.elapsed().as_secs_f64();
    println!("{n} steps, hip_y = {}", sim.plant_real("hip_y").expect("hip_y"));
    println!("stepping: {:.2} ms wall, {:.0}x real time", wall * 1e3, seconds / wall);
}

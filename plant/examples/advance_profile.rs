//! The plant alone along the reference gait (PD control of eq 15) at a 1 ms communication step,
//! as the plant FMU runs it, without a benchmark harness, for instruction counts:
//!
//! ```sh
//! cargo build --release -p plant --example advance_profile
//! valgrind --tool=callgrind target/release/examples/advance_profile 2
//! ```
//!
//! The argument is the simulated time in s (default 2).

#[path = "../benches/reference_gait.rs"]
mod reference_gait;
use reference_gait::{gait, pd};

fn main() {
    let seconds: f64 = std::env::args().nth(1).map_or(2.0, |s| s.parse().expect("simulated time in s"));
    let mut sim = gait();
    let n = (seconds / 1e-3).round() as u64;
    let start = std::time::Instant::now();
    for k in 1..=n {
        // the inputs are held over each communication step, as a master does
        let (tau, d) = pd(0.0, &sim.state.q, &sim.state.qd);
        sim.advance(k as f64 * 1e-3, &mut |_, _, _| (tau, d)).expect("walks");
    }
    let wall = start.elapsed().as_secs_f64();
    println!("{n} communication steps, {} ground collisions, q1 = {}", sim.state.step, sim.state.q[0]);
    println!("{:.2} ms wall, {:.0}x real time", wall * 1e3, seconds / wall);
}

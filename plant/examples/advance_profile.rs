//! The plant alone along the reference gait (PD control of eq 15) at a 1 ms communication step,
//! as the plant FMU runs it, without a benchmark harness, for instruction counts:
//!
//! ```sh
//! cargo build --release -p plant --example advance_profile
//! valgrind --tool=callgrind target/release/examples/advance_profile 2
//! ```
//!
//! The argument is the simulated time in s (default 2).

use plant::hybrid::Biped;
use plant::params::Params;

const FIXED_POINT: [f64; 12] = [3.138164, -1.436360, 0.106832, -3.669784, 0.0, 1.376437, 0.0, -0.955289, 0.998408, 0.127856, 0.0, -0.707675];

fn pd(_t: f64, q: &[f64; 6], qd: &[f64; 6]) -> ([f64; 6], [f64; 6]) {
    let th3 = q[0] + q[1] + q[2];
    let th3d = qd[0] + qd[1] + qd[2];
    let th6 = plant::impact::wrap_pi(q[0] + q[1] + q[3] + q[4] + q[5]);
    let th6d = qd[0] + qd[1] + qd[3] + qd[4] + qd[5];
    let mut tau = [0.0; 6];
    tau[2] = 150.0 * (1.75 - th3) - 100.0 * th3d;
    tau[5] = 80.0 * (0.0 - th6) - 10.0 * th6d;
    (tau, [0.0; 6])
}

fn main() {
    let seconds: f64 = std::env::args().nth(1).map_or(2.0, |s| s.parse().expect("simulated time in s"));
    let (mut q, mut qd) = ([0.0; 6], [0.0; 6]);
    q.copy_from_slice(&FIXED_POINT[..6]);
    qd.copy_from_slice(&FIXED_POINT[6..]);
    let mut sim = Biped::new(Params::reference_gait(), q, qd, 1e-9).expect("valid parameters");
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

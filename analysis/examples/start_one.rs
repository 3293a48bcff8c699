//! Scratch: one start run, the per-step state error (not kept).
use analysis::experiment::{zero_velocity_rear_stance, Setup, BUILTIN_GAINS};

fn main() {
    let a: Vec<f64> = std::env::args().skip(1).map(|v| v.parse().unwrap()).collect();
    let gait = controller::gaits::builtin("upright").unwrap();
    let mut s = Setup::for_gait(BUILTIN_GAINS, &gait, None, 1e-3).unwrap();
    let st = &mut s.hybrid.start;
    (st.push, st.rise, st.hold, st.unload, st.torso, st.cop) = (a[0], a[1], a[2], a[3], a[4], a[5]);
    if a.len() > 6 {
        s.hybrid.c = a[6];
    }
    let (o, run) = s.run(true, &zero_velocity_rear_stance(), &|_t| [0.0; 6], true).unwrap();
    for r in &run.records {
        let d: Vec<String> = (0..12).map(|i| format!("{:+.3}", r.x[i] - s.x_star[i])).collect();
        println!("T {:.3} {}", r.period, d.join(" "));
    }
    println!("{:?} {:?} {:?}", o.steps_to_converge, o.failure, o.start);
}

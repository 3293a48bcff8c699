//! Landings on the multi-contact plant: the walking gait with and without the flat-landing tolerance,
//! and heel-first landings (the swing foot's set point tilted heel down), with their events
//! (`cargo run --release -p plant --example landings`; docs/model.md section 4.5).
use plant::hybrid::*;
use plant::params::Params;
fn main() {
    let fp: [f64; 12] =
        [3.138164, -1.436360, 0.106832, -3.669784, 0.0, 1.376437, 0.0, -0.955289, 0.998408, 0.127856, 0.0, -0.707675];
    for (th6d, lt) in [(0.0, 1e-3), (0.0, 0.0), (0.05, 1e-3), (0.1, 1e-3), (0.15, 1e-3), (-0.1, 1e-3)] {
        let mut p = Params::walking_preset();
        p.landing_tol = lt;
        let q: [f64; 6] = std::array::from_fn(|i| fp[i]);
        let qd: [f64; 6] = std::array::from_fn(|i| fp[6 + i]);
        let mut b = Biped::new(p, q, qd, 1e-9).unwrap();
        let mut pd = move |_t: f64, q: &[f64; 6], qd: &[f64; 6]| {
            let th3 = q[0] + q[1] + q[2];
            let th3d = qd[0] + qd[1] + qd[2];
            let th6 = plant::impact::wrap_pi(q[0] + q[1] + q[3] + q[4] + q[5]);
            let th6v = qd[0] + qd[1] + qd[3] + qd[4] + qd[5];
            let mut tau = [0.0; 6];
            tau[2] = 150.0 * (1.75 - th3) - 100.0 * th3d;
            tau[5] = 80.0 * (th6d - th6) - 10.0 * th6v;
            (tau, [0.0; 6])
        };
        let r = b.advance(6.0, &mut pd);
        println!("th6d {th6d} landing_tol {lt}: {r:?} at {:.4} steps {}", b.state.t, b.state.step);
        for e in b.drain_events().iter().filter(|e| !matches!(e.kind, EventKind::KneeStrike)).take(14) {
            println!("   {:.4} {:?} {}", e.t, e.kind, &e.message[..e.message.len().min(230)]);
        }
    }
}

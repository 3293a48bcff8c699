use plant::hybrid::*;
use plant::params::Params;
use std::f64::consts::PI;

fn zero(_t: f64, _q: &[f64; 6], _qd: &[f64; 6]) -> ([f64; 6], [f64; 6]) {
    ([0.0; 6], [0.0; 6])
}

#[test]
fn scenario_unforced_falls() {
    let q0 = [PI, -1.3, -0.6, -3.68, -0.3, 2.14];
    let mut b = Biped::new(Params::default(), q0, [0.0; 6], 1e-10).unwrap();
    println!("initial phase {} foot {:?} knee {:?} E {}", b.phase(), b.state.foot, b.state.knee, b.energy());
    let e0 = b.energy();
    let mut t = 0.0;
    let mut res = Ok(());
    while t < 5.0 {
        t += 0.01;
        res = b.advance(t, &mut zero);
        let ev = b.drain_events();
        for e in &ev {
            println!("{:.6} {:?} {}", e.t, e.kind, e.message);
        }
        if res.is_err() {
            break;
        }
    }
    println!("result {:?} at t {} E {} (E0 {})", res, b.state.t, b.energy(), e0);
}

fn pd(_t: f64, q: &[f64; 6], qd: &[f64; 6]) -> ([f64; 6], [f64; 6]) {
    let th3 = q[0] + q[1] + q[2];
    let th3d = qd[0] + qd[1] + qd[2];
    let th6 = q[0] + q[1] + q[3] + q[4] + q[5];
    let th6d = qd[0] + qd[1] + qd[3] + qd[4] + qd[5];
    let th6 = plant::impact::wrap_pi(th6);
    let mut tau = [0.0; 6];
    tau[2] = 150.0 * (1.75 - th3) - 100.0 * th3d;
    tau[5] = 80.0 * (0.0 - th6) - 10.0 * th6d;
    (tau, [0.0; 6])
}

#[test]
fn reference_gait_one_step() {
    let x = [3.138164, -1.436360, 0.106832, -3.669784, 0.0, 1.376437, 0.0, -0.955289, 0.998408, 0.127856, 0.0, -0.707675];
    let mut q0 = [0.0; 6];
    let mut qd0 = [0.0; 6];
    q0.copy_from_slice(&x[..6]);
    qd0.copy_from_slice(&x[6..]);
    let mut b = Biped::new(Params::reference_gait(), q0, qd0, 1e-10).unwrap();
    println!("initial phase {} foot {:?} knee {:?} E {}", b.phase(), b.state.foot, b.state.knee, b.energy());
    let mut t = 0.0;
    for _ in 0..5 {
        let start_step = b.state.step;
        while b.state.step == start_step && t < 10.0 {
            t += 0.01;
            let r = b.advance(t, &mut pd);
            for e in b.drain_events() {
                println!("{:.6} {:?} {}", e.t, e.kind, e.message);
            }
            if r.is_err() {
                println!("failed {:?} at {}", r, b.state.t);
                return;
            }
        }
        println!("after collision: q {:?}\n qd {:?}", b.state.q, b.state.qd);
    }
}

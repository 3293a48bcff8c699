//! Bit-exact trace of a few plant runs (the walking gait under PD control at 1 ms communication
//! steps, the same by events, an unforced fall, non-finite inputs): every `f64` is printed as its
//! bit pattern, so two builds give the same output only if their trajectories are bit-identical.
//!
//! ```sh
//! cargo run --release -p plant --example bit_trace > before.txt
//! ```

use plant::hybrid::Biped;
use plant::params::Params;
use plant::WALKING_GAIT_X0;
use std::f64::consts::PI;
use std::fmt::Write;

#[allow(dead_code)]
#[path = "../benches/reference_gait.rs"]
mod reference_gait;
use reference_gait::pd;

fn bits(out: &mut String, b: &Biped) {
    let s = &b.state;
    write!(out, "t {:016x} h {:016x}", s.t.to_bits(), b.step_size_hint().to_bits()).unwrap();
    for v in s.q.iter().chain(s.qd.iter()) {
        write!(out, " {:016x}", v.to_bits()).unwrap();
    }
    writeln!(
        out,
        " {} {:?} step {} toe {:016x} last {:016x} {:?}",
        match (s.contact.stance_code(), s.contact.other_code()) {
            (3, 0) => "Flat".to_string(),
            (2, 0) => "Toe".to_string(),
            (st, o) => format!("contact {st}/{o}"),
        },
        s.knee,
        s.step,
        s.toe_y.to_bits(),
        s.last_event_time.to_bits(),
        s.failure
    )
    .unwrap();
}

fn events(out: &mut String, b: &mut Biped) {
    for e in b.drain_events() {
        writeln!(out, "  event {:016x} {:?} {}", e.t.to_bits(), e.kind, e.message).unwrap();
    }
}

fn gait() -> Biped {
    let mut q = [0.0; 6];
    let mut qd = [0.0; 6];
    q.copy_from_slice(&WALKING_GAIT_X0[..6]);
    qd.copy_from_slice(&WALKING_GAIT_X0[6..]);
    Biped::new(Params::walking_preset(), q, qd, 1e-9).unwrap()
}

fn main() {
    let mut out = String::new();
    // 1. held PD inputs over 1 ms communication steps, as the FMUs run it
    let mut b = gait();
    events(&mut out, &mut b);
    for k in 1..=5000 {
        let (tau, d) = pd(0.0, &b.state.q, &b.state.qd);
        let r = b.advance(k as f64 * 1e-3, &mut |_, _, _| (tau, d));
        events(&mut out, &mut b);
        write!(out, "{k} err {} ", r.is_err()).unwrap();
        bits(&mut out, &b);
    }
    // 2. PD inside the integration, event by event
    let mut b = gait();
    for k in 0..200 {
        let r = b.advance_to_event(4.0, &mut pd);
        events(&mut out, &mut b);
        write!(out, "ev {k} err {} ", r.is_err()).unwrap();
        bits(&mut out, &b);
        if r.is_err() || b.state.t >= 4.0 {
            break;
        }
    }
    // 3. unforced: falls
    let mut b = Biped::new(Params::default(), [PI, -1.3, -0.6, -3.68, -0.3, 2.14], [0.0; 6], 1e-9).unwrap();
    for k in 1..=2000 {
        let r = b.advance(k as f64 * 1e-3, &mut |_, _, _| ([0.0; 6], [0.0; 6]));
        events(&mut out, &mut b);
        write!(out, "fall {k} err {} ", r.is_err()).unwrap();
        bits(&mut out, &b);
        if r.is_err() {
            break;
        }
    }
    // 4. non-finite inputs part way
    let mut b = gait();
    for k in 1..=300 {
        let nan = k > 200;
        let r = b.advance(k as f64 * 1e-3, &mut |t, q, qd| {
            let (mut tau, d) = pd(t, q, qd);
            if nan {
                tau[2] = f64::NAN;
            }
            (tau, d)
        });
        events(&mut out, &mut b);
        write!(out, "nan {k} err {} ", r.is_err()).unwrap();
        bits(&mut out, &b);
    }
    // 5. flat foot, knee extended by a knee torque: knee strikes with the foot flat, heel lifts
    for q4 in [-3.3, -3.5, -3.7] {
        for tau5 in [5.0, 15.0, 40.0] {
            let q0 = [PI, -1.5, 0.0, q4, -0.4, 0.4 - (PI - 1.5 + q4)];
            let Ok(mut b) = Biped::new(Params::default(), q0, [0.0; 6], 1e-9) else { continue };
            let mut input = move |_t: f64, q: &[f64; 6], qd: &[f64; 6]| {
                let mut tau = [0.0; 6];
                tau[1] = 60.0 * (-1.5 - q[1]) - 20.0 * qd[1];
                tau[2] = 100.0 * (0.0 - q[2]) - 20.0 * qd[2];
                tau[3] = 100.0 * (q4 - q[3]) - 20.0 * qd[3];
                tau[4] = tau5;
                (tau, [0.0; 6])
            };
            for k in 0..40 {
                let r = b.advance_to_event(1.5, &mut input);
                events(&mut out, &mut b);
                write!(out, "flat {q4} {tau5} {k} err {} ", r.is_err()).unwrap();
                bits(&mut out, &b);
                if r.is_err() || b.state.t >= 1.5 {
                    break;
                }
            }
        }
    }
    // 6. heel contact under a computed torque through the disturbance channel
    let p = Params::default();
    let m = plant::dynamics::Model::new(&p);
    let mut b =
        Biped::new(p.clone(), [PI - 0.02, -1.5, 0.1, -2.7, -0.3, 1.5], [0.05, 0.0, 0.0, 0.0, 0.0, 0.0], 1e-9).unwrap();
    let mut input = |_t: f64, q: &[f64; 6], qd: &[f64; 6]| {
        let a = [0.5, 0.0, 0.0, 0.0, 0.0, 0.0];
        let mm = m.mass_matrix(q);
        let c = m.coriolis_matrix(q, qd);
        let g = m.gravity_vector(q);
        let mut d = [0.0; 6];
        for i in 0..6 {
            let mut s = g[i];
            for j in 0..6 {
                s += mm[i][j] * a[j] + c[i][j] * qd[j];
            }
            d[i] = s;
        }
        d[1] -= p.k0 - p.km * q[1];
        ([0.0; 6], d)
    };
    for k in 1..=500 {
        let r = b.advance(k as f64 * 1e-3, &mut input);
        events(&mut out, &mut b);
        write!(out, "heel {k} err {} ", r.is_err()).unwrap();
        bits(&mut out, &b);
        if r.is_err() {
            break;
        }
    }
    print!("{out}");
}

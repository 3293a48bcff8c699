//! Instruction counts of one right-hand side: `N` calls in one set at the section 4.2 pose with rates, for valgrind.
//!
//! ```sh
//! cargo build --release -p plant --example rhs_count
//! valgrind --tool=callgrind --callgrind-out-file=/dev/null target/release/examples/rhs_count 3/3 20000
//! valgrind --tool=callgrind --callgrind-out-file=/dev/null target/release/examples/rhs_count 3/3 0
//! ```
//!
//! Instructions per call = (count with `N` - count with 0) / `N`. The first argument is the case:
//! `accel-flat-locked`, `accel-flat`, `accel-toe` (`Model::accel`: the stance foot flat with the
//! knee locked, flat with the knee free, on the toe with the knee free; the constraints known at run
//! time, as the integrator has them; a suffix `-static`: known at compile time), `S/O` (the contact codes of
//! the stance and the other foot, `multicontact::minimal::dynamics`, the knee locked in double
//! support and free in single support; `S/O-free` or `S/O-locked` to choose; a suffix `-into`:
//! `minimal::dynamics_into` into one caller-owned `Dynamics`, as the integrator calls it), `empty`
//! (the loop alone). The second is `N`. Each case's loop is a function of its own, so that the
//! code measured does not depend on the others.

use plant::dynamics::{Constraints, Model};
use plant::multicontact::{minimal, ContactSet, Dynamics};
use plant::params::Params;
use std::f64::consts::PI;
use std::hint::black_box;

/// The section 4.2 pose (both feet flat, the other knee straight).
const POSE: [f64; 6] = [PI, -1.3, -0.6, -2.0 * (PI - 1.3), 0.0, PI - 1.3];
/// Nonzero rates.
const RATES: [f64; 6] = [0.1, -0.2, 0.3, 0.4, -0.5, 0.6];
/// The joint torques (`tau[0]` ignored) and the disturbance.
const TAU: [f64; 6] = [0.0, -18.3, 5.0, 1.0, -2.0, -8.9];
const D: [f64; 6] = [0.0; 6];

#[inline(never)]
fn empty(n: usize) -> f64 {
    let mut acc = 0.0;
    for _ in 0..n {
        acc += black_box(&POSE)[2] + black_box(&RATES)[2] + black_box(&TAU)[2] + black_box(&D)[2];
    }
    acc
}

#[inline(never)]
fn accel(m: &Model, cons: Constraints, n: usize) -> f64 {
    let mut acc = 0.0;
    for _ in 0..n {
        let (q, qd, tau, d) = (black_box(&POSE), black_box(&RATES), black_box(&TAU), black_box(&D));
        acc += m.accel(q, qd, tau, d, black_box(cons)).qdd[2];
    }
    acc
}

/// [`accel`] with the constraints known at compile time.
#[inline(never)]
fn accel_static<const FOOT: bool, const KNEE: bool>(m: &Model, n: usize) -> f64 {
    let mut acc = 0.0;
    for _ in 0..n {
        let (q, qd, tau, d) = (black_box(&POSE), black_box(&RATES), black_box(&TAU), black_box(&D));
        acc += m.accel(q, qd, tau, d, Constraints { foot: FOOT, knee: KNEE }).qdd[2];
    }
    acc
}

#[inline(never)]
fn dynamics(m: &Model, set: ContactSet, knee: bool, n: usize) -> f64 {
    let mut acc = 0.0;
    for _ in 0..n {
        let (q, qd, tau, d) = (black_box(&POSE), black_box(&RATES), black_box(&TAU), black_box(&D));
        acc += minimal::dynamics(m, black_box(set), q, qd, tau, d, black_box(knee)).expect("dynamics").qdd[2];
    }
    acc
}

#[inline(never)]
fn dynamics_into(m: &Model, set: ContactSet, knee: bool, n: usize) -> f64 {
    let mut acc = 0.0;
    let mut out = Dynamics::default();
    for _ in 0..n {
        let (q, qd, tau, d) = (black_box(&POSE), black_box(&RATES), black_box(&TAU), black_box(&D));
        assert!(minimal::dynamics_into(m, black_box(set), q, qd, tau, d, black_box(knee), &mut out));
        acc += black_box(&out).qdd[2];
    }
    acc
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let case = args.get(1).map(String::as_str).unwrap_or("3/3");
    let n: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(20000);
    let m = Model::new(&Params::default());
    let acc = match case {
        "empty" => empty(n),
        "accel-flat-locked" => accel(&m, Constraints { foot: true, knee: true }, n),
        "accel-flat" => accel(&m, Constraints { foot: true, knee: false }, n),
        "accel-toe" => accel(&m, Constraints::NONE, n),
        "accel-flat-locked-static" => accel_static::<true, true>(&m, n),
        "accel-flat-static" => accel_static::<true, false>(&m, n),
        "accel-toe-static" => accel_static::<false, false>(&m, n),
        _ => {
            let (case, into) = match case.strip_suffix("-into") {
                Some(c) => (c, true),
                None => (case, false),
            };
            let (codes, knee) = match case.split_once('-') {
                Some((c, k)) => (c, Some(k == "locked")),
                None => (case, None),
            };
            let (s, o) = codes.split_once('/').expect("case: S/O");
            let set = ContactSet::from_codes(s.parse().expect("stance code"), o.parse().expect("other code"));
            let knee = knee.unwrap_or(set.is_double_support());
            if into {
                dynamics_into(&m, set, knee, n)
            } else {
                dynamics(&m, set, knee, n)
            }
        }
    };
    println!("{case} {n} {acc}");
}

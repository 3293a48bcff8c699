//! The notes' reference gait for the plant's benchmarks and profile example: its fixed point, the
//! PD law of eq 15 with the gait's gains, and a `Biped` at that state (tol 1e-9).

use plant::hybrid::Biped;
use plant::params::Params;

pub const FIXED_POINT: [f64; 12] =
    [3.138164, -1.436360, 0.106832, -3.669784, 0.0, 1.376437, 0.0, -0.955289, 0.998408, 0.127856, 0.0, -0.707675];

pub fn pd(_t: f64, q: &[f64; 6], qd: &[f64; 6]) -> ([f64; 6], [f64; 6]) {
    let th3 = q[0] + q[1] + q[2];
    let th3d = qd[0] + qd[1] + qd[2];
    let th6 = plant::impact::wrap_pi(q[0] + q[1] + q[3] + q[4] + q[5]);
    let th6d = qd[0] + qd[1] + qd[3] + qd[4] + qd[5];
    let mut tau = [0.0; 6];
    tau[2] = 150.0 * (1.75 - th3) - 100.0 * th3d;
    tau[5] = 80.0 * (0.0 - th6) - 10.0 * th6d;
    (tau, [0.0; 6])
}

pub fn gait() -> Biped {
    let mut q = [0.0; 6];
    let mut qd = [0.0; 6];
    q.copy_from_slice(&FIXED_POINT[..6]);
    qd.copy_from_slice(&FIXED_POINT[6..]);
    Biped::new(Params::walking_preset(), q, qd, 1e-9).unwrap()
}

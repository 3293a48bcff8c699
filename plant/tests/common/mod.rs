#![allow(dead_code)]
//! Test helpers: a seeded RNG and an independent implementation of the kinematics.

use plant::params::Params;

pub struct Rng(u64);
impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407) | 1)
    }
    pub fn next_f64(&mut self) -> f64 {
        // xorshift64*
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        (x.wrapping_mul(0x2545F4914F6CDD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn uniform(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.next_f64()
    }
    /// A walking-like configuration (not necessarily above the ground).
    pub fn config(&mut self) -> [f64; 6] {
        [
            self.uniform(2.6, std::f64::consts::PI),
            self.uniform(-2.0, -1.0),
            self.uniform(-0.6, 0.6),
            self.uniform(-4.4, -2.6),
            self.uniform(-1.2, 0.0),
            self.uniform(0.6, 2.4),
        ]
    }
    /// Any configuration.
    pub fn any_config(&mut self) -> [f64; 6] {
        let mut q = [0.0; 6];
        for v in q.iter_mut() {
            *v = self.uniform(-std::f64::consts::PI, std::f64::consts::PI);
        }
        q
    }
    pub fn vel(&mut self, s: f64) -> [f64; 6] {
        let mut q = [0.0; 6];
        for v in q.iter_mut() {
            *v = self.uniform(-s, s);
        }
        q
    }
}

fn e(a: f64) -> [f64; 2] {
    [a.cos(), a.sin()]
}
fn add(a: [f64; 2], s: f64, b: [f64; 2]) -> [f64; 2] {
    [a[0] + s * b[0], a[1] + s * b[1]]
}

/// Independent chain: returns (absolute angles, segment COMs, joint points
/// [stance toe, stance heel, hip, torso top, knee, swing heel, swing toe]).
pub fn chain(p: &Params, q: &[f64; 6]) -> ([f64; 6], [[f64; 2]; 6], [[f64; 2]; 7]) {
    let th1 = q[0];
    let th2 = th1 + q[1];
    let th3 = th2 + q[2];
    let th4 = th2 + q[3];
    let th5 = th4 + q[4];
    let th6 = th5 + q[5];
    let toe = [0.0, 0.0];
    let heel = add(toe, p.l[0], e(th1));
    let hip = add(heel, p.l[1], e(th2));
    let top = add(hip, p.l[2], e(th3));
    let knee = add(hip, p.l[3], e(th4));
    let ankle = add(knee, p.l[4], e(th5));
    let stoe = add(ankle, p.l[5], e(th6));
    let coms = [
        add(toe, p.c[0], e(th1)),
        add(hip, -p.c[1], e(th2)),
        add(hip, p.c[2], e(th3)),
        add(hip, p.c[3], e(th4)),
        add(knee, p.c[4], e(th5)),
        add(ankle, p.c[5], e(th6)),
    ];
    ([th1, th2, th3, th4, th5, th6], coms, [toe, heel, hip, top, knee, ankle, stoe])
}

/// Kinetic energy from finite-difference body velocities of the independent chain.
pub fn kinetic_fd(p: &Params, q: &[f64; 6], qd: &[f64; 6]) -> f64 {
    let h = 1e-6;
    let qp: Vec<f64> = (0..6).map(|i| q[i] + h * qd[i]).collect();
    let qm: Vec<f64> = (0..6).map(|i| q[i] - h * qd[i]).collect();
    let (tp, cp, _) = chain(p, &qp.try_into().unwrap());
    let (tm, cm, _) = chain(p, &qm.try_into().unwrap());
    let mut t = 0.0;
    for k in 0..6 {
        let vy = (cp[k][0] - cm[k][0]) / (2.0 * h);
        let vz = (cp[k][1] - cm[k][1]) / (2.0 * h);
        let w = (tp[k] - tm[k]) / (2.0 * h);
        t += 0.5 * p.m[k] * (vy * vy + vz * vz) + 0.5 * p.inertia[k] * w * w;
    }
    t
}

/// Gravity potential of the independent chain (zero at the stance toe).
pub fn gravity_potential(p: &Params, q: &[f64; 6]) -> f64 {
    let (_, c, _) = chain(p, q);
    let g = [p.g0 * p.phi.sin(), -p.g0 * p.phi.cos()];
    let mut v = 0.0;
    for k in 0..6 {
        v -= p.m[k] * (g[0] * c[k][0] + g[1] * c[k][1]);
    }
    v
}

pub fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / (1.0 + a.abs().max(b.abs()))
}

pub fn max_abs(m: &[[f64; 6]; 6]) -> f64 {
    m.iter().flatten().fold(0.0f64, |a, &v| a.max(v.abs()))
}

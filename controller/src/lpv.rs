//! Quasi-LPV model of the biped for the nonlinear H-infinity controller (paper section 3.1,
//! eq. 22-26).
//!
//! The active joints are `q_a = (q2..q6)`, i.e. plant indices `1..=5`; `q1` (index 0) is the
//! stance foot angle, which is never actuated. The 6-DOF plant ([`plant::dynamics::Model`],
//! `docs/model.md`) is `M q'' + C q' + g = tau' + d + tau_s`, partitioned as
//!
//! ```text
//!     [ M_11  M_1a ] [q1'' ]   [ C_11  C_1a ] [q1' ]   [ g_1 ]   [ d_1        ]
//!     [ M_a1  M_aa ] [qa'' ] + [ C_a1  C_aa ] [qa' ] + [ g_a ] = [ tau_a + d_a ]
//! ```
//!
//! **Ankle spring.** The plant's spring `tau_M = K0 - KM q2` acts on joint 2 (the first active
//! joint) and is a known function of the state, so it is folded into the gravity term:
//! in this module `g_a = g_a^plant - [tau_M, 0, 0, 0, 0]` (and `g_1 = g_1^plant`, the spring does
//! not act on `q1`). The computed torque of eq. 25 therefore also cancels the spring, and the
//! closed loop is exactly eq. 24 on the real plant (tested). [`Partitions::gravity_plant_a`]
//! keeps the spring-free value.
//!
//! **Flat-foot phase** ([`Phase::Flat`], eq. 22-25). The ground holds `q1 = pi`, `q1' = 0` (the
//! plant projects exactly onto these values). All functions of this module **ignore `q[0]` and
//! `qd[0]` in the flat phase and use `q1 = pi`, `q1' = 0`**, so `M_aa`, `C_aa`, `g_a` are functions
//! of `(q_a, q_a')` only, as the paper writes them. The coupling rows `M_a1 q1''`, `C_a1 q1'`
//! vanish because `q1'' = q1' = 0`.
//!
//! **Toe phase** ([`Phase::Toe`], eq. 26). `q1` is free and unactuated (`tau_1 = 0`). Eliminating
//! `q1''` from the first row gives `Mbar qa'' + Cbar qa' + Dbar q1' + gbar = tau_a + dbar` with
//! `Mbar = M_aa - M_a1 M_11^-1 M_1a`, `Cbar = C_aa - M_a1 M_11^-1 C_1a`,
//! `Dbar = C_a1 - M_a1 M_11^-1 C_11`, `gbar = g_a - M_a1 M_11^-1 g_1` (with the spring in `g_a`),
//! `dbar = d_a - M_a1 M_11^-1 d_1`. These depend on the measured `q1`, `q1'`. The coupling
//! `Dbar q1'` is treated as a **known term compensated in the computed torque** (like `gbar`):
//! `tau_a = Mbar (qdd_d + u) + Cbar qd_d + Dbar q1' + gbar`, so the tracking error obeys the same
//! form as eq. 24 with `Mbar`, `Cbar` in place of `M_aa`, `C_aa`; `q1` enters `A` only as a
//! scheduling value (through `Mbar`, `Cbar`).
//!
//! **State and matrices (eq. 23-24).** `x~ = [qa' - qa'_d ; qa - qa_d]` (10), and with the computed
//! torque of eq. 25 (or its toe counterpart) the error obeys exactly
//! `x~' = A x~ + B1 w + B2 u`, `A = [[-M^-1 C, 0], [I, 0]]`, `B1 = B2 = [I; 0]`,
//! `w = M^-1 d` (flat) or `Mbar^-1 dbar` (toe), where `M, C` are `M_aa, C_aa` or `Mbar, Cbar`
//! evaluated at the *actual* state `(q, q')`.
//!
//! **Scheduling (section 4.1).** The controller is scheduled on `rho = (q2~, q3~, q4~)` only, on the
//! box [`RHO_BOX`]. [`a_of_rho`] evaluates `A` at `q_a = q_a^d + (rho, 0, 0)` and `q_a' = q_a'^d`:
//! the errors of `q5`, `q6` and all velocity errors are taken as zero (the paper's Fig. 7: the other
//! states have little influence on `A`). In the toe phase `q1`, `q1'` are taken from the reference
//! vectors' entry 0 (pass the limit cycle's or the measured value there).

use nalgebra::{SMatrix, SVector};
use plant::dynamics::Model;
use std::f64::consts::PI;

pub type Vec5 = SVector<f64, 5>;
pub type Mat5 = SMatrix<f64, 5, 5>;
pub type Vec10 = SVector<f64, 10>;
pub type Mat10 = SMatrix<f64, 10, 10>;
/// `B1 = B2`, 10 x 5.
pub type Mat10x5 = SMatrix<f64, 10, 5>;

/// The paper's scheduling box (section 4.1): `q2~ in [-0.3, 0.3]`, `q3~ in [-0.4, 0.4]`,
/// `q4~ in [-0.8, 0.8]` rad.
pub const RHO_BOX: [[f64; 2]; 3] = [[-0.3, 0.3], [-0.4, 0.4], [-0.8, 0.8]];
/// The paper's rate bounds `|rho'| <= (1.5, 2, 3)` rad/s.
pub const RHO_RATE: [f64; 3] = [1.5, 2.0, 3.0];

/// Sub-phase before the knee strike in which the H-infinity controller runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Foot flat: `q1 = pi`, `q1' = 0` held by the ground (eq. 22-25). Plant phase 1.
    Flat,
    /// Rotation about the toe: `q1` free and unactuated (eq. 26). Plant phase 2.
    Toe,
}

impl Phase {
    /// From the plant's `phase` output read as single support ([`crate::phase`]): 1 -> Flat,
    /// 2 and 5 (double support, the other knee free) -> Toe, anything else (3 and 4, the knee locked,
    /// where the H-infinity controller is not used) -> `None`.
    pub fn from_plant(phase: i32) -> Option<Phase> {
        match crate::phase::single_support_equivalent(phase) {
            1 => Some(Phase::Flat),
            2 => Some(Phase::Toe),
            _ => None,
        }
    }
}

/// Active-joint part `(x[1], .., x[5])` of a 6-vector.
pub fn active(x: &[f64; 6]) -> Vec5 {
    Vec5::from_fn(|i, _| x[i + 1])
}

/// The state as the phase's equations see it: in the flat phase `q1 = pi`, `q1' = 0`.
pub fn phase_state(phase: Phase, q: &[f64; 6], qd: &[f64; 6]) -> ([f64; 6], [f64; 6]) {
    let mut q = *q;
    let mut qd = *qd;
    if phase == Phase::Flat {
        q[0] = PI;
        qd[0] = 0.0;
    }
    (q, qd)
}

/// Partitions of `M`, `C`, `g` (6-DOF) into the toe coordinate `1` and the active joints `a`.
/// Vectors `m_1a` etc. hold the off-diagonal row/column blocks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Partitions {
    pub m11: f64,
    /// Row block `M_1a` (1 x 5), stored as a vector.
    pub m1a: Vec5,
    /// Column block `M_a1` (5 x 1).
    pub ma1: Vec5,
    pub maa: Mat5,
    pub c11: f64,
    /// Row block `C_1a` (1 x 5), stored as a vector.
    pub c1a: Vec5,
    /// Column block `C_a1` (5 x 1).
    pub ca1: Vec5,
    pub caa: Mat5,
    /// `g_1` (no spring acts on `q1`).
    pub g1: f64,
    /// `g_a` **including the ankle spring**: `g_a^plant - [K0 - KM q2, 0, 0, 0, 0]`.
    pub ga: Vec5,
    /// `g_a^plant`, gravity only.
    pub gravity_plant_a: Vec5,
}

impl Partitions {
    /// Partitions at the state `(q, qd)` as given (no phase substitution).
    pub fn new(model: &Model, q: &[f64; 6], qd: &[f64; 6]) -> Partitions {
        let m = model.mass_matrix(q);
        let c = model.coriolis_matrix(q, qd);
        let g = model.gravity_vector(q);
        let gravity_plant_a = Vec5::from_fn(|i, _| g[i + 1]);
        let mut ga = gravity_plant_a;
        ga[0] -= model.spring_torque(q);
        Partitions {
            m11: m[0][0],
            m1a: Vec5::from_fn(|j, _| m[0][j + 1]),
            ma1: Vec5::from_fn(|i, _| m[i + 1][0]),
            maa: Mat5::from_fn(|i, j| m[i + 1][j + 1]),
            c11: c[0][0],
            c1a: Vec5::from_fn(|j, _| c[0][j + 1]),
            ca1: Vec5::from_fn(|i, _| c[i + 1][0]),
            caa: Mat5::from_fn(|i, j| c[i + 1][j + 1]),
            g1: g[0],
            ga,
            gravity_plant_a,
        }
    }

    /// Partitions of the phase: in [`Phase::Flat`] at `q1 = pi`, `q1' = 0`.
    pub fn for_phase(model: &Model, phase: Phase, q: &[f64; 6], qd: &[f64; 6]) -> Partitions {
        let (q, qd) = phase_state(phase, q, qd);
        Partitions::new(model, &q, &qd)
    }

    /// The underactuated reduction of eq. 26.
    pub fn reduced(&self) -> Reduced {
        let k = self.ma1 / self.m11; // M_a1 M_11^-1
        Reduced {
            mbar: self.maa - k * self.m1a.transpose(),
            cbar: self.caa - k * self.c1a.transpose(),
            dbar: self.ca1 - k * self.c11,
            gbar: self.ga - k * self.g1,
            coupling: k,
        }
    }
}

/// Reduced terms of eq. 26 (toe phase).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reduced {
    /// `Mbar = M_aa - M_a1 M_11^-1 M_1a` (symmetric positive definite).
    pub mbar: Mat5,
    /// `Cbar = C_aa - M_a1 M_11^-1 C_1a`.
    pub cbar: Mat5,
    /// `Dbar = C_a1 - M_a1 M_11^-1 C_11` (multiplies `q1'`).
    pub dbar: Vec5,
    /// `gbar = g_a - M_a1 M_11^-1 g_1` (spring included through `g_a`).
    pub gbar: Vec5,
    /// `M_a1 M_11^-1`, maps a disturbance `d_1` on the toe into `dbar = d_a - coupling d_1`.
    pub coupling: Vec5,
}

/// The terms of the phase's active-joint equation `M qa'' + C qa' + h = tau_a (+ disturbance)`:
/// flat `(M_aa, C_aa, g_a)`, toe `(Mbar, Cbar, Dbar q1' + gbar)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActiveDynamics {
    pub m: Mat5,
    pub c: Mat5,
    /// Known terms compensated by the computed torque: `g_a` (flat) or `Dbar q1' + gbar` (toe).
    pub h: Vec5,
}

impl ActiveDynamics {
    pub fn new(model: &Model, phase: Phase, q: &[f64; 6], qd: &[f64; 6]) -> ActiveDynamics {
        let (q, qd) = phase_state(phase, q, qd);
        let p = Partitions::new(model, &q, &qd);
        match phase {
            Phase::Flat => ActiveDynamics { m: p.maa, c: p.caa, h: p.ga },
            Phase::Toe => {
                let r = p.reduced();
                ActiveDynamics { m: r.mbar, c: r.cbar, h: r.dbar * qd[0] + r.gbar }
            }
        }
    }

    /// `-M^-1 C` (NaN-filled if `M` is not positive definite, which does not happen for a valid model).
    pub fn a11(&self) -> Mat5 {
        match self.m.cholesky() {
            Some(ch) => -ch.solve(&self.c),
            None => Mat5::from_element(f64::NAN),
        }
    }
}

/// `A = [[A11, 0], [I, 0]]` from the upper-left block.
pub fn assemble_a(a11: &Mat5) -> Mat10 {
    let mut a = Mat10::zeros();
    a.fixed_view_mut::<5, 5>(0, 0).copy_from(a11);
    a.fixed_view_mut::<5, 5>(5, 0).copy_from(&Mat5::identity());
    a
}

/// `A(q_a, q_a')` of eq. 24 (flat: `M_aa`, `C_aa`) or its toe counterpart (`Mbar`, `Cbar`),
/// evaluated at the actual state. In the flat phase `q[0]`, `qd[0]` are ignored.
pub fn a_matrix(model: &Model, phase: Phase, q: &[f64; 6], qd: &[f64; 6]) -> Mat10 {
    assemble_a(&ActiveDynamics::new(model, phase, q, qd).a11())
}

/// `B1 = B2 = [I; 0]` (10 x 5).
pub fn b_matrix() -> Mat10x5 {
    let mut b = Mat10x5::zeros();
    b.fixed_view_mut::<5, 5>(0, 0).copy_from(&Mat5::identity());
    b
}

/// The tracking error state of eq. 23, `x~ = [qa' - qa'_d ; qa - qa_d]`, from full 6-vectors
/// (entry 0 of every argument is ignored).
pub fn error_state(q: &[f64; 6], qd: &[f64; 6], q_d: &[f64; 6], qd_d: &[f64; 6]) -> Vec10 {
    let mut x = Vec10::zeros();
    for i in 0..5 {
        x[i] = qd[i + 1] - qd_d[i + 1];
        x[5 + i] = q[i + 1] - q_d[i + 1];
    }
    x
}

fn to_tau(tau_a: &Vec5) -> [f64; 6] {
    let mut tau = [0.0; 6];
    for i in 0..5 {
        tau[i + 1] = tau_a[i];
    }
    tau
}

/// Computed torque of eq. 25, `tau_a = M_aa (qdd_d + u) + C_aa qd_d + g_a` (flat), or its toe
/// counterpart `tau_a = Mbar (qdd_d + u) + Cbar qd_d + Dbar q1' + gbar`, at the measured state
/// `(q, qd)`. `qd_d`, `qdd_d` are full 6-vectors of the reference (entry 0 ignored); `u` is the
/// H-infinity input (5). Returns the plant's 6-vector with `tau[0] = 0`. The spring is included
/// (see the module doc): apply the result to the plant as is.
pub fn computed_torque(
    model: &Model,
    phase: Phase,
    q: &[f64; 6],
    qd: &[f64; 6],
    qd_d: &[f64; 6],
    qdd_d: &[f64; 6],
    u: &Vec5,
) -> [f64; 6] {
    let dy = ActiveDynamics::new(model, phase, q, qd);
    let tau_a = dy.m * (active(qdd_d) + u) + dy.c * active(qd_d) + dy.h;
    to_tau(&tau_a)
}

/// Inverse of [`computed_torque`]: `u = M^-1 (tau_a - M qdd_d - C qd_d - h)` (eq. 24's `u`;
/// `tau[0]` is ignored).
pub fn u_from_tau(
    model: &Model,
    phase: Phase,
    q: &[f64; 6],
    qd: &[f64; 6],
    qd_d: &[f64; 6],
    qdd_d: &[f64; 6],
    tau: &[f64; 6],
) -> Vec5 {
    let dy = ActiveDynamics::new(model, phase, q, qd);
    let r = active(tau) - dy.m * active(qdd_d) - dy.c * active(qd_d) - dy.h;
    match dy.m.cholesky() {
        Some(ch) => ch.solve(&r),
        None => Vec5::from_element(f64::NAN),
    }
}

/// The disturbance input `w` of eq. 24 for a plant disturbance `d` (6, as the plant's `d`):
/// flat `w = M_aa^-1 d_a` (`d_1` is absorbed by the ground), toe `w = Mbar^-1 (d_a - M_a1 M_11^-1 d_1)`.
pub fn w_from_disturbance(model: &Model, phase: Phase, q: &[f64; 6], qd: &[f64; 6], d: &[f64; 6]) -> Vec5 {
    let (q, qd) = phase_state(phase, q, qd);
    let p = Partitions::new(model, &q, &qd);
    let (m, dd) = match phase {
        Phase::Flat => (p.maa, active(d)),
        Phase::Toe => {
            let r = p.reduced();
            (r.mbar, active(d) - r.coupling * d[0])
        }
    };
    match m.cholesky() {
        Some(ch) => ch.solve(&dd),
        None => Vec5::from_element(f64::NAN),
    }
}

/// The scheduling parameters of a tracking error state: `rho = (q2~, q3~, q4~) = (x~[5], x~[6], x~[7])`.
pub fn rho_from_error(x: &Vec10) -> [f64; 3] {
    [x[5], x[6], x[7]]
}

/// Whether `rho` lies in [`RHO_BOX`] (closed box).
pub fn rho_in_box(rho: &[f64; 3]) -> bool {
    (0..3).all(|k| rho[k] >= RHO_BOX[k][0] && rho[k] <= RHO_BOX[k][1])
}

/// The state at which [`a_of_rho`] evaluates `A`: `q = reference_q` with `q[1..=3] += rho`,
/// `qd = reference_qd`.
pub fn scheduling_state(rho: &[f64; 3], reference_q: &[f64; 6], reference_qd: &[f64; 6]) -> ([f64; 6], [f64; 6]) {
    let mut q = *reference_q;
    for k in 0..3 {
        q[k + 1] += rho[k];
    }
    (q, *reference_qd)
}

/// `A(rho)`: eq. 24's `A` at `q_a = q_a^d + (rho, 0, 0)`, `q_a' = q_a'^d` (the other errors are
/// taken as zero, following the paper's Fig. 7). `reference_q`, `reference_qd` are full
/// 6-vectors; entry 0 (`q1`, `q1'`) is used in the toe phase only.
pub fn a_of_rho(model: &Model, phase: Phase, rho: &[f64; 3], reference_q: &[f64; 6], reference_qd: &[f64; 6]) -> Mat10 {
    let (q, qd) = scheduling_state(rho, reference_q, reference_qd);
    a_matrix(model, phase, &q, &qd)
}

#[cfg(test)]
mod tests {
    use super::*;
    use plant::hybrid::{mode_accel, FootContact, Knee};
    use plant::params::Params;

    /// Small deterministic generator (xorshift64*), uniform in [lo, hi).
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
        }
        fn uni(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * self.next()
        }
        fn vec6(&mut self, a: f64) -> [f64; 6] {
            std::array::from_fn(|_| self.uni(-a, a))
        }
        fn vec5(&mut self, a: f64) -> Vec5 {
            Vec5::from_fn(|_, _| self.uni(-a, a))
        }
    }

    /// The notes' fixed point (toe phase, knee free).
    const FP_Q: [f64; 6] = [3.138164, -1.436360, 0.106832, -3.669784, 0.0, 1.376437];
    const FP_QD: [f64; 6] = [0.0, -0.955289, 0.998408, 0.127856, 0.0, -0.707675];

    fn models() -> Vec<Model> {
        vec![Model::new(&Params::walking_preset()), Model::new(&Params::default())]
    }

    /// A random pose around the fixed point (knee bent: `q5 <= 0`) and random velocities.
    fn random_state(r: &mut Rng, phase: Phase) -> ([f64; 6], [f64; 6]) {
        let mut q: [f64; 6] = std::array::from_fn(|i| FP_Q[i] + r.uni(-0.4, 0.4));
        q[4] = r.uni(-1.0, 0.0);
        let mut qd = r.vec6(2.0);
        match phase {
            Phase::Flat => {
                q[0] = PI;
                qd[0] = 0.0;
            }
            Phase::Toe => q[0] = r.uni(2.9, PI),
        }
        (q, qd)
    }

    fn max_abs<const N: usize>(v: &SVector<f64, N>) -> f64 {
        v.iter().fold(0.0_f64, |m, x| m.max(x.abs()))
    }

    #[test]
    fn partitions_reassemble_m_c_g_and_the_schur_complement() {
        let mut r = Rng(0x1234_5678_9abc_def1);
        for model in models() {
            for _ in 0..50 {
                let (q, qd) = random_state(&mut r, Phase::Toe);
                let p = Partitions::new(&model, &q, &qd);
                let m = model.mass_matrix(&q);
                let c = model.coriolis_matrix(&q, &qd);
                let g = model.gravity_vector(&q);
                for i in 0..6 {
                    for j in 0..6 {
                        let (mm, cc) = match (i, j) {
                            (0, 0) => (p.m11, p.c11),
                            (0, j) => (p.m1a[j - 1], p.c1a[j - 1]),
                            (i, 0) => (p.ma1[i - 1], p.ca1[i - 1]),
                            (i, j) => (p.maa[(i - 1, j - 1)], p.caa[(i - 1, j - 1)]),
                        };
                        assert_eq!(mm, m[i][j], "M[{i}][{j}]");
                        assert_eq!(cc, c[i][j], "C[{i}][{j}]");
                    }
                }
                assert_eq!(p.g1, g[0]);
                // spring folded into g_a on joint 2 only
                let spring = model.params.k0 - model.params.km * q[1];
                assert!((p.ga[0] - (g[1] - spring)).abs() < 1e-13);
                for i in 1..5 {
                    assert_eq!(p.ga[i], g[i + 1]);
                }
                assert_eq!(p.gravity_plant_a, active(&g));
                // Mbar is the inverse of the active block of M^-1 (independent identity)
                let m6 = SMatrix::<f64, 6, 6>::from_fn(|i, j| m[i][j]);
                let minv = m6.try_inverse().unwrap();
                let maa_inv = minv.fixed_view::<5, 5>(1, 1).into_owned();
                let e = (p.reduced().mbar * maa_inv - Mat5::identity()).abs().max();
                assert!(e < 1e-10, "Mbar * (M^-1)_aa - I = {e}");
            }
        }
    }

    #[test]
    fn flat_phase_uses_q1_pi_and_zero_q1_rate() {
        let model = Model::new(&Params::walking_preset());
        let mut r = Rng(7);
        let (q, qd) = random_state(&mut r, Phase::Flat);
        let mut q2 = q;
        let mut qd2 = qd;
        q2[0] = 2.7;
        qd2[0] = 1.3;
        assert_eq!(a_matrix(&model, Phase::Flat, &q, &qd), a_matrix(&model, Phase::Flat, &q2, &qd2));
        let u = r.vec5(1.0);
        let (qdd, qdd_d) = (r.vec6(1.0), r.vec6(1.0));
        assert_eq!(
            computed_torque(&model, Phase::Flat, &q, &qd, &qdd, &qdd_d, &u),
            computed_torque(&model, Phase::Flat, &q2, &qd2, &qdd, &qdd_d, &u)
        );
        // ... while the toe phase does depend on them
        assert_ne!(a_matrix(&model, Phase::Toe, &q, &qd), a_matrix(&model, Phase::Toe, &q2, &qd2));
    }

    /// Applies the computed torque to the plant in the phase's mode and returns
    /// (x~' from the plant, A x~ + B2 u, qdd_a - qdd_d - u).
    fn closed_loop(model: &Model, phase: Phase, r: &mut Rng, zero_velocity_error: bool) -> (Vec10, Vec10, Vec5) {
        let (q, qd) = random_state(r, phase);
        let q_d: [f64; 6] = std::array::from_fn(|i| q[i] + r.uni(-0.3, 0.3));
        let mut qd_d: [f64; 6] = std::array::from_fn(|i| qd[i] + r.uni(-1.0, 1.0));
        if zero_velocity_error {
            qd_d = qd;
        }
        let qdd_d = r.vec6(3.0);
        let u = r.vec5(3.0);
        let tau = computed_torque(model, phase, &q, &qd, &qd_d, &qdd_d, &u);
        assert_eq!(tau[0], 0.0);
        let foot = if phase == Phase::Flat { FootContact::Flat } else { FootContact::Toe };
        let acc = mode_accel(model, foot, Knee::Free, &q, &qd, &tau, &[0.0; 6]);
        assert!(acc.ok);
        let x = error_state(&q, &qd, &q_d, &qd_d);
        let mut xdot = Vec10::zeros();
        for i in 0..5 {
            xdot[i] = acc.qdd[i + 1] - qdd_d[i + 1];
            xdot[5 + i] = qd[i + 1] - qd_d[i + 1];
        }
        let pred = a_matrix(model, phase, &q, &qd) * x + b_matrix() * u;
        let tracking = Vec5::from_fn(|i, _| acc.qdd[i + 1] - qdd_d[i + 1] - u[i]);
        (xdot, pred, tracking)
    }

    #[test]
    fn flat_phase_closed_loop_is_eq_24_on_the_plant() {
        let mut r = Rng(0xdead_beef_cafe_f00d);
        for model in models() {
            for _ in 0..200 {
                let (xdot, pred, _) = closed_loop(&model, Phase::Flat, &mut r, false);
                let e = max_abs(&(xdot - pred));
                assert!(e < 1e-10, "flat: |x~' - (A x~ + B2 u)| = {e}");
            }
        }
    }

    #[test]
    fn toe_phase_closed_loop_is_eq_26_on_the_plant() {
        let mut r = Rng(0x0bad_c0de_1234_5678);
        for model in models() {
            for _ in 0..200 {
                let (xdot, pred, _) = closed_loop(&model, Phase::Toe, &mut r, false);
                let e = max_abs(&(xdot - pred));
                assert!(e < 1e-10, "toe: |x~' - (A x~ + B2 u)| = {e}");
                // with zero velocity error the plant's qdd_a is exactly qdd_d + u
                let (_, _, tr) = closed_loop(&model, Phase::Toe, &mut r, true);
                let e = max_abs(&tr);
                assert!(e < 1e-10, "toe: |qdd_a - qdd_d - u| = {e}");
            }
        }
    }

    #[test]
    fn the_toe_law_is_needed_in_the_toe_phase() {
        // The flat-phase law applied while the foot rotates misses the q1 coupling: a large error.
        let model = Model::new(&Params::walking_preset());
        let (q, qd) = (FP_Q, FP_QD);
        let mut qd1 = qd;
        qd1[0] = 0.8;
        let z = [0.0; 6];
        let u = Vec5::zeros();
        for (phase, qdv, bad) in [(Phase::Toe, qd1, false), (Phase::Flat, qd1, true)] {
            let tau = computed_torque(&model, phase, &q, &qdv, &qdv, &z, &u);
            let acc = mode_accel(&model, FootContact::Toe, Knee::Free, &q, &qdv, &tau, &z);
            let e = max_abs(&active(&acc.qdd));
            if bad {
                assert!(e > 1e-2, "flat law in the toe phase should not track, |qdd_a| = {e}");
            } else {
                assert!(e < 1e-10, "{e}");
            }
        }
    }

    #[test]
    fn u_from_tau_inverts_the_computed_torque() {
        let mut r = Rng(99);
        let model = Model::new(&Params::walking_preset());
        for phase in [Phase::Flat, Phase::Toe] {
            for _ in 0..100 {
                let (q, qd) = random_state(&mut r, phase);
                let (qd_d, qdd_d) = (r.vec6(2.0), r.vec6(3.0));
                let u = r.vec5(5.0);
                let tau = computed_torque(&model, phase, &q, &qd, &qd_d, &qdd_d, &u);
                let u2 = u_from_tau(&model, phase, &q, &qd, &qd_d, &qdd_d, &tau);
                assert!(max_abs(&(u - u2)) < 1e-11);
                let tau2: [f64; 6] = std::array::from_fn(|i| tau[i] + if i == 0 { 123.0 } else { 0.0 });
                assert_eq!(u_from_tau(&model, phase, &q, &qd, &qd_d, &qdd_d, &tau2), u2, "tau[0] ignored");
            }
        }
    }

    #[test]
    fn disturbance_enters_as_b1_w() {
        // x~' = A x~ + B1 w + B2 u with w from w_from_disturbance, plant disturbance d (incl. d[0] in the toe phase).
        let mut r = Rng(4242);
        let model = Model::new(&Params::walking_preset());
        for (phase, foot) in [(Phase::Flat, FootContact::Flat), (Phase::Toe, FootContact::Toe)] {
            for _ in 0..50 {
                let (q, qd) = random_state(&mut r, phase);
                let (q_d, qd_d, qdd_d) = (r.vec6(3.0), r.vec6(2.0), r.vec6(3.0));
                let u = r.vec5(2.0);
                let d = r.vec6(5.0);
                let tau = computed_torque(&model, phase, &q, &qd, &qd_d, &qdd_d, &u);
                let acc = mode_accel(&model, foot, Knee::Free, &q, &qd, &tau, &d);
                let x = error_state(&q, &qd, &q_d, &qd_d);
                let w = w_from_disturbance(&model, phase, &q, &qd, &d);
                let pred = a_matrix(&model, phase, &q, &qd) * x + b_matrix() * (u + w);
                let xdot =
                    Vec10::from_fn(|i, _| if i < 5 { acc.qdd[i + 1] - qdd_d[i + 1] } else { qd[i - 4] - qd_d[i - 4] });
                assert!(max_abs(&(xdot - pred)) < 1e-10);
            }
        }
    }

    #[test]
    fn a_has_the_block_structure_of_eq_24() {
        let mut r = Rng(5);
        let model = Model::new(&Params::walking_preset());
        for phase in [Phase::Flat, Phase::Toe] {
            for _ in 0..50 {
                let (q, qd) = random_state(&mut r, phase);
                let a = a_matrix(&model, phase, &q, &qd);
                let dy = ActiveDynamics::new(&model, phase, &q, &qd);
                assert_eq!(a.fixed_view::<5, 5>(0, 5).into_owned(), Mat5::zeros());
                assert_eq!(a.fixed_view::<5, 5>(5, 5).into_owned(), Mat5::zeros());
                assert_eq!(a.fixed_view::<5, 5>(5, 0).into_owned(), Mat5::identity());
                // M A11 = -C
                let a11 = a.fixed_view::<5, 5>(0, 0).into_owned();
                let e = (dy.m * a11 + dy.c).abs().max();
                assert!(e < 1e-10, "{e}");
                assert!(a11.abs().max() > 1e-3, "A11 is not trivially zero");
            }
        }
        let b = b_matrix();
        assert_eq!(b.fixed_view::<5, 5>(0, 0).into_owned(), Mat5::identity());
        assert_eq!(b.fixed_view::<5, 5>(5, 0).into_owned(), Mat5::zeros());
        // zero velocity: C = 0, A11 = 0
        let (q, _) = random_state(&mut r, Phase::Flat);
        let a = a_matrix(&model, Phase::Toe, &q, &[0.0; 6]);
        assert_eq!(a.fixed_view::<5, 5>(0, 0).abs().max(), 0.0);
    }

    #[test]
    fn maa_and_mbar_are_symmetric_positive_definite() {
        let mut r = Rng(31337);
        for model in models() {
            for _ in 0..200 {
                let (q, qd) = random_state(&mut r, Phase::Toe);
                let p = Partitions::new(&model, &q, &qd);
                let red = p.reduced();
                for (name, m) in [("M_aa", p.maa), ("Mbar", red.mbar)] {
                    let asym = (m - m.transpose()).abs().max();
                    assert!(asym < 1e-12 * m.abs().max(), "{name} asymmetric by {asym}");
                    let ev = m.symmetric_eigen().eigenvalues;
                    assert!(ev.min() > 0.0, "{name} eigenvalues {ev}");
                }
                // Mbar <= M_aa (Schur complement removes a PSD term)
                let ev = (p.maa - red.mbar).symmetric_eigen().eigenvalues;
                assert!(ev.min() > -1e-12, "M_aa - Mbar not PSD: {ev}");
                // the plant's M is symmetric to rounding (not bitwise)
                assert!((p.m1a - p.ma1).abs().max() < 1e-12 * p.m11.abs().max(1.0));
            }
        }
    }

    #[test]
    fn rho_is_the_position_error_of_joints_2_to_4() {
        let x = Vec10::from_fn(|i, _| i as f64 * 0.01);
        assert_eq!(rho_from_error(&x), [0.05, 0.06, 0.07]);
        let q = [9.0, 1.0, 2.0, 3.0, 4.0, 5.0];
        let x = error_state(&q, &[0.0; 6], &[0.0, 0.9, 2.1, 2.5, 0.0, 0.0], &[0.0; 6]);
        let rho = rho_from_error(&x);
        assert!((rho[0] - 0.1).abs() < 1e-15 && (rho[1] + 0.1).abs() < 1e-15 && (rho[2] - 0.5).abs() < 1e-15);
        assert!(rho_in_box(&rho));
        assert!(rho_in_box(&[0.3, -0.4, 0.8]));
        assert!(!rho_in_box(&[0.31, 0.0, 0.0]) && !rho_in_box(&[0.0, -0.41, 0.0]) && !rho_in_box(&[0.0, 0.0, 0.81]));
    }

    /// `cargo test -p controller --release -- --nocapture fig7_norm_report`: `||A||_F` at the
    /// notes' fixed point (as reference) for a variation of one error at a time (the paper's Fig. 7).
    #[test]
    fn fig7_norm_report() {
        let model = Model::new(&Params::walking_preset());
        for phase in [Phase::Flat, Phase::Toe] {
            let a0 = a_matrix(&model, phase, &FP_Q, &FP_QD).norm();
            println!("{phase:?}: ||A|| at the fixed point = {a0:.4}");
            for (name, idx, range, vel) in [
                ("q2~", 1, 0.3, false),
                ("q3~", 2, 0.4, false),
                ("q4~", 3, 0.8, false),
                ("q5~", 4, 0.8, false),
                ("q6~", 5, 0.8, false),
                ("q2~'", 1, 1.5, true),
                ("q3~'", 2, 2.0, true),
                ("q4~'", 3, 3.0, true),
                ("q5~'", 4, 3.0, true),
                ("q6~'", 5, 3.0, true),
            ] {
                let (mut lo, mut hi) = (f64::INFINITY, 0.0_f64);
                for k in -10..=10 {
                    let (mut q, mut qd) = (FP_Q, FP_QD);
                    let e = range * k as f64 / 10.0;
                    if vel {
                        qd[idx] += e
                    } else {
                        q[idx] += e
                    }
                    let n = a_matrix(&model, phase, &q, &qd).norm();
                    assert!(n.is_finite());
                    lo = lo.min(n);
                    hi = hi.max(n);
                }
                println!("  {name:5} in +-{range}: ||A|| in [{lo:.4}, {hi:.4}]");
            }
        }
    }

    #[test]
    fn a_of_rho_evaluates_at_the_shifted_reference() {
        let model = Model::new(&Params::walking_preset());
        let (q_d, qd_d) = (FP_Q, FP_QD);
        for phase in [Phase::Flat, Phase::Toe] {
            assert_eq!(a_of_rho(&model, phase, &[0.0; 3], &q_d, &qd_d), a_matrix(&model, phase, &q_d, &qd_d));
            for rho in [[0.3, -0.4, 0.8], [-0.3, 0.4, -0.8], [0.1, 0.0, -0.2]] {
                let q = [q_d[0], q_d[1] + rho[0], q_d[2] + rho[1], q_d[3] + rho[2], q_d[4], q_d[5]];
                let a = a_of_rho(&model, phase, &rho, &q_d, &qd_d);
                assert_eq!(a, a_matrix(&model, phase, &q, &qd_d));
                assert!((a - a_of_rho(&model, phase, &[0.0; 3], &q_d, &qd_d)).abs().max() > 1e-6, "A depends on rho");
            }
        }
        // With the foot flat, M_aa and C_aa depend on the differences of the absolute angles
        // th2..th6 only, which q2 shifts together: A(rho) does not depend on rho[0] = q2~.
        for r0 in [-0.3, -0.1, 0.2, 0.3] {
            let e = (a_of_rho(&model, Phase::Flat, &[r0, 0.2, -0.5], &q_d, &qd_d)
                - a_of_rho(&model, Phase::Flat, &[0.0, 0.2, -0.5], &q_d, &qd_d))
            .abs()
            .max();
            assert!(e < 1e-12, "{e}");
            let e = (a_of_rho(&model, Phase::Toe, &[r0, 0.2, -0.5], &q_d, &qd_d)
                - a_of_rho(&model, Phase::Toe, &[0.0, 0.2, -0.5], &q_d, &qd_d))
            .abs()
            .max();
            assert!(e > 1e-4, "toe: A depends on q2~");
        }
        assert_eq!(RHO_BOX, [[-0.3, 0.3], [-0.4, 0.4], [-0.8, 0.8]]);
        assert_eq!(Phase::from_plant(1), Some(Phase::Flat));
        assert_eq!(Phase::from_plant(2), Some(Phase::Toe));
        assert_eq!(Phase::from_plant(3), None);
        assert_eq!(Phase::from_plant(4), None);
        assert_eq!(Phase::from_plant(5), Some(Phase::Toe));
    }
}

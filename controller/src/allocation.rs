//! Torque allocation: the joint torques nearest a law's that the ground can take (a small QP over
//! the torques, with the contact forces affine in them; Clarabel).
//!
//! **Beyond the paper.** The computed torque of eq. 25 (and any law's torques) knows nothing of the
//! contact: on the designed gait the H-infinity phase asked for ground forces outside the friction
//! cone and the stance foot slipped (docs/results.md, section 7). This stage takes a law's torques
//! `tau_law` and returns the torques nearest them (in `sum ((tau_i - tau_law_i) / tau_max)^2`) for
//! which, on the controller's model copy in the contact set in force ([`contact_set`]),
//!
//! * every foot on the ground keeps its friction ratio within `mu_c`: `|F_t| <= mu_c F_n`;
//! * the stance foot's normal force is at least `f_min` (the other foot's at least 0);
//! * a flat foot's centre of pressure stays `cop_margin` ahead of its heel (its toe carries at
//!   least `cop_margin / l` of the foot's normal force: the foot does not rock back onto its heel)
//!   and on the sole (its heel's normal force is not negative). The foot may roll onto its toe:
//!   the designed gaits do, at the end of their flat-foot sub-phase;
//! * `|tau_i| <= tau_max` (hard).
//!
//! At a state and contact set the forces are affine in the torques: `F(tau) = F(0) + G tau`, from
//! six evaluations of [`plant::multicontact::dynamics_q`] (no disturbance: the controller does not
//! know it). The contact conditions are soft (a slack each, penalised linearly and quadratically at
//! [`SLACK_WEIGHT`]), so the QP is always feasible: where no torque meets them it returns the
//! least-violating torques ([`AllocationStatus::Relaxed`]). When the law's torques already meet every
//! condition they are returned unchanged, bit for bit, and no QP is solved
//! ([`AllocationStatus::Unchanged`]): one evaluation of the dynamics is the whole cost.
//!
//! The contact set comes from the plant's phase and the configuration ([`contact_set`]): the plant
//! holds a flat stance foot at `q1 = pi` exactly; the other foot in double support is flat when its
//! sole is parallel to the ground within [`FLAT_TOL`], else on its heel or toe by the sign of its
//! angle.

use clarabel_qp::algebra::CscMatrix;
use clarabel_qp::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus};
use plant::dynamics::Model;
use plant::multicontact::{dynamics_q, ContactForces, ContactSet};
use plant::params::ParamError;
use std::f64::consts::PI;

/// Weight of a unit slack (a violation of one weight, `m g`) against a torque change of `tau_max`.
pub const SLACK_WEIGHT: f64 = 1e4;

/// The other foot counts as flat when its absolute angle is within this of the ground's, rad.
pub const FLAT_TOL: f64 = 1e-6;

/// Settings of the allocation (the controller FMU's `qp`, `mu_c`, `f_min`, `cop_margin`, `tau_max`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AllocationParams {
    /// Which laws are allocated (`qp`).
    pub apply: AllocationScope,
    /// Friction ratio the controller allows, below the plant's `mu` (`mu_c`).
    pub mu_c: f64,
    /// Least normal force on the stance foot, N (`f_min`).
    pub f_min: f64,
    /// Least distance of a flat foot's centre of pressure from its heel, m (`cop_margin`).
    pub cop_margin: f64,
    /// Largest joint torque, N m (`tau_max`; the gait design's bound).
    pub tau_max: f64,
}

/// Which laws' torques go through the allocation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum AllocationScope {
    /// None: every law's torques as computed (the paper's controller; the hybrid controller's
    /// default, a gait's settings turn it on: `controller/resources/gaits/upright.json`).
    #[default]
    Off,
    /// The H-infinity computed torque (eq. 25 and its toe form).
    HInfinity,
    /// Every law of the hybrid controller (H-infinity and PD + gravity compensation; the start
    /// mode's double-support design meets its own contact conditions and is left alone).
    All,
}

impl AllocationScope {
    /// The controller FMU's `qp` parameter: 0 off, 1 H-infinity, 2 all.
    pub fn code(self) -> i32 {
        match self {
            AllocationScope::Off => 0,
            AllocationScope::HInfinity => 1,
            AllocationScope::All => 2,
        }
    }

    /// Inverse of [`AllocationScope::code`].
    pub fn from_code(c: i32) -> Option<Self> {
        match c {
            0 => Some(AllocationScope::Off),
            1 => Some(AllocationScope::HInfinity),
            2 => Some(AllocationScope::All),
            _ => None,
        }
    }
}

impl Default for AllocationParams {
    /// `mu_c = 0.6` (the plant's `mu` is 0.8), `f_min = 20 N` (5 % of the weight), a 1 cm margin
    /// on the 10 cm sole, `tau_max = 150 N m`; off.
    fn default() -> Self {
        AllocationParams { apply: AllocationScope::default(), mu_c: 0.6, f_min: 20.0, cop_margin: 0.01, tau_max: 150.0 }
    }
}

impl AllocationParams {
    /// The values and their FMU names, in table order (after `qp`).
    pub const NAMES: [&'static str; 4] = ["mu_c", "f_min", "cop_margin", "tau_max"];

    /// The real values in [`AllocationParams::NAMES`]'s order.
    pub fn values(&self) -> [f64; 4] {
        [self.mu_c, self.f_min, self.cop_margin, self.tau_max]
    }

    /// The real value `i` of [`AllocationParams::NAMES`].
    pub fn value_mut(&mut self, i: usize) -> &mut f64 {
        match i {
            0 => &mut self.mu_c,
            1 => &mut self.f_min,
            2 => &mut self.cop_margin,
            _ => &mut self.tau_max,
        }
    }

    /// Checks the values against the model copy `model` (the shorter foot bounds `cop_margin`);
    /// the error names the FMU variable.
    pub fn validate(&self, model: &plant::params::Params) -> Result<(), ParamError> {
        let foot = model.l[0].min(model.l[5]);
        let bad = |name, why: &str, v: f64| Err(ParamError::new(name, &format!("{why} (got {v})")));
        if !(self.mu_c.is_finite() && self.mu_c > 0.0) {
            return bad("mu_c", "friction ratio must be finite and > 0", self.mu_c);
        }
        if !(self.f_min.is_finite() && self.f_min >= 0.0) {
            return bad("f_min", "normal force must be finite and >= 0", self.f_min);
        }
        if !(self.cop_margin.is_finite() && self.cop_margin >= 0.0 && 2.0 * self.cop_margin < foot) {
            return bad("cop_margin", "margin must be finite, >= 0 and below half the foot", self.cop_margin);
        }
        if !(self.tau_max.is_finite() && self.tau_max > 0.0) {
            return bad("tau_max", "torque bound must be finite and > 0", self.tau_max);
        }
        Ok(())
    }
}

/// How the torques came out of [`allocate`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AllocationStatus {
    /// The law's torques met every condition: returned unchanged.
    Unchanged,
    /// The QP's torques meet every contact condition (to the solver's tolerance).
    Solved,
    /// No torque within `tau_max` meets every contact condition: the least-violating ones.
    Relaxed,
    /// The model could not be evaluated at this state (or the QP failed): the law's torques
    /// clamped to `tau_max`.
    Clamped,
}

impl AllocationStatus {
    /// The controller FMU's output `allocation` (0 is "did not act").
    pub fn code(self) -> i32 {
        match self {
            AllocationStatus::Unchanged => 1,
            AllocationStatus::Solved => 2,
            AllocationStatus::Relaxed => 3,
            AllocationStatus::Clamped => 4,
        }
    }
}

/// The allocated torques and what the model predicts of them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Allocation {
    /// Joint torques (`tau[0] = 0`).
    pub tau: [f64; 6],
    pub status: AllocationStatus,
    /// The model's largest friction ratio `|F_t| / F_n` over the feet on the ground, for `tau`
    /// (NaN if not evaluated).
    pub friction_ratio: f64,
}

/// The contact set in force from the plant's `phase` (1 to 5, see [`crate::phase`]) and `q`, and
/// whether the other knee is locked (see the module docs).
pub fn contact_set(phase: i32, q: &[f64; 6]) -> (ContactSet, bool) {
    let stance = if q[0] == PI {
        3
    } else if q[0] < PI {
        2
    } else {
        1
    };
    let (stance, knee_locked) = match phase {
        1 => (3, false),
        2 => (stance, false),
        3 | 4 => (stance, true),
        _ => (stance, false),
    };
    let other = if phase == 4 || phase == 5 {
        // the other foot's absolute angle, heel to toe: > 0 toe up (on its heel), < 0 heel up
        let th6 = (q[0] + q[1] + q[3] + q[4] + q[5] + PI).rem_euclid(2.0 * PI) - PI;
        if th6.abs() <= FLAT_TOL {
            3
        } else if th6 > 0.0 {
            1
        } else {
            2
        }
    } else {
        0
    };
    (ContactSet::from_codes(stance, other), knee_locked)
}

/// One linear condition `c + a . u >= 0` on the scaled torques `u = tau[1..] / tau_max`, in units
/// of the weight.
#[derive(Clone, Copy, Debug)]
struct Condition {
    c: f64,
    a: [f64; 5],
}

/// One contact condition on a foot (`0` the stance foot, `1` the other), affine in its forces:
/// [`ContactCondition::value`] `>= 0` where it holds.
#[derive(Clone, Copy, Debug, PartialEq)]
enum ContactCondition {
    /// The foot's normal force at least `min`, N.
    Normal { foot: usize, min: f64 },
    /// `mu F_n - F_t >= 0` (`sign` 1) or `mu F_n + F_t >= 0` (`sign` -1): the friction cone.
    Friction { foot: usize, mu: f64, sign: f64 },
    /// A flat foot's heel pushes (its centre of pressure on the sole).
    HeelPushes { foot: usize },
    /// A flat foot's toe carries at least `share` of its normal force (its centre of pressure
    /// `share` of the sole ahead of the heel).
    ToeShare { foot: usize, share: f64 },
}

impl ContactCondition {
    /// The conditions of `set` with the limits `p` (feet lengths `feet`, m).
    fn of(p: &AllocationParams, set: ContactSet, feet: [f64; 2]) -> Vec<ContactCondition> {
        let mut out = Vec::new();
        for (foot, code) in [set.stance_code(), set.other_code()].into_iter().enumerate() {
            if code == 0 {
                continue;
            }
            let min = if foot == 0 { p.f_min } else { 0.0 };
            out.push(ContactCondition::Normal { foot, min });
            for sign in [1.0, -1.0] {
                out.push(ContactCondition::Friction { foot, mu: p.mu_c, sign });
            }
            if code == 3 {
                out.push(ContactCondition::HeelPushes { foot });
                out.push(ContactCondition::ToeShare { foot, share: p.cop_margin / feet[foot] });
            }
        }
        out
    }

    /// The condition's value for the forces `x` (N).
    fn value(&self, x: &ContactForces) -> f64 {
        match *self {
            ContactCondition::Normal { foot, min } => x.foot[foot][1] - min,
            ContactCondition::Friction { foot, mu, sign } => mu * x.foot[foot][1] - sign * x.foot[foot][0],
            ContactCondition::HeelPushes { foot } => x.point[2 * foot][1],
            ContactCondition::ToeShare { foot, share } => x.point[2 * foot + 1][1] - share * x.foot[foot][1],
        }
    }
}

/// The largest friction ratio over the feet on the ground (NaN for none, infinite with a foot
/// pulling or unloaded).
pub fn friction_ratio(set: ContactSet, forces: &ContactForces) -> f64 {
    let mut r = f64::NAN;
    for (f, code) in [set.stance_code(), set.other_code()].into_iter().enumerate() {
        if code != 0 {
            let [t, n] = forces.foot[f];
            let rf = if n > 0.0 { t.abs() / n } else { f64::INFINITY };
            r = if r.is_nan() { rf } else { r.max(rf) };
        }
    }
    r
}

/// The torques nearest `tau_law` that the ground can take at `(q, qd)` in `phase` (see the module
/// docs), on `model` (the controller's copy, on its slope).
pub fn allocate(
    model: &Model,
    p: &AllocationParams,
    phase: i32,
    q: &[f64; 6],
    qd: &[f64; 6],
    tau_law: &[f64; 6],
) -> Allocation {
    let (set, knee_locked) = contact_set(phase, q);
    let eval = |tau: &[f64; 6]| dynamics_q(model, set, q, qd, tau, &[0.0; 6], knee_locked).map(|d| d.forces);
    let mut law = *tau_law;
    law[0] = 0.0;
    // the law's torques within tau_max (a non-finite one 0), and the model's ratio for them where
    // the state can be evaluated
    let finite_state = q.iter().chain(qd).all(|v| v.is_finite());
    let clamped = || {
        let tau: [f64; 6] =
            std::array::from_fn(|i| if law[i].is_finite() { law[i].clamp(-p.tau_max, p.tau_max) } else { 0.0 });
        let ratio = if finite_state { eval(&tau).map_or(f64::NAN, |f| friction_ratio(set, &f)) } else { f64::NAN };
        Allocation { tau, status: AllocationStatus::Clamped, friction_ratio: ratio }
    };
    if !finite_state || !law.iter().all(|v| v.is_finite()) {
        return clamped();
    }
    let feet = [model.params.l[0], model.params.l[5]];
    let conds = ContactCondition::of(p, set, feet);
    let Some(at_law) = eval(&law) else { return clamped() };
    let weight = model.mtot * model.params.g0;
    let tol = 1e-12 * weight;
    if conds.iter().all(|g| g.value(&at_law) >= -tol) && law.iter().all(|t| t.abs() <= p.tau_max) {
        return Allocation {
            tau: law,
            status: AllocationStatus::Unchanged,
            friction_ratio: friction_ratio(set, &at_law),
        };
    }
    // the affine map: the conditions at tau = 0 and their change per unit scaled torque
    let Some(at_zero) = eval(&[0.0; 6]) else { return clamped() };
    let mut rows: Vec<Condition> =
        conds.iter().map(|g| Condition { c: g.value(&at_zero) / weight, a: [0.0; 5] }).collect();
    for j in 0..5 {
        let mut unit = [0.0; 6];
        unit[j + 1] = p.tau_max;
        let Some(f) = eval(&unit) else { return clamped() };
        for (r, g) in rows.iter_mut().zip(&conds) {
            r.a[j] = g.value(&f) / weight - r.c;
        }
    }
    let u_law: [f64; 5] = std::array::from_fn(|j| law[j + 1] / p.tau_max);
    match solve_qp(&rows, &u_law) {
        Some((u, relaxed)) => {
            let tau: [f64; 6] = std::array::from_fn(|i| if i == 0 { 0.0 } else { p.tau_max * u[i - 1] });
            let ratio = eval(&tau).map_or(f64::NAN, |f| friction_ratio(set, &f));
            let status = if relaxed { AllocationStatus::Relaxed } else { AllocationStatus::Solved };
            Allocation { tau, status, friction_ratio: ratio }
        }
        None => clamped(),
    }
}

/// `min 1/2 |u - u_law|^2 + SLACK_WEIGHT (1/2 |s|^2 + sum s)` s.t. `c + a u + s >= 0`, `s >= 0`,
/// `|u_i| <= 1`. Returns `u` and whether a slack was needed (above 1e-6 of the weight).
fn solve_qp(rows: &[Condition], u_law: &[f64; 5]) -> Option<([f64; 5], bool)> {
    let m = rows.len();
    let n = 5 + m;
    // P: diagonal (upper triangle, CSC)
    let pd: Vec<f64> = (0..n).map(|i| if i < 5 { 1.0 } else { SLACK_WEIGHT }).collect();
    let p_mat = CscMatrix::new(n, n, (0..=n).collect(), (0..n).collect(), pd);
    let mut q_vec: Vec<f64> = u_law.iter().map(|v| -v).collect();
    q_vec.extend(std::iter::repeat_n(SLACK_WEIGHT, m));
    // A x <= b, row blocks: the conditions (-a u - s <= c), the slacks (-s <= 0), the bounds
    // (u <= 1, -u <= 1); assembled column by column
    let n_rows = m + m + 10;
    let mut colptr = vec![0usize];
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    for j in 0..5 {
        for (i, r) in rows.iter().enumerate() {
            if r.a[j] != 0.0 {
                rowval.push(i);
                nzval.push(-r.a[j]);
            }
        }
        rowval.extend([2 * m + j, 2 * m + 5 + j]);
        nzval.extend([1.0, -1.0]);
        colptr.push(rowval.len());
    }
    for k in 0..m {
        rowval.extend([k, m + k]);
        nzval.extend([-1.0, -1.0]);
        colptr.push(rowval.len());
    }
    let a_mat = CscMatrix::new(n_rows, n, colptr, rowval, nzval);
    let mut b: Vec<f64> = rows.iter().map(|r| r.c).collect();
    b.extend(std::iter::repeat_n(0.0, m));
    b.extend(std::iter::repeat_n(1.0, 10));
    if !b.iter().chain(&q_vec).chain(rows.iter().flat_map(|r| r.a.iter())).all(|v| v.is_finite()) {
        return None;
    }
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_threads(1)
        .direct_solve_method("qdldl".to_string())
        .build()
        .ok()?;
    let cones = [NonnegativeConeT(n_rows)];
    let mut solver = DefaultSolver::new(&p_mat, &q_vec, &a_mat, &b, &cones, settings);
    solver.solve();
    let s = &solver.solution;
    if !matches!(s.status, SolverStatus::Solved | SolverStatus::AlmostSolved) {
        return None;
    }
    let u: [f64; 5] = std::array::from_fn(|j| s.x[j].clamp(-1.0, 1.0));
    let relaxed = s.x[5..].iter().any(|v| *v > 1e-6);
    Some((u, relaxed))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ControllerParams;

    fn model() -> Model {
        let p = ControllerParams::default();
        let mut mp = p.model.clone();
        mp.phi = p.phi;
        Model::new(&mp)
    }

    /// A mid-step state of the walking gait (toe rotation).
    fn toe_state() -> ([f64; 6], [f64; 6]) {
        (
            [2.890716, -1.418225, 0.314584, -2.782134, -1.138461, 2.444704],
            [-0.001076, -0.236375, 0.249444, 1.955151, -0.977029, -0.729604],
        )
    }

    #[test]
    fn the_contact_set_follows_the_phase_and_the_stance_foot() {
        let (q, _) = toe_state();
        assert_eq!(contact_set(2, &q), (ContactSet::STANCE_TOE, false));
        assert_eq!(contact_set(1, &q), (ContactSet::STANCE_FLAT, false));
        let mut flat = q;
        flat[0] = PI;
        assert_eq!(contact_set(3, &flat), (ContactSet::STANCE_FLAT, true));
        let mut heel = q;
        heel[0] = PI + 0.1;
        assert_eq!(contact_set(2, &heel).0.stance_code(), 1);
    }

    #[test]
    fn torques_the_ground_can_take_are_returned_unchanged() {
        let m = model();
        let (q, qd) = toe_state();
        let p = AllocationParams::default();
        // the static torques of a PD-like law: small, inside the cone
        let tau = [0.0, 1.0, -2.0, 3.0, 0.5, 0.1];
        let a = allocate(&m, &p, 2, &q, &qd, &tau);
        assert_eq!(a.status, AllocationStatus::Unchanged, "{a:?}");
        assert_eq!(a.tau, tau);
        assert!(a.friction_ratio < p.mu_c);
    }

    #[test]
    fn a_torque_that_would_slip_is_moved_into_the_cone_by_the_least_change() {
        let m = model();
        let (q, qd) = toe_state();
        let p = AllocationParams::default();
        let set = contact_set(2, &q).0;
        let ratio =
            |tau: &[f64; 6]| friction_ratio(set, &dynamics_q(&m, set, &q, &qd, tau, &[0.0; 6], false).unwrap().forces);
        // a torque within tau_max on one joint whose reaction leaves the cone: the first found
        let candidates = (1..6).flat_map(|j| {
            (1..=15).flat_map(move |k| {
                [1.0, -1.0].map(|sgn| {
                    let mut t = [0.0; 6];
                    t[j] = sgn * 10.0 * k as f64;
                    t
                })
            })
        });
        let tau = candidates.into_iter().find(|t| ratio(t) > p.mu_c + 0.05).expect("a torque that slips");
        let a = allocate(&m, &p, 2, &q, &qd, &tau);
        assert_eq!(a.status, AllocationStatus::Solved, "{a:?}");
        assert!(a.friction_ratio <= p.mu_c + 1e-5, "{a:?}");
        assert!(a.tau.iter().all(|t| t.abs() <= p.tau_max + 1e-9));
        // the least change: the solution is on the cone's boundary, and moving it back toward the
        // law's torques leaves the cone
        assert!(a.friction_ratio > p.mu_c - 1e-3, "{a:?}");
        let back: [f64; 6] = std::array::from_fn(|i| a.tau[i] + 0.05 * (tau[i] - a.tau[i]));
        assert!(ratio(&back) > p.mu_c);
    }

    #[test]
    fn a_flat_foot_keeps_its_centre_of_pressure_ahead_of_its_heel() {
        let m = model();
        let (mut q, mut qd) = toe_state();
        q[0] = PI;
        qd[0] = 0.0;
        let p = AllocationParams::default();
        let set = ContactSet::STANCE_FLAT;
        let cop = |tau: &[f64; 6]| dynamics_q(&m, set, &q, &qd, tau, &[0.0; 6], false).unwrap().forces.cop[0];
        // an ankle torque that rocks the foot back: the centre of pressure behind the margin (the
        // sign that does it: the first of the two)
        let tau = [[0.0, 140.0, 0.0, 0.0, 0.0, 0.0], [0.0, -140.0, 0.0, 0.0, 0.0, 0.0]]
            .into_iter()
            .find(|t| cop(t) < p.cop_margin)
            .expect("an ankle torque that rocks the foot onto its heel");
        let a = allocate(&m, &p, 1, &q, &qd, &tau);
        assert!(matches!(a.status, AllocationStatus::Solved), "{a:?}");
        let c = cop(&a.tau);
        assert!(c >= p.cop_margin - 1e-6 && c <= m.params.l[0] + 1e-6, "{c}");
    }

    #[test]
    fn torques_are_bounded_and_bad_inputs_give_bounded_finite_torques() {
        let m = model();
        let (q, qd) = toe_state();
        let p = AllocationParams::default();
        let a = allocate(&m, &p, 2, &q, &qd, &[0.0, 1e4, -1e4, 0.0, 0.0, 0.0]);
        assert!(a.tau.iter().all(|t| t.is_finite() && t.abs() <= p.tau_max + 1e-9), "{a:?}");
        let a = allocate(&m, &p, 2, &q, &qd, &[0.0, f64::NAN, 1.0, 0.0, 0.0, 0.0]);
        assert_eq!(a.status, AllocationStatus::Clamped);
        assert!(a.tau.iter().all(|t| t.is_finite()));
        let a = allocate(&m, &p, 2, &[f64::NAN; 6], &qd, &[0.0; 6]);
        assert!(a.tau.iter().all(|t| t.is_finite()));
    }

    #[test]
    fn the_scope_codes_round_trip_and_the_parameters_are_checked() {
        for s in [AllocationScope::Off, AllocationScope::HInfinity, AllocationScope::All] {
            assert_eq!(AllocationScope::from_code(s.code()), Some(s));
        }
        assert_eq!(AllocationScope::from_code(3), None);
        let p = AllocationParams::default();
        let model = plant::params::Params::default(); // feet of 0.1 m
        p.validate(&model).unwrap();
        for (i, name) in AllocationParams::NAMES.iter().enumerate() {
            let mut b = p;
            *b.value_mut(i) = -1.0;
            assert_eq!(b.validate(&model).unwrap_err().name, *name);
        }
        let b = AllocationParams { cop_margin: 0.06, ..p };
        assert_eq!(b.validate(&model).unwrap_err().name, "cop_margin");
    }
}

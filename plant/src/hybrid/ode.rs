//! The continuous modes' ODE: state vector, inputs, right-hand sides, pure-ODE integration.
//!
//! The state vector is `y = [q; qd]`; the recording right-hand side keeps the FSAL stage.

use crate::dynamics::{Accel, Constraints, Model, StateTerms};
use crate::integrate::StepError;
use crate::params::Params;

use super::domain::{multi_derivative, Mode};
use super::{FootContact, Knee};

/// The state vector `y = [q; qd]`.
pub(super) type StateVector = [f64; 12];

/// `(q, qd)` of a state vector.
pub(super) fn split(y: &StateVector) -> ([f64; 6], [f64; 6]) {
    let mut q = [0.0; 6];
    let mut qd = [0.0; 6];
    q.copy_from_slice(&y[..6]);
    qd.copy_from_slice(&y[6..]);
    (q, qd)
}

/// The state vector of `(q, qd)`.
pub(super) fn join(q: &[f64; 6], qd: &[f64; 6]) -> StateVector {
    let mut y = [0.0; 12];
    y[..6].copy_from_slice(q);
    y[6..].copy_from_slice(qd);
    y
}

/// The inputs as a function of time and state: `(t, q, qd) -> (tau, d)`, the joint torques (`tau[0]`,
/// the unactuated stance ankle, is ignored) and the disturbances.
pub type Input<'a> = dyn FnMut(f64, &[f64; 6], &[f64; 6]) -> ([f64; 6], [f64; 6]) + 'a;

/// The joint constraints of a continuous mode (flat foot holds `q1`, the locked knee `q5`).
pub(super) fn mode_constraints(foot: FootContact, knee: Knee) -> Constraints {
    Constraints { foot: foot == FootContact::Flat, knee: knee == Knee::Locked }
}

/// Constrained accelerations of a continuous mode.
pub fn mode_accel(
    model: &Model,
    foot: FootContact,
    knee: Knee,
    q: &[f64; 6],
    qd: &[f64; 6],
    tau: &[f64; 6],
    d: &[f64; 6],
) -> Accel {
    model.accel(q, qd, tau, d, mode_constraints(foot, knee))
}

/// The right-hand side `dy = f(t, y)` of a single-support mode.
#[inline]
pub(super) fn state_derivative(
    model: &Model,
    cons: Constraints,
    input: &mut Input<'_>,
    t: f64,
    y: &StateVector,
    dy: &mut StateVector,
) {
    let (q, qd) = split(y);
    let (tau, d) = input(t, &q, &qd);
    let a = model.accel(&q, &qd, &tau, &d, cons);
    derivative_from_accel(&a, &qd, cons, dy);
}

/// The right-hand side `dy = f(t, y)` of any continuous mode.
#[inline]
pub(super) fn mode_derivative(
    model: &Model,
    mode: Mode,
    input: &mut Input<'_>,
    t: f64,
    y: &StateVector,
    dy: &mut StateVector,
) {
    match mode.single_support() {
        Some(cons) => state_derivative(model, cons, input, t, y, dy),
        None => {
            let (q, qd) = split(y);
            let (tau, d) = input(t, &q, &qd);
            multi_derivative(model, mode, &q, &qd, &tau, &d, dy);
        }
    }
}

/// [`mode_derivative`] that records single-support evaluations in `stage` (multi-contact modes
/// keep no stage).
#[inline]
pub(super) fn mode_derivative_recorded(
    model: &Model,
    mode: Mode,
    input: &mut Input<'_>,
    t: f64,
    y: &StateVector,
    dy: &mut StateVector,
    stage: &mut Option<Stage>,
) {
    match mode.single_support() {
        Some(cons) => state_derivative_recorded(model, cons, input, t, y, dy, stage),
        None => {
            *stage = None;
            mode_derivative(model, mode, input, t, y, dy)
        }
    }
}

/// A right-hand side evaluation kept with its input-independent terms: the FSAL stage at the
/// end of the last accepted step. The next `advance` (a communication step later, with new
/// inputs) starts from the same state, and [`Model::accel_with`] gives the accelerations there
/// for the new inputs from these terms bit for bit as a full evaluation would, at the cost of
/// two triangular solves. (The terms are a function of the state alone, [`Trig::new`](crate::kinematics::Trig::new) included,
/// so a state restored without them continues with the same bits.)
#[derive(Clone, Debug, Default)]
pub(super) struct Stage {
    /// Time of the evaluation, s.
    pub(super) t: f64,
    /// State of the evaluation.
    pub(super) y: StateVector,
    /// The input-independent terms at `y`.
    pub(super) terms: StateTerms,
    /// The accelerations at `(t, y)` for the inputs of that evaluation.
    pub(super) acc: Accel,
}

/// Right-hand side that also records the evaluation in `stage` (for reuse by the guards at the
/// step end and by the restart at the next communication point).
#[inline]
pub(super) fn state_derivative_recorded(
    model: &Model,
    cons: Constraints,
    input: &mut Input<'_>,
    t: f64,
    y: &StateVector,
    dy: &mut StateVector,
    stage: &mut Option<Stage>,
) {
    let (q, qd) = split(y);
    let (tau, d) = input(t, &q, &qd);
    // filled in place (a stage is large, and this is on the hot path)
    let st = stage.get_or_insert_with(Stage::default);
    st.t = t;
    st.y = *y;
    model.state_terms_into(&q, &qd, cons, &mut st.terms);
    st.acc = model.accel_with(&st.terms, &tau, &d);
    derivative_from_accel(&st.acc, &qd, cons, dy);
}

/// The right-hand side from the mode's accelerations (`qd`, `qdd`; zero for the held joints, NaN
/// if the accelerations are undefined).
#[inline]
pub(super) fn derivative_from_accel(a: &Accel, qd: &[f64; 6], cons: Constraints, dy: &mut StateVector) {
    for i in 0..6 {
        dy[i] = qd[i];
        dy[6 + i] = if a.ok { a.qdd[i] } else { f64::NAN };
        if cons.held(i) {
            dy[i] = 0.0;
            dy[6 + i] = 0.0;
        }
    }
}

/// Integrates the pure ODE of one continuous mode (no guards, no events), e.g. for energy tests.
/// Returns the final `(q, qd)` and the number of accepted steps.
#[allow(clippy::type_complexity)]
pub fn integrate_mode(
    params: &Params,
    foot: FootContact,
    knee: Knee,
    q0: [f64; 6],
    qd0: [f64; 6],
    t_end: f64,
    tol: f64,
    input: &mut Input<'_>,
) -> Result<([f64; 6], [f64; 6], usize), StepError> {
    let model = Model::new(params);
    let cons = mode_constraints(foot, knee);
    let mut f = |t: f64, y: &StateVector, dy: &mut StateVector| state_derivative(&model, cons, input, t, y, dy);
    let (_, y, _, n) = crate::integrate::solve(&mut f, 0.0, join(&q0, &qd0), t_end, tol, None)?;
    let (q, qd) = split(&y);
    Ok((q, qd, n))
}

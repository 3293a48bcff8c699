//! The integrate-locate-apply loop of `Biped::advance` and `advance_to_event`, and its outcomes.

use std::sync::Arc;

use crate::dynamics::Model;
use crate::integrate::{dp_step, find_root, DenseStep, Dopri5, Method, StepError};

use super::domain::derivative;
use super::guards::{zero_bands, Guard, GuardState, GUARDS, GUARD_COUNT};
use super::ode::{join, mode_derivative, mode_derivative_recorded, split, Input, StateVector};
use super::{Biped, EventKind, Failure};

/// How [`Biped::advance`] ended, when it did not end in a failure.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Advance {
    /// The state is at `t_end` (or was already at or past it: nothing to do).
    Reached,
    /// The integration could not proceed: the state is kept at the last good time `t`
    /// (`== state.t`), for the `reason` given (see [`StuckReason`] for when `t < t_end`).
    Stuck {
        /// The time the state is kept at, s (`state.t`).
        t: f64,
        /// Why the integration could not proceed.
        reason: StuckReason,
    },
}

/// How [`Biped::advance_to_event`] ended, when it did not end in a failure.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AdvanceToEvent {
    /// Stopped right after this event (discrete transition), at `state.t <= t_end`.
    Event(EventKind),
    /// The state is at `t_end` (or was already at or past it) with no event on the way.
    Reached,
    /// As [`Advance::Stuck`] (no event on the way).
    Stuck {
        /// The time the state is kept at, s (`state.t`).
        t: f64,
        /// Why the integration could not proceed.
        reason: StuckReason,
    },
}

/// The most events at one instant before the contact events count as not settling (the
/// automaton within one call to `advance_to_event`, its callers across calls).
pub const MAX_EVENTS_AT_ONE_TIME: u32 = 1000;

/// Why [`Biped::advance`] could not proceed. The first three are checked before anything is done
/// (the state is unchanged); the others arise on the way, with the state kept at the last good
/// time `state.t < t_end` (`<=` for [`StuckReason::NoProgress`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StuckReason {
    /// `t_end` is NaN or infinite.
    NonFiniteEndTime,
    /// `state.t`, `state.q` or `state.qd` is not finite (a state set from outside).
    NonFiniteState,
    /// `params` (a pub field) were changed to values that do not validate.
    InvalidParams,
    /// The accelerations at the current state are undefined or not finite (non-finite inputs, or
    /// singular constrained dynamics).
    NonFiniteDynamics,
    /// The integrator's step size fell below its minimum (a non-finite right-hand side on the way,
    /// e.g. from non-finite inputs, or extreme stiffness).
    StepTooSmall,
    /// Not produced by the automaton (more than [`MAX_EVENTS_AT_ONE_TIME`] events in a row at one
    /// time within one call are the failure [`Failure::ImpactInfeasible`]); a caller that steps event
    /// by event reports it when as many come at one time across its calls (`analysis`'
    /// zero-order-hold loop; the plant FMU returns fmi2Error then).
    NoProgress,
}

impl StuckReason {
    /// A one-line description, for logs.
    pub fn describe(self) -> &'static str {
        match self {
            StuckReason::NonFiniteEndTime => "the end time is not finite",
            StuckReason::NonFiniteState => "the state is not finite",
            StuckReason::InvalidParams => "the parameters are not valid",
            StuckReason::NonFiniteDynamics => {
                "the accelerations are not finite (non-finite inputs or singular dynamics)"
            }
            StuckReason::StepTooSmall => "the integrator's step size underflowed (non-finite dynamics on the way)",
            StuckReason::NoProgress => "events keep occurring at the same time",
        }
    }
}

impl Biped {
    /// Integrates to `t_end` with the input function (`tau[0]` ignored), applying every event on
    /// the way.
    ///
    /// * `Ok(Advance::Reached)`: `state.t == t_end`. Also when `t_end <= state.t` at the call
    ///   (nothing is done).
    /// * `Ok(Advance::Stuck { t, reason })`: the integration cannot proceed and the state is kept
    ///   at the last good time `t == state.t`. A non-finite `t_end`
    ///   ([`StuckReason::NonFiniteEndTime`]), a non-finite state
    ///   ([`StuckReason::NonFiniteState`]) or invalid `params` ([`StuckReason::InvalidParams`])
    ///   do nothing; on the way (e.g. non-finite inputs make the step size underflow) the state is
    ///   kept with `t < t_end`. Calling again retries from the kept state.
    /// * `Err(failure)`: stopped at the failure time (`state.t` = that time, `state.failure` set).
    ///   Calling again after a failure returns the failure at once (before any of the checks
    ///   above).
    pub fn advance(&mut self, t_end: f64, input: &mut Input<'_>) -> Result<Advance, Failure> {
        match self.integrate_to(t_end, input, false)? {
            AdvanceToEvent::Reached => Ok(Advance::Reached),
            AdvanceToEvent::Stuck { t, reason } => Ok(Advance::Stuck { t, reason }),
            AdvanceToEvent::Event(_) => unreachable!("the integration stops at events only when asked to"),
        }
    }

    /// Like [`Biped::advance`], but stops right after the first event (discrete transition) on the
    /// way: `Ok(AdvanceToEvent::Event(kind))` then, with `state.t` the event time (an event due
    /// at the start, e.g. a heel already pressed on the ground, is applied and returned at once).
    /// A failure is `Err(failure)`, as for `advance`; `Reached` and `Stuck` are `advance`'s
    /// outcomes with no event on the way.
    pub fn advance_to_event(&mut self, t_end: f64, input: &mut Input<'_>) -> Result<AdvanceToEvent, Failure> {
        self.integrate_to(t_end, input, true)
    }

    /// The model of the current `params` for `advance`: the cached one, or, if `params` changed,
    /// a new one (`None` if they are not valid).
    pub(super) fn advance_model(&mut self) -> Option<Arc<Model>> {
        match &self.model {
            Some(m) if m.params == self.params => Some(m.clone()),
            _ => {
                self.model = None;
                self.stage = None;
                self.params.validate().ok()?;
                let m = Arc::new(Model::new(&self.params));
                self.model = Some(m.clone());
                Some(m)
            }
        }
    }

    /// The stuck outcome at the current state.
    fn stuck(&self, reason: StuckReason) -> AdvanceToEvent {
        AdvanceToEvent::Stuck { t: self.state.t, reason }
    }

    /// The outcome of stopping at an event: the first event logged since there were `n0` (every
    /// event application logs one, or fails).
    fn first_event_since(&self, n0: usize) -> AdvanceToEvent {
        AdvanceToEvent::Event(self.events[n0].kind)
    }

    /// The loop of [`Biped::advance`] and [`Biped::advance_to_event`] (`stop_at_event`): integrate
    /// a continuous mode step by step, sample the guards on each step's dense output, locate the
    /// first crossing, apply its event, and continue in the new mode.
    fn integrate_to(
        &mut self,
        t_end: f64,
        input: &mut Input<'_>,
        stop_at_event: bool,
    ) -> Result<AdvanceToEvent, Failure> {
        if let Some(f) = self.state.failure {
            return Err(f);
        }
        if !t_end.is_finite() {
            return Ok(self.stuck(StuckReason::NonFiniteEndTime));
        }
        let s = &self.state;
        if !s.t.is_finite() || s.q.iter().chain(s.qd.iter()).any(|v| !v.is_finite()) {
            return Ok(self.stuck(StuckReason::NonFiniteState));
        }
        if t_end <= s.t {
            return Ok(AdvanceToEvent::Reached);
        }
        let Some(model) = self.advance_model() else {
            return Ok(self.stuck(StuckReason::InvalidParams));
        };
        let model = &*model;
        let dp = Dopri5::new(self.tol);
        let bands = zero_bands(model);
        let n0 = self.events.len();
        let mut g_start = self.settle(model, input, &bands)?;
        if stop_at_event && self.events.len() > n0 {
            return Ok(self.first_event_since(n0));
        }
        // safeguard against event loops that make no progress in time
        let mut same_time = 0u32;
        let mut last_event_t = f64::NAN;
        let mut st = DenseStep::default();
        'segment: while self.state.t < t_end {
            let mode = self.mode();
            let mut t = self.state.t;
            let mut y = join(&self.state.q, &self.state.qd);
            let mut k1 = [0.0; 12];
            let (g0, acc0) = g_start;
            derivative(&acc0, &self.state.qd, mode, &mut k1);
            if !acc0.ok() || !k1.iter().all(|v| v.is_finite()) {
                return Ok(self.stuck(StuckReason::NonFiniteDynamics)); // keep the state
            }
            if !(self.h > 0.0 && self.h.is_finite()) {
                let mut f =
                    |tt: f64, yy: &StateVector, dy: &mut StateVector| mode_derivative(model, mode, input, tt, yy, dy);
                self.h = dp.initial_step(&mut f, t, &y, &k1);
            }
            // guard states at the segment start
            let mut gs = [GuardState::Inactive; GUARD_COUNT];
            for g in GUARDS.iter().map(|s| s.guard) {
                if self.guard_active(g) {
                    let v = g0[g as usize];
                    gs[g as usize] = if v > bands[g as usize] {
                        GuardState::Armed(t, v)
                    } else {
                        GuardState::Pending(t, v.min(0.0))
                    };
                }
            }
            loop {
                // the right-hand sides record themselves in `self.stage`: the last one evaluated is
                // the FSAL stage at the step's end, kept for the guards there and for the restart
                let h_next = {
                    let stage = &mut self.stage;
                    let mut f = |tt: f64, yy: &StateVector, dy: &mut StateVector| {
                        mode_derivative_recorded(model, mode, input, tt, yy, dy, stage)
                    };
                    match dp.step(&mut f, t, &y, &k1, self.h, t_end - t, &mut st) {
                        Ok(h_next) => h_next,
                        Err(StepError::StepTooSmall) => {
                            self.state.t = t;
                            let (q, qd) = split(&y);
                            self.state.q = q;
                            self.state.qd = qd;
                            return Ok(self.stuck(StuckReason::StepTooSmall));
                        }
                    }
                };
                // a step in which a guard fires is located on the 4th-order dense output: a step by
                // the short-step method (`Method::Rk4`) is redone by Dormand-Prince first
                let gs_start = gs;
                let fired = loop {
                    // sample the guards on the dense output (the end, and the middle of steps longer than 2.5 ms)
                    let ns = if st.h > 2.5e-3 { 2 } else { 1 };
                    let mut fired: Option<(f64, Guard)> = None;
                    for js in 1..=ns {
                        let ts = if js == ns { st.t1() } else { st.t0 + st.h * js as f64 / ns as f64 };
                        let ys = st.eval(ts);
                        let gv = match &self.stage {
                            Some(l) if js == ns && l.t == ts && l.y == ys && mode.single_support().is_some() => {
                                let (q, _) = split(&ys);
                                self.single_support_guards(model, &q, &l.acc)
                            }
                            _ => self.guard_values(model, input, ts, &ys),
                        };
                        for g in GUARDS.iter().map(|s| s.guard) {
                            let k = g as usize;
                            let v = gv[k];
                            let eps = bands[k];
                            match gs[k] {
                                GuardState::Inactive => {}
                                GuardState::Pending(tp, vr) => {
                                    if v > eps {
                                        gs[k] = GuardState::Armed(ts, v);
                                    } else if v >= vr - eps {
                                        gs[k] = GuardState::Pending(ts, vr);
                                    } else {
                                        // left the zero band on the wrong side: fires where it started,
                                        // unless the dense output shows that it was above zero in
                                        // between and came back within the step (then it fires where
                                        // it crossed zero, located as for an armed guard)
                                        let mut gf = |tt: f64| {
                                            let yy = st.eval(tt);
                                            self.guard_values(model, input, tt, &yy)[k]
                                        };
                                        let tf = match missed_crossing(&mut gf, tp, ts, v, vr - eps) {
                                            Some([ta, va, tb, vb]) => find_root(&mut gf, ta, tb, va, vb, 1e-13).t_hi,
                                            None => tp,
                                        };
                                        if fired.map_or(true, |(t0, _)| tf < t0) {
                                            fired = Some((tf, g));
                                        }
                                    }
                                }
                                GuardState::Armed(ta, va) => {
                                    if v <= 0.0 {
                                        let mut gf = |tt: f64| {
                                            let yy = st.eval(tt);
                                            self.guard_values(model, input, tt, &yy)[k]
                                        };
                                        let r = find_root(&mut gf, ta, ts, va, v, 1e-13);
                                        if fired.map_or(true, |(tf, _)| r.t_hi < tf) {
                                            fired = Some((r.t_hi, g));
                                        }
                                    } else if v > eps {
                                        gs[k] = GuardState::Armed(ts, v);
                                    }
                                }
                            }
                        }
                        if fired.is_some() {
                            break;
                        }
                    }
                    if fired.is_some() && st.method == Method::Rk4 {
                        let stage = &mut self.stage;
                        let mut f = |tt: f64, yy: &StateVector, dy: &mut StateVector| {
                            mode_derivative_recorded(model, mode, input, tt, yy, dy, stage)
                        };
                        let mut redo = DenseStep::default();
                        dp_step(&mut f, st.t0, &st.y0, &k1, st.h, &mut redo);
                        if redo.y1.iter().chain(redo.f1.iter()).all(|v| v.is_finite()) {
                            st = redo;
                            gs = gs_start;
                            continue;
                        }
                    }
                    break fired;
                };
                if let Some((te, g)) = fired {
                    // exact event state: a final short step from the step start to the event time
                    let ye = if te > st.t0 {
                        let mut f = |tt: f64, yy: &StateVector, dy: &mut StateVector| {
                            mode_derivative(model, mode, input, tt, yy, dy)
                        };
                        let mut short = DenseStep::default();
                        dp_step(&mut f, st.t0, &st.y0, &k1, te - st.t0, &mut short);
                        if short.y1.iter().all(|v| v.is_finite()) {
                            short.y1
                        } else {
                            st.eval(te)
                        }
                    } else {
                        st.y0
                    };
                    let (q, qd) = split(&ye);
                    self.state.t = te;
                    self.state.q = q;
                    self.state.qd = qd;
                    self.h = h_next.min(self.h.max(1e-6));
                    if te == last_event_t {
                        same_time += 1;
                        if same_time > MAX_EVENTS_AT_ONE_TIME {
                            // the contact events cycle: no contact set is consistent with the
                            // state and the inputs under rigid no-slip contacts
                            let set = self.state.contact;
                            self.fail(
                                Failure::ImpactInfeasible,
                                format!(
                                    "no consistent contact set: more than 1000 contact events at t = {te} s (last contact {}/{})",
                                    set.stance_code(),
                                    set.other_code()
                                ),
                            )?;
                        }
                    } else {
                        same_time = 0;
                        last_event_t = te;
                    }
                    self.apply_event(model, input, g)?;
                    g_start = self.settle(model, input, &bands)?;
                    if stop_at_event {
                        return Ok(self.first_event_since(n0));
                    }
                    continue 'segment;
                }
                self.h = h_next;
                if st.h >= t_end - t {
                    t = t_end;
                } else {
                    t = st.t1();
                }
                y = st.y1;
                k1 = st.f1;
                let (q, qd) = split(&y);
                self.state.t = t;
                self.state.q = q;
                self.state.qd = qd;
                if t >= t_end {
                    break 'segment;
                }
            }
        }
        Ok(AdvanceToEvent::Reached)
    }
}

/// Sub-samples per level of [`missed_crossing`]'s search.
const SEARCH_SAMPLES: usize = 8;

/// Levels of [`missed_crossing`]'s search (the finest spacing is the step over `8^4 = 4096`).
const SEARCH_LEVELS: usize = 4;

/// A pending guard `g`, last seen in its band at `t_lo`, is below the band at `t_hi`
/// (`g(t_hi) = v_hi`, `vr - eps` the band's lower end): was it above zero in between, i.e. did it
/// move to the safe side and come back within the step (an excursion the step's samples did not
/// see, e.g. a heel that lifts by 1e-11 rad, or by less than the band, and comes back down)?
/// Searches the dense output `g` on `(t_lo, t_hi)` up to the first sample below the band, then
/// again in the first subinterval (where an excursion from the band starts), [`SEARCH_LEVELS`]
/// times. `Some([ta, va, tb, vb])`: the bracket of the first crossing back (`va > 0`, `vb <= 0`);
/// `None`: the guard went into violation from its band (it fires at `t_lo`).
pub(super) fn missed_crossing(
    g: &mut dyn FnMut(f64) -> f64,
    t_lo: f64,
    t_hi: f64,
    v_hi: f64,
    lower: f64,
) -> Option<[f64; 4]> {
    let (lo, mut hi, mut v_hi) = (t_lo, t_hi, v_hi);
    for _ in 0..SEARCH_LEVELS {
        let mut above: Option<(f64, f64)> = None;
        let mut first = (hi, v_hi);
        for j in 1..SEARCH_SAMPLES {
            let t = lo + (hi - lo) * j as f64 / SEARCH_SAMPLES as f64;
            if !(t > lo && t < hi) {
                continue;
            }
            let v = g(t);
            if j == 1 {
                first = (t, v);
            }
            match above {
                Some((ta, va)) if v <= 0.0 => return Some([ta, va, t, v]),
                _ if v > 0.0 => above = Some((t, v)),
                None if v < lower => {
                    hi = t;
                    v_hi = v;
                    break;
                }
                _ => {}
            }
        }
        if let Some((ta, va)) = above {
            return Some([ta, va, hi, v_hi]);
        }
        if first.0 < hi {
            (hi, v_hi) = first;
        }
    }
    None
}

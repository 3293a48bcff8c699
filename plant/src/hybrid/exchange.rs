//! The hybrid automaton driven by an outside integrator (FMI 2.0 Model Exchange): the state
//! derivative, one event indicator per guard of [`GUARDS`], and the event handling at a located
//! zero, from the same right-hand side, guard values and event handlers that [`Biped::advance`]
//! uses.
//!
//! * The continuous state is always the full `y = [q; qd]` (12 values, whatever the mode): the
//!   coordinates a mode holds (`q1` of a flat stance foot, `q5` of a locked knee) have a zero
//!   derivative and a zero acceleration there, so an integrator keeps them at their held values
//!   (`pi`, `0`; their rates `0`).
//! * Event indicator `k` is guard `k` of [`GUARDS`] (its safe side `> 0`): its value where the
//!   current mode watches it, [`UNWATCHED_INDICATOR`] where it does not. A guard that enters a
//!   mode inside its zero band (e.g. the heel's height at the instant the foot starts rotating)
//!   is *pending*, as in `advance`: its indicator is shifted up by the band's depth so that it
//!   starts positive and crosses zero where `advance` fires it (leaving the band on the wrong
//!   side); once the guard has moved to its safe side beyond its band it is *armed* (no shift;
//!   [`Biped::arm_guards_on_the_way`], at completed integrator steps).
//! * [`Biped::handle_events`] applies the guard whose indicator is `<= 0` (the first in the
//!   entry order if several), then every event due in the new mode (impacts, knee lock,
//!   relabelling, failures), and re-arms the guards of the mode it ends in.

use super::guards::{zero_bands, ENTRY_PRIORITY, GUARDS, GUARD_COUNT};
use super::ode::{join, mode_derivative};
use super::{Biped, Failure};

/// The event indicator of a guard the current mode does not watch (a constant, nonzero: no zero
/// crossing while that mode lasts).
pub const UNWATCHED_INDICATOR: f64 = 1.0;

/// Per guard, the shift of its event indicator: 0 for an armed guard, the depth of its zero band
/// below zero for a pending one (see the module documentation). The default is the arming before
/// the first event iteration: no mode entered yet, every shift 0, and no indicator fires (the
/// first [`Biped::handle_events`] only applies the events due at the initial state, as `advance`
/// does at its start).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GuardArming {
    shift: [f64; GUARD_COUNT],
    entered: bool,
}

impl GuardArming {
    /// The shifts, indexed by guard (0: armed).
    pub fn shifts(&self) -> &[f64; GUARD_COUNT] {
        &self.shift
    }

    /// Whether a mode was entered (an event iteration done) since the default.
    pub fn entered(&self) -> bool {
        self.entered
    }

    /// From what [`GuardArming::shifts`] and [`GuardArming::entered`] saved (`None` if a shift is
    /// negative or not finite).
    pub fn from_parts(shift: [f64; GUARD_COUNT], entered: bool) -> Option<Self> {
        shift.iter().all(|s| s.is_finite() && *s >= 0.0).then_some(GuardArming { shift, entered })
    }
}

/// What [`Biped::handle_events`] did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EventUpdate {
    /// Whether `q` or `qd` changed (an impact, a relabelling, a held coordinate snapped).
    pub state_changed: bool,
    /// Whether an event was applied (the mode or the state changed).
    pub applied: bool,
}

impl Biped {
    /// The right-hand side `dy/dt` of the current mode at the current state `y = [q; qd]` for
    /// constant inputs `(tau, d)` (zero for held coordinates; NaN where the constrained dynamics are
    /// singular): the function `advance` integrates.
    pub fn state_derivative(&self, tau: &[f64; 6], d: &[f64; 6]) -> [f64; 12] {
        let model = self.model();
        let mut input = |_: f64, _: &[f64; 6], _: &[f64; 6]| (*tau, *d);
        let y = join(&self.state.q, &self.state.qd);
        let mut dy = [0.0; 12];
        mode_derivative(&model, self.mode(), &mut input, self.state.t, &y, &mut dy);
        dy
    }

    /// The event indicators at the current state for the inputs: guard `k`'s value plus its
    /// arming shift where the mode watches it, [`UNWATCHED_INDICATOR`] elsewhere.
    pub fn event_indicators(&self, tau: &[f64; 6], d: &[f64; 6], arming: &GuardArming) -> [f64; GUARD_COUNT] {
        let g = self.guard_values_for(tau, d);
        std::array::from_fn(|k| {
            if GUARDS[k].guard.active(self.mode()) {
                g[k] + arming.shift[k]
            } else {
                UNWATCHED_INDICATOR
            }
        })
    }

    /// The arming of the guards at a mode entry (the current state): a watched guard beyond its
    /// zero band is armed, one inside it (or below zero by less than the entry threshold, which
    /// `settle` leaves) pending.
    pub fn arm_guards(&self, tau: &[f64; 6], d: &[f64; 6]) -> GuardArming {
        let bands = zero_bands(&self.model());
        let g = self.guard_values_for(tau, d);
        let mut a = GuardArming { entered: true, ..GuardArming::default() };
        for k in 0..GUARD_COUNT {
            if GUARDS[k].guard.active(self.mode()) && g[k].is_finite() && g[k] <= bands[k] {
                a.shift[k] = bands[k] - g[k].min(0.0);
            }
        }
        a
    }

    /// At a completed integrator step: the pending guards that moved beyond their zero band to
    /// the safe side become armed (their indicators lose the shift; both values are positive).
    pub fn arm_guards_on_the_way(&self, tau: &[f64; 6], d: &[f64; 6], arming: &mut GuardArming) {
        if arming.shift.iter().all(|s| *s == 0.0) {
            return;
        }
        let bands = zero_bands(&self.model());
        let g = self.guard_values_for(tau, d);
        for k in 0..GUARD_COUNT {
            if arming.shift[k] > 0.0 && g[k] > bands[k] {
                arming.shift[k] = 0.0;
            }
        }
    }

    /// The event iteration at the current state (the integrator stopped at a zero of an event
    /// indicator, or the initialisation ended): applies the guard whose indicator is `<= 0` (the
    /// first in the entry order), then the events due in the mode it leads to, and re-arms the
    /// guards of the final mode in `arming`. `Err(failure)`: the walk ended (`state.failure` set,
    /// the message in the events); calling again returns the failure at once.
    pub fn handle_events(
        &mut self,
        tau: &[f64; 6],
        d: &[f64; 6],
        arming: &mut GuardArming,
    ) -> Result<EventUpdate, Failure> {
        if let Some(f) = self.state.failure {
            return Err(f);
        }
        let Some(model) = self.advance_model() else {
            return Ok(EventUpdate { state_changed: false, applied: false });
        };
        let before = (self.state.q, self.state.qd, self.state.contact, self.state.knee);
        let n0 = self.events.len();
        let z = self.event_indicators(tau, d, arming);
        let fired =
            ENTRY_PRIORITY.iter().copied().find(|&g| arming.entered && g.active(self.mode()) && z[g as usize] <= 0.0);
        let mut input = |_: f64, _: &[f64; 6], _: &[f64; 6]| (*tau, *d);
        if let Some(g) = fired {
            self.apply_event(&model, &mut input, g)?;
        }
        let bands = zero_bands(&model);
        self.settle(&model, &mut input, &bands)?;
        *arming = self.arm_guards(tau, d);
        let s = &self.state;
        let state_changed =
            s.q.iter().chain(&s.qd).zip(before.0.iter().chain(&before.1)).any(|(a, b)| a.to_bits() != b.to_bits());
        let applied = state_changed || self.events.len() > n0 || (s.contact, s.knee) != (before.2, before.3);
        Ok(EventUpdate { state_changed, applied })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hybrid::{AdvanceToEvent, EventKind};
    use crate::params::{Params, WALKING_GAIT_X0};

    fn walking() -> Biped {
        let q: [f64; 6] = std::array::from_fn(|i| WALKING_GAIT_X0[i]);
        let qd: [f64; 6] = std::array::from_fn(|i| WALKING_GAIT_X0[6 + i]);
        Biped::new(Params::walking_preset(), q, qd, 1e-10).unwrap()
    }

    /// A crude integrator over the exchange interface (RK4 at 0.1 ms, zero located by bisection
    /// on the linear interpolant of the states) meets the first event of `advance_to_event` at
    /// the same time and with the same kind.
    #[test]
    fn an_outside_integrator_meets_the_first_event_of_advance() {
        let z6 = [0.0; 6];
        let mut reference = walking();
        let mut zero = |_: f64, _: &[f64; 6], _: &[f64; 6]| (z6, z6);
        let r = reference.advance_to_event(2.0, &mut zero);
        assert!(!matches!(r, Ok(AdvanceToEvent::Reached | AdvanceToEvent::Stuck { .. })), "an event within 2 s: {r:?}");
        let first = reference.drain_events().into_iter().find(|e| e.t > 0.0).expect("an event after the start");
        let (t_ref, kind) = (first.t, first.kind);

        let mut b = walking();
        let mut arming = GuardArming::default();
        b.handle_events(&z6, &z6, &mut arming).unwrap();
        b.drain_events();
        let h = 1e-4;
        let set = |b: &mut Biped, t: f64, y: &[f64; 12]| {
            b.state.t = t;
            b.state.q.copy_from_slice(&y[..6]);
            b.state.qd.copy_from_slice(&y[6..]);
        };
        let mut y = join(&b.state.q, &b.state.qd);
        let mut t = 0.0;
        let crossed = |b: &Biped, a: &GuardArming| b.event_indicators(&z6, &z6, a).iter().any(|v| *v <= 0.0);
        loop {
            let f = |b: &mut Biped, t: f64, y: &[f64; 12]| {
                set(b, t, y);
                b.state_derivative(&z6, &z6)
            };
            let k1 = f(&mut b, t, &y);
            let k2 = f(&mut b, t + h / 2.0, &std::array::from_fn(|i| y[i] + h / 2.0 * k1[i]));
            let k3 = f(&mut b, t + h / 2.0, &std::array::from_fn(|i| y[i] + h / 2.0 * k2[i]));
            let k4 = f(&mut b, t + h, &std::array::from_fn(|i| y[i] + h * k3[i]));
            let y1: [f64; 12] = std::array::from_fn(|i| y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
            set(&mut b, t + h, &y1);
            if crossed(&b, &arming) {
                let (mut lo, mut hi) = (0.0, 1.0);
                for _ in 0..60 {
                    let m = 0.5 * (lo + hi);
                    set(&mut b, t + m * h, &std::array::from_fn(|i| y[i] + m * (y1[i] - y[i])));
                    if crossed(&b, &arming) {
                        hi = m;
                    } else {
                        lo = m;
                    }
                }
                set(&mut b, t + hi * h, &std::array::from_fn(|i| y[i] + hi * (y1[i] - y[i])));
                break;
            }
            b.arm_guards_on_the_way(&z6, &z6, &mut arming);
            (t, y) = (t + h, y1);
            assert!(t < 2.0, "no zero crossing within 2 s");
        }
        assert!((b.state.t - t_ref).abs() < 1e-6, "event at {} s, advance's at {t_ref} s", b.state.t);
        let r = b.handle_events(&z6, &z6, &mut arming);
        let events = b.drain_events();
        assert!(!events.is_empty(), "the event is applied by handle_events");
        assert_eq!(events[0].kind, kind, "{events:?}");
        if let EventKind::Failure(f) = kind {
            assert_eq!(r, Err(f));
        }
    }
}

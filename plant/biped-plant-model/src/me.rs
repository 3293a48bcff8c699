//! The plant FMU under a Model Exchange master: the continuous state `(q, qd)` (always all 12,
//! whatever the contact mode: a coordinate the mode holds, `q1` of a flat stance foot or `q5` of
//! a locked knee, has a zero derivative there and keeps its value), its derivative from the
//! right-hand side the co-simulation path integrates, one event indicator per guard of the
//! plant's guard list (`plant::hybrid::GUARDS`, in that order; a guard the current mode does not
//! watch reads the constant `plant::hybrid::UNWATCHED_INDICATOR`), and the events (impacts, knee
//! lock, lift-offs, relabelling, failures) in `fmi2NewDiscreteStates`, by the same handlers.

use fmi::model::{EventInfo, Log, ModelError, ModelExchange, ModelExchangeInfo, ModelResult};
use plant::hybrid::{EventKind, Trigger, GUARDS, GUARD_COUNT, UNWATCHED_INDICATOR};

use super::{log_events_of, CollisionRecord, PlantFmu};

/// The event indicators: one per guard, named after it.
pub(super) fn info() -> ModelExchangeInfo {
    let event_indicators = GUARDS
        .iter()
        .map(|g| {
            let what = match g.trigger {
                Trigger::LiftOff(_) => "a lift-off",
                Trigger::Touchdown(_) => "a touchdown (impact)",
                Trigger::KneeStrike => "the knee strike (impact, knee lock)",
                Trigger::Failure(_) => "a failure (terminates the simulation)",
            };
            (g.name.to_string(), format!("{}; its zero is {what}", g.value))
        })
        .collect();
    ModelExchangeInfo { event_indicators }
}

impl ModelExchange for PlantFmu {
    fn set_time(&mut self, t: f64) {
        if let Some(sim) = self.sim.as_mut() {
            sim.state.t = t;
        }
    }

    fn set_continuous_states(&mut self, x: &[f64]) {
        self.invalidate();
        if let Some(sim) = self.sim.as_mut() {
            sim.state.q.copy_from_slice(&x[..6]);
            sim.state.qd.copy_from_slice(&x[6..12]);
        }
    }

    /// The right-hand side of the current mode (`(qd, qdd)`, zero for the held coordinates).
    fn get_derivatives(&self, dx: &mut [f64]) {
        match &self.sim {
            Some(sim) => dx.copy_from_slice(self.rhs(sim)),
            None => dx.fill(0.0),
        }
    }

    /// Before the initialisation there is no mode yet: every indicator is the unwatched constant.
    fn get_event_indicators(&self, z: &mut [f64]) {
        match &self.sim {
            Some(sim) => z.copy_from_slice(&sim.event_indicators(&self.tau, &self.d, &self.arming)),
            None => z.fill(UNWATCHED_INDICATOR),
        }
        debug_assert_eq!(z.len(), GUARD_COUNT);
    }

    /// One call does the whole iteration (the handlers apply every event due at the instant).
    fn new_discrete_states(&mut self, log: &mut dyn Log) -> ModelResult<EventInfo> {
        self.invalidate();
        let (tau, d) = (self.tau, self.d);
        let Some(sim) = self.sim.as_mut() else {
            return Err(ModelError::error("the simulation was not initialised"));
        };
        let toe_before = sim.base_world().0[0];
        let r = sim.handle_events(&tau, &d, &mut self.arming);
        let events = sim.drain_events();
        log_events_of(&events, log);
        if events.iter().any(|e| matches!(e.kind, EventKind::GroundCollision | EventKind::LegSwap)) {
            let s = &sim.state;
            self.collision = CollisionRecord { t: s.t, q: s.q, qd: s.qd, step_length: s.toe_y - toe_before };
        }
        Ok(match r {
            Ok(u) => EventInfo { values_changed: u.state_changed, ..EventInfo::default() },
            Err(f) => {
                let detail = events.iter().rev().find(|e| matches!(e.kind, EventKind::Failure(_)));
                let t = sim.state.t;
                EventInfo {
                    terminate: Some(match detail {
                        Some(e) => format!("{} at t = {t:.12} s ({})", f.describe(), e.message),
                        None => format!("{} at t = {t:.12} s", f.describe()),
                    }),
                    ..EventInfo::default()
                }
            }
        })
    }

    /// A guard that entered its mode at zero is armed once it has moved clear of it.
    fn completed_integrator_step(&mut self, _log: &mut dyn Log) -> ModelResult<bool> {
        if let Some(sim) = &self.sim {
            sim.arm_guards_on_the_way(&self.tau, &self.d, &mut self.arming);
        }
        Ok(false)
    }
}

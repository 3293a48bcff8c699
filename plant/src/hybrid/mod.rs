//! The hybrid automaton's `Biped`: its construction, its queries and the public API.
//!
//! Continuous modes {Flat, Toe} x {Free, Locked}, event detection on the integrator's dense output,
//! impacts, relabelling and failure guards. The submodules hold the concepts:
//!
//! * `state`: the mode labels, failures, the serialisable state and the events;
//! * `ode`: the state vector, inputs and right-hand sides of the continuous modes;
//! * `guards`: the guards, which ones a mode watches, their values and zero bands;
//! * `events`: applying events (failures, foot rotation, heel, knee and ground impacts);
//! * `advance`: the integrate-locate-apply loop ([`Biped::advance`], [`Biped::advance_to_event`]).

mod advance;
mod events;
mod guards;
mod ode;
mod state;

use std::borrow::Cow;
use std::f64::consts::PI;
use std::sync::Arc;

pub use crate::contact::GroundReaction;
use crate::contact::{self, reaction_force};
use crate::dynamics::{Constraints, Model};
use crate::kinematics::{self, coeffs, point_pos, BodyPoint, Trig};
use crate::multicontact::ContactSet;
use crate::params::{ParamError, Params};

pub use advance::{Advance, AdvanceToEvent, StuckReason};
use ode::Stage;
pub use ode::{integrate_mode, mode_accel, Input};
pub use state::{Event, EventKind, Failure, FootContact, HybridState, Knee};

/// The simulated biped: parameters, integrator tolerance, hybrid state, and what the integration
/// keeps between calls (step size, cached model and stage, logged events).
#[derive(Clone, Debug)]
pub struct Biped {
    /// Model parameters (checked again by `advance` if changed).
    pub params: Params,
    /// Integrator tolerance (relative and absolute, per state component).
    pub tol: f64,
    /// The hybrid state (plain data: the FMU serialises it).
    pub state: HybridState,
    /// The integrator's proposed next step size, s (0: choose afresh).
    h: f64,
    /// The dynamics constants of `params` once validated; rebuilt (and `params` validated again)
    /// when `params`, a pub field, changed since.
    model: Option<Arc<Model>>,
    /// The last right-hand side evaluated at the end of an accepted step (a cache: never part of
    /// the serialised state, results are the same without it).
    stage: Option<Stage>,
    /// Events logged since the last [`Biped::drain_events`].
    events: Vec<Event>,
    /// Times of the foot events (rotation, heel strike) of the last millisecond.
    foot_events: Vec<f64>,
    /// The foot is held flat at heel strikes (the Zeno guard: more than 50 foot events within a
    /// millisecond).
    zeno_hold: bool,
}

/// Recommended integrator tolerance (relative = absolute, per state component): event times of
/// the reference gait are then within ~1e-11 s of a 1e-13 reference.
pub const DEFAULT_TOL: f64 = 1e-9;

/// Tolerance of the initial-state checks for body points below the ground (accepts rounded
/// printed states), m. Geometric guards violated by less than this at a mode entry are treated as
/// being at zero (they fire only if they get worse).
pub const INIT_GEO_TOL: f64 = 1e-6;

/// Flat-foot detection tolerance on `q1`, rad.
pub const FLAT_EPS: f64 = 1e-12;

impl Biped {
    /// Validates params (`ParamError` names the variable), checks the initial state and derives
    /// the foot and knee modes from it (with zero inputs; `advance` re-checks with the real ones).
    pub fn new(params: Params, q0: [f64; 6], qd0: [f64; 6], tol: f64) -> Result<Self, ParamError> {
        params.validate()?;
        if !(tol.is_finite() && (1e-14..=1e-3).contains(&tol)) {
            return Err(ParamError::new("tol", &format!("integrator tolerance must be in [1e-14, 1e-3] (got {tol})")));
        }
        for i in 0..6 {
            if !q0[i].is_finite() {
                return Err(ParamError::new(&format!("q0[{}]", i + 1), &format!("must be finite (got {})", q0[i])));
            }
            if !qd0[i].is_finite() {
                return Err(ParamError::new(&format!("qd0[{}]", i + 1), &format!("must be finite (got {})", qd0[i])));
            }
        }
        let mut q0 = q0;
        if !(q0[0] > 0.0 && q0[0] <= PI + FLAT_EPS) {
            return Err(ParamError::new(
                "q0[1]",
                &format!(
                    "stance foot angle must be in (0, pi]: q0[1] > pi puts the heel below the ground (got {})",
                    q0[0]
                ),
            ));
        }
        if (q0[0] - PI).abs() <= FLAT_EPS {
            q0[0] = PI;
        }
        if q0[4] > 0.0 {
            return Err(ParamError::new(
                "q0[5]",
                &format!("knee angle must be <= 0 (the knee flexes backwards only; got {})", q0[4]),
            ));
        }
        let t = Trig::from_q(&q0);
        for (bp, name) in [
            (BodyPoint::Hip, "hip"),
            (BodyPoint::TorsoTop, "torso top"),
            (BodyPoint::SwingKnee, "swing knee"),
            (BodyPoint::SwingHeel, "swing heel"),
            (BodyPoint::SwingToe, "swing toe"),
        ] {
            let z = point_pos(&coeffs(&params, bp), &t)[1];
            if z < -INIT_GEO_TOL {
                return Err(ParamError::new("q0", &format!("the {name} is below the ground (z = {z:.6e} m)")));
            }
        }
        let mut b = Biped {
            params,
            tol,
            state: HybridState {
                t: 0.0,
                q: q0,
                qd: qd0,
                foot: FootContact::Toe,
                knee: Knee::Free,
                step: 0,
                toe_y: 0.0,
                last_event_time: 0.0,
                failure: None,
            },
            h: 0.0,
            model: None,
            stage: None,
            events: Vec::new(),
            foot_events: Vec::new(),
            zeno_hold: false,
        };
        // the parameters were validated above: keep the model for `advance`
        let model = Arc::new(Model::new(&b.params));
        b.model = Some(model.clone());
        let z = [0.0; 6];
        b.state.foot = b.derive_foot(&model, &z, &z);
        b.state.knee = b.derive_knee(&model, &z, &z);
        if b.state.knee == Knee::Locked && b.state.qd[4] != 0.0 {
            // q5 = 0 with qd5 > 0: the knee is striking right now (impact at t = 0)
            b.state.knee = Knee::Free;
            let mut zero = |_t: f64, _q: &[f64; 6], _qd: &[f64; 6]| ([0.0; 6], [0.0; 6]);
            if let Err(f) = b.knee_strike(&model, &mut zero) {
                b.state.failure = Some(f);
            }
        }
        Ok(b)
    }

    /// Flat when `q1 == pi` (within 1e-12), `qd1 == 0` and the flat-foot FRI is inside the foot.
    fn derive_foot(&mut self, model: &Model, tau: &[f64; 6], d: &[f64; 6]) -> FootContact {
        let s = &mut self.state;
        if (s.q[0] - PI).abs() <= FLAT_EPS && s.qd[0] == 0.0 {
            s.q[0] = PI;
            let knee = Constraints { foot: true, knee: s.knee == Knee::Locked };
            let a = model.accel(&s.q, &s.qd, tau, d, knee);
            let f = reaction_force(model, &a);
            if a.lambda_foot <= 0.0 && a.lambda_foot >= -model.params.l[0] * f[1] {
                return FootContact::Flat;
            }
        }
        FootContact::Toe
    }

    /// Knee rule at the start of a step: Free if `q5 < 0`, or `q5 = 0` and (`qd5 < 0`, or `qd5 = 0`
    /// and the free acceleration `qdd5 <= 0`); otherwise Locked.
    fn derive_knee(&self, model: &Model, tau: &[f64; 6], d: &[f64; 6]) -> Knee {
        let s = &self.state;
        if s.q[4] < 0.0 || s.qd[4] < 0.0 {
            return Knee::Free;
        }
        if s.qd[4] > 0.0 {
            return Knee::Locked;
        }
        let a = model.accel(&s.q, &s.qd, tau, d, Constraints { foot: s.foot == FootContact::Flat, knee: false });
        if a.qdd[4] <= 0.0 {
            Knee::Free
        } else {
            Knee::Locked
        }
    }

    /// Rebuilds a simulation from serialised data (no validation: the caller restores a state that
    /// was produced by a valid simulation). `h` is the integrator's step-size hint
    /// ([`Biped::step_size_hint`]); 0 or a non-finite value means "choose afresh".
    pub fn restore(params: Params, tol: f64, state: HybridState, h: f64) -> Self {
        Biped {
            params,
            tol,
            state,
            h: if h.is_finite() && h > 0.0 { h } else { 0.0 },
            model: None,
            stage: None,
            events: Vec::new(),
            foot_events: Vec::new(),
            zeno_hold: false,
        }
    }

    /// The model of the current `params` (the cached one if they did not change).
    fn model(&self) -> Cow<'_, Model> {
        match &self.model {
            Some(m) if m.params == self.params => Cow::Borrowed(&**m),
            _ => Cow::Owned(Model::new(&self.params)),
        }
    }

    /// The integrator's proposed next step size, s (0 before the first step): part of the state
    /// for bit-exact save/restore.
    pub fn step_size_hint(&self) -> f64 {
        self.h
    }

    /// The events logged since the last call, oldest first.
    pub fn drain_events(&mut self) -> Vec<Event> {
        std::mem::take(&mut self.events)
    }

    /// 3 if the knee is locked, else 1 (flat foot) or 2 (toe rotation).
    pub fn phase(&self) -> i32 {
        match (self.state.knee, self.state.foot) {
            (Knee::Locked, _) => 3,
            (Knee::Free, FootContact::Flat) => 1,
            (Knee::Free, FootContact::Toe) => 2,
        }
    }

    /// The points touching the ground: the stance foot flat (heel and toe) or on its toe; the
    /// other foot is in the air between ground collisions in this automaton.
    pub fn contact_set(&self) -> ContactSet {
        match self.state.foot {
            FootContact::Flat => ContactSet::STANCE_FLAT,
            FootContact::Toe => ContactSet::STANCE_TOE,
        }
    }

    /// Kinetic + gravity + spring energy, J, with the gravity potential in the world slope frame
    /// (zero at the world origin, so it is continuous across the relabelling).
    pub fn energy(&self) -> f64 {
        let m = self.model();
        m.energy(&self.state.q, &self.state.qd) - m.mtot * m.grav[0] * self.state.toe_y
    }

    /// Ground reaction at the current state for the given inputs.
    pub fn ground_reaction(&self, tau: &[f64; 6], d: &[f64; 6]) -> GroundReaction {
        let model = self.model();
        let s = &self.state;
        contact::ground_reaction(&model, &s.q, &s.qd, tau, d, s.foot == FootContact::Flat, s.knee == Knee::Locked)
    }

    /// Accelerations of the current mode at the current state for the given inputs.
    pub fn accelerations(&self, tau: &[f64; 6], d: &[f64; 6]) -> [f64; 6] {
        let model = self.model();
        let s = &self.state;
        mode_accel(&model, s.foot, s.knee, &s.q, &s.qd, tau, d).qdd
    }

    /// Hip position in the world slope frame (stance toe at `toe_y`).
    pub fn hip_position(&self) -> [f64; 2] {
        let h = kinematics::position(&self.params, &self.state.q, BodyPoint::Hip);
        [h[0] + self.state.toe_y, h[1]]
    }

    /// Whole-body centre of mass in the world slope frame.
    pub fn com_position(&self) -> [f64; 2] {
        let c = kinematics::com(&self.params, &self.state.q);
        [c[0] + self.state.toe_y, c[1]]
    }

    /// Position of any body point in the world slope frame.
    pub fn point_position(&self, bp: BodyPoint) -> [f64; 2] {
        let c = kinematics::position(&self.params, &self.state.q, bp);
        [c[0] + self.state.toe_y, c[1]]
    }
}

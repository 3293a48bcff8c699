//! The hybrid automaton's `Biped`: its construction, its queries and the public API.
//!
//! Continuous modes (a contact set of the four foot points x the other knee free or locked), event
//! detection on the integrator's dense output, impacts, relabelling and failure guards. The
//! submodules hold the concepts:
//!
//! * `state`: the mode labels, failures, the serialisable state and the events;
//! * `domain`: the modes and their dynamics (the paper's single support, or multi-contact);
//! * `ode`: the state vector, inputs and right-hand sides of the continuous modes;
//! * `guards`: the guard list as data, which ones a mode watches, their values and zero bands;
//! * `events`: applying events (failures, the single-support foot rotation, heel and knee strikes);
//! * `contacts`: lift-offs, touchdowns (impacts onto a selected set) and the legs' swap;
//! * `advance`: the integrate-locate-apply loop ([`Biped::advance`], [`Biped::advance_to_event`]);
//! * `exchange`: the same automaton driven by an outside integrator (FMI Model Exchange).

mod advance;
mod contacts;
mod domain;
mod events;
mod exchange;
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
use crate::multicontact::{self, ContactPoint, ContactSet};
use crate::params::{ParamError, Params};

pub use advance::{Advance, AdvanceToEvent, StuckReason, MAX_EVENTS_AT_ONE_TIME};
pub use domain::Mode;
pub use exchange::{EventUpdate, GuardArming, UNWATCHED_INDICATOR};
pub use guards::{Guard, GuardSpec, Trigger, GUARDS, GUARD_COUNT};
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
    /// The time of a heel strike that found the heel where the toe rotation had begun (no motion in
    /// between, the FRI ahead of the toe): at that instant the foot is flat and its heel's lift-off
    /// guard enters pending instead of firing (`settle`), so the motion decides (NaN: none). Like the
    /// Zeno guard's times it acts within one instant and is not part of the serialised state.
    heel_held_at: f64,
}

/// Recommended integrator tolerance (relative = absolute, per state component): event times of
/// the reference gait are then within ~1e-11 s of a 1e-13 reference.
pub const DEFAULT_TOL: f64 = 1e-9;

/// The communication step the plant is run at by default (s): its FMU's `DefaultExperiment`, the
/// `biped` master's step and the SSP's fixed-step master annotations.
pub const DEFAULT_STEP: f64 = 1e-3;

/// Tolerance of the initial-state checks for body points below the ground (accepts rounded
/// printed states), m. Geometric guards violated by less than this at a mode entry are treated as
/// being at zero (they fire only if they get worse).
pub const INIT_GEO_TOL: f64 = 1e-6;

/// Flat-foot detection tolerance on `q1`, rad.
pub const FLAT_EPS: f64 = 1e-12;

/// Speed below which a point on the ground is at rest at the initial state (part of the contact
/// set), m/s.
pub const REST_TOL: f64 = 1e-9;

impl Biped {
    /// Validates params (`ParamError` names the variable), checks the initial state and derives
    /// the contact set and the knee mode from it (with zero inputs; `advance` re-checks with the real
    /// ones): the stance toe is on the ground (the base of `q`), the stance heel if the foot is flat,
    /// and each point of the other foot that lies on the ground at rest.
    pub fn new(params: Params, q0: [f64; 6], qd0: [f64; 6], tol: f64) -> Result<Self, ParamError> {
        Self::with_contact(params, q0, qd0, tol, None)
    }

    /// [`Biped::new`] with the initial contact set given (`None`: derived from the state). A given
    /// set must hold a stance point, and each of its points must lie on the ground at rest: the
    /// error names the point and its distance or speed.
    pub fn with_contact(
        params: Params,
        q0: [f64; 6],
        qd0: [f64; 6],
        tol: f64,
        contact: Option<ContactSet>,
    ) -> Result<Self, ParamError> {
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
                    "stance foot angle must be in (0, pi]: q0[1] > pi puts the stance heel {:.6e} m below the ground (got {})",
                    params.l[0] * (q0[0] - PI).sin().abs(),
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
            (BodyPoint::SwingKnee, "other (swing) knee"),
            (BodyPoint::SwingHeel, "other (swing) foot's heel"),
            (BodyPoint::SwingToe, "other (swing) foot's toe"),
        ] {
            let z = point_pos(&coeffs(&params, bp), &t)[1];
            if z < -INIT_GEO_TOL {
                return Err(ParamError::new("q0", &format!("the {name} is {:.6e} m below the ground", -z)));
            }
        }
        let mut b = Biped {
            params,
            tol,
            state: HybridState {
                t: 0.0,
                q: q0,
                qd: qd0,
                contact: ContactSet::STANCE_TOE,
                knee: Knee::Free,
                step: 0,
                toe_y: 0.0,
                heel_y: 0.0,
                last_event_time: 0.0,
                failure: None,
            },
            h: 0.0,
            model: None,
            stage: None,
            events: Vec::new(),
            foot_events: Vec::new(),
            zeno_hold: false,
            heel_held_at: f64::NAN,
        };
        // the parameters were validated above: keep the model for `advance`
        let model = Arc::new(Model::new(&b.params));
        b.model = Some(model.clone());
        let z = [0.0; 6];
        b.state.contact = match contact {
            Some(set) => b.check_contact(&model, set)?,
            None => b.derive_contact(&model, &z, &z),
        };
        if b.state.contact.stance_code() == 1 {
            b.state.heel_y = kinematics::position(&b.params, &b.state.q, BodyPoint::StanceHeel)[0];
        }
        b.state.knee = b.derive_knee(&model, &z, &z);
        if b.state.knee == Knee::Locked && b.state.qd[4] != 0.0 {
            // q5 = 0 with qd5 > 0: the knee is striking right now (impact at t = 0)
            b.state.knee = Knee::Free;
            let mut zero = |_t: f64, _q: &[f64; 6], _qd: &[f64; 6]| ([0.0; 6], [0.0; 6]);
            let r = if b.mode().single_support().is_some() {
                b.knee_strike(&model, &mut zero)
            } else {
                b.knee_strike_multi(&model, &mut zero)
            };
            if let Err(f) = r {
                b.state.failure = Some(f);
            }
        }
        Ok(b)
    }

    /// The contact set of the initial state: the stance toe, the stance heel if the foot is flat
    /// (`derive_foot` in single support; geometrically flat and at rest in double support),
    /// and the other foot's points on the ground at rest.
    fn derive_contact(&mut self, model: &Model, tau: &[f64; 6], d: &[f64; 6]) -> ContactSet {
        let single = self.derive_foot(model, tau, d);
        let (x, xd) = multicontact::floating(&self.state.q, &self.state.qd);
        let mut other = ContactSet::EMPTY;
        for cp in [ContactPoint::OtherHeel, ContactPoint::OtherToe] {
            let k = multicontact::point_kin(&model.params, &x, &xd, cp);
            if k.pos[1].abs() <= INIT_GEO_TOL && k.vel[0].abs() <= REST_TOL && k.vel[1].abs() <= REST_TOL {
                other = other.union(ContactSet::of(&[cp]));
            }
        }
        if other.is_empty() {
            return single;
        }
        let s = &self.state;
        let flat = (s.q[0] - PI).abs() <= FLAT_EPS && s.qd[0] == 0.0;
        ContactSet::from_codes(if flat { 3 } else { 2 }, other.other_code())
    }

    /// Checks a given initial contact set against the state: each of its points on the ground (within
    /// [`INIT_GEO_TOL`]) and at rest (within [`REST_TOL`]).
    fn check_contact(&mut self, model: &Model, set: ContactSet) -> Result<ContactSet, ParamError> {
        if set.stance_code() == 0 {
            return Err(ParamError::new(
                "contact0[1]",
                "the stance foot must touch the ground (its toe is the base of q): code 1, 2 or 3",
            ));
        }
        let (x, xd) = multicontact::floating(&self.state.q, &self.state.qd);
        for cp in set.points() {
            let k = multicontact::point_kin(&model.params, &x, &xd, cp);
            let foot = if cp.on_stance_foot() { "contact0[1]" } else { "contact0[2]" };
            let name = contacts::point_name(cp);
            if k.pos[1].abs() > INIT_GEO_TOL {
                let side = if k.pos[1] > 0.0 { "above" } else { "below" };
                return Err(ParamError::new(
                    foot,
                    &format!("the {name} is in the contact set but {:.6e} m {side} the ground", k.pos[1].abs()),
                ));
            }
            let v = k.vel[0].hypot(k.vel[1]);
            if v > REST_TOL {
                return Err(ParamError::new(
                    foot,
                    &format!("the {name} is in the contact set but moves at {v:.6e} m/s (a contact point is at rest)"),
                ));
            }
        }
        Ok(set)
    }

    /// The stance foot's points on the ground: flat when `q1 == pi` (within 1e-12), `qd1 == 0` and
    /// the flat-foot FRI is inside the foot; on its heel alone if the FRI is behind the heel; else on
    /// its toe.
    fn derive_foot(&mut self, model: &Model, tau: &[f64; 6], d: &[f64; 6]) -> ContactSet {
        let s = &mut self.state;
        if (s.q[0] - PI).abs() <= FLAT_EPS && s.qd[0] == 0.0 {
            s.q[0] = PI;
            let knee = Constraints { foot: true, knee: s.knee == Knee::Locked };
            let a = model.accel(&s.q, &s.qd, tau, d, knee);
            let f = reaction_force(model, &a);
            if a.lambda_foot < -model.params.l[0] * f[1] && f[1] > 0.0 {
                return ContactSet::of(&[ContactPoint::StanceHeel]);
            }
            if a.lambda_foot <= 0.0 && a.lambda_foot >= -model.params.l[0] * f[1] {
                return ContactSet::STANCE_FLAT;
            }
        }
        ContactSet::STANCE_TOE
    }

    /// Knee rule at the start of a step: Free if `q5 < 0`, or `q5 = 0` and (`qd5 < 0`, or `qd5 = 0`
    /// and the free acceleration `qdd5 <= 0` in the current contact set); otherwise Locked.
    /// In double support a straight knee at rest is locked (the closed chain is singular there with
    /// a free knee; the kit keeps the other knee locked from the knee strike to the legs' swap).
    fn derive_knee(&self, model: &Model, tau: &[f64; 6], d: &[f64; 6]) -> Knee {
        let s = &self.state;
        if s.q[4] < 0.0 || s.qd[4] < 0.0 {
            return Knee::Free;
        }
        if s.qd[4] > 0.0 || s.contact.is_double_support() {
            return Knee::Locked;
        }
        let free = Mode { set: s.contact, knee: Knee::Free };
        if domain::mode_accel_of(model, free, &s.q, &s.qd, tau, d).qdd()[4] <= 0.0 {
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
            heel_held_at: f64::NAN,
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

    /// The `phase` code of the current mode ([`Mode::phase`]): 1 stance foot flat, 2 stance foot
    /// rotating (on its toe or heel), 3 single support with the knee locked, 4 double support with
    /// the other knee locked, 5 double support with the other knee free.
    pub fn phase(&self) -> i32 {
        self.mode().phase()
    }

    /// The points touching the ground.
    pub fn contact_set(&self) -> ContactSet {
        self.state.contact
    }

    /// Kinetic + gravity + spring energy, J, with the gravity potential in the world slope frame
    /// (zero at the world origin, so it is continuous across the relabelling).
    pub fn energy(&self) -> f64 {
        let m = self.model();
        let s = &self.state;
        if s.contact.contains(ContactPoint::StanceToe) || !s.contact.contains(ContactPoint::StanceHeel) {
            return m.energy(&s.q, &s.qd) - m.mtot * m.grav[0] * s.toe_y;
        }
        let (pos, vel) = self.base_world();
        let (mut x, mut xd) = multicontact::floating(&s.q, &s.qd);
        x[..2].copy_from_slice(&pos);
        xd[..2].copy_from_slice(&vel);
        multicontact::floating_energy(&m, &x, &xd)
    }

    /// Ground reaction on the stance foot at the current state for the given inputs (single
    /// support; [`Biped::contact_forces`] has every point's force in any set).
    pub fn ground_reaction(&self, tau: &[f64; 6], d: &[f64; 6]) -> GroundReaction {
        let model = self.model();
        let s = &self.state;
        let flat = s.contact.stance_code() == 3;
        contact::ground_reaction(&model, &s.q, &s.qd, tau, d, flat, s.knee == Knee::Locked)
    }

    /// Accelerations of the current mode at the current state for the given inputs.
    pub fn accelerations(&self, tau: &[f64; 6], d: &[f64; 6]) -> [f64; 6] {
        let model = self.model();
        let s = &self.state;
        domain::mode_accel_of(&model, self.mode(), &s.q, &s.qd, tau, d).qdd()
    }

    /// Hip position in the world slope frame (stance toe at `toe_y`).
    pub fn hip_position(&self) -> [f64; 2] {
        self.point_position(BodyPoint::Hip)
    }

    /// Whole-body centre of mass in the world slope frame.
    pub fn com_position(&self) -> [f64; 2] {
        let c = kinematics::com(&self.params, &self.state.q);
        let (b, _) = self.base_world();
        [c[0] + b[0], c[1] + b[1]]
    }

    /// Position of any body point in the world slope frame.
    pub fn point_position(&self, bp: BodyPoint) -> [f64; 2] {
        let c = kinematics::position(&self.params, &self.state.q, bp);
        let (b, _) = self.base_world();
        [c[0] + b[0], c[1] + b[1]]
    }
}

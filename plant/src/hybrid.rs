//! The hybrid automaton: continuous modes {Flat, Toe} x {Free, Locked}, event detection on the
//! integrator's dense output, impacts, relabelling and failure guards.

use std::borrow::Cow;
use std::f64::consts::PI;
use std::sync::Arc;

use crate::contact::{self, reaction_force};
pub use crate::contact::GroundReaction;
use crate::dynamics::{Accel, Constraints, Model, StateTerms};
use crate::impact;
use crate::integrate::{dp_step, find_root, DenseStep, Dopri5, Method, StepError};
use crate::kinematics::{self, abs_angles, coeffs, point_pos, BodyPoint, Trig};
use crate::params::{ParamError, Params};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FootContact {
    /// Stance foot flat on the ground (`q1 = pi`, `qd1 = 0`).
    Flat,
    /// Stance foot rotating about its toe (`q1` free, unactuated).
    Toe,
}

impl FootContact {
    /// 0 = Flat, 1 = Toe.
    pub fn code(self) -> u8 {
        match self {
            FootContact::Flat => 0,
            FootContact::Toe => 1,
        }
    }
    pub fn from_code(c: u8) -> Option<Self> {
        match c {
            0 => Some(FootContact::Flat),
            1 => Some(FootContact::Toe),
            _ => None,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Knee {
    Free,
    /// Swing knee held straight by the lock (`q5 = 0`, eq. 5).
    Locked,
}

impl Knee {
    /// 0 = Free, 1 = Locked.
    pub fn code(self) -> u8 {
        match self {
            Knee::Free => 0,
            Knee::Locked => 1,
        }
    }
    pub fn from_code(c: u8) -> Option<Self> {
        match c {
            0 => Some(Knee::Free),
            1 => Some(Knee::Locked),
            _ => None,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Failure {
    Fall,
    Scuff,
    LiftOff,
    Slip,
    HeelRotation,
    HeelFirstContact,
    ImpactInfeasible,
}

impl Failure {
    pub const ALL: [Failure; 7] = [
        Failure::Fall,
        Failure::Scuff,
        Failure::LiftOff,
        Failure::Slip,
        Failure::HeelRotation,
        Failure::HeelFirstContact,
        Failure::ImpactInfeasible,
    ];
    /// 1..=7 in declaration order (0 means "no failure").
    pub fn code(self) -> i32 {
        match self {
            Failure::Fall => 1,
            Failure::Scuff => 2,
            Failure::LiftOff => 3,
            Failure::Slip => 4,
            Failure::HeelRotation => 5,
            Failure::HeelFirstContact => 6,
            Failure::ImpactInfeasible => 7,
        }
    }
    pub fn from_code(c: i32) -> Option<Self> {
        Failure::ALL.iter().copied().find(|f| f.code() == c)
    }
    pub fn describe(self) -> &'static str {
        match self {
            Failure::Fall => "fall: hip below fall_height, or torso top or swing knee below the ground",
            Failure::Scuff => "scuff: swing foot touched the ground with the knee free, or behind the stance toe",
            Failure::LiftOff => "lift-off: normal ground force at the stance foot reached zero",
            Failure::Slip => "slip: tangential ground force exceeded mu times the normal force",
            Failure::HeelRotation => "heel rotation: the FRI passed behind the stance heel",
            Failure::HeelFirstContact => "heel-first ground contact of the swing foot (not modelled)",
            Failure::ImpactInfeasible => "infeasible impact: negative normal impulse or the rear foot pulled into the ground",
        }
    }
}

/// Plain data, all pub, so the FMU can serialise it field by field.
#[derive(Clone, Debug, PartialEq)]
pub struct HybridState {
    pub t: f64,
    pub q: [f64; 6],
    pub qd: [f64; 6],
    pub foot: FootContact,
    pub knee: Knee,
    /// Ground collisions so far.
    pub step: u32,
    /// World position of the stance toe along the slope, m.
    pub toe_y: f64,
    pub last_event_time: f64,
    pub failure: Option<Failure>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EventKind {
    FootRotation,
    HeelContact,
    KneeStrike,
    GroundCollision,
    Failure(Failure),
}

#[derive(Clone, Debug)]
pub struct Event {
    pub t: f64,
    pub kind: EventKind,
    pub message: String,
}

// ---- guards -----------------------------------------------------------------------------------

const NG: usize = 11;
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum G {
    FootRotation = 0,
    HeelRotation = 1,
    HeelContact = 2,
    KneeStrike = 3,
    SwingHeel = 4,
    SwingToe = 5,
    Hip = 6,
    TorsoTop = 7,
    SwingKnee = 8,
    LiftOff = 9,
    Slip = 10,
}
const GUARDS: [G; NG] = [
    G::FootRotation,
    G::HeelRotation,
    G::HeelContact,
    G::KneeStrike,
    G::SwingHeel,
    G::SwingToe,
    G::Hip,
    G::TorsoTop,
    G::SwingKnee,
    G::LiftOff,
    G::Slip,
];
/// Order in which guards already violated at a mode entry are handled (failures first).
const ENTRY_PRIORITY: [G; NG] = [
    G::Hip,
    G::TorsoTop,
    G::SwingKnee,
    G::LiftOff,
    G::HeelRotation,
    G::Slip,
    G::SwingHeel,
    G::SwingToe,
    G::HeelContact,
    G::KneeStrike,
    G::FootRotation,
];

#[derive(Clone, Copy, Debug)]
enum GState {
    Inactive,
    /// Last sample `(t, g)` with `g > eps`.
    Armed(f64, f64),
    /// `g <= eps` but not below the reference level `r <= 0` by more than `eps`, last seen in this
    /// band at time `t`: the direction is not known yet.
    Pending(f64, f64),
}

/// The state vector `y = [q; qd]`.
type Y = [f64; 12];

fn split(y: &Y) -> ([f64; 6], [f64; 6]) {
    let mut q = [0.0; 6];
    let mut qd = [0.0; 6];
    q.copy_from_slice(&y[..6]);
    qd.copy_from_slice(&y[6..]);
    (q, qd)
}

fn join(q: &[f64; 6], qd: &[f64; 6]) -> Y {
    let mut y = [0.0; 12];
    y[..6].copy_from_slice(q);
    y[6..].copy_from_slice(qd);
    y
}

pub type Input<'a> = dyn FnMut(f64, &[f64; 6], &[f64; 6]) -> ([f64; 6], [f64; 6]) + 'a;

fn cons_of(foot: FootContact, knee: Knee) -> Constraints {
    Constraints { foot: foot == FootContact::Flat, knee: knee == Knee::Locked }
}

/// Constrained accelerations of a continuous mode.
pub fn mode_accel(model: &Model, foot: FootContact, knee: Knee, q: &[f64; 6], qd: &[f64; 6], tau: &[f64; 6], d: &[f64; 6]) -> Accel {
    model.accel(q, qd, tau, d, cons_of(foot, knee))
}

#[inline]
fn rhs12(model: &Model, cons: Constraints, input: &mut Input<'_>, t: f64, y: &Y, dy: &mut Y) {
    let (q, qd) = split(y);
    let (tau, d) = input(t, &q, &qd);
    let a = model.accel(&q, &qd, &tau, &d, cons);
    deriv_from(&a, &qd, cons, dy);
}

/// A right-hand side evaluation kept with its input-independent terms: the FSAL stage at the
/// end of the last accepted step. The next `advance` (a communication step later, with new
/// inputs) starts from the same state, and [`Model::accel_with`] gives the accelerations there
/// for the new inputs from these terms bit for bit as a full evaluation would, at the cost of
/// two triangular solves. (The terms are a function of the state alone, [`Trig::new`] included,
/// so a state restored without them continues with the same bits.)
#[derive(Clone, Debug, Default)]
struct Stage {
    t: f64,
    y: Y,
    terms: StateTerms,
    acc: Accel,
}

/// Right-hand side that also records the evaluation in `stage` (for reuse by the guards at the
/// step end and by the restart at the next communication point).
#[inline]
fn rhs12_stage(model: &Model, cons: Constraints, input: &mut Input<'_>, t: f64, y: &Y, dy: &mut Y, stage: &mut Option<Stage>) {
    let (q, qd) = split(y);
    let (tau, d) = input(t, &q, &qd);
    // filled in place (a stage is large, and this is on the hot path)
    let st = stage.get_or_insert_with(Stage::default);
    st.t = t;
    st.y = *y;
    model.state_terms_into(&q, &qd, cons, &mut st.terms);
    st.acc = model.accel_with(&st.terms, &tau, &d);
    deriv_from(&st.acc, &qd, cons, dy);
}

#[inline]
fn deriv_from(a: &Accel, qd: &[f64; 6], cons: Constraints, dy: &mut Y) {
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
    let cons = cons_of(foot, knee);
    let mut f = |t: f64, y: &Y, dy: &mut Y| rhs12(&model, cons, input, t, y, dy);
    let (_, y, _, n) = crate::integrate::solve(&mut f, 0.0, join(&q0, &qd0), t_end, tol, None)?;
    let (q, qd) = split(&y);
    Ok((q, qd, n))
}

#[derive(Clone, Debug)]
pub struct Biped {
    pub params: Params,
    /// Integrator tolerance (relative and absolute, per state component).
    pub tol: f64,
    pub state: HybridState,
    h: f64,
    /// The dynamics constants of `params` once validated; rebuilt (and `params` validated again)
    /// when `params`, a pub field, changed since.
    model: Option<Arc<Model>>,
    /// The last right-hand side evaluated at the end of an accepted step (a cache: never part of
    /// the serialised state, results are the same without it).
    stage: Option<Stage>,
    events: Vec<Event>,
    foot_events: Vec<f64>,
    zeno_hold: bool,
    stop_on_event: bool,
}

/// Recommended integrator tolerance (relative = absolute, per state component): event times of
/// the reference gait are then within ~1e-11 s of a 1e-13 reference.
pub const DEFAULT_TOL: f64 = 1e-9;

/// Zero band of the geometric guards (m, rad).
const GEO_EPS: f64 = 1e-12;
/// Tolerance of the initial-state checks for body points below the ground (accepts rounded
/// printed states), m. Geometric guards violated by less than this at a mode entry are treated as
/// being at zero (they fire only if they get worse).
pub const INIT_GEO_TOL: f64 = 1e-6;

/// Pending band of a guard (its "zero").
fn eps(model: &Model, g: G) -> f64 {
    let w = model.mtot * model.p.g0;
    match g {
        G::FootRotation | G::HeelRotation => 1e-9 * w * model.p.l[0],
        G::LiftOff | G::Slip => 1e-9 * w,
        _ => GEO_EPS,
    }
}

/// [`eps`] of every guard.
fn guard_eps(model: &Model) -> [f64; NG] {
    GUARDS.map(|g| eps(model, g))
}

fn is_geometric(g: G) -> bool {
    !matches!(g, G::FootRotation | G::HeelRotation | G::LiftOff | G::Slip)
}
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
            return Err(ParamError::new("q0[1]", &format!("stance foot angle must be in (0, pi]: q0[1] > pi puts the heel below the ground (got {})", q0[0])));
        }
        if (q0[0] - PI).abs() <= FLAT_EPS {
            q0[0] = PI;
        }
        if q0[4] > 0.0 {
            return Err(ParamError::new("q0[5]", &format!("knee angle must be <= 0 (the knee flexes backwards only; got {})", q0[4])));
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
            stop_on_event: false,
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
            if a.lambda_foot <= 0.0 && a.lambda_foot >= -model.p.l[0] * f[1] {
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
            stop_on_event: false,
        }
    }

    /// The model of the current `params` for `advance`: the cached one, or, if `params` changed,
    /// a new one (`None` if they are not valid).
    fn advance_model(&mut self) -> Option<Arc<Model>> {
        match &self.model {
            Some(m) if m.p == self.params => Some(m.clone()),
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

    /// The model of the current `params` (the cached one if they did not change).
    fn model(&self) -> Cow<'_, Model> {
        match &self.model {
            Some(m) if m.p == self.params => Cow::Borrowed(&**m),
            _ => Cow::Owned(Model::new(&self.params)),
        }
    }

    /// The integrator's proposed next step size, s (0 before the first step): part of the state
    /// for bit-exact save/restore.
    pub fn step_size_hint(&self) -> f64 {
        self.h
    }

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

    /// Kinetic + gravity + spring energy, J, with the gravity potential in the world slope frame
    /// (zero at the world origin, so it is continuous across the relabelling).
    pub fn energy(&self) -> f64 {
        let m = self.model();
        m.energy(&self.state.q, &self.state.qd) - m.mtot * m.grav[0] * self.state.toe_y
    }

    /// Like [`Biped::advance`], but stops right after the first event (discrete transition) on the
    /// way; returns `Ok(Some(kind))` then, `Ok(None)` on reaching `t_end`.
    pub fn advance_to_event(&mut self, t_end: f64, input: &mut Input<'_>) -> Result<Option<EventKind>, Failure> {
        let n0 = self.events.len();
        self.stop_on_event = true;
        let r = self.advance(t_end, input);
        self.stop_on_event = false;
        r?;
        Ok(self.events.get(n0).map(|e| e.kind))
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

    fn log(&mut self, kind: EventKind, message: String) {
        self.events.push(Event { t: self.state.t, kind, message });
    }

    fn fail(&mut self, f: Failure, detail: String) -> Result<(), Failure> {
        self.state.failure = Some(f);
        self.state.last_event_time = self.state.t;
        self.log(EventKind::Failure(f), format!("{}: {}", f.describe(), detail));
        Err(f)
    }

    fn active(&self, g: G) -> bool {
        let s = &self.state;
        match g {
            G::FootRotation | G::HeelRotation => s.foot == FootContact::Flat,
            G::HeelContact => s.foot == FootContact::Toe,
            G::KneeStrike => s.knee == Knee::Free,
            _ => true,
        }
    }

    /// All guard values at `(t, y)` in the current mode (safe side > 0).
    fn guards(&self, model: &Model, input: &mut Input<'_>, t: f64, y: &Y) -> [f64; NG] {
        self.eval(model, input, t, y).0
    }

    /// The kept stage if it was evaluated at `y` with constraints `cons`.
    fn kept_stage(&self, cons: Constraints, y: &Y) -> Option<&Stage> {
        self.stage.as_ref().filter(|st| st.terms.cons == cons && st.y == *y)
    }

    /// Guard values and accelerations at `(t, y)` in the current mode (from the kept stage if it
    /// was evaluated at `y` in this mode: the same values, cheaper).
    fn eval(&self, model: &Model, input: &mut Input<'_>, t: f64, y: &Y) -> ([f64; NG], Accel) {
        let s = &self.state;
        let (q, qd) = split(y);
        let (tau, d) = input(t, &q, &qd);
        let cons = cons_of(s.foot, s.knee);
        let a = match self.kept_stage(cons, y) {
            Some(st) => model.accel_with(&st.terms, &tau, &d),
            None => model.accel(&q, &qd, &tau, &d, cons),
        };
        (self.guards_from(model, &q, &a), a)
    }

    /// Guard values from an evaluated acceleration of the current mode.
    fn guards_from(&self, model: &Model, q: &[f64; 6], a: &Accel) -> [f64; NG] {
        let f = reaction_force(model, a);
        let tr = &a.trig;
        let p = &model.p;
        let z = |bp: BodyPoint| point_pos(&coeffs(p, bp), tr)[1];
        let mut g = [f64::INFINITY; NG];
        let lam = a.lambda_foot;
        let rot_bias = if self.zeno_hold { 1e-6 * model.mtot * p.g0 * p.l[0] } else { 0.0 };
        g[G::FootRotation as usize] = -lam + rot_bias;
        g[G::HeelRotation as usize] = lam + p.l[0] * f[1];
        g[G::HeelContact as usize] = PI - q[0];
        g[G::KneeStrike as usize] = -q[4];
        g[G::SwingHeel as usize] = z(BodyPoint::SwingHeel);
        g[G::SwingToe as usize] = z(BodyPoint::SwingToe);
        g[G::Hip as usize] = z(BodyPoint::Hip) - p.fall_height;
        g[G::TorsoTop as usize] = z(BodyPoint::TorsoTop);
        g[G::SwingKnee as usize] = z(BodyPoint::SwingKnee);
        g[G::LiftOff as usize] = f[1];
        g[G::Slip as usize] = p.mu * f[1] - f[0].abs();
        if !a.ok {
            g = [f64::NAN; NG];
        }
        g
    }

    /// Integrate to `t_end` with the input function (`tau[0]` ignored), applying every event on the
    /// way. Returns `Ok(())` on reaching `t_end`, or `Err(failure)` after stopping at the failure
    /// time (`state.t` = that time, `state.failure` set). Calling again after a failure returns the
    /// failure at once. Defensive behaviour: a non-finite `t_end` or state does nothing; if the
    /// integration cannot proceed (non-finite inputs make the step size underflow) the state is kept
    /// at the last good time (`state.t < t_end`) and `Ok(())` is returned.
    pub fn advance(&mut self, t_end: f64, input: &mut Input<'_>) -> Result<(), Failure> {
        if let Some(f) = self.state.failure {
            return Err(f);
        }
        let s = &self.state;
        if !t_end.is_finite() || !s.t.is_finite() || s.q.iter().chain(s.qd.iter()).any(|v| !v.is_finite()) || t_end <= s.t {
            return Ok(());
        }
        let Some(model) = self.advance_model() else {
            return Ok(());
        };
        let model = &*model;
        let dp = Dopri5::new(self.tol);
        let eps = guard_eps(model);
        let n0 = self.events.len();
        let mut g_start = self.settle(model, input)?;
        if self.stop_on_event && self.events.len() > n0 {
            return Ok(());
        }
        // safeguard against event loops that make no progress in time
        let mut same_time = 0u32;
        let mut last_event_t = f64::NAN;
        let mut st = DenseStep::default();
        'segment: while self.state.t < t_end {
            let cons = cons_of(self.state.foot, self.state.knee);
            let mut t = self.state.t;
            let mut y = join(&self.state.q, &self.state.qd);
            let mut k1 = [0.0; 12];
            let (g0, acc0) = g_start;
            deriv_from(&acc0, &self.state.qd, cons, &mut k1);
            if !acc0.ok || !k1.iter().all(|v| v.is_finite()) {
                return Ok(()); // keep the state
            }
            if !(self.h > 0.0 && self.h.is_finite()) {
                let mut f = |tt: f64, yy: &Y, dy: &mut Y| rhs12(model, cons, input, tt, yy, dy);
                self.h = dp.initial_step(&mut f, t, &y, &k1);
            }
            // guard states at the segment start
            let mut gs = [GState::Inactive; NG];
            for &g in GUARDS.iter() {
                if self.active(g) {
                    let v = g0[g as usize];
                    gs[g as usize] = if v > eps[g as usize] { GState::Armed(t, v) } else { GState::Pending(t, v.min(0.0)) };
                }
            }
            loop {
                // the right-hand sides record themselves in `self.stage`: the last one evaluated is
                // the FSAL stage at the step's end, kept for the guards there and for the restart
                let h_next = {
                    let stage = &mut self.stage;
                    let mut f = |tt: f64, yy: &Y, dy: &mut Y| rhs12_stage(model, cons, input, tt, yy, dy, stage);
                    match dp.step(&mut f, t, &y, &k1, self.h, t_end - t, &mut st) {
                        Ok(h_next) => h_next,
                        Err(_) => {
                            self.state.t = t;
                            let (q, qd) = split(&y);
                            self.state.q = q;
                            self.state.qd = qd;
                            return Ok(());
                        }
                    }
                };
                // a step in which a guard fires is located on the 4th-order dense output: a step by
                // the short-step method (`Method::Rk4`) is redone by Dormand-Prince first
                let gs_start = gs;
                let fired = loop {
                    // sample the guards on the dense output (the end, and the middle of steps longer than 2.5 ms)
                    let ns = if st.h > 2.5e-3 { 2 } else { 1 };
                    let mut fired: Option<(f64, G)> = None;
                    for js in 1..=ns {
                        let ts = if js == ns { st.t1() } else { st.t0 + st.h * js as f64 / ns as f64 };
                        let ys = st.eval(ts);
                        let gv = match &self.stage {
                            Some(l) if js == ns && l.t == ts && l.y == ys => {
                                let (q, _) = split(&ys);
                                self.guards_from(model, &q, &l.acc)
                            }
                            _ => self.guards(model, input, ts, &ys),
                        };
                        for &g in GUARDS.iter() {
                            let k = g as usize;
                            let v = gv[k];
                            let eps = eps[k];
                            match gs[k] {
                                GState::Inactive => {}
                                GState::Pending(tp, vr) => {
                                    if v > eps {
                                        gs[k] = GState::Armed(ts, v);
                                    } else if v >= vr - eps {
                                        gs[k] = GState::Pending(ts, vr);
                                    } else {
                                        // left the zero band on the wrong side: fires where it started
                                        if fired.map_or(true, |(tf, _)| tp < tf) {
                                            fired = Some((tp, g));
                                        }
                                    }
                                }
                                GState::Armed(ta, va) => {
                                    if v <= 0.0 {
                                        let mut gf = |tt: f64| {
                                            let yy = st.eval(tt);
                                            self.guards(model, input, tt, &yy)[k]
                                        };
                                        let r = find_root(&mut gf, ta, ts, va, v, 1e-13);
                                        if fired.map_or(true, |(tf, _)| r.t_hi < tf) {
                                            fired = Some((r.t_hi, g));
                                        }
                                    } else if v > eps {
                                        gs[k] = GState::Armed(ts, v);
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
                        let mut f = |tt: f64, yy: &Y, dy: &mut Y| rhs12_stage(model, cons, input, tt, yy, dy, stage);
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
                        let mut f = |tt: f64, yy: &Y, dy: &mut Y| rhs12(model, cons, input, tt, yy, dy);
                        let mut short = DenseStep::default();
                        dp_step(&mut f, st.t0, &st.y0, &k1, te - st.t0, &mut short);
                        if short.y1.iter().all(|v| v.is_finite()) { short.y1 } else { st.eval(te) }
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
                        if same_time > 1000 {
                            // no progress: keep the state (documented defensive behaviour)
                            return Ok(());
                        }
                    } else {
                        same_time = 0;
                        last_event_t = te;
                    }
                    self.apply(model, input, g)?;
                    g_start = self.settle(model, input)?;
                    if self.stop_on_event {
                        return Ok(());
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
        Ok(())
    }

    /// Handles guards that are already violated at a mode entry (immediate events). Returns the
    /// guard values at the settled state.
    fn settle(&mut self, model: &Model, input: &mut Input<'_>) -> Result<([f64; NG], Accel), Failure> {
        // a heel on the ground (toe phase, q1 = pi, not lifting) that the free dynamics would push
        // into the ground is an active heel contact
        if self.state.foot == FootContact::Toe && (self.state.q[0] - PI).abs() <= FLAT_EPS && self.state.qd[0] >= 0.0 {
            let (tau, d) = self.inputs_now(input);
            let held = model.accel(&self.state.q, &self.state.qd, &tau, &d, Constraints { foot: true, knee: self.state.knee == Knee::Locked });
            // clearly pressed (the holding moment is below the zero band); inside the band the
            // pending heel-contact guard decides from the motion
            if self.state.qd[0] > 0.0 || held.lambda_foot < -eps(model, G::FootRotation) {
                self.state.last_event_time = self.state.t;
                self.heel_contact(model, input)?;
            }
        }
        for _ in 0..16 {
            let y = join(&self.state.q, &self.state.qd);
            let (gv, acc) = self.eval(model, input, self.state.t, &y);
            let mut hit = None;
            for &g in ENTRY_PRIORITY.iter() {
                let thr = if is_geometric(g) { INIT_GEO_TOL } else { eps(model, g) };
                if self.active(g) && gv[g as usize] < -thr {
                    hit = Some(g);
                    break;
                }
            }
            match hit {
                None => return Ok((gv, acc)),
                Some(g) => self.apply(model, input, g)?,
            }
        }
        let y = join(&self.state.q, &self.state.qd);
        Ok(self.eval(model, input, self.state.t, &y))
    }

    fn inputs_now(&self, input: &mut Input<'_>) -> ([f64; 6], [f64; 6]) {
        let (tau, d) = input(self.state.t, &self.state.q, &self.state.qd);
        (tau, d)
    }

    /// Applies the event of guard `g` at the current state.
    fn apply(&mut self, model: &Model, input: &mut Input<'_>, g: G) -> Result<(), Failure> {
        let t = self.state.t;
        self.state.last_event_time = t;
        let p = model.p.clone();
        match g {
            G::Hip => {
                let z = self.point_position(BodyPoint::Hip)[1];
                self.fail(Failure::Fall, format!("hip height {z:.4} m below fall_height {}", p.fall_height))
            }
            G::TorsoTop => self.fail(Failure::Fall, "torso top reached the ground".into()),
            G::SwingKnee => self.fail(Failure::Fall, "swing knee reached the ground".into()),
            G::LiftOff => self.fail(Failure::LiftOff, "normal force reached 0".into()),
            G::Slip => {
                let (tau, d) = self.inputs_now(input);
                let r = self.ground_reaction(&tau, &d);
                self.fail(Failure::Slip, format!("|F_t| = {:.3} N > mu F_n = {:.3} N", r.f_t.abs(), p.mu * r.f_n))
            }
            G::HeelRotation => self.fail(Failure::HeelRotation, "FRI behind the heel".into()),
            G::FootRotation => {
                self.state.foot = FootContact::Toe;
                self.zeno_hold = false;
                self.note_foot_event();
                self.log(EventKind::FootRotation, "FRI passed the toe: stance foot starts rotating about the toe".into());
                Ok(())
            }
            G::HeelContact => self.heel_contact(model, input),
            G::KneeStrike => self.knee_strike(model, input),
            G::SwingHeel | G::SwingToe => {
                let which = if g == G::SwingHeel { "heel" } else { "toe" };
                if self.state.knee == Knee::Free {
                    return self.fail(Failure::Scuff, format!("swing {which} touched the ground with the knee free"));
                }
                let toe = kinematics::position(&p, &self.state.q, BodyPoint::SwingToe);
                if toe[0] <= 0.0 {
                    return self.fail(Failure::Scuff, format!("swing {which} touched the ground behind the stance toe (y = {:.4} m)", toe[0]));
                }
                let th6 = abs_angles(&self.state.q)[5];
                if impact::wrap_pi(th6) > 0.0 {
                    return self.fail(Failure::HeelFirstContact, format!("swing foot angle theta6 = {:.4} rad > 0", impact::wrap_pi(th6)));
                }
                self.ground_collision(model, input)
            }
        }
    }

    fn note_foot_event(&mut self) {
        let t = self.state.t;
        self.foot_events.retain(|&te| t - te < 1e-3);
        self.foot_events.push(t);
    }

    fn heel_contact(&mut self, model: &Model, input: &mut Input<'_>) -> Result<(), Failure> {
        let s = &mut self.state;
        s.q[0] = PI;
        let qd1 = s.qd[0];
        let pr = match impact::heel_strike(model, &s.q, &s.qd, s.knee == Knee::Locked) {
            Some(p) => p,
            None => return self.fail(Failure::ImpactInfeasible, "singular heel-strike impact".into()),
        };
        self.state.qd = pr.qd;
        self.state.qd[0] = 0.0;
        self.note_foot_event();
        let (tau, d) = self.inputs_now(input);
        let a = model.accel(&self.state.q, &self.state.qd, &tau, &d, Constraints { foot: true, knee: self.state.knee == Knee::Locked });
        let f = reaction_force(model, &a);
        let lam = a.lambda_foot;
        let eps = eps(model, G::FootRotation);
        let zeno = self.foot_events.len() > 50;
        if zeno && !self.zeno_hold {
            self.zeno_hold = true;
        }
        let msg = format!(
            "heel strike (qd1- = {qd1:.4e} rad/s, heel moment impulse {:.4e} N m s, stance normal impulse {:.4e} N s), FRI {:.4} m",
            pr.impulse[0],
            pr.ground[1],
            lam / f[1]
        );
        if lam < -p_l0(model) * f[1] - eps {
            self.log(EventKind::HeelContact, msg);
            return self.fail(Failure::HeelRotation, "FRI behind the heel right after heel strike".into());
        }
        if lam > eps && !self.zeno_hold {
            self.state.foot = FootContact::Toe;
            self.log(EventKind::HeelContact, format!("{msg}; FRI ahead of the toe: stays in toe rotation with qd1 = 0"));
        } else {
            self.state.foot = FootContact::Flat;
            let z = if self.zeno_hold { " (Zeno guard: held flat)" } else { "" };
            self.log(EventKind::HeelContact, format!("{msg}; foot flat{z}"));
        }
        Ok(())
    }

    fn knee_strike(&mut self, model: &Model, _input: &mut Input<'_>) -> Result<(), Failure> {
        let s = &mut self.state;
        s.q[4] = 0.0;
        let qd5 = s.qd[4];
        let flat = s.foot == FootContact::Flat;
        let mut pr = match impact::knee_strike(model, &s.q, &s.qd, flat) {
            Some(p) => p,
            None => return self.fail(Failure::ImpactInfeasible, "singular knee-strike impact".into()),
        };
        let mut note = String::new();
        if flat {
            let l1 = model.p.l[0];
            if pr.impulse[0] > 0.0 {
                // the impulse would have to pull the heel down: the heel lifts instead
                pr = match impact::knee_strike(model, &self.state.q, &self.state.qd, false) {
                    Some(p) => p,
                    None => return self.fail(Failure::ImpactInfeasible, "singular knee-strike impact".into()),
                };
                self.state.foot = FootContact::Toe;
                note = "; the impulse lifts the heel: toe rotation".into();
            } else if pr.impulse[0] < -l1 * pr.ground[1] {
                note = "; impulse moment behind the heel (logged only)".into();
            }
        }
        self.state.qd = pr.qd;
        self.state.qd[4] = 0.0;
        self.state.knee = Knee::Locked;
        self.log(
            EventKind::KneeStrike,
            format!("knee strike (qd5- = {qd5:.4} rad/s, lock impulse {:.4e} N m s, stance normal impulse {:.4e} N s){note}", pr.impulse[4], pr.ground[1]),
        );
        Ok(())
    }

    fn ground_collision(&mut self, model: &Model, input: &mut Input<'_>) -> Result<(), Failure> {
        let p = &model.p;
        let (q, qd) = (self.state.q, self.state.qd);
        let col = match impact::ground_collision(model, &q, &qd) {
            Some(c) => c,
            None => return self.fail(Failure::ImpactInfeasible, "singular ground-collision impact".into()),
        };
        let w = model.mtot * p.g0;
        if col.impulse[1] < -1e-12 * w {
            return self.fail(Failure::ImpactInfeasible, format!("negative normal impulse {:.4e} N s", col.impulse[1]));
        }
        if col.old_toe_vz < -1e-9 {
            return self.fail(Failure::ImpactInfeasible, format!("old stance toe pushed into the ground (vz = {:.3e} m/s)", col.old_toe_vz));
        }
        let heel_z = kinematics::position(p, &q, BodyPoint::StanceHeel)[1];
        if heel_z < 1e-9 && col.old_heel_vz < -1e-9 {
            return self.fail(Failure::ImpactInfeasible, format!("old stance heel pushed into the ground (vz = {:.3e} m/s)", col.old_heel_vz));
        }
        let toe = kinematics::position(p, &q, BodyPoint::SwingToe);
        let e_before = model.energy(&q, &qd);
        let qdp = [col.xd[2], col.xd[3], col.xd[4], col.xd[5], col.xd[6], col.xd[7]];
        let (nq, mut nqd) = impact::relabel(&q, &qdp);
        // the swing foot's angular velocity is constrained to zero by the impact: make it exact
        nqd[0] = 0.0;
        self.state.q = nq;
        self.state.qd = nqd;
        self.state.toe_y += toe[0];
        self.state.step += 1;
        self.state.knee = Knee::Free;
        self.state.foot = FootContact::Toe;
        self.h = 0.0;
        self.foot_events.clear();
        self.zeno_hold = false;
        let (tau, d) = self.inputs_now(input);
        if (self.state.q[0] - PI).abs() <= FLAT_EPS {
            self.state.foot = self.derive_foot(model, &tau, &d);
        }
        self.state.knee = self.derive_knee(model, &tau, &d);
        let e_after = model.energy(&self.state.q, &self.state.qd);
        let msg = format!(
            "step {} ground collision: step length {:.4} m, impulse (F_t {:.3}, F_n {:.3}) N s, heel/toe normal {:.3}/{:.3} N s, \
             kinetic energy {:.4} -> {:.4} J, energy {:.4} -> {:.4} J (relabelled), new foot {:?}, knee {:?}",
            self.state.step, toe[0], col.impulse[0], col.impulse[1], col.heel_normal, col.toe_normal, col.kinetic_before, col.kinetic_after,
            e_before, e_after, self.state.foot, self.state.knee
        );
        self.log(EventKind::GroundCollision, msg);
        Ok(())
    }
}

fn p_l0(model: &Model) -> f64 {
    model.p.l[0]
}

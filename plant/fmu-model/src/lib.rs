//! The biped plant as an FMI 2.0 co-simulation model.
//!
//! [`SLOTS`] is the single source of truth of the FMU's variables: the value
//! reference of a variable is its index in that table, and the same entries
//! give `modelDescription.xml`, the documentation page and the dispatch of
//! `get_real`/`set_real` below. The physics is the `plant` crate's; this file
//! only maps variables onto it.

use fmi::model::{CoSimModel, Log, ModelError, ModelResult, StepOutcome};
use fmi::serial::{Reader, SerialError, Writer};
use fmi::vars::{si_units, DefaultExperiment, ModelInfo, Variable, VariableTable};
use plant::contact::GroundReaction;
use plant::hybrid::{Advance, AdvanceToEvent, Biped, EventKind, Failure, FootContact, HybridState, Knee};
use std::cell::OnceCell;
use plant::params::{Params, WALKING_GAIT_X0};
use std::path::Path;
use std::sync::OnceLock;

/// Default initial state: the walking gait's fixed point just after a ground collision
/// ([`plant::params::WALKING_GAIT_X0`]), so that the plant with the default controller FMU walks.
pub const DEFAULT_Q0: [f64; 6] = first6(&WALKING_GAIT_X0);
pub const DEFAULT_QD0: [f64; 6] = last6(&WALKING_GAIT_X0);

const fn first6(x: &[f64; 12]) -> [f64; 6] {
    [x[0], x[1], x[2], x[3], x[4], x[5]]
}

const fn last6(x: &[f64; 12]) -> [f64; 6] {
    [x[6], x[7], x[8], x[9], x[10], x[11]]
}

/// Default parameters: Table 1 with the walking preset of the ankle spring (`K0 = -35` N m,
/// `KM = 50` N m/rad; the paper's printed `K0 = -10`, `KM = 30` give no stable gait in this model,
/// docs/results.md).
fn default_params() -> Params {
    Params::walking_preset()
}

/// Default integrator tolerance (relative and absolute).
pub const DEFAULT_TOL: f64 = 1e-9;

/// What a value reference stands for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Slot {
    Tau(usize),
    D(usize),
    Q(usize),
    Qd(usize),
    Phase,
    Step,
    Fallen,
    Failure,
    Energy,
    Fri,
    GrfT,
    GrfN,
    GrMoment,
    HipY,
    HipZ,
    ComY,
    ComZ,
    ToeY,
    LastEvent,
    CollisionTime,
    StepLength,
    Qc(usize),
    Qdc(usize),
    Mass(usize),
    Length(usize),
    Com(usize),
    Inertia(usize),
    K0,
    KM,
    Phi,
    G0,
    Mu,
    FallHeight,
    Q0(usize),
    Qd0(usize),
    Tol,
}

const BODY: [&str; 6] = [
    "stance foot",
    "stance leg (thigh and shank, knee locked)",
    "torso",
    "swing thigh",
    "swing shank",
    "swing foot",
];

const COM_FROM: [&str; 6] = [
    "from the stance toe (foot midpoint)",
    "from the hip along the stance leg",
    "from the hip along the torso",
    "from the hip along the swing thigh",
    "from the knee along the swing shank",
    "from the swing heel (foot midpoint)",
];

const JOINT: [&str; 6] = [
    "stance toe (unactuated)",
    "stance ankle",
    "hip, between stance leg and torso",
    "hip, between stance leg and swing thigh",
    "swing knee",
    "swing ankle",
];

const COORD: [&str; 6] = [
    "absolute angle of the stance foot (toe to heel) from the +Y axis along the slope; pi is flat",
    "stance ankle: stance leg relative to the stance foot",
    "torso relative to the stance leg",
    "swing thigh relative to the stance leg",
    "swing knee: shank relative to thigh (<= 0, flexes backwards only)",
    "swing ankle: swing foot (heel to toe) relative to the swing shank",
];

/// The slot table. A value reference is the index into this list.
pub fn slots() -> &'static [(Slot, Variable)] {
    static TABLE: OnceLock<Vec<(Slot, Variable)>> = OnceLock::new();
    TABLE.get_or_init(build_slots)
}

fn build_slots() -> Vec<(Slot, Variable)> {
    let p = default_params();
    let mut s: Vec<(Slot, Box<dyn Fn(u32) -> Variable>)> = Vec::new();
    for i in 0..6 {
        let n = i + 1;
        let desc = if i == 0 {
            format!("Joint torque at the {}: has no effect, the toe is never actuated", JOINT[i])
        } else {
            format!("Joint torque at the {} (joint {n}), acting on q[{n}]", JOINT[i])
        };
        s.push((Slot::Tau(i), Box::new(move |vr| Variable::real_input(format!("tau[{n}]"), vr, 0.0, Some("N.m"), desc.clone()))));
    }
    for i in 0..6 {
        let n = i + 1;
        s.push((
            Slot::D(i),
            Box::new(move |vr| {
                Variable::real_input(
                    format!("d[{n}]"),
                    vr,
                    0.0,
                    Some("N.m"),
                    format!("Disturbance torque on q[{n}] (eq 22, 28); unlike tau[1], d[1] acts"),
                )
            }),
        ));
    }
    for i in 0..6 {
        let n = i + 1;
        s.push((Slot::Q(i), Box::new(move |vr| Variable::real_output(format!("q[{n}]"), vr, Some("rad"), format!("q{n}: {}", COORD[i])))));
    }
    for i in 0..6 {
        let n = i + 1;
        s.push((Slot::Qd(i), Box::new(move |vr| Variable::real_output(format!("qd[{n}]"), vr, Some("rad/s"), format!("Rate of q[{n}]")))));
    }
    let outs: Vec<(Slot, Box<dyn Fn(u32) -> Variable>)> = vec![
        (Slot::Phase, Box::new(|vr| Variable::integer_output("phase", vr, "Swing sub-phase: 1 stance foot flat, 2 rotation about the stance toe, 3 swing knee locked"))),
        (Slot::Step, Box::new(|vr| Variable::integer_output("step", vr, "Ground collisions (steps) so far"))),
        (Slot::Fallen, Box::new(|vr| Variable::boolean_output("fallen", vr, "True once the run ended in a failure (see failure); the FMU then reports fmi2Terminated"))),
        (Slot::Failure, Box::new(|vr| Variable::integer_output("failure", vr, "0 none, 1 fall, 2 swing-foot scuff, 3 stance-foot lift-off, 4 slip, 5 rotation about the heel, 6 heel-first contact, 7 infeasible impact"))),
        (Slot::Energy, Box::new(|vr| Variable::real_output("E", vr, Some("J"), "Total energy: kinetic + gravitational (slope frame, z = 0 at the ground) + ankle-spring potential"))),
        (Slot::Fri, Box::new(|vr| Variable::real_output("fri", vr, Some("m"), "Foot Rotation Indicator along the slope from the stance toe (<= 0 under the foot, > 0 ahead of the toe)"))),
        (Slot::GrfT, Box::new(|vr| Variable::real_output("grf_t", vr, Some("N"), "Ground reaction force on the stance foot, tangential (+Y, downhill)"))),
        (Slot::GrfN, Box::new(|vr| Variable::real_output("grf_n", vr, Some("N"), "Ground reaction force on the stance foot, normal (+Z)"))),
        (Slot::GrMoment, Box::new(|vr| Variable::real_output("grm", vr, Some("N.m"), "Ground reaction moment about the stance toe (zero while the foot rotates about the toe)"))),
        (Slot::HipY, Box::new(|vr| Variable::real_output("hip_y", vr, Some("m"), "Hip position along the slope (world slope frame)"))),
        (Slot::HipZ, Box::new(|vr| Variable::real_output("hip_z", vr, Some("m"), "Hip height above the ground"))),
        (Slot::ComY, Box::new(|vr| Variable::real_output("com_y", vr, Some("m"), "Centre of mass along the slope (world slope frame)"))),
        (Slot::ComZ, Box::new(|vr| Variable::real_output("com_z", vr, Some("m"), "Centre of mass height above the ground"))),
        (Slot::ToeY, Box::new(|vr| Variable::real_discrete_output("toe_y", vr, Some("m"), "Stance toe position along the slope (world slope frame); jumps by the step length at each collision"))),
        (Slot::LastEvent, Box::new(|vr| Variable::real_discrete_output("t_event", vr, Some("s"), "Time of the last event (foot rotation, heel contact, knee strike, ground collision)"))),
        (Slot::CollisionTime, Box::new(|vr| Variable::real_discrete_output("t_collision", vr, Some("s"), "Time of the last ground collision (the start time before the first)"))),
        (Slot::StepLength, Box::new(|vr| Variable::real_discrete_output("step_length", vr, Some("m"), "Length of the last step: distance along the slope between the old and the new stance toe (0 before the first)"))),
    ];
    s.extend(outs);
    for i in 0..6 {
        let n = i + 1;
        s.push((
            Slot::Qc(i),
            Box::new(move |vr| {
                Variable::real_discrete_output(format!("qc[{n}]"), vr, Some("rad"), format!("q[{n}] just after the last ground collision and relabelling (the initial q[{n}] before the first): a point of the Poincare section"))
            }),
        ));
    }
    for i in 0..6 {
        let n = i + 1;
        s.push((
            Slot::Qdc(i),
            Box::new(move |vr| Variable::real_discrete_output(format!("qdc[{n}]"), vr, Some("rad/s"), format!("qd[{n}] just after the last ground collision (the initial qd[{n}] before the first)"))),
        ));
    }
    let pm = p.m;
    let pl = p.l;
    let pc = p.c;
    let pi = p.inertia;
    for i in 0..6 {
        let n = i + 1;
        s.push((Slot::Mass(i), Box::new(move |vr| Variable::real_parameter(format!("m[{n}]"), vr, pm[i], Some("kg"), format!("Mass of the {} (Table 1)", BODY[i])).with_min(0.0))));
    }
    for i in 0..6 {
        let n = i + 1;
        s.push((Slot::Length(i), Box::new(move |vr| Variable::real_parameter(format!("l[{n}]"), vr, pl[i], Some("m"), format!("Length of the {} (Table 1)", BODY[i])).with_min(0.0))));
    }
    for i in 0..6 {
        let n = i + 1;
        s.push((
            Slot::Com(i),
            Box::new(move |vr| {
                Variable::real_parameter(format!("c[{n}]"), vr, pc[i], Some("m"), format!("Centre of mass of the {}, {} (Table 1)", BODY[i], COM_FROM[i])).with_min(0.0)
            }),
        ));
    }
    for i in 0..6 {
        let n = i + 1;
        s.push((
            Slot::Inertia(i),
            Box::new(move |vr| {
                Variable::real_parameter(format!("I[{n}]"), vr, pi[i], Some("kg.m2"), format!("Moment of inertia of the {} about its centre of mass (Table 1)", BODY[i])).with_min(0.0)
            }),
        ));
    }
    let (k0, km, phi, g0, mu, fh) = (p.k0, p.km, p.phi, p.g0, p.mu, p.fall_height);
    let more: Vec<(Slot, Box<dyn Fn(u32) -> Variable>)> = vec![
        (Slot::K0, Box::new(move |vr| Variable::real_parameter("K0", vr, k0, Some("N.m"), "Ankle spring preload (eq 2: tau_M = K0 - KM*q2 on the stance ankle); default: the walking preset, paper -10"))),
        (Slot::KM, Box::new(move |vr| Variable::real_parameter("KM", vr, km, Some("N.m/rad"), "Ankle spring stiffness (eq 2); default: the walking preset, paper 30"))),
        (Slot::Phi, Box::new(move |vr| Variable::real_parameter("phi", vr, phi, Some("rad"), "Ground slope (downhill along +Y)"))),
        (Slot::G0, Box::new(move |vr| Variable::real_parameter("g0", vr, g0, Some("m/s2"), "Gravitational acceleration").with_min(0.0))),
        (Slot::Mu, Box::new(move |vr| Variable::real_parameter("mu", vr, mu, Some("1"), "Coulomb friction coefficient between stance foot and ground").with_min(0.0))),
        (Slot::FallHeight, Box::new(move |vr| Variable::real_parameter("fall_height", vr, fh, Some("m"), "The robot has fallen when the hip comes below this height").with_min(0.0))),
    ];
    s.extend(more);
    for i in 0..6 {
        let n = i + 1;
        let start = DEFAULT_Q0[i];
        s.push((Slot::Q0(i), Box::new(move |vr| Variable::real_parameter(format!("q0[{n}]"), vr, start, Some("rad"), format!("Initial value of q[{n}]")))));
    }
    for i in 0..6 {
        let n = i + 1;
        let start = DEFAULT_QD0[i];
        s.push((Slot::Qd0(i), Box::new(move |vr| Variable::real_parameter(format!("qd0[{n}]"), vr, start, Some("rad/s"), format!("Initial value of qd[{n}]")))));
    }
    s.push((
        Slot::Tol,
        Box::new(|vr| Variable::real_parameter("tol", vr, DEFAULT_TOL, Some("1"), "Integrator tolerance (relative and absolute, Dormand-Prince 5(4))").with_min(0.0)),
    ));
    s.into_iter().enumerate().map(|(i, (slot, mk))| (slot, mk(i as u32))).collect()
}

fn table() -> &'static VariableTable {
    static TABLE: OnceLock<VariableTable> = OnceLock::new();
    TABLE.get_or_init(|| VariableTable::new(slots().iter().map(|(_, v)| v.clone()).collect()))
}

fn slot(vr: u32) -> Slot {
    slots()[vr as usize].0
}

/// The plant FMU model.
#[derive(Clone, Debug)]
pub struct PlantFmu {
    params: Params,
    q0: [f64; 6],
    qd0: [f64; 6],
    tol: f64,
    tau: [f64; 6],
    d: [f64; 6],
    /// The running simulation; `None` before `fmi2ExitInitializationMode`.
    sim: Option<Biped>,
    /// The state just after the last ground collision (the initial state before the first).
    collision: CollisionRecord,
    /// Outputs derived from the state and the inputs, computed once on the
    /// first get of one of them after a step or an input change (reading
    /// `q`, `qd` or the event outputs does not compute them).
    derived: OnceCell<Derived>,
}

/// The state on the Poincare section: just after a ground collision.
#[derive(Clone, Debug, PartialEq)]
struct CollisionRecord {
    t: f64,
    q: [f64; 6],
    qd: [f64; 6],
    step_length: f64,
}

impl CollisionRecord {
    fn initial(q: [f64; 6], qd: [f64; 6]) -> Self {
        CollisionRecord { t: 0.0, q, qd, step_length: 0.0 }
    }
}

/// Outputs that cost a dynamics evaluation.
#[derive(Clone, Debug)]
struct Derived {
    energy: f64,
    reaction: GroundReaction,
    hip: [f64; 2],
    com: [f64; 2],
}

impl Default for PlantFmu {
    fn default() -> Self {
        PlantFmu { params: default_params(), q0: DEFAULT_Q0, qd0: DEFAULT_QD0, tol: DEFAULT_TOL, tau: [0.0; 6], d: [0.0; 6], sim: None, collision: CollisionRecord::initial(DEFAULT_Q0, DEFAULT_QD0), derived: OnceCell::new() }
    }
}

fn log_events(sim: &mut Biped, log: &mut dyn Log) {
    for e in sim.drain_events() {
        log.log("logEvents", &format!("t = {:.12} s: {}", e.t, e.message));
    }
}

impl PlantFmu {
    /// The value of a Real variable: one dispatch on its slot. Before the initialisation the
    /// state outputs are the initial state and the others 0.
    #[inline(always)]
    fn real(&self, s: Slot) -> f64 {
        let p = &self.params;
        let (sim, c) = (self.sim.as_ref(), &self.collision);
        match s {
            Slot::Tau(i) => self.tau[i],
            Slot::D(i) => self.d[i],
            Slot::Q(i) => sim.map_or(self.q0[i], |sim| sim.state.q[i]),
            Slot::Qd(i) => sim.map_or(self.qd0[i], |sim| sim.state.qd[i]),
            Slot::Qc(i) => sim.map_or(self.q0[i], |_| c.q[i]),
            Slot::Qdc(i) => sim.map_or(self.qd0[i], |_| c.qd[i]),
            Slot::ToeY => sim.map_or(0.0, |sim| sim.state.toe_y),
            Slot::LastEvent => sim.map_or(0.0, |sim| sim.state.last_event_time),
            Slot::CollisionTime => sim.map_or(0.0, |_| c.t),
            Slot::StepLength => sim.map_or(0.0, |_| c.step_length),
            Slot::Mass(i) => p.m[i],
            Slot::Length(i) => p.l[i],
            Slot::Com(i) => p.c[i],
            Slot::Inertia(i) => p.inertia[i],
            Slot::K0 => p.k0,
            Slot::KM => p.km,
            Slot::Phi => p.phi,
            Slot::G0 => p.g0,
            Slot::Mu => p.mu,
            Slot::FallHeight => p.fall_height,
            Slot::Q0(i) => self.q0[i],
            Slot::Qd0(i) => self.qd0[i],
            Slot::Tol => self.tol,
            s => sim.map_or(0.0, |sim| self.derived(sim, s)),
        }
    }

    /// The outputs that cost a dynamics evaluation: computed on the first read of one of them.
    #[inline(never)]
    fn derived(&self, sim: &Biped, s: Slot) -> f64 {
        let d = self.derived.get_or_init(|| Derived {
            energy: sim.energy(),
            reaction: sim.ground_reaction(&self.tau, &self.d),
            hip: sim.hip_position(),
            com: sim.com_position(),
        });
        match s {
            Slot::Energy => d.energy,
            Slot::Fri => d.reaction.fri,
            Slot::GrfT => d.reaction.f_t,
            Slot::GrfN => d.reaction.f_n,
            Slot::GrMoment => d.reaction.moment,
            Slot::HipY => d.hip[0],
            Slot::HipZ => d.hip[1],
            Slot::ComY => d.com[0],
            Slot::ComZ => d.com[1],
            _ => 0.0,
        }
    }
}

impl CoSimModel for PlantFmu {
    fn info() -> ModelInfo {
        ModelInfo {
            model_name: "biped_plant",
            model_identifier: "biped_plant",
            guid: "{5b1e2a4c-7d0f-4c1b-9a36-b1bed0a1a001}",
            description: "Planar 6-DOF biped with torso, knees and feet on a slope (Siqueira, Terra, Tubota): \
                          foot-flat, toe-rotation and knee-locked swing sub-phases, knee strike and rigid ground collision \
                          with relabelling, ankle torsional spring. Inputs: joint and disturbance torques.",
            version: env!("CARGO_PKG_VERSION"),
            author: "biped co-simulation kit contributors",
            units: si_units(),
            default_experiment: DefaultExperiment { start_time: 0.0, stop_time: 2.0, tolerance: DEFAULT_TOL, step_size: 1e-3 },
            needs_resources: false,
        }
    }

    fn variables() -> &'static VariableTable {
        table()
    }

    fn instantiate(_resources: Option<&Path>) -> ModelResult<Self> {
        Ok(PlantFmu::default())
    }

    fn get_real(&self, vr: u32) -> f64 {
        self.real(slot(vr))
    }

    fn get_reals(&self, vrs: &[u32], out: &mut [f64]) {
        let slots = slots();
        fmi::model::fill(vrs, out, |vr| self.real(slots[vr as usize].0));
    }

    fn set_real(&mut self, vr: u32, value: f64) {
        self.set_reals(&[vr], &[value]);
    }

    /// The inputs change the ground reaction: the derived outputs are cleared once per call.
    fn set_reals(&mut self, vrs: &[u32], values: &[f64]) {
        fmi::model::clear_cache(&mut self.derived);
        let (slots, p) = (slots(), &mut self.params);
        for (&vr, &value) in vrs.iter().zip(values) {
            match slots[vr as usize].0 {
                Slot::Tau(i) => self.tau[i] = value,
                Slot::D(i) => self.d[i] = value,
                Slot::Mass(i) => p.m[i] = value,
                Slot::Length(i) => p.l[i] = value,
                Slot::Com(i) => p.c[i] = value,
                Slot::Inertia(i) => p.inertia[i] = value,
                Slot::K0 => p.k0 = value,
                Slot::KM => p.km = value,
                Slot::Phi => p.phi = value,
                Slot::G0 => p.g0 = value,
                Slot::Mu => p.mu = value,
                Slot::FallHeight => p.fall_height = value,
                Slot::Q0(i) => self.q0[i] = value,
                Slot::Qd0(i) => self.qd0[i] = value,
                Slot::Tol => self.tol = value,
                // outputs: the instance lets no write through to them
                _ => {}
            }
        }
    }

    fn get_integer(&self, vr: u32) -> i32 {
        let Some(sim) = &self.sim else {
            return match slot(vr) {
                Slot::Phase => 1,
                _ => 0,
            };
        };
        match slot(vr) {
            Slot::Phase => sim.phase(),
            Slot::Step => sim.state.step as i32,
            Slot::Failure => sim.state.failure.map_or(0, Failure::code),
            _ => 0,
        }
    }

    fn get_boolean(&self, vr: u32) -> bool {
        match slot(vr) {
            Slot::Fallen => self.sim.as_ref().is_some_and(|s| s.state.failure.is_some()),
            _ => false,
        }
    }

    fn exit_initialization(&mut self, log: &mut dyn Log) -> ModelResult<()> {
        let mut sim = Biped::new(self.params.clone(), self.q0, self.qd0, self.tol).map_err(|e| ModelError::error(e.to_string()))?;
        log.log(
            "logEvents",
            &format!("initial state q0 = {:?}: phase {} ({:?} foot, {:?} knee)", self.q0, sim.phase(), sim.state.foot, sim.state.knee),
        );
        log_events(&mut sim, log);
        self.collision = CollisionRecord { t: sim.state.t, ..CollisionRecord::initial(sim.state.q, sim.state.qd) };
        self.sim = Some(sim);
        fmi::model::clear_cache(&mut self.derived);
        Ok(())
    }

    fn do_step(&mut self, t: f64, h: f64, log: &mut dyn Log) -> ModelResult<StepOutcome> {
        let Some(sim) = self.sim.as_mut() else {
            return Err(ModelError::error("fmi2DoStep before the simulation was initialised"));
        };
        let (tau, d) = (self.tau, self.d);
        fmi::model::clear_cache(&mut self.derived);
        let t_end = t + h;
        // Step event by event, to record the state on the Poincare section.
        let result = loop {
            let toe_before = sim.state.toe_y;
            match sim.advance_to_event(t_end, &mut |_, _, _| (tau, d)) {
                Ok(AdvanceToEvent::Event(EventKind::GroundCollision)) => {
                    let s = &sim.state;
                    self.collision = CollisionRecord { t: s.t, q: s.q, qd: s.qd, step_length: s.toe_y - toe_before };
                }
                Ok(AdvanceToEvent::Event(_)) => {}
                Ok(AdvanceToEvent::Reached) => break Ok(Advance::Reached),
                Ok(AdvanceToEvent::Stuck { t, reason }) => break Ok(Advance::Stuck { t, reason }),
                Err(f) => break Err(f),
            }
        };
        log_events(sim, log);
        match result {
            // the state is kept at its last good time t = sim.state.t < t_end
            Ok(Advance::Stuck { t, .. }) => Err(ModelError::error(format!(
                "the integration could not proceed past t = {} s (non-finite dynamics); the state is kept",
                t
            ))),
            Ok(Advance::Reached) => Ok(StepOutcome::Completed),
            Err(f) => Ok(StepOutcome::Terminated { time: sim.state.t, reason: format!("{} at t = {:.12} s", f.describe(), sim.state.t) }),
        }
    }

    fn reset(&mut self) -> ModelResult<()> {
        *self = PlantFmu::default();
        Ok(())
    }

    const STATE_VERSION: u32 = 1;

    fn serialize(&self, w: &mut Writer) {
        let p = &self.params;
        for a in [&p.m, &p.l, &p.c, &p.inertia] {
            w.f64s(a);
        }
        for x in [p.k0, p.km, p.phi, p.g0, p.mu, p.fall_height, self.tol] {
            w.f64(x);
        }
        for a in [&self.q0, &self.qd0, &self.tau, &self.d] {
            w.f64s(a);
        }
        match &self.sim {
            None => w.bool(false),
            Some(sim) => {
                w.bool(true);
                let s = &sim.state;
                w.f64(s.t);
                w.f64s(&s.q);
                w.f64s(&s.qd);
                w.u8(s.foot.code());
                w.u8(s.knee.code());
                w.u32(s.step);
                w.f64(s.toe_y);
                w.f64(s.last_event_time);
                w.i32(s.failure.map_or(0, Failure::code));
                w.f64(sim.step_size_hint());
            }
        }
        let c = &self.collision;
        w.f64(c.t);
        w.f64s(&c.q);
        w.f64s(&c.qd);
        w.f64(c.step_length);
    }

    fn deserialize(r: &mut Reader<'_>) -> Result<Self, SerialError> {
        let mut p = Params::default();
        for a in [&mut p.m, &mut p.l, &mut p.c, &mut p.inertia] {
            r.f64_into(a)?;
        }
        for x in [&mut p.k0, &mut p.km, &mut p.phi, &mut p.g0, &mut p.mu, &mut p.fall_height] {
            *x = r.f64()?;
        }
        let mut m = PlantFmu { params: p, tol: r.f64()?, ..PlantFmu::default() };
        for a in [&mut m.q0, &mut m.qd0, &mut m.tau, &mut m.d] {
            r.f64_into(a)?;
        }
        if r.bool()? {
            let mut state = HybridState {
                t: r.f64()?,
                q: [0.0; 6],
                qd: [0.0; 6],
                foot: FootContact::Flat,
                knee: Knee::Free,
                step: 0,
                toe_y: 0.0,
                last_event_time: 0.0,
                failure: None,
            };
            r.f64_into(&mut state.q)?;
            r.f64_into(&mut state.qd)?;
            state.foot = FootContact::from_code(r.u8()?).ok_or_else(|| SerialError::Invalid("foot contact code".into()))?;
            state.knee = Knee::from_code(r.u8()?).ok_or_else(|| SerialError::Invalid("knee code".into()))?;
            state.step = r.u32()?;
            state.toe_y = r.f64()?;
            state.last_event_time = r.f64()?;
            state.failure = match r.i32()? {
                0 => None,
                c => Some(Failure::from_code(c).ok_or_else(|| SerialError::Invalid(format!("failure code {c}")))?),
            };
            let h = r.f64()?;
            let all_finite = state.q.iter().chain(&state.qd).chain([&state.t, &state.toe_y, &h]).all(|x| x.is_finite());
            if !all_finite {
                return Err(SerialError::Invalid("non-finite state value".into()));
            }
            m.sim = Some(Biped::restore(m.params.clone(), m.tol, state, h));
        }
        m.collision.t = r.f64()?;
        r.f64_into(&mut m.collision.q)?;
        r.f64_into(&mut m.collision.qd)?;
        m.collision.step_length = r.f64()?;
        Ok(m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fmi::vars::VarType;

    #[test]
    fn table_is_consistent_and_names_are_the_papers() {
        let t = table();
        for (i, (_, v)) in slots().iter().enumerate() {
            assert_eq!(v.vr as usize, i);
        }
        for n in 1..=6 {
            for prefix in ["q", "qd", "tau", "d", "m", "l", "c", "I", "q0", "qd0"] {
                assert!(t.by_name(&format!("{prefix}[{n}]")).is_some(), "{prefix}[{n}] missing");
            }
        }
        for name in ["phase", "step", "fallen", "E", "fri", "grf_t", "grf_n", "hip_y", "com_z", "K0", "KM", "phi", "g0", "mu", "tol"] {
            assert!(t.by_name(name).is_some(), "{name} missing");
        }
        assert_eq!(t.by_name("phase").unwrap().ty, VarType::Integer);
        assert_eq!(t.by_name("fallen").unwrap().ty, VarType::Boolean);
    }

    struct Quiet(Vec<String>);
    impl Log for Quiet {
        fn log(&mut self, _category: &str, message: &str) {
            self.0.push(message.to_string());
        }
    }

    fn started(m: &mut PlantFmu) -> Quiet {
        let mut log = Quiet(Vec::new());
        m.exit_initialization(&mut log).unwrap();
        log
    }

    fn trajectory(m: &mut PlantFmu, t0: f64, n: usize) -> Vec<f64> {
        let mut log = Quiet(Vec::new());
        let mut out = Vec::new();
        for k in 0..n {
            let t = t0 + k as f64 * 1e-3;
            assert_eq!(m.do_step(t, 1e-3, &mut log).unwrap(), StepOutcome::Completed);
            out.extend((0..12).map(|i| m.get_real(table().vr(&if i < 6 { format!("q[{}]", i + 1) } else { format!("qd[{}]", i - 5) }))));
        }
        out
    }

    #[test]
    fn serialised_state_continues_bit_identically() {
        let mut a = PlantFmu::default();
        started(&mut a);
        trajectory(&mut a, 0.0, 80);
        let mut w = Writer::new();
        a.serialize(&mut w);
        let bytes = w.into_bytes();
        let mut r = Reader::new(&bytes);
        let mut b = PlantFmu::deserialize(&mut r).unwrap();
        r.finish().unwrap();
        assert_eq!(trajectory(&mut a, 0.08, 80), trajectory(&mut b, 0.08, 80));
        for cut in [0, 1, bytes.len() / 2, bytes.len() - 1] {
            assert!(PlantFmu::deserialize(&mut Reader::new(&bytes[..cut])).is_err(), "accepted {cut} bytes");
        }
    }

    #[test]
    fn non_physical_parameters_are_refused_naming_the_variable() {
        for (name, value) in [("m[2]", -1.0), ("l[4]", 0.0), ("I[3]", -0.1), ("mu", -1.0), ("tol", 0.0), ("q0[1]", 3.3)] {
            let mut m = PlantFmu::default();
            m.set_real(table().vr(name), value);
            let err = m.exit_initialization(&mut Quiet(Vec::new())).unwrap_err();
            assert!(err.message.contains(name), "{name}: {}", err.message);
        }
    }

    #[test]
    fn zero_torques_fall_is_a_terminal_outcome() {
        let mut m = PlantFmu::default();
        started(&mut m);
        let mut log = Quiet(Vec::new());
        let mut t = 0.0;
        let outcome = loop {
            match m.do_step(t, 1e-2, &mut log).unwrap() {
                StepOutcome::Completed => t += 1e-2,
                o => break o,
            }
            assert!(t < 10.0, "the unactuated robot did not fall");
        };
        let StepOutcome::Terminated { time, reason } = outcome else { unreachable!() };
        assert!(time >= t && time < t + 1e-2, "{time} outside the step starting at {t}");
        assert!(!reason.is_empty());
        assert!(m.get_boolean(table().vr("fallen")));
        assert_ne!(m.get_integer(table().vr("failure")), 0);
    }

    #[test]
    fn non_finite_inputs_are_an_error_and_keep_the_state() {
        let mut m = PlantFmu::default();
        started(&mut m);
        let q_vr = table().vr("q[2]");
        let q_before = m.get_real(q_vr);
        m.set_real(table().vr("tau[3]"), f64::NAN);
        let err = m.do_step(0.0, 1e-3, &mut Quiet(Vec::new())).unwrap_err();
        assert_eq!(err.severity, fmi::model::Severity::Error);
        assert_eq!(err.message, "the integration could not proceed past t = 0 s (non-finite dynamics); the state is kept");
        assert_eq!(m.get_real(q_vr), q_before);
        assert!(!m.get_boolean(table().vr("fallen")));
    }

    #[test]
    fn getters_and_setters_round_trip() {
        let mut m = PlantFmu::default();
        let vr = table().vr("K0");
        m.set_real(vr, -35.0);
        assert_eq!(m.get_real(vr), -35.0);
        // a whole call reads what the values one by one give, before and after the start
        let vrs: Vec<u32> = ["K0", "tau[2]", "q[1]", "qdc[2]", "E", "grf_n", "t_event", "q0[3]"].iter().map(|n| table().vr(n)).collect();
        for started_yet in [false, true] {
            if started_yet {
                m.set_reals(&[table().vr("K0"), table().vr("tau[2]")], &[-35.0, 1.5]);
                started(&mut m);
            }
            let one_by_one: Vec<f64> = vrs.iter().map(|&vr| m.get_real(vr)).collect();
            let mut at_once = vec![0.0; vrs.len()];
            m.get_reals(&vrs, &mut at_once);
            assert_eq!(at_once, one_by_one);
            assert_eq!(at_once[1], if started_yet { 1.5 } else { 0.0 });
            assert_eq!(at_once[2] != 0.0 && at_once[5] != 0.0, started_yet, "{at_once:?}");
        }
    }
}

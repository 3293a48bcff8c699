//! The biped plant as an FMI 2.0 co-simulation model.
//!
//! [`slots`] is the single source of truth of the FMU's variables: the value
//! reference of a variable is its index in that table, and the same entries
//! give `modelDescription.xml`, the documentation page and the dispatch of
//! `get_real`/`set_real` below. The physics is the `plant` crate's; this file
//! only maps variables onto it.

use fmi::model::{CoSimModel, Log, ModelError, ModelResult, StepOutcome};
use fmi::serial::{Codec, Field, Reader, SerialError, Writer};
use fmi::vars::{si_units, DefaultExperiment, ModelInfo, TableBuilder, Variable, VariableTable};
use plant::contact::GroundReaction;
use plant::hybrid::{Advance, AdvanceToEvent, Biped, EventKind, Failure, FootContact, HybridState, Knee, DEFAULT_TOL};
use plant::params::{Params, WALKING_GAIT_X0};
use std::cell::OnceCell;
use std::path::Path;
use std::sync::OnceLock;

/// Default parameters: Table 1 with the walking preset of the ankle spring (`K0 = -35` N m,
/// `KM = 50` N m/rad; the paper's printed `K0 = -10`, `KM = 30` give no stable gait in this model,
/// docs/results.md).
fn default_params() -> Params {
    Params::walking_preset()
}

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
    /// Contact code of foot `i` (0 the stance foot, 1 the other): 0 air, 1 heel, 2 toe, 3 flat.
    Contact(usize),
    /// Normal ground force on foot `i`.
    NormalForce(usize),
    /// Tangential ground force on foot `i`.
    TangentialForce(usize),
    /// Centre of pressure of foot `i` along its sole from its heel.
    CentreOfPressure(usize),
}

const BODY: [&str; 6] =
    ["stance foot", "stance leg (thigh and shank, knee locked)", "torso", "swing thigh", "swing shank", "swing foot"];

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
    let mut t = TableBuilder::new();
    for (i, joint) in JOINT.iter().enumerate() {
        let n = i + 1;
        let desc = if i == 0 {
            format!("Joint torque at the {joint}: has no effect, the toe is never actuated")
        } else {
            format!("Joint torque at the {joint} (joint {n}), acting on q[{n}]")
        };
        t.push(Slot::Tau(i), Variable::real_input(format!("tau[{n}]"), 0.0, Some("N.m"), desc));
    }
    for i in 0..6 {
        let n = i + 1;
        t.push(
            Slot::D(i),
            Variable::real_input(
                format!("d[{n}]"),
                0.0,
                Some("N.m"),
                format!("Disturbance torque on q[{n}] (eq 22, 28); unlike tau[1], d[1] acts"),
            ),
        );
    }
    for (i, coord) in COORD.iter().enumerate() {
        let n = i + 1;
        t.push(Slot::Q(i), Variable::real_output(format!("q[{n}]"), Some("rad"), format!("q{n}: {coord}")));
    }
    for i in 0..6 {
        let n = i + 1;
        t.push(Slot::Qd(i), Variable::real_output(format!("qd[{n}]"), Some("rad/s"), format!("Rate of q[{n}]")));
    }
    t.push(
        Slot::Phase,
        Variable::integer_output(
            "phase",
            "Swing sub-phase: 1 stance foot flat, 2 rotation about the stance toe, 3 swing knee locked",
        ),
    );
    t.push(Slot::Step, Variable::integer_output("step", "Ground collisions (steps) so far"));
    t.push(
        Slot::Fallen,
        Variable::boolean_output(
            "fallen",
            "True once the run ended in a failure (see failure); the FMU then reports fmi2Terminated",
        ),
    );
    t.push(
        Slot::Failure,
        Variable::integer_output("failure", "0 none, 1 fall, 2 swing-foot scuff, 3 stance-foot lift-off, 4 slip, 5 rotation about the heel, 6 heel-first contact, 7 infeasible impact"),
    );
    t.push(
        Slot::Energy,
        Variable::real_output(
            "E",
            Some("J"),
            "Total energy: kinetic + gravitational (slope frame, z = 0 at the ground) + ankle-spring potential",
        ),
    );
    t.push(
        Slot::Fri,
        Variable::real_output(
            "fri",
            Some("m"),
            "Foot Rotation Indicator along the slope from the stance toe (<= 0 under the foot, > 0 ahead of the toe)",
        ),
    );
    t.push(
        Slot::GrfT,
        Variable::real_output(
            "grf_t",
            Some("N"),
            "Ground reaction force on the stance foot, tangential (+Y, downhill)",
        ),
    );
    t.push(
        Slot::GrfN,
        Variable::real_output("grf_n", Some("N"), "Ground reaction force on the stance foot, normal (+Z)"),
    );
    t.push(
        Slot::GrMoment,
        Variable::real_output(
            "grm",
            Some("N.m"),
            "Ground reaction moment about the stance toe (zero while the foot rotates about the toe)",
        ),
    );
    t.push(Slot::HipY, Variable::real_output("hip_y", Some("m"), "Hip position along the slope (world slope frame)"));
    t.push(Slot::HipZ, Variable::real_output("hip_z", Some("m"), "Hip height above the ground"));
    t.push(Slot::ComY, Variable::real_output("com_y", Some("m"), "Centre of mass along the slope (world slope frame)"));
    t.push(Slot::ComZ, Variable::real_output("com_z", Some("m"), "Centre of mass height above the ground"));
    t.push(
        Slot::ToeY,
        Variable::real_discrete_output(
            "toe_y",
            Some("m"),
            "Stance toe position along the slope (world slope frame); jumps by the step length at each collision",
        ),
    );
    t.push(
        Slot::LastEvent,
        Variable::real_discrete_output(
            "t_event",
            Some("s"),
            "Time of the last event (foot rotation, heel contact, knee strike, ground collision)",
        ),
    );
    t.push(
        Slot::CollisionTime,
        Variable::real_discrete_output(
            "t_collision",
            Some("s"),
            "Time of the last ground collision (the start time before the first)",
        ),
    );
    t.push(
        Slot::StepLength,
        Variable::real_discrete_output(
            "step_length",
            Some("m"),
            "Length of the last step: distance along the slope between the old and the new stance toe (0 before the first)",
        ),
    );
    for i in 0..6 {
        let n = i + 1;
        let desc = format!("q[{n}] just after the last ground collision and relabelling (the initial q[{n}] before the first): a point of the Poincare section");
        t.push(Slot::Qc(i), Variable::real_discrete_output(format!("qc[{n}]"), Some("rad"), desc));
    }
    for i in 0..6 {
        let n = i + 1;
        let desc = format!("qd[{n}] just after the last ground collision (the initial qd[{n}] before the first)");
        t.push(Slot::Qdc(i), Variable::real_discrete_output(format!("qdc[{n}]"), Some("rad/s"), desc));
    }
    for (i, body) in BODY.iter().enumerate() {
        let n = i + 1;
        t.push(
            Slot::Mass(i),
            Variable::real_parameter(format!("m[{n}]"), p.m[i], Some("kg"), format!("Mass of the {body} (Table 1)"))
                .with_min(0.0),
        );
    }
    for (i, body) in BODY.iter().enumerate() {
        let n = i + 1;
        t.push(
            Slot::Length(i),
            Variable::real_parameter(format!("l[{n}]"), p.l[i], Some("m"), format!("Length of the {body} (Table 1)"))
                .with_min(0.0),
        );
    }
    for (i, (body, from)) in BODY.iter().zip(COM_FROM).enumerate() {
        let n = i + 1;
        let desc = format!("Centre of mass of the {body}, {from} (Table 1)");
        t.push(Slot::Com(i), Variable::real_parameter(format!("c[{n}]"), p.c[i], Some("m"), desc).with_min(0.0));
    }
    for (i, body) in BODY.iter().enumerate() {
        let n = i + 1;
        let desc = format!("Moment of inertia of the {body} about its centre of mass (Table 1)");
        t.push(
            Slot::Inertia(i),
            Variable::real_parameter(format!("I[{n}]"), p.inertia[i], Some("kg.m2"), desc).with_min(0.0),
        );
    }
    t.push(
        Slot::K0,
        Variable::real_parameter("K0", p.k0, Some("N.m"), "Ankle spring preload (eq 2: tau_M = K0 - KM*q2 on the stance ankle); default: the walking preset, paper -10"),
    );
    t.push(
        Slot::KM,
        Variable::real_parameter(
            "KM",
            p.km,
            Some("N.m/rad"),
            "Ankle spring stiffness (eq 2); default: the walking preset, paper 30",
        ),
    );
    t.push(Slot::Phi, Variable::real_parameter("phi", p.phi, Some("rad"), "Ground slope (downhill along +Y)"));
    t.push(Slot::G0, Variable::real_parameter("g0", p.g0, Some("m/s2"), "Gravitational acceleration").with_min(0.0));
    t.push(
        Slot::Mu,
        Variable::real_parameter("mu", p.mu, Some("1"), "Coulomb friction coefficient between stance foot and ground")
            .with_min(0.0),
    );
    t.push(
        Slot::FallHeight,
        Variable::real_parameter(
            "fall_height",
            p.fall_height,
            Some("m"),
            "The robot has fallen when the hip comes below this height",
        )
        .with_min(0.0),
    );
    // The default initial state: the walking gait's fixed point just after a ground collision,
    // so that the plant with the default controller FMU walks.
    let (q0, qd0) = split(&WALKING_GAIT_X0);
    for (i, &start) in q0.iter().enumerate() {
        let n = i + 1;
        t.push(
            Slot::Q0(i),
            Variable::real_parameter(format!("q0[{n}]"), start, Some("rad"), format!("Initial value of q[{n}]")),
        );
    }
    for (i, &start) in qd0.iter().enumerate() {
        let n = i + 1;
        t.push(
            Slot::Qd0(i),
            Variable::real_parameter(format!("qd0[{n}]"), start, Some("rad/s"), format!("Initial value of qd[{n}]")),
        );
    }
    t.push(
        Slot::Tol,
        Variable::real_parameter(
            "tol",
            DEFAULT_TOL,
            Some("1"),
            "Integrator tolerance (relative and absolute, Dormand-Prince 5(4))",
        )
        .with_min(0.0),
    );
    for (i, foot) in ["the stance foot", "the other foot"].iter().enumerate() {
        let n = i + 1;
        t.push(
            Slot::Contact(i),
            Variable::integer_output(
                format!("contact[{n}]"),
                format!("Points of {foot} on the ground: 0 in the air, 1 heel only, 2 toe only, 3 flat (heel and toe)"),
            ),
        );
    }
    for (i, foot) in ["the stance foot", "the other foot"].iter().enumerate() {
        let n = i + 1;
        t.push(
            Slot::NormalForce(i),
            Variable::real_output(
                format!("fn[{n}]"),
                Some("N"),
                format!("Normal ground force on {foot} (+Z; 0 in the air)"),
            ),
        );
        t.push(
            Slot::TangentialForce(i),
            Variable::real_output(
                format!("ft[{n}]"),
                Some("N"),
                format!("Tangential ground force on {foot} (+Y, downhill; 0 in the air)"),
            ),
        );
        t.push(
            Slot::CentreOfPressure(i),
            Variable::real_output(
                format!("cop[{n}]"),
                Some("m"),
                format!("Centre of pressure of {foot} along its sole from its heel (0 in the air)"),
            ),
        );
    }
    t.into_entries()
}

/// A state `x = (q, qd)` as its halves `(q, qd)`.
fn split(x: &[f64; 12]) -> ([f64; 6], [f64; 6]) {
    (std::array::from_fn(|i| x[i]), std::array::from_fn(|i| x[6 + i]))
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

fmi::serial_record! {
    /// The state on the Poincare section: just after a ground collision.
    #[derive(Clone, Debug, PartialEq)]
    struct CollisionRecord {
        t: f64,
        q: [f64; 6],
        qd: [f64; 6],
        step_length: f64,
    }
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
        // The walking gait's fixed point, as the table's start values.
        let (q0, qd0) = split(&WALKING_GAIT_X0);
        PlantFmu {
            params: default_params(),
            q0,
            qd0,
            tol: DEFAULT_TOL,
            tau: [0.0; 6],
            d: [0.0; 6],
            sim: None,
            collision: CollisionRecord::initial(q0, qd0),
            derived: OnceCell::new(),
        }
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
            // the other foot is in the air between ground collisions in this automaton
            Slot::NormalForce(0) => d.reaction.f_n,
            Slot::TangentialForce(0) => d.reaction.f_t,
            // flat: where the ground's resultant acts (the FRI, from the toe, is inside the foot);
            // on the toe: at the toe
            Slot::CentreOfPressure(0) => match sim.state.foot {
                FootContact::Flat => self.params.l[0] + d.reaction.fri,
                FootContact::Toe => self.params.l[0],
            },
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
            Slot::Contact(0) => sim.contact_set().stance_code() as i32,
            Slot::Contact(_) => sim.contact_set().other_code() as i32,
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
        let mut sim = Biped::new(self.params.clone(), self.q0, self.qd0, self.tol)
            .map_err(|e| ModelError::error(e.to_string()))?;
        log.log(
            "logEvents",
            &format!(
                "initial state q0 = {:?}: phase {} ({:?} foot, {:?} knee)",
                self.q0,
                sim.phase(),
                sim.state.foot,
                sim.state.knee
            ),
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
            Err(f) => Ok(StepOutcome::Terminated {
                time: sim.state.t,
                reason: format!("{} at t = {:.12} s", f.describe(), sim.state.t),
            }),
        }
    }

    fn reset(&mut self) -> ModelResult<()> {
        *self = PlantFmu::default();
        Ok(())
    }

    const STATE_VERSION: u32 = 1;

    fn serialize(&self, w: &mut Writer) {
        PlantRecord::of(self).write(w);
    }

    fn deserialize(r: &mut Reader<'_>) -> Result<Self, SerialError> {
        PlantRecord::read(r).map(PlantRecord::into_model)
    }
}

fmi::serial_record! {
    /// The serialised plant FMU (`STATE_VERSION` 1): these fields, in this order, are the bytes.
    #[derive(Clone, Debug, PartialEq)]
    struct PlantRecord {
        m: [f64; 6],
        l: [f64; 6],
        c: [f64; 6],
        inertia: [f64; 6],
        k0: f64,
        km: f64,
        phi: f64,
        g0: f64,
        mu: f64,
        fall_height: f64,
        tol: f64,
        q0: [f64; 6],
        qd0: [f64; 6],
        tau: [f64; 6],
        d: [f64; 6],
        /// The running simulation, if initialised.
        sim: Option<SimRecord>,
        collision: CollisionRecord,
    }
}

fmi::serial_record! {
    /// The running simulation: its [`HybridState`] and the integrator's next step size.
    #[derive(Clone, Debug, PartialEq)]
    struct SimRecord {
        t: f64,
        q: [f64; 6],
        qd: [f64; 6],
        foot: FootContact as FootCode,
        knee: Knee as KneeCode,
        step: u32,
        toe_y: f64,
        last_event_time: f64,
        failure: Option<Failure> as FailureCode,
        step_size: f64,
    }
    check = SimRecord::check;
}

impl PlantRecord {
    fn of(m: &PlantFmu) -> Self {
        let PlantFmu { params, q0, qd0, tol, tau, d, sim, collision, derived: _ } = m;
        let Params { m, l, c, inertia, k0, km, phi, g0, mu, fall_height } = params.clone();
        let (q0, qd0, tol, tau, d) = (*q0, *qd0, *tol, *tau, *d);
        PlantRecord {
            m,
            l,
            c,
            inertia,
            k0,
            km,
            phi,
            g0,
            mu,
            fall_height,
            tol,
            q0,
            qd0,
            tau,
            d,
            sim: sim.as_ref().map(SimRecord::of),
            collision: collision.clone(),
        }
    }

    fn into_model(self) -> PlantFmu {
        let PlantRecord { m, l, c, inertia, k0, km, phi, g0, mu, fall_height, tol, q0, qd0, tau, d, sim, collision } =
            self;
        let params = Params { m, l, c, inertia, k0, km, phi, g0, mu, fall_height };
        let sim = sim.map(|s| s.restore(params.clone(), tol));
        PlantFmu { params, q0, qd0, tol, tau, d, sim, collision, derived: OnceCell::new() }
    }
}

impl SimRecord {
    fn of(sim: &Biped) -> Self {
        let HybridState { t, q, qd, foot, knee, step, toe_y, last_event_time, failure } = sim.state.clone();
        SimRecord { t, q, qd, foot, knee, step, toe_y, last_event_time, failure, step_size: sim.step_size_hint() }
    }

    fn restore(self, params: Params, tol: f64) -> Biped {
        let SimRecord { t, q, qd, foot, knee, step, toe_y, last_event_time, failure, step_size } = self;
        Biped::restore(
            params,
            tol,
            HybridState { t, q, qd, foot, knee, step, toe_y, last_event_time, failure },
            step_size,
        )
    }

    /// The state the integrator continues from is finite.
    fn check(&self) -> Result<(), SerialError> {
        if !self.q.iter().chain(&self.qd).chain([&self.t, &self.toe_y, &self.step_size]).all(|x| x.is_finite()) {
            return Err(SerialError::Invalid("non-finite state value".into()));
        }
        Ok(())
    }
}

/// [`FootContact`] as its `u8` code.
struct FootCode;

impl Codec<FootContact> for FootCode {
    fn write(foot: &FootContact, w: &mut Writer) {
        w.u8(foot.code());
    }
    fn read(r: &mut Reader<'_>) -> Result<FootContact, SerialError> {
        FootContact::from_code(r.u8()?).ok_or_else(|| SerialError::Invalid("foot contact code".into()))
    }
}

/// [`Knee`] as its `u8` code.
struct KneeCode;

impl Codec<Knee> for KneeCode {
    fn write(knee: &Knee, w: &mut Writer) {
        w.u8(knee.code());
    }
    fn read(r: &mut Reader<'_>) -> Result<Knee, SerialError> {
        Knee::from_code(r.u8()?).ok_or_else(|| SerialError::Invalid("knee code".into()))
    }
}

/// The failure as its `i32` code, 0 for none (the `failure` output's values).
struct FailureCode;

impl Codec<Option<Failure>> for FailureCode {
    fn write(failure: &Option<Failure>, w: &mut Writer) {
        w.i32(failure.map_or(0, Failure::code));
    }
    fn read(r: &mut Reader<'_>) -> Result<Option<Failure>, SerialError> {
        match r.i32()? {
            0 => Ok(None),
            c => Failure::from_code(c).map(Some).ok_or_else(|| SerialError::Invalid(format!("failure code {c}"))),
        }
    }
}

#[cfg(test)]
mod tests;

//! The biped plant as an FMI 2.0 co-simulation model.
//!
//! [`slots`] (in `vars`) is the single source of truth of the FMU's variables: the value
//! reference of a variable is its index in that table, and the same entries
//! give `modelDescription.xml`, the documentation page and the dispatch of
//! `get_real`/`set_real` below. The physics is the `plant` crate's; this file
//! only maps variables onto it.

use fmi::model::{CoSimModel, Log, ModelError, ModelResult, StepOutcome};
use fmi::serial::{Field, Reader, SerialError, Writer};
use fmi::vars::{si_units, DefaultExperiment, ModelInfo, VariableTable};
use plant::contact::GroundReaction;
use plant::hybrid::{Advance, AdvanceToEvent, Biped, Failure, GuardArming, DEFAULT_STEP, DEFAULT_TOL};
use plant::multicontact::{ContactForces, ContactSet};
use plant::params::{Params, WALKING_GAIT_X0};
use std::cell::OnceCell;
use std::path::Path;

/// Default parameters: Table 1 with the walking preset of the ankle spring (`K0 = -35` N m,
/// `KM = 50` N m/rad; the paper's printed `K0 = -10`, `KM = 30` give no stable gait in this model,
/// docs/results.md).
fn default_params() -> Params {
    Params::walking_preset()
}

/// A state `x = (q, qd)` as its halves `(q, qd)`.
fn split(x: &[f64; 12]) -> ([f64; 6], [f64; 6]) {
    (std::array::from_fn(|i| x[i]), std::array::from_fn(|i| x[6 + i]))
}

/// The plant FMU model.
#[derive(Clone, Debug)]
pub struct PlantFmu {
    params: Params,
    q0: [f64; 6],
    qd0: [f64; 6],
    /// Initial contact codes (`contact0[i]`, -1: derive).
    contact0: [i32; 2],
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
    /// The right-hand side `(qd, qdd)` of the current mode at the state and the inputs, computed
    /// once on the first read of `qdd` or of the derivatives after a change (Model Exchange).
    rhs: OnceCell<[f64; 12]>,
    /// Model Exchange: the arming of the guards' event indicators (see `plant`'s `exchange`).
    arming: GuardArming,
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
    forces: ContactForces,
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
            contact0: [-1, -1],
            tol: DEFAULT_TOL,
            tau: [0.0; 6],
            d: [0.0; 6],
            sim: None,
            collision: CollisionRecord::initial(q0, qd0),
            derived: OnceCell::new(),
            rhs: OnceCell::new(),
            arming: GuardArming::default(),
        }
    }
}

fn log_events(sim: &mut Biped, log: &mut dyn Log) {
    log_events_of(&sim.drain_events(), log);
}

fn log_events_of(events: &[plant::Event], log: &mut dyn Log) {
    for e in events {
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
            Slot::LandingTol => p.landing_tol,
            Slot::Q0(i) => self.q0[i],
            Slot::Qd0(i) => self.qd0[i],
            Slot::Tol => self.tol,
            Slot::Qdd(i) => sim.map_or(0.0, |sim| self.rhs(sim)[6 + i]),
            s => sim.map_or(0.0, |sim| self.derived(sim, s)),
        }
    }

    /// The stance foot's ground reaction: the single-support model's in the paper's sets, else the
    /// stance foot's share of the multi-contact forces (the moment about the stance toe from the heel's
    /// normal force, the FRI at the foot's centre of pressure).
    fn reaction(&self, sim: &Biped) -> GroundReaction {
        let set = sim.contact_set();
        if set == ContactSet::STANCE_FLAT || set == ContactSet::STANCE_TOE {
            return sim.ground_reaction(&self.tau, &self.d);
        }
        let f = sim.contact_forces(&self.tau, &self.d);
        let l = self.params.l[0];
        let [f_t, f_n] = f.foot[0];
        GroundReaction { f_t, f_n, moment: -l * f.point[0][1], fri: if f_n > 0.0 { f.cop[0] - l } else { 0.0 } }
    }

    /// The right-hand side of the current mode at the state and the inputs (cached).
    fn rhs(&self, sim: &Biped) -> &[f64; 12] {
        self.rhs.get_or_init(|| sim.state_derivative(&self.tau, &self.d))
    }

    /// Empties the caches of values derived from the state and the inputs.
    fn invalidate(&mut self) {
        fmi::model::clear_cache(&mut self.derived);
        fmi::model::clear_cache(&mut self.rhs);
    }

    /// The outputs that cost a dynamics evaluation: computed on the first read of one of them.
    #[inline(never)]
    fn derived(&self, sim: &Biped, s: Slot) -> f64 {
        let d = self.derived.get_or_init(|| Derived {
            energy: sim.energy(),
            reaction: self.reaction(sim),
            forces: sim.contact_forces(&self.tau, &self.d),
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
            Slot::NormalForce(i) => d.forces.foot[i][1],
            Slot::TangentialForce(i) => d.forces.foot[i][0],
            Slot::CentreOfPressure(i) => d.forces.cop[i],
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
            default_experiment: DefaultExperiment { start_time: 0.0, stop_time: 2.0, tolerance: DEFAULT_TOL, step_size: DEFAULT_STEP },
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
        self.invalidate();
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
                Slot::LandingTol => p.landing_tol = value,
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
                Slot::Contact0(i) => self.contact0[i],
                _ => 0,
            };
        };
        match slot(vr) {
            Slot::Phase => sim.phase(),
            Slot::Step => sim.state.step as i32,
            Slot::Failure => sim.state.failure.map_or(0, Failure::code),
            Slot::Contact(0) => sim.contact_set().stance_code() as i32,
            Slot::Contact(_) => sim.contact_set().other_code() as i32,
            Slot::Contact0(i) => self.contact0[i],
            _ => 0,
        }
    }

    fn set_integer(&mut self, vr: u32, value: i32) {
        if let Slot::Contact0(i) = slot(vr) {
            self.contact0[i] = value;
        }
    }

    fn get_boolean(&self, vr: u32) -> bool {
        match slot(vr) {
            Slot::Fallen => self.sim.as_ref().is_some_and(|s| s.state.failure.is_some()),
            _ => false,
        }
    }

    fn exit_initialization(&mut self, log: &mut dyn Log) -> ModelResult<()> {
        let contact = match self.contact0 {
            [-1, -1] => None,
            [s, o] if (0..=3).contains(&s) && (0..=3).contains(&o) => Some(ContactSet::from_codes(s as u8, o as u8)),
            c => {
                return Err(ModelError::error(format!(
                    "contact0 = {c:?}: give both codes (0 air, 1 heel, 2 toe, 3 flat) or leave both at -1"
                )))
            }
        };
        let mut sim = Biped::with_contact(self.params.clone(), self.q0, self.qd0, self.tol, contact)
            .map_err(|e| ModelError::error(e.to_string()))?;
        log.log(
            "logEvents",
            &format!(
                "initial state q0 = {:?}: phase {} (contact {}/{}, {:?} knee)",
                self.q0,
                sim.phase(),
                sim.state.contact.stance_code(),
                sim.state.contact.other_code(),
                sim.state.knee
            ),
        );
        log_events(&mut sim, log);
        self.collision = CollisionRecord { t: sim.state.t, ..CollisionRecord::initial(sim.state.q, sim.state.qd) };
        self.sim = Some(sim);
        self.arming = GuardArming::default();
        self.invalidate();
        Ok(())
    }

    fn do_step(&mut self, t: f64, h: f64, log: &mut dyn Log) -> ModelResult<StepOutcome> {
        let Some(sim) = self.sim.as_mut() else {
            return Err(ModelError::error("fmi2DoStep before the simulation was initialised"));
        };
        let (tau, d) = (self.tau, self.d);
        fmi::model::clear_cache(&mut self.derived);
        fmi::model::clear_cache(&mut self.rhs);
        let t_end = t + h;
        // Step event by event, to record the state on the Poincare section.
        // (events at one time are bounded: the automaton refuses more than 1000 in a row within one
        // call, and this loop the same across calls)
        let mut same_time = (f64::NAN, 0u32);
        let result = loop {
            let (toe_before, step_before) = (sim.base_world().0[0], sim.state.step);
            match sim.advance_to_event(t_end, &mut |_, _, _| (tau, d)) {
                Ok(AdvanceToEvent::Event(_)) => {
                    let s = &sim.state;
                    // a swap of the legs, by the step count: the event returned may be another one
                    // at the same instant that brought the swap with it (a lift-off at a mode
                    // entry, as in the start from rest)
                    if s.step != step_before {
                        let step_length = s.toe_y - toe_before;
                        self.collision = CollisionRecord { t: s.t, q: s.q, qd: s.qd, step_length };
                    }
                    let te = s.t;
                    same_time = if te == same_time.0 { (te, same_time.1 + 1) } else { (te, 0) };
                    if same_time.1 > plant::hybrid::MAX_EVENTS_AT_ONE_TIME {
                        log_events(sim, log);
                        return Err(ModelError::error(format!(
                            "more than 1000 events at t = {te} s: the contact events do not settle; the state is kept"
                        )));
                    }
                }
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

    const STATE_VERSION: u32 = 3;

    fn serialize(&self, w: &mut Writer) {
        PlantRecord::of(self).write(w);
    }

    fn deserialize(r: &mut Reader<'_>) -> Result<Self, SerialError> {
        PlantRecord::read(r).map(PlantRecord::into_model)
    }

    fn model_exchange() -> Option<fmi::model::ModelExchangeInfo> {
        Some(me::info())
    }
}

mod me;
mod state;
#[cfg(test)]
mod tests;
mod vars;

use state::PlantRecord;
use vars::{slot, table};
pub use vars::{slots, Slot};

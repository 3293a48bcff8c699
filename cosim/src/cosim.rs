//! The co-simulation of a plant FMU and (optionally) a controller FMU.
//!
//! Both are loaded from `.fmu` archives through [`fmi::import`], connected
//! by name (every output of one with the name of an input of the other, of
//! the same type) and stepped with a fixed communication step in
//! Gauss-Seidel order:
//!
//! 1. the plant's outputs at `t` (already read after the previous step) are
//!    copied to the controller's inputs;
//! 2. the controller's outputs are read (direct feedthrough: they describe
//!    the inputs just set) and copied to the plant's inputs;
//! 3. `fmi2DoStep(plant)`, then `fmi2DoStep(controller)`;
//! 4. the plant's outputs at `t + h` are read (one `fmi2GetReal`).
//!
//! Steps 1-2 are [`CoSim::exchange`] (called by [`CoSim::step`] when it has
//! not been called at the current time), so a recorder can call it, record
//! the row at `t` (plant state and the controller output applied over the
//! step) and then step.
//!
//! The loop does not allocate: value-reference arrays and value buffers are
//! built once in [`CoSim::new`]. (One exception: an Integer or Boolean
//! connection reads its values through `fmi::import::Instance::get_integer` /
//! `get_boolean`, which return a `Vec`; Real connections, the common case,
//! are allocation-free.) Integer and Boolean outputs are read lazily, on the
//! first `plant_integer`/`plant_boolean` after a step.
//!
//! A plant step that returns fmi2Discard with fmi2Terminated true is a fall
//! (or another failure of the model): [`CoSim::step`] returns
//! [`StepStatus::Terminated`] with the FMU's last successful time and the
//! reason it logged; the outputs then describe the state at that time. Any
//! other non-OK status is a [`CosimError::Call`] with the FMU's messages.

use crate::error::{CosimError, Result};
use crate::links::Links;
use crate::member::Member;
use fmi::import::{ModelDescription, Status};
use fmi::vars::VarType;
use std::path::Path;

/// Options of a [`CoSim`].
#[derive(Debug, Clone)]
pub struct CoSimOptions {
    /// Communication step (s).
    pub step: f64,
    /// Start values of the plant, by variable name (set before every initialisation, in order).
    pub plant_start: Vec<(String, f64)>,
    /// Start values of the controller, by variable name.
    pub controller_start: Vec<(String, f64)>,
    /// Switch the FMUs' debug logging on and print every message to stderr
    /// (otherwise only warnings and errors are printed).
    pub verbose: bool,
    /// Plant Real outputs whose change after a step tells that an event happened: the plant's
    /// Integer and Boolean outputs are sent to the controller only after such a change (they
    /// are read through an allocating call). Empty, or one of them missing in the plant: they
    /// are sent at every exchange.
    pub event_outputs: Vec<String>,
    /// The plant's Real parameters that hold its initial state, in the order of the `x0` of
    /// [`CoSim::initialize`].
    pub initial_state: Vec<String>,
    /// What an FMU archive may unpack to (its size, zip bombs).
    pub unpack: fmi::import::UnpackLimits,
}

impl Default for CoSimOptions {
    fn default() -> Self {
        CoSimOptions {
            step: 1e-3,
            plant_start: Vec::new(),
            controller_start: Vec::new(),
            verbose: false,
            event_outputs: Vec::new(),
            initial_state: Vec::new(),
            unpack: fmi::import::UnpackLimits::default(),
        }
    }
}

/// What [`CoSim::step`] did.
#[derive(Debug, Clone, PartialEq)]
pub enum StepStatus {
    /// The step completed; [`CoSim::time`] advanced by the communication step.
    Ok,
    /// An FMU terminated the run (for the plant: a fall or another failure)
    /// at `time` (its last successful time); the run cannot go on.
    Terminated {
        /// The FMU's `fmi2LastSuccessfulTime`.
        time: f64,
        /// What the FMU logged (or the failure code).
        reason: String,
    },
}

/// Which FMU a connection goes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    /// The plant FMU.
    Plant,
    /// The controller FMU.
    Controller,
}

/// One connection output -> input (the same name on both sides).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Connection {
    /// The FMU whose output it is.
    pub from: Side,
    /// The variable name (output of `from`, input of the other).
    pub name: String,
    /// "Real", "Integer" or "Boolean".
    #[serde(rename = "type")]
    pub ty: &'static str,
}

/// A plant FMU and an optional controller FMU, connected by name.
pub struct CoSim {
    pub(crate) plant: Member,
    pub(crate) controller: Option<Member>,
    pub(crate) to_controller: Links,
    pub(crate) to_plant: Links,
    pub(crate) connections: Vec<Connection>,
    pub(crate) opts: CoSimOptions,
    pub(crate) initialized: bool,
    /// Completed communication steps: the time is `k * step` (no drift).
    pub(crate) k: u64,
    /// Time when terminated (the last successful time), with the reason.
    pub(crate) terminated: Option<(f64, String)>,
    /// Inputs already exchanged at the current time.
    pub(crate) exchanged: bool,
    /// Positions (in the plant's polled Real outputs) of [`CoSimOptions::event_outputs`] and
    /// their values at the last transfer of the plant's Integer/Boolean outputs.
    pub(crate) event_idx: Vec<usize>,
    pub(crate) event_seen: Vec<f64>,
    /// The plant's Integer/Boolean outputs must be transferred at the next exchange.
    pub(crate) discrete_dirty: bool,
    /// Value references of the plant's [`CoSimOptions::initial_state`] parameters (`None`: the
    /// plant lacks one of them).
    pub(crate) initial_state_vrs: Option<Vec<u32>>,
    /// Time offset for a state restored from a snapshot saved at a time that is not `k*step` (always 0 now).
    pub(crate) t0_offset: f64,
}

impl CoSim {
    /// Loads the FMUs, resolves the start values and builds the connections. Each path is a
    /// `.fmu` (unpacked into a temporary folder, removed when the `CoSim` is dropped) or a folder
    /// holding an FMU unpacked before (loaded from there, left in place).
    pub fn new(plant_fmu: &Path, controller_fmu: Option<&Path>, opts: CoSimOptions) -> Result<Self> {
        if !(opts.step.is_finite() && opts.step > 0.0) {
            return Err(CosimError::Usage(format!("the communication step must be finite and > 0, not {}", opts.step)));
        }
        let plant = Member::load(plant_fmu, "plant", &opts.plant_start, &opts.unpack, opts.verbose)?;
        let controller = match controller_fmu {
            Some(p) => Some(Member::load(p, "controller", &opts.controller_start, &opts.unpack, opts.verbose)?),
            None => {
                if let Some((n, _)) = opts.controller_start.first() {
                    return Err(CosimError::Usage(format!(
                        "a controller start value ({n}) was given but there is no controller FMU"
                    )));
                }
                None
            }
        };
        let mut plant = plant;
        let mut controller = controller;
        let mut connections = Vec::new();
        let (to_controller, to_plant) = match &controller {
            Some(c) => (
                Links::build(&plant, c, Side::Plant, &mut connections)?,
                Links::build(c, &plant, Side::Controller, &mut connections)?,
            ),
            None => (Links::default(), Links::default()),
        };
        // The plant's connected Real outputs and the discrete ones that tell
        // an event happened are read after every step; the rest (some cost
        // a dynamics evaluation in the plant) on demand.
        to_controller.poll_sources(&mut plant);
        let mut event_idx = Vec::new();
        for n in &opts.event_outputs {
            if let Some(p) = plant.poll_output(n) {
                event_idx.push(p);
            }
        }
        if event_idx.len() != opts.event_outputs.len() {
            // The plant lacks one of them: transfer the discrete outputs at every step.
            event_idx.clear();
        }
        // The controller's Real outputs connected to the plant are read at
        // every exchange, the others (e.g. the parts of the torque) on
        // demand, at the first `controller_real` after the exchange.
        if let Some(c) = controller.as_mut() {
            to_plant.poll_sources(c);
        }
        let initial_state_vrs: Option<Vec<u32>> =
            opts.initial_state.iter().map(|n| plant.var(n, VarType::Real).ok()).collect();
        Ok(CoSim {
            initial_state_vrs,
            plant,
            controller,
            to_controller,
            to_plant,
            connections,
            opts,
            initialized: false,
            k: 0,
            terminated: None,
            exchanged: false,
            t0_offset: 0.0,
            event_seen: vec![0.0; event_idx.len()],
            event_idx,
            discrete_dirty: true,
        })
    }

    /// Reads these plant Real outputs after every step too (they are read on
    /// demand otherwise, all at once, at the first access after a step).
    pub fn watch_plant(&mut self, names: &[&str]) -> Result<()> {
        for n in names {
            if self.plant.poll_output(n).is_none() {
                return Err(CosimError::Usage(format!("plant has no Real output {n:?}")));
            }
        }
        Ok(())
    }

    /// The connections made (plant -> controller first).
    pub fn connections(&self) -> &[Connection] {
        &self.connections
    }

    /// The options.
    pub fn options(&self) -> &CoSimOptions {
        &self.opts
    }

    /// Whether a controller FMU is loaded.
    pub fn has_controller(&self) -> bool {
        self.controller.is_some()
    }

    /// The plant's model description.
    pub fn plant_description(&self) -> &ModelDescription {
        &self.plant.md
    }

    /// The controller's model description.
    pub fn controller_description(&self) -> Option<&ModelDescription> {
        self.controller.as_ref().map(|c| &c.md)
    }

    /// Start values applied at every later [`CoSim::initialize`] after those of the options
    /// (replacing the previous call's): the values of one run of a study, on FMUs loaded once.
    /// A name the FMU does not have, or cannot set, is an error and changes nothing.
    pub fn set_run_start(&mut self, plant: &[(String, f64)], controller: &[(String, f64)]) -> Result<()> {
        let p = self.plant.resolve_start(plant)?;
        let c = match self.controller.as_ref() {
            Some(m) => m.resolve_start(controller)?,
            None if controller.is_empty() => Vec::new(),
            None => {
                return Err(CosimError::Usage(format!(
                    "a controller start value ({}) was given but there is no controller FMU",
                    controller[0].0
                )))
            }
        };
        self.plant.run_start = p;
        if let Some(m) = self.controller.as_mut() {
            m.run_start = c;
        }
        Ok(())
    }

    /// (Re-)initialises: `fmi2Reset` if already initialised, the start
    /// values (those of the options, then those of [`CoSim::set_run_start`]), then, if given, the plant's initial state `x0`: the values of the plant
    /// parameters [`CoSimOptions::initial_state`], in that order, overriding start values of
    /// those; and the initialisation mode of both FMUs.
    pub fn initialize(&mut self, x0: Option<&[f64]>) -> Result<()> {
        let t0 = 0.0;
        for u in std::iter::once(&mut self.plant).chain(self.controller.as_mut()) {
            if self.initialized {
                let st = u.inst.get_mut().reset();
                u.check("fmi2Reset", st)?;
            }
            let st = u.inst.get_mut().setup_experiment(None, t0, None);
            u.check("fmi2SetupExperiment", st)?;
            for &(vr, ty, x) in u.start.iter().chain(&u.run_start) {
                let name = u.md.variables.iter().find(|v| v.vr == vr && v.ty == ty).map_or("?", |v| v.name.as_str());
                u.set_value(vr, ty, x, name)?;
            }
        }
        // Any failure below leaves the FMUs in a state that needs a reset.
        self.initialized = true;
        if let Some(x) = x0 {
            let vrs = self
                .initial_state_vrs
                .as_ref()
                .ok_or_else(|| CosimError::NoInitialState { names: self.opts.initial_state.clone() })?;
            if vrs.len() != x.len() {
                return Err(CosimError::Usage(format!(
                    "the initial state has {} values, the options name {} plant parameters",
                    x.len(),
                    vrs.len()
                )));
            }
            let st = self.plant.inst.get_mut().set_real(vrs, x);
            self.plant
                .check(&format!("setting the initial state {} = {x:?}", self.opts.initial_state.join(", ")), st)?;
        }
        for u in std::iter::once(&mut self.plant).chain(self.controller.as_mut()) {
            let st = u.inst.get_mut().enter_initialization_mode();
            u.check("fmi2EnterInitializationMode", st)?;
        }
        for u in std::iter::once(&mut self.plant).chain(self.controller.as_mut()) {
            let st = u.inst.get_mut().exit_initialization_mode();
            u.check("fmi2ExitInitializationMode", st)?;
        }
        self.k = 0;
        self.t0_offset = t0;
        self.terminated = None;
        self.exchanged = false;
        self.discrete_dirty = true;
        self.plant.read_polled()?;
        if let Some(c) = self.controller.as_mut() {
            c.read_polled()?;
            c.inst.get_mut().take_messages();
        }
        self.plant.inst.get_mut().take_messages();
        Ok(())
    }

    /// Whether [`CoSim::initialize`] (or a restore) has run.
    pub fn is_initialized(&self) -> bool {
        self.initialized
    }

    /// The master's time: the current communication point, or the time of
    /// the termination.
    pub fn time(&self) -> f64 {
        match &self.terminated {
            Some((t, _)) => *t,
            None => self.t0_offset + self.k as f64 * self.opts.step,
        }
    }

    /// Completed communication steps since the initialisation.
    pub fn steps_done(&self) -> u64 {
        self.k
    }

    /// The termination (time, reason), if the run has ended.
    pub fn terminated(&self) -> Option<(f64, &str)> {
        self.terminated.as_ref().map(|(t, r)| (*t, r.as_str()))
    }

    /// Gauss-Seidel exchange at the current time: plant outputs -> controller
    /// inputs, controller outputs (read now) -> plant inputs. Idempotent
    /// until the next step.
    pub fn exchange(&mut self) -> Result<()> {
        if !self.initialized {
            return Err(CosimError::Usage("the co-simulation is not initialised".into()));
        }
        if self.exchanged {
            return Ok(());
        }
        if let Some(c) = self.controller.as_mut() {
            // The plant's Integer and Boolean outputs change only at events, and an event
            // changes one of the event outputs: read them only then (fmi::import's
            // get_integer allocates).
            let polled = &self.plant.polled;
            let discrete = self.discrete_dirty
                || self.event_idx.is_empty()
                || self.event_idx.iter().zip(&self.event_seen).any(|(&p, &seen)| polled[p] != seen);
            self.to_controller.transfer(&self.plant, c, discrete)?;
            if discrete {
                for (seen, &p) in self.event_seen.iter_mut().zip(&self.event_idx) {
                    *seen = polled[p];
                }
                self.discrete_dirty = false;
            }
            c.read_polled()?;
            if self.terminated.is_none() {
                self.to_plant.transfer(c, &mut self.plant, true)?;
                // Outputs such as the ground reaction depend on the inputs.
                self.plant.reals_stale.set(true);
            }
        }
        self.exchanged = true;
        Ok(())
    }

    /// One communication step (exchange first if not yet done at this time).
    /// After a termination, returns the same `Terminated` again.
    pub fn step(&mut self) -> Result<StepStatus> {
        if let Some((time, reason)) = &self.terminated {
            return Ok(StepStatus::Terminated { time: *time, reason: reason.clone() });
        }
        self.exchange()?;
        let t = self.time();
        let h = self.opts.step;
        let st = self.plant.inst.get_mut().do_step(t, h, true);
        if let Some(s) = self.finish_step(false, t, h, st)? {
            return Ok(s);
        }
        if let Some(c) = self.controller.as_mut() {
            let st = c.inst.get_mut().do_step(t, h, true);
            if let Some(s) = self.finish_step(true, t, h, st)? {
                return Ok(s);
            }
        }
        self.k += 1;
        self.exchanged = false;
        self.plant.read_polled()?;
        if self.opts.verbose {
            // The sink printed them already; do not let them pile up.
            self.plant.inst.get_mut().take_messages();
            if let Some(c) = self.controller.as_mut() {
                c.inst.get_mut().take_messages();
            }
        }
        Ok(StepStatus::Ok)
    }

    /// Handles the status of one fmi2DoStep: `None` to go on.
    fn finish_step(&mut self, controller: bool, t: f64, h: f64, st: Status) -> Result<Option<StepStatus>> {
        let u = if controller { self.controller.as_mut().expect("controller") } else { &mut self.plant };
        match st {
            Status::OK | Status::Warning => Ok(None),
            Status::Discard => {
                let term =
                    u.inst.get_mut().terminated().map_err(|s| u.err("fmi2GetBooleanStatus(fmi2Terminated)", s))?;
                if !term {
                    return Err(u.err(&format!("fmi2DoStep({t}, {h}) (not terminated)"), st));
                }
                let time = u
                    .inst
                    .get_mut()
                    .last_successful_time()
                    .map_err(|s| u.err("fmi2GetRealStatus(fmi2LastSuccessfulTime)", s))?;
                let msg = u.last_message(Status::Discard);
                let who = u.name.clone();
                if !controller {
                    self.plant.read_polled()?;
                }
                let reason = match (controller, msg) {
                    (false, Some(m)) => m,
                    (false, None) => format!("{who} terminated without a message"),
                    (true, m) => format!("{who}: {}", m.unwrap_or_else(|| "terminated".into())),
                };
                self.terminated = Some((time, reason.clone()));
                Ok(Some(StepStatus::Terminated { time, reason }))
            }
            _ => Err(u.err(&format!("fmi2DoStep({t}, {h})"), st)),
        }
    }

    /// A Real variable of the plant (outputs from the cache; any other
    /// variable is read from the FMU).
    pub fn plant_real(&self, name: &str) -> Result<f64> {
        self.plant.real(name)
    }

    /// An Integer variable of the plant (outputs from the cache, anything else from the FMU).
    pub fn plant_integer(&self, name: &str) -> Result<i32> {
        self.plant.integer(name)
    }

    /// A Boolean variable of the plant (outputs from the cache, anything else from the FMU).
    pub fn plant_boolean(&self, name: &str) -> Result<bool> {
        self.plant.boolean(name)
    }

    /// A Real variable of the controller. Its outputs connected to the plant
    /// are those read at the last exchange; the others are read at the first
    /// call after the exchange (the same values for a controller whose
    /// outputs change only with its inputs, like this project's static law;
    /// for a controller with a state, call this before [`CoSim::step`]).
    pub fn controller_real(&self, name: &str) -> Result<f64> {
        self.controller.as_ref().ok_or_else(|| CosimError::NoController { name: name.into() })?.real(name)
    }

    /// An Integer variable of the controller.
    pub fn controller_integer(&self, name: &str) -> Result<i32> {
        self.controller.as_ref().ok_or_else(|| CosimError::NoController { name: name.into() })?.integer(name)
    }

    /// Names of the recorded columns: the plant's outputs (Real, Integer,
    /// Boolean), then the controller's (prefixed with `controller.` where a
    /// name is also a plant output).
    pub fn output_names(&self) -> Vec<String> {
        let p = &self.plant;
        let mut v: Vec<String> = p.real_names.iter().chain(&p.int_names).chain(&p.bool_names).cloned().collect();
        if let Some(c) = &self.controller {
            for n in c.real_names.iter().chain(&c.int_names).chain(&c.bool_names) {
                if p.outputs.contains_key(n) {
                    v.push(format!("controller.{n}"));
                } else {
                    v.push(n.clone());
                }
            }
        }
        v
    }

    /// Appends the current values of [`CoSim::output_names`] (Integers and
    /// Booleans as numbers) to `row`.
    pub fn output_values(&self, row: &mut Vec<f64>) -> Result<()> {
        for u in std::iter::once(&self.plant).chain(self.controller.as_ref()) {
            u.read_all_reals()?;
            row.extend_from_slice(&u.reals.borrow());
            u.read_discrete()?;
            row.extend(u.ints.borrow().iter().map(|&i| i as f64));
            row.extend(u.bools.borrow().iter().map(|&b| b as u8 as f64));
        }
        Ok(())
    }
}

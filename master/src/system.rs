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
//! other non-OK status is an `Err` with the FMU's messages.

use fmi::import::{ExtractedFmu, FmuState, Instance, LogMessage, ModelDescription, Status};
use fmi::vars::{Causality, VarType};
use std::cell::{Cell, RefCell};
use std::collections::HashMap;
use std::path::Path;

/// Plant Real outputs read after every step besides the connected ones: a
/// change of these tells that an event (or a ground collision) happened.
pub const WATCHED: &[&str] = &["t_event", "t_collision"];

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
}

impl Default for CoSimOptions {
    fn default() -> Self {
        CoSimOptions { step: 1e-3, plant_start: Vec::new(), controller_start: Vec::new(), verbose: false }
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

/// Saved states of both FMUs and of the master (see [`CoSim::save`]).
/// Free it with [`CoSim::free_snapshot`] (else it lives until the CoSim is dropped).
#[derive(Debug)]
pub struct Snapshot {
    plant: FmuState,
    controller: Option<FmuState>,
    k: u64,
    t0_offset: f64,
    terminated: Option<(f64, String)>,
}

/// A [`Snapshot`] as bytes ([`CoSim::serialize_snapshot`]).
#[derive(Debug, Clone, PartialEq)]
pub struct SerializedSnapshot {
    /// The plant's serialised FMU state.
    pub plant: Vec<u8>,
    /// The controller's, if there is one.
    pub controller: Option<Vec<u8>>,
    k: u64,
    t0_offset: f64,
    terminated: Option<(f64, String)>,
}

/// One loaded FMU with its output caches.
struct Unit {
    name: String,
    md: ModelDescription,
    inst: RefCell<Instance>,
    can_state: bool,
    /// Start values, resolved: (vr, type, value).
    start: Vec<(u32, VarType, f64)>,
    real_vrs: Vec<u32>,
    real_names: Vec<String>,
    reals: RefCell<Vec<f64>>,
    /// Position in `hot_vrs` of each Real output read after every step
    /// (connected or watched; `None`: read on demand, into `reals`). The
    /// connected ones come first, in the order of their connections, so
    /// that `hot_buf` starts with the values a [`Links::transfer`] sends.
    hot_pos: Vec<Option<usize>>,
    hot_vrs: Vec<u32>,
    /// The hot outputs' values, read by [`Unit::refresh_reals`].
    hot_buf: Vec<f64>,
    /// `reals` is out of date (its hot values are in `hot_buf`).
    cold_stale: Cell<bool>,
    int_vrs: Vec<u32>,
    int_names: Vec<String>,
    ints: RefCell<Vec<i32>>,
    bool_vrs: Vec<u32>,
    bool_names: Vec<String>,
    bools: RefCell<Vec<bool>>,
    /// Integer/Boolean caches out of date.
    discrete_stale: Cell<bool>,
    /// Output name -> (type, index into the cache of that type).
    outputs: HashMap<String, (VarType, usize)>,
    // Declared last: dropped after the instance (and the library) are gone.
    _fmu: ExtractedFmu,
}

fn messages_text(msgs: &[LogMessage], min: Status) -> String {
    let v: Vec<String> = msgs
        .iter()
        .filter(|m| matches!(m.status, Status::Invalid(_)) || m.status >= min)
        .map(|m| m.message.clone())
        .collect();
    if v.is_empty() {
        "no message logged".into()
    } else {
        v.join("; ")
    }
}

impl Unit {
    fn load(path: &Path, name: &str, start: &[(String, f64)], verbose: bool) -> Result<Unit, String> {
        let fmu = ExtractedFmu::open_temp(path).map_err(|e| format!("{name} FMU {}: {e}", path.display()))?;
        let md = fmu.model_description.clone();
        let cs = md.co_simulation.as_ref().ok_or_else(|| format!("{name} FMU {}: not a co-simulation FMU", path.display()))?;
        let can_state = cs.flag("canGetAndSetFMUstate");
        let lib = fmu.load().map_err(|e| format!("{name} FMU {}: {e}", path.display()))?;
        let label = name.to_string();
        let sink = move |m: &LogMessage| {
            let show = verbose || matches!(m.status, Status::Warning | Status::Error | Status::Fatal | Status::Invalid(_));
            if show {
                eprintln!("[{label}] {:?} {}: {}", m.status, m.category, m.message);
            }
        };
        let inst = Instance::with_sink(lib, name, &md.guid, Some(&fmu.resource_uri()), verbose, sink).map_err(|e| format!("{name} FMU {}: {e}", path.display()))?;
        let mut u = Unit {
            name: name.to_string(),
            inst: RefCell::new(inst),
            can_state,
            start: Vec::new(),
            real_vrs: Vec::new(),
            real_names: Vec::new(),
            reals: RefCell::new(Vec::new()),
            hot_pos: Vec::new(),
            hot_vrs: Vec::new(),
            hot_buf: Vec::new(),
            cold_stale: Cell::new(true),
            int_vrs: Vec::new(),
            int_names: Vec::new(),
            ints: RefCell::new(Vec::new()),
            bool_vrs: Vec::new(),
            bool_names: Vec::new(),
            bools: RefCell::new(Vec::new()),
            discrete_stale: Cell::new(true),
            outputs: HashMap::new(),
            md,
            _fmu: fmu,
        };
        for v in &u.md.variables {
            if v.causality != Causality::Output {
                continue;
            }
            let idx = match v.ty {
                VarType::Real => {
                    u.real_vrs.push(v.vr);
                    u.real_names.push(v.name.clone());
                    u.real_vrs.len() - 1
                }
                VarType::Integer => {
                    u.int_vrs.push(v.vr);
                    u.int_names.push(v.name.clone());
                    u.int_vrs.len() - 1
                }
                VarType::Boolean => {
                    u.bool_vrs.push(v.vr);
                    u.bool_names.push(v.name.clone());
                    u.bool_vrs.len() - 1
                }
                VarType::String => continue,
            };
            u.outputs.insert(v.name.clone(), (v.ty, idx));
        }
        *u.reals.get_mut() = vec![0.0; u.real_vrs.len()];
        u.hot_pos = vec![None; u.real_vrs.len()];
        *u.ints.get_mut() = vec![0; u.int_vrs.len()];
        *u.bools.get_mut() = vec![false; u.bool_vrs.len()];
        for (n, x) in start {
            let v = u.md.variable(n).ok_or_else(|| format!("{name} FMU has no variable {n:?}"))?;
            if matches!(v.causality, Causality::Output | Causality::Independent | Causality::CalculatedParameter) {
                return Err(format!("{name} variable {n} is an {:?} and cannot be given a start value", v.causality));
            }
            if v.ty == VarType::String {
                return Err(format!("{name} variable {n} is a String"));
            }
            u.start.push((v.vr, v.ty, *x));
        }
        Ok(u)
    }

    /// The message of a failed call (with the unit's pending log messages); only on error paths.
    #[cold]
    fn err(&self, what: &str, st: Status) -> String {
        let msgs = self.inst.borrow().take_messages();
        format!("{}: {what} returned {st:?}: {}", self.name, messages_text(&msgs, Status::Warning))
    }

    #[inline]
    fn check(&self, what: &str, st: Status) -> Result<(), String> {
        if st.is_ok() {
            Ok(())
        } else {
            Err(self.err(what, st))
        }
    }

    fn set_value(&self, vr: u32, ty: VarType, x: f64, name: &str) -> Result<(), String> {
        let mut i = self.inst.borrow_mut();
        let st = match ty {
            VarType::Real => i.set_real(&[vr], &[x]),
            VarType::Integer => {
                if x.fract() != 0.0 || x.abs() > i32::MAX as f64 {
                    return Err(format!("{}: {name} is an Integer, {x} is not one", self.name));
                }
                i.set_integer(&[vr], &[x as i32])
            }
            VarType::Boolean => i.set_boolean(&[vr], &[x != 0.0]),
            VarType::String => return Err(format!("{}: {name} is a String", self.name)),
        };
        drop(i);
        self.check(&format!("setting {name} = {x}"), st)
    }

    /// Makes Real output `i` hot; its position in `hot_buf`.
    fn set_hot(&mut self, i: usize) -> usize {
        *self.hot_pos[i].get_or_insert_with(|| {
            self.hot_vrs.push(self.real_vrs[i]);
            self.hot_buf.push(0.0);
            self.hot_vrs.len() - 1
        })
    }

    /// After a step or an input change: reads the hot Real outputs into
    /// `hot_buf` (one fmi2GetReal, no allocation) and marks the rest out of date.
    fn refresh_reals(&mut self) -> Result<(), String> {
        self.discrete_stale.set(true);
        self.cold_stale.set(true);
        let st = self.inst.get_mut().get_real_into(&self.hot_vrs, &mut self.hot_buf);
        self.check("fmi2GetReal of the outputs", st)
    }

    /// Reads every Real output into `reals` if it is out of date.
    fn refresh_all_reals(&self) -> Result<(), String> {
        if !self.cold_stale.get() {
            return Ok(());
        }
        let st = self.inst.borrow_mut().get_real_into(&self.real_vrs, &mut self.reals.borrow_mut());
        self.check("fmi2GetReal of the outputs", st)?;
        self.cold_stale.set(false);
        Ok(())
    }

    fn refresh_discrete(&self) -> Result<(), String> {
        if !self.discrete_stale.get() {
            return Ok(());
        }
        let mut i = self.inst.borrow_mut();
        if !self.int_vrs.is_empty() {
            let v = i.get_integer(&self.int_vrs);
            match v {
                Ok(v) => self.ints.borrow_mut().copy_from_slice(&v),
                Err(st) => {
                    drop(i);
                    return Err(self.err("fmi2GetInteger of the outputs", st));
                }
            }
        }
        if !self.bool_vrs.is_empty() {
            match i.get_boolean(&self.bool_vrs) {
                Ok(v) => self.bools.borrow_mut().copy_from_slice(&v),
                Err(st) => {
                    drop(i);
                    return Err(self.err("fmi2GetBoolean of the outputs", st));
                }
            }
        }
        self.discrete_stale.set(false);
        Ok(())
    }

    fn var(&self, name: &str, ty: VarType) -> Result<u32, String> {
        let v = self.md.variable(name).ok_or_else(|| format!("{} FMU has no variable {name:?}", self.name))?;
        if v.ty != ty {
            return Err(format!("{} variable {name} is a {}, not a {}", self.name, v.ty.name(), ty.name()));
        }
        Ok(v.vr)
    }

    fn real(&self, name: &str) -> Result<f64, String> {
        if let Some(&(VarType::Real, i)) = self.outputs.get(name) {
            if let Some(p) = self.hot_pos[i] {
                return Ok(self.hot_buf[p]);
            }
            self.refresh_all_reals()?;
            return Ok(self.reals.borrow()[i]);
        }
        let vr = self.var(name, VarType::Real)?;
        let r = self.inst.borrow_mut().get_real(&[vr]);
        r.map(|v| v[0]).map_err(|st| self.err(&format!("fmi2GetReal({name})"), st))
    }

    fn integer(&self, name: &str) -> Result<i32, String> {
        if let Some(&(VarType::Integer, i)) = self.outputs.get(name) {
            self.refresh_discrete()?;
            return Ok(self.ints.borrow()[i]);
        }
        let vr = self.var(name, VarType::Integer)?;
        let r = self.inst.borrow_mut().get_integer(&[vr]);
        r.map(|v| v[0]).map_err(|st| self.err(&format!("fmi2GetInteger({name})"), st))
    }

    fn boolean(&self, name: &str) -> Result<bool, String> {
        if let Some(&(VarType::Boolean, i)) = self.outputs.get(name) {
            self.refresh_discrete()?;
            return Ok(self.bools.borrow()[i]);
        }
        let vr = self.var(name, VarType::Boolean)?;
        let r = self.inst.borrow_mut().get_boolean(&[vr]);
        r.map(|v| v[0]).map_err(|st| self.err(&format!("fmi2GetBoolean({name})"), st))
    }

    /// The newest message of at least `min` status (draining the log).
    fn last_message(&self, min: Status) -> Option<String> {
        let msgs = self.inst.borrow().take_messages();
        msgs.iter().rev().find(|m| m.status >= min).map(|m| m.message.clone())
    }
}

/// Connections from one unit's outputs to the other's inputs.
#[derive(Default)]
struct Links {
    /// Indices into the source's Real output cache; [`Links::make_hot`] makes
    /// them the first hot outputs of the source, in this order.
    real_src: Vec<usize>,
    real_dst: Vec<u32>,
    int_src: Vec<u32>,
    int_dst: Vec<u32>,
    bool_src: Vec<u32>,
    bool_dst: Vec<u32>,
}

impl Links {
    fn build(src: &Unit, dst: &Unit, from: Side, list: &mut Vec<Connection>) -> Result<Links, String> {
        let mut l = Links::default();
        for v in &src.md.variables {
            if v.causality != Causality::Output {
                continue;
            }
            let Some(d) = dst.md.variable(&v.name) else { continue };
            if d.causality != Causality::Input {
                continue;
            }
            if d.ty != v.ty {
                return Err(format!(
                    "cannot connect {} output {} ({}) to {} input {} ({}): the types differ",
                    src.name,
                    v.name,
                    v.ty.name(),
                    dst.name,
                    d.name,
                    d.ty.name()
                ));
            }
            match v.ty {
                VarType::Real => {
                    l.real_src.push(src.outputs[&v.name].1);
                    l.real_dst.push(d.vr);
                }
                VarType::Integer => {
                    l.int_src.push(v.vr);
                    l.int_dst.push(d.vr);
                }
                VarType::Boolean => {
                    l.bool_src.push(v.vr);
                    l.bool_dst.push(d.vr);
                }
                VarType::String => continue,
            }
            list.push(Connection { from, name: v.name.clone(), ty: v.ty.name() });
        }
        Ok(l)
    }

    /// Makes the connected Real outputs the first hot outputs of `src` (it
    /// has none yet), so that [`Links::transfer`] sends a prefix of its `hot_buf`.
    fn make_hot(&self, src: &mut Unit) {
        for (k, &i) in self.real_src.iter().enumerate() {
            let p = src.set_hot(i);
            debug_assert_eq!(p, k, "the connected outputs must be made hot first");
        }
    }

    /// Sends the source's hot Real outputs that are connected (read at its
    /// last refresh; no copy) and reads its Integer and Boolean ones into the
    /// destination's inputs. `discrete`: also the Integer and Boolean connections.
    fn transfer(&self, src: &Unit, dst: &mut Unit, discrete: bool) -> Result<(), String> {
        if !self.real_dst.is_empty() {
            let st = dst.inst.get_mut().set_real(&self.real_dst, &src.hot_buf[..self.real_dst.len()]);
            dst.check("fmi2SetReal of the connected inputs", st)?;
        }
        if discrete && !self.int_src.is_empty() {
            let v = src.inst.borrow_mut().get_integer(&self.int_src);
            let v = v.map_err(|st| src.err("fmi2GetInteger of the connected outputs", st))?;
            let st = dst.inst.get_mut().set_integer(&self.int_dst, &v);
            dst.check("fmi2SetInteger of the connected inputs", st)?;
        }
        if discrete && !self.bool_src.is_empty() {
            let v = src.inst.borrow_mut().get_boolean(&self.bool_src);
            let v = v.map_err(|st| src.err("fmi2GetBoolean of the connected outputs", st))?;
            let st = dst.inst.get_mut().set_boolean(&self.bool_dst, &v);
            dst.check("fmi2SetBoolean of the connected inputs", st)?;
        }
        Ok(())
    }
}

/// A plant FMU and an optional controller FMU, connected by name.
pub struct CoSim {
    plant: Unit,
    controller: Option<Unit>,
    to_controller: Links,
    to_plant: Links,
    connections: Vec<Connection>,
    opts: CoSimOptions,
    initialized: bool,
    /// Completed communication steps: the time is `k * step` (no drift).
    k: u64,
    /// Time when terminated (the last successful time), with the reason.
    terminated: Option<(f64, String)>,
    /// Inputs already exchanged at the current time.
    exchanged: bool,
    /// Positions (in the plant's hot Real outputs) of [`WATCHED`] and their
    /// values at the last transfer of the plant's Integer/Boolean outputs.
    event_idx: Vec<usize>,
    event_seen: Vec<f64>,
    /// The plant's Integer/Boolean outputs must be transferred at the next exchange.
    discrete_dirty: bool,
    /// Value references of the plant's `q0[1..6]`, `qd0[1..6]`.
    x0_vrs: Option<[u32; 12]>,
    /// Time offset for a state restored from a snapshot saved at a time that is not `k*step` (always 0 now).
    t0_offset: f64,
}

impl CoSim {
    /// Loads the FMUs, resolves the start values and builds the connections.
    pub fn new(plant_fmu: &Path, controller_fmu: Option<&Path>, opts: CoSimOptions) -> Result<Self, String> {
        if !(opts.step.is_finite() && opts.step > 0.0) {
            return Err(format!("the communication step must be finite and > 0, not {}", opts.step));
        }
        let plant = Unit::load(plant_fmu, "plant", &opts.plant_start, opts.verbose)?;
        let controller = match controller_fmu {
            Some(p) => Some(Unit::load(p, "controller", &opts.controller_start, opts.verbose)?),
            None => {
                if let Some((n, _)) = opts.controller_start.first() {
                    return Err(format!("a controller start value ({n}) was given but there is no controller FMU"));
                }
                None
            }
        };
        let mut plant = plant;
        let mut controller = controller;
        let mut connections = Vec::new();
        let (to_controller, to_plant) = match &controller {
            Some(c) => (Links::build(&plant, c, Side::Plant, &mut connections)?, Links::build(c, &plant, Side::Controller, &mut connections)?),
            None => (Links::default(), Links::default()),
        };
        // The plant's connected Real outputs and the discrete ones that tell
        // an event happened are read after every step; the rest (some cost
        // a dynamics evaluation in the plant) on demand.
        to_controller.make_hot(&mut plant);
        let mut event_idx = Vec::new();
        for n in WATCHED {
            if let Some(&(VarType::Real, i)) = plant.outputs.get(*n) {
                event_idx.push(plant.set_hot(i));
            }
        }
        if event_idx.len() != WATCHED.len() {
            // Not this project's plant: transfer the discrete outputs at every step.
            event_idx.clear();
        }
        // The controller's Real outputs connected to the plant are read at
        // every exchange, the others (e.g. the parts of the torque) on
        // demand, at the first `controller_real` after the exchange.
        if let Some(c) = controller.as_mut() {
            to_plant.make_hot(c);
        }
        let x0_names = (1..=6).map(|i| format!("q0[{i}]")).chain((1..=6).map(|i| format!("qd0[{i}]")));
        let x0_vrs: Option<Vec<u32>> = x0_names.map(|n| plant.var(&n, VarType::Real).ok()).collect();
        let x0_vrs = x0_vrs.map(|v| std::array::from_fn(|i| v[i]));
        Ok(CoSim {
            x0_vrs, plant, controller, to_controller, to_plant, connections, opts, initialized: false, k: 0, terminated: None, exchanged: false, t0_offset: 0.0, event_seen: vec![0.0; event_idx.len()], event_idx, discrete_dirty: true })
    }

    /// Reads these plant Real outputs after every step too (they are read on
    /// demand otherwise, all at once, at the first access after a step).
    pub fn watch_plant(&mut self, names: &[&str]) -> Result<(), String> {
        for n in names {
            match self.plant.outputs.get(*n) {
                Some(&(VarType::Real, i)) => {
                    self.plant.set_hot(i);
                }
                _ => return Err(format!("plant has no Real output {n:?}")),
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

    /// (Re-)initialises: `fmi2Reset` if already initialised, the start
    /// values, then, if given, the plant's initial state `x0 = [q0[1..6],
    /// qd0[1..6]]` (plant parameters `q0[i]`, `qd0[i]`, overriding start
    /// values of those), and the initialisation mode of both FMUs.
    pub fn initialize(&mut self, x0: Option<&[f64; 12]>) -> Result<(), String> {
        let t0 = 0.0;
        for u in std::iter::once(&mut self.plant).chain(self.controller.as_mut()) {
            if self.initialized {
                let st = u.inst.get_mut().reset();
                u.check("fmi2Reset", st)?;
            }
            let st = u.inst.get_mut().setup_experiment(None, t0, None);
            u.check("fmi2SetupExperiment", st)?;
            for &(vr, ty, x) in &u.start {
                let name = u.md.variables.iter().find(|v| v.vr == vr && v.ty == ty).map_or("?", |v| v.name.as_str());
                u.set_value(vr, ty, x, name)?;
            }
        }
        // Any failure below leaves the FMUs in a state that needs a reset.
        self.initialized = true;
        if let Some(x) = x0 {
            let vrs = self.x0_vrs.as_ref().ok_or("the plant FMU has no Real parameters q0[1..6], qd0[1..6] for the initial state")?;
            let st = self.plant.inst.get_mut().set_real(vrs, x);
            self.plant.check(&format!("setting the initial state q0, qd0 = {x:?}"), st)?;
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
        self.plant.refresh_reals()?;
        if let Some(c) = self.controller.as_mut() {
            c.refresh_reals()?;
            c.inst.get_mut().take_messages();
        }
        self.plant.inst.get_mut().take_messages();
        Ok(())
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
    pub fn exchange(&mut self) -> Result<(), String> {
        if !self.initialized {
            return Err("the co-simulation is not initialised".into());
        }
        if self.exchanged {
            return Ok(());
        }
        if let Some(c) = self.controller.as_mut() {
            // The plant's Integer and Boolean outputs (phase, step, ...)
            // change only at events, and an event changes t_event (or
            // t_collision): read them only then (fmi::import's
            // get_integer allocates).
            let hot = &self.plant.hot_buf;
            let discrete = self.discrete_dirty || self.event_idx.is_empty() || self.event_idx.iter().zip(&self.event_seen).any(|(&p, &seen)| hot[p] != seen);
            self.to_controller.transfer(&self.plant, c, discrete)?;
            if discrete {
                for (seen, &p) in self.event_seen.iter_mut().zip(&self.event_idx) {
                    *seen = hot[p];
                }
                self.discrete_dirty = false;
            }
            c.refresh_reals()?;
            if self.terminated.is_none() {
                self.to_plant.transfer(c, &mut self.plant, true)?;
                // Outputs such as the ground reaction depend on the inputs.
                self.plant.cold_stale.set(true);
            }
        }
        self.exchanged = true;
        Ok(())
    }

    /// One communication step (exchange first if not yet done at this time).
    /// After a termination, returns the same `Terminated` again.
    pub fn step(&mut self) -> Result<StepStatus, String> {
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
        self.plant.refresh_reals()?;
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
    fn finish_step(&mut self, controller: bool, t: f64, h: f64, st: Status) -> Result<Option<StepStatus>, String> {
        let u = if controller { self.controller.as_mut().expect("controller") } else { &mut self.plant };
        match st {
            Status::OK | Status::Warning => Ok(None),
            Status::Discard => {
                let term = u.inst.get_mut().terminated().map_err(|s| u.err("fmi2GetBooleanStatus(fmi2Terminated)", s))?;
                if !term {
                    return Err(u.err(&format!("fmi2DoStep({t}, {h}) (not terminated)"), st));
                }
                let time = u.inst.get_mut().last_successful_time().map_err(|s| u.err("fmi2GetRealStatus(fmi2LastSuccessfulTime)", s))?;
                let msg = u.last_message(Status::Discard);
                let who = u.name.clone();
                if !controller {
                    self.plant.refresh_reals()?;
                }
                let reason = match (controller, msg) {
                    (false, Some(m)) => m,
                    (false, None) => format!("plant failure code {}", self.plant.integer("failure").unwrap_or(-1)),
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
    pub fn plant_real(&self, name: &str) -> Result<f64, String> {
        self.plant.real(name)
    }

    /// An Integer variable of the plant (`step`, `phase`, `failure`, ...).
    pub fn plant_integer(&self, name: &str) -> Result<i32, String> {
        self.plant.integer(name)
    }

    /// A Boolean variable of the plant (`fallen`).
    pub fn plant_boolean(&self, name: &str) -> Result<bool, String> {
        self.plant.boolean(name)
    }

    /// A Real variable of the controller. Its outputs connected to the plant
    /// are those read at the last exchange; the others are read at the first
    /// call after the exchange (the same values for a controller whose
    /// outputs change only with its inputs, like this project's static law;
    /// for a controller with a state, call this before [`CoSim::step`]).
    pub fn controller_real(&self, name: &str) -> Result<f64, String> {
        self.controller.as_ref().ok_or_else(|| format!("no controller FMU (asked for {name})"))?.real(name)
    }

    /// An Integer variable of the controller.
    pub fn controller_integer(&self, name: &str) -> Result<i32, String> {
        self.controller.as_ref().ok_or_else(|| format!("no controller FMU (asked for {name})"))?.integer(name)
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
    pub fn output_values(&self, row: &mut Vec<f64>) -> Result<(), String> {
        for u in std::iter::once(&self.plant).chain(self.controller.as_ref()) {
            u.refresh_all_reals()?;
            row.extend_from_slice(&u.reals.borrow());
            u.refresh_discrete()?;
            row.extend(u.ints.borrow().iter().map(|&i| i as f64));
            row.extend(u.bools.borrow().iter().map(|&b| b as u8 as f64));
        }
        Ok(())
    }

    /// Saves both FMUs' states (`fmi2GetFMUstate`) and the master's time.
    pub fn save(&mut self) -> Result<Snapshot, String> {
        let mut s = Snapshot { plant: FmuState::default(), controller: None, k: 0, t0_offset: 0.0, terminated: None };
        self.save_into(&mut s)?;
        Ok(s)
    }

    /// Like [`CoSim::save`], overwriting `s` in place (no new FMU states after the first).
    pub fn save_into(&mut self, s: &mut Snapshot) -> Result<(), String> {
        if !self.initialized {
            return Err("save: the co-simulation is not initialised".into());
        }
        for u in std::iter::once(&self.plant).chain(self.controller.as_ref()) {
            if !u.can_state {
                return Err(format!("{} FMU cannot get and set its state (canGetAndSetFMUstate is false)", u.name));
            }
        }
        let st = self.plant.inst.get_mut().get_state(&mut s.plant);
        self.plant.check("fmi2GetFMUstate", st)?;
        if let Some(c) = self.controller.as_mut() {
            let cs = s.controller.get_or_insert_with(FmuState::default);
            let st = c.inst.get_mut().get_state(cs);
            c.check("fmi2GetFMUstate", st)?;
        }
        s.k = self.k;
        s.t0_offset = self.t0_offset;
        s.terminated = self.terminated.clone();
        Ok(())
    }

    /// Restores a [`Snapshot`] of this CoSim (`fmi2SetFMUstate` of both).
    pub fn restore(&mut self, s: &Snapshot) -> Result<(), String> {
        if s.plant.0.is_null() || s.controller.is_some() != self.controller.is_some() {
            return Err("restore: the snapshot does not belong to this co-simulation (or was freed)".into());
        }
        let st = self.plant.inst.get_mut().set_state(&s.plant);
        self.plant.check("fmi2SetFMUstate", st)?;
        if let (Some(c), Some(cs)) = (self.controller.as_mut(), s.controller.as_ref()) {
            let st = c.inst.get_mut().set_state(cs);
            c.check("fmi2SetFMUstate", st)?;
            c.refresh_reals()?;
        }
        self.k = s.k;
        self.t0_offset = s.t0_offset;
        self.terminated = s.terminated.clone();
        self.exchanged = false;
        self.discrete_dirty = true;
        self.initialized = true;
        self.plant.refresh_reals()
    }

    /// The FMU states of a snapshot as bytes (`fmi2SerializeFMUstate` of both), to be restored
    /// later, in this or another [`CoSim`] of the same FMUs, with [`CoSim::restore_serialized`].
    pub fn serialize_snapshot(&mut self, s: &Snapshot) -> Result<SerializedSnapshot, String> {
        let plant = self.plant.inst.get_mut().serialize_state(&s.plant).map_err(|st| self.plant.err("fmi2SerializeFMUstate", st))?;
        let controller = match (self.controller.as_mut(), s.controller.as_ref()) {
            (Some(c), Some(cs)) => Some(c.inst.get_mut().serialize_state(cs).map_err(|st| c.err("fmi2SerializeFMUstate", st))?),
            _ => None,
        };
        Ok(SerializedSnapshot { plant, controller, k: s.k, t0_offset: s.t0_offset, terminated: s.terminated.clone() })
    }

    /// Restores serialised states (`fmi2DeSerializeFMUstate`, then `fmi2SetFMUstate`).
    pub fn restore_serialized(&mut self, b: &SerializedSnapshot) -> Result<(), String> {
        if b.controller.is_some() != self.controller.is_some() {
            return Err("restore: the serialised snapshot does not match this co-simulation's FMUs".into());
        }
        let mut s = Snapshot { plant: FmuState::default(), controller: None, k: b.k, t0_offset: b.t0_offset, terminated: b.terminated.clone() };
        let st = self.plant.inst.get_mut().deserialize_state(&b.plant, &mut s.plant);
        self.plant.check("fmi2DeSerializeFMUstate", st)?;
        if let (Some(c), Some(bytes)) = (self.controller.as_mut(), b.controller.as_ref()) {
            let cs = s.controller.get_or_insert_with(FmuState::default);
            let st = c.inst.get_mut().deserialize_state(bytes, cs);
            c.check("fmi2DeSerializeFMUstate", st)?;
        }
        let r = self.restore(&s);
        self.free_snapshot(s)?;
        r
    }

    /// Frees the FMU states of a snapshot.
    pub fn free_snapshot(&mut self, mut s: Snapshot) -> Result<(), String> {
        let st = self.plant.inst.get_mut().free_state(&mut s.plant);
        self.plant.check("fmi2FreeFMUstate", st)?;
        if let (Some(c), Some(cs)) = (self.controller.as_mut(), s.controller.as_mut()) {
            let st = c.inst.get_mut().free_state(cs);
            c.check("fmi2FreeFMUstate", st)?;
        }
        Ok(())
    }
}

/// The return map of the co-simulation: from a state on the Poincare
/// section (just after a ground collision) to the state just after the next
/// one, through the FMUs ([`CoSim::initialize`] with `x0 = x`, then
/// communication steps until the plant's `step` output increments).
pub struct CoSimMap {
    /// The co-simulation (re-initialised at every evaluation).
    pub cosim: CoSim,
    /// Give up when no collision happened by this time (s).
    pub max_time: f64,
    lengths: [f64; 6],
}

impl CoSimMap {
    /// Wraps `cosim`; initialises it (plant defaults) to read the plant's
    /// segment lengths `l[1..6]` for the section.
    pub fn new(mut cosim: CoSim) -> Result<Self, String> {
        if !cosim.initialized {
            cosim.initialize(None)?;
        }
        let mut lengths = [0.0; 6];
        for (i, l) in lengths.iter_mut().enumerate() {
            *l = cosim.plant_real(&format!("l[{}]", i + 1))?;
        }
        Ok(CoSimMap { cosim, max_time: 5.0, lengths })
    }
}

impl crate::poincare::ReturnMap for CoSimMap {
    fn map(&mut self, x: &[f64; 12]) -> Result<crate::poincare::Crossing, String> {
        let c = &mut self.cosim;
        c.initialize(Some(x))?;
        let step0 = c.plant_integer("step")?;
        let mut phase = c.plant_integer("phase")?;
        let mut t_event = c.plant_real("t_event")?;
        let mut t_coll = c.plant_real("t_collision")?;
        let (mut t_foot_rotation, mut t_knee_strike) = (None, None);
        loop {
            let st = c.step()?;
            if let StepStatus::Terminated { time, reason } = st {
                return Err(format!("the robot failed before the next collision, at t = {time:.6} s: {reason}"));
            }
            // Only on an event: the Integer outputs are read when a discrete Real changed.
            let te = c.plant_real("t_event")?;
            if te != t_event {
                t_event = te;
                let p = c.plant_integer("phase")?;
                if p != phase {
                    if p == 2 && phase == 1 && t_foot_rotation.is_none() {
                        t_foot_rotation = Some(te);
                    }
                    if p == 3 && t_knee_strike.is_none() {
                        t_knee_strike = Some(te);
                    }
                    phase = p;
                }
            }
            let tc = c.plant_real("t_collision")?;
            if tc != t_coll {
                t_coll = tc;
                if c.plant_integer("step")? > step0 {
                    let mut xn = [0.0; 12];
                    for i in 0..6 {
                        xn[i] = c.plant_real(&format!("qc[{}]", i + 1))?;
                        xn[i + 6] = c.plant_real(&format!("qdc[{}]", i + 1))?;
                    }
                    return Ok(crate::poincare::Crossing { x: xn, period: tc, step_length: c.plant_real("step_length")?, t_foot_rotation, t_knee_strike });
                }
            }
            if c.time() > self.max_time {
                return Err(format!("no ground collision within {} s", self.max_time));
            }
        }
    }

    fn section(&self) -> crate::poincare::Section {
        crate::poincare::Section { l: self.lengths }
    }
}

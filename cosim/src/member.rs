//! One FMU of a co-simulation: its instance, start values and output caches.
//!
//! Its Real outputs are of two kinds. The *polled* ones (the connected outputs and those the
//! options ask to watch) are read after every step with one `fmi2GetReal` into `polled`; the
//! others are read on demand, all at once, at the first access after a step, into `reals`.
//! Integer and Boolean outputs are read on demand.

use crate::error::{CosimError, Result};
use fmi::import::{ExtractedFmu, Instance, LogMessage, ModelDescription, Status, UnpackLimits};
use fmi::vars::{Causality, VarType};
use std::cell::{Cell, RefCell};
use std::collections::HashMap;
use std::path::Path;

/// One loaded FMU with its output caches.
pub(crate) struct Member {
    /// Its role in the co-simulation (`plant`, `controller`): the prefix of its messages.
    pub(crate) name: String,
    pub(crate) md: ModelDescription,
    pub(crate) inst: RefCell<Instance>,
    pub(crate) can_state: bool,
    /// Start values, resolved: (vr, type, value).
    pub(crate) start: Vec<(u32, VarType, f64)>,
    /// Start values of the current run ([`crate::CoSim::set_run_start`]), set after `start`.
    pub(crate) run_start: Vec<(u32, VarType, f64)>,
    real_vrs: Vec<u32>,
    pub(crate) real_names: Vec<String>,
    /// Every Real output, as of the last on-demand read.
    pub(crate) reals: RefCell<Vec<f64>>,
    /// Position in `polled_vrs` of each Real output that is polled (`None`: read on demand).
    /// The connected ones come first, in the order of their connections, so that `polled`
    /// starts with the values a [`crate::links::Links::transfer`] sends.
    polled_slot: Vec<Option<usize>>,
    polled_vrs: Vec<u32>,
    /// The polled outputs' values, read by [`Member::read_polled`].
    pub(crate) polled: Vec<f64>,
    /// `reals` is out of date (the polled values are in `polled`).
    pub(crate) reals_stale: Cell<bool>,
    int_vrs: Vec<u32>,
    pub(crate) int_names: Vec<String>,
    pub(crate) ints: RefCell<Vec<i32>>,
    bool_vrs: Vec<u32>,
    pub(crate) bool_names: Vec<String>,
    pub(crate) bools: RefCell<Vec<bool>>,
    /// Integer/Boolean caches out of date.
    discrete_stale: Cell<bool>,
    /// Output name -> (type, index into the cache of that type).
    pub(crate) outputs: HashMap<String, (VarType, usize)>,
    // Declared last: dropped after the instance (and the library) are gone.
    _fmu: ExtractedFmu,
}

/// The messages of at least `min` status (and those of an invalid status), joined.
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

impl Member {
    /// Unpacks and instantiates the FMU at `path` in the role `name` and resolves its start values.
    /// A `path` that is a folder is an FMU unpacked before (e.g. into a cache): loaded from there.
    pub(crate) fn load(
        path: &Path,
        name: &str,
        start: &[(String, f64)],
        limits: &UnpackLimits,
        verbose: bool,
    ) -> Result<Member> {
        let load_err = |message: String| CosimError::Load { fmu: name.to_string(), path: path.to_path_buf(), message };
        let fmu = if path.is_dir() { ExtractedFmu::open_dir(path) } else { ExtractedFmu::open_temp_with(path, limits) }
            .map_err(|e| load_err(e.to_string()))?;
        let md = fmu.model_description.clone();
        let cs = md.co_simulation.as_ref().ok_or_else(|| load_err("not a co-simulation FMU".into()))?;
        let can_state = cs.flag("canGetAndSetFMUstate");
        let lib = fmu.load().map_err(|e| load_err(e.to_string()))?;
        let label = name.to_string();
        let sink = move |m: &LogMessage| {
            let show =
                verbose || matches!(m.status, Status::Warning | Status::Error | Status::Fatal | Status::Invalid(_));
            if show {
                eprintln!("[{label}] {:?} {}: {}", m.status, m.category, m.message);
            }
        };
        let inst = Instance::with_sink(lib, name, &md.guid, Some(&fmu.resource_uri()), verbose, sink)
            .map_err(|e| load_err(e.to_string()))?;
        let mut u = Member {
            name: name.to_string(),
            inst: RefCell::new(inst),
            can_state,
            start: Vec::new(),
            run_start: Vec::new(),
            real_vrs: Vec::new(),
            real_names: Vec::new(),
            reals: RefCell::new(Vec::new()),
            polled_slot: Vec::new(),
            polled_vrs: Vec::new(),
            polled: Vec::new(),
            reals_stale: Cell::new(true),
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
        u.polled_slot = vec![None; u.real_vrs.len()];
        *u.ints.get_mut() = vec![0; u.int_vrs.len()];
        *u.bools.get_mut() = vec![false; u.bool_vrs.len()];
        u.start = u.resolve_start(start)?;
        Ok(u)
    }

    /// Start values by name, resolved to (vr, type, value): a name the FMU does not have or
    /// cannot set is an error.
    pub(crate) fn resolve_start(&self, start: &[(String, f64)]) -> Result<Vec<(u32, VarType, f64)>> {
        let name = &self.name;
        let mut out = Vec::with_capacity(start.len());
        for (n, x) in start {
            let v = self.md.variable(n).ok_or_else(|| CosimError::NoVariable { fmu: name.clone(), name: n.clone() })?;
            if matches!(v.causality, Causality::Output | Causality::Independent | Causality::CalculatedParameter) {
                return Err(CosimError::NotSettable {
                    fmu: name.clone(),
                    name: n.clone(),
                    causality: Some(v.causality),
                });
            }
            if v.ty == VarType::String {
                return Err(CosimError::NotSettable { fmu: name.clone(), name: n.clone(), causality: None });
            }
            out.push((v.vr, v.ty, *x));
        }
        Ok(out)
    }

    /// The error of a failed call (with the member's pending log messages); only on error paths.
    #[cold]
    pub(crate) fn err(&self, what: &str, st: Status) -> CosimError {
        let msgs = self.inst.borrow().take_messages();
        CosimError::Call {
            fmu: self.name.clone(),
            call: what.to_string(),
            status: st,
            messages: messages_text(&msgs, Status::Warning),
        }
    }

    /// `Ok` for OK and Warning, else the error of the call `what`.
    #[inline]
    pub(crate) fn check(&self, what: &str, st: Status) -> Result<()> {
        if st.is_ok() {
            Ok(())
        } else {
            Err(self.err(what, st))
        }
    }

    /// Sets one variable of type `ty` (Integers and Booleans given as numbers).
    pub(crate) fn set_value(&self, vr: u32, ty: VarType, x: f64, name: &str) -> Result<()> {
        let mut i = self.inst.borrow_mut();
        let st = match ty {
            VarType::Real => i.set_real(&[vr], &[x]),
            VarType::Integer => {
                if x.fract() != 0.0 || x.abs() > i32::MAX as f64 {
                    return Err(CosimError::BadValue { fmu: self.name.clone(), name: name.into(), value: x });
                }
                i.set_integer(&[vr], &[x as i32])
            }
            VarType::Boolean => i.set_boolean(&[vr], &[x != 0.0]),
            VarType::String => {
                return Err(CosimError::NotSettable { fmu: self.name.clone(), name: name.into(), causality: None })
            }
        };
        drop(i);
        self.check(&format!("setting {name} = {x}"), st)
    }

    /// Polls Real output `i` after every step from now on; its position in `polled`.
    pub(crate) fn poll(&mut self, i: usize) -> usize {
        *self.polled_slot[i].get_or_insert_with(|| {
            self.polled_vrs.push(self.real_vrs[i]);
            self.polled.push(0.0);
            self.polled_vrs.len() - 1
        })
    }

    /// The position in `polled` of the Real output `name`, polling it from now on; `None` if
    /// the FMU has no such Real output.
    pub(crate) fn poll_output(&mut self, name: &str) -> Option<usize> {
        match self.outputs.get(name) {
            Some(&(VarType::Real, i)) => Some(self.poll(i)),
            _ => None,
        }
    }

    /// After a step or an input change: reads the polled Real outputs into `polled` (one
    /// fmi2GetReal, no allocation) and marks the rest out of date.
    pub(crate) fn read_polled(&mut self) -> Result<()> {
        self.discrete_stale.set(true);
        self.reals_stale.set(true);
        let st = self.inst.get_mut().get_real_into(&self.polled_vrs, &mut self.polled);
        self.check("fmi2GetReal of the outputs", st)
    }

    /// Reads every Real output into `reals` if it is out of date.
    pub(crate) fn read_all_reals(&self) -> Result<()> {
        if !self.reals_stale.get() {
            return Ok(());
        }
        let st = self.inst.borrow_mut().get_real_into(&self.real_vrs, &mut self.reals.borrow_mut());
        self.check("fmi2GetReal of the outputs", st)?;
        self.reals_stale.set(false);
        Ok(())
    }

    /// Reads the Integer and Boolean outputs if they are out of date.
    pub(crate) fn read_discrete(&self) -> Result<()> {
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

    /// The value reference of variable `name`, which must be of type `ty`.
    pub(crate) fn var(&self, name: &str, ty: VarType) -> Result<u32> {
        let v = self
            .md
            .variable(name)
            .ok_or_else(|| CosimError::NoVariable { fmu: self.name.clone(), name: name.into() })?;
        if v.ty != ty {
            return Err(CosimError::WrongType {
                fmu: self.name.clone(),
                name: name.into(),
                actual: v.ty,
                expected: ty,
            });
        }
        Ok(v.vr)
    }

    /// A Real variable: outputs from the caches, anything else from the FMU.
    pub(crate) fn real(&self, name: &str) -> Result<f64> {
        if let Some(&(VarType::Real, i)) = self.outputs.get(name) {
            if let Some(p) = self.polled_slot[i] {
                return Ok(self.polled[p]);
            }
            self.read_all_reals()?;
            return Ok(self.reals.borrow()[i]);
        }
        let vr = self.var(name, VarType::Real)?;
        let r = self.inst.borrow_mut().get_real(&[vr]);
        r.map(|v| v[0]).map_err(|st| self.err(&format!("fmi2GetReal({name})"), st))
    }

    /// An Integer variable: outputs from the cache, anything else from the FMU.
    pub(crate) fn integer(&self, name: &str) -> Result<i32> {
        if let Some(&(VarType::Integer, i)) = self.outputs.get(name) {
            self.read_discrete()?;
            return Ok(self.ints.borrow()[i]);
        }
        let vr = self.var(name, VarType::Integer)?;
        let r = self.inst.borrow_mut().get_integer(&[vr]);
        r.map(|v| v[0]).map_err(|st| self.err(&format!("fmi2GetInteger({name})"), st))
    }

    /// A Boolean variable: outputs from the cache, anything else from the FMU.
    pub(crate) fn boolean(&self, name: &str) -> Result<bool> {
        if let Some(&(VarType::Boolean, i)) = self.outputs.get(name) {
            self.read_discrete()?;
            return Ok(self.bools.borrow()[i]);
        }
        let vr = self.var(name, VarType::Boolean)?;
        let r = self.inst.borrow_mut().get_boolean(&[vr]);
        r.map(|v| v[0]).map_err(|st| self.err(&format!("fmi2GetBoolean({name})"), st))
    }

    /// The newest message of at least `min` status (draining the log).
    pub(crate) fn last_message(&self, min: Status) -> Option<String> {
        let msgs = self.inst.borrow().take_messages();
        msgs.iter().rev().find(|m| m.status >= min).map(|m| m.message.clone())
    }
}

/// What a caller can tell of the FMU at `path` before loading it (read from its archive, not
/// unpacked): its co-simulation `modelIdentifier`, so that the project's own FMUs are told from a
/// third party's, and the names of its variables.
pub fn model_identifier_and_names(path: &Path, role: &str) -> Result<(String, Vec<String>)> {
    let load_err = |message: String| CosimError::Load { fmu: role.to_string(), path: path.to_path_buf(), message };
    let md = fmi::import::read_model_description(path).map_err(|e| load_err(e.to_string()))?;
    let id = md.model_identifier().map(str::to_string).ok_or_else(|| load_err("not a co-simulation FMU".into()))?;
    Ok((id, md.variables.into_iter().map(|v| v.name).collect()))
}

/// The co-simulation `modelIdentifier` of the FMU at `path` ([`model_identifier_and_names`]).
pub fn model_identifier(path: &Path, role: &str) -> Result<String> {
    model_identifier_and_names(path, role).map(|(id, _)| id)
}

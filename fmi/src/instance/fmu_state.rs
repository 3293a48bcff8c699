//! FMU states: snapshots of an instance, owned and freed by it, and their serialisation.

use super::{masks, Core, Instance};
use crate::abi::*;
use crate::model::CoSimModel;
use crate::snapshot;

/// A saved FMU state (`fmi2FMUstate` points to one of these).
#[derive(Debug, Clone)]
pub struct Snapshot<M> {
    /// The model.
    pub model: M,
    /// The state machine.
    pub core: Core,
}

impl<M: CoSimModel> Instance<M> {
    /// A copy of the current state.
    pub fn snapshot(&self) -> Snapshot<M> {
        Snapshot { model: self.model.clone(), core: self.core.clone() }
    }

    /// Restores a copy made by [`Instance::snapshot`].
    pub fn restore(&mut self, s: &Snapshot<M>) {
        self.model = s.model.clone();
        self.core = s.core.clone();
    }

    fn owns(&self, p: fmi2FMUstate) -> bool {
        !p.is_null() && self.snapshots.contains(&(p as usize))
    }

    /// `fmi2GetFMUstate`: a new state if `*state` is NULL, else overwrites
    /// the one `*state` points to (which must be this instance's).
    pub fn get_fmu_state(&mut self, state: &mut fmi2FMUstate) -> fmi2Status {
        let f = "fmi2GetFMUstate";
        if let Err(s) = self.check_state(f, masks::ANY_BUT_FATAL) {
            return s;
        }
        let snap = self.snapshot();
        self.store(f, snap, state)
    }

    fn store(&mut self, f: &str, snap: Snapshot<M>, state: &mut fmi2FMUstate) -> fmi2Status {
        if state.is_null() {
            let p = Box::into_raw(Box::new(snap)) as fmi2FMUstate;
            self.snapshots.insert(p as usize);
            *state = p;
            fmi2OK
        } else if self.owns(*state) {
            // SAFETY: the pointer is one this instance allocated as a
            // Box<Snapshot<M>> and has not freed (it is in the registry).
            unsafe { *(*state as *mut Snapshot<M>) = snap };
            fmi2OK
        } else {
            self.fail(f, "*FMUstate is neither NULL nor an FMU state of this instance")
        }
    }

    fn borrow_state(&mut self, f: &str, state: fmi2FMUstate) -> Result<&Snapshot<M>, fmi2Status> {
        if !self.owns(state) {
            return Err(self.fail(f, "FMUstate is not an FMU state of this instance (NULL, freed or foreign)"));
        }
        // SAFETY: registered pointers are live Box<Snapshot<M>> of this instance.
        Ok(unsafe { &*(state as *const Snapshot<M>) })
    }

    /// `fmi2SetFMUstate`: restores model and state machine.
    pub fn set_fmu_state(&mut self, state: fmi2FMUstate) -> fmi2Status {
        let f = "fmi2SetFMUstate";
        if let Err(s) = self.check_state(f, masks::ANY_BUT_FATAL) {
            return s;
        }
        let snap = match self.borrow_state(f, state) {
            Ok(s) => s.clone(),
            Err(s) => return s,
        };
        let cs_state = matches!(snap.core.state, super::State::StepComplete | super::State::StepFailed);
        if (self.model_exchange && cs_state) || (!self.model_exchange && snap.core.state.is_model_exchange()) {
            return self
                .fail(f, &format!("FMUstate was saved in {:?}, a state of the other FMU type", snap.core.state));
        }
        self.restore(&snap);
        fmi2OK
    }

    /// `fmi2FreeFMUstate`: frees `*state` and sets it to NULL (NULL is ignored).
    pub fn free_fmu_state(&mut self, state: &mut fmi2FMUstate) -> fmi2Status {
        let f = "fmi2FreeFMUstate";
        if let Err(s) = self.check_state(f, masks::ANY_BUT_FATAL) {
            return s;
        }
        if state.is_null() {
            return fmi2OK;
        }
        if !self.owns(*state) {
            return self.fail(f, "FMUstate is not an FMU state of this instance (freed twice or foreign)");
        }
        self.snapshots.remove(&(*state as usize));
        // SAFETY: registered pointer, removed from the registry just now.
        drop(unsafe { Box::from_raw(*state as *mut Snapshot<M>) });
        *state = std::ptr::null_mut();
        fmi2OK
    }

    /// Number of FMU states allocated and not yet freed.
    pub fn live_fmu_states(&self) -> usize {
        self.snapshots.len()
    }

    /// `fmi2SerializedFMUstateSize`.
    pub fn serialized_fmu_state_size(&mut self, state: fmi2FMUstate, size: &mut usize) -> fmi2Status {
        let f = "fmi2SerializedFMUstateSize";
        if let Err(s) = self.check_state(f, masks::ANY_BUT_FATAL) {
            return s;
        }
        match self.borrow_state(f, state) {
            Ok(snap) => {
                *size = snapshot::encode(snap).len();
                fmi2OK
            }
            Err(s) => s,
        }
    }

    /// `fmi2SerializeFMUstate` into `out` (at least the size reported by
    /// `fmi2SerializedFMUstateSize`).
    pub fn serialize_fmu_state(&mut self, state: fmi2FMUstate, out: &mut [u8]) -> fmi2Status {
        let f = "fmi2SerializeFMUstate";
        if let Err(s) = self.check_state(f, masks::ANY_BUT_FATAL) {
            return s;
        }
        let bytes = match self.borrow_state(f, state) {
            Ok(snap) => snapshot::encode(snap),
            Err(s) => return s,
        };
        if out.len() < bytes.len() {
            return self.fail(
                f,
                &format!("buffer of {} bytes is too small for the {} bytes of the state", out.len(), bytes.len()),
            );
        }
        out[..bytes.len()].copy_from_slice(&bytes);
        fmi2OK
    }

    /// `fmi2DeSerializeFMUstate`: decodes `bytes` into a new FMU state (or
    /// over `*state`); the instance itself is not touched.
    pub fn deserialize_fmu_state(&mut self, bytes: &[u8], state: &mut fmi2FMUstate) -> fmi2Status {
        let f = "fmi2DeSerializeFMUstate";
        if let Err(s) = self.check_state(f, masks::ANY_BUT_FATAL) {
            return s;
        }
        match snapshot::decode::<M>(bytes) {
            Ok(snap) => self.store(f, snap, state),
            Err(m) => self.fail(f, &m),
        }
    }
}

impl<M: CoSimModel> Drop for Instance<M> {
    fn drop(&mut self) {
        for p in self.snapshots.drain() {
            // SAFETY: registered pointers are live Box<Snapshot<M>> of this instance.
            drop(unsafe { Box::from_raw(p as *mut Snapshot<M>) });
        }
    }
}

//! Saving, restoring and serialising the states of both FMUs of a [`CoSim`] with the engine's
//! own time.

use crate::error::{CosimError, Result};
use crate::CoSim;
use fmi::import::FmuState;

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

impl CoSim {
    /// Saves both FMUs' states (`fmi2GetFMUstate`) and the master's time.
    pub fn save(&mut self) -> Result<Snapshot> {
        let mut s = Snapshot { plant: FmuState::default(), controller: None, k: 0, t0_offset: 0.0, terminated: None };
        self.save_into(&mut s)?;
        Ok(s)
    }

    /// Like [`CoSim::save`], overwriting `s` in place (no new FMU states after the first).
    pub fn save_into(&mut self, s: &mut Snapshot) -> Result<()> {
        if !self.initialized {
            return Err(CosimError::Usage("save: the co-simulation is not initialised".into()));
        }
        for u in std::iter::once(&self.plant).chain(self.controller.as_ref()) {
            if !u.can_state {
                return Err(CosimError::NoStateSupport { fmu: u.name.clone() });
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
    pub fn restore(&mut self, s: &Snapshot) -> Result<()> {
        if s.plant.0.is_null() || s.controller.is_some() != self.controller.is_some() {
            return Err(CosimError::SnapshotMismatch(
                "restore: the snapshot does not belong to this co-simulation (or was freed)",
            ));
        }
        let st = self.plant.inst.get_mut().set_state(&s.plant);
        self.plant.check("fmi2SetFMUstate", st)?;
        if let (Some(c), Some(cs)) = (self.controller.as_mut(), s.controller.as_ref()) {
            let st = c.inst.get_mut().set_state(cs);
            c.check("fmi2SetFMUstate", st)?;
            c.read_polled()?;
        }
        self.k = s.k;
        self.t0_offset = s.t0_offset;
        self.terminated = s.terminated.clone();
        self.exchanged = false;
        self.discrete_dirty = true;
        self.initialized = true;
        self.plant.read_polled()
    }

    /// The FMU states of a snapshot as bytes (`fmi2SerializeFMUstate` of both), to be restored
    /// later, in this or another [`CoSim`] of the same FMUs, with [`CoSim::restore_serialized`].
    pub fn serialize_snapshot(&mut self, s: &Snapshot) -> Result<SerializedSnapshot> {
        let plant = self
            .plant
            .inst
            .get_mut()
            .serialize_state(&s.plant)
            .map_err(|st| self.plant.err("fmi2SerializeFMUstate", st))?;
        let controller = match (self.controller.as_mut(), s.controller.as_ref()) {
            (Some(c), Some(cs)) => {
                Some(c.inst.get_mut().serialize_state(cs).map_err(|st| c.err("fmi2SerializeFMUstate", st))?)
            }
            _ => None,
        };
        Ok(SerializedSnapshot { plant, controller, k: s.k, t0_offset: s.t0_offset, terminated: s.terminated.clone() })
    }

    /// Restores serialised states (`fmi2DeSerializeFMUstate`, then `fmi2SetFMUstate`).
    pub fn restore_serialized(&mut self, b: &SerializedSnapshot) -> Result<()> {
        if b.controller.is_some() != self.controller.is_some() {
            return Err(CosimError::SnapshotMismatch(
                "restore: the serialised snapshot does not match this co-simulation's FMUs",
            ));
        }
        let mut s = Snapshot {
            plant: FmuState::default(),
            controller: None,
            k: b.k,
            t0_offset: b.t0_offset,
            terminated: b.terminated.clone(),
        };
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
    pub fn free_snapshot(&mut self, mut s: Snapshot) -> Result<()> {
        let st = self.plant.inst.get_mut().free_state(&mut s.plant);
        self.plant.check("fmi2FreeFMUstate", st)?;
        if let (Some(c), Some(cs)) = (self.controller.as_mut(), s.controller.as_mut()) {
            let st = c.inst.get_mut().free_state(cs);
            c.check("fmi2FreeFMUstate", st)?;
        }
        Ok(())
    }
}

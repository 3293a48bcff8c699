//! External inputs: Real inputs of the plant that no connection drives (our plant's disturbance
//! torques `d[i]`), set by the master at each communication point and held over the step.

use crate::cosim::{CoSim, Side};
use crate::error::{CosimError, Result};
use fmi::import::Status;
use fmi::vars::{Causality, VarType};

/// Plant inputs the master drives, resolved once ([`CoSim::external_inputs`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ExternalInputs {
    names: Vec<String>,
    vrs: Vec<u32>,
}

impl ExternalInputs {
    /// Their names, in the order of [`CoSim::set_external_inputs`]' values.
    pub fn names(&self) -> &[String] {
        &self.names
    }
}

impl CoSim {
    /// Resolves `names`: each a Real input of the plant that no connection from the controller
    /// drives (an error otherwise, naming it).
    pub fn external_inputs(&self, names: &[&str]) -> Result<ExternalInputs> {
        let mut vrs = Vec::with_capacity(names.len());
        for &n in names {
            let vr = self.plant.var(n, VarType::Real)?;
            let v = self.plant.md.variable(n).expect("resolved");
            if v.causality != Causality::Input {
                return Err(CosimError::Usage(format!(
                    "plant variable {n} is an {:?}, not an input the master can drive",
                    v.causality
                )));
            }
            if self.connections.iter().any(|c| c.from == Side::Controller && c.name == n) {
                return Err(CosimError::Usage(format!(
                    "plant input {n} is driven by the controller's output of the same name"
                )));
            }
            vrs.push(vr);
        }
        Ok(ExternalInputs { names: names.iter().map(|n| n.to_string()).collect(), vrs })
    }

    /// Sets the external inputs to `values` (one per name) at the current communication point;
    /// the plant holds them over the next step and until they are set again.
    pub fn set_external_inputs(&mut self, inputs: &ExternalInputs, values: &[f64]) -> Result<()> {
        if values.len() != inputs.vrs.len() {
            return Err(CosimError::Usage(format!(
                "{} values for the {} external inputs {}",
                values.len(),
                inputs.vrs.len(),
                inputs.names.join(", ")
            )));
        }
        if !self.initialized {
            return Err(CosimError::Usage("the co-simulation is not initialised".into()));
        }
        let st = self.plant.inst.borrow_mut().set_real(&inputs.vrs, values);
        if !matches!(st, Status::OK | Status::Warning) {
            return Err(self.plant.err(&format!("setting {}", inputs.names.join(", ")), st));
        }
        // Outputs such as the ground reaction depend on the inputs.
        self.plant.reals_stale.set(true);
        Ok(())
    }
}

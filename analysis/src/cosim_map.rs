//! The return map through the FMUs: from a state on the Poincare section to the state just
//! after the next ground collision, stepped by the engine.

use crate::error::StepError;
use crate::poincare::{Crossing, ReturnMap, Section};
use cosim::{CoSim, StepStatus};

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
        if !cosim.is_initialized() {
            cosim.initialize(None)?;
        }
        let mut lengths = [0.0; 6];
        for (i, l) in lengths.iter_mut().enumerate() {
            *l = cosim.plant_real(&format!("l[{}]", i + 1))?;
        }
        Ok(CoSimMap { cosim, max_time: 5.0, lengths })
    }
}

impl ReturnMap for CoSimMap {
    fn map(&mut self, x: &[f64; 12]) -> Result<Crossing, StepError> {
        let c = &mut self.cosim;
        c.initialize(Some(x.as_slice()))?;
        let step0 = c.plant_integer("step")?;
        let mut phase = c.plant_integer("phase")?;
        let mut t_event = c.plant_real("t_event")?;
        let mut t_coll = c.plant_real("t_collision")?;
        let (mut t_foot_rotation, mut t_knee_strike) = (None, None);
        loop {
            let st = c.step()?;
            if let StepStatus::Terminated { time, reason } = st {
                return Err(StepError::Terminated { t: time, reason });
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
                    return Ok(Crossing {
                        x: xn,
                        period: tc,
                        step_length: c.plant_real("step_length")?,
                        t_foot_rotation,
                        t_knee_strike,
                    });
                }
            }
            if c.time() > self.max_time {
                return Err(StepError::NoCollision { within: self.max_time });
            }
        }
    }

    fn section(&self) -> Section {
        Section { l: self.lengths }
    }
}

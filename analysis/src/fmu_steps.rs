//! The steps of a run through the plant FMU, counted as the in-process loop counts them: a plant step (its `step` output: a ground collision or a swap of the legs) in which the swing foot had left the ground.
//!
//! [`crate::hybrid_loop::run_zoh`] sees every event; a master sees the plant at its communication
//! points. The contacts change only at events, so the other foot's contact (`contact[2]`) is read
//! where `t_event` moved: a swing foot that lifts and lands again within one communication step
//! is not seen (no gait does that). A swap of the legs with no foot moved before it (the start's
//! lift-off from rest) is a [`PlantStep::SwapWithoutStep`].

use cosim::{CoSim, Result};

/// A new plant step, at the plant's `t_collision` (s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PlantStep {
    /// A step walked: the swing foot was off the ground at a communication point since the last one.
    Walked(f64),
    /// A swap of the legs with no foot moved before it.
    SwapWithoutStep(f64),
}

/// Watches a plant FMU's run for its steps: [`StepWatch::new`] after the initialisation,
/// [`StepWatch::after_step`] after each communication step.
#[derive(Debug, Clone)]
pub struct StepWatch {
    t_event: f64,
    t_collision: f64,
    step: i32,
    swung: bool,
}

impl StepWatch {
    /// The watch from the plant's current outputs.
    pub fn new(c: &CoSim) -> Result<Self> {
        Ok(StepWatch {
            t_event: c.plant_real("t_event")?,
            t_collision: c.plant_real("t_collision")?,
            step: c.plant_integer("step")?,
            swung: swing_up(c)?,
        })
    }

    /// The new plant step since the last call, if any (one per communication step: two in one
    /// step are reported as the last).
    pub fn after_step(&mut self, c: &CoSim) -> Result<Option<PlantStep>> {
        let te = c.plant_real("t_event")?;
        if te == self.t_event {
            return Ok(None);
        }
        self.t_event = te;
        let (tc, s) = (c.plant_real("t_collision")?, c.plant_integer("step")?);
        if tc == self.t_collision || s == self.step {
            self.swung |= swing_up(c)?;
            return Ok(None);
        }
        (self.t_collision, self.step) = (tc, s);
        let step = if self.swung { PlantStep::Walked(tc) } else { PlantStep::SwapWithoutStep(tc) };
        // the contacts after a swap are the new swing foot's, in the air: the step before it was
        // judged on the communication points before it
        self.swung = swing_up(c)?;
        Ok(Some(step))
    }
}

/// Whether the plant's other foot is in the air.
fn swing_up(c: &CoSim) -> Result<bool> {
    c.plant_integer("contact[2]").map(|k| k == 0)
}

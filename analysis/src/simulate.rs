//! A fixed-length run of a [`CoSim`] with its summary.

use cosim::Recording;
use cosim::{CoSim, Connection, StepStatus};

use crate::fmu_steps::{PlantStep, StepWatch};
use serde::Serialize;

/// The result of [`simulate`] (the `--json` output of `biped simulate`).
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Steps walked: the plant's steps (its `step` output: ground collisions, and leg swaps out of
    /// double support) in which the swing foot was off the ground, as the in-process loop counts
    /// them ([`crate::fmu_steps`]). The plant's `step` counts the [`Summary::swaps_without_step`] too.
    pub steps: i32,
    /// Whether the run ended in a failure (the plant's `fallen`).
    pub fallen: bool,
    /// The plant's `failure` code (0 none, 1 fall, 2 scuff, ...).
    pub failure: i32,
    /// What the plant logged when it terminated, if it did.
    pub failure_reason: Option<String>,
    /// The time the run ended: the stop time, or the located failure time.
    pub t_end: f64,
    /// The requested stop time.
    pub stop_time: f64,
    /// The communication step.
    pub communication_step: f64,
    /// Times of the steps (the plant's `t_collision` each time `step` incremented).
    pub step_times: Vec<f64>,
    /// The plant's `step_length` at each of those steps (m).
    pub step_lengths: Vec<f64>,
    /// Times of the plant's steps in which no foot had left the ground: a leg swap out of double
    /// support with the swing foot never lifted (the start's lift-off from rest, `--start
    /// rest-rear`). Not in `steps`, `step_times` or `step_lengths`.
    pub swaps_without_step: Vec<f64>,
    /// Mean of the differences of `step_times` (s); null with fewer than 2 steps.
    pub period_mean: Option<f64>,
    /// Mean of `step_lengths` (m); null without steps.
    pub step_length_mean: Option<f64>,
    /// `(hip_y(t_end) - hip_y(0)) / t_end`: the hip's distance along the slope over the run time (m/s).
    pub mean_speed: f64,
    /// How `mean_speed` is defined.
    pub mean_speed_definition: &'static str,
    /// Sum of the step lengths over the time of the last collision (m/s); null without steps.
    pub mean_speed_steps: Option<f64>,
    /// Hip position along the slope at the start and at the end (m).
    pub hip_y_start: f64,
    /// See `hip_y_start`.
    pub hip_y_end: f64,
    /// The connections made, by name.
    pub connections: Vec<Connection>,
    /// Communication steps done.
    pub communication_steps: u64,
    /// Wall-clock time of the stepping loop (s).
    pub wall_time_s: f64,
    /// Simulated time over wall time.
    pub real_time_factor: f64,
}

/// Runs an initialised `cosim` from its current time to `stop` (or until
/// the plant terminates), recording every communication point into `rec` if
/// given. A fall is a result (`fallen: true`), not an error.
pub fn simulate(cosim: &mut CoSim, stop: f64, mut rec: Option<&mut Recording>) -> Result<Summary, String> {
    let h = cosim.options().step;
    let t_start = cosim.time();
    let n = ((stop - t_start) / h).round().max(0.0) as u64;
    let hip_y_start = cosim.plant_real("hip_y")?;
    let mut watch = StepWatch::new(cosim)?;
    let mut step_times = Vec::new();
    let mut step_lengths = Vec::new();
    let mut swaps_without_step = Vec::new();
    let mut failure_reason = None;
    let clock = std::time::Instant::now();
    let record = |cosim: &mut CoSim, rec: &mut Option<&mut Recording>| -> Result<(), String> {
        if let Some(r) = rec.as_deref_mut() {
            cosim.exchange()?;
            r.data.push(cosim.time());
            cosim.output_values(&mut r.data)?;
        }
        Ok(())
    };
    let k0 = cosim.steps_done();
    while cosim.steps_done() - k0 < n {
        record(cosim, &mut rec)?;
        let st = cosim.step()?;
        match watch.after_step(cosim)? {
            Some(PlantStep::Walked(t)) => {
                step_times.push(t);
                step_lengths.push(cosim.plant_real("step_length")?);
            }
            Some(PlantStep::SwapWithoutStep(t)) => swaps_without_step.push(t),
            None => {}
        }
        if let StepStatus::Terminated { reason, .. } = st {
            failure_reason = Some(reason);
            break;
        }
    }
    record(cosim, &mut rec)?;
    let wall = clock.elapsed().as_secs_f64();
    let t_end = cosim.time();
    let hip_y_end = cosim.plant_real("hip_y")?;
    let dur = t_end - t_start;
    let period_mean = (step_times.len() >= 2)
        .then(|| (step_times[step_times.len() - 1] - step_times[0]) / (step_times.len() - 1) as f64);
    let step_length_mean =
        (!step_lengths.is_empty()).then(|| step_lengths.iter().sum::<f64>() / step_lengths.len() as f64);
    let mean_speed_steps = step_times.last().map(|&t| step_lengths.iter().sum::<f64>() / (t - t_start));
    Ok(Summary {
        steps: step_times.len() as i32,
        fallen: cosim.plant_boolean("fallen")?,
        failure: cosim.plant_integer("failure")?,
        failure_reason,
        t_end,
        stop_time: stop,
        communication_step: h,
        step_times,
        step_lengths,
        swaps_without_step,
        period_mean,
        step_length_mean,
        mean_speed: if dur > 0.0 { (hip_y_end - hip_y_start) / dur } else { 0.0 },
        mean_speed_definition: "(hip_y(t_end) - hip_y(t_start)) / (t_end - t_start)",
        mean_speed_steps,
        hip_y_start,
        hip_y_end,
        connections: cosim.connections().to_vec(),
        communication_steps: cosim.steps_done() - k0,
        wall_time_s: wall,
        real_time_factor: if wall > 0.0 { dur / wall } else { f64::INFINITY },
    })
}

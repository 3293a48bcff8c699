//! The walking preset as the engine sees it: the plant's start values, the outputs that signal
//! an event, the parameters of the initial state, and the default communication step.

use cosim::CoSimOptions;

/// Default communication step (s): the plant's ([`plant::hybrid::DEFAULT_STEP`]).
pub const DEFAULT_STEP: f64 = plant::hybrid::DEFAULT_STEP;

/// Default slope of the controller's reference (`phi0`), degrees.
pub const DEFAULT_PHI0_DEG: f64 = 3.0;

/// The plant's Real outputs that change at every event (`t_event`) and ground collision
/// (`t_collision`): the engine sends the plant's Integer and Boolean outputs to the controller
/// only after one of them changed.
pub const EVENT_OUTPUTS: [&str; 2] = ["t_event", "t_collision"];

/// The plant's parameters that hold its initial state `[q0[1..6], qd0[1..6]]`.
pub fn initial_state_names() -> Vec<String> {
    (1..=6).map(|i| format!("q0[{i}]")).chain((1..=6).map(|i| format!("qd0[{i}]"))).collect()
}

/// The plant start values of the walking preset, `plant::Params::walking_preset()`
/// (`K0 = -35` N m, `KM = 50` N m/rad).
pub fn walking_plant_start() -> Vec<(String, f64)> {
    let p = plant::Params::walking_preset();
    vec![("K0".into(), p.k0), ("KM".into(), p.km)]
}

/// Section 4.2's zero-velocity pose ([`crate::experiment::ZERO_VELOCITY_X0`], both feet flat) as
/// the plant start values `q0[i]`, `qd0[i]` (`biped simulate --start rest`).
pub fn rest_plant_start() -> Vec<(String, f64)> {
    initial_state_names().into_iter().zip(crate::experiment::ZERO_VELOCITY_X0).collect()
}

/// What the engine must know about the biped plant FMU: [`EVENT_OUTPUTS`] and
/// [`initial_state_names`]; communication step [`DEFAULT_STEP`], no start values.
pub fn biped_options() -> CoSimOptions {
    CoSimOptions {
        step: DEFAULT_STEP,
        event_outputs: EVENT_OUTPUTS.iter().map(|s| s.to_string()).collect(),
        initial_state: initial_state_names(),
        ..CoSimOptions::default()
    }
}

/// The `modelIdentifier` of the project's controller FMU, which takes the gaits' controller values.
pub const OUR_CONTROLLER: &str = "biped_controller";

/// A gait's start values for the FMUs.
#[derive(Debug, Clone, PartialEq)]
pub struct GaitStart {
    /// The walking preset's ([`walking_plant_start`]), then the gait's.
    pub plant: Vec<(String, f64)>,
    /// The gait's controller values if the controller FMU is the project's, else none.
    pub controller: Vec<(String, f64)>,
    /// Whether the controller FMU is the project's ([`OUR_CONTROLLER`]).
    pub ours: bool,
    /// The controller FMU's `modelIdentifier` and variable names (none without a controller).
    pub identifier: Option<(String, Vec<String>)>,
}

/// The start values of `gait` for the plant FMU and the controller FMU at `controller` (a third
/// party's controller gets none of the gait's controller values: they are our controller's
/// parameters).
pub fn gait_start(gait: &controller::gaits::Gait, controller: Option<&std::path::Path>) -> Result<GaitStart, String> {
    let mut plant = walking_plant_start();
    plant.extend(gait.plant_start());
    let identifier = match controller {
        Some(path) => Some(cosim::model_identifier_and_names(path, "controller").map_err(|e| e.to_string())?),
        None => None,
    };
    let ours = identifier.as_ref().is_some_and(|(id, _)| id == OUR_CONTROLLER);
    let controller = if ours { gait.controller_start() } else { Vec::new() };
    Ok(GaitStart { plant, controller, ours, identifier })
}

/// [`biped_options`] with the walking preset's plant start values ([`walking_plant_start`]):
/// the options of `biped simulate` before the user's own.
pub fn walking_options() -> CoSimOptions {
    CoSimOptions { plant_start: walking_plant_start(), ..biped_options() }
}

//! Defaults of the master: the walking preset.

/// Default communication step (s).
pub const DEFAULT_STEP: f64 = 1e-3;

/// Default slope of the controller's reference (`phi0`), degrees.
pub const DEFAULT_PHI0_DEG: f64 = 3.0;

/// The plant start values of the walking preset, `plant::Params::walking_preset()`
/// (`K0 = -35` N m, `KM = 50` N m/rad).
pub fn walking_plant_start() -> Vec<(String, f64)> {
    let p = plant::Params::walking_preset();
    vec![("K0".into(), p.k0), ("KM".into(), p.km)]
}

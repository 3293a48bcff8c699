//! Defaults of the master: the walking preset.

/// Initial plant state `[q[1..6], qd[1..6]]` of the walking gait: the refined fixed point of
/// the in-process return map at 3 degrees (just after a ground collision), [`crate::gait::GAIT_3DEG`].
pub const DEFAULT_GAIT_X0: [f64; 12] = crate::gait::GAIT_3DEG;

/// Default communication step (s).
pub const DEFAULT_STEP: f64 = 1e-3;

/// Default slope of the controller's reference (`phi0`), degrees.
pub const DEFAULT_PHI0_DEG: f64 = 3.0;

/// The plant start values of the walking preset, `plant::Params::reference_gait()`
/// (`K0 = -35` N m, `KM = 50` N m/rad).
pub fn walking_plant_start() -> Vec<(String, f64)> {
    let p = plant::Params::reference_gait();
    vec![("K0".into(), p.k0), ("KM".into(), p.km)]
}

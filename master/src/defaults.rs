//! Defaults of the master: the walking preset.

/// Initial plant state `[q[1..6], qd[1..6]]` of the walking gait: the
/// project notes' fixed point of the return map (just after a ground
/// collision). To be replaced by the refined fixed point.
pub const DEFAULT_GAIT_X0: [f64; 12] = [3.138164, -1.436360, 0.106832, -3.669784, 0.0, 1.376437, 0.0, -0.955289, 0.998408, 0.127856, 0.0, -0.707675];

/// Ankle spring preload of the walking preset (plant parameter `K0`, N m).
pub const DEFAULT_K0: f64 = -35.0;
/// Ankle spring stiffness of the walking preset (plant parameter `KM`, N m/rad).
pub const DEFAULT_KM: f64 = 50.0;

/// Default communication step (s).
pub const DEFAULT_STEP: f64 = 1e-3;

/// Default slope of the controller's reference (`phi0`), degrees.
pub const DEFAULT_PHI0_DEG: f64 = 3.0;

/// The plant start values of the walking preset (`K0`, `KM`).
pub fn walking_plant_start() -> Vec<(String, f64)> {
    vec![("K0".into(), DEFAULT_K0), ("KM".into(), DEFAULT_KM)]
}

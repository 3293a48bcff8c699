//! Control laws of the biped (Siqueira, Terra & Tubota, section 3).
//!
//! * [`pd`]: the PD loops of eq. 15 on the torso (`tau3`) and the swing foot (`tau6`);
//! * [`gravity_comp`]: the gravity compensation of eq. 16-18, which makes a gait designed for
//!   slope `phi0` run on slope `phi` (exact only where every compensated coordinate is actuated
//!   or held, see the module);
//! * [`WalkingController`]: their sum, the static law (torques a function of `(q, qd, phase)`),
//!   the FMU `biped_controller`'s `law = 1`;
//! * [`lpv`], [`hinf`], [`mod@reference`], [`cycle`], [`hybrid`]: the quasi-LPV model (eq. 22-26),
//!   the H-infinity gain schedule, the quintic reference, the limit-cycle samples and the hybrid
//!   supervisor of eq. 27 (the FMU's `law = 2`, with a discrete state);
//! * [`allocation`]: the torques nearest a law's that the ground can take (friction, centre of
//!   pressure, torque bound), a small QP on the contact set in force; beyond the paper;
//! * [`phase`]: the plant's phase codes 1 to 5 and how the laws read the double-support ones;
//! * [`swing`]: swing-leg loops beyond the paper (a hip PD along the stance leg's angle, a knee
//!   PD switched by the thigh), part of law 1's PD when their gains are set;
//! * [`slope_schedule`]: set points moved with the slope below the design slope, beyond the paper
//!   (the torso leans forward, the swing thigh swings higher), part of law 1's PD when set;
//! * [`gaits`]: the named gaits (parameters and fixed point) of `controller/resources/gaits/`;
//! * [`hold`]: the hold law, a stiff PD on every actuated joint toward the pose latched at the
//!   start plus that pose's static torques (the FMU's `law = 3`, for standing).
//!
//! Plain Rust, no FMI. See `controller/README.md`.

pub mod allocation;
pub mod cycle;
pub mod gaits;
pub mod gravity_comp;
pub mod hinf;
pub mod hold;
pub mod hybrid;
pub mod lpv;
pub mod params;
pub mod pd;
pub mod phase;
pub mod reference;
pub mod slope_schedule;
pub mod start;
pub mod swing;

pub use gravity_comp::gravity_compensation;
pub use params::ControllerParams;
pub use pd::pd_torques;

/// Why a resource file (gains, limit-cycle samples) or its contents were refused.
#[derive(Clone, Debug, PartialEq)]
pub struct ResourceError(pub String);

impl std::fmt::Display for ResourceError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ResourceError {}

/// Controller mode codes (the FMU output `mode`).
pub mod modes {
    /// PD (eq. 15) + gravity compensation (eq. 18).
    pub const PD_GRAVITY: i32 = 1;
    /// Nonlinear H-infinity tracking (section 3.1), chosen by the hybrid supervisor ([`crate::hybrid`]).
    pub const H_INFINITY: i32 = 2;
    /// The hold law ([`crate::hold`], the FMU's `law = 3`): PD toward the latched pose plus its
    /// static torques.
    pub const HOLD: i32 = 3;
    /// The hybrid supervisor's start from rest ([`crate::start`]): the double-support design and
    /// its hand-over.
    pub const START: i32 = 4;
}

/// The walking controller: PD of eq. 15 plus, if enabled, the gravity compensation of eq. 18.
#[derive(Clone, Debug, PartialEq)]
pub struct WalkingController {
    pub params: ControllerParams,
}

/// The two parts of the torque, for diagnostics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TorqueParts {
    /// Eq. 15, plus the swing-leg loops of [`crate::swing`] when they are on.
    pub pd: [f64; 6],
    /// Eq. 18 (zero if the compensation is off or `phi == phi0`).
    pub gc: [f64; 6],
    /// `pd + gc`, with `total[0] = 0`.
    pub total: [f64; 6],
}

impl WalkingController {
    pub fn new(params: ControllerParams) -> Self {
        WalkingController { params }
    }

    /// PD and gravity-compensation parts and their sum.
    pub fn torque_parts(&self, q: &[f64; 6], qd: &[f64; 6], phase: i32) -> TorqueParts {
        let mut pd = pd_torques(&self.params, q, qd);
        let sw = slope_schedule::swing(&self.params).torques(q, qd, phase);
        for i in 3..5 {
            pd[i] += sw[i];
        }
        let gc = if self.params.gravity_compensation {
            let mut gc = gravity_compensation(&self.params, q, phase);
            if self.params.gc_toe != 0.0 {
                let t = gravity_comp::toe_compensation(&self.params, q, phase);
                for i in 0..6 {
                    gc[i] += self.params.gc_toe * t[i];
                }
            }
            gc
        } else {
            [0.0; 6]
        };
        let mut total: [f64; 6] = std::array::from_fn(|i| pd[i] + gc[i]);
        total[0] = 0.0;
        TorqueParts { pd, gc, total }
    }

    /// Joint torques `pd + gc` for the state `(q, qd)` in `phase` (the plant's `phase` output, 1 to 5,
    /// see [`phase`]: the knee is left uncompensated in 3 and 4). `tau[0]` (the toe) is always 0.
    pub fn torques(&self, q: &[f64; 6], qd: &[f64; 6], phase: i32) -> [f64; 6] {
        self.torque_parts(q, qd, phase).total
    }

    /// Always [`modes::PD_GRAVITY`] (1); 2 is reserved for the H-infinity controller.
    pub fn mode(&self) -> i32 {
        modes::PD_GRAVITY
    }
}

impl Default for WalkingController {
    fn default() -> Self {
        WalkingController::new(ControllerParams::default())
    }
}

#[cfg(test)]
mod tests;

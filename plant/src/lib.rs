//! Planar 6-DOF biped with feet, knees and torso (Siqueira, Terra & Tubota, "Nonlinear H-infinity
//! control applied to biped robots", Section 2): dynamics, contacts, impacts, hybrid automaton and an
//! event-locating Dormand-Prince integrator. See `docs/model.md` for the model as implemented.

#![allow(
    clippy::needless_range_loop,
    clippy::unnecessary_map_or,
    clippy::too_many_arguments,
    clippy::neg_cmp_op_on_partial_ord
)]

pub mod contact;
pub mod dynamics;
pub mod hybrid;
pub mod impact;
pub mod integrate;
pub mod kinematics;
pub mod multicontact;
pub mod params;

pub use contact::GroundReaction;
pub use hybrid::{
    Advance, AdvanceToEvent, Biped, Event, EventKind, Failure, FootContact, HybridState, Knee, StuckReason,
};
pub use params::{ParamError, Params, WALKING_GAIT_X0};

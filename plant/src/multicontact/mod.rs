//! Multi-contact plant (issue 13): both feet touch the ground at their heels and toes; contact sets
//! (domains), the constrained dynamics of each set with every contact force, and rigid impacts onto a
//! new contact set with the post-impact set chosen by a compressive-impulse rule. A tested library,
//! not yet used by the hybrid automaton ([`crate::hybrid`]), whose behaviour it does not change.
//!
//! * [`points`]: the four contact points as functions of the floating-base coordinates
//!   `x = (y, z, q1..q6)` (stance toe position plus the paper's angles).
//! * [`domain`]: [`ContactPoint`], [`ContactSet`] and the constrained dynamics of a set.
//! * [`guards`]: the guard values of a set (lift-off, touchdown and foot slap, slip).
//! * [`impact`](mod@impact): the rigid impact onto a set and the post-impact set selection.
//! * `kkt` (private): the Schur-complement solve of both, Cholesky with an SVD fallback and one step of
//!   iterative refinement.
//!
//! Not done yet (the wiring): a mode of the automaton per contact set (the state then needs the base
//! position and velocity whenever the stance toe is off the ground), event location on
//! [`guard_values`], [`select_impact`] at touchdowns (with a fallback when no candidate qualifies: a
//! flat landing whose heel would be pulled lands on its toe alone; a sticking impact whose tangential
//! impulse pulls the point needs a sliding impact law), the relabelling from a double support, and the
//! FMU outputs `contact[1]`, `contact[2]` ([`ContactSet::stance_code`], [`ContactSet::other_code`]).

pub mod domain;
pub mod guards;
pub mod impact;
mod kkt;
pub mod points;
pub mod statics;

pub use domain::{
    contact_residual, dynamics, dynamics_q, floating_energy, ContactForces, ContactPoint, ContactSet, Dynamics,
};
pub use guards::{guard_values, GuardKind};
pub use impact::{impact, select_impact, Candidate, ImpactResult, Selection};
pub use points::{floating, point_kin, PointKin, NX};
pub use statics::{static_torques, StaticHold};

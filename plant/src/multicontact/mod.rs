//! Multi-contact plant: both feet touch the ground at their heels and toes; contact sets (domains), the
//! constrained dynamics of each set with every contact force, and rigid impacts onto a new contact set
//! with the post-impact set chosen by a compressive-impulse rule. The hybrid automaton
//! ([`crate::hybrid`]) runs every set but the paper's two single-support ones on it.
//!
//! * [`points`]: the four contact points as functions of the floating-base coordinates
//!   `x = (y, z, q1..q6)` (stance toe position plus the paper's angles).
//! * [`domain`]: [`ContactPoint`], [`ContactSet`] and the constrained dynamics of a set.
//! * [`minimal`]: the fast path of [`domain`]'s dynamics in the paper's six angles, the stance toe
//!   (or heel) pinned at rest; the automaton's right-hand side. [`dynamics`] stays the reference.
//! * [`impact`](mod@impact): the rigid impact onto a set and the post-impact set selection.
//! * [`statics`]: the torques that hold a pose at rest in a set, with the centres of pressure chosen.
//! * `kkt` (private): the Schur-complement solve of both, Cholesky with an SVD fallback and one step of
//!   iterative refinement.

pub mod domain;
pub mod impact;
mod kkt;
pub mod minimal;
pub mod points;
pub mod statics;

pub use domain::{
    contact_residual, dynamics, dynamics_q, floating_energy, ContactForces, ContactPoint, ContactSet, Dynamics,
};
pub use impact::{impact, select_impact, Candidate, ImpactResult, Selection};
pub use points::{angles, floating, point_kin, PointKin, NX};
pub use statics::{static_torques, StaticHold};

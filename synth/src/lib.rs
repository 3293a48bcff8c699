//! Offline H-infinity synthesis for the biped: LMI assembly, SDP solution with Clarabel
//! (PSD triangle cones), and verification.
//!
//! Modules:
//! * [`svec`]: symmetric matrix <-> vector in Clarabel's convention (column-major upper
//!   triangle, off-diagonals times sqrt 2);
//! * [`lmi`]: problem builder (scalar and symmetric matrix variables, LMIs `F(x) <= -eps I` /
//!   `F(x) >= eps I`, linear objective) and assembly into `A x + s = b`;
//! * [`solve`]: Clarabel call, status mapping;
//! * [`verify`]: eigenvalue margins of LMIs at a solution;
//! * [`hinf_lti`]: LTI state-feedback H-infinity by the LMI of the paper's eq. 21 (constant
//!   `X`, `C2 = 0`) and by Riccati bisection, as a reference;
//! * [`hinf_lpv`]: the gridded parameter-dependent version of eq. 21 (basis functions for
//!   `X(rho)`, rate-box vertices, cross term `C2`), naive and structured formulations, and the
//!   a-posteriori verification of a design on a finer grid;
//! * [`biped`]: the biped's design per sub-phase (controller's quasi-LPV model, weights,
//!   min-gamma then fixed-gamma steps), producing `controller::hinf::HinfDesign`;
//! * [`sdpa`]: export of any problem in SDPA sparse format;
//! * [`csdp`]: optional external CSDP backend through the SDPA export.

#![warn(missing_docs)]

pub mod biped;
pub mod csdp;
pub mod hinf_lpv;
pub mod hinf_lti;
pub mod lmi;
pub mod sdpa;
pub mod solve;
pub mod svec;
pub mod verify;

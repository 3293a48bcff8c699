//! The master library (being written).
pub mod poincare;
pub mod inprocess;
pub mod gait;

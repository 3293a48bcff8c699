//! The master library (being written).

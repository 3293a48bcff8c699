//! The biped plant (placeholder: being written).

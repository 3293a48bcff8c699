//! Control laws (being written).

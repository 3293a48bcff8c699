//! The walking gait (being written).

//! LMI synthesis (being written).

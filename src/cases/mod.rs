//! Cases: a geometry and initial state, the measures to take, the experiment to compare with,
//! and a driver that runs them on any [`crate::fluid::backend::Backend`] and writes the
//! outputs. A new case is a new folder here.
//!
//! - [`dam_break`]: the paper's Section 4, against Martin & Moyce (1952).

pub mod dam_break;

#[path = "faults/convergence.rs"]
mod convergence;

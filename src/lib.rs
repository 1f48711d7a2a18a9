//! mlsph: higher-order moving least-squares operators for SPH.
#![warn(missing_docs)]

pub mod neighbors;
pub mod real;

pub use real::Real;

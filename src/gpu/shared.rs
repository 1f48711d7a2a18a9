//! The numbers the host and the shaders share, written once here: the slots of the `flags` and
//! `red` buffers, the error codes, the codes the uniform carries (method, solver, density
//! diffusion), the MLS row status, the probe's sizes and the physical constants the WGSL needs.
//!
//! Each group is a Rust module of `u32` constants with an `ALL` table of `(WGSL name, value)`;
//! [`constants`] lists every one of them, and [`shaders::header`](super::shaders::header) emits
//! them as WGSL `const` declarations at the top of every shader, so the WGSL never retypes a
//! number the host also uses.

use crate::fluid::params::{DensityDiffusion, Method, Params};
use crate::kernel::{Kernel, WendlandC2};
use crate::solve::SolverKind;

/// A group of `u32` constants, each also listed in `ALL` with its WGSL name (the prefix and the
/// Rust name).
macro_rules! shared_u32 {
    (
        $(#[$meta:meta])*
        pub mod $module:ident ($prefix:literal) {
            $( $(#[$doc:meta])* $name:ident = $value:expr; )*
        }
    ) => {
        $(#[$meta])*
        pub mod $module {
            $( $(#[$doc])* pub const $name: u32 = $value; )*
            /// Every constant of the group as `(WGSL name, value)`.
            pub const ALL: &[(&str, u32)] = &[ $( (concat!($prefix, stringify!($name)), $name) ),* ];
        }
    };
}

shared_u32! {
    /// Slots of the `flags` buffer (atomic `u32`; the first error of a run is recorded, the
    /// counters add up). WGSL names `FLAG_*`.
    pub mod flag ("FLAG_") {
        /// Number of errors raised (the first one is recorded in the slots below).
        ERRORS = 0;
        /// The error code ([`error`](super::error)).
        CODE = 1;
        /// The particle id (`u32::MAX` when the host is to name it).
        PARTICLE = 2;
        /// The step at which the error happened.
        STEP = 3;
        /// `f32` bits: x, or the density, or Δt.
        X = 4;
        /// `f32` bits: y.
        Y = 5;
        /// `f32` bits: the failed LDLᵀ pivot.
        PIVOT_VALUE = 6;
        /// The failed pivot's index, or `row * 8 + col` of a non-finite matrix entry.
        PIVOT = 7;
        /// Neighbours in the MLS support of the failing particle.
        NEIGHBORS = 8;
        /// Counter: MLS rows solved by the pseudo-inverse after an LDLᵀ failure (`auto`).
        FALLBACKS = 9;
        /// Counter: particle evaluations that used plain SPH (fewer than `min_mls` neighbours
        /// at `min_mls_offset · h_mls` or more).
        SPH = 10;
        /// Slots in the buffer (the WGSL array length).
        SLOTS = 16;
    }
}

shared_u32! {
    /// Error codes, in the [`flag::CODE`] slot. WGSL names `ERROR_*`.
    pub mod error ("ERROR_") {
        /// A singular MLS matrix (LDLᵀ pivot below `ε`).
        SINGULAR = 1;
        /// A non-finite position.
        POSITION = 2;
        /// A non-finite velocity.
        VELOCITY = 3;
        /// A density not finite and positive.
        DENSITY = 4;
        /// A particle left the box.
        LEFT_BOX = 5;
        /// The time step collapsed (or is not finite).
        DT = 6;
        /// A non-finite MLS matrix entry.
        NONFINITE_MATRIX = 7;
    }
}

shared_u32! {
    /// Slots of the `red` buffer: the CFL maxima of a force evaluation (`f32` bits, by
    /// `atomicMax`). WGSL names `RED_*`.
    pub mod red ("RED_") {
        /// Largest `|dv/dt|`.
        ACC = 0;
        /// Largest `|μ_ij|` of the artificial viscosity.
        MU = 1;
        /// Largest viscosity `ν_i`.
        NU = 2;
        /// Largest sound speed.
        SOUND = 3;
        /// Slots in the buffer (the WGSL array length).
        SLOTS = 4;
    }
}

shared_u32! {
    /// The method codes ([`SimParams::method`](super::layout::SimParams::method) and the
    /// header's `METHOD`). WGSL names `METHOD_*`.
    pub mod method ("METHOD_") {
        /// `sph`.
        SPH = 0;
        /// `mls-corr`.
        MLS_CORR = 1;
        /// `mls`.
        MLS = 2;
    }
}

shared_u32! {
    /// The MLS solver codes ([`SimParams::solver`](super::layout::SimParams::solver)). WGSL
    /// names `SOLVER_*`.
    pub mod solver ("SOLVER_") {
        /// LDLᵀ; a failed pivot is an error.
        LDLT = 0;
        /// The Jacobi pseudo-inverse.
        JACOBI = 1;
        /// LDLᵀ, the pseudo-inverse where it fails.
        AUTO = 2;
    }
}

shared_u32! {
    /// The density-diffusion codes ([`SimParams::diffusion`](super::layout::SimParams::diffusion)).
    /// WGSL names `DIFFUSION_*`.
    pub mod diffusion ("DIFFUSION_") {
        /// Off.
        NONE = 0;
        /// Molteni & Colagrossi.
        MOLTENI = 1;
        /// Molteni with the hydrostatic part subtracted (Fourtakas).
        FOURTAKAS = 2;
    }
}

shared_u32! {
    /// The status of the MLS rows of a particle (`MlsRows.status` in `mls.wgsl`, column 3 of
    /// [`probe_stencils`](super::GpuSimulation::probe_stencils)). WGSL names `MLS_*`.
    pub mod mls_status ("MLS_") {
        /// Solved by LDLᵀ.
        LDLT = 0;
        /// The pseudo-inverse after an LDLᵀ failure (`auto`).
        FALLBACK = 1;
        /// The pseudo-inverse (`jacobi`).
        JACOBI = 2;
        /// Singular (`ldlt`): an error, unless the particle has fewer than `min_mls`
        /// neighbours in its support and takes plain SPH anyway.
        SINGULAR = 3;
        /// A non-finite matrix entry: an error.
        NONFINITE = 4;
    }
}

shared_u32! {
    /// The neighbour-list probe. WGSL names `PROBE_*`.
    pub mod probe ("PROBE_") {
        /// Neighbours kept per particle.
        MAX_NB = 128;
        /// An entry is `id | image << IMAGE_SHIFT` (image 0 the particle itself, 1 mirrored in
        /// x, 2 in y, 3 through a corner).
        IMAGE_SHIFT = 30;
    }
}

// Every slot inside its buffer.
const _: () = assert!(flag::SPH < flag::SLOTS && red::SOUND < red::SLOTS);

/// The method's code ([`method`]).
pub fn method_code(m: Method) -> u32 {
    match m {
        Method::Sph => method::SPH,
        Method::MlsCorr => method::MLS_CORR,
        Method::Mls => method::MLS,
    }
}

/// The solver's code ([`solver`]).
pub fn solver_code(s: SolverKind) -> u32 {
    match s {
        SolverKind::Ldlt => solver::LDLT,
        SolverKind::Jacobi => solver::JACOBI,
        SolverKind::Auto => solver::AUTO,
    }
}

/// The density diffusion's code ([`diffusion`]), as the CPU's `forces::evaluate`: off unless a
/// diffusion is chosen and `δ > 0`.
pub fn diffusion_code(p: &Params) -> u32 {
    match p.diffusion() {
        _ if !(p.numerics.diffusion_delta > 0.0) => diffusion::NONE,
        DensityDiffusion::None | DensityDiffusion::Auto => diffusion::NONE,
        DensityDiffusion::Molteni => diffusion::MOLTENI,
        DensityDiffusion::Fourtakas => diffusion::FOURTAKAS,
    }
}

/// The value of a generated WGSL constant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value {
    /// A `u32`.
    U32(u32),
    /// An `f32`.
    F32(f32),
}

/// The `f32` constants of the WGSL, from their Rust definitions: the Wendland C2 normalisation
/// in 2D `SIGMA2 = 7/(4π)` ([`WendlandC2`]), the Morris viscosity's `MORRIS_EPS`
/// ([`crate::sph::MORRIS_EPS`]) and `F32_EPSILON` (the Jacobi sweeps' tolerance, as
/// `solve::jacobi`'s `MACHINE_EPSILON²`).
pub fn f32_constants() -> [(&'static str, f32); 3] {
    [
        ("SIGMA2", WendlandC2::sigma(2) as f32),
        ("MORRIS_EPS", crate::sph::MORRIS_EPS as f32),
        ("F32_EPSILON", f32::EPSILON),
    ]
}

/// Every generated WGSL constant as `(name, value)`: the groups above, then the `f32` ones.
pub fn constants() -> Vec<(&'static str, Value)> {
    let groups: [&[(&str, u32)]; 8] = [
        flag::ALL,
        error::ALL,
        red::ALL,
        method::ALL,
        solver::ALL,
        diffusion::ALL,
        mls_status::ALL,
        probe::ALL,
    ];
    let mut out: Vec<(&'static str, Value)> = groups
        .iter()
        .flat_map(|g| g.iter().map(|&(n, v)| (n, Value::U32(v))))
        .collect();
    out.extend(f32_constants().map(|(n, v)| (n, Value::F32(v))));
    out
}

/// A WGSL `const` declaration. `f32` values are written in their shortest round-trip form
/// with the `f` suffix (an `f32` literal, which naga parses as `f32` directly), so the shader
/// holds exactly the host's value.
pub fn wgsl_const(name: &str, value: Value) -> String {
    match value {
        Value::U32(v) => format!("const {name}: u32 = {v}u;"),
        Value::F32(v) => {
            assert!(v.is_finite(), "{name} = {v} has no WGSL literal");
            format!("const {name}: f32 = {v:e}f;")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_f32_literals_round_trip() {
        let all = constants();
        let mut names: Vec<_> = all.iter().map(|c| c.0).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), all.len());
        for (name, v) in f32_constants() {
            let line = wgsl_const(name, Value::F32(v));
            let lit = line
                .strip_prefix(&format!("const {name}: f32 = "))
                .and_then(|s| s.strip_suffix("f;"))
                .unwrap();
            assert_eq!(lit.parse::<f32>().unwrap().to_bits(), v.to_bits(), "{line}");
        }
    }
}

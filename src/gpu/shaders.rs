//! The WGSL sources (`shaders/*.wgsl`, one per pipeline family) and their composition: a
//! generated [`header`], then `common.wgsl`, `mls.wgsl` (pair loops and order-2 MLS) where
//! needed, then the pipeline.
//!
//! The header holds the workgroup size [`WORKGROUP_SIZE`] (`WG`), the method (`METHOD`) and
//! every constant of [`shared`] (flag slots, error and uniform codes, `SIGMA2`,
//! `MORRIS_EPS`, ...), written from their Rust values: the WGSL files use these names and
//! define none of them.

use super::shared::{self, Value};
use crate::fluid::Method;

/// Threads per workgroup of every pipeline (and the block size of the prefix scan).
pub const WORKGROUP_SIZE: u32 = 128;

/// Structs, parameters, kernel, equation of state, cells, walls.
pub const COMMON: &str = include_str!("../../shaders/common.wgsl");
/// Pair loops and order-2 MLS (LDLᵀ, Jacobi).
pub const MLS: &str = include_str!("../../shaders/mls.wgsl");
/// Cell of each particle and counts per cell.
pub const CELLS_COUNT: &str = include_str!("../../shaders/cells_count.wgsl");
/// Multi-level exclusive scan.
pub const CELLS_SCAN: &str = include_str!("../../shaders/cells_scan.wgsl");
/// Scatter into cell order.
pub const CELLS_SCATTER: &str = include_str!("../../shaders/cells_scatter.wgsl");
/// Density and momentum rates, CFL maxima.
pub const FORCES: &str = include_str!("../../shaders/forces.wgsl");
/// Time step, predictor, corrector.
pub const INTEGRATE: &str = include_str!("../../shaders/integrate.wgsl");
/// Test probes (neighbour lists, stencils).
pub const PROBE: &str = include_str!("../../shaders/probe.wgsl");

/// The pipelines' shader modules.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shader {
    /// `cells_count.wgsl`.
    CellsCount,
    /// `cells_scan.wgsl`.
    CellsScan,
    /// `cells_scatter.wgsl`.
    CellsScatter,
    /// `forces.wgsl`.
    Forces,
    /// `integrate.wgsl`.
    Integrate,
    /// `probe.wgsl`.
    Probe,
}

impl Shader {
    /// Every shader module.
    pub const ALL: [Shader; 6] = [
        Shader::CellsCount,
        Shader::CellsScan,
        Shader::CellsScatter,
        Shader::Forces,
        Shader::Integrate,
        Shader::Probe,
    ];

    /// The sources after the header, in order.
    pub fn parts(self) -> &'static [&'static str] {
        match self {
            Shader::CellsCount => &[COMMON, CELLS_COUNT],
            Shader::CellsScan => &[CELLS_SCAN],
            Shader::CellsScatter => &[COMMON, CELLS_SCATTER],
            Shader::Forces => &[COMMON, MLS, FORCES],
            Shader::Integrate => &[COMMON, INTEGRATE],
            Shader::Probe => &[COMMON, MLS, PROBE],
        }
    }
}

/// Every constant of the generated header as `(name, value)`: `WG`, `METHOD` and
/// [`shared::constants`].
pub fn header_constants(method: Method) -> Vec<(&'static str, Value)> {
    let mut c = vec![
        ("WG", Value::U32(WORKGROUP_SIZE)),
        ("METHOD", Value::U32(shared::method_code(method))),
    ];
    c.extend(shared::constants());
    c
}

/// The generated header of every shader for a method: one WGSL `const` per
/// [`header_constants`] entry.
pub fn header(method: Method) -> String {
    let mut s = String::from("// Generated header (src/gpu/shaders.rs, from src/gpu/shared.rs).\n");
    for (name, value) in header_constants(method) {
        s.push_str(&shared::wgsl_const(name, value));
        s.push('\n');
    }
    s.push('\n');
    s
}

/// The full source of a shader for a method.
pub fn source(shader: Shader, method: Method) -> String {
    let mut s = header(method);
    for p in shader.parts() {
        s.push_str(p);
        s.push('\n');
    }
    s
}

//! The WGSL sources (`shaders/*.wgsl`, one per pipeline family) and their composition: a header
//! with the workgroup size [`WORKGROUP_SIZE`] (written once, here) and the method, then
//! `common.wgsl`, `mls.wgsl` (pair loops and order-2 MLS) where needed, then the pipeline.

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

fn method_code(m: Method) -> u32 {
    match m {
        Method::Sph => 0,
        Method::MlsCorr => 1,
        Method::Mls => 2,
    }
}

/// The full source of a shader for a method.
pub fn source(shader: Shader, method: Method) -> String {
    let header = format!(
        "// Generated header (src/gpu/shaders.rs).\nconst WG: u32 = {WORKGROUP_SIZE}u;\nconst METHOD: u32 = {}u;\n\n",
        method_code(method)
    );
    let parts: &[&str] = match shader {
        Shader::CellsCount => &[COMMON, CELLS_COUNT],
        Shader::CellsScan => &[CELLS_SCAN],
        Shader::CellsScatter => &[COMMON, CELLS_SCATTER],
        Shader::Forces => &[COMMON, MLS, FORCES],
        Shader::Integrate => &[COMMON, INTEGRATE],
        Shader::Probe => &[COMMON, MLS, PROBE],
    };
    let mut s = header;
    for p in parts {
        s.push_str(p);
        s.push('\n');
    }
    s
}

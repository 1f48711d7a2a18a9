//! Host mirrors of the WGSL structs of `shaders/common.wgsl` (`#[repr(C)]`, `bytemuck::Pod`,
//! explicit padding). `tests/gpu.rs` compares their sizes and field offsets with the layout naga
//! computes for the WGSL declarations.

use bytemuck::{Pod, Zeroable};

/// The run's constants (`SimParams` in WGSL, a uniform buffer).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct SimParams {
    /// Number of fluid particles.
    pub n_fluid: u32,
    /// Number of cells of the grid.
    pub n_cells: u32,
    /// Cells along x.
    pub grid_nx: u32,
    /// Cells along y.
    pub grid_ny: u32,
    /// Lower-left corner of the grid (m).
    pub origin: [f32; 2],
    /// Cell size (≥ 2h) (m).
    pub cell_size: f32,
    /// `1 / cell_size`.
    pub inv_cell: f32,
    /// Smoothing length.
    pub h: f32,
    /// MLS support length.
    pub h_mls: f32,
    /// Box width.
    pub box_w: f32,
    /// Box height.
    pub box_h: f32,
    /// Walls on (1) or off (0).
    pub walls: u32,
    /// No-slip ghosts (1) or free-slip (0).
    pub no_slip: u32,
    /// Artificial viscosity coefficient.
    pub alpha: f32,
    /// Kinematic viscosity.
    pub nu: f32,
    /// Gravity.
    pub gravity: f32,
    /// Rest density.
    pub rho0: f32,
    /// Speed of sound at rest.
    pub c0: f32,
    /// Tait exponent.
    pub gamma: f32,
    /// `γ` when it is a small integer (then powers are products), else −1.
    pub gamma_int: i32,
    /// `(γ − 1)/2` when it is a small integer, else −1.
    pub sound_exp_int: i32,
    /// Tait stiffness `B`.
    pub stiffness: f32,
    /// Lennard-Jones strength `D_LJ`.
    pub lj_strength: f32,
    /// Lennard-Jones cut-off `r_0`.
    pub lj_r0: f32,
    /// MLS zero threshold `ε`.
    pub eps: f32,
    /// 0 ldlt, 1 jacobi, 2 auto.
    pub solver: u32,
    /// CFL factor.
    pub cfl: f32,
    /// End time (s).
    pub t_end: f32,
    /// The device stops taking steps once the clock reaches this time (s).
    pub t_stop: f32,
    /// 0 sph, 1 mls-corr, 2 mls (informative: the shader is specialised).
    pub method: u32,
    /// Direct MLS: the free-surface indicator where the sum form starts (huge: never).
    pub surface_lo: f32,
    /// Direct MLS: the free-surface indicator where the sum form is complete.
    pub surface_hi: f32,
    /// Direct MLS: the factor on `α c_s h` in `ν_i`.
    pub mls_visc: f32,
    /// MLS methods: fewer MLS neighbours than this, plain SPH for the particle.
    pub min_mls: u32,
    /// Density diffusion: 0 none, 1 Molteni, 2 Molteni with the hydrostatic part subtracted
    /// (Fourtakas).
    pub diffusion: u32,
    /// The density-diffusion coefficient `δ`.
    pub delta: f32,
    /// MLS methods: `min_mls_offset²`, the squared offset (in units of `h_mls`) below which
    /// a neighbour does not count towards `min_mls`.
    pub min_offset2: f32,
    /// Padding (the struct is 160 bytes, a multiple of 16).
    pub pad2: u32,
    /// Padding.
    pub pad3: u32,
}

/// A fluid particle in the state buffers (`Particle` in WGSL).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuParticle {
    /// Position.
    pub pos: [f32; 2],
    /// Velocity.
    pub vel: [f32; 2],
    /// Density.
    pub rho: f32,
    /// Mass.
    pub mass: f32,
    /// Padding to 32 bytes.
    pub pad: [f32; 2],
}

/// A fluid particle in cell order (`Sorted` in WGSL).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuSorted {
    /// Position.
    pub pos: [f32; 2],
    /// Velocity.
    pub vel: [f32; 2],
    /// Density.
    pub rho: f32,
    /// Mass.
    pub mass: f32,
    /// Pressure.
    pub press: f32,
    /// Local sound speed.
    pub sound: f32,
}

/// The device clock and run state (`Control` in WGSL).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Control {
    /// Clock, high part (s).
    pub t_hi: f32,
    /// Clock, compensation (s).
    pub t_lo: f32,
    /// Δt* of the predictor.
    pub dt1: f32,
    /// Δt of the last step.
    pub dt: f32,
    /// Steps taken.
    pub step: u32,
    /// Set once an error stopped the run.
    pub halted: u32,
    /// Set while no step is to be taken.
    pub idle: u32,
    /// Steps taken in the current batch (index into the Δt log).
    pub batch_step: u32,
}

/// Uniform of one level of the prefix scan (`ScanLevel` in `cells_scan.wgsl`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct ScanLevel {
    /// Elements at this level.
    pub len: u32,
    /// Padding to 16 bytes.
    pub pad: [u32; 3],
}

/// A struct's size and field offsets (bytes).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct StructLayout {
    /// The WGSL struct name.
    pub name: String,
    /// Size in bytes.
    pub size: usize,
    /// `(field, offset)` in declaration order.
    pub fields: Vec<(String, usize)>,
}

/// The host layout of every mirrored struct, named as in WGSL, for the layout test.
pub fn host_layouts() -> Vec<StructLayout> {
    use std::mem::{offset_of, size_of};
    type Fields = Vec<(&'static str, usize)>;
    let table: Vec<(&str, usize, Fields)> = vec![
        (
            "SimParams",
            size_of::<SimParams>(),
            vec![
                ("n_fluid", offset_of!(SimParams, n_fluid)),
                ("n_cells", offset_of!(SimParams, n_cells)),
                ("grid_nx", offset_of!(SimParams, grid_nx)),
                ("grid_ny", offset_of!(SimParams, grid_ny)),
                ("origin", offset_of!(SimParams, origin)),
                ("cell_size", offset_of!(SimParams, cell_size)),
                ("inv_cell", offset_of!(SimParams, inv_cell)),
                ("h", offset_of!(SimParams, h)),
                ("h_mls", offset_of!(SimParams, h_mls)),
                ("box_w", offset_of!(SimParams, box_w)),
                ("box_h", offset_of!(SimParams, box_h)),
                ("walls", offset_of!(SimParams, walls)),
                ("no_slip", offset_of!(SimParams, no_slip)),
                ("alpha", offset_of!(SimParams, alpha)),
                ("nu", offset_of!(SimParams, nu)),
                ("gravity", offset_of!(SimParams, gravity)),
                ("rho0", offset_of!(SimParams, rho0)),
                ("c0", offset_of!(SimParams, c0)),
                ("gamma", offset_of!(SimParams, gamma)),
                ("gamma_int", offset_of!(SimParams, gamma_int)),
                ("sound_exp_int", offset_of!(SimParams, sound_exp_int)),
                ("stiffness", offset_of!(SimParams, stiffness)),
                ("lj_strength", offset_of!(SimParams, lj_strength)),
                ("lj_r0", offset_of!(SimParams, lj_r0)),
                ("eps", offset_of!(SimParams, eps)),
                ("solver", offset_of!(SimParams, solver)),
                ("cfl", offset_of!(SimParams, cfl)),
                ("t_end", offset_of!(SimParams, t_end)),
                ("t_stop", offset_of!(SimParams, t_stop)),
                ("method", offset_of!(SimParams, method)),
                ("surface_lo", offset_of!(SimParams, surface_lo)),
                ("surface_hi", offset_of!(SimParams, surface_hi)),
                ("mls_visc", offset_of!(SimParams, mls_visc)),
                ("min_mls", offset_of!(SimParams, min_mls)),
                ("diffusion", offset_of!(SimParams, diffusion)),
                ("delta", offset_of!(SimParams, delta)),
                ("min_offset2", offset_of!(SimParams, min_offset2)),
                ("pad2", offset_of!(SimParams, pad2)),
                ("pad3", offset_of!(SimParams, pad3)),
            ],
        ),
        (
            "Particle",
            size_of::<GpuParticle>(),
            vec![
                ("pos", offset_of!(GpuParticle, pos)),
                ("vel", offset_of!(GpuParticle, vel)),
                ("rho", offset_of!(GpuParticle, rho)),
                ("mass", offset_of!(GpuParticle, mass)),
                ("pad", offset_of!(GpuParticle, pad)),
            ],
        ),
        (
            "Sorted",
            size_of::<GpuSorted>(),
            vec![
                ("pos", offset_of!(GpuSorted, pos)),
                ("vel", offset_of!(GpuSorted, vel)),
                ("rho", offset_of!(GpuSorted, rho)),
                ("mass", offset_of!(GpuSorted, mass)),
                ("press", offset_of!(GpuSorted, press)),
                ("sound", offset_of!(GpuSorted, sound)),
            ],
        ),
        (
            "Control",
            size_of::<Control>(),
            vec![
                ("t_hi", offset_of!(Control, t_hi)),
                ("t_lo", offset_of!(Control, t_lo)),
                ("dt1", offset_of!(Control, dt1)),
                ("dt", offset_of!(Control, dt)),
                ("step", offset_of!(Control, step)),
                ("halted", offset_of!(Control, halted)),
                ("idle", offset_of!(Control, idle)),
                ("batch_step", offset_of!(Control, batch_step)),
            ],
        ),
        (
            "ScanLevel",
            size_of::<ScanLevel>(),
            vec![
                ("len", offset_of!(ScanLevel, len)),
                ("pad0", offset_of!(ScanLevel, pad)),
            ],
        ),
    ];
    table
        .into_iter()
        .map(|(name, size, fields)| StructLayout {
            name: name.into(),
            size,
            fields: fields.into_iter().map(|(f, o)| (f.into(), o)).collect(),
        })
        .collect()
}

/// The layout naga computes for the structs of a WGSL source (WGSL's alignment rules).
pub fn wgsl_layouts(source: &str) -> Result<Vec<StructLayout>, String> {
    let module = naga::front::wgsl::parse_str(source).map_err(|e| e.emit_to_string(source))?;
    let mut layouter = naga::proc::Layouter::default();
    layouter
        .update(module.to_ctx())
        .map_err(|e| format!("{e:?}"))?;
    let mut out = vec![];
    for (_, ty) in module.types.iter() {
        if let naga::TypeInner::Struct { members, span } = &ty.inner {
            out.push(StructLayout {
                name: ty.name.clone().unwrap_or_default(),
                size: *span as usize,
                fields: members
                    .iter()
                    .map(|m| (m.name.clone().unwrap_or_default(), m.offset as usize))
                    .collect(),
            });
        }
    }
    Ok(out)
}

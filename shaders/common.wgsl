// Shared declarations of the fluid pipelines (prepended to each of them by src/gpu/shaders.rs,
// after the generated header: `WG` the workgroup size, `METHOD`, and the constants of
// src/gpu/shared.rs: flag slots FLAG_*, error codes ERROR_*, the codes METHOD_*, SOLVER_*,
// DIFFUSION_* of the uniform, SIGMA2, MORRIS_EPS, ...).
// The structs mirror src/gpu/layout.rs; tests/gpu.rs checks their sizes and offsets.

struct SimParams {
    n_fluid: u32,
    n_cells: u32,
    grid_nx: u32,
    grid_ny: u32,
    origin: vec2<f32>,
    cell_size: f32,
    inv_cell: f32,
    h: f32,
    h_mls: f32,
    box_w: f32,
    box_h: f32,
    walls: u32,
    no_slip: u32,
    alpha: f32,
    nu: f32,
    gravity: f32,
    rho0: f32,
    c0: f32,
    gamma: f32,
    gamma_int: i32,
    sound_exp_int: i32,
    stiffness: f32,
    lj_strength: f32,
    lj_r0: f32,
    eps: f32,
    solver: u32,       // SOLVER_*
    cfl: f32,
    t_end: f32,
    t_stop: f32,
    method: u32,       // METHOD_* (informative: METHOD specialises the shader)
    surface_lo: f32,
    surface_hi: f32,
    mls_visc: f32,
    min_mls: u32,
    diffusion: u32,    // density diffusion: DIFFUSION_*
    delta: f32,        // its coefficient δ
    min_offset2: f32,  // min_mls_offset² (offsets in units of h_mls)
    pad2: u32,
    pad3: u32,
}

// A fluid particle in the state buffers (original order, index = id).
struct Particle {
    pos: vec2<f32>,
    vel: vec2<f32>,
    rho: f32,
    mass: f32,
    pad: vec2<f32>,
}

// A fluid particle in cell order, with its derived quantities.
struct Sorted {
    pos: vec2<f32>,
    vel: vec2<f32>,
    rho: f32,
    mass: f32,
    press: f32,
    sound: f32,
}

// The device-side clock and run state (one instance).
struct Control {
    t_hi: f32,
    t_lo: f32,
    dt1: f32,
    dt: f32,
    step: u32,
    halted: u32,
    idle: u32,
    batch_step: u32,
}

// Flag slots (FLAG_*), error codes (ERROR_*), SIGMA2 = 7/(4π) and MORRIS_EPS come from the
// generated header.
const BIG: f32 = 3.0e38;

@group(0) @binding(0) var<uniform> params: SimParams;

fn thread_index(gid: vec3<u32>, nwg: vec3<u32>) -> u32 {
    return gid.x + gid.y * nwg.x * WG;
}

fn is_finite(x: f32) -> bool {
    return (bitcast<u32>(x) & 0x7f800000u) != 0x7f800000u;
}

// Integer power by repeated squaring (exact enough for γ = 7; pow() is exp2(y log2 x) on GPUs).
fn powi(x: f32, n: i32) -> f32 {
    var r = 1.0;
    var b = x;
    var e = n;
    loop {
        if (e <= 0) { break; }
        if ((e & 1) == 1) { r = r * b; }
        b = b * b;
        e = e >> 1u;
    }
    return r;
}

fn tait_pressure(rho: f32) -> f32 {
    let s = rho / params.rho0;
    var p: f32;
    if (params.gamma_int >= 0) { p = powi(s, params.gamma_int); } else { p = pow(s, params.gamma); }
    return params.stiffness * (p - 1.0);
}

fn tait_sound(rho: f32) -> f32 {
    let s = rho / params.rho0;
    var p: f32;
    if (params.sound_exp_int >= 0) {
        p = powi(s, params.sound_exp_int);
    } else {
        p = pow(s, (params.gamma - 1.0) * 0.5);
    }
    return params.c0 * p;
}

// Wendland C2: w(q) = (1 − q/2)^4 (2q + 1), f(q) = −5 (1 − q/2)^3.
fn wendland_w(q: f32) -> f32 {
    let t = 1.0 - q * 0.5;
    if (t <= 0.0) { return 0.0; }
    let t2 = t * t;
    return t2 * t2 * (2.0 * q + 1.0);
}

fn wendland_f(q: f32) -> f32 {
    let t = 1.0 - q * 0.5;
    if (t <= 0.0) { return 0.0; }
    return -5.0 * t * t * t;
}

// The cell of a point, clamped to the grid (clamping keeps every pair closer than a cell in
// adjacent cells, so the 3 × 3 search stays exact for points outside the grid).
fn cell_coords(p: vec2<f32>) -> vec2<i32> {
    let c = floor((p - params.origin) * params.inv_cell);
    let cx = clamp(c.x, 0.0, f32(params.grid_nx - 1u));
    let cy = clamp(c.y, 0.0, f32(params.grid_ny - 1u));
    // NaN compares false everywhere: send it to cell 0.
    var ix = 0;
    var iy = 0;
    if (cx >= 0.0) { ix = i32(cx); }
    if (cy >= 0.0) { iy = i32(cy); }
    return vec2<i32>(ix, iy);
}

fn cell_id(c: vec2<i32>) -> u32 {
    return u32(c.y) * params.grid_nx + u32(c.x);
}

fn cell_valid(c: vec2<i32>) -> bool {
    return c.x >= 0 && c.y >= 0 && c.x < i32(params.grid_nx) && c.y < i32(params.grid_ny);
}

// Which walls a point is within 2h of: −1 (x = 0 / y = 0), +1 (x = W / y = H) or 0
// (the rule of fluid::walls::BoxWalls::ghosts with reach 2h).
fn wall_side(xi: vec2<f32>) -> vec2<i32> {
    if (params.walls == 0u) { return vec2<i32>(0, 0); }
    let reach = 2.0 * params.h;
    var m = vec2<i32>(0, 0);
    if (xi.x < reach) { m.x = -1; } else if (xi.x > params.box_w - reach) { m.x = 1; }
    if (xi.y < reach) { m.y = -1; } else if (xi.y > params.box_h - reach) { m.y = 1; }
    return m;
}

// Image `img` of the neighbourhood of a centre with wall sides `side`: 0 the real particles,
// 1 mirrored in x, 2 mirrored in y, 3 through both walls (corner). `.z` is 0 when the image
// does not exist for this centre.
fn image_of(img: u32, side: vec2<i32>) -> vec3<i32> {
    switch img {
        case 0u: { return vec3<i32>(0, 0, 1); }
        case 1u: { return vec3<i32>(side.x, 0, select(0, 1, side.x != 0)); }
        case 2u: { return vec3<i32>(0, side.y, select(0, 1, side.y != 0)); }
        default: { return vec3<i32>(side.x, side.y, select(0, 1, side.x != 0 && side.y != 0)); }
    }
}

// The mirror image of a point through the walls m (as BoxWalls::ghost_position).
fn mirror(m: vec2<i32>, x: vec2<f32>) -> vec2<f32> {
    var g = x;
    if (m.x == -1) { g.x = -x.x; } else if (m.x == 1) { g.x = 2.0 * params.box_w - x.x; }
    if (m.y == -1) { g.y = -x.y; } else if (m.y == 1) { g.y = 2.0 * params.box_h - x.y; }
    return g;
}

// The velocity of a ghost (as BoxWalls::ghost_velocity); m = (0, 0) is the particle itself.
fn mirror_velocity(m: vec2<i32>, v: vec2<f32>) -> vec2<f32> {
    if (m.x == 0 && m.y == 0) { return v; }
    if (params.no_slip != 0u) { return -v; }
    return vec2<f32>(select(v.x, -v.x, m.x != 0), select(v.y, -v.y, m.y != 0));
}

// The Lennard-Jones acceleration from the four walls (as BoxWalls::lennard_jones).
fn lennard_jones(x: vec2<f32>) -> vec2<f32> {
    var f = vec2<f32>(0.0, 0.0);
    let r0 = params.lj_r0;
    if (params.walls == 0u || r0 <= 0.0) { return f; }
    let d4 = array<f32, 4>(x.x, params.box_w - x.x, x.y, params.box_h - x.y);
    let n4 = array<f32, 4>(1.0, -1.0, 1.0, -1.0);
    for (var k = 0u; k < 4u; k++) {
        var d = d4[k];
        if (d < r0) {
            d = max(d, r0 * 0.05);
            let q = r0 / d;
            let q6 = q * q * q * q * q * q;
            let a = params.lj_strength * (q6 * q6 - q6) / d * n4[k];
            if (k < 2u) { f.x += a; } else { f.y += a; }
        }
    }
    return f;
}

// Keeps a non-negative maximum NaN-preserving and free of −0 (compared as u32 bits).
fn max_bits(v: f32) -> u32 {
    return bitcast<u32>(select(v, 0.0, v <= 0.0));
}

// The time step on the device: `begin` (is there a step to take?), `dt1` (CFL step of the first
// evaluation), `predict`, `dt2` (Δt = min(Δt*, Δt**)), `correct` (with the blow-up checks of
// Simulation::check) and `finish` (advance the compensated f32 clock, log Δt), as src/fluid/sim.rs.

// Host side: src/gpu/pipelines/integrate.rs, `IntegrateBuffers` (one field per binding, in order;
// binding 0, `params`, is declared in common.wgsl).
@group(0) @binding(1) var<storage, read_write> control: Control;
@group(0) @binding(2) var<storage, read_write> state: array<Particle>;
@group(0) @binding(3) var<storage, read_write> pred: array<Particle>;
@group(0) @binding(4) var<storage, read> d1: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read> d2: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> red: array<atomic<u32>, RED_SLOTS>;
@group(0) @binding(7) var<storage, read_write> flags: array<atomic<u32>, FLAG_SLOTS>;
@group(0) @binding(8) var<storage, read_write> dt_log: array<f32>;

// Time left to t_end in the compensated clock.
fn remaining(t: f32) -> f32 {
    return (t - control.t_hi) - control.t_lo;
}

// The CFL step of the maxima in `red` (as Simulation::dt_of), which are then reset.
fn cfl_dt() -> f32 {
    let h = params.h;
    let fm = bitcast<f32>(atomicLoad(&red[RED_ACC]));
    let mu = bitcast<f32>(atomicLoad(&red[RED_MU]));
    let nu = max(bitcast<f32>(atomicLoad(&red[RED_NU])), params.nu);
    let cmax = bitcast<f32>(atomicLoad(&red[RED_SOUND]));
    for (var k = 0u; k < RED_SLOTS; k++) { atomicStore(&red[k], 0u); }
    var a = BIG;
    if (fm > 0.0) { a = sqrt(h / fm); }
    let b = h / (cmax + mu);
    var c = BIG;
    if (nu > 0.0) { c = 0.125 * h * h / nu; }
    var dt = min(params.cfl * min(a, b), c);
    // NaN maxima (bits above +inf) make the step NaN, which `dt2` reports.
    if (!is_finite(fm) || !is_finite(mu) || !is_finite(cmax)) { dt = bitcast<f32>(0x7fc00000u); }
    return dt;
}

fn raise(code: u32, particle: u32, a: f32, b: f32) {
    if (atomicAdd(&flags[FLAG_ERRORS], 1u) == 0u) {
        atomicStore(&flags[FLAG_CODE], code);
        atomicStore(&flags[FLAG_PARTICLE], particle);
        atomicStore(&flags[FLAG_STEP], control.step);
        atomicStore(&flags[FLAG_X], bitcast<u32>(a));
        atomicStore(&flags[FLAG_Y], bitcast<u32>(b));
    }
}

@compute @workgroup_size(1)
fn begin() {
    let stop = remaining(params.t_stop) <= 1e-7 * params.t_stop + 1e-12;
    control.idle = select(0u, 1u, control.halted != 0u || stop);
}

@compute @workgroup_size(1)
fn dt1() {
    if (control.idle != 0u) { return; }
    var dt = cfl_dt();
    let rem = remaining(params.t_end);
    if (rem > 0.0) { dt = min(dt, rem); }
    control.dt1 = dt;
    if (atomicLoad(&flags[FLAG_ERRORS]) != 0u) {
        control.halted = 1u;
        control.idle = 1u;
    }
}

@compute @workgroup_size(WG)
fn predict(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = thread_index(gid, nwg);
    if (control.idle != 0u || i >= params.n_fluid) { return; }
    let dt = control.dt1;
    let s = state[i];
    let d = d1[i];
    pred[i] = Particle(s.pos + dt * s.vel, s.vel + dt * d.xy, s.rho + dt * d.z, s.mass, vec2<f32>(0.0, 0.0));
}

@compute @workgroup_size(1)
fn dt2() {
    if (control.idle != 0u) { return; }
    var dt = min(control.dt1, cfl_dt());
    let rem = remaining(params.t_end);
    if (rem > 0.0) { dt = min(dt, rem); }
    control.dt = dt;
    if (atomicLoad(&flags[FLAG_ERRORS]) != 0u) {
        control.halted = 1u;
        control.idle = 1u;
        return;
    }
    if (!(is_finite(dt) && dt > 1e-12)) {
        // The host names the particle with the largest acceleration.
        raise(ERROR_DT, 0xffffffffu, dt, 0.0);
        control.halted = 1u;
        control.idle = 1u;
    }
}

@compute @workgroup_size(WG)
fn correct(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = thread_index(gid, nwg);
    if (control.idle != 0u || i >= params.n_fluid) { return; }
    let dt = control.dt;
    let half = 0.5;
    var s = state[i];
    let a1 = d1[i];
    let a2 = d2[i];
    let v0 = s.vel;
    let v1 = v0 + dt * half * (a1.xy + a2.xy);
    s.pos += dt * half * (v0 + v1);
    s.vel = v1;
    s.rho += dt * half * (a1.z + a2.z);
    state[i] = s;
    if (!(is_finite(s.pos.x) && is_finite(s.pos.y))) {
        raise(ERROR_POSITION, i, s.pos.x, s.pos.y);
    } else if (!(is_finite(s.vel.x) && is_finite(s.vel.y))) {
        raise(ERROR_VELOCITY, i, s.vel.x, s.vel.y);
    } else if (!(is_finite(s.rho) && s.rho > 0.0)) {
        raise(ERROR_DENSITY, i, s.rho, 0.0);
    } else if (params.walls != 0u
        && !(s.pos.x >= 0.0 && s.pos.x <= params.box_w && s.pos.y >= 0.0 && s.pos.y <= params.box_h)) {
        raise(ERROR_LEFT_BOX, i, s.pos.x, s.pos.y);
    }
}

@compute @workgroup_size(1)
fn finish() {
    if (control.idle != 0u) { return; }
    if (atomicLoad(&flags[FLAG_ERRORS]) != 0u) {
        control.halted = 1u;
        control.idle = 1u;
        return;
    }
    // Two-sum: t_hi + t_lo carries the clock to about 1e-14 s.
    let dt = control.dt;
    let s = control.t_hi + dt;
    let bb = s - control.t_hi;
    let err = (control.t_hi - (s - bb)) + (dt - bb);
    let lo = control.t_lo + err;
    let hi = s + lo;
    control.t_lo = lo - (hi - s);
    control.t_hi = hi;
    dt_log[control.batch_step] = dt;
    control.batch_step += 1u;
    control.step += 1u;
}

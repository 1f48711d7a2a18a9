// Density and momentum rates of every fluid particle for the method METHOD (METHOD_SPH,
// METHOD_MLS_CORR or METHOD_MLS), as src/fluid/forces.rs, plus gravity, Lennard-Jones walls and
// the density diffusion (every method, where params.diffusion != DIFFUSION_NONE), and the maxima
// the CFL step needs (workgroup reduction, then one atomicMax on the f32 bits per workgroup).
// Threads run over the particles in cell order; results go to the original index.

// Host side: src/gpu/pipelines/forces.rs, `ForcesBuffers` (one field per binding, in order;
// binding 0, `params`, is declared in common.wgsl).
@group(0) @binding(1) var<storage, read> control: Control;
@group(0) @binding(2) var<storage, read> cell_start: array<u32>;
@group(0) @binding(3) var<storage, read> sorted: array<Sorted>;
@group(0) @binding(4) var<storage, read> sorted_id: array<u32>;
@group(0) @binding(5) var<storage, read_write> derivs: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> red: array<atomic<u32>, RED_SLOTS>;
@group(0) @binding(7) var<storage, read_write> flags: array<atomic<u32>, FLAG_SLOTS>;

struct One {
    acc: vec2<f32>,
    drho: f32,
    mu: f32,
    nu: f32,
}

var<workgroup> r_acc: array<u32, WG>;
var<workgroup> r_mu: array<u32, WG>;
var<workgroup> r_nu: array<u32, WG>;
var<workgroup> r_c: array<u32, WG>;
// MLS rows of this workgroup solved by the pseudo-inverse after an LDLᵀ failure.
var<workgroup> wg_fallbacks: atomic<u32>;
// Particles of this workgroup with too few MLS neighbours (plain SPH instead).
var<workgroup> wg_sph: atomic<u32>;

fn sph_particle(ks: u32) -> One {
    var one = One(vec2<f32>(0.0, 0.0), 0.0, 0.0, params.nu);
    let ci = sorted[ks];
    let h = params.h;
    let eta2 = MORRIS_EPS * h * h;
    let r2max = (2.0 * h) * (2.0 * h);
    let fnorm = SIGMA2 / (h * h * h * h);
    let inv_h = 1.0 / h;
    let xi = ci.pos;
    let vi = ci.vel;
    let rhoi = ci.rho;
    let pri = ci.press / (rhoi * rhoi);
    let four_nu = 4.0 * params.nu;
    let side = wall_side(xi);
    for (var img = 0u; img < 4u; img++) {
        let im = image_of(img, side);
        if (im.z == 0) { continue; }
        let cc = cell_coords(mirror(im.xy, xi));
        for (var dy = -1; dy <= 1; dy++) {
            for (var dx = -1; dx <= 1; dx++) {
                let rg = cell_range(cc + vec2<i32>(dx, dy));
                for (var k = rg.x; k < rg.y; k++) {
                    let x = xi - mirror(im.xy, sorted[k].pos);
                    let r2 = x.x * x.x + x.y * x.y;
                    if (!(r2 < r2max)) { continue; }
                    let nb = nb_load(k, im.xy);
                    let f = fnorm * wendland_f(sqrt(r2) * inv_h);
                    let v = vi - nb.vel;
                    let vdx = v.x * x.x + v.y * x.y;
                    let inv_e = 1.0 / (r2 + eta2);
                    let inv_rs = 1.0 / (rhoi + nb.rho);
                    let mu = h * min(vdx, 0.0) * inv_e;
                    let pi_ij = -params.alpha * (ci.sound + nb.sound) * inv_rs * mu;
                    one.mu = max(one.mu, -mu);
                    let mf = nb.mass * f;
                    let pc = -mf * (pri + nb.press / (nb.rho * nb.rho) + pi_ij);
                    let vc = mf * four_nu * inv_rs * r2 * inv_e;
                    one.acc.x += pc * x.x + vc * v.x;
                    one.acc.y += pc * x.y + vc * v.y;
                    one.drho += mf * vdx;
                }
            }
        }
    }
    return one;
}

// The density diffusion of the continuity equation (δ-SPH), as fluid::forces::
// add_density_diffusion: D_i = 2 δ h c₀ Σ_j ψ_ij (−F_ij) V_j over the fluid neighbours j ≠ i
// within 2h (image 0 only: the mirror ghosts take no part, no diffusive flux through a wall),
// ψ_ij = ρ_j − ρ_i (Molteni), minus ρ̄ g (y_i − y_j)/c̄² with the pair means ρ̄, c̄ (Fourtakas,
// params.diffusion == DIFFUSION_FOURTAKAS).
fn density_diffusion(ks: u32) -> f32 {
    let ci = sorted[ks];
    let h = params.h;
    let r2max = (2.0 * h) * (2.0 * h);
    let fnorm = SIGMA2 / (h * h * h * h);
    let inv_h = 1.0 / h;
    let hydro = params.diffusion == DIFFUSION_FOURTAKAS;
    let g = params.gravity;
    let xi = ci.pos;
    let rhoi = ci.rho;
    var sum = 0.0;
    let cc = cell_coords(xi);
    for (var dy = -1; dy <= 1; dy++) {
        for (var dx = -1; dx <= 1; dx++) {
            let rg = cell_range(cc + vec2<i32>(dx, dy));
            for (var k = rg.x; k < rg.y; k++) {
                if (k == ks) { continue; }
                let nb = sorted[k];
                let x = xi - nb.pos;
                let r2 = x.x * x.x + x.y * x.y;
                if (!(r2 < r2max)) { continue; }
                let f = fnorm * wendland_f(sqrt(r2) * inv_h);
                var psi = nb.rho - rhoi;
                if (hydro) {
                    let cm = 0.5 * (ci.sound + nb.sound);
                    psi -= 0.5 * (rhoi + nb.rho) * g * x.y / (cm * cm);
                }
                sum -= psi * f * (nb.mass / nb.rho);
            }
        }
    }
    return 2.0 * params.delta * h * params.c0 * sum;
}

fn raise_singular(ks: u32, r: MlsRows) {
    if (atomicAdd(&flags[FLAG_ERRORS], 1u) == 0u) {
        let ci = sorted[ks];
        atomicStore(&flags[FLAG_CODE], select(ERROR_SINGULAR, ERROR_NONFINITE_MATRIX, r.status == MLS_NONFINITE));
        atomicStore(&flags[FLAG_PARTICLE], sorted_id[ks]);
        atomicStore(&flags[FLAG_STEP], control.step);
        atomicStore(&flags[FLAG_X], bitcast<u32>(ci.pos.x));
        atomicStore(&flags[FLAG_Y], bitcast<u32>(ci.pos.y));
        atomicStore(&flags[FLAG_PIVOT_VALUE], bitcast<u32>(r.pivot_value));
        atomicStore(&flags[FLAG_PIVOT], r.pivot);
        atomicStore(&flags[FLAG_NEIGHBORS], r.in_support);
    }
}

fn mls_particle(ks: u32) -> One {
    var one = One(vec2<f32>(0.0, 0.0), 0.0, 0.0, params.nu);
    let rows = mls_rows(ks);
    // Neighbours collapsed onto the centre (closer than min_mls_offset · h_mls) do not count.
    let sparse = rows.spread < params.min_mls;
    // A singular LDLᵀ of a particle too sparse for the MLS rows anyway is not an error: it
    // takes plain SPH below, as the CPU does. A non-finite matrix always is.
    if (rows.status == MLS_NONFINITE || (rows.status == MLS_SINGULAR && !sparse)) {
        raise_singular(ks, rows);
        return one;
    }
    if (sparse) {
        // A splash or a thin sheet: too few neighbours for a trustworthy quadratic fit.
        atomicAdd(&wg_sph, 1u);
        return sph_particle(ks);
    }
    if (rows.status == MLS_FALLBACK) { atomicAdd(&wg_fallbacks, 1u); }
    let ci = sorted[ks];
    let h = params.h;
    let eta2 = MORRIS_EPS * h * h;
    let r2max = (2.0 * h) * (2.0 * h);
    let inv_hm = 1.0 / params.h_mls;
    let norm = SIGMA2 * (inv_hm * inv_hm);
    let xi = ci.pos;
    let vi = ci.vel;
    let rhoi = ci.rho;
    let pi = ci.press;
    let pri = pi / (rhoi * rhoi);
    var lap = vec2<f32>(0.0, 0.0);
    var grad_p = vec2<f32>(0.0, 0.0);
    var div = 0.0;
    // Σ_j α_ij, the anchor vector of the difference form.
    var anchor = vec2<f32>(0.0, 0.0);
    let side = wall_side(xi);
    for (var img = 0u; img < 4u; img++) {
        let im = image_of(img, side);
        if (im.z == 0) { continue; }
        let cc = cell_coords(mirror(im.xy, xi));
        for (var dy = -1; dy <= 1; dy++) {
            for (var dx = -1; dx <= 1; dx++) {
                let rg = cell_range(cc + vec2<i32>(dx, dy));
                for (var k = rg.x; k < rg.y; k++) {
                    if (img == 0u && k == ks) { continue; }
                    let x = xi - mirror(im.xy, sorted[k].pos);
                    let r2 = x.x * x.x + x.y * x.y;
                    if (!(r2 < r2max)) { continue; }
                    let nb = nb_load(k, im.xy);
                    let a = rows_apply(rows, mls_pw((nb.pos - xi) * inv_hm, nb.mass / nb.rho, norm));
                    let v = vi - nb.vel;
                    let inv_rs = 1.0 / (rhoi + nb.rho);
                    let mu = h * min(v.x * x.x + v.y * x.y, 0.0) * (1.0 / (r2 + eta2));
                    let pi_ij = -params.alpha * (ci.sound + nb.sound) * inv_rs * mu;
                    one.mu = max(one.mu, -mu);
                    lap -= a.z * v;
                    if (METHOD == METHOD_MLS_CORR) {
                        let rj = nb.rho;
                        let pc = -rj * (pri + nb.press / (rj * rj) + pi_ij);
                        one.acc.x += pc * a.x;
                        one.acc.y += pc * a.y;
                        one.drho += rj * (v.x * a.x + v.y * a.y);
                    } else {
                        grad_p += a.xy * nb.press;
                        anchor += a.xy;
                        div -= a.x * v.x + a.y * v.y;
                    }
                }
            }
        }
    }
    if (METHOD == METHOD_MLS_CORR) {
        one.nu = params.nu;
        one.acc += params.nu * lap;
    } else {
        // (∇P)_i = Σ α_ij P_j − (1 − 2θ) P_i Σ α_ij: difference form inside, sum form on the
        // free surface (θ from the indicator h |Σ α_ij|).
        let s = h * length(anchor);
        let theta = clamp((s - params.surface_lo) / (params.surface_hi - params.surface_lo), 0.0, 1.0);
        grad_p -= (1.0 - 2.0 * theta) * pi * anchor;
        var nu = params.nu;
        if (div < 0.0) { nu = params.nu + params.mls_visc * params.alpha * params.c0 * h; }
        one.nu = nu;
        one.acc += -grad_p / rhoi + nu * lap;
        one.drho = -rhoi * div;
    }
    return one;
}

@compute @workgroup_size(WG)
fn forces(
    @builtin(global_invocation_id) gid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_id) lid: vec3<u32>,
) {
    let ks = thread_index(gid, nwg);
    if (lid.x == 0u) {
        atomicStore(&wg_fallbacks, 0u);
        atomicStore(&wg_sph, 0u);
    }
    workgroupBarrier();
    var a_abs = 0.0;
    var mu = 0.0;
    var nu = 0.0;
    var c = 0.0;
    if (control.idle == 0u && ks < params.n_fluid) {
        var one: One;
        if (METHOD == METHOD_SPH) { one = sph_particle(ks); } else { one = mls_particle(ks); }
        if (params.diffusion != DIFFUSION_NONE) { one.drho += density_diffusion(ks); }
        let ci = sorted[ks];
        one.acc.y -= params.gravity;
        one.acc += lennard_jones(ci.pos);
        derivs[sorted_id[ks]] = vec4<f32>(one.acc, one.drho, 0.0);
        a_abs = sqrt(one.acc.x * one.acc.x + one.acc.y * one.acc.y);
        mu = one.mu;
        nu = one.nu;
        c = ci.sound;
    }
    r_acc[lid.x] = max_bits(a_abs);
    r_mu[lid.x] = max_bits(mu);
    r_nu[lid.x] = max_bits(nu);
    r_c[lid.x] = max_bits(c);
    workgroupBarrier();
    for (var s = WG / 2u; s > 0u; s = s / 2u) {
        if (lid.x < s) {
            r_acc[lid.x] = max(r_acc[lid.x], r_acc[lid.x + s]);
            r_mu[lid.x] = max(r_mu[lid.x], r_mu[lid.x + s]);
            r_nu[lid.x] = max(r_nu[lid.x], r_nu[lid.x + s]);
            r_c[lid.x] = max(r_c[lid.x], r_c[lid.x + s]);
        }
        workgroupBarrier();
    }
    if (lid.x == 0u) {
        atomicMax(&red[RED_ACC], r_acc[0]);
        atomicMax(&red[RED_MU], r_mu[0]);
        atomicMax(&red[RED_NU], r_nu[0]);
        atomicMax(&red[RED_SOUND], r_c[0]);
        let fb = atomicLoad(&wg_fallbacks);
        if (fb != 0u) { atomicAdd(&flags[FLAG_FALLBACKS], fb); }
        let ns = atomicLoad(&wg_sph);
        if (ns != 0u) { atomicAdd(&flags[FLAG_SPH], ns); }
    }
}

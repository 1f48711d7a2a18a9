// Test probes (not used by the time loop): the neighbour list of every fluid particle as the
// pair loops see it, and the MLS stencil applied to the velocity components.

// Host side: src/gpu/pipelines/probe.rs, `ProbeBuffers` (one field per binding, in order;
// binding 0, `params`, is declared in common.wgsl).
@group(0) @binding(1) var<storage, read> control: Control;
@group(0) @binding(2) var<storage, read> cell_start: array<u32>;
@group(0) @binding(3) var<storage, read> sorted: array<Sorted>;
@group(0) @binding(4) var<storage, read> sorted_id: array<u32>;
@group(0) @binding(5) var<storage, read_write> out_count: array<u32>;
// Entry c of particle i at i * PROBE_MAX_NB + c: neighbour id | image << PROBE_IMAGE_SHIFT.
@group(0) @binding(6) var<storage, read_write> out_list: array<u32>;
// Per particle: (∂x u, ∂y u, ∇²u, status) and (∂x v, ∂y v, ∇²v, in_support) of vel = (u, v).
@group(0) @binding(7) var<storage, read_write> out_mls: array<vec4<f32>>;

@compute @workgroup_size(WG)
fn neighbors(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let ks = thread_index(gid, nwg);
    if (ks >= params.n_fluid) { return; }
    let id = sorted_id[ks];
    let xi = sorted[ks].pos;
    let r2max = (2.0 * params.h) * (2.0 * params.h);
    var n = 0u;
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
                    if (!(x.x * x.x + x.y * x.y < r2max)) { continue; }
                    let nb = nb_load(k, im.xy);
                    if (n < PROBE_MAX_NB) { out_list[id * PROBE_MAX_NB + n] = sorted_id[k] | (img << PROBE_IMAGE_SHIFT); }
                    n += 1u;
                }
            }
        }
    }
    out_count[id] = n;
}

@compute @workgroup_size(WG)
fn stencils(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let ks = thread_index(gid, nwg);
    if (ks >= params.n_fluid) { return; }
    let id = sorted_id[ks];
    let rows = mls_rows(ks);
    let xi = sorted[ks].pos;
    let vi = sorted[ks].vel;
    let inv_hm = 1.0 / params.h_mls;
    let norm = SIGMA2 * (inv_hm * inv_hm);
    let r2max = (2.0 * params.h) * (2.0 * params.h);
    var du = vec3<f32>(0.0, 0.0, 0.0);
    var dv = vec3<f32>(0.0, 0.0, 0.0);
    if (rows.status < MLS_SINGULAR) {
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
                        if (!(x.x * x.x + x.y * x.y < r2max)) { continue; }
                        let nb = nb_load(k, im.xy);
                        let a = rows_apply(rows, mls_pw((nb.pos - xi) * inv_hm, nb.mass / nb.rho, norm));
                        let u = nb.vel - vi;
                        du += a * u.x;
                        dv += a * u.y;
                    }
                }
            }
        }
    }
    out_mls[2u * id] = vec4<f32>(du, f32(rows.status));
    out_mls[2u * id + 1u] = vec4<f32>(dv, f32(rows.in_support));
}

// Neighbour search, part 3: every fluid particle goes to its slot in cell order, with its
// pressure and sound speed (the per-particle quantities the pair loops read).

// Host side: src/gpu/pipelines/cells.rs, `ScatterBuffers` (one field per binding, in order;
// binding 0, `params`, is declared in common.wgsl).
@group(0) @binding(1) var<storage, read> control: Control;
@group(0) @binding(2) var<storage, read> parts: array<Particle>;
@group(0) @binding(3) var<storage, read> cell_start: array<u32>;
@group(0) @binding(4) var<storage, read> pcell: array<u32>;
@group(0) @binding(5) var<storage, read> prank: array<u32>;
@group(0) @binding(6) var<storage, read_write> sorted: array<Sorted>;
@group(0) @binding(7) var<storage, read_write> sorted_id: array<u32>;

@compute @workgroup_size(WG)
fn scatter(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = thread_index(gid, nwg);
    if (control.idle != 0u || i >= params.n_fluid) { return; }
    let p = parts[i];
    let k = cell_start[pcell[i]] + prank[i];
    sorted[k] = Sorted(p.pos, p.vel, p.rho, p.mass, tait_pressure(p.rho), tait_sound(p.rho));
    sorted_id[k] = i;
}

// Deterministic order: the atomic ranks of `count` depend on thread timing, so each cell's slice
// is sorted by particle id (insertion sort; a cell holds about ten particles). Pair sums then run
// in the same order on every run.
@compute @workgroup_size(WG)
fn sort_cells(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let c = thread_index(gid, nwg);
    if (control.idle != 0u || c >= params.n_cells) { return; }
    let start = cell_start[c];
    let end = cell_start[c + 1u];
    for (var k = start + 1u; k < end; k++) {
        let id = sorted_id[k];
        let rec = sorted[k];
        var m = k;
        loop {
            if (m <= start) { break; }
            let prev = sorted_id[m - 1u];
            if (prev <= id) { break; }
            sorted_id[m] = prev;
            sorted[m] = sorted[m - 1u];
            m -= 1u;
        }
        sorted_id[m] = id;
        sorted[m] = rec;
    }
}

// Neighbour search, part 1: the cell of every fluid particle and the particle count per cell
// (atomic; the return value is the particle's rank inside its cell).

// Host side: src/gpu/pipelines/cells.rs, `CountBuffers` (one field per binding, in order;
// binding 0, `params`, is declared in common.wgsl).
@group(0) @binding(1) var<storage, read> control: Control;
@group(0) @binding(2) var<storage, read> parts: array<Particle>;
@group(0) @binding(3) var<storage, read_write> cell_count: array<atomic<u32>>;
@group(0) @binding(4) var<storage, read_write> pcell: array<u32>;
@group(0) @binding(5) var<storage, read_write> prank: array<u32>;

@compute @workgroup_size(WG)
fn clear(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let c = thread_index(gid, nwg);
    if (control.idle != 0u || c > params.n_cells) { return; }
    atomicStore(&cell_count[c], 0u);
}

@compute @workgroup_size(WG)
fn count(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = thread_index(gid, nwg);
    if (control.idle != 0u || i >= params.n_fluid) { return; }
    let c = cell_id(cell_coords(parts[i].pos));
    pcell[i] = c;
    prank[i] = atomicAdd(&cell_count[c], 1u);
}

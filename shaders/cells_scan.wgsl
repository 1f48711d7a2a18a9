// Neighbour search, part 2: exclusive prefix sum of the cell counts (cell starts), one level of
// a multi-level block scan per dispatch. Standalone (no common prelude).

struct ScanLevel {
    len: u32,
    pad0: u32,
    pad1: u32,
    pad2: u32,
}

// Host side: src/gpu/pipelines/cells.rs, `ScanBuffers` (one field per binding, in this order).
@group(0) @binding(0) var<uniform> level: ScanLevel;
@group(0) @binding(1) var<storage, read_write> data: array<u32>;
@group(0) @binding(2) var<storage, read_write> sums: array<u32>;

var<workgroup> tmp: array<u32, WG>;

@compute @workgroup_size(WG)
fn scan_block(
    @builtin(local_invocation_id) lid: vec3<u32>,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let block = wid.x + wid.y * nwg.x;
    let i = block * WG + lid.x;
    var v = 0u;
    if (i < level.len) { v = data[i]; }
    tmp[lid.x] = v;
    workgroupBarrier();
    for (var off = 1u; off < WG; off = off * 2u) {
        var t = 0u;
        if (lid.x >= off) { t = tmp[lid.x - off]; }
        workgroupBarrier();
        tmp[lid.x] = tmp[lid.x] + t;
        workgroupBarrier();
    }
    if (i < level.len) { data[i] = tmp[lid.x] - v; }
    if (lid.x == WG - 1u) { sums[block] = tmp[WG - 1u]; }
}

@compute @workgroup_size(WG)
fn scan_add(
    @builtin(local_invocation_id) lid: vec3<u32>,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let block = wid.x + wid.y * nwg.x;
    let i = block * WG + lid.x;
    if (i < level.len) { data[i] = data[i] + sums[block]; }
}

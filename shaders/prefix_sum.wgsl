// Exclusive prefix sum, one level of a multi-pass scan: scan_blocks scans each block of 256 in
// place and writes the block's total; add_offsets adds the scanned totals back.
// keep in sync with src/cpu/prefix_sum.rs

struct ScanInfo {
    len: u32,
    pad0: u32,
    pad1: u32,
    pad2: u32,
}

@group(0) @binding(1) var<uniform> info: ScanInfo;
@group(0) @binding(2) var<storage, read_write> data: array<u32>;
@group(0) @binding(3) var<storage, read_write> sums: array<u32>;

const BLOCK: u32 = 256u;
var<workgroup> tile: array<u32, 256>;

// One invocation per element; one workgroup per block.
@compute @workgroup_size(256)
fn scan_blocks(@builtin(local_invocation_id) lid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>,
               @builtin(num_workgroups) groups: vec3<u32>) {
    let block = wid.x + wid.y * groups.x;
    let i = block * BLOCK + lid.x;
    var v = 0u;
    if (i < info.len) {
        v = data[i];
    }
    tile[lid.x] = v;
    workgroupBarrier();
    for (var offset = 1u; offset < BLOCK; offset = offset * 2u) {
        var t = 0u;
        if (lid.x >= offset) {
            t = tile[lid.x - offset];
        }
        workgroupBarrier();
        tile[lid.x] = tile[lid.x] + t;
        workgroupBarrier();
    }
    if (i < info.len) {
        data[i] = tile[lid.x] - v;
    }
    if (lid.x == BLOCK - 1u) {
        sums[block] = tile[lid.x];
    }
}

// One invocation per element: adds the exclusive scan of the block totals.
@compute @workgroup_size(256)
fn add_offsets(@builtin(local_invocation_id) lid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>,
               @builtin(num_workgroups) groups: vec3<u32>) {
    let block = wid.x + wid.y * groups.x;
    let i = block * BLOCK + lid.x;
    if (i < info.len) {
        data[i] = data[i] + sums[block];
    }
}

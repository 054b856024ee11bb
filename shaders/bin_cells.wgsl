// Cell-list binning by counting sort: count (one invocation per particle), [prefix_sum], scatter
// (one per particle), sort_cells (one per cell: its slice in increasing particle order, so the
// result does not depend on the order the atomics ran in).
// keep in sync with src/cpu/bin_cells.rs

@group(0) @binding(1) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> cell_of: array<u32>;
@group(0) @binding(3) var<storage, read_write> cell_count: array<atomic<u32>>;
@group(0) @binding(4) var<storage, read> cell_start: array<u32>;
@group(0) @binding(5) var<storage, read_write> cell_particles: array<u32>;

@compute @workgroup_size(64)
fn count(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = flat_index(gid, groups);
    if (i >= params.n) {
        return;
    }
    let c = cell_index(pos[i].xyz, pos[i].w);
    cell_of[i] = c;
    atomicAdd(&cell_count[c], 1u);
}

// cell_count must be zero again (it is the cursor here).
@compute @workgroup_size(64)
fn scatter(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = flat_index(gid, groups);
    if (i >= params.n) {
        return;
    }
    let c = cell_of[i];
    let slot = cell_start[c] + atomicAdd(&cell_count[c], 1u);
    cell_particles[slot] = i;
}

@compute @workgroup_size(64)
fn sort_cells(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let c = flat_index(gid, groups);
    if (c >= params.n_cells) {
        return;
    }
    let a = cell_start[c];
    let b = cell_start[c + 1u];
    for (var k = a + 1u; k < b; k++) {
        let v = cell_particles[k];
        var m = k;
        while (m > a && cell_particles[m - 1u] > v) {
            cell_particles[m] = cell_particles[m - 1u];
            m = m - 1u;
        }
        cell_particles[m] = v;
    }
}

// Particles moved into cell order at a list build, after bin_cells: slot k takes the particle of
// old slot cell_particles[k]. One array at a time goes through a scratch buffer (gather: vec4 per
// particle; gather_u32: u32 per particle) and is copied back (the wall slots follow in walls'
// carry); invert (one invocation per slot) writes slot_of, the slot of each input index,
// which the reductions walk (src/order.rs).
// keep in sync with src/cpu/reorder.rs

@group(0) @binding(1) var<storage, read> cell_particles: array<u32>;
@group(0) @binding(2) var<storage, read> source: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> destination: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> source_u32: array<u32>;
@group(0) @binding(5) var<storage, read_write> destination_u32: array<u32>;

@compute @workgroup_size(64)
fn gather(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let k = flat_index(gid, groups);
    if (k >= params.n) {
        return;
    }
    destination[k] = source[cell_particles[k]];
}

@compute @workgroup_size(64)
fn gather_u32(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let k = flat_index(gid, groups);
    if (k >= params.n) {
        return;
    }
    destination_u32[k] = source_u32[cell_particles[k]];
}

// source_u32: the input index per slot; destination_u32: slot_of.
@compute @workgroup_size(64)
fn invert(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let k = flat_index(gid, groups);
    if (k >= params.n) {
        return;
    }
    destination_u32[source_u32[k]] = k;
}

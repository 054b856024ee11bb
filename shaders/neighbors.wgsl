// Verlet list with a skin, full CSR (each pair in both rows): count_neighbors (one invocation per
// particle), [prefix_sum], fill_neighbors (one per particle: partners in stencil order, sorted,
// springs carried over from the old list by matching partners), and max_displacement (one per
// particle) for the rebuild decision.
// keep in sync with src/cpu/neighbors.rs

@group(0) @binding(1) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> cell_start: array<u32>;
@group(0) @binding(3) var<storage, read> cell_particles: array<u32>;
@group(0) @binding(4) var<storage, read_write> row_start: array<u32>;
@group(0) @binding(5) var<storage, read_write> partner: array<u32>;
@group(0) @binding(6) var<storage, read_write> spring: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read> old_row_start: array<u32>;
@group(0) @binding(8) var<storage, read> old_partner: array<u32>;
@group(0) @binding(9) var<storage, read> old_spring: array<vec4<f32>>;
@group(0) @binding(10) var<storage, read> pos_ref: array<vec4<f32>>;
@group(0) @binding(11) var<storage, read_write> flags: array<atomic<u32>>;

// Partners of particle i in its stencil; written from `first` on when `write`. Returns the count.
fn visit_stencil(i: u32, write: bool, first: u32) -> u32 {
    let xi = pos[i];
    let c = cell_coords(xi.xyz);
    var found = 0u;
    for (var kz = 0u; kz < stencil_count(2u); kz++) {
        let cz = stencil_cell(2u, c.z, kz);
        if (cz < 0) {
            continue;
        }
        for (var ky = 0u; ky < stencil_count(1u); ky++) {
            let cy = stencil_cell(1u, c.y, ky);
            if (cy < 0) {
                continue;
            }
            for (var kx = 0u; kx < stencil_count(0u); kx++) {
                let cx = stencil_cell(0u, c.x, kx);
                if (cx < 0) {
                    continue;
                }
                let cell = cell_linear(vec3<u32>(u32(cx), u32(cy), u32(cz)));
                for (var s = cell_start[cell]; s < cell_start[cell + 1u]; s++) {
                    let j = cell_particles[s];
                    if (j == i) {
                        continue;
                    }
                    let xj = pos[j];
                    let d = minimum_image(xj.xyz - xi.xyz);
                    let cut = xi.w + xj.w + params.skin;
                    if (dot(d, d) < cut * cut) {
                        if (write) {
                            partner[first + found] = j;
                        }
                        found = found + 1u;
                    }
                }
            }
        }
    }
    return found;
}

@compute @workgroup_size(64)
fn count_neighbors(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = flat_index(gid, groups);
    if (i >= params.n) {
        return;
    }
    row_start[i] = visit_stencil(i, false, 0u);
}

// ξ_t of slot (i, j) in the old list, zero when absent (binary search of the sorted old row).
fn old_spring_of(i: u32, j: u32) -> vec4<f32> {
    var a = old_row_start[i];
    var b = old_row_start[i + 1u];
    while (a < b) {
        let m = (a + b) / 2u;
        let v = old_partner[m];
        if (v == j) {
            return old_spring[m];
        }
        if (v < j) {
            a = m + 1u;
        } else {
            b = m;
        }
    }
    return vec4<f32>(0.0);
}

@compute @workgroup_size(64)
fn fill_neighbors(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = flat_index(gid, groups);
    if (i >= params.n) {
        return;
    }
    let a = row_start[i];
    let b = a + visit_stencil(i, true, a);
    for (var k = a + 1u; k < b; k++) {
        let v = partner[k];
        var m = k;
        while (m > a && partner[m - 1u] > v) {
            partner[m] = partner[m - 1u];
            m = m - 1u;
        }
        partner[m] = v;
    }
    if (FRICTION) {
        for (var k = a; k < b; k++) {
            spring[k] = old_spring_of(i, partner[k]);
        }
    }
}

// flags[0] = max over particles of |x − x_build| (a non-negative f32 as bits: atomicMax orders it).
@compute @workgroup_size(64)
fn max_displacement(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = flat_index(gid, groups);
    if (i >= params.n) {
        return;
    }
    let d = length(minimum_image(pos[i].xyz - pos_ref[i].xyz));
    atomicMax(&flags[0], bitcast<u32>(d));
}

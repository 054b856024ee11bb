// Verlet list with a skin in CSR form, of particles stored in cell order (reorder has moved them:
// cell c holds slots cell_start[c] .. cell_start[c + 1], and slot k held cell_particles[k]
// before), each pair found once by a half search (the own level's higher slots and every finer
// level). The list is full (each pair in both rows: contact dynamics) or, with HALF (MD), half:
// a pair only in the row of the particle of lower input index, so that it is evaluated and
// stored once whatever the order:
// count_neighbors (one invocation per particle: counts into the rows' cursors), [cursors copied
// to row_start, prefix_sum, cursors cleared], fill_neighbors (one per particle: each pair written
// through atomic cursors, in no fixed order), sort_rows (one per particle: its row sorted by the
// partners' input index, by insertion or, past 32 entries, heap sort; a pass of its own, since
// sorting in fill_neighbors left long rows partly unsorted on lavapipe), carry_springs (the
// springs carried over from the old list, the list before the move, by matching input indices),
// and max_displacement (one per particle) for the rebuild decision.
// With HALF, the lower rows: for each particle the particles whose rows hold it, which the
// forces' lower pass walks. count_lower and fill_lower build them as rows of the list bound as
// row_start and partner from the list bound as old_* (the engine binds the two lists swapped),
// through the cursors as above; sort_rows then orders them by input index, and resolve_lower
// turns each into the slot of its pair. A spring's w holds its row's particle (bits of a u32, with
// BONDS its bond in BOND_BIT),
// for the forces' lower pass.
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
// cursor[i]: row i's count (count_neighbors), then its slots written so far (fill_neighbors);
// cursor[n + i]: the pairs particle i's own search found, written first into its row.
@group(0) @binding(12) var<storage, read_write> cursor: array<atomic<u32>>;
// The input index per slot, now and before the move (src/order.rs).
@group(0) @binding(13) var<storage, read> index: array<u32>;
@group(0) @binding(14) var<storage, read> old_index: array<u32>;

// The partners of particle i in its candidate cells of its own level (higher slots only) and of
// every finer level (within r_i + R_l + skin), each counted (!write) or written (write) into both
// rows, or with HALF the row of the lower input index: i's own block of its row without atomics,
// j's row through j's cursor.
fn visit_candidates(i: u32, write: bool) {
    let xi = pos[i];
    let own = level_of(xi.w);
    var found = 0u;
    var base = 0u;
    if (write) {
        let mine = atomicLoad(&cursor[params.n + i]);
        base = row_start[i] + atomicAdd(&cursor[i], mine);
    }
    for (var l = 0u; l <= own; l++) {
        let level = params.levels[l];
        let h = (xi.w + level.cell_size.w + params.skin) * REACH_MARGIN;
        var rx = axis_range(level, 0u, xi.x, h);
        let ry = axis_range(level, 1u, xi.y, h);
        let rz = axis_range(level, 2u, xi.z, h);
        // Lees–Edwards (src/neighbor/mod.rs, for_each_run_within): a row across the y boundary
        // is searched about x ∓ δ; rows that reach the whole y axis search whole rows.
        let shift = params.shear_offset;
        let sheared = shift != 0.0 && ry.y < i32(level.dims.y);
        if (shift != 0.0 && !sheared) {
            rx = vec2<i32>(0, i32(level.dims.x));
        }
        for (var kz = rz.x; kz < rz.x + rz.y; kz++) {
            let cz = wrap_cell(kz, level.dims.z);
            for (var ky = ry.x; ky < ry.x + ry.y; ky++) {
                let cy = wrap_cell(ky, level.dims.y);
                var row = rx;
                let across = select(0, select(1, -1, ky < 0), ky < 0 || ky >= i32(level.dims.y));
                if (sheared && across != 0) {
                    row = axis_range(level, 0u, xi.x - f32(across) * shift, h);
                }
                for (var kx = row.x; kx < row.x + row.y; kx++) {
                    let cx = wrap_cell(kx, level.dims.x);
                    let cell = level.dims.w + cx + level.dims.x * (cy + level.dims.y * cz);
                    for (var j = cell_start[cell]; j < cell_start[cell + 1u]; j++) {
                        if (l == own && j <= i) {
                            continue;
                        }
                        let xj = pos[j];
                        let d = minimum_image(xj.xyz - xi.xyz);
                        let cut = xi.w + xj.w + params.skin;
                        if (dot(d, d) < cut * cut) {
                            let in_i = !HALF || index[i] < index[j];
                            let in_j = !HALF || !in_i;
                            if (write) {
                                if (in_i) {
                                    partner[base + found] = j;
                                }
                                if (in_j) {
                                    partner[row_start[j] + atomicAdd(&cursor[j], 1u)] = i;
                                }
                            } else if (in_j) {
                                atomicAdd(&cursor[j], 1u);
                            }
                            if (in_i) {
                                found++;
                            }
                        }
                    }
                }
            }
        }
    }
    if (!write) {
        atomicAdd(&cursor[i], found);
        atomicStore(&cursor[params.n + i], found);
    }
}

@compute @workgroup_size(64)
fn count_neighbors(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = flat_index(gid, groups);
    if (i >= params.n) {
        return;
    }
    visit_candidates(i, false);
}

// The slot of pair (i, j) in the old list, or NONE: the old row of i's old slot, searched for
// j's input index (binary search: old rows are sorted by their partners' input index).
const NONE: u32 = 0xffffffffu;
fn old_slot_of(i: u32, j: u32) -> u32 {
    let was = cell_particles[i];
    let key = index[j];
    var a = old_row_start[was];
    var b = old_row_start[was + 1u];
    while (a < b) {
        let m = (a + b) / 2u;
        let v = old_index[old_partner[m]];
        if (v == key) {
            return m;
        }
        if (v < key) {
            a = m + 1u;
        } else {
            b = m;
        }
    }
    return NONE;
}

@compute @workgroup_size(64)
fn fill_neighbors(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = flat_index(gid, groups);
    if (i >= params.n) {
        return;
    }
    visit_candidates(i, true);
}

// Heap sort of partner[a .. a + len): O(len log len) for the long rows of large grains in a wide
// grading (insertion sort is quadratic there).
fn sift_down(a: u32, start: u32, end: u32) {
    var root = start;
    loop {
        let child = 2u * root + 1u;
        if (child >= end) {
            break;
        }
        var top = root;
        if (index[partner[a + top]] < index[partner[a + child]]) {
            top = child;
        }
        if (child + 1u < end && index[partner[a + top]] < index[partner[a + child + 1u]]) {
            top = child + 1u;
        }
        if (top == root) {
            break;
        }
        let t = partner[a + root];
        partner[a + root] = partner[a + top];
        partner[a + top] = t;
        root = top;
    }
}

fn heap_sort(a: u32, len: u32) {
    for (var start = len / 2u; start > 0u; start--) {
        sift_down(a, start - 1u, len);
    }
    for (var end = len - 1u; end > 0u; end--) {
        let t = partner[a];
        partner[a] = partner[a + end];
        partner[a + end] = t;
        sift_down(a, 0u, end);
    }
}

@compute @workgroup_size(64)
fn sort_rows(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = flat_index(gid, groups);
    if (i >= params.n) {
        return;
    }
    let a = row_start[i];
    let b = row_start[i + 1u];
    if (b - a > 32u) {
        heap_sort(a, b - a);
    } else {
        for (var k = a + 1u; k < b; k++) {
            let v = partner[k];
            let key = index[v];
            var m = k;
            while (m > a && index[partner[m - 1u]] > key) {
                partner[m] = partner[m - 1u];
                m = m - 1u;
            }
            partner[m] = v;
        }
    }
}

@compute @workgroup_size(64)
fn carry_springs(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = flat_index(gid, groups);
    if (i >= params.n) {
        return;
    }
    for (var k = row_start[i]; k < row_start[i + 1u]; k++) {
        let h = history_slot(k);
        let m = old_slot_of(i, partner[k]);
        var carried = vec4<f32>(0.0);
        var rolled = vec4<f32>(0.0);
        if (m != NONE) {
            carried = old_spring[history_slot(m)];
            if (ROLLING) {
                rolled = old_spring[history_slot(m) + 1u];
            }
        }
        // The row's particle, and the carried bond.
        spring[h] = vec4<f32>(carried.xyz, bitcast<f32>(i | (bitcast<u32>(carried.w) & select(0u, BOND_BIT, BONDS))));
        if (ROLLING) {
            spring[h + 1u] = rolled;
        }
    }
}

@compute @workgroup_size(64)
fn count_lower(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = flat_index(gid, groups);
    if (i >= params.n) {
        return;
    }
    for (var k = old_row_start[i]; k < old_row_start[i + 1u]; k++) {
        atomicAdd(&cursor[old_partner[k]], 1u);
    }
}

@compute @workgroup_size(64)
fn fill_lower(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = flat_index(gid, groups);
    if (i >= params.n) {
        return;
    }
    for (var k = old_row_start[i]; k < old_row_start[i + 1u]; k++) {
        let j = old_partner[k];
        partner[row_start[j] + atomicAdd(&cursor[j], 1u)] = i;
    }
}

@compute @workgroup_size(64)
fn resolve_lower(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = flat_index(gid, groups);
    if (i >= params.n) {
        return;
    }
    let key = index[i];
    for (var k = row_start[i]; k < row_start[i + 1u]; k++) {
        // Row o of the half list holds i: bisection by input index.
        let o = partner[k];
        var a = old_row_start[o];
        var b = old_row_start[o + 1u];
        while (b - a > 1u) {
            let m = (a + b) / 2u;
            if (index[old_partner[m]] <= key) {
                a = m;
            } else {
                b = m;
            }
        }
        partner[k] = a;
    }
}

// flags[0] = max over particles of |x − x_build| (a non-negative f32 as bits, so that u32 order is
// f32 order and a NaN wins): the workgroup's largest first, then one atomic per workgroup. The MD
// step takes it in integrate; contact dynamics, which moves the grains in its own stages, here.
@compute @workgroup_size(64)
fn max_displacement(
    @builtin(global_invocation_id) gid: vec3<u32>,
    @builtin(num_workgroups) groups: vec3<u32>,
    @builtin(local_invocation_index) l: u32,
) {
    let i = flat_index(gid, groups);
    var d = 0u;
    if (i < params.n) {
        d = displacement_bits(pos[i].xyz, pos_ref[i].xyz);
    }
    let m = workgroup_largest(l, d);
    if (l == 0u) {
        atomicMax(&flags[0], m);
    }
}

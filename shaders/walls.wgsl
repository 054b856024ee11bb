// Particle–wall contact forces: one invocation per particle visits the walls it can reach (an
// infinite-mass partner at its imposed velocity) and adds to the particle's force and torque,
// after the lower pairs of the half list (HALF: the pass over the particles the pairs would
// need of their own, shared/lower_pairs.wgsl).
// Its slots are a short list, one per wall in reach (src/boundary/wall_slots.rs).
// keep in sync with src/cpu/walls.rs

@group(0) @binding(1) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> vel: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> omega: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> material: array<u32>;
@group(0) @binding(5) var<storage, read> pairs: array<PairParams>;
@group(0) @binding(6) var<storage, read> walls: array<Wall>;
@group(0) @binding(7) var<storage, read_write> wall_spring: array<vec4<f32>>;
@group(0) @binding(8) var<storage, read_write> wall_force: array<vec4<f32>>;  // xyz, f_n
@group(0) @binding(9) var<storage, read_write> force: array<vec4<f32>>;
@group(0) @binding(10) var<storage, read_write> torque: array<vec4<f32>>;
@group(0) @binding(11) var<storage, read> pos_lo: array<vec4<f32>>;      // pos + pos_lo: compensated
@group(0) @binding(12) var<storage, read> vel_half: array<vec4<f32>>;    // U(t − δt/2): moved the positions
@group(0) @binding(13) var<storage, read> omega_half: array<vec4<f32>>;
@group(0) @binding(14) var<storage, read_write> wall_reach: array<u32>;   // bit w: wall w in reach
@group(0) @binding(15) var<storage, read_write> wall_start: array<u32>;   // n + 1: the slots' rows
@group(0) @binding(16) var<storage, read> old_wall_reach: array<u32>;     // the last build's, by old slot
@group(0) @binding(17) var<storage, read> old_wall_start: array<u32>;
@group(0) @binding(18) var<storage, read> cell_particles: array<u32>;    // slot k was old slot cell_particles[k]
@group(0) @binding(19) var<storage, read> lower_start: array<u32>;       // the half list's lower pairs
@group(0) @binding(20) var<storage, read> lower: array<u32>;             // (shared/lower_pairs.wgsl)
@group(0) @binding(21) var<storage, read> slot_force: array<vec4<f32>>;
@group(0) @binding(22) var<storage, read> spring: array<vec4<f32>>;

// Signed distance of particle i's centre from the wall's plane at params.time, positive inside
// (compensated positions; `Wall::distance` on the CPU).
fn wall_distance(i: u32, wall: Wall) -> f32 {
    let point = wall.point.xyz + wall.velocity.xyz * params.time;
    return dot(pos[i].xyz - point, wall.normal.xyz) + dot(pos_lo[i].xyz, wall.normal.xyz);
}

// At a list build, after the move into cell order: the walls each particle can reach before the
// next one, those within r + skin of it now (the rebuild criterion keeps a particle and a wall
// plane from closing more than skin/2 between builds), and their count, which prefix_sum turns
// into the slots' row starts.
@compute @workgroup_size(64)
fn reach(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = flat_index(gid, groups);
    if (i >= params.n) {
        return;
    }
    var bits = 0u;
    for (var w = 0u; w < min(params.n_walls, 32u); w++) {
        if (wall_distance(i, walls[w]) - pos[i].w < params.skin) {
            bits = bits | (1u << w);
        }
    }
    wall_reach[i] = bits;
    wall_start[i] = select(countOneBits(bits), params.n_walls, params.n_walls > 32u);
}

// Then the springs follow their particles into the new slots, through wall_force (scratch until
// the walls stage writes it, in the springs' layout: history_slot), which the host copies to
// wall_spring: zero for a wall that was out of reach.
@compute @workgroup_size(64)
fn carry(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let k = flat_index(gid, groups);
    if (k >= params.n) {
        return;
    }
    let m = cell_particles[k];
    for (var w = 0u; w < params.n_walls; w++) {
        let s = wall_slot_of(wall_start[k], wall_reach[k], w);
        if (s < 0) {
            continue;
        }
        let o = wall_slot_of(old_wall_start[m], old_wall_reach[m], w);
        let h = history_slot(u32(s));
        let g = history_slot(u32(max(o, 0)));
        wall_force[h] = select(vec4<f32>(0.0), wall_spring[g], o >= 0);
        if (ROLLING) {
            wall_force[h + 1u] = select(vec4<f32>(0.0), wall_spring[g + 1u], o >= 0);
        }
    }
}

@compute @workgroup_size(64)
fn walls_main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = flat_index(gid, groups);
    if (i >= params.n) {
        return;
    }
    let xi = pos[i];
    let vi = vel[i];
    let wi = omega[i];
    var own = Resultant(force[i].xyz, torque[i].xyz);
    if (HALF) {
        own = add_lower_pairs(i, own);
    }
    var f = own.force;
    var tq = own.torque;
    for (var w = 0u; w < params.n_walls; w++) {
        let slot = wall_slot_of(wall_start[i], wall_reach[i], w);
        if (slot < 0) {
            continue;
        }
        let wall = walls[w];
        let overlap = xi.w - wall_distance(i, wall);
        let h = history_slot(u32(slot));
        if (overlap <= 0.0) {
            wall_force[slot] = vec4<f32>(0.0);
            if (FRICTION) {
                wall_spring[h] = vec4<f32>(0.0);
            }
            if (ROLLING) {
                wall_spring[h + 1u] = vec4<f32>(0.0);
            }
            continue;
        }
        let n = -wall.normal.xyz;
        let a = lever(xi.w, overlap);
        let v_rel = contact_velocity(vi.xyz, wi.xyz, a, wall.velocity.xyz, vec3<f32>(0.0), 0.0, n);
        var s = vec3<f32>(0.0);
        var moved = vec3<f32>(0.0);
        if (FRICTION) {
            s = wall_spring[h].xyz;
            moved = contact_velocity(vel_half[i].xyz, omega_half[i].xyz, a, wall.velocity.xyz, vec3<f32>(0.0), 0.0, n)
                * params.increment;
        }
        let p = pairs[pair_params(material[i], wall.material)];
        let c = contact_force(n, overlap, v_rel, moved, 1.0 / vi.w, xi.w, p, s);
        if (FRICTION) {
            wall_spring[h] = vec4<f32>(c.spring, 0.0);
        }
        wall_force[slot] = vec4<f32>(c.force, c.normal_force);
        f = f + c.force;
        tq = tq + c.moment * a;
        if (ROLLING) {
            // A wall does not turn, and its inertia is infinite.
            let pressing = c.normal_force + select(0.0, p.adhesion, ADHESION);
            let r = rolling_torque(p, overlap, xi.w, n, wall_spring[h + 1u].xyz, omega_half[i].xyz * params.increment, wi.xyz,
                                   inertia_about(wi.w, vi.w, a), pressing);
            wall_spring[h + 1u] = vec4<f32>(r.spring, 0.0);
            tq = tq + r.torque;
        }
    }
    force[i] = vec4<f32>(f, 0.0);
    torque[i] = vec4<f32>(tq, 0.0);
}

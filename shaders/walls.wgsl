// Particle–wall contact forces: one invocation per particle visits the walls it can reach (an
// infinite-mass partner at its imposed velocity) and adds to the particle's force and torque.
// Slot i·W + w; a slot of a wall out of reach stays zero.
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

// Signed distance of particle i's centre from the wall's plane at params.time, positive inside
// (compensated positions; `Wall::distance` on the CPU).
fn wall_distance(i: u32, wall: Wall) -> f32 {
    let point = wall.point.xyz + wall.velocity.xyz * params.time;
    return dot(pos[i].xyz - point, wall.normal.xyz) + dot(pos_lo[i].xyz, wall.normal.xyz);
}

// Wall w is out of i's reach (never when there are more walls than bits).
fn out_of_reach(i: u32, w: u32) -> bool {
    return params.n_walls <= 32u && ((wall_reach[i] >> w) & 1u) == 0u;
}

// At a list build: the walls each particle can reach before the next one, those within r + skin
// of it now (the rebuild criterion keeps a particle and a wall plane from closing more than
// skin/2 between builds). The others' springs are zeroed, and every slot's force, which the move
// into cell order left in the old order: walls_main writes those in reach again.
@compute @workgroup_size(64)
fn reach(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = flat_index(gid, groups);
    if (i >= params.n) {
        return;
    }
    var bits = 0u;
    for (var w = 0u; w < params.n_walls; w++) {
        let slot = i * params.n_walls + w;
        let gap = wall_distance(i, walls[w]) - pos[i].w;
        wall_force[slot] = vec4<f32>(0.0);
        if (gap < params.skin) {
            bits = bits | (1u << min(w, 31u));
        } else if (FRICTION && params.n_walls <= 32u) {
            wall_spring[slot] = vec4<f32>(0.0);
        }
    }
    wall_reach[i] = bits;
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
    var f = force[i].xyz;
    var tq = torque[i].xyz;
    for (var w = 0u; w < params.n_walls; w++) {
        if (out_of_reach(i, w)) {
            continue;
        }
        let slot = i * params.n_walls + w;
        let wall = walls[w];
        let overlap = xi.w - wall_distance(i, wall);
        if (overlap <= 0.0) {
            wall_force[slot] = vec4<f32>(0.0);
            if (FRICTION) {
                wall_spring[slot] = vec4<f32>(0.0);
            }
            continue;
        }
        let n = -wall.normal.xyz;
        let a = lever(xi.w, overlap);
        let v_rel = contact_velocity(vi.xyz, wi.xyz, a, wall.velocity.xyz, vec3<f32>(0.0), 0.0, n);
        var s = vec3<f32>(0.0);
        var moved = vec3<f32>(0.0);
        if (FRICTION) {
            s = wall_spring[slot].xyz;
            moved = contact_velocity(vel_half[i].xyz, omega_half[i].xyz, a, wall.velocity.xyz, vec3<f32>(0.0), 0.0, n)
                * params.increment;
        }
        let c = contact_force(n, overlap, v_rel, moved, 1.0 / vi.w, pairs[pair_params(material[i], wall.material)], s);
        if (FRICTION) {
            wall_spring[slot] = vec4<f32>(c.spring, 0.0);
        }
        wall_force[slot] = vec4<f32>(c.force, c.normal_force);
        f = f + c.force;
        tq = tq + c.moment * a;
    }
    force[i] = vec4<f32>(f, 0.0);
    torque[i] = vec4<f32>(tq, 0.0);
}

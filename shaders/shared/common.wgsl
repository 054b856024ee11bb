// Shared by every kernel: the step parameters, the variant switches, indexing, the domain and grid
// geometry, and the contact law. Kernels are this file followed by the kernel's own source.
// keep in sync with src/gpu/layout.rs (structs), src/boundary/periodic.rs, src/neighbor.rs,
// src/contact/ (contact law)

struct Params {
    lo: vec4<f32>,          // domain corner, m
    length: vec4<f32>,      // domain edge lengths, m
    gravity: vec4<f32>,     // m/s²
    cell_size: vec4<f32>,   // grid cell edges, m
    grid: vec4<u32>,        // cells per axis; w: total
    periodic: vec4<u32>,    // 1 where the axis wraps
    n: u32,                 // particles
    n_walls: u32,
    n_materials: u32,
    n_columns: u32,         // columns of the reduction: 5 + 3 n_walls
    dt: f32,                // s
    lag: f32,               // velocity_half lags the positions by this, s
    time: f32,              // s
    skin: f32,              // m
}

struct Wall {
    point: vec4<f32>,       // at t = 0
    normal: vec4<f32>,      // unit, into the domain
    velocity: vec4<f32>,
    material: u32,
    pad0: u32,
    pad1: u32,
    pad2: u32,
}

struct PairParams {
    normal_stiffness: f32,
    tangential_stiffness: f32,
    friction: f32,
    damping_ratio: f32,
    damping_coefficient: f32,
    tangential_damping_ratio: f32,
    pad0: f32,
    pad1: f32,
}

// Variants: one source, specialised by the scene.
override FRICTION: bool = true;   // tangential springs and rotations
override DIM: u32 = 3u;           // 2: disks in the xy plane (z stays 0)

const WORKGROUP: u32 = 64u;

@group(0) @binding(0) var<uniform> params: Params;

// The flat index of an invocation of a (possibly 2D, for more than 65535 groups) dispatch.
fn flat_index(gid: vec3<u32>, groups: vec3<u32>) -> u32 {
    return gid.x + gid.y * groups.x * WORKGROUP;
}

// Minimum image of a separation along the periodic axes.
fn minimum_image(d: vec3<f32>) -> vec3<f32> {
    var r = d;
    for (var a = 0u; a < DIM; a++) {
        if (params.periodic[a] != 0u) {
            let l = params.length[a];
            r[a] = r[a] - l * round(r[a] / l);
        }
    }
    return r;
}

// Grid cell of a position, clamped to the grid.
fn cell_coords(x: vec3<f32>) -> vec3<u32> {
    var c = vec3<u32>(0u);
    for (var a = 0u; a < DIM; a++) {
        let f = floor((x[a] - params.lo[a]) / params.cell_size[a]);
        c[a] = u32(clamp(f, 0.0, f32(params.grid[a] - 1u)));
    }
    return c;
}

fn cell_linear(c: vec3<u32>) -> u32 {
    return c.x + params.grid.x * (c.y + params.grid.y * c.z);
}

// Cells of the 3^D stencil along axis a: how many, and the k-th (-1: outside a closed axis).
// An axis of at most 3 cells visits all its cells once.
fn stencil_count(a: u32) -> u32 {
    return min(params.grid[a], 3u);
}

fn stencil_cell(a: u32, c: u32, k: u32) -> i32 {
    let n = i32(params.grid[a]);
    if (n <= 3) {
        return i32(k);
    }
    var s = i32(c) + i32(k) - 1;
    if (params.periodic[a] != 0u) {
        s = (s + n) % n;
    } else if (s < 0 || s >= n) {
        return -1;
    }
    return s;
}

// The contact law (seed: linear spring-dashpot and regularized Coulomb), seen from the first grain.
struct ContactForce {
    force: vec3<f32>,        // on the first grain, N
    moment: vec3<f32>,       // n × f; times a grain's radius: its torque
    normal_force: f32,       // f_n, N
    spring: vec3<f32>,       // updated ξ_t
}

fn contact_force(n: vec3<f32>, overlap: f32, v_rel: vec3<f32>, reduced_mass: f32, p: PairParams,
                 spring_in: vec3<f32>) -> ContactForce {
    let rate = dot(v_rel, n);
    let gamma = p.damping_coefficient + 2.0 * p.damping_ratio * sqrt(p.normal_stiffness * reduced_mass);
    let f_n = max(0.0, p.normal_stiffness * overlap + gamma * rate);
    var out: ContactForce;
    out.force = -f_n * n;
    out.moment = vec3<f32>(0.0);
    out.normal_force = f_n;
    out.spring = vec3<f32>(0.0);
    if (!FRICTION || p.friction == 0.0) {
        return out;
    }
    let u_t = v_rel - n * rate;
    let len = length(spring_in);
    let projected = spring_in - n * dot(spring_in, n);
    let projected_len = length(projected);
    var s = projected;
    if (projected_len > 0.0) {
        s = projected * (len / projected_len);
    }
    s = s + u_t * params.dt;
    let gamma_t = p.tangential_damping_ratio * gamma;
    var f_t = -(s * p.tangential_stiffness) - u_t * gamma_t;
    let trial = length(f_t);
    let limit = p.friction * f_n;
    if (trial > limit) {
        if (trial > 0.0) {
            f_t = f_t * (limit / trial);
        }
        if (p.tangential_stiffness > 0.0) {
            s = -(f_t + u_t * gamma_t) * (1.0 / p.tangential_stiffness);
        }
    }
    out.force = out.force + f_t;
    out.moment = cross(n, f_t);
    out.spring = s;
    return out;
}

fn pair_params(a: u32, b: u32) -> u32 {
    return a * params.n_materials + b;
}

// Contact dynamics by a Jacobi projection (seed: "Contact Dynamics Method"; the ω rule is
// derived in src/cpu/cd_jacobi.rs), one invocation per particle in every entry:
// begin (r_m = r + (δt/2) U⁻, U⁻ kept, U_free = U⁻ + δt g, |U⁻| max into flags[1]),
// coordination (z_i), then per iteration solve_contacts (the local solution of every contact of
// the particle's row and of its walls from the previous iterate's velocities, relaxed by ω_α;
// forces read from one buffer, written to the other; with Nesterov's momentum the relaxed
// solution x goes to `previous` and x + β (x − previous) to the other buffer) and gather
// (U = U_free + δt M⁻¹ Σ F; it also counts the iterations since a restart in flags[2]),
// reduce_stats at a convergence check (per block: Σ(|Δf| − resolution)₊, Σ|f|, loaded slots,
// worst relative change), finish (resultant force and torque, f_n per slot, U⁺ into the half-step buffers),
// end (r = r_m + (δt/2) U⁺). With ROLLING a slot (and a wall slot) of every iterate holds two
// vec4 (history_slot): the force, then the rolling torque on the row's particle. With BONDS the
// force's w keeps the list's (its particle, BOND_BIT) in every iterate; form_bonds at the bond
// step (before coordination) and break_bonds after the solve (on the list's buffer, the "out"
// side of the reversed group) decide a pair's bond from its lower-index grain and set both slots.
// keep in sync with src/cpu/cd_jacobi.rs (and src/cd/local.rs, src/cd/network.rs)

struct CdInfo {
    relaxation: f32,        // ≤ 0: ω_α = 1/max(z_i, z_j)
    floor: f32,             // N
    tangential_restitution: f32,
    acceleration: u32,      // 0: none, 1: Nesterov
}

@group(0) @binding(1) var<uniform> cd: CdInfo;
@group(0) @binding(2) var<storage, read_write> pos: array<vec4<f32>>;          // xyz, radius
@group(0) @binding(3) var<storage, read_write> vel: array<vec4<f32>>;          // xyz, 1/m
@group(0) @binding(4) var<storage, read_write> omega: array<vec4<f32>>;        // xyz, 1/I
@group(0) @binding(5) var<storage, read_write> vel_minus: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> omega_minus: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read_write> vel_free: array<vec4<f32>>;
@group(0) @binding(8) var<storage, read_write> omega_free: array<vec4<f32>>;
@group(0) @binding(9) var<storage, read> material: array<u32>;
@group(0) @binding(10) var<storage, read> pairs: array<PairParams>;
@group(0) @binding(11) var<storage, read> row_start: array<u32>;
@group(0) @binding(12) var<storage, read> partner: array<u32>;
@group(0) @binding(13) var<storage, read> force_in: array<vec4<f32>>;        // per slot: on the row's particle
@group(0) @binding(14) var<storage, read_write> force_out: array<vec4<f32>>;
@group(0) @binding(15) var<storage, read> wall_in: array<vec4<f32>>;         // per wall slot i·W + w
@group(0) @binding(16) var<storage, read_write> wall_out: array<vec4<f32>>;
@group(0) @binding(17) var<storage, read> walls: array<Wall>;
@group(0) @binding(18) var<storage, read_write> z: array<u32>;
@group(0) @binding(19) var<storage, read_write> stats: array<vec4<f32>>;
@group(0) @binding(20) var<storage, read_write> partials: array<vec4<f32>>;
@group(0) @binding(21) var<storage, read_write> slot_force: array<vec4<f32>>;  // F on the row's particle, f_n
@group(0) @binding(22) var<storage, read_write> wall_force: array<vec4<f32>>;
@group(0) @binding(23) var<storage, read_write> force: array<vec4<f32>>;
@group(0) @binding(24) var<storage, read_write> torque: array<vec4<f32>>;
@group(0) @binding(25) var<storage, read_write> vel_half: array<vec4<f32>>;
@group(0) @binding(26) var<storage, read_write> omega_half: array<vec4<f32>>;
@group(0) @binding(27) var<storage, read_write> flags: array<atomic<u32>>;
@group(0) @binding(28) var<storage, read_write> previous: array<vec4<f32>>;     // x per slot (momentum only)
@group(0) @binding(29) var<storage, read_write> wall_previous: array<vec4<f32>>;
@group(0) @binding(30) var<storage, read_write> pos_lo: array<vec4<f32>>;       // compensated positions
@group(0) @binding(31) var<storage, read_write> vel_half_lo: array<vec4<f32>>;
// The input index per slot: the statistics are kept in input order (src/order.rs).
@group(0) @binding(32) var<storage, read> index: array<u32>;

// One contact seen from grain i: n from i to j, f the force on j. keep in sync with src/cd/local.rs
struct Contact {
    normal: vec3<f32>,
    gap: f32,
    w_n: f32,
    w_t: f32,
    friction: f32,
    adhesion: f32,          // f_a when touching (gap ≤ 0), else 0
    target_n: f32,
    target_t: vec3<f32>,
    rolling: f32,           // μ_r R*: the rolling torque's limit per newton, m (0: none)
    w_r: f32,               // 1/I_i + 1/I_j (a wall: 1/I_i)
    shear_limit: f32,       // a bond's F_t, capping f_t instead of μ (f_n + f_a) (0: not bonded)
}

// Whether a slot whose force has this w is bonded.
fn bonded(w: f32) -> bool {
    return BONDS && (bitcast<u32>(w) & BOND_BIT) != 0u;
}

// u = (j's contact point velocity) − (i's); a wall has vj = its velocity, no spin.
fn relative(vi: vec3<f32>, spin: vec3<f32>, vj: vec3<f32>, n: vec3<f32>) -> vec3<f32> {
    return vj - vi - cross(spin, n);
}

// The targets of src/cd/local.rs (targets): s_n and the sticking u_t⁺.
fn set_targets(c: ptr<function, Contact>, u: vec3<f32>, e_n: f32) {
    let n = (*c).normal;
    let un = dot(u, n);
    let ut = u - n * un;
    var colliding = true;
    if ((*c).gap > 0.0) {
        colliding = (*c).gap + un * 0.5 * params.dt <= 0.0;
    }
    if (!colliding) {
        (*c).target_n = -2.0 * (*c).gap / params.dt;
    } else if (un < 0.0) {
        (*c).target_n = -e_n * un;
    } else {
        (*c).target_n = 0.0;
    }
    (*c).target_t = ut * (-cd.tangential_restitution);
}

fn rotational(k: u32) -> f32 {
    if (!FRICTION) {
        return 0.0;
    }
    return pos[k].w * pos[k].w * omega[k].w;
}

// The unit normal from i to j (minimum image), and the distance of their centres in w.
fn pair_normal(i: u32, j: u32) -> vec4<f32> {
    let d = minimum_image((pos[j].xyz - pos[i].xyz) + (pos_lo[j].xyz - pos_lo[i].xyz));
    let dist = length(d);
    if (dist > 0.0) {
        return vec4<f32>(d / dist, dist);
    }
    return vec4<f32>(0.0);
}

// The contact of i and j; a bonded one is frozen until its strengths: its adhesion F_n, its
// shear limit F_t, no targets (src/cd/network.rs, pair).
fn pair_contact(i: u32, j: u32, bond: bool) -> Contact {
    let xi = pos[i];
    let xj = pos[j];
    let nd = pair_normal(i, j);
    var c: Contact;
    c.normal = nd.xyz;
    c.gap = nd.w - xi.w - xj.w;
    c.w_n = vel[i].w + vel[j].w;
    c.w_t = c.w_n + (rotational(i) + rotational(j));
    let p = pairs[pair_params(material[i], material[j])];
    c.friction = select(0.0, p.friction, FRICTION);
    c.adhesion = select(0.0, p.adhesion, ADHESION && c.gap <= 0.0);
    c.rolling = select(0.0, p.rolling_friction * reduced_radius(xi.w, xj.w), ROLLING);
    c.w_r = omega[i].w + omega[j].w;
    if (bond) {
        c.adhesion = p.bond_tensile_strength;
        c.shear_limit = p.bond_shear_strength;
        return c;
    }
    let spin = omega_minus[i].xyz * xi.w + omega_minus[j].xyz * xj.w;
    set_targets(&c, relative(vel_minus[i].xyz, spin, vel_minus[j].xyz, c.normal), p.restitution);
    return c;
}

fn wall_contact(i: u32, w: u32) -> Contact {
    let xi = pos[i];
    let wall = walls[w];
    var c: Contact;
    c.normal = -wall.normal.xyz;
    let t = params.time + 0.5 * params.dt;
    c.gap = dot(xi.xyz - (wall.point.xyz + wall.velocity.xyz * t), wall.normal.xyz) + dot(pos_lo[i].xyz, wall.normal.xyz) - xi.w;
    c.w_n = vel[i].w;
    c.w_t = c.w_n + rotational(i);
    let p = pairs[pair_params(material[i], wall.material)];
    c.friction = select(0.0, p.friction, FRICTION);
    c.adhesion = select(0.0, p.adhesion, ADHESION && c.gap <= 0.0);
    c.rolling = select(0.0, p.rolling_friction * xi.w, ROLLING);
    c.w_r = omega[i].w;
    set_targets(&c, relative(vel_minus[i].xyz, omega_minus[i].xyz * xi.w, wall.velocity.xyz, c.normal), p.restitution);
    return c;
}

fn wall_eligible(c: Contact) -> bool {
    return c.gap <= params.skin || c.gap <= -c.target_n * params.dt;
}

// The force axis intersections of src/cd/local.rs (axis_intersections): the force (g_t, g_n)
// that brings contact c, at velocity u while it carries f_old, to its targets.
fn axis_intersections(c: Contact, u: vec3<f32>, f_old: vec3<f32>) -> vec4<f32> {
    let n = c.normal;
    let fn_old = dot(f_old, n);
    let ft_old = f_old - n * fn_old;
    let u_n = dot(u, n);
    let u_t = u - n * u_n;
    let b_n = u_n - params.dt * c.w_n * fn_old;
    let b_t = u_t - ft_old * (params.dt * c.w_t);
    return vec4<f32>((c.target_t - b_t) * (1.0 / (params.dt * c.w_t)), (c.target_n - b_n) / (params.dt * c.w_n));
}

// The local solution of src/cd/local.rs (solve): breaking, rolling or sliding, shifted by f_a;
// a bond shifts by F_n and caps f_t at F_t.
fn local_solve(c: Contact, u: vec3<f32>, f_old: vec3<f32>) -> vec3<f32> {
    let n = c.normal;
    let g = axis_intersections(c, u, f_old);
    let g_n = g.w;
    if (g_n <= -c.adhesion) {
        return select(vec3<f32>(0.0), -c.adhesion * n, c.adhesion > 0.0);
    }
    if (c.friction == 0.0) {
        return n * g_n;
    }
    let g_t = g.xyz;
    let limit = select(c.friction * (g_n + c.adhesion), c.shear_limit, c.shear_limit > 0.0);
    let size = length(g_t);
    var f_t = g_t;
    if (size > limit) {
        f_t = g_t * (limit / size);
    }
    return n * g_n + f_t;
}

// Whether bonded contact c holds (src/cd/local.rs, bond_holds): the force that keeps it frozen
// lies within its strengths.
fn bond_holds(c: Contact, u: vec3<f32>, f_old: vec3<f32>) -> bool {
    let g = axis_intersections(c, u, f_old);
    return g.w > -c.adhesion && length(g.xyz) <= c.shear_limit;
}

// The rolling friction law of src/cd/local.rs (solve_rolling): the torque on i that stops the
// rolling part of the spin ω_i − ω_j, projected onto |M| ≤ μ_r R* (f_n + f_a).
fn local_rolling(c: Contact, spin: vec3<f32>, m_old: vec3<f32>, normal_force: f32) -> vec3<f32> {
    let limit = c.rolling * max(normal_force + c.adhesion, 0.0);
    let trial = rolling_part(spin - m_old * (params.dt * c.w_r), c.normal) * (-1.0 / (params.dt * c.w_r));
    let size = length(trial);
    if (size <= limit) {
        return trial;
    }
    return trial * (limit / size);
}

@compute @workgroup_size(64)
fn begin(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = flat_index(gid, groups);
    if (i >= params.n) {
        return;
    }
    let v = vel[i];
    half_step(i, v.xyz);
    vel_minus[i] = v;
    omega_minus[i] = omega[i];
    vel_free[i] = vec4<f32>(v.xyz + params.gravity.xyz * params.dt, v.w);
    omega_free[i] = omega[i];
    atomicMax(&flags[1], bitcast<u32>(length(v.xyz)));
}

// Near contacts (gap ≤ 5 % of the radii's sum), bonds and walls, at least 1.
@compute @workgroup_size(64)
fn coordination(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = flat_index(gid, groups);
    if (i >= params.n) {
        return;
    }
    var count = 0u;
    for (var k = row_start[i]; k < row_start[i + 1u]; k++) {
        let j = partner[k];
        if (bonded(force_in[history_slot(k)].w) || pair_contact(i, j, false).gap <= 0.05 * (pos[i].w + pos[j].w)) {
            count++;
        }
    }
    for (var w = 0u; w < params.n_walls; w++) {
        if (wall_contact(i, w).gap <= 0.05 * pos[i].w) {
            count++;
        }
    }
    z[i] = max(count, 1u);
}

// The least force change f32 resolves at a contact carrying `f` between grains moving at `speed`
// (src/cd/network.rs, resolution): 4 ε ((|U_i| + r_i|ω_i| + |U_j| + r_j|ω_j|) / (δt W_nn) + 2|f|),
// ε = 2⁻²³.
fn resolution(speed: f32, w_n: f32, f: f32) -> f32 {
    return 1.1920929e-7 * (4.0 * speed / (params.dt * w_n) + f);
}

// One slot's update from the previous iterate y: the relaxed local solution x (force on j), the
// next iterate x + β (x − x_prev) (Nesterov's momentum; β = 0 without), the local solution, and
// |Δf| and |x|, Δf the local correction before relaxation (src/cpu/cd_jacobi.rs).
struct SlotUpdate {
    x: vec3<f32>,
    y: vec3<f32>,
    solution: vec3<f32>,
    change: f32,
    size: f32,
}

fn update_slot(c: Contact, u: vec3<f32>, f_old: vec3<f32>, omega_a: f32, x_prev: vec3<f32>, beta: f32) -> SlotUpdate {
    let solution = local_solve(c, u, f_old);
    let correction = solution - f_old;
    let x = f_old + correction * omega_a;
    return SlotUpdate(x, x + (x - x_prev) * beta, solution, length(correction), length(x));
}

// The change of ω_i − ω_j the impulse δt Δf (on j; −Δf on i) makes, with lever = r_i/I_i − r_j/I_j
// (a wall: r_i/I_i) (src/cd/network.rs, spin_change).
fn spin_change(c: Contact, df: vec3<f32>, lever: f32) -> vec3<f32> {
    return cross(c.normal, df) * (-(params.dt * lever));
}

// The same for the rolling torque on i (its change and size counted as the forces its limit would
// take, over μ_r R*), at the local solution's f_n, from the spin the local force correction
// leaves (the contact's own block in Gauss–Seidel's order).
fn update_torque(c: Contact, spin: vec3<f32>, m_old: vec3<f32>, normal_force: f32, omega_a: f32, m_prev: vec3<f32>, beta: f32) -> SlotUpdate {
    let correction = local_rolling(c, spin, m_old, normal_force) - m_old;
    let x = m_old + correction * omega_a;
    return SlotUpdate(x, x + (x - m_prev) * beta, x, length(correction) / c.rolling, length(x) / c.rolling);
}

// A slot's stats ((|Δf| − resolution)₊, |f|, loaded, (|Δf| − resolution)₊ / max(|f|, floor)).
fn slot_stats(change: f32, size: f32, res: f32) -> vec4<f32> {
    let beyond = max(change - res, 0.0);
    // Neither force nor floor positive (every contact just opened): a change counts as a whole one.
    let scale = max(size, cd.floor);
    let relative = select(select(0.0, 1.0, beyond > 0.0), beyond / scale, scale > 0.0);
    return vec4<f32>(beyond, size, select(0.0, 1.0, size > 0.0), relative);
}

// A slot's iterate, as the buffers hold it: the force on the row's particle (−f), and with
// ROLLING the rolling torque on it.
struct Iterate {
    force: vec3<f32>,
    torque: vec3<f32>,
}

struct SlotStep {
    next: Iterate,          // y, the next iterate
    x: Iterate,             // the relaxed local solution (for the momentum)
    stats: vec4<f32>,
}

// A slot's update from the iterate it stores and (with momentum) its last x: the force, then with
// ROLLING the torque from the spin the force's local correction leaves (its lever
// r_i/I_i − r_j/I_j), the stats of both.
fn slot_step(c: Contact, u: vec3<f32>, spin: vec3<f32>, lever: f32, stored: Iterate, last: Iterate, omega_a: f32, beta: f32, res: f32) -> SlotStep {
    let up = update_slot(c, u, -stored.force, omega_a, -last.force, beta);
    var step = SlotStep(Iterate(-up.y, vec3<f32>(0.0)), Iterate(-up.x, vec3<f32>(0.0)), vec4<f32>(0.0));
    var change = up.change;
    var size = up.size;
    if (ROLLING && c.rolling > 0.0) {
        let turned = spin + spin_change(c, up.solution + stored.force, lever);
        let t = update_torque(c, turned, stored.torque, dot(up.solution, c.normal), omega_a, last.torque, beta);
        step.next.torque = t.y;
        step.x.torque = t.x;
        change = change + t.change;
        size = size + t.size;
    }
    step.stats = slot_stats(change, size, res);
    return step;
}

// Stats of two slots or blocks: sums of x, y, z and the max of w.
fn merge_stats(a: vec4<f32>, b: vec4<f32>) -> vec4<f32> {
    return vec4<f32>(a.xyz + b.xyz, max(a.w, b.w));
}

fn relaxation(zi: u32, zj: u32) -> f32 {
    if (cd.relaxation > 0.0) {
        return cd.relaxation;
    }
    return 1.0 / f32(max(zi, zj));
}

@compute @workgroup_size(64)
fn solve_contacts(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = flat_index(gid, groups);
    if (i >= params.n) {
        return;
    }
    let vi = vel[i].xyz;
    let spin_i = omega[i].xyz * pos[i].w;
    let speed_i = length(vi) + length(spin_i);
    let accelerated = cd.acceleration == 1u;
    let m = f32(atomicLoad(&flags[2]));
    let beta = select(0.0, (m - 1.0) / (m + 2.0), accelerated);
    // Σ|Δf|, Σ|f|, loaded slots, the largest relative change.
    var s = vec4<f32>(0.0);
    for (var k = row_start[i]; k < row_start[i + 1u]; k++) {
        let j = partner[k];
        let h = history_slot(k);
        let kept = force_in[h].w;
        let c = pair_contact(i, j, bonded(kept));
        let u = relative(vi, spin_i + omega[j].xyz * pos[j].w, vel[j].xyz, c.normal);
        let res = resolution(speed_i + length(vel[j].xyz) + length(omega[j].xyz) * pos[j].w, c.w_n, length(force_in[h].xyz));
        var stored = Iterate(force_in[h].xyz, vec3<f32>(0.0));
        var last = Iterate(vec3<f32>(0.0), vec3<f32>(0.0));
        if (ROLLING) {
            stored.torque = force_in[h + 1u].xyz;
        }
        if (accelerated) {
            last.force = previous[h].xyz;
            if (ROLLING) {
                last.torque = previous[h + 1u].xyz;
            }
        }
        let spin = omega[i].xyz - omega[j].xyz;
        let up = slot_step(c, u, spin, pos[i].w * omega[i].w - pos[j].w * omega[j].w, stored, last, relaxation(z[i], z[j]), beta, res);
        force_out[h] = vec4<f32>(up.next.force, kept);
        if (accelerated) {
            previous[h] = vec4<f32>(up.x.force, kept);
        }
        if (ROLLING) {
            force_out[h + 1u] = vec4<f32>(up.next.torque, 0.0);
            if (accelerated) {
                previous[h + 1u] = vec4<f32>(up.x.torque, 0.0);
            }
        }
        s = merge_stats(s, up.stats);
    }
    for (var w = 0u; w < params.n_walls; w++) {
        let h = history_slot(i * params.n_walls + w);
        let c = wall_contact(i, w);
        var up = SlotStep(Iterate(vec3<f32>(0.0), vec3<f32>(0.0)), Iterate(vec3<f32>(0.0), vec3<f32>(0.0)), vec4<f32>(0.0));
        if (wall_eligible(c)) {
            let u = relative(vi, spin_i, walls[w].velocity.xyz, c.normal);
            let res = resolution(speed_i + length(walls[w].velocity.xyz), c.w_n, length(wall_in[h].xyz));
            var stored = Iterate(wall_in[h].xyz, vec3<f32>(0.0));
            var last = Iterate(vec3<f32>(0.0), vec3<f32>(0.0));
            if (ROLLING) {
                stored.torque = wall_in[h + 1u].xyz;
            }
            if (accelerated) {
                last.force = wall_previous[h].xyz;
                if (ROLLING) {
                    last.torque = wall_previous[h + 1u].xyz;
                }
            }
            up = slot_step(c, u, omega[i].xyz, pos[i].w * omega[i].w, stored, last, relaxation(z[i], 1u), beta, res);
            s = merge_stats(s, up.stats);
        }
        wall_out[h] = vec4<f32>(up.next.force, 0.0);
        if (accelerated) {
            wall_previous[h] = vec4<f32>(up.x.force, 0.0);
        }
        if (ROLLING) {
            wall_out[h + 1u] = vec4<f32>(up.next.torque, 0.0);
            if (accelerated) {
                wall_previous[h + 1u] = vec4<f32>(up.x.torque, 0.0);
            }
        }
    }
    stats[index[i]] = s;
}

// The resultant of particle i's slots (force_out, wall_out) as (force, torque).
fn resultant(i: u32) -> array<vec3<f32>, 2> {
    var f = vec3<f32>(0.0);
    var m = vec3<f32>(0.0);
    let xi = pos[i];
    for (var k = row_start[i]; k < row_start[i + 1u]; k++) {
        let F = force_out[history_slot(k)].xyz;
        f = f + F;
        m = m + cross(pair_normal(i, partner[k]).xyz, F) * xi.w;
    }
    for (var w = 0u; w < params.n_walls; w++) {
        let F = wall_out[history_slot(i * params.n_walls + w)].xyz;
        f = f + F;
        m = m + cross(-walls[w].normal.xyz, F) * xi.w;
    }
    if (ROLLING) {
        for (var k = row_start[i]; k < row_start[i + 1u]; k++) {
            m = m + force_out[history_slot(k) + 1u].xyz;
        }
        for (var w = 0u; w < params.n_walls; w++) {
            m = m + wall_out[history_slot(i * params.n_walls + w) + 1u].xyz;
        }
    }
    return array<vec3<f32>, 2>(f, m);
}

@compute @workgroup_size(64)
fn gather(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = flat_index(gid, groups);
    if (i >= params.n) {
        return;
    }
    if (i == 0u) {
        atomicAdd(&flags[2], 1u);
    }
    let r = resultant(i);
    let inv_m = vel[i].w;
    vel[i] = vec4<f32>(vel_free[i].xyz + r[0] * (params.dt * inv_m), inv_m);
    let inv_i = omega[i].w;
    if (FRICTION) {
        omega[i] = vec4<f32>(omega_free[i].xyz + r[1] * (params.dt * inv_i), inv_i);
    } else {
        omega[i] = vec4<f32>(omega_free[i].xyz, inv_i);
    }
}

var<workgroup> tile: array<vec4<f32>, 256>;

// One workgroup of 256 per block of stats: sums of x, y, z and the max of w.
@compute @workgroup_size(256)
fn reduce_stats(@builtin(local_invocation_id) lid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>,
                @builtin(num_workgroups) groups: vec3<u32>) {
    let block = wid.x + wid.y * groups.x;
    let i = block * 256u + lid.x;
    var v = vec4<f32>(0.0);
    if (i < params.n) {
        v = stats[i];
    }
    tile[lid.x] = v;
    workgroupBarrier();
    for (var half = 128u; half > 0u; half = half / 2u) {
        if (lid.x < half) {
            tile[lid.x] = merge_stats(tile[lid.x], tile[lid.x + half]);
        }
        workgroupBarrier();
    }
    if (lid.x == 0u) {
        partials[block] = tile[0];
    }
}

@compute @workgroup_size(64)
fn finish(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = flat_index(gid, groups);
    if (i >= params.n) {
        return;
    }
    let r = resultant(i);
    force[i] = vec4<f32>(r[0], 0.0);
    torque[i] = vec4<f32>(r[1], 0.0);
    for (var k = row_start[i]; k < row_start[i + 1u]; k++) {
        let n = pair_normal(i, partner[k]).xyz;
        let h = history_slot(k);
        let F = force_out[h].xyz;
        slot_force[h] = vec4<f32>(F, -dot(F, n));
        if (ROLLING) {
            slot_force[h + 1u] = force_out[h + 1u];
        }
    }
    for (var w = 0u; w < params.n_walls; w++) {
        let slot = i * params.n_walls + w;
        let F = wall_out[history_slot(slot)].xyz;
        wall_force[slot] = vec4<f32>(F, dot(F, walls[w].normal.xyz));
    }
    vel_half[i] = vec4<f32>(vel[i].xyz, 0.0);
    vel_half_lo[i] = vec4<f32>(0.0);
    omega_half[i] = vec4<f32>(omega[i].xyz, 0.0);
}

@compute @workgroup_size(64)
fn end(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = flat_index(gid, groups);
    if (i >= params.n) {
        return;
    }
    half_step(i, vel[i].xyz);
}

// r += (δt/2) v, a compensated sum as in integrate.wgsl, wrapped on periodic axes.
fn half_step(i: u32, v: vec3<f32>) {
    let x = pos[i];
    let r = compensated_add(x.xyz, pos_lo[i].xyz, v * (0.5 * params.dt));
    pos[i] = vec4<f32>(wrap(r.hi), x.w);
    pos_lo[i] = vec4<f32>(r.lo, 0.0);
}

// The slot of j's row whose partner is i.
fn mirror_slot(i: u32, j: u32) -> u32 {
    var m = row_start[j];
    while (m < row_start[j + 1u] && partner[m] != i) {
        m++;
    }
    return history_slot(m);
}

// Sets or clears BOND_BIT of a slot's force in the list's buffer (force_out).
fn set_bond(h: u32, bond: bool) {
    let w = bitcast<u32>(force_out[h].w) & ~BOND_BIT;
    force_out[h].w = bitcast<f32>(w | select(0u, BOND_BIT, bond));
}

// At the bond step (src/cd/network.rs, form_bonds): bonds each pair of bonding materials that
// touches at r_m or was pressed by the last step's force, in both of its slots.
@compute @workgroup_size(64)
fn form_bonds(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = flat_index(gid, groups);
    if (i >= params.n) {
        return;
    }
    for (var k = row_start[i]; k < row_start[i + 1u]; k++) {
        let j = partner[k];
        let h = history_slot(k);
        let c = pair_contact(i, j, false);
        if (j > i && bonds(pairs[pair_params(material[i], material[j])]) && (c.gap <= 0.0 || dot(force_out[h].xyz, c.normal) < 0.0)) {
            set_bond(h, true);
            set_bond(mirror_slot(i, j), true);
        }
    }
}

// After the solve (src/cd/network.rs, break_bonds): breaks, in both slots, each bond whose
// frozen contact needs more than its strengths at U⁺.
@compute @workgroup_size(64)
fn break_bonds(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = flat_index(gid, groups);
    if (i >= params.n) {
        return;
    }
    let spin_i = omega[i].xyz * pos[i].w;
    for (var k = row_start[i]; k < row_start[i + 1u]; k++) {
        let j = partner[k];
        let h = history_slot(k);
        if (j > i && bonded(force_out[h].w)) {
            let c = pair_contact(i, j, true);
            let u = relative(vel[i].xyz, spin_i + omega[j].xyz * pos[j].w, vel[j].xyz, c.normal);
            if (!bond_holds(c, u, -force_out[h].xyz)) {
                set_bond(h, false);
                set_bond(mirror_slot(i, j), false);
            }
        }
    }
}

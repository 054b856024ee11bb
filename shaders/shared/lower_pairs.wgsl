// The lower pairs of particle i (the half list's pairs whose rows hold it, neighbors.wgsl), added
// in the order of its lower row to what its own row gave: the opposite of each pair's slot force,
// and the torque a_i n × f_t (with ROLLING, less the rolling torque on the row's particle). Part
// of the kernels that bind lower_start, lower, slot_force and spring (forces' lower_forces,
// walls' walls_main).
// keep in sync with src/cpu/forces.rs (Resultant)

struct Resultant {
    force: vec3<f32>,
    torque: vec3<f32>,
}

fn add_lower_pairs(i: u32, own: Resultant) -> Resultant {
    let xi = pos[i];
    let xi_lo = pos_lo[i].xyz;
    var f = own.force;
    var m = own.torque;
    for (var k = lower_start[i]; k < lower_start[i + 1u]; k++) {
        let slot = history_slot(lower[k]);
        let c = slot_force[slot];
        if (all(c == vec4<f32>(0.0))) {
            continue;
        }
        f = f - c.xyz;
        // The pair's geometry as its row's particle saw it (the same arithmetic, the same bits),
        // and f_t = f + f_n n (zero, exactly, where the pair has no friction: the product is
        // rounded before the sum): the torque a_i n × f_t, the row's particle's times a_i / a_o.
        if (FRICTION) {
            let o = bitcast<u32>(spring[slot].w) & ~BOND_BIT;
            let xo = pos[o];
            let d = minimum_image((xi.xyz - xo.xyz) + (xi_lo - pos_lo[o].xyz));
            let dist = length(d);
            let n = d * (1.0 / dist);
            m = m + cross(n, c.xyz + (n * c.w) * params.one) * lever(xi.w, xo.w + xi.w - dist);
        }
        if (ROLLING) {
            m = m - slot_force[slot + 1u].xyz;
        }
    }
    return Resultant(f, m);
}

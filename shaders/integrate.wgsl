// Leap-frog (seed): one invocation per particle. U(t+δt/2) = U(t−lag) + a(t)(δt/2 + lag),
// r(t+δt) = r(t) + U(t+δt/2)δt (wrapped on periodic axes), U(t+δt) ≈ U(t+δt/2) + a(t)δt/2.
// keep in sync with src/cpu/integrate.rs

@group(0) @binding(1) var<storage, read> force: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> torque: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> pos: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> vel: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read_write> vel_half: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> omega: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read_write> omega_half: array<vec4<f32>>;

@compute @workgroup_size(64)
fn integrate(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = flat_index(gid, groups);
    if (i >= params.n) {
        return;
    }
    let kick = 0.5 * params.dt + params.lag;
    let v = vel[i];
    let a = force[i].xyz * v.w + params.gravity.xyz;
    let vh = vel_half[i].xyz + a * kick;
    vel_half[i] = vec4<f32>(vh, 0.0);
    let x = pos[i];
    pos[i] = vec4<f32>(wrap(x.xyz + vh * params.dt), x.w);
    vel[i] = vec4<f32>(vh + a * (0.5 * params.dt), v.w);
    if (FRICTION) {
        let w = omega[i];
        let alpha = torque[i].xyz * w.w;
        let wh = omega_half[i].xyz + alpha * kick;
        omega_half[i] = vec4<f32>(wh, 0.0);
        omega[i] = vec4<f32>(wh + alpha * (0.5 * params.dt), w.w);
    }
}

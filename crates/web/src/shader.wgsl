// Mesh shading and wireframe overlay.

struct Globals {
    clip_from_world: mat4x4<f32>,
    eye: vec4<f32>,
    // x: wireframe alpha, y: depth offset for lines (clip-space z units), z, w: unused
    params: vec4<f32>,
};

@group(0) @binding(0) var<uniform> g: Globals;

struct MeshOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) world: vec3<f32>,
    @location(2) uv: vec2<f32>,
};

@vertex
fn vs_mesh(@location(0) p: vec3<f32>, @location(1) n: vec3<f32>, @location(2) uv: vec2<f32>) -> MeshOut {
    var o: MeshOut;
    o.clip = g.clip_from_world * vec4<f32>(p, 1.0);
    o.normal = n;
    o.world = p;
    o.uv = uv;
    return o;
}

@fragment
fn fs_mesh(i: MeshOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    let v = normalize(g.eye.xyz - i.world);
    var n = normalize(i.normal);
    if (!front) {
        n = -n;
    }
    // Studio lighting in view-relative directions: a key light above-left of the eye, a soft fill,
    // and a hemisphere ambient, so the model reads well from any orbit angle.
    let up = vec3<f32>(0.0, 1.0, 0.0);
    let right = normalize(cross(up, v) + vec3<f32>(1e-5, 0.0, 0.0));
    let key = normalize(v + 0.6 * up - 0.5 * right);
    let fill = normalize(v - 0.3 * up + 0.8 * right);
    let base = select(vec3<f32>(0.30, 0.20, 0.17), vec3<f32>(0.46, 0.48, 0.52), front);
    let diff = max(dot(n, key), 0.0) * 0.85 + max(dot(n, fill), 0.0) * 0.25;
    let hemi = mix(vec3<f32>(0.03, 0.03, 0.03), vec3<f32>(0.09, 0.10, 0.12), 0.5 + 0.5 * n.y);
    let h = normalize(key + v);
    let spec = pow(max(dot(n, h), 0.0), 60.0) * 0.22;
    let rim = pow(1.0 - max(dot(n, v), 0.0), 3.0) * 0.06;
    let c = base * (hemi + diff) + vec3<f32>(spec + rim);
    return vec4<f32>(c, 1.0);
}

@vertex
fn vs_wire(@location(0) p: vec3<f32>, @location(1) n: vec3<f32>, @location(2) uv: vec2<f32>) -> @builtin(position) vec4<f32> {
    var c = g.clip_from_world * vec4<f32>(p, 1.0);
    // Pull lines slightly towards the eye so they win the depth test against their own faces.
    c.z = c.z - g.params.y * c.w;
    return c;
}

@fragment
fn fs_wire() -> @location(0) vec4<f32> {
    return vec4<f32>(0.12, 0.13, 0.16, g.params.x);
}

// Mesh shading and wireframe overlay.

struct Globals {
    clip_from_world: mat4x4<f32>,
    eye: vec4<f32>,
    // x: wireframe alpha, y: depth offset for lines (clip-space z units), z: grid density,
    // w: 1 when the output is to be sRGB-encoded (the surface format is not sRGB), else 0
    params: vec4<f32>,
    // x, y: viewport size in pixels
    viewport: vec4<f32>,
};

@group(0) @binding(0) var<uniform> g: Globals;

// A linear colour as the surface stores it: sRGB-encoded unless the surface encodes itself.
fn output(c: vec3<f32>, alpha: f32) -> vec4<f32> {
    if (g.params.w < 0.5) {
        return vec4<f32>(c, alpha);
    }
    let x = clamp(c, vec3<f32>(0.0), vec3<f32>(1.0));
    let lo = x * 12.92;
    let hi = 1.055 * pow(x, vec3<f32>(1.0 / 2.4)) - 0.055;
    return vec4<f32>(select(hi, lo, x <= vec3<f32>(0.0031308)), alpha);
}

struct MeshOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) world: vec3<f32>,
    @location(2) uv: vec2<f32>,
    @location(3) region: f32,
};

@vertex
fn vs_mesh(@location(0) p: vec3<f32>, @location(1) n: vec3<f32>, @location(2) uv: vec2<f32>, @location(3) region: f32) -> MeshOut {
    var o: MeshOut;
    o.clip = g.clip_from_world * vec4<f32>(p, 1.0);
    o.normal = n;
    o.world = p;
    o.uv = uv;
    o.region = region;
    return o;
}

// Anti-aliased isolines of one coordinate: 1 on a line, fading over about one pixel. Where the
// lines come closer than about 6 pixels (far away, seen at a grazing angle, or a dense grid) they
// fade out, gone at about 3 pixels, instead of aliasing into a moire.
fn isolines(x: f32, density: f32) -> f32 {
    let t = x * density;
    let w = max(fwidth(t), 1e-6);
    let d = abs(fract(t + 0.5) - 0.5) / w;
    // w is lines per pixel: 1 / w is their spacing in pixels.
    let fade = 1.0 - smoothstep(1.0 / 6.0, 1.0 / 3.0, w);
    return (1.0 - smoothstep(0.5, 1.5, d)) * fade;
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
    var albedo = base;
    let density = g.params.z;
    // Derivatives (fwidth) only in uniform control flow: WebGPU refuses the shader otherwise.
    let lu = isolines(i.uv.x, density);
    let lv = isolines(i.uv.y, density);
    // The region shows where its flag is at least 1/2 (the editor's REGION_CUT): the flag runs
    // across the triangles at the region's edge, so the edge is a smooth line through them,
    // anti-aliased over a pixel and drawn as a thin dark line.
    let e = (i.region - 0.5) / max(fwidth(i.region), 1e-6);
    let inside = smoothstep(-0.5, 0.5, e);
    let edge = 1.0 - smoothstep(0.5, 1.5, abs(e));
    if (i.region > 0.0 && density > 0.0) {
        // The region is tinted; its streamlines are drawn red (u) and blue (v), as in the paper.
        var tinted = mix(base, vec3<f32>(0.62, 0.60, 0.55), 0.5);
        tinted = mix(tinted, vec3<f32>(0.16, 0.30, 0.85), lv * 0.9);
        tinted = mix(tinted, vec3<f32>(0.85, 0.12, 0.10), lu * 0.9);
        albedo = mix(base, tinted, inside);
        albedo = mix(albedo, vec3<f32>(0.10, 0.10, 0.12), edge * 0.8);
    }
    let c = albedo * (hemi + diff) + vec3<f32>(spec + rim);
    return output(c, 1.0);
}

@vertex
fn vs_wire(@location(0) p: vec3<f32>, @location(1) n: vec3<f32>, @location(2) uv: vec2<f32>, @location(3) region: f32) -> @builtin(position) vec4<f32> {
    var c = g.clip_from_world * vec4<f32>(p, 1.0);
    // Pull lines slightly towards the eye so they win the depth test against their own faces.
    c.z = c.z - g.params.y * c.w;
    return c;
}

@fragment
fn fs_wire() -> @location(0) vec4<f32> {
    return output(vec3<f32>(0.12, 0.13, 0.16), g.params.x);
}

struct LineOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) color: vec3<f32>,
};

// Strokes are drawn bold: each line is drawn as 9 instances offset by up to 1.5 pixels.
@vertex
fn vs_line(@location(0) p: vec3<f32>, @location(1) color: vec3<f32>, @builtin(instance_index) k: u32) -> LineOut {
    var o: LineOut;
    o.clip = g.clip_from_world * vec4<f32>(p, 1.0);
    let off = vec2<f32>(f32(k % 3u) - 1.0, f32(k / 3u) - 1.0) * 1.2;
    o.clip = vec4<f32>(o.clip.xy + off * 2.0 / max(g.viewport.xy, vec2<f32>(1.0)) * o.clip.w, o.clip.z, o.clip.w);
    o.clip.z = o.clip.z - 4.0 * g.params.y * o.clip.w;
    o.color = color;
    return o;
}

@fragment
fn fs_line(i: LineOut) -> @location(0) vec4<f32> {
    return output(i.color, 1.0);
}

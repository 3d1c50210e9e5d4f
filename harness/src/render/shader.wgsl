// Ambient + Lambert shading from one directional light; optional linear depth and segmentation
// outputs. Vertices are in their body's frame; `bodies` holds each body's world transform.

struct Camera {
    view_proj: mat4x4<f32>,
    view: mat4x4<f32>,
    // xyz: direction the light travels (world), w: ambient term.
    light: vec4<f32>,
};

const MAX_BODIES: u32 = 192u;

@group(0) @binding(0) var<uniform> camera: Camera;
@group(1) @binding(0) var<uniform> bodies: array<mat4x4<f32>, MAX_BODIES>;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: u32,
    @location(3) body: u32,
    @location(4) segment: u32,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) color: vec4<f32>,
    @location(2) view_depth: f32,
    @location(3) @interpolate(flat) segment: u32,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    let model = bodies[v.body];
    let world = model * vec4<f32>(v.position, 1.0);
    var out: VertexOut;
    out.clip = camera.view_proj * world;
    out.normal = (model * vec4<f32>(v.normal, 0.0)).xyz;
    out.color = unpack4x8unorm(v.color);
    out.view_depth = (camera.view * world).z;
    out.segment = v.segment;
    return out;
}

fn shade(in: VertexOut) -> vec4<f32> {
    let n = normalize(in.normal);
    let lambert = max(dot(n, -camera.light.xyz), 0.0);
    let ambient = camera.light.w;
    return vec4<f32>(in.color.rgb * (ambient + (1.0 - ambient) * lambert), 1.0);
}

@fragment
fn fs_rgb(in: VertexOut) -> @location(0) vec4<f32> {
    return shade(in);
}

struct AllOut {
    @location(0) rgb: vec4<f32>,
    // The f32 depth's bits: integer targets render everywhere, float ones not on every GL driver.
    @location(1) depth: vec4<u32>,
    @location(2) segment: vec4<u32>,
};

@fragment
fn fs_all(in: VertexOut) -> AllOut {
    var out: AllOut;
    out.rgb = shade(in);
    out.depth = vec4<u32>(bitcast<u32>(in.view_depth), 0u, 0u, 1u);
    out.segment = vec4<u32>(in.segment, 0u, 0u, 1u);
    return out;
}

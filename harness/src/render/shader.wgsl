// Ambient + Lambert shading from one directional light with an optional shadow map; a second entry
// point writes metric depth and segmentation. Vertices are in their body's frame; `bodies` holds each
// body's world transform.

struct Camera {
    view_proj: mat4x4<f32>,
    view: mat4x4<f32>,
    light_view_proj: mat4x4<f32>,
    // xyz: direction the light travels (world), w: ambient share.
    light: vec4<f32>,
    // x: shadow strength (0 = no shadows), y: depth bias.
    shadow: vec4<f32>,
};

const MAX_BODIES: u32 = 192u;

@group(0) @binding(0) var<uniform> camera: Camera;
@group(1) @binding(0) var<uniform> bodies: array<mat4x4<f32>, MAX_BODIES>;
@group(2) @binding(0) var shadow_map: texture_depth_2d;
@group(2) @binding(1) var shadow_sampler: sampler_comparison;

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
    @location(3) light_clip: vec4<f32>,
    @location(4) @interpolate(flat) segment: u32,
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
    out.light_clip = camera.light_view_proj * world;
    out.segment = v.segment;
    return out;
}

fn lit_fraction(light_clip: vec4<f32>) -> f32 {
    let ndc = light_clip.xyz / light_clip.w;
    let uv = vec2<f32>(ndc.x * 0.5 + 0.5, 0.5 - ndc.y * 0.5);
    let visible = textureSampleCompareLevel(shadow_map, shadow_sampler, uv, ndc.z - camera.shadow.y);
    let inside = all(uv >= vec2<f32>(0.0)) && all(uv <= vec2<f32>(1.0)) && ndc.z <= 1.0;
    return select(1.0, visible, inside);
}

@fragment
fn fs_rgb(in: VertexOut) -> @location(0) vec4<f32> {
    let n = normalize(in.normal);
    let lambert = max(dot(n, -camera.light.xyz), 0.0);
    let shadow = 1.0 - camera.shadow.x * (1.0 - lit_fraction(in.light_clip));
    let ambient = camera.light.w;
    return vec4<f32>(in.color.rgb * (ambient + (1.0 - ambient) * lambert * shadow), 1.0);
}

struct AuxOut {
    // The f32 depth's bits: integer targets render everywhere, float ones not on every GL driver.
    @location(0) depth: vec4<u32>,
    @location(1) segment: vec4<u32>,
};

@fragment
fn fs_aux(in: VertexOut) -> AuxOut {
    var out: AuxOut;
    out.depth = vec4<u32>(bitcast<u32>(in.view_depth), 0u, 0u, 1u);
    out.segment = vec4<u32>(in.segment, 0u, 0u, 1u);
    return out;
}

// Ambient + Lambert shading from one directional light with an optional shadow map; a second entry
// point writes metric depth and segmentation. Vertices are in their body's frame; `bodies` holds each
// body's world transform. With materials on (every appearance but `legacy`), each surface gets a
// procedural pattern from its material (computed from the body-frame position with an integer
// hash, the same on every GPU) and a Blinn-Phong highlight.

struct Camera {
    view_proj: mat4x4<f32>,
    view: mat4x4<f32>,
    light_view_proj: mat4x4<f32>,
    // xyz: direction the light travels (world), w: ambient share.
    light: vec4<f32>,
    // x: shadow strength (0 = no shadows), y: depth bias.
    shadow: vec4<f32>,
    // xyz: the camera's position (world), w: unused (the look is the pipeline's `MATERIALS`).
    eye: vec4<f32>,
    // rgb: the light's colour (materials only), w: its intensity.
    light_color: vec4<f32>,
};

const MAX_BODIES: u32 = 192u;

// What the RGB pipeline draws, fixed when it is built: a software rasteriser runs both sides of a
// branch under a mask, so a look that is off must be compiled out rather than skipped at run time.
override MATERIALS: bool = true;
override SHADOWS: bool = true;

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
    @location(5) material: u32,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) color: vec4<f32>,
    @location(2) view_depth: f32,
    @location(3) light_clip: vec4<f32>,
    @location(4) @interpolate(flat) segment: u32,
    @location(5) world: vec3<f32>,
    @location(6) local: vec3<f32>,
    @location(7) @interpolate(flat) material: u32,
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
    out.world = world.xyz;
    out.local = v.position;
    out.material = v.material;
    return out;
}

fn lit_fraction(light_clip: vec4<f32>) -> f32 {
    let ndc = light_clip.xyz / light_clip.w;
    let uv = vec2<f32>(ndc.x * 0.5 + 0.5, 0.5 - ndc.y * 0.5);
    let visible = textureSampleCompareLevel(shadow_map, shadow_sampler, uv, ndc.z - camera.shadow.y);
    let inside = all(uv >= vec2<f32>(0.0)) && all(uv <= vec2<f32>(1.0)) && ndc.z <= 1.0;
    return select(1.0, visible, inside);
}

// Materials, as numbered by the renderer (`tasks::Material`).
const PLASTIC: u32 = 0u;
const WOOD: u32 = 1u;
const METAL: u32 = 2u;
const PAINT: u32 = 3u;
const MATTE: u32 = 4u;
const TILES: u32 = 5u;

fn hash_u32(x: u32) -> u32 {
    // PCG's output permutation: integer-only, so every GPU and software rasteriser agrees.
    var h = x * 747796405u + 2891336453u;
    h = ((h >> ((h >> 28u) + 4u)) ^ h) * 277803737u;
    return (h >> 22u) ^ h;
}

fn hash3(c: vec3<i32>) -> f32 {
    let h = hash_u32(bitcast<u32>(c.x) ^ hash_u32(bitcast<u32>(c.y) ^ hash_u32(bitcast<u32>(c.z))));
    return f32(h >> 8u) / 16777215.0;
}

// Value noise in [0, 1], trilinear between lattice hashes.
fn noise3(p: vec3<f32>) -> f32 {
    let cell = floor(p);
    let f = p - cell;
    let u = f * f * (3.0 - 2.0 * f);
    let c = vec3<i32>(cell);
    let x00 = mix(hash3(c), hash3(c + vec3<i32>(1, 0, 0)), u.x);
    let x10 = mix(hash3(c + vec3<i32>(0, 1, 0)), hash3(c + vec3<i32>(1, 1, 0)), u.x);
    let x01 = mix(hash3(c + vec3<i32>(0, 0, 1)), hash3(c + vec3<i32>(1, 0, 1)), u.x);
    let x11 = mix(hash3(c + vec3<i32>(0, 1, 1)), hash3(c + vec3<i32>(1, 1, 1)), u.x);
    return mix(mix(x00, x10, u.y), mix(x01, x11, u.y), u.z);
}

// What the material's pattern does to the base colour at body-frame position `p`. One lattice hash
// and one noise lookup serve every material, their inputs chosen per material: a software
// rasteriser evaluates every branch of a switch for every pixel, so a noise call per material would
// cost them all everywhere.
fn pattern(material: u32, p: vec3<f32>) -> vec3<f32> {
    let wood = material == WOOD;
    let tiles = material == TILES;
    // Wood: planks 15 cm wide along x, each with its own tint; tiles: 50 cm squares.
    let plank = floor(p.y / 0.15);
    let tile = floor(p.xy / 0.5);
    let cell = select(
        vec3<i32>(i32(plank), 7, 3),
        vec3<i32>(i32(tile.x), i32(tile.y), 11),
        tiles
    );
    let tint_hash = hash3(cell);
    // Wood: grain lines bent by noise; tiles: speckle; matte: a faint mottle.
    let scale = select(select(vec3<f32>(10.0), vec3<f32>(24.0), tiles), vec3<f32>(1.5, 9.0, 9.0), wood);
    let n = noise3(p * scale);
    if wood {
        let tint = 0.9 + 0.2 * tint_hash;
        let rings = fract((p.y + p.z) * 9.0 + n * 2.0);
        let grain = 0.86 + 0.2 * smoothstep(0.15, 0.5, rings) * (1.0 - smoothstep(0.5, 0.85, rings));
        let seam = select(1.0, 0.72, fract(p.y / 0.15) < 0.03);
        return vec3<f32>(tint * grain * seam);
    }
    if tiles {
        let tint = 0.88 + 0.18 * tint_hash;
        let edge = fract(p.xy / 0.5);
        let grout = select(1.0, 0.6, any(edge < vec2<f32>(0.02)));
        let speckle = 0.94 + 0.12 * n;
        return vec3<f32>(tint * grout * speckle);
    }
    if material == MATTE {
        return vec3<f32>(0.95 + 0.08 * n);
    }
    return vec3<f32>(1.0);
}

// Blinn-Phong highlight strength and exponent per material.
fn specular(material: u32) -> vec2<f32> {
    switch material {
        case PLASTIC: { return vec2<f32>(0.25, 32.0); }
        case WOOD: { return vec2<f32>(0.12, 16.0); }
        case METAL: { return vec2<f32>(0.8, 96.0); }
        case PAINT: { return vec2<f32>(0.4, 64.0); }
        case TILES: { return vec2<f32>(0.15, 24.0); }
        default: { return vec2<f32>(0.0, 1.0); }
    }
}

// The colour target is plain unorm (see `RGB_FORMAT` in pipelines.rs): encoding here, with exactly
// rounded operations only, instead of by an sRGB target takes the encode out of what follows the
// CPU on a software rasteriser (theirs uses a fast reciprocal square root whose last bits vary
// by CPU model).
fn srgb_encode(linear: vec3<f32>) -> vec3<f32> {
    let c = clamp(linear, vec3<f32>(0.0), vec3<f32>(1.0));
    // 1.055 c^(1/2.4) - 0.055 as a least-squares fit in c^(1/2), c^(1/4), c^(1/8) and c: within
    // 0.05 of a level of the exact curve (the byte differs for 0.2% of values), and square roots
    // are cheaper than `pow` for a software rasteriser.
    let s1 = sqrt(c);
    let s2 = sqrt(s1);
    let s3 = sqrt(s2);
    let curve = 0.63259219 * s1 + 0.73972511 * s2 - 0.36232915 * s3 - 0.01655689 * c + 0.00654986;
    return select(curve, c * 12.92, c <= vec3<f32>(0.0031308));
}

@fragment
fn fs_rgb(in: VertexOut) -> @location(0) vec4<f32> {
    let n = normalize(in.normal);
    var shadow = 1.0;
    if SHADOWS {
        shadow = 1.0 - camera.shadow.x * (1.0 - lit_fraction(in.light_clip));
    }
    let ambient = camera.light.w;
    if !MATERIALS {
        let lambert = max(dot(n, -camera.light.xyz), 0.0);
        // Times an intensity of exactly 1 by default, which leaves the legacy image unchanged.
        let legacy = in.color.rgb * (ambient + (1.0 - ambient) * lambert * shadow);
        return vec4<f32>(srgb_encode(legacy * camera.light_color.w), 1.0);
    }
    let albedo = in.color.rgb * pattern(in.material, in.local);
    let to_eye = normalize(camera.eye.xyz - in.world);
    // Faces are two-sided (no culling): light the side the camera sees.
    let facing = select(n, -n, dot(n, to_eye) < 0.0);
    let diffuse = max(dot(facing, -camera.light.xyz), 0.0);
    let half_way = normalize(to_eye - camera.light.xyz);
    let highlight = specular(in.material);
    let spec = highlight.x * pow(max(dot(facing, half_way), 0.0), highlight.y) * f32(diffuse > 0.0);
    let light = camera.light_color.rgb * camera.light_color.w;
    let lit = albedo * (ambient + (1.0 - ambient) * diffuse * shadow) + spec * shadow;
    return vec4<f32>(srgb_encode(lit * light), 1.0);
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

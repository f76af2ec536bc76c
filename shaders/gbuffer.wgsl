// gbuffer.wgsl: the G-buffer raster pass (a module of its own).
//
// Writes linear depth (R32Float, 0 where empty), the view-space unit normal
// (Rgba32Float; reversed on back faces of double-sided materials, as glTF specifies) and
// the material index (R32Uint). Rasterization samples pixel centres; nothing is culled.
//
// Where the adapter cannot render to 32-bit float targets (GBufferFormats::Bits in
// crates/ssro-gpu/src/gbuffer.rs), the `_bits` entry points write the same floats'
// bits into R32Uint / Rgba32Uint targets instead, and gbuffer_unpack.wgsl copies them
// into the float textures: the same values bit for bit.

struct GBufferUniform {
    view: mat4x4<f32>,
    clip_from_view: mat4x4<f32>,
}

@group(0) @binding(0) var<uniform> u: GBufferUniform;
// One flag per material: 1 when double-sided.
@group(0) @binding(1) var<storage, read> double_sided: array<u32>;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) material: u32,
}

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) view_pos: vec3<f32>,
    @location(1) view_normal: vec3<f32>,
    @location(2) @interpolate(flat) material: u32,
}

struct GBufferOut {
    @location(0) depth: vec4<f32>,
    @location(1) normal: vec4<f32>,
    @location(2) material: vec4<u32>,
}

@vertex
fn gbuffer_vs(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    let p = u.view * vec4<f32>(v.position, 1.0);
    out.view_pos = p.xyz;
    out.view_normal = (u.view * vec4<f32>(v.normal, 0.0)).xyz;
    out.clip = u.clip_from_view * p;
    out.material = v.material;
    return out;
}

// What both fragment entry points write.
fn gbuffer_out(v: VertexOut, front: bool) -> GBufferOut {
    var out: GBufferOut;
    var n = normalize(v.view_normal);
    if (!front && double_sided[v.material] != 0u) {
        n = -n;
    }
    out.depth = vec4<f32>(-v.view_pos.z, 0.0, 0.0, 0.0);
    out.normal = vec4<f32>(n, 0.0);
    out.material = vec4<u32>(v.material, 0u, 0u, 0u);
    return out;
}

@fragment
fn gbuffer_fs(v: VertexOut, @builtin(front_facing) front: bool) -> GBufferOut {
    return gbuffer_out(v, front);
}

struct GBufferBitsOut {
    @location(0) depth: vec4<u32>,
    @location(1) normal: vec4<u32>,
    @location(2) material: vec4<u32>,
}

// gbuffer_fs, each float written as its bits.
@fragment
fn gbuffer_fs_bits(v: VertexOut, @builtin(front_facing) front: bool) -> GBufferBitsOut {
    let g = gbuffer_out(v, front);
    var out: GBufferBitsOut;
    out.depth = bitcast<vec4<u32>>(g.depth);
    out.normal = bitcast<vec4<u32>>(g.normal);
    out.material = g.material;
    return out;
}

// ---- Depth peeling: the second layer ---------------------------------------------------

// The first layer's linear depth, read by the peel pass only.
@group(0) @binding(2) var first_depth: texture_2d<f32>;

// ssro_cpu::PEEL_EPSILON: the second layer starts this far (relative) behind the first.
const PEEL_EPSILON: f32 = 1e-4;

struct PeelOut {
    @location(0) depth: vec4<f32>,
}

// The fragment's linear depth where it lies behind the first layer's `z1`; other
// fragments are discarded.
fn peeled_depth(v: VertexOut, z1: f32) -> f32 {
    let z = -v.view_pos.z;
    if (!(z > z1 * (1.0 + PEEL_EPSILON))) {
        discard;
    }
    return z;
}

// The first layer's texel under the fragment.
fn first_layer_texel(v: VertexOut) -> vec2<i32> {
    return vec2<i32>(floor(v.clip.xy));
}

// Keeps the nearest fragment behind the first layer: linear depth into an R32Float target.
@fragment
fn gbuffer_peel_fs(v: VertexOut) -> PeelOut {
    let z1 = textureLoad(first_depth, first_layer_texel(v), 0).r;
    var out: PeelOut;
    out.depth = vec4<f32>(peeled_depth(v, z1), 0.0, 0.0, 0.0);
    return out;
}

// The first layer's linear depth as bits (GBufferFormats::Bits), read by the peel pass.
@group(0) @binding(3) var first_depth_bits: texture_2d<u32>;

struct PeelBitsOut {
    @location(0) depth: vec4<u32>,
}

// gbuffer_peel_fs on bits: the same test on the same floats, the depth written as bits.
@fragment
fn gbuffer_peel_fs_bits(v: VertexOut) -> PeelBitsOut {
    let z1 = bitcast<f32>(textureLoad(first_depth_bits, first_layer_texel(v), 0).r);
    var out: PeelBitsOut;
    out.depth = vec4<u32>(bitcast<u32>(peeled_depth(v, z1)), 0u, 0u, 0u);
    return out;
}

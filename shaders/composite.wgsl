// composite.wgsl: the shading of DESIGN.md section 4 as a compute pass. Included after
// common.wgsl. Writes linear RGB (Rgba32Float); tone mapping happens on read-back with
// ssro_core::shading::tonemap, the same for both backends.

struct CompositeUniform {
    c: SsroConstants,
    // Columns of the view-to-world rotation (w unused).
    world_from_view: mat3x4<f32>,
    sh: array<vec4<f32>, 9>,
    env_width: u32,
    env_height: u32,
    _pad0: u32,
    _pad1: u32,
}

// ssro_gpu::composite::MaterialGpu
struct MaterialGpu {
    albedo: vec4<f32>,
    f0: vec4<f32>,
}

const NO_MATERIAL: u32 = 0xffffffffu;

@group(0) @binding(0) var<uniform> u: CompositeUniform;
@group(0) @binding(1) var depth_tex: texture_2d<f32>;
@group(0) @binding(2) var normal_tex: texture_2d<f32>;
@group(0) @binding(3) var material_tex: texture_2d<u32>;
@group(0) @binding(4) var visibility_tex: texture_2d<f32>;
@group(0) @binding(5) var env_tex: texture_2d<f32>;
@group(0) @binding(6) var<storage, read> materials: array<MaterialGpu>;
@group(0) @binding(7) var out_color: texture_storage_2d<rgba32float, write>;

fn load_depth(x: u32, y: u32) -> f32 {
    return textureLoad(depth_tex, vec2<u32>(x, y), 0).r;
}

// The composite runs no march; `visibility` in common.wgsl needs the name.
fn load_depth2(x: u32, y: u32) -> f32 {
    return NO_SURFACE;
}

// As load_depth2: no min-depth tiles here, so skip_window is never called.
fn skip_tiles() -> bool {
    return false;
}

fn long_tiles() -> bool {
    return false;
}

// Nor does it test samples first.
fn sparse_stride() -> u32 {
    return 0u;
}

fn window_table() -> TileTable {
    return TileTable(0u, 0u, 0u, 0u);
}

fn long_table() -> TileTable {
    return TileTable(0u, 0u, 0u, 0u);
}

fn skip_window(s: vec2<f32>, d: vec2<f32>, j: f32, i: u32, count: u32, samples: u32, tt: TileTable, sp: SkipPlane, sb: SkipBall, lines: RayLines, c: SsroConstants) -> u32 {
    return SKIP_NONE;
}

// EnvMap::texel: wrap in longitude, clamp in latitude.
fn env_texel(x: i32, y: i32) -> vec3<f32> {
    let w = i32(u.env_width);
    let h = i32(u.env_height);
    let xx = ((x % w) + w) % w;
    let yy = clamp(y, 0, h - 1);
    return textureLoad(env_tex, vec2<i32>(xx, yy), 0).xyz;
}

// EnvMap::sample: bilinear lookup by unit world direction.
fn env_sample(dir: vec3<f32>) -> vec3<f32> {
    let uv = env_uv(dir);
    let fx = uv.x * f32(u.env_width) - 0.5;
    let fy = uv.y * f32(u.env_height) - 0.5;
    let x0 = floor(fx);
    let y0 = floor(fy);
    let ax = fx - x0;
    let ay = fy - y0;
    let ix = i32(x0);
    let iy = i32(y0);
    let top = mix(env_texel(ix, iy), env_texel(ix + 1, iy), ax);
    let bottom = mix(env_texel(ix, iy + 1), env_texel(ix + 1, iy + 1), ax);
    return mix(top, bottom, ay);
}

@compute @workgroup_size(8, 8)
fn composite_main(@builtin(global_invocation_id) id: vec3<u32>) {
    let c = u.c;
    if (id.x >= c.width || id.y >= c.height) {
        return;
    }
    let proj = constants_projection(c);
    let to_world = mat3x3<f32>(u.world_from_view[0].xyz, u.world_from_view[1].xyz, u.world_from_view[2].xyz);
    let eye_dir = reconstruct(id.x, id.y, 1.0, proj);
    let z = load_depth(id.x, id.y);
    let material = textureLoad(material_tex, id.xy, 0).r;
    var color: vec3<f32>;
    if (!(z > NO_SURFACE) || material == NO_MATERIAL) {
        color = env_sample(normalize(to_world * eye_dir));
    } else {
        let m = materials[min(material, arrayLength(&materials) - 1u)];
        let p = reconstruct(id.x, id.y, z, proj);
        let n = normalize(textureLoad(normal_tex, id.xy, 0).xyz);
        let r = reflection_dir(p, n);
        let cos_nv = dot(n, normalize(-p));
        let visible = round(textureLoad(visibility_tex, id.xy, 0).r * 255.0) == f32(VIS_VISIBLE);
        let reflected = env_sample(normalize(to_world * r));
        let irradiance = sh_irradiance(u.sh, to_world * n);
        color = shade_surface(m.albedo.xyz, m.f0.xyz, cos_nv, irradiance, reflected, visible, c.dark.xyz);
    }
    textureStore(out_color, id.xy, vec4<f32>(color, 1.0));
}

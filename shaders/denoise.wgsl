// denoise.wgsl: the edge-aware denoise of binary visibility into graded visibility,
// mirroring ssro_core::ssro::{denoise_weight, denoise_pixel}. Included after decode.wgsl:
// depth and normals are read as the SSRO pass reads them.

const NO_SURFACE: f32 = 0.0;
const GRADED_NO_SURFACE: f32 = -1.0;

// ssro_core::ssro::DenoiseParams plus the image size.
struct DenoiseUniform {
    width: u32,
    height: u32,
    radius_px: u32,
    sigma_depth: f32,
    normal_squarings: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

@group(0) @binding(0) var<uniform> u: DenoiseUniform;
@group(0) @binding(1) var depth_tex: texture_2d<f32>;
@group(0) @binding(2) var normal_tex: texture_2d<f32>;
@group(0) @binding(3) var visibility_tex: texture_2d<f32>;
@group(0) @binding(4) var out_graded: texture_storage_2d<r32float, write>;
@group(0) @binding(5) var<uniform> input: InputDecode;

fn load_depth(x: i32, y: i32) -> f32 {
    return decode_depth(textureLoad(depth_tex, vec2<i32>(x, y), 0).r, input);
}

fn load_normal(x: i32, y: i32) -> vec3<f32> {
    return decode_normal(textureLoad(normal_tex, vec2<i32>(x, y), 0).xyz, input);
}

fn denoise_weight(z_c: f32, n_c: vec3<f32>, z_j: f32, n_j: vec3<f32>) -> f32 {
    let dz = (z_j - z_c) / (u.sigma_depth * z_c);
    let wz = max(1.0 - dz * dz, 0.0);
    var wn = max(dot(n_c, n_j), 0.0);
    for (var i = 0u; i < u.normal_squarings; i++) {
        wn *= wn;
    }
    return wz * wz * wn;
}

fn visible(x: i32, y: i32) -> bool {
    return round(textureLoad(visibility_tex, vec2<i32>(x, y), 0).r * 255.0) == 255.0;
}

fn denoise_pixel(x: i32, y: i32) -> f32 {
    let z_c = load_depth(x, y);
    if (!(z_c > NO_SURFACE)) {
        return GRADED_NO_SURFACE;
    }
    let n_c = normalize(load_normal(x, y));
    let r = i32(u.radius_px);
    var sum = 0.0;
    var wsum = 0.0;
    for (var dy = -r; dy <= r; dy++) {
        for (var dx = -r; dx <= r; dx++) {
            let xx = x + dx;
            let yy = y + dy;
            if (xx < 0 || yy < 0 || xx >= i32(u.width) || yy >= i32(u.height)) {
                continue;
            }
            let z_j = load_depth(xx, yy);
            if (!(z_j > NO_SURFACE)) {
                continue;
            }
            let n_j = normalize(load_normal(xx, yy));
            let wgt = denoise_weight(z_c, n_c, z_j, n_j);
            var v = 0.0;
            if (visible(xx, yy)) {
                v = 1.0;
            }
            sum += wgt * v;
            wsum += wgt;
        }
    }
    if (wsum > 0.0) {
        return sum / wsum;
    }
    if (visible(x, y)) {
        return 1.0;
    }
    return 0.0;
}

@compute @workgroup_size(8, 8)
fn denoise_main(@builtin(global_invocation_id) id: vec3<u32>) {
    if (id.x >= u.width || id.y >= u.height) {
        return;
    }
    textureStore(out_graded, id.xy, vec4<f32>(denoise_pixel(i32(id.x), i32(id.y)), 0.0, 0.0, 1.0));
}

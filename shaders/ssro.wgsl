// ssro.wgsl: the SSRO compute pass. Included after common.wgsl and decode.wgsl.
//
// Inputs are decoded per InputDecode (decode.wgsl). Output: R32Float storage, the
// Visibility code / 255 (1 visible, 0 occluded, 128/255 no surface).

@group(0) @binding(0) var<uniform> c: SsroConstants;
@group(0) @binding(1) var<uniform> input: InputDecode;
@group(0) @binding(2) var depth_tex: texture_2d<f32>;
@group(0) @binding(3) var normal_tex: texture_2d<f32>;
@group(0) @binding(4) var out_visibility: texture_storage_2d<r32float, write>;
// The second depth layer (linear, 0 = none); a 1x1 stand-in when c.layer2 is 0.
@group(0) @binding(5) var depth2_tex: texture_2d<f32>;

// The tables (TileTable, in common.wgsl), as ssro_cpu::lanes::SkipTiles: `window` holds
// windows of SKIP_WINDOW samples, `long` windows of SKIP_LONG_WINDOW (all zero where
// long_enabled is 0). Built by tiles_base and tiles_runs before ssro_main reads them.
struct SkipTiles {
    // 0: no tiles, no skip.
    enabled: u32,
    // 0: no long table (its tiles would be too large for the step).
    long_enabled: u32,
    // The stride of the samples tested first (ssro_gpu::SPARSE_STRIDE where
    // SsroPass::sparse_first is set), a power of two; 0 for none.
    sparse: u32,
    _pad1: u32,
    window: TileTable,
    long: TileTable,
}
@group(0) @binding(6) var<storage, read_write> tiles: array<f32>;
@group(0) @binding(7) var<uniform> skip: SkipTiles;

fn load_depth(x: u32, y: u32) -> f32 {
    return decode_depth(textureLoad(depth_tex, vec2<u32>(x, y), 0).r, input);
}

fn load_depth2(x: u32, y: u32) -> f32 {
    return textureLoad(depth2_tex, vec2<u32>(x, y), 0).r;
}

fn load_normal(x: u32, y: u32) -> vec3<f32> {
    return decode_normal(textureLoad(normal_tex, vec2<u32>(x, y), 0).xyz, input);
}

// A workgroup marches an 8x8 tile of pixels, each run of 8 invocations a 4x2 block of it
// (as ssro_cpu::lanes marches blocks, not rows): where 8 lanes run in lockstep, as on
// lavapipe, neighbouring pixels' marches end more alike than a row's, and a group waits
// for fewer long ones (0.90-0.98 of the time of rows of 8 there). Every run of 32 or 64
// invocations still covers 8x4 or 8x8 pixels, as rows would.
@compute @workgroup_size(64)
fn ssro_main(@builtin(workgroup_id) wg: vec3<u32>, @builtin(local_invocation_index) li: u32) {
    let block = li / 8u;
    let lane = li % 8u;
    let x = wg.x * 8u + (block % 2u) * 4u + lane % 4u;
    let y = wg.y * 8u + (block / 2u) * 2u + lane / 4u;
    if (x >= c.width || y >= c.height) {
        return;
    }
    let code = visibility(x, y, load_normal(x, y), c);
    textureStore(out_visibility, vec2<u32>(x, y), vec4<f32>(f32(code) / 255.0, 0.0, 0.0, 1.0));
}

fn skip_tiles() -> bool {
    return skip.enabled != 0u;
}

fn sparse_stride() -> u32 {
    return skip.sparse;
}

fn long_tiles() -> bool {
    return skip.long_enabled != 0u;
}

fn window_table() -> TileTable {
    return skip.window;
}

fn long_table() -> TileTable {
    return skip.long;
}

fn surface_or_max(z: f32) -> f32 {
    if (z > NO_SURFACE) {
        return z;
    }
    return F32_MAX;
}

// The table that dispatch layer z builds: 0 the usual windows', 1 the long ones' (layer 1
// is dispatched only with long_enabled, and a disabled table has no tiles).
fn tile_table(z: u32) -> TileTable {
    if (z == 0u) {
        return window_table();
    }
    return long_table();
}

// Plane (1, 1) of table id.z: each tile's own nearest depth.
@compute @workgroup_size(8, 8)
fn tiles_base(@builtin(global_invocation_id) id: vec3<u32>) {
    let tt = tile_table(id.z);
    if (id.x >= tt.tiles_w || id.y >= tt.tiles_h) {
        return;
    }
    let t = 1u << tt.shift;
    let x1 = min((id.x + 1u) * t, c.width);
    let y1 = min((id.y + 1u) * t, c.height);
    var m = F32_MAX;
    for (var y = id.y * t; y < y1; y++) {
        for (var x = id.x * t; x < x1; x++) {
            m = min(m, surface_or_max(load_depth(x, y)));
        }
    }
    tiles[tt.offset + id.y * tt.tiles_w + id.x] = m;
}

// The other planes of table id.z, from its plane (1, 1); runs that would leave the
// image are clamped to it (no box in the image reads them), as on the CPU.
@compute @workgroup_size(8, 8)
fn tiles_runs(@builtin(global_invocation_id) id: vec3<u32>) {
    let tt = tile_table(id.z);
    let tw = tt.tiles_w;
    let th = tt.tiles_h;
    if (id.x >= tw || id.y >= th) {
        return;
    }
    let plane = tw * th;
    var acc = array<f32, SKIP_TILE_SPAN>(F32_MAX, F32_MAX, F32_MAX, F32_MAX, F32_MAX);
    for (var b = 0u; b < SKIP_TILE_SPAN; b++) {
        let row = min(id.y + b, th - 1u);
        var run = F32_MAX;
        for (var a = 0u; a < SKIP_TILE_SPAN; a++) {
            run = min(run, tiles[tt.offset + row * tw + min(id.x + a, tw - 1u)]);
            acc[a] = min(acc[a], run);
            if (a > 0u || b > 0u) {
                tiles[tt.offset + (a * SKIP_TILE_SPAN + b) * plane + id.y * tw + id.x] = acc[a];
            }
        }
    }
}

// ssro_cpu::lanes::SkipWindow::test for one march: whether none of samples
// i..i + samples (those below count) can block, by the tiles of table `tt` that hold
// their texels' box, widened by a texel on every side (a compiler may fuse the march's
// and this position's multiply-adds differently), and whether the last of them is
// outside the image. Called only where skip_tiles() holds.
fn skip_window(s: vec2<f32>, d: vec2<f32>, j: f32, i: u32, count: u32, samples: u32, tt: TileTable, sp: SkipPlane, sb: SkipBall, lines: RayLines, c: SsroConstants) -> u32 {
    let first = f32(i);
    let last = min(first + f32(samples - 1u), f32(count) - 1.0);
    let a = floor(s + (first + j) * c.step_px * d);
    let b = floor(s + (last + j) * c.step_px * d);
    let size = vec2<f32>(f32(c.width), f32(c.height));
    let lo = max(min(a, b) - 1.0, vec2<f32>(0.0));
    let hi = min(max(a, b) + 1.0, size - 1.0);
    if (!(lo.x <= hi.x && lo.y <= hi.y)) {
        return SKIP_NONE;
    }
    let lt = vec2<u32>(lo) >> vec2<u32>(tt.shift);
    let span = (vec2<u32>(hi) >> vec2<u32>(tt.shift)) - lt;
    if (span.x >= SKIP_TILE_SPAN || span.y >= SKIP_TILE_SPAN) {
        return SKIP_NONE;
    }
    let plane = tt.tiles_w * tt.tiles_h;
    let zmin = tiles[tt.offset + (span.x * SKIP_TILE_SPAN + span.y) * plane + lt.y * tt.tiles_w + lt.x];
    let proj = constants_projection(c);
    // Low and high pixel rays over the box: v falls as the row grows.
    let low = pixel_center_ndc(u32(lo.x), u32(hi.y), proj);
    let high = pixel_center_ndc(u32(hi.x), u32(lo.y), proj);
    let ux = vec2<f32>(low.x * proj.tx, high.x * proj.tx);
    let vy = vec2<f32>(low.y * proj.ty, high.y * proj.ty);
    if (!region_cannot_block(sp, zmin, ux, vy)
        && !region_outside(sb, zmin, vec2<f32>(lo.x, hi.x), vec2<f32>(lo.y, hi.y), lines)) {
        return SKIP_NONE;
    }
    let inside = b.x >= 0.0 && b.y >= 0.0 && b.x < size.x && b.y < size.y;
    if (!inside) {
        return SKIP_LEAVES;
    }
    return SKIP_TAKEN;
}

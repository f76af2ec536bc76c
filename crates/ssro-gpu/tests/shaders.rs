//! Every WGSL module parses and validates with naga, and the uniform structs have the
//! same layout in WGSL and Rust. No GPU needed.

use std::mem::{offset_of, size_of};

use ssro_core::SsroConstants;
use ssro_gpu::{shaders, InputDecode};

fn parse(name: &str) -> (naga::Module, naga::valid::ModuleInfo) {
    parse_source(name, &shaders::module(name))
}

/// Parses and validates the WGSL `src` of `name.wgsl`, panicking with naga's message.
fn parse_source(name: &str, src: &str) -> (naga::Module, naga::valid::ModuleInfo) {
    let module = naga::front::wgsl::parse_str(src)
        .unwrap_or_else(|e| panic!("{name}.wgsl:\n{}", e.emit_to_string(src)));
    let info = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::empty(),
    )
    .validate(&module)
    .unwrap_or_else(|e| panic!("{name}.wgsl does not validate:\n{}", e.emit_to_string(src)));
    (module, info)
}

#[test]
fn every_shader_parses_and_validates() {
    for (name, _) in shaders::modules() {
        parse(name);
    }
}

#[test]
fn the_examples_shaders_parse_and_validate() {
    // `examples/embed.rs` stands for a user's renderer, but its shader is checked too.
    parse_source("embed", include_str!("../examples/embed.wgsl"));
}

#[test]
fn a_broken_shader_fails_validation() {
    // The check above can fail: one wrong type in the real SSRO module is caught.
    let src = shaders::module("ssro").replace("let len = length(w);", "let len = w;");
    assert_ne!(src, shaders::module("ssro"), "the edit applies");
    let parsed = naga::front::wgsl::parse_str(&src);
    let valid = parsed.ok().and_then(|m| {
        naga::valid::Validator::new(Default::default(), naga::valid::Capabilities::empty())
            .validate(&m)
            .ok()
    });
    assert!(valid.is_none(), "a type error went through");
}

/// `(member name, offset)` of a WGSL struct, and its size.
fn layout(module: &naga::Module, struct_name: &str) -> (Vec<(String, u32)>, u32) {
    let (_, ty) = module
        .types
        .iter()
        .find(|(_, t)| t.name.as_deref() == Some(struct_name))
        .unwrap_or_else(|| panic!("no struct {struct_name}"));
    match &ty.inner {
        naga::TypeInner::Struct { members, span } => (
            members
                .iter()
                .map(|m| (m.name.clone().unwrap(), m.offset))
                .collect(),
            *span,
        ),
        _ => panic!("{struct_name} is not a struct"),
    }
}

#[test]
fn ssro_constants_have_the_same_layout_in_wgsl_and_rust() {
    let (module, _) = parse("ssro");
    let (members, size) = layout(&module, "SsroConstants");
    assert_eq!(size as usize, size_of::<SsroConstants>());
    let rust = [
        ("width", offset_of!(SsroConstants, width)),
        ("height", offset_of!(SsroConstants, height)),
        ("tx", offset_of!(SsroConstants, tx)),
        ("ty", offset_of!(SsroConstants, ty)),
        ("step_px", offset_of!(SsroConstants, step_px)),
        ("max_samples", offset_of!(SsroConstants, max_samples)),
        ("radius", offset_of!(SsroConstants, radius)),
        ("cos_bias", offset_of!(SsroConstants, cos_bias)),
        ("sin_bias", offset_of!(SsroConstants, sin_bias)),
        ("jitter", offset_of!(SsroConstants, jitter)),
        ("seed", offset_of!(SsroConstants, seed)),
        ("cos_margin", offset_of!(SsroConstants, cos_margin)),
        ("sin_margin", offset_of!(SsroConstants, sin_margin)),
        ("thickness", offset_of!(SsroConstants, thickness)),
        (
            "thickness_per_depth",
            offset_of!(SsroConstants, thickness_per_depth),
        ),
        ("edge", offset_of!(SsroConstants, edge)),
        ("dark", offset_of!(SsroConstants, dark)),
        ("layer2", offset_of!(SsroConstants, layer2)),
        ("_pad0", offset_of!(SsroConstants, _pad0)),
        ("_pad1", offset_of!(SsroConstants, _pad1)),
        ("_pad2", offset_of!(SsroConstants, _pad2)),
    ];
    let rust: Vec<(String, u32)> = rust
        .iter()
        .map(|(n, o)| (n.to_string(), *o as u32))
        .collect();
    assert_eq!(members, rust);
}

#[test]
fn input_decode_has_the_same_layout_in_wgsl_and_rust() {
    let (module, _) = parse("ssro");
    let (members, size) = layout(&module, "InputDecode");
    assert_eq!(size as usize, size_of::<InputDecode>());
    let rust = [
        ("depth_mode", offset_of!(InputDecode, depth_mode)),
        ("reversed_z", offset_of!(InputDecode, reversed_z)),
        ("near", offset_of!(InputDecode, near)),
        ("far", offset_of!(InputDecode, far)),
        ("normal_space", offset_of!(InputDecode, normal_space)),
        ("normal_unorm", offset_of!(InputDecode, normal_unorm)),
        ("_pad0", offset_of!(InputDecode, _pad0)),
        ("_pad1", offset_of!(InputDecode, _pad0) + 4),
        ("view_from_world", offset_of!(InputDecode, view_from_world)),
        ("_pad2", offset_of!(InputDecode, _pad1)),
    ];
    let rust: Vec<(String, u32)> = rust
        .iter()
        .map(|(n, o)| (n.to_string(), *o as u32))
        .collect();
    assert_eq!(members, rust);
}

/// The per-pixel functions of `ssro_core::ssro` all exist in WGSL under the same names.
#[test]
fn wgsl_mirrors_the_core_functions_by_name() {
    let (module, _) = parse("ssro");
    let names: Vec<&str> = module
        .functions
        .iter()
        .filter_map(|(_, f)| f.name.as_deref())
        .collect();
    for f in [
        "pixel_center_ndc",
        "reconstruct",
        "on_pixel_ray",
        "project",
        "projection_jacobian",
        "reflection_dir",
        "march_direction",
        "blocking_threshold",
        "is_blocked",
        "pcg_hash",
        "start_offset",
        "march_limit",
        "has_slabs",
        "slab_back_depth",
        "exit_distance",
        "load_depth2",
        "reconstruct_virtual",
        "visibility",
        "cone_half_space",
        "region_cannot_block",
        "ray_lines",
        "skip_ball",
        "region_outside",
        "env_uv",
        "sh9_basis",
        "fresnel_schlick",
        "shade_surface",
    ] {
        assert!(names.contains(&f), "common.wgsl lacks `{f}`");
    }
}

/// A scalar constant of a WGSL module, as f64.
fn constant(module: &naga::Module, name: &str) -> f64 {
    let (_, c) = module
        .constants
        .iter()
        .find(|(_, c)| c.name.as_deref() == Some(name))
        .unwrap_or_else(|| panic!("no constant {name}"));
    match module.global_expressions[c.init] {
        naga::Expression::Literal(naga::Literal::F32(v)) => v as f64,
        naga::Expression::Literal(naga::Literal::U32(v)) => v as f64,
        ref e => panic!("{name} is {e:?}"),
    }
}

#[test]
fn the_skip_constants_and_tile_layout_are_the_cores() {
    use ssro_core::ssro;
    let (module, _) = parse("ssro");
    for (name, rust) in [
        ("SKIP_WINDOW", ssro::SKIP_WINDOW as f64),
        ("SKIP_LONG_WINDOW", ssro::SKIP_LONG_WINDOW as f64),
        ("SKIP_TILE_SPAN", ssro::SKIP_TILE_SPAN as f64),
        ("SKIP_SIN", ssro::SKIP_SIN as f64),
        ("SKIP_COS", ssro::SKIP_COS as f64),
        ("SKIP_FAR_MARGIN", ssro::SKIP_FAR_MARGIN as f64),
        ("SKIP_BALL_SLACK", ssro::SKIP_BALL_SLACK as f64),
        ("EDGE_VISIBLE", ssro::EDGE_VISIBLE as f64),
        ("NO_SURFACE", ssro::NO_SURFACE as f64),
    ] {
        assert_eq!(constant(&module, name), rust, "{name}");
    }
    // The uniform the Rust side writes (`SkipTiles` in ssro-gpu's ssro.rs): two flags, the
    // sparse stride, padding, then two tables of four u32s each, in this order.
    let skip_tiles = [
        "enabled",
        "long_enabled",
        "sparse",
        "_pad1",
        "window",
        "long",
    ];
    let table = ["shift", "tiles_w", "tiles_h", "offset"];
    for (name, want, offsets, bytes) in [
        ("SkipTiles", &skip_tiles[..], &[0, 4, 8, 12, 16, 32][..], 48),
        ("TileTable", &table[..], &[0, 4, 8, 12][..], 16),
    ] {
        let (members, size) = layout(&module, name);
        let names: Vec<&str> = members.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, want, "{name}");
        let got: Vec<u32> = members.iter().map(|m| m.1).collect();
        assert_eq!(got, offsets, "{name}");
        assert_eq!(size, bytes, "{name}");
    }
}

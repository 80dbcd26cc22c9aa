//! The shader interface, defined once: descriptor binding numbers, the constants the
//! shaders switch on, and the frame uniform block's fields.
//!
//! Why one definition: the binding numbers and the block's layout must agree between the
//! Rust that writes descriptors and uniforms and the GLSL that reads them, and a number
//! copied by hand into five shader files drifts. `build.rs` includes this file (it
//! depends on nothing but `core`) and writes `interface.glsl` from it: a `#define` per
//! binding, a `const` per named value, and the `FrameUniforms` block. The shaders
//! `#include "interface.glsl"`; the Rust side uses the same constants, and a test checks
//! that `shading::FrameUniforms` has the std140 offsets of the generated block.

/// Binding numbers of the frame set (set 0 of the gather and of the raster).
pub mod frame {
    pub const UNIFORMS: u32 = 0;
    pub const POSITIONS: u32 = 1;
    pub const NORMALS: u32 = 2;
    pub const ALBEDO: u32 = 3;
    pub const IRRADIANCE: u32 = 4;
    pub const VPLS: u32 = 5;
    pub const DIRECT_SHADOW_MAP: u32 = 6;
    pub const INDIRECT_MAPS: u32 = 7;
    pub const INDIRECT_DEPTH: u32 = 8;
    pub const NEAREST_SAMPLER: u32 = 9;
    pub const VISIBILITY: u32 = 10;
    pub const OBJECT_OF_VERTEX: u32 = 11;
    pub const OBJECT_TRANSFORMS: u32 = 12;
    pub const TEXCOORDS: u32 = 13;
    pub const TEXTURE_RECTS: u32 = 14;
    pub const ATLAS: u32 = 15;
    pub const CLUSTERS: u32 = 16;
    pub const NEAR_RANGES: u32 = 17;
    pub const NEAR_SAMPLES: u32 = 18;
    pub const DIRECT_DEPTH: u32 = 19;
    pub const STEP_EYES: u32 = 20;
    pub const LIGHT_TREE: u32 = 21;
    pub const CUT_LISTS: u32 = 22;
}

/// Binding numbers of the shadow pass's set (shadow_depth.vert).
pub mod shadow {
    pub const POSITIONS: u32 = 0;
    pub const OBJECT_OF_VERTEX: u32 = 1;
    pub const OBJECT_TRANSFORMS: u32 = 2;
}

/// The viewer overlay's set: egui's vertices and its font atlas.
pub mod overlay {
    pub const VERTICES: u32 = 0;
    pub const ATLAS: u32 = 1;
}

/// What the raster shades (`FrameUniforms.mode`).
pub const MODE_DIRECT: u32 = 0;
pub const MODE_INDIRECT: u32 = 1;

/// How the gather estimates indirect visibility (its pipeline's `GATHER_VISIBILITY`).
pub const VIS_NONE: u32 = 0;
pub const VIS_ACCURATE: u32 = 1;
pub const VIS_INTEGRATED: u32 = 2;

/// The specialization constants of the gather's pipelines, by constant id: which
/// visibility method (`VIS_*`), whether clustered, whether the near field is gathered.
/// A setting fixed for a renderer's life is a constant, not a uniform, because lavapipe
/// runs both sides of every branch (it masks lanes, it does not jump): with uniforms,
/// every gather paid for all three visibility methods' code, a 64-way texture switch
/// each, about 430 ms of a 530 ms gather with 185 VPLs on cornell-dense. As constants,
/// the compiler drops the paths a pipeline never takes.
pub mod specialization {
    pub const VISIBILITY: u32 = 0;
    pub const CLUSTERED: u32 = 1;
    pub const NEAR_FIELD: u32 = 2;
}

/// The cut gather's tile: consecutive vertices that share one cut (one workgroup), in
/// sub-blocks of `CUT_TILE / CUT_SUBS` whose bounds decide it, or where they are too
/// loose their quarters' and vertices' bounds (see light_tree.rs).
pub const CUT_TILE: u32 = 128;
pub const CUT_SUBS: u32 = 4;
/// The most words a tile's cut takes in the cut-list buffer, its header (CUT_HEADER)
/// and its list (a count per tree and the nodes) together, though the two lie apart; a
/// tile whose cut would be longer gathers every VPL instead (as one does whose list no
/// longer fits the packed lists: light_tree::CutListLayout).
pub const CUT_LIST: u32 = 65536;
/// A tile's header: where its list starts, the coarse estimate's nodes and the bounds
/// the walk took.
pub const CUT_HEADER: u32 = 3;
/// About how many clusters the coarse cut that estimates each vertex's light takes.
pub const CUT_COARSE: u32 = 64;

/// Consecutive vertices one invocation of the blocked (CPU-device) gathers takes.
pub const BLOCKED_VERTICES: u32 = 8;
// The cut shaders' workgroup sizes are literals (gather_cut_tiled.comp: CUT_TILE,
// gather_cut_blocked.comp: CUT_TILE / BLOCKED_VERTICES): a change here must change them.
const _: () = assert!(CUT_TILE == 128 && CUT_TILE / BLOCKED_VERTICES == 16, "the cut shaders' local_size_x");

/// The most VPLs one dispatch of the full gather loops over. Lavapipe stops a shader's
/// loops silently after 65,535 iterations in all (its guard against endless loops:
/// measured, the full gather was right with 64,808 VPLs in one loop and missed some
/// with 72,909), so more VPLs are gathered in several dispatches, each adding its range;
/// the margin leaves room for the visibility's own loops.
pub const GATHER_CHUNK: u32 = 60_000;

/// Slots of the indirect shadow-map array (binding `INDIRECT_DEPTH`).
pub const MAX_INDIRECT_MAPS: u32 = 64;

/// Every binding, by the name the GLSL macro takes (`BINDING_<SET>_<NAME>`).
pub const BINDINGS: &[(&str, u32)] = &[
    ("FRAME_UNIFORMS", frame::UNIFORMS),
    ("FRAME_POSITIONS", frame::POSITIONS),
    ("FRAME_NORMALS", frame::NORMALS),
    ("FRAME_ALBEDO", frame::ALBEDO),
    ("FRAME_IRRADIANCE", frame::IRRADIANCE),
    ("FRAME_VPLS", frame::VPLS),
    ("FRAME_DIRECT_SHADOW_MAP", frame::DIRECT_SHADOW_MAP),
    ("FRAME_INDIRECT_MAPS", frame::INDIRECT_MAPS),
    ("FRAME_INDIRECT_DEPTH", frame::INDIRECT_DEPTH),
    ("FRAME_NEAREST_SAMPLER", frame::NEAREST_SAMPLER),
    ("FRAME_VISIBILITY", frame::VISIBILITY),
    ("FRAME_OBJECT_OF_VERTEX", frame::OBJECT_OF_VERTEX),
    ("FRAME_OBJECT_TRANSFORMS", frame::OBJECT_TRANSFORMS),
    ("FRAME_TEXCOORDS", frame::TEXCOORDS),
    ("FRAME_TEXTURE_RECTS", frame::TEXTURE_RECTS),
    ("FRAME_ATLAS", frame::ATLAS),
    ("FRAME_CLUSTERS", frame::CLUSTERS),
    ("FRAME_NEAR_RANGES", frame::NEAR_RANGES),
    ("FRAME_NEAR_SAMPLES", frame::NEAR_SAMPLES),
    ("FRAME_DIRECT_DEPTH", frame::DIRECT_DEPTH),
    ("FRAME_STEP_EYES", frame::STEP_EYES),
    ("FRAME_LIGHT_TREE", frame::LIGHT_TREE),
    ("FRAME_CUT_LISTS", frame::CUT_LISTS),
    ("SHADOW_POSITIONS", shadow::POSITIONS),
    ("SHADOW_OBJECT_OF_VERTEX", shadow::OBJECT_OF_VERTEX),
    ("SHADOW_OBJECT_TRANSFORMS", shadow::OBJECT_TRANSFORMS),
    ("OVERLAY_VERTICES", overlay::VERTICES),
    ("OVERLAY_ATLAS", overlay::ATLAS),
];

/// Every specialization constant, by the name its GLSL macro takes (`SPEC_<NAME>`, the
/// constant id).
pub const SPECIALIZATIONS: &[(&str, u32)] = &[
    ("VISIBILITY", specialization::VISIBILITY),
    ("CLUSTERED", specialization::CLUSTERED),
    ("NEAR_FIELD", specialization::NEAR_FIELD),
];

/// The named `uint` constants, as GLSL `const uint` (and `#define` for the array size,
/// which sizes a declaration).
pub const CONSTANTS: &[(&str, u32)] = &[
    ("MODE_DIRECT", MODE_DIRECT),
    ("MODE_INDIRECT", MODE_INDIRECT),
    ("VIS_NONE", VIS_NONE),
    ("VIS_ACCURATE", VIS_ACCURATE),
    ("VIS_INTEGRATED", VIS_INTEGRATED),
    ("CUT_TILE", CUT_TILE),
    ("CUT_HEADER", CUT_HEADER),
    ("GATHER_CHUNK", GATHER_CHUNK),
    ("BLOCKED_VERTICES", BLOCKED_VERTICES),
];

/// A member of the frame uniform block: its GLSL type, name and what it holds.
pub struct UniformField {
    pub glsl_type: &'static str,
    pub name: &'static str,
    pub doc: &'static str,
}

const fn field(glsl_type: &'static str, name: &'static str, doc: &'static str) -> UniformField {
    UniformField { glsl_type, name, doc }
}

/// `FrameUniforms`, in order. Scalars come in fours, so every vec4-sized group starts on
/// a 16-byte boundary and std140 adds no padding the Rust struct would not have.
pub const FRAME_UNIFORMS: &[UniformField] = &[
    field("mat4", "view_proj", "camera, Vulkan clip space"),
    field("mat4", "light_view_proj", "the direct shadow map's projection"),
    field("vec4", "light_position", "xyz"),
    field("vec4", "light_direction", "xyz, unit cone axis"),
    field("vec4", "light_radiance", "rgb = intensity (W/sr) * colour"),
    field("float", "falloff_scale", "spot falloff: t = cos(theta) * scale + offset"),
    field("float", "falloff_offset", ""),
    field("float", "direct_texel_u", "one texel of the direct shadow map (uv)"),
    field("float", "direct_texel_v", ""),
    field("float", "direct_normal_offset", "the direct map's normal offset (m)"),
    field("uint", "vertex_count", ""),
    field("uint", "vpl_count", ""),
    field("uint", "mode", "MODE_DIRECT or MODE_INDIRECT"),
    field("uint", "direct_per_vertex", "1: direct light per vertex (the thesis's), 0: per fragment"),
    field("float", "d_min2", "the VPLs' clamp distance, squared"),
    field(
        "float",
        "near_cut2",
        "squared distance under which a VPL gives nothing (the near field's; 0 = none)",
    ),
    field("float", "near_weight", "weight of one near sample, 1/rays (0: no near field)"),
    field("uint", "indirect_map_count", ""),
    field("uint", "steps", "integrated: S steps between each pair"),
    field("float", "indirect_width", "indirect shadow-map size in texels"),
    field("float", "indirect_height", ""),
    field("uint", "outside_lit", "1: a test outside a map counts as lit"),
    field("uint", "cluster_count", "visibility clusters"),
    field(
        "uint",
        "cut_gather",
        "1: the gather takes a light-tree cut per tile of vertices (its own pipeline; for reports)",
    ),
    field("float", "cut_error", "a cut's error bound per cluster, relative to the vertex's light"),
    field("uint", "cut_list_stride", "words of a tile's header in the cut-list buffer"),
    field("uint", "tree_nodes", "the light forest's nodes"),
    field("uint", "unused_0", "pads the block to a multiple of 16 bytes"),
    field("uint", "unused_1", ""),
];

/// std140 size and alignment of a block member's type (the types the block uses).
pub const fn std140_size_align(glsl_type: &str) -> (usize, usize) {
    match glsl_type.as_bytes() {
        b"mat4" => (64, 16),
        b"vec4" | b"uvec4" => (16, 16),
        b"float" | b"uint" => (4, 4),
        _ => panic!("a block member type the interface does not use"),
    }
}

/// The std140 byte offset of every member of [`FRAME_UNIFORMS`], in order.
pub fn std140_offsets() -> Vec<usize> {
    let mut offset = 0usize;
    FRAME_UNIFORMS
        .iter()
        .map(|f| {
            let (size, align) = std140_size_align(f.glsl_type);
            offset = offset.div_ceil(align) * align;
            let at = offset;
            offset += size;
            at
        })
        .collect()
}

const GENERATED: &str =
    "// Generated by build.rs from src/lightwave/interface.rs: edit that file, not this.\n";

/// The text of `interface.glsl`: the bindings and the constants, for every shader.
pub fn glsl() -> String {
    let mut out = format!("{GENERATED}#ifndef LIGHTWAVE_INTERFACE\n#define LIGHTWAVE_INTERFACE\n\n");
    for (name, binding) in BINDINGS {
        out += &format!("#define BINDING_{name} {binding}\n");
    }
    for (name, id) in SPECIALIZATIONS {
        out += &format!("#define SPEC_{name} {id}\n");
    }
    out += &format!("\n#define MAX_INDIRECT_MAPS {MAX_INDIRECT_MAPS}\n");
    for (name, value) in CONSTANTS {
        out += &format!("const uint {name} = {value}u;\n");
    }
    out + "\n#endif\n"
}

/// The text of `frame_uniforms.glsl`: the frame set's uniform block, `frame`. Apart from
/// [`glsl`] because the shadow pass's set puts a storage buffer at binding 0.
pub fn frame_uniforms_glsl() -> String {
    let mut out = format!(
        "{GENERATED}layout(std140, set = 0, binding = BINDING_FRAME_UNIFORMS) uniform FrameUniforms {{\n"
    );
    for f in FRAME_UNIFORMS {
        let doc = if f.doc.is_empty() { String::new() } else { format!(" // {}", f.doc) };
        out += &format!("    {} {};{doc}\n", f.glsl_type, f.name);
    }
    out + "} frame;\n"
}

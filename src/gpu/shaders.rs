//! SPIR-V compiled by `build.rs` from `shaders-glsl/`, embedded in the binary.
macro_rules! spirv {
    ($name:literal) => {
        include_bytes!(concat!(env!("OUT_DIR"), "/", $name, ".spv"))
    };
}

pub const SHADOW_DEPTH_VERT: &[u8] = spirv!("shadow_depth.vert");
pub const GATHER_TILED_COMP: &[u8] = spirv!("gather_tiled.comp");
pub const GATHER_BLOCKED_COMP: &[u8] = spirv!("gather_blocked.comp");
pub const GATHER_CUT_TILED_COMP: &[u8] = spirv!("gather_cut_tiled.comp");
pub const GATHER_CUT_BLOCKED_COMP: &[u8] = spirv!("gather_cut_blocked.comp");
pub const SHADE_VERT: &[u8] = spirv!("shade.vert");
pub const SHADE_FRAG: &[u8] = spirv!("shade.frag");
pub const OVERLAY_VERT: &[u8] = spirv!("overlay.vert");
pub const OVERLAY_FRAG: &[u8] = spirv!("overlay.frag");

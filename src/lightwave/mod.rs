//! The LightWave technique, one file per idea:
//! - [`vpl`]: the wave of virtual point lights (pure math), and the thesis's volume wave;
//! - [`surface_wave`]: the wave traced into the scene, its VPLs on the surfaces;
//! - [`near_field`]: the surface wave's light from surfaces nearer than d_min, traced;
//! - [`wave`]: the current wave, recomputed only when what it depends on moved;
//! - [`reference`](mod@reference): the CPU reference of the per-vertex math (the tests' oracle);
//! - [`gather_simd`]: the same gather as fast as the CPU runs it (the benchmark's opponent);
//! - [`settings`]: what a frame is asked to do, validated before any Vulkan object;
//! - [`budget`]: the memory a configuration needs, checked before it is allocated;
//! - [`shadows`]: shadow-map projections and the depth-only pass;
//! - [`shading`]: the per-vertex VPL gather and the final raster;
//! - [`light_tree`]: the cut gather's light tree (lightcuts) and its CPU oracle;
//! - [`interface`]: the shader interface (bindings, constants, uniforms), defined once;
//! - [`visibility`]: which VPLs cast indirect shadows, and the CPU reference of V_ind;
//! - [`ground_truth`]: the exact-visibility reference every approximation is judged by;
//! - [`scene_gpu`]: the scene's buffers and texture atlas on the GPU;
//! - [`renderer`]: one frame, the passes in order.
//!
//! The ray casts (the reference's, the surface wave's) go through [`crate::scene::bvh`].
pub mod budget;
pub mod gather_simd;
pub mod ground_truth;
pub mod interface;
pub mod light_tree;
pub mod near_field;
pub mod preflight;
pub mod reference;
pub mod renderer;
pub mod scene_gpu;
pub mod settings;
pub mod shading;
pub mod shadows;
pub mod surface_wave;
pub mod visibility;
pub mod vpl;
pub mod wave;

//! The LightWave technique, one file per idea:
//! - [`vpl`]: the wave of virtual point lights (pure math), and the thesis's volume wave;
//! - [`surface_wave`]: the wave traced into the scene, its VPLs on the surfaces;
//! - [`wave`]: the current wave, recomputed only when what it depends on moved;
//! - [`reference`]: the CPU reference of the per-vertex math (the tests' oracle);
//! - [`settings`]: what a frame is asked to do, validated before any Vulkan object;
//! - [`budget`]: the memory a configuration needs, checked before it is allocated;
//! - [`shadows`]: shadow-map projections and the depth-only pass;
//! - [`shading`]: the per-vertex VPL gather and the final raster;
//! - [`visibility`]: which VPLs cast indirect shadows, and the CPU reference of V_ind;
//! - [`ground_truth`]: the exact-visibility reference every approximation is judged by;
//! - [`scene_gpu`]: the scene's buffers and texture atlas on the GPU;
//! - [`renderer`]: one frame, the passes in order;
//! - [`overlay`]: the viewer's stats and controls panel, drawn on top of a frame;
//! - [`bvh`]: the bounding-volume hierarchy the reference's ray casts go through.
pub mod budget;
pub mod bvh;
pub mod ground_truth;
pub mod overlay;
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

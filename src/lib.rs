//! lightwave: indirect illumination with indirect shadows from waves of virtual point
//! lights, on raw Vulkan.
//!
//! Layers, from the bottom up:
//! - [`gpu`]: the only module with `unsafe` Vulkan calls: the device, the memory ledger,
//!   buffers, images, pipelines, timestamps;
//! - [`scene`]: plain data (meshes, lights, cameras, materials), the built-in scenes,
//!   glTF, and ray casting through the meshes (brute force, and a BVH);
//! - [`lightwave`]: the technique: the VPL waves, the CPU reference, the passes and the
//!   renderer; beside it [`truth`], an independent CPU path tracer that judges it, and
//!   the FLIP image metric;
//! - [`chart`]: PNG line charts and text labels (plotters), for the reports;
//! - [`app`]: the command line and the viewer.
//!
//! Each layer uses only those below it. [`fault`] injects failures for the tests, at any
//! layer.
pub mod app;
pub mod chart;
pub mod fault;
pub mod gpu;
pub mod lightwave;
pub mod scene;
pub mod truth;

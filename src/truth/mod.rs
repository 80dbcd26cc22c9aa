//! The truth: an independent CPU path tracer that every approximation of indirect light
//! in this project (the VPL wave, its gather, the visibility methods) is scored against.
//!
//! What it models, physically and nothing more:
//! - the scene's spot light with KHR_lights_punctual semantics: radiant intensity I
//!   (W/sr) × colour, the squared linear falloff between the cones, the inverse square
//!   law, and a shadow ray for visibility;
//! - Lambertian surfaces, BRDF ρ/π, with ρ the interpolated vertex albedo times the
//!   base-colour texture (sRGB-decoded, bilinear, REPEAT);
//! - paths with next-event estimation to the spot at every vertex and cosine-weighted
//!   continuation about the shading normal, for exactly B indirect bounces (B = 0 is
//!   direct light only) and no Russian roulette, so "B bounces" means the same thing here
//!   as in the renderer's settings;
//! - camera rays through the raster's own view-projection, so a truth picture lines up
//!   with a rendered one pixel for pixel.
//!
//! Why it shares no code with the renderer: a truth that reused the VPL wave, the gather,
//! the visibility tests, the shaders or their material lookup would carry their bugs into
//! the reference, and the comparison would report agreement exactly where both are wrong.
//! It uses only the scene's plain data types, the spot's falloff as the scene defines it,
//! and the BVH (a generic ray-triangle query, tested against brute force on its own);
//! barycentrics, materials, textures, sampling and the estimators are all written here.
//! Its own correctness rests on closed-form cases (`tests.rs`): a plane under the
//! spot, and a closed sphere with the spot at its centre, where every bounce's
//! irradiance is known exactly.
//!
//! Beside it, [`flip`]: the LDR- and HDR-FLIP image difference (NVIDIA's perceptual
//! metric), which scores a picture against the truth's.
mod camera;
pub mod flip;
mod hdr;
mod light;
mod material;
mod path;
mod sampling;
mod vertex;
mod world;

#[cfg(test)]
mod tests;

pub use hdr::{srgb_encode, HdrImage};
pub use path::render;
pub use vertex::{vertex_irradiance, VertexIrradiance};
pub use world::TruthScene;

/// How the paths are traced.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PathOptions {
    /// Indirect bounces B: 0 is direct light only, 1 adds one diffuse bounce. Every path
    /// stops after exactly B.
    pub bounces: u32,
    /// Samples per pixel for [`render`] (stratified over the pixel).
    pub spp: u32,
    /// The same seed gives the same result, whatever the thread count.
    pub seed: u64,
}

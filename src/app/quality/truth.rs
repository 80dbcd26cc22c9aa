//! `compare --truth path`: the independent path tracer's picture and per-vertex indirect
//! irradiance, which every mode of both waves is then scored against.
use super::{CompareArgs, Yardstick};
use crate::app::AppError;
use crate::lightwave::settings::RenderSettings;
use crate::scene::Scene;
use crate::truth::{self, HdrImage, PathOptions, TruthScene};
use glam::Vec3;
use image::RgbaImage;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The largest value each path-tracer flag takes.
pub fn max_of(flag: &str) -> u32 {
    match flag {
        "--bounces" => crate::lightwave::vpl::MAX_VPLS_PER_RAY,
        _ => 65_536,
    }
}

/// What the path tracer is asked for.
pub struct TruthOptions {
    pub paths: PathOptions,
    pub vertex_samples: u32,
}

pub fn options(args: &CompareArgs) -> TruthOptions {
    TruthOptions {
        paths: PathOptions { bounces: args.bounces(), spp: args.spp.unwrap_or(16), seed: args.seed },
        vertex_samples: args.vertex_samples.unwrap_or(1024),
    }
}

/// The truth: a linear picture (and its sRGB encoding, as the renderer's frames are) and
/// the indirect irradiance at every vertex.
pub struct PathTruth {
    pub image: HdrImage,
    pub srgb: RgbaImage,
    pub indirect: Vec<Vec3>,
    bounces: u32,
    spp: u32,
}

impl PathTruth {
    /// Path-traces `scene` at the size of `frame`, with a progress bar, then the
    /// per-vertex irradiance.
    pub fn compute(scene: &Scene, frame: &RenderSettings, o: &TruthOptions) -> Result<PathTruth, AppError> {
        let started = Instant::now();
        let traced = TruthScene::new(scene);
        eprintln!(
            "path tracing the truth: {}x{}, {} spp, {} bounce(s); then {} rays per vertex",
            frame.width, frame.height, o.paths.spp, o.paths.bounces, o.vertex_samples
        );
        let image = truth::render(&traced, &scene.camera, frame.width, frame.height, &o.paths, true);
        let indirect = truth::vertex_irradiance(&traced, o.vertex_samples, &o.paths)
            .into_iter()
            .map(|v| v.indirect)
            .collect();
        eprintln!("  truth done in {:.1} s", started.elapsed().as_secs_f64());
        let srgb = image.to_srgb8();
        Ok(PathTruth { image, srgb, indirect, bounces: o.paths.bounces, spp: o.paths.spp })
    }

    pub fn yardstick(&self) -> Yardstick<'_> {
        Yardstick { image: &self.srgb, irradiance: &self.indirect }
    }

    /// The grid's label for the truth's panel.
    pub fn label(&self) -> String {
        format!("Truth: path traced, {} bounce(s), {} spp", self.bounces, self.spp)
    }

    /// Writes `truth.png` (sRGB) and `truth.pfm` (linear radiance); returns their paths.
    pub fn write(&self, dir: &Path) -> Result<Vec<PathBuf>, AppError> {
        let (png, pfm) = (dir.join("truth.png"), dir.join("truth.pfm"));
        crate::app::output::write_png(&self.srgb, &png)?;
        self.image
            .write_pfm(&pfm)
            .map_err(|e| AppError::Runtime(format!("writing {}: {e}", pfm.display())))?;
        Ok(vec![png, pfm])
    }
}

//! What every table of a sweep shares: how each row is measured ([`BenchOptions`]), the
//! device and the scenes ([`Bench`]), and the progress bar, which counts estimated
//! milliseconds of work ([`estimate_ms`]) rather than rows, because on lavapipe a
//! dense-scene row costs a hundred small ones.
use super::shape;
use crate::app::profile::{measure, Motion, Run, Summary};
use crate::app::AppError;
use crate::gpu::Gpu;
use crate::lightwave::renderer::Renderer;
use crate::lightwave::settings::RenderSettings;
use crate::scene::Scene;
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use std::time::{Duration, Instant};

/// How a sweep measures each row.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct BenchOptions {
    /// Each screen side is divided by this (1: the thesis's sizes; --quick: 4).
    pub screen_divisor: u32,
    pub frames: u32,
    pub warmup: u32,
}

impl BenchOptions {
    pub const FULL: BenchOptions = BenchOptions { screen_divisor: 1, frames: 20, warmup: 3 };
    pub const QUICK: BenchOptions = BenchOptions { screen_divisor: 4, frames: 5, warmup: 1 };

    /// The screen a thesis size runs at (rounded, at least 1×1).
    pub fn screen(&self, (w, h): (u32, u32)) -> (u32, u32) {
        let d = self.screen_divisor.max(1);
        (((w + d / 2) / d).max(1), ((h + d / 2) / d).max(1))
    }

    pub fn run(&self, motion: Motion) -> Run {
        Run { frames: self.frames, warmup: self.warmup, motion }
    }

    /// A sentence for the Markdown headers.
    pub fn describe(&self) -> String {
        let mut s = format!(
            "Per row: {} frame(s) measured after {} warm-up, dynamic (the light moves 1 mm a frame, so \
             everything is recomputed every frame, as in the thesis).",
            self.frames, self.warmup
        );
        if self.screen_divisor > 1 {
            let (w, h) = self.screen((1280, 720));
            s += &format!(
                " Quick: each screen side ÷{} (1280x720 ran at {w}x{h}), shadow maps still 3× the screen; \
                 VPL counts, map counts and steps are the thesis's.",
                self.screen_divisor
            );
        }
        s
    }
}

/// Everything a sweep shares: the device, the options, the scenes and the progress bar.
pub struct Bench {
    pub gpu: Gpu,
    pub options: BenchOptions,
    scenes: Vec<(String, Scene)>,
    progress: Progress,
}

impl Bench {
    /// `progress` counts estimated milliseconds of work ([`estimate_ms`]); tests pass
    /// `ProgressBar::hidden()`.
    pub fn new(gpu: &Gpu, options: BenchOptions, progress: ProgressBar) -> Bench {
        Bench { gpu: gpu.clone(), options, scenes: Vec::new(), progress: Progress::new(progress) }
    }

    /// Replaces the progress bar: the total is only known once every table's rows have
    /// been estimated, which needs the scenes, which need the `Bench`.
    pub fn set_progress(&mut self, progress: ProgressBar) {
        self.progress = Progress::new(progress);
    }

    /// A scene by name: a built-in, or [`shape::REFINED`] (built once, then cached).
    pub fn scene(&mut self, name: &str) -> Result<Scene, AppError> {
        if let Some((_, s)) = self.scenes.iter().find(|(n, _)| n == name) {
            return Ok(s.clone());
        }
        let scene = match name {
            shape::REFINED => shape::refined_cornell()?,
            _ => crate::app::session::load_scene(name)?,
        };
        self.scenes.push((name.to_owned(), scene.clone()));
        Ok(scene)
    }

    /// A renderer of `scene` for `settings`, checked against the device first.
    fn renderer(&self, scene: &Scene, settings: &RenderSettings) -> Result<Renderer, AppError> {
        settings.validate()?;
        settings.check_device_limit(self.gpu.limits().max_image_dimension2_d)?;
        crate::app::session::checked_renderer(&self.gpu, scene.clone(), settings)
    }

    /// Builds a renderer for `settings` and measures it once per motion, in order.
    pub fn measure(
        &mut self,
        scene: &Scene,
        settings: &RenderSettings,
        motions: &[Motion],
        what: &str,
    ) -> Result<Vec<Summary>, AppError> {
        self.progress.start(what);
        let mut renderer = self.renderer(scene, settings)?;
        let summaries = motions
            .iter()
            .map(|&m| measure(&mut renderer, &self.options.run(m)).map(|r| r.summary()))
            .collect::<Result<Vec<_>, _>>()?;
        self.progress.done(estimate_ms(scene, settings, &self.options, motions));
        Ok(summaries)
    }

    /// Builds a renderer for each of `settings` and times them in turns, dynamic: per
    /// round, a block of this bench's frames ÷ `rounds` (rounded down, at least one) on
    /// each renderer, every block after the unmeasured frame each measurement starts
    /// with (no other warm-up), in order in even rounds and in reverse in odd ones, so
    /// that whatever going first costs, each renderer pays it alike. Returns per round
    /// each renderer's median GPU frame ms, in the order of `settings`.
    pub fn measure_in_turns(
        &mut self,
        scene: &Scene,
        settings: &[&RenderSettings],
        rounds: usize,
        what: &str,
    ) -> Result<Vec<Vec<f64>>, AppError> {
        self.progress.start(what);
        let mut renderers =
            settings.iter().map(|s| self.renderer(scene, s)).collect::<Result<Vec<_>, _>>()?;
        let frames = (self.options.frames / rounds.max(1) as u32).max(1);
        let run = Run { frames, warmup: 0, motion: Motion::Dynamic };
        let block = |r: &mut Renderer| measure(r, &run).map(|m| m.summary().gpu_frame.median_ms);
        let medians = (0..rounds)
            .map(|round| {
                let mut medians = vec![0.0; renderers.len()];
                let mut order: Vec<usize> = (0..renderers.len()).collect();
                if !round.is_multiple_of(2) {
                    order.reverse();
                }
                for k in order {
                    medians[k] = block(&mut renderers[k])?;
                }
                Ok(medians)
            })
            .collect::<Result<Vec<_>, AppError>>()?;
        let estimate: u64 =
            settings.iter().map(|s| estimate_ms(scene, s, &self.options, &[Motion::Dynamic])).sum();
        self.progress.done(estimate);
        Ok(medians)
    }

    /// Prints a line above the progress bar (on stdout).
    pub fn print(&self, text: &str) {
        self.progress.bar.suspend(|| println!("{text}"));
    }

    pub fn finish_progress(&self) {
        self.progress.bar.finish_and_clear();
    }
}

/// The progress bar, in estimated milliseconds of work, with its own log line per row
/// when stderr is not a terminal (the bar is then hidden) so that logs show the ETA too.
struct Progress {
    bar: ProgressBar,
    started: Instant,
}

impl Progress {
    fn new(bar: ProgressBar) -> Progress {
        Progress { bar, started: Instant::now() }
    }

    fn start(&self, what: &str) {
        self.bar.set_message(what.to_owned());
    }

    fn done(&self, estimated_ms: u64) {
        self.bar.inc(estimated_ms);
        let (pos, len) = (self.bar.position(), self.bar.length().unwrap_or(0));
        if self.bar.is_hidden() && len > 0 && !self.bar.message().is_empty() {
            let elapsed = self.started.elapsed().as_secs_f64();
            let left = elapsed / pos.max(1) as f64 * len.saturating_sub(pos) as f64;
            eprintln!(
                "[{:>3}%] {} done, {:.0} s elapsed, about {:.0} s left",
                100 * pos / len,
                self.bar.message(),
                elapsed,
                left
            );
        }
    }
}

/// A bar over `total_ms` of estimated work, with the time left.
pub fn progress_bar(total_ms: u64) -> ProgressBar {
    let bar = ProgressBar::new(total_ms.max(1));
    let style = ProgressStyle::with_template(
        "{spinner} {elapsed_precise} [{wide_bar}] {percent:>3}% · about {eta} left · {msg}",
    )
    .expect("a valid template")
    .progress_chars("=> ");
    bar.set_style(style);
    bar.enable_steady_tick(Duration::from_millis(250));
    bar
}

/// A rough lavapipe cost of a row (ms), only to spread the progress bar fairly: the
/// gather grows with vertices × VPLs, the maps with their texels, the raster with pixels.
pub fn estimate_ms(scene: &Scene, s: &RenderSettings, options: &BenchOptions, motions: &[Motion]) -> u64 {
    let (sm_w, sm_h) = s.shadow_map_size();
    let vertices = scene.mesh.vertex_count() as f64;
    let vpls =
        if s.mode.has_indirect() { crate::lightwave::vpl::vpl_count(s.angle, s.vpls_per_ray) } else { 0 };
    let gather = vertices * vpls as f64 * (3e-6 + 1e-7 * s.num_indirect_shadows() as f64);
    let maps = (sm_w * sm_h) as f64 * s.shadow_map_count() as f64 * 4e-6;
    let raster = 5.0 + (s.width * s.height) as f64 * 3e-5;
    let frames = (options.frames + options.warmup) as f64;
    let per_motion: f64 = motions
        .iter()
        .map(|m| match m {
            Motion::Dynamic => frames * (gather + maps + raster),
            Motion::Camera => (frames + 1.0) * raster + gather + maps,
            Motion::Static => raster + gather + maps,
        })
        .sum();
    (per_motion + 800.0) as u64 // + building the renderer (pipelines, scene upload)
}

//! `render --animate light|objects|both`: a short sequence through one renderer, so each
//! frame recomputes only what moved (the light orbits; an object slides and turns).
//!
//! The sequence alternates what moves (with `both`: the light on odd frames, the object
//! on even ones) and ends with a repeat of the frame before it, so the per-frame
//! `recomputed` record shows each case: light only (VPLs, maps, gather), object only
//! (maps, gather), nothing (raster only).
use super::output::OutputFile;
use super::AppError;
use crate::gpu::{Gpu, GpuOptions};
use crate::lightwave::renderer::Recomputed;
use crate::lightwave::settings::RenderSettings;
use crate::scene::Scene;
use glam::{Mat4, Quat, Vec3};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// What moves in an animated sequence.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Animate {
    Light,
    Objects,
    Both,
}

/// One frame of the sequence, for `--json`.
#[derive(Serialize)]
pub struct AnimatedFrame {
    pub frame: usize,
    pub recomputed: Recomputed,
    pub gpu_frame_ms: f64,
    pub output: String,
}

/// How far along its path each mover is at frame `f` of `frames`: (light, object) in
/// whole steps. The last frame repeats the one before it.
pub fn phases(what: Animate, f: usize, frames: usize) -> (usize, usize) {
    let f = if frames >= 2 && f == frames - 1 { f - 1 } else { f };
    match what {
        Animate::Light => (f, 0),
        Animate::Objects => (0, f),
        Animate::Both => (f.div_ceil(2), f / 2),
    }
}

/// The light orbits the scene's vertical axis at its own height (radius: 20% of the
/// scene's width, so a centred light moves too), keeping its direction.
pub fn orbit_light(scene: &Scene, rest: Vec3, step: usize, frames: usize) -> Vec3 {
    let b = scene.bounds();
    let radius = 0.2 * (b.max.x - b.min.x).max(b.max.z - b.min.z);
    let angle = std::f32::consts::TAU * step as f32 / frames.max(1) as f32;
    let center = Vec3::new(b.center().x, rest.y, b.center().z);
    let offset = rest - center;
    let base = if offset.length() > 1e-3 { offset } else { Vec3::X * radius };
    center + Quat::from_rotation_y(angle) * base
}

/// The object that moves: "short-box" if there is one, else the smallest object (the
/// most likely to be a prop rather than the room).
pub fn moving_object(scene: &Scene) -> Option<usize> {
    scene
        .objects
        .iter()
        .position(|o| o.name == "short-box")
        .or_else(|| (0..scene.objects.len()).min_by_key(|&i| scene.objects[i].vertex_count))
}

/// The mover's transform: it slides sideways and turns about its own vertical axis.
pub fn object_path(scene: &Scene, object: usize, step: usize, frames: usize) -> Mat4 {
    let o = &scene.objects[object];
    let centre = crate::scene::Aabb::from_points(
        scene.mesh.positions[o.first_vertex..o.first_vertex + o.vertex_count].iter().copied(),
    )
    .center();
    let t = step as f32 / frames.max(1) as f32;
    let slide = Vec3::X * 0.25 * (std::f32::consts::TAU * t).sin();
    let turn = Quat::from_rotation_y(std::f32::consts::FRAC_PI_2 * t);
    Mat4::from_translation(centre + slide) * Mat4::from_quat(turn) * Mat4::from_translation(-centre)
}

/// An animated sequence, as `render --animate` asks for it.
pub struct Sequence {
    pub what: Animate,
    pub frames: usize,
    /// Where frame_000.png, frame_001.png, ... go (required).
    pub out_dir: Option<PathBuf>,
    pub json: bool,
}

pub fn run(
    args: &Sequence,
    scene: Scene,
    settings: RenderSettings,
    options: &GpuOptions,
) -> Result<(), AppError> {
    let dir = args
        .out_dir
        .clone()
        .ok_or_else(|| AppError::Input("--animate needs --out-dir DIR (where the frames go)".into()))?;
    std::fs::create_dir_all(&dir)
        .map_err(|e| AppError::Input(format!("cannot create --out-dir {}: {e}", dir.display())))?;
    let frames = args.frames;
    if !(1..=10_000).contains(&frames) {
        return Err(AppError::Input(format!("--frames {frames} is out of range: use 1..=10000")));
    }
    let gpu = Gpu::new(options)?;
    let counts = gpu.validation();
    let result = sequence(&gpu, scene, settings, args.what, frames, &dir);
    drop(gpu);
    let records = result?;
    super::emit(args.json, &records, |records| {
        for r in records {
            println!(
                "frame {:>3}: {:>9.3} ms GPU, recomputed {:?} -> {}",
                r.frame, r.gpu_frame_ms, r.recomputed, r.output
            );
        }
    })?;
    super::check_validation(counts.errors())
}

fn sequence(
    gpu: &Gpu,
    scene: Scene,
    settings: RenderSettings,
    what: Animate,
    frames: usize,
    dir: &Path,
) -> Result<Vec<AnimatedFrame>, AppError> {
    let rest_light = scene.light.position;
    let mover = moving_object(&scene);
    let mut renderer = super::session::checked_renderer(gpu, scene, &settings)?;
    let mut records = Vec::with_capacity(frames);
    for f in 0..frames {
        let (light_step, object_step) = phases(what, f, frames);
        renderer.scene.light.position = orbit_light(&renderer.scene, rest_light, light_step, frames);
        if let Some(o) = mover {
            renderer.scene.objects[o].transform = object_path(&renderer.scene, o, object_step, frames);
        }
        let report = renderer.render()?;
        let path: PathBuf = dir.join(format!("frame_{f:03}.png"));
        OutputFile::create(&path)?.write_png(&renderer.read_color())?;
        records.push(AnimatedFrame {
            frame: f,
            recomputed: report.recomputed,
            gpu_frame_ms: report.gpu_frame_ms,
            output: path.display().to_string(),
        });
    }
    Ok(records)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_alternates_light_and_object_and_ends_on_a_repeat() {
        let steps: Vec<(usize, usize)> = (0..6).map(|f| phases(Animate::Both, f, 6)).collect();
        assert_eq!(steps, [(0, 0), (1, 0), (1, 1), (2, 1), (2, 2), (2, 2)]);
        assert_eq!(phases(Animate::Light, 3, 5), (3, 0));
        assert_eq!(phases(Animate::Light, 4, 5), (3, 0));
    }

    #[test]
    fn the_object_path_starts_at_rest_and_the_orbit_keeps_the_height() {
        let scene = crate::scene::builtin("cornell").unwrap();
        let o = moving_object(&scene).unwrap();
        assert_eq!(scene.objects[o].name, "short-box");
        assert!(object_path(&scene, o, 0, 10).abs_diff_eq(Mat4::IDENTITY, 1e-6));
        let p = orbit_light(&scene, scene.light.position, 3, 10);
        assert!((p.y - scene.light.position.y).abs() < 1e-6 && p.distance(scene.light.position) > 0.1);
    }
}

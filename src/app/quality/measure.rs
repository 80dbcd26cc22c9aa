//! Rendering every mode and timing it: the GPU modes by their GPU frame time, the
//! reference by the CPU time of its ray casts (it has no GPU gather to time).
use super::modes::{clustered, label};
use crate::app::session::checked_renderer;
use crate::app::AppError;
use crate::gpu::Gpu;
use crate::lightwave::settings::{Mode, RenderSettings};
use crate::scene::Scene;
use glam::Vec3;
use image::RgbaImage;

/// What one mode produced and cost.
pub(super) struct Measured {
    pub(super) settings: RenderSettings,
    pub(super) image: RgbaImage,
    /// Per-vertex V·E_ind (zero for direct, which has no indirect light).
    pub(super) irradiance: Vec<Vec3>,
    /// GPU ms per frame; for the reference, the CPU ms of its frame (the ray casts).
    pub(super) cost_ms: f64,
    pub(super) memory_bytes: u64,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Renders one mode: a first frame, then `frames` more with everything recomputed.
fn measure(gpu: &Gpu, scene: &Scene, s: &RenderSettings, frames: u32) -> Result<Measured, AppError> {
    s.check_device_limit(gpu.limits().max_image_dimension2_d)?;
    let mut renderer = checked_renderer(gpu, scene.clone(), s)?;
    let first = renderer.render()?;
    let cost_ms = if s.mode == Mode::Reference {
        first.cpu_ms
    } else {
        let mut times = vec![first.gpu_frame_ms];
        for _ in 0..frames {
            renderer.invalidate();
            times.push(renderer.render()?.gpu_frame_ms);
        }
        median(times)
    };
    let irradiance = if s.mode.has_indirect() {
        renderer.read_irradiance()?
    } else {
        vec![Vec3::ZERO; scene.mesh.vertex_count()]
    };
    Ok(Measured {
        settings: s.clone(),
        image: renderer.read_color(),
        irradiance,
        cost_ms,
        memory_bytes: gpu.ledger().total_bytes,
    })
}

/// Every mode, on one device; clustered modes the renderer refuses are left out with a
/// note (the estimator may not be built), any other failure ends the command.
pub(super) fn measure_all(
    gpu: &Gpu,
    scene: &Scene,
    all: &[RenderSettings],
    frames: u32,
) -> Result<Vec<Measured>, AppError> {
    let mut measured = Vec::new();
    for s in all {
        match measure(gpu, scene, s, frames) {
            Ok(m) => {
                let clock = if s.mode == Mode::Reference { "CPU" } else { "GPU" };
                eprintln!("  {:<40} {:>10.1} ms ({clock})", label(s), m.cost_ms);
                measured.push(m);
            }
            Err(e) if clustered(s) => eprintln!("  skipping {}: {}", label(s), e.message()),
            Err(e) => return Err(e),
        }
    }
    Ok(measured)
}

//! Shared test helpers: a validated device, the renderer, and geometric pixel lookups.
#![allow(dead_code)]

use glam::{Vec3, Vec4Swizzles};
use lightwave::gpu::{Gpu, GpuOptions};
use lightwave::lightwave::renderer::Renderer;
use lightwave::lightwave::settings::RenderSettings;
use lightwave::lightwave::visibility::DepthMap;
use lightwave::scene::{raycast, Scene};

/// A small frame: 320×180, shadow map 3× (960×540).
pub fn small_settings() -> RenderSettings {
    RenderSettings { width: 320, height: 180, ..Default::default() }
}

/// Opens a device with validation (core + synchronization), builds a renderer, runs `f`,
/// tears everything down, and asserts the layer reported no error, leaks included
/// (those are reported at vkDestroyDevice, i.e. after `f`).
pub fn with_renderer<R>(scene: Scene, settings: RenderSettings, f: impl FnOnce(&mut Renderer) -> R) -> R {
    let gpu =
        Gpu::new(&GpuOptions { validate: true, ..Default::default() }).expect("a Vulkan device (lavapipe)");
    let counts = gpu.validation();
    let result = {
        let mut renderer = Renderer::new(&gpu, scene, settings).expect("renderer");
        f(&mut renderer)
    };
    assert_eq!(gpu.ledger().allocations.len(), 0, "every allocation is freed with its resource");
    drop(gpu);
    assert_eq!(counts.errors(), 0, "validation errors: {:#?}", counts.first_errors());
    result
}

/// The pixel (x, y) a world point projects to, if on screen and in front of the camera.
pub fn project_to_pixel(scene: &Scene, settings: &RenderSettings, p: Vec3) -> Option<(u32, u32)> {
    let aspect = settings.width as f32 / settings.height as f32;
    let clip = scene.camera.view_projection(aspect) * p.extend(1.0);
    if clip.w <= 0.0 {
        return None;
    }
    let ndc = clip.xyz() / clip.w;
    let x = (ndc.x * 0.5 + 0.5) * settings.width as f32;
    let y = (ndc.y * 0.5 + 0.5) * settings.height as f32;
    let inside = (0.0..settings.width as f32).contains(&x) && (0.0..settings.height as f32).contains(&y);
    inside.then_some((x as u32, y as u32))
}

/// The camera ray through the centre of pixel (x, y).
pub fn pixel_ray(scene: &Scene, settings: &RenderSettings, x: u32, y: u32) -> (Vec3, Vec3) {
    let aspect = settings.width as f32 / settings.height as f32;
    let inv = scene.camera.view_projection(aspect).inverse();
    let ndc_x = (x as f32 + 0.5) / settings.width as f32 * 2.0 - 1.0;
    let ndc_y = (y as f32 + 0.5) / settings.height as f32 * 2.0 - 1.0;
    let far = inv.project_point3(Vec3::new(ndc_x, ndc_y, 1.0));
    let origin = scene.camera.position;
    (origin, (far - origin).normalize())
}

/// Whether the camera sees `p` unobstructed (nothing between the eye and p).
pub fn camera_sees(scene: &Scene, p: Vec3) -> bool {
    !raycast::occluded(&scene.mesh, scene.camera.position, p, 2e-3)
}

/// Whether the spot light reaches `p` unobstructed.
pub fn light_sees(scene: &Scene, p: Vec3) -> bool {
    !raycast::occluded(&scene.mesh, scene.light.position, p, 2e-3)
}

/// Mean RGB (0..255) of the 3×3 block around (x, y).
pub fn mean_rgb(image: &image::RgbaImage, (x, y): (u32, u32)) -> Vec3 {
    let mut sum = Vec3::ZERO;
    let mut n = 0.0;
    for dy in -1i32..=1 {
        for dx in -1i32..=1 {
            let (px, py) = (x as i32 + dx, y as i32 + dy);
            if px >= 0 && py >= 0 && (px as u32) < image.width() && (py as u32) < image.height() {
                let p = image.get_pixel(px as u32, py as u32);
                sum += Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32);
                n += 1.0;
            }
        }
    }
    sum / n
}

/// Vertex indices of the named object.
pub fn object_vertices(scene: &Scene, name: &str) -> Vec<u32> {
    let o = scene.object(name).unwrap_or_else(|| panic!("object {name}"));
    let mut v: Vec<u32> = (o.first_triangle..o.first_triangle + o.triangle_count)
        .flat_map(|t| scene.mesh.triangle(t))
        .collect();
    v.sort_unstable();
    v.dedup();
    v
}

/// Waits for `child` at most `limit`, polling; past it the child is killed and reaped.
/// The exit status, or `None` for a child that hung.
pub fn wait_or_kill(
    child: &mut std::process::Child,
    limit: std::time::Duration,
) -> Option<std::process::ExitStatus> {
    let started = std::time::Instant::now();
    loop {
        if let Some(status) = child.try_wait().expect("poll the child") {
            return Some(status);
        }
        if started.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            return None;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
}

/// Runs the binary with `args`: (exit code, or -1 for a signal; stdout; stderr).
pub fn lightwave(args: &[&str]) -> (i32, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_lightwave"))
        .args(args)
        .output()
        .expect("run lightwave");
    let text = |b: &[u8]| String::from_utf8_lossy(b).into_owned();
    (out.status.code().unwrap_or(-1), text(&out.stdout), text(&out.stderr))
}

/// Runs the binary with the Vulkan loader pointed at a driver manifest that does not
/// exist: no device at all.
pub fn lightwave_without_driver(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_lightwave"))
        .args(args)
        .env("VK_ICD_FILENAMES", "/nonexistent/icd.json")
        .env("VK_DRIVER_FILES", "/nonexistent/icd.json")
        .output()
        .expect("run lightwave")
}

/// The near field's CPU oracle for the renderer's last frame: per vertex, the least and
/// the most near-field irradiance the gather may add (they differ only where a shadow
/// test of the direct map is ambiguous). Zero without the near field.
pub fn near_field_bounds(r: &Renderer) -> Vec<(glam::Vec3, glam::Vec3)> {
    let vertices = r.scene.mesh.vertex_count();
    if !r.settings.uses_near_field() {
        return vec![(glam::Vec3::ZERO, glam::Vec3::ZERO); vertices];
    }
    let depths = r.read_direct_shadow_map().expect("direct shadow map readback");
    let direct = r.direct_depth_map(&depths);
    lightwave::lightwave::near_field::near_irradiance_bounds(r.near_field(), &r.scene.light, &direct)
}

/// The CPU's view of the indirect maps the GPU rendered: read-back depths with the
/// projections and offsets the shader used.
pub fn depth_maps<'a>(
    r: &Renderer,
    depths: &'a [Vec<f32>],
) -> Vec<lightwave::lightwave::visibility::DepthMap<'a>> {
    let ind = r.indirect_maps();
    depths
        .iter()
        .enumerate()
        .map(|(i, d)| DepthMap {
            view_proj: ind.projections[i].view_proj(),
            eye: ind.projections[i].eye(),
            depth_range: (ind.projections[i].near, ind.projections[i].far),
            normal_offset: ind.normal_offset(i),
            width: ind.maps[i].width,
            height: ind.maps[i].height,
            depths: d,
        })
        .collect()
}

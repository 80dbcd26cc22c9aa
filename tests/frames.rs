//! Frames in flight and dirty tracking: what each frame recomputes, that a static frame
//! leaves the maps untouched, that moving things changes them, all under validation
//! (core + synchronization: two frames in flight share the maps and per-vertex buffers).
mod common;

use common::with_renderer;
use glam::{Mat4, Vec3};
use lightwave::lightwave::renderer::{pass, Recomputed};
use lightwave::lightwave::settings::{Mode, RenderSettings, Wave};
use lightwave::scene::builtin;

fn small(mode: Mode) -> RenderSettings {
    RenderSettings {
        width: 160,
        height: 90,
        sm_ratio: 1.0,
        mode,
        indirect_shadow_maps: 4,
        angle: 30,
        ..Default::default()
    }
}

/// The first frame, or one after an object moved (with the surface wave's near field).
const EVERYTHING: Recomputed =
    Recomputed { vpls: true, near_field: true, shadow_maps: true, gather: true, shading: true };
/// The light moved: the near field depends on the geometry alone, so it is reused.
const LIGHT_MOVED: Recomputed = Recomputed { near_field: false, ..EVERYTHING };
const NOTHING: Recomputed =
    Recomputed { vpls: false, near_field: false, shadow_maps: false, gather: false, shading: false };
/// Only the camera moved: the lighting is reused, the picture is shaded again.
const RASTER_ONLY: Recomputed = Recomputed { shading: true, ..NOTHING };

#[test]
fn a_moving_light_recomputes_everything_every_frame_with_two_frames_in_flight() {
    let reports = with_renderer(builtin("cornell").unwrap(), small(Mode::Accurate), |r| {
        let mut reports = Vec::new();
        for i in 0..6 {
            r.scene.light.position.x = -0.3 + 0.1 * i as f32;
            reports.extend(r.submit().unwrap());
        }
        reports.extend(r.finish().unwrap());
        reports
    });
    assert_eq!(reports.iter().map(|r| r.frame).collect::<Vec<_>>(), (0..6).collect::<Vec<_>>());
    for r in &reports {
        let expected = if r.frame == 0 { EVERYTHING } else { LIGHT_MOVED };
        assert_eq!(r.recomputed, expected, "frame {}", r.frame);
        for p in pass::ALL {
            assert!(r.pass_ms(p).is_some_and(|ms| ms >= 0.0), "frame {}: pass {p} timed", r.frame);
        }
        let sum: f64 = r.passes.iter().map(|p| p.ms).sum();
        assert!((sum - r.gpu_frame_ms).abs() < 1e-9 && r.cpu_ms > 0.0);
    }
}

#[test]
fn a_static_frame_recomputes_nothing_and_leaves_the_maps_untouched() {
    with_renderer(builtin("cornell").unwrap(), small(Mode::Integrated), |r| {
        let first = r.render().unwrap();
        assert_eq!(first.recomputed, EVERYTHING);
        let maps_before = (r.read_direct_shadow_map().unwrap(), r.read_indirect_shadow_maps().unwrap());
        let image_before = r.read_color();
        let second = r.render().unwrap();
        assert_eq!(second.recomputed, NOTHING);
        // Only the readback ran: the colour target still holds the same picture.
        let ran: Vec<&str> = second.passes.iter().map(|p| p.pass.as_str()).collect();
        assert_eq!(ran, [pass::READBACK]);
        assert_eq!(
            (r.read_direct_shadow_map().unwrap(), r.read_indirect_shadow_maps().unwrap()),
            maps_before
        );
        assert_eq!(r.read_color(), image_before, "the same inputs give the same picture");
    });
}

#[test]
fn a_moving_camera_reshades_with_the_lighting_it_had_and_back_again_gives_the_same_picture() {
    with_renderer(builtin("cornell").unwrap(), small(Mode::Accurate), |r| {
        r.render().unwrap();
        let (maps, irradiance, picture) =
            (r.read_indirect_shadow_maps().unwrap(), r.read_irradiance().unwrap(), r.read_color());
        let home = r.scene.camera;
        // Sideways by 10 cm, target too: the whole picture shifts, the lighting cannot.
        r.scene.camera.position.x += 0.1;
        r.scene.camera.target.x += 0.1;
        let moved = r.render().unwrap();
        assert_eq!(moved.recomputed, RASTER_ONLY);
        let ran: Vec<&str> = moved.passes.iter().map(|p| p.pass.as_str()).collect();
        assert_eq!(ran, [pass::FINAL, pass::READBACK]);
        assert_ne!(r.read_color(), picture, "a camera 10 cm to the side sees another picture");
        assert_eq!(
            (r.read_indirect_shadow_maps().unwrap(), r.read_irradiance().unwrap()),
            (maps, irradiance)
        );
        r.scene.camera = home;
        let back = r.render().unwrap();
        assert_eq!(back.recomputed, RASTER_ONLY);
        assert_eq!(r.read_color(), picture, "the same camera over the same lighting: the same picture");
    });
}

/// The light moves: everything is recomputed. Then an object moves: new maps and a new
/// gather, and new VPLs only for the surface wave, whose rays land on the objects.
fn light_then_object_moves(wave: Wave) {
    let settings = RenderSettings { wave, ..small(Mode::Accurate) };
    with_renderer(builtin("cornell").unwrap(), settings, |r| {
        r.render().unwrap();
        let direct_before = r.read_direct_shadow_map().unwrap();
        r.scene.light.position += Vec3::new(0.2, 0.0, 0.1);
        let moved = r.render().unwrap();
        let near_field = r.settings.uses_near_field();
        assert_eq!(moved.recomputed, LIGHT_MOVED);
        assert_eq!(moved.near_field_cpu_ms, 0.0, "the near field is reused when the light moves");
        assert_ne!(r.read_direct_shadow_map().unwrap(), direct_before, "the direct map follows the light");
        let tall = r.scene.objects.iter().position(|o| o.name == "tall-box").unwrap();
        let (maps_before, vpls_before) = (r.read_indirect_shadow_maps().unwrap(), r.vpls().to_vec());
        r.scene.objects[tall].transform = Mat4::from_translation(Vec3::new(0.3, 0.0, 0.2));
        let slid = r.render().unwrap();
        let surface = wave == Wave::Surface;
        assert_eq!(slid.recomputed, Recomputed { vpls: surface, near_field, ..EVERYTHING });
        assert_eq!(
            slid.near_field_cpu_ms > 0.0,
            near_field,
            "an object moved: the near field is traced again"
        );
        assert_eq!(r.vpls() != vpls_before.as_slice(), surface, "{wave:?}");
        assert_ne!(r.read_indirect_shadow_maps().unwrap(), maps_before, "the maps see the box elsewhere");
    });
}

#[test]
fn moving_the_light_changes_the_maps_and_moving_an_object_keeps_the_volume_waves_vpls() {
    light_then_object_moves(Wave::Volume);
}

#[test]
fn moving_an_object_retraces_the_surface_wave() {
    light_then_object_moves(Wave::Surface);
}

#[test]
fn a_moved_object_is_drawn_where_its_transform_puts_it() {
    // The GPU applies the transform: a box raised by 0.5 m shows its top 0.5 m higher in
    // the direct shadow map's depth, straight below the light.
    let scene = builtin("cornell").unwrap();
    let short = scene.objects.iter().position(|o| o.name == "short-box").unwrap();
    let (depth_rest, depth_raised, projection) = with_renderer(scene, small(Mode::Direct), |r| {
        r.render().unwrap();
        let rest = r.read_direct_shadow_map().unwrap();
        r.scene.objects[short].transform = Mat4::from_translation(Vec3::Y * 0.5);
        r.render().unwrap();
        (rest, r.read_direct_shadow_map().unwrap(), r.light_projection())
    });
    // The short box's top centre, at rest and raised (its footprint centre is ~(0.35, 0.3)).
    let top = Vec3::new(0.35, 0.6, 0.3);
    let (w, h) = small(Mode::Direct).shadow_map_size();
    let sample = |depths: &[f32], p: Vec3| {
        let uvz = projection.project(p);
        depths[((uvz.y * h as f32) as u32 * w + (uvz.x * w as f32) as u32) as usize]
    };
    let rest = projection.linear_depth(sample(&depth_rest, top));
    let raised = projection.linear_depth(sample(&depth_raised, top + Vec3::Y * 0.5));
    // Depth along the axis (straight down) shrinks by the lift, within a texel's slope.
    assert!((rest - raised - 0.5).abs() < 0.02, "rest {rest}, raised {raised}");
}

#[test]
fn a_frame_begun_but_never_submitted_is_dropped_at_once() {
    // begin() resets the fence; if nothing is then submitted (a failure or a panic
    // between the two), that fence never signals, and a drop that waited for it blocked
    // forever. A watchdog ends the process if it does (a test cannot time itself out).
    use lightwave::gpu::{Frame, Gpu, GpuOptions};
    let done = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let watched = done.clone();
    std::thread::spawn(move || {
        std::thread::sleep(std::time::Duration::from_secs(20));
        if !watched.load(std::sync::atomic::Ordering::SeqCst) {
            eprintln!("dropping a frame that was never submitted hung");
            std::process::exit(1);
        }
    });
    let gpu = Gpu::new(&GpuOptions { validate: true, ..Default::default() }).expect("a Vulkan device");
    let counts = gpu.validation();
    let started = std::time::Instant::now();
    {
        let frame = Frame::new(&gpu).unwrap();
        frame.begin().unwrap();
        assert!(frame.is_done(), "nothing is in flight");
        frame.wait().unwrap();
        // Dropped here without a submit.
    }
    assert!(started.elapsed().as_secs_f64() < 5.0, "took {:?}", started.elapsed());
    done.store(true, std::sync::atomic::Ordering::SeqCst);
    drop(gpu);
    assert_eq!(counts.errors(), 0, "validation errors: {:#?}", counts.first_errors());
}

//! The headless renderer, direct light: image properties derived from the scene's geometry,
//! the shadow map against the CPU's projection, and the memory ledger.
mod common;

use common::{
    camera_sees, light_sees, mean_rgb, object_vertices, project_to_pixel, small_settings, with_renderer,
};
use glam::Vec3;
use lightwave::lightwave::settings::{Mode, RenderSettings};
use lightwave::scene::{builtin, raycast, Scene};

fn direct_settings() -> RenderSettings {
    RenderSettings { mode: Mode::Direct, ..small_settings() }
}

fn luminance(c: Vec3) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

/// Floor vertices the camera sees, away from the boxes, split by whether the spot reaches
/// them (by casting rays against the scene's triangles: an independent oracle).
fn floor_vertices_lit_and_shadowed(scene: &Scene) -> (Vec<Vec3>, Vec<Vec3>) {
    let mut lit = Vec::new();
    let mut shadowed = Vec::new();
    for v in object_vertices(scene, "floor") {
        let p = scene.mesh.positions[v as usize] + Vec3::Y * 1e-3;
        if !camera_sees(scene, p) {
            continue;
        }
        // Inside the cone only, so "shadowed" means blocked, not outside the spot.
        let to_p = (p - scene.light.position).normalize();
        if scene.light.angular_falloff(to_p) < 0.99 {
            continue;
        }
        if light_sees(scene, p) {
            lit.push(p)
        } else {
            shadowed.push(p)
        }
    }
    (lit, shadowed)
}

#[test]
fn floor_below_the_light_is_brighter_than_floor_the_tall_box_shadows() {
    let scene = builtin("cornell").unwrap();
    let settings = direct_settings();
    let image = with_renderer(scene.clone(), settings.clone(), |r| {
        r.render().unwrap();
        r.read_color()
    });
    let (lit, shadowed) = floor_vertices_lit_and_shadowed(&scene);
    assert!(!shadowed.is_empty() && !lit.is_empty(), "the geometry has both lit and shadowed floor");
    // The lit floor point nearest the light's foot (the foot itself hides behind the short
    // box from this camera): near-normal incidence, full spot intensity, nothing between.
    let foot = Vec3::new(scene.light.position.x, 0.0, scene.light.position.z);
    let nearest = lit.iter().min_by(|a, b| a.distance(foot).total_cmp(&b.distance(foot))).unwrap();
    let below = project_to_pixel(&scene, &settings, *nearest).unwrap();
    // Take shadowed points at least two cells inside the shadow: neighbours also shadowed.
    let deep: Vec<Vec3> = shadowed
        .iter()
        .copied()
        .filter(|p| {
            [Vec3::X, -Vec3::X, Vec3::Z, -Vec3::Z].iter().all(|d| !light_sees(&scene, *p + *d * 0.08))
        })
        .collect();
    assert!(!deep.is_empty());
    let bright = luminance(mean_rgb(&image, below));
    for p in deep {
        let px = project_to_pixel(&scene, &settings, p).unwrap();
        let dark = luminance(mean_rgb(&image, px));
        assert!(dark * 4.0 < bright, "shadowed floor at {p} ({dark}) vs below the light ({bright})");
    }
}

#[test]
fn coloured_walls_are_dominated_by_their_colour() {
    let scene = builtin("cornell").unwrap();
    let settings = RenderSettings { mode: Mode::IndirectNoShadows, ..small_settings() };
    let image = with_renderer(scene.clone(), settings.clone(), |r| {
        r.render().unwrap();
        r.read_color()
    });
    for (wall, channel) in [("left-wall", 0usize), ("right-wall", 1usize)] {
        let mut checked = 0;
        for v in object_vertices(&scene, wall) {
            let p = scene.mesh.positions[v as usize];
            // Stay off the wall's edges, where a pixel may show the neighbouring wall.
            if p.y < 0.15 || p.y > 1.85 || p.z < -0.85 || p.z > 0.85 || !camera_sees(&scene, p) {
                continue;
            }
            let Some(px) = project_to_pixel(&scene, &settings, p) else { continue };
            let c = mean_rgb(&image, px);
            let (own, others) = (c[channel], [c.x, c.y, c.z]);
            assert!(own > 0.0, "{wall} at {p} is black");
            for (i, o) in others.iter().enumerate() {
                if i != channel {
                    assert!(own > *o, "{wall} at {p}: {c} is not dominated by channel {channel}");
                }
            }
            checked += 1;
        }
        assert!(checked > 20, "{wall}: only {checked} samples");
    }
}

#[test]
fn pixels_outside_the_box_are_black() {
    let scene = builtin("cornell").unwrap();
    let settings = RenderSettings { mode: Mode::IndirectNoShadows, ..small_settings() };
    let image = with_renderer(scene.clone(), settings.clone(), |r| {
        r.render().unwrap();
        r.read_color()
    });
    let mut misses = 0;
    for y in (0..settings.height).step_by(6) {
        for x in (0..settings.width).step_by(6) {
            // A pixel is "outside" when its ray and its neighbours' rays all miss every
            // triangle (the neighbours guard against edge pixels).
            let all_miss = [(0i32, 0i32), (-1, 0), (1, 0), (0, -1), (0, 1)].iter().all(|(dx, dy)| {
                let (px, py) = ((x as i32 + dx).max(0) as u32, (y as i32 + dy).max(0) as u32);
                let (o, d) = common::pixel_ray(
                    &scene,
                    &settings,
                    px.min(settings.width - 1),
                    py.min(settings.height - 1),
                );
                raycast::cast(&scene.mesh, o, d, 100.0).is_none()
            });
            if all_miss {
                misses += 1;
                assert_eq!(image.get_pixel(x, y).0[..3], [0, 0, 0], "pixel ({x}, {y}) sees nothing");
            }
        }
    }
    assert!(misses > 50, "the test covers the background ({misses} samples)");
}

#[test]
fn stored_shadow_map_depth_equals_the_cpu_projection() {
    let scene = builtin("cornell").unwrap();
    let settings = direct_settings();
    let (depths, projection) = with_renderer(scene.clone(), settings.clone(), |r| {
        r.render().unwrap();
        (r.read_direct_shadow_map().unwrap(), r.light_projection())
    });
    let (w, h) = settings.shadow_map_size();
    assert_eq!(depths.len(), (w * h) as usize);
    let (lit, _) = floor_vertices_lit_and_shadowed(&scene);
    let mut compared = 0;
    for p in lit.iter().map(|p| *p - Vec3::Y * 1e-3) {
        // Keep points whose 2×2 texel neighbourhood lies on the floor, well clear of the
        // boxes (their footprints plus a margin of 0.1 m), so the stored values there are
        // the floor plane's.
        if [Vec3::X, -Vec3::X, Vec3::Z, -Vec3::Z]
            .iter()
            .any(|d| !light_sees(&scene, p + Vec3::Y * 1e-3 + *d * 0.1))
        {
            continue;
        }
        let uvz = projection.project(p);
        // The rasterizer writes each texel centre's depth; over a plane, NDC depth is
        // affine in screen space, so bilinear interpolation of the four centres around
        // the point reproduces the point's own depth up to f32 rounding.
        let stored = bilinear(&depths, w, h, uvz.x, uvz.y);
        assert!(
            (stored - uvz.z).abs() < 2e-5,
            "floor point {p}: stored depth {stored}, CPU projection {}",
            uvz.z
        );
        compared += 1;
    }
    assert!(compared >= 10, "compared {compared} vertices");
}

fn bilinear(depths: &[f32], w: u32, h: u32, u: f32, v: f32) -> f32 {
    let (x, y) = (u * w as f32 - 0.5, v * h as f32 - 0.5);
    let (x0, y0) = (x.floor() as u32, y.floor() as u32);
    let (fx, fy) = (x - x0 as f32, y - y0 as f32);
    let at = |x: u32, y: u32| depths[(y.min(h - 1) * w + x.min(w - 1)) as usize];
    let top = at(x0, y0) * (1.0 - fx) + at(x0 + 1, y0) * fx;
    let bottom = at(x0, y0 + 1) * (1.0 - fx) + at(x0 + 1, y0 + 1) * fx;
    top * (1.0 - fy) + bottom * fy
}

#[test]
fn ledger_sums_to_its_total_and_the_shadow_map_is_at_least_w_h_4() {
    let settings = direct_settings();
    let ledger = with_renderer(builtin("cornell").unwrap(), settings.clone(), |r| {
        r.render().unwrap();
        r.gpu().ledger()
    });
    let sum: u64 = ledger.allocations.iter().map(|a| a.bytes).sum();
    assert_eq!(sum, ledger.total_bytes);
    let (w, h) = settings.shadow_map_size();
    let map =
        ledger.allocations.iter().find(|a| a.name == "direct shadow map").expect("a shadow-map allocation");
    assert!(map.dedicated);
    assert!(map.bytes >= w as u64 * h as u64 * 4, "{} < {}", map.bytes, w * h * 4);
    // Small buffers share arenas: the scene's buffers do not each get an allocation.
    assert!(ledger.sub_allocations.iter().any(|s| s.name == "scene positions"));
    assert!(ledger.allocations.iter().all(|a| a.name != "scene positions"));
}

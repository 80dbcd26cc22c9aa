//! The current wave, kept between frames so the VPLs are recomputed only when what they
//! depend on changed (the thesis's "CPU Responsibilities"): the light and the wave's
//! parameters for the volume wave, and the objects' poses too for the surface wave,
//! whose rays land on them.
use super::settings::Wave;
use super::surface_wave::{trace_surface_wave, SurfaceScene};
use super::vpl::{generate_wave, Vpl, WaveParams};
use crate::scene::{Scene, SpotLight};
use glam::Mat4;
use std::time::Instant;

/// Everything a wave was computed from. Compared exactly: no move is too small to see.
#[derive(Clone, Debug, PartialEq)]
enum WaveKey {
    Volume(SpotLight, WaveParams),
    Surface { light: SpotLight, angle: u32, vpls_per_ray: u32, poses: Vec<Mat4> },
}

/// The last wave and what it was computed from.
#[derive(Default)]
pub struct WaveCache {
    key: Option<WaveKey>,
    vpls: Vec<Vpl>,
    /// The surfaces the surface wave's rays hit, and the object poses they were built for:
    /// a light that moves alone re-traces without rebuilding them.
    surfaces: Option<(Vec<Mat4>, SurfaceScene)>,
    /// Bumped on every recomputation, so that GPU uploads can tell a stale buffer.
    pub generation: u64,
    /// CPU time of the last recomputation (ms): tracing, plus building the surfaces'
    /// hierarchy when an object moved.
    pub last_cpu_ms: f64,
}

impl WaveCache {
    pub fn new() -> Self {
        Self::default()
    }

    /// The volume wave for `light` and `params`, and whether this call recomputed it.
    pub fn get(&mut self, light: &SpotLight, params: &WaveParams) -> (&[Vpl], bool) {
        let key = WaveKey::Volume(*light, *params);
        self.update(key, |_| generate_wave(light, params))
    }

    /// The `wave` of `scene` (its light, objects where they are now), and whether this
    /// call recomputed it. The surface wave ignores the volume's reach, λ and power
    /// fraction: its attenuation is the surfaces' albedo.
    pub fn get_wave(&mut self, wave: Wave, scene: &Scene, params: &WaveParams) -> (&[Vpl], bool) {
        match wave {
            Wave::Volume => self.get(&scene.light, params),
            Wave::Surface => {
                let (angle, vpls_per_ray) = (params.angle_deg, params.vpls_per_ray);
                let key = WaveKey::Surface { light: scene.light, angle, vpls_per_ray, poses: poses(scene) };
                self.update(key, |surfaces| {
                    trace_surface_wave(&scene.light, angle, vpls_per_ray, refresh(surfaces, scene))
                })
            }
        }
    }

    /// The surfaces of `scene` as its objects are now, built again only when an object
    /// moved: the surface wave's rays and the near field's share them.
    pub fn surfaces(&mut self, scene: &Scene) -> &SurfaceScene {
        refresh(&mut self.surfaces, scene)
    }

    /// The surfaces last built (None before the first).
    pub fn built_surfaces(&self) -> Option<&SurfaceScene> {
        self.surfaces.as_ref().map(|(_, s)| s)
    }

    /// Recomputes with `compute` if `key` differs from the last one.
    fn update(
        &mut self,
        key: WaveKey,
        compute: impl FnOnce(&mut Option<(Vec<Mat4>, SurfaceScene)>) -> Vec<Vpl>,
    ) -> (&[Vpl], bool) {
        let recomputed = self.key.as_ref() != Some(&key);
        if recomputed {
            let started = Instant::now();
            self.vpls = compute(&mut self.surfaces);
            self.last_cpu_ms = started.elapsed().as_secs_f64() * 1e3;
            self.key = Some(key);
            self.generation += 1;
        }
        (&self.vpls, recomputed)
    }

    /// The last wave computed (empty before the first [`get`](Self::get)).
    pub fn vpls(&self) -> &[Vpl] {
        &self.vpls
    }
}

fn poses(scene: &Scene) -> Vec<Mat4> {
    scene.objects.iter().map(|o| o.transform).collect()
}

/// `surfaces`, rebuilt for `scene` if its objects moved since.
fn refresh<'a>(surfaces: &'a mut Option<(Vec<Mat4>, SurfaceScene)>, scene: &Scene) -> &'a SurfaceScene {
    let poses = poses(scene);
    if !matches!(surfaces, Some((built_for, _)) if *built_for == poses) {
        *surfaces = Some((poses, SurfaceScene::new(scene)));
    }
    &surfaces.as_ref().expect("built just above").1
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lightwave::vpl::Lobe;
    use glam::Vec3;

    fn light() -> SpotLight {
        SpotLight {
            position: Vec3::new(0.1, 1.9, -0.2),
            direction: Vec3::new(0.3, -1.0, 0.2).normalize(),
            inner_cone: 30f32.to_radians(),
            outer_cone: 60f32.to_radians(),
            intensity: 12.0,
            color: Vec3::new(1.0, 0.9, 0.7),
        }
    }

    #[test]
    fn wave_cache_recomputes_only_on_change() {
        let (mut l, mut p) = (light(), WaveParams::new(30, 5, 3.0));
        let mut cache = WaveCache::new();
        assert!(cache.vpls().is_empty());
        let (first, recomputed) = cache.get(&l, &p);
        assert!(recomputed && first.len() == 185);
        assert_eq!(cache.generation, 1);
        assert!(!cache.get(&l, &p).1);
        assert_eq!(cache.generation, 1);
        l.position.x += 0.01;
        assert!(cache.get(&l, &p).1);
        p.vpls_per_ray = 4;
        let (vpls, recomputed) = cache.get(&l, &p);
        assert!(recomputed && vpls.len() == 148);
        assert!(!cache.get(&l, &p).1);
        assert_eq!(cache.generation, 3);
        assert_eq!(cache.vpls(), generate_wave(&l, &p).as_slice());
    }

    #[test]
    fn the_surface_wave_follows_the_light_and_the_objects_and_switching_waves_recomputes() {
        let mut scene = crate::scene::builtin("cornell").unwrap();
        let p = WaveParams::new(10, 2, 3.0);
        let mut cache = WaveCache::new();
        let (vpls, recomputed) = cache.get_wave(Wave::Surface, &scene, &p);
        assert!(recomputed && vpls.iter().all(|v| v.lobe() == Lobe::Lambertian));
        assert!(!cache.get_wave(Wave::Surface, &scene, &p).1, "nothing moved");
        scene.objects[0].transform = Mat4::from_translation(Vec3::new(0.05, 0.0, 0.0));
        let before = cache.vpls().to_vec();
        assert!(cache.get_wave(Wave::Surface, &scene, &p).1, "an object moved");
        assert_ne!(before, cache.vpls());
        scene.light.position.x -= 0.02;
        assert!(cache.get_wave(Wave::Surface, &scene, &p).1, "the light moved");
        let (volume, recomputed) = cache.get_wave(Wave::Volume, &scene, &p);
        assert!(recomputed && volume.iter().all(|v| v.lobe() == Lobe::Obliquity));
        assert!(cache.get_wave(Wave::Surface, &scene, &p).1, "back to the surface wave");
        assert_eq!(cache.generation, 5);
    }
}

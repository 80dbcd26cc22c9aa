//! Everything the CPU computes between a loaded scene and the first draw, in one call,
//! with every result checked: what the whole-pipeline fuzz target (`fuzz/fuzz_targets/
//! pipeline.rs`) and its regression test run on every input, so that a file which loads
//! can only render or be refused, never panic, hang or hand the GPU a NaN.
//!
//! The steps are the renderer's own, in its order: the settings and the scene are checked
//! (`RenderSettings::validate`, `Scene::check`), the direct shadow map is aimed, then for
//! each wave the VPLs are generated, the shadow-casting VPLs are chosen for accurate and
//! for integrated, their maps are aimed, and the clustered estimator groups the VPLs.

use super::near_field::{self, NearField, NearFieldCache};
use super::reference::default_d_min;
use super::renderer::{in_between_eyes, shadow_casting_vpls};
use super::settings::{Mode, RenderSettings, Wave};
use super::shadows::{map_projections, LightProjection, MapFrame};
use super::visibility::Clusters;
use super::vpl::WaveParams;
use super::wave::WaveCache;
use crate::scene::Scene;

/// How a preflight ended when it did not pass.
#[derive(Debug, PartialEq)]
pub enum PreflightError {
    /// The input was refused with a one-line message: the expected end of a bad input.
    Refused(String),
    /// A computed value is not finite, or is out of the range the GPU relies on: a bug,
    /// whatever the input.
    Defect(String),
}

/// What the CPU side produced, for the fuzz target's statistics and tests.
#[derive(Debug, Default, PartialEq)]
pub struct Preflight {
    /// VPLs of the surface wave and of the volume wave.
    pub vpls: [usize; 2],
    /// Indirect shadow maps aimed (accurate and integrated, both waves).
    pub maps: usize,
    /// The surface wave's near samples.
    pub near_samples: usize,
}

/// Runs the CPU side of a frame for `scene` under `settings`, in both waves and both
/// shadow methods (whatever `settings.mode` says).
pub fn preflight(scene: &Scene, settings: &RenderSettings) -> Result<Preflight, PreflightError> {
    let refused = |e: String| PreflightError::Refused(e);
    settings.validate().map_err(|e| refused(e.to_string()))?;
    scene.check().map_err(|e| refused(e.to_string()))?;
    let bounds = scene.bounds();
    let (w, h) = settings.shadow_map_size();
    let aspect = w as f32 / h as f32;
    finite_projection(&LightProjection::spot(&scene.light, &bounds, aspect), "the direct map")?;
    let reach = bounds.farthest_corner_distance(scene.light.position);
    let params = WaveParams::new(settings.angle, settings.vpls_per_ray, reach);
    params.validate().map_err(|e| refused(e.to_string()))?;
    let mut out = Preflight::default();
    // The near field as the surface wave's indirect modes would trace it.
    let traced = RenderSettings {
        wave: Wave::Surface,
        mode: Mode::IndirectNoShadows,
        near_field: super::settings::NearField::On,
        ..settings.clone()
    };
    let vertices = scene.mesh.vertex_count();
    let capacity = near_field::sample_capacity(&traced, vertices);
    let surfaces = super::surface_wave::SurfaceScene::new(scene);
    let near = NearFieldCache::default().get(scene, &surfaces, default_d_min(&bounds), capacity).0.clone();
    check_near_field(&near, vertices)?;
    out.near_samples = near.samples.len();
    for (i, wave) in [Wave::Surface, Wave::Volume].into_iter().enumerate() {
        let mut cache = WaveCache::new();
        let vpls = cache.get_wave(wave, scene, &params).0;
        check_vpls(vpls, wave)?;
        out.vpls[i] = vpls.len();
        for mode in [Mode::Accurate, Mode::Integrated] {
            let s = RenderSettings { mode, wave, ..settings.clone() };
            let chosen = shadow_casting_vpls(&s, vpls, &scene.light);
            if chosen.iter().any(|&v| v >= vpls.len()) {
                return Err(PreflightError::Defect(format!(
                    "{mode:?}/{wave:?}: a chosen VPL is not in the wave"
                )));
            }
            for p in map_projections(vpls, &chosen, &bounds, MapFrame::for_mode(mode), aspect) {
                finite_projection(&p, "an indirect map")?;
                out.maps += 1;
            }
            if chosen.is_empty() {
                continue; // nothing to cluster around: the estimator falls back to V_ind
            }
            let clusters = match mode {
                Mode::Accurate => Clusters::accurate(vpls, &chosen),
                _ => {
                    let eyes = in_between_eyes(&s, vpls, &chosen, &scene.light, Some(&surfaces));
                    check_vpls(&eyes, wave)?;
                    Clusters::integrated(vpls, &eyes, chosen.len() as u32, s.steps)
                }
            };
            check_clusters(&clusters, vpls.len(), mode)?;
        }
    }
    Ok(out)
}

/// Every VPL has a finite position, a unit direction and a finite, non-negative power.
fn check_vpls(vpls: &[super::vpl::Vpl], wave: Wave) -> Result<(), PreflightError> {
    for (i, v) in vpls.iter().enumerate() {
        let unit = (v.direction().length() - 1.0).abs() < 1e-3;
        let power = v.radiant_intensity();
        if !v.position().is_finite() || !unit || !power.is_finite() || power.min_element() < 0.0 {
            return Err(PreflightError::Defect(format!(
                "{wave:?} wave: VPL {i} at {} along {} with intensity {power} is not usable",
                v.position(),
                v.direction()
            )));
        }
    }
    Ok(())
}

/// One range per vertex, contiguous and within the samples, which are finite and within
/// the buffer the renderer allocates.
fn check_near_field(near: &NearField, vertices: usize) -> Result<(), PreflightError> {
    let defect = |what: String| Err(PreflightError::Defect(format!("near field: {what}")));
    if near.ranges.len() != vertices
        || near.samples.len() as u64 > (vertices as u64 * near_field::SAMPLES_PER_VERTEX).max(1)
    {
        return defect(format!(
            "{} ranges, {} samples for {vertices} vertices",
            near.ranges.len(),
            near.samples.len()
        ));
    }
    let mut next = 0u64;
    for (v, &[first, count]) in near.ranges.iter().enumerate() {
        if u64::from(first) != next {
            return defect(format!("vertex {v}'s range starts at {first}, not {next}"));
        }
        next += u64::from(count);
    }
    if next != near.samples.len() as u64 {
        return defect(format!("the ranges cover {next} of {} samples", near.samples.len()));
    }
    match near.samples.iter().position(|s| !(s.position().is_finite() && s.normal().is_finite())) {
        Some(i) => defect(format!("sample {i} is not finite: {:?}", near.samples[i])),
        None => Ok(()),
    }
}

fn finite_projection(p: &LightProjection, what: &str) -> Result<(), PreflightError> {
    if p.view_proj().is_finite() && p.eye().is_finite() {
        Ok(())
    } else {
        Err(PreflightError::Defect(format!("{what}'s view-projection is not finite: {:?}", p.view_proj())))
    }
}

/// The clusters cover every VPL exactly once.
fn check_clusters(c: &Clusters, vpl_count: usize, mode: Mode) -> Result<(), PreflightError> {
    let mut seen = vec![false; vpl_count];
    for &v in &c.order {
        if v >= vpl_count || std::mem::replace(&mut seen[v], true) {
            return Err(PreflightError::Defect(format!("{mode:?} clusters: VPL {v} is missing or repeated")));
        }
    }
    if seen.iter().any(|s| !s) {
        return Err(PreflightError::Defect(format!("{mode:?} clusters leave a VPL out")));
    }
    Ok(())
}

/// A fuzz input: a `.gltf` or `.glb` file, then side files, each introduced by this
/// separator, its name (a relative URI) and a newline. JSON cannot hold the separator
/// outside a string (where a raw newline is not allowed), so a `.gltf` seed splits
/// exactly where it was joined.
pub const SIDE_FILE_SEPARATOR: &[u8] = b"\n--file:";

/// The main file and the side files of a fuzz input (see [`SIDE_FILE_SEPARATOR`]).
pub fn split_input(data: &[u8]) -> (&[u8], std::collections::HashMap<String, Vec<u8>>) {
    let mut parts = Vec::new();
    let mut rest = data;
    while let Some(i) = rest.windows(SIDE_FILE_SEPARATOR.len()).position(|w| w == SIDE_FILE_SEPARATOR) {
        parts.push(&rest[..i]);
        rest = &rest[i + SIDE_FILE_SEPARATOR.len()..];
    }
    parts.push(rest);
    let files = parts[1..]
        .iter()
        .map(|part| match part.iter().position(|&b| b == b'\n') {
            Some(i) => (String::from_utf8_lossy(&part[..i]).into_owned(), part[i + 1..].to_vec()),
            None => (String::from_utf8_lossy(part).into_owned(), Vec::new()),
        })
        .collect();
    (parts[0], files)
}

/// Settings drawn from the input's bytes (a hash, so a seed's file stays a valid
/// glTF): small screens and maps, every angle step that keeps the wave small, K, N, S and
/// the map ratio across their ranges. Fast enough for a fuzzer, and every branch of the
/// wave and the map set-up is reached.
pub fn settings_for_input(data: &[u8]) -> RenderSettings {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325; // FNV-1a
    for &b in data {
        h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
    }
    let pick = |shift: u32, n: u64| ((h >> shift) % n) as u32;
    RenderSettings {
        width: 16 + 16 * pick(0, 4),
        height: 9 + 9 * pick(2, 4),
        sm_ratio: [0.5, 1.0, 2.0][pick(4, 3) as usize],
        angle: [10, 15, 18, 30, 45, 90][pick(6, 6) as usize],
        vpls_per_ray: 1 + pick(9, 5),
        indirect_shadow_maps: pick(12, 21),
        steps: pick(17, 11),
        seed: h >> 24,
        ..RenderSettings::default()
    }
}

/// A fuzz input loaded (refined, as `render` loads it), with the settings it draws; a
/// file the loader refuses is `Refused`.
pub fn load_input(data: &[u8]) -> Result<(Scene, RenderSettings), PreflightError> {
    let (main, files) = split_input(data);
    let options = crate::scene::gltf::LoadOptions::default();
    let (scene, _) = crate::scene::gltf::load_from_memory("fuzz.gltf", main, &files, &options)
        .map_err(|e| PreflightError::Refused(e.to_string()))?;
    Ok((scene, settings_for_input(data)))
}

/// One fuzz input through the loader and [`preflight`]: a file the loader refuses is
/// `Refused`, as is a scene the renderer refuses; a `Defect` is a bug.
pub fn preflight_input(data: &[u8]) -> Result<Preflight, PreflightError> {
    let (scene, settings) = load_input(data)?;
    preflight(&scene, &settings)
}

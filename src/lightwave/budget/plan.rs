//! Configurations as candidates (what they cost, what they give, the flags that select
//! them) and the search for the best ones that fit a number of bytes.
use super::{Estimate, Estimator};
use crate::gpu::GpuResult;
use crate::lightwave::settings::{GatherMethod, Mode, NearField, RenderSettings, SM_RATIOS};
use crate::lightwave::vpl::{vpl_count, VALID_ANGLES};
use serde::Serialize;
use std::cmp::Reverse;

/// A configuration with what it costs and what it gives.
#[derive(Clone, Debug, Serialize)]
pub struct Candidate {
    pub mode: Mode,
    /// N for accurate, 5 for integrated, 0 otherwise.
    pub indirect_shadow_maps: u32,
    pub steps: Option<u32>,
    pub sm_ratio: f32,
    pub shadow_map_width: u32,
    pub shadow_map_height: u32,
    /// Shadow maps in all: the direct one plus the indirect ones.
    pub shadow_maps: u32,
    /// Indirect shadows per vertex: N for accurate, (S + 2)·10 for integrated.
    pub indirect_shadows: u32,
    /// The gather and the wave (a, K): what the VPLs' and the cut's buffers hold.
    pub gather: GatherMethod,
    pub angle: u32,
    pub vpls_per_ray: u32,
    /// Device memory of the whole configuration once created (the ledger's total).
    pub bytes: u64,
    /// The most it holds at once while being created and in its first frame (= `bytes`
    /// unless staging buffers, the atlas's or a reference frame's upload, outgrow what is
    /// allocated after them); what must fit a budget.
    pub peak_bytes: u64,
    /// The flags that select it (append to the screen and scene flags).
    pub flags: String,
}

impl Candidate {
    pub fn new(settings: &RenderSettings, estimate: &Estimate) -> Candidate {
        let (w, h) = settings.shadow_map_size();
        let mode = settings.mode;
        Candidate {
            mode,
            indirect_shadow_maps: settings.indirect_map_count(),
            steps: (mode == Mode::Integrated).then_some(settings.steps),
            sm_ratio: settings.sm_ratio,
            shadow_map_width: w,
            shadow_map_height: h,
            shadow_maps: settings.shadow_map_count(),
            indirect_shadows: settings.num_indirect_shadows(),
            gather: settings.gather,
            angle: settings.angle,
            vpls_per_ray: settings.vpls_per_ray,
            bytes: estimate.bytes,
            peak_bytes: estimate.peak_bytes,
            flags: flags(settings),
        }
    }

    /// `base` (screen and scene choices) with this candidate's mode, maps, ratio, gather
    /// and wave.
    pub fn settings(&self, base: &RenderSettings) -> RenderSettings {
        let mut s = RenderSettings {
            mode: self.mode,
            sm_ratio: self.sm_ratio,
            gather: self.gather,
            angle: self.angle,
            vpls_per_ray: self.vpls_per_ray,
            ..base.clone()
        };
        match self.mode {
            Mode::Accurate => s.indirect_shadow_maps = self.indirect_shadow_maps,
            Mode::Integrated => s.steps = self.steps.unwrap_or(PLAN_STEPS),
            _ => {} // no indirect maps to choose
        }
        s
    }

    /// A short description: "accurate, 20 indirect maps, --sm-ratio 3 (21 maps of 3840x2160)",
    /// then the wave and the gather where they are not the defaults.
    pub fn describe(&self) -> String {
        let maps = match self.mode {
            Mode::Accurate => format!("{} indirect maps", self.indirect_shadow_maps),
            Mode::Integrated => format!("5 indirect maps, {} steps", self.steps.unwrap_or(0)),
            _ => "no indirect maps".into(),
        };
        let defaults = RenderSettings::default();
        let wave = if (self.angle, self.vpls_per_ray) != (defaults.angle, defaults.vpls_per_ray) {
            format!(", --angle {} --vpls-per-ray {}", self.angle, self.vpls_per_ray)
        } else {
            String::new()
        };
        let gather = if self.gather == GatherMethod::Cut { ", --gather cut" } else { "" };
        let plural = if self.shadow_maps == 1 { "" } else { "s" };
        format!(
            "{}, {maps}, --sm-ratio {} ({} shadow map{plural} of {}x{}){wave}{gather}",
            self.mode.as_str(),
            self.sm_ratio,
            self.shadow_maps,
            self.shadow_map_width,
            self.shadow_map_height
        )
    }

    /// Better first: more indirect shadows, then larger shadow maps, then more VPLs,
    /// then less memory.
    pub(super) fn rank(&self) -> (Reverse<u32>, Reverse<u64>, Reverse<usize>, u64) {
        let pixels = self.shadow_map_width as u64 * self.shadow_map_height as u64;
        let vpls = vpl_count(self.angle, self.vpls_per_ray);
        (Reverse(self.indirect_shadows), Reverse(pixels), Reverse(vpls), self.bytes)
    }
}

/// The flags that select `s`'s mode, maps and ratio, and its gather, wave and near field
/// where they are not the defaults: everything that changes its memory, so that these
/// flags with the screen and scene ones build exactly what was estimated.
pub(super) fn flags(s: &RenderSettings) -> String {
    let defaults = RenderSettings::default();
    let mut flags = mode_flags(s);
    if s.gather == GatherMethod::Cut {
        flags += " --gather cut";
    }
    if s.angle != defaults.angle {
        flags += &format!(" --angle {}", s.angle);
    }
    if s.vpls_per_ray != defaults.vpls_per_ray {
        flags += &format!(" --vpls-per-ray {}", s.vpls_per_ray);
    }
    // The surface wave's near field has buffers of its own (136 B a vertex, per frame in
    // flight): left out, the flags would select more memory than was checked.
    if s.wave != defaults.wave {
        flags += &format!(" --wave {}", s.wave.as_str());
    }
    if s.near_field == NearField::Off {
        flags += " --near-field off";
    }
    flags
}

fn mode_flags(s: &RenderSettings) -> String {
    match s.mode {
        Mode::Accurate => {
            format!(
                "--mode accurate --indirect-shadow-maps {} --sm-ratio {}",
                s.indirect_shadow_maps, s.sm_ratio
            )
        }
        Mode::Integrated => format!("--mode integrated --steps {} --sm-ratio {}", s.steps, s.sm_ratio),
        m => format!("--mode {} --sm-ratio {}", m.as_str(), s.sm_ratio),
    }
}

/// Indirect map counts the planner tries for accurate.
pub const PLAN_MAP_COUNTS: [u32; 6] = [20, 15, 10, 5, 1, 0];
/// Integrated steps a suggestion to switch from accurate uses (the default S). Memory
/// does depend on S, a little: the in-between VPLs and the clusters, and with the cut
/// gather its lists, which hold a count per cluster in every tile.
pub const PLAN_STEPS: u32 = 2;

/// Ratios from the largest down.
fn ratios_descending() -> Vec<f32> {
    let mut r = SM_RATIOS.to_vec();
    r.sort_by(|a, b| b.total_cmp(a));
    r
}

/// The best configurations that fit `available` bytes: for accurate with each N of
/// [`PLAN_MAP_COUNTS`] and for integrated (at `base`'s S, 2 unless `--steps` says
/// otherwise), the largest `--sm-ratio` that fits; ordered by indirect shadows, then
/// shadow-map resolution. Screen, wave, gather and scene come from `base`.
pub fn plan(est: &mut Estimator, base: &RenderSettings, available: u64) -> GpuResult<Vec<Candidate>> {
    let mut variants: Vec<RenderSettings> = PLAN_MAP_COUNTS
        .iter()
        .map(|&n| RenderSettings { mode: Mode::Accurate, indirect_shadow_maps: n, ..base.clone() })
        .collect();
    // At the asked S (PLAN_STEPS unless --steps says otherwise): memory grows with S,
    // so another S's row would not be what the asked S builds.
    variants.push(RenderSettings { mode: Mode::Integrated, ..base.clone() });
    let mut out = Vec::new();
    for variant in variants {
        if let Some(c) = largest_ratio_that_fits(est, &variant, f32::INFINITY, available)? {
            out.push(c);
        }
    }
    out.sort_by_key(Candidate::rank);
    Ok(out)
}

/// The largest ratio below `below` at which `s` fits.
pub(super) fn largest_ratio_that_fits(
    est: &mut Estimator,
    s: &RenderSettings,
    below: f32,
    available: u64,
) -> GpuResult<Option<Candidate>> {
    for ratio in ratios_descending().into_iter().filter(|&r| r < below) {
        let trial = RenderSettings { sm_ratio: ratio, ..s.clone() };
        if let Some(c) = fitting(est, &trial, available)? {
            return Ok(Some(c));
        }
    }
    Ok(None)
}

/// `s` as a candidate, if the device can make its maps and its peak fits `available`.
pub(super) fn fitting(
    est: &mut Estimator,
    s: &RenderSettings,
    available: u64,
) -> GpuResult<Option<Candidate>> {
    if s.check_device_limit(est.gpu.limits().max_image_dimension2_d).is_err() {
        return Ok(None);
    }
    let estimate = est.estimate(s)?;
    Ok((estimate.peak_bytes <= available).then(|| Candidate::new(s, &estimate)))
}

/// The most accurate maps, fewer than `below`, that fit at `s`'s ratio.
pub(super) fn most_maps_that_fit(
    est: &mut Estimator,
    s: &RenderSettings,
    below: u32,
    available: u64,
) -> GpuResult<Option<Candidate>> {
    for n in (0..below).rev() {
        let trial = RenderSettings { mode: Mode::Accurate, indirect_shadow_maps: n, ..s.clone() };
        if let Some(c) = fitting(est, &trial, available)? {
            return Ok(Some(c));
        }
    }
    Ok(None)
}

/// The gather that sums every VPL, which needs no light tree or cut lists, if `s` uses
/// the cut and that fits.
pub(super) fn full_gather_if_it_fits(
    est: &mut Estimator,
    s: &RenderSettings,
    available: u64,
) -> GpuResult<Option<Candidate>> {
    if s.gather != GatherMethod::Cut {
        return Ok(None);
    }
    fitting(est, &RenderSettings { gather: GatherMethod::Full, ..s.clone() }, available)
}

/// The finest wave coarser than `s`'s that fits: the next angle steps up, then fewer
/// VPLs per ray at `s`'s angle. The VPLs' buffers (and the cut's, which grow with them)
/// can outweigh every shadow map.
pub(super) fn coarser_waves_that_fit(
    est: &mut Estimator,
    s: &RenderSettings,
    available: u64,
) -> GpuResult<Vec<(&'static str, Candidate)>> {
    let mut out = Vec::new();
    for angle in VALID_ANGLES.into_iter().filter(|&a| a > s.angle) {
        if let Some(c) = fitting(est, &RenderSettings { angle, ..s.clone() }, available)? {
            out.push(("a coarser --angle", c));
            break;
        }
    }
    for k in (1..s.vpls_per_ray).rev() {
        if let Some(c) = fitting(est, &RenderSettings { vpls_per_ray: k, ..s.clone() }, available)? {
            out.push(("fewer --vpls-per-ray", c));
            break;
        }
    }
    Ok(out)
}

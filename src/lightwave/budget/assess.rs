//! One configuration against a budget: it fits, or it is refused with the changes that
//! would fit, in one message that names sizes in MiB and in bytes.
use super::plan::{
    coarser_waves_that_fit, fitting, flags, full_gather_if_it_fits, largest_ratio_that_fits,
    most_maps_that_fit, plan, Candidate, PLAN_STEPS,
};
use super::Estimator;
use crate::gpu::bytes::{grouped, mib};
use crate::gpu::{Budget, Gpu, GpuError, GpuResult};
use crate::lightwave::settings::{Mode, RenderSettings, INTEGRATED_MAPS};
use crate::scene::Scene;
use serde::Serialize;

/// A configuration that fits instead, and what was changed to get it.
#[derive(Clone, Debug, Serialize)]
pub struct Suggestion {
    pub change: String,
    #[serde(flatten)]
    pub candidate: Candidate,
}

/// A configuration that does not fit, with what does.
#[derive(Clone, Debug, Serialize)]
pub struct Refusal {
    pub asked: Candidate,
    pub budget_bytes: u64,
    /// Where the budget comes from: `--budget` or the device's own limit.
    pub budget: Budget,
    /// Already in the ledger when the configuration was checked.
    pub in_use_bytes: u64,
    pub over_bytes: u64,
    /// Best first; the first is "the closest configuration that fits".
    pub suggestions: Vec<Suggestion>,
}

/// Whether a configuration fits a budget.
#[derive(Clone, Debug, Serialize)]
#[serde(tag = "verdict", rename_all = "kebab-case")]
pub enum Assessment {
    Fits { need: Candidate, in_use_bytes: u64, budget_bytes: u64, budget: Budget },
    Refused(Refusal),
}

/// Checks `settings` against `budget`, counting what the ledger already holds; on
/// refusal, finds one-parameter changes that fit (lower ratio, fewer maps, the other
/// method), or else the best configuration of the plan.
pub fn assess(gpu: &Gpu, scene: &Scene, settings: &RenderSettings, limit: Budget) -> GpuResult<Assessment> {
    let budget = limit.bytes;
    let ledger = gpu.ledger();
    let in_use = ledger.total_bytes;
    let mut est = Estimator::beside(gpu, scene, ledger);
    let estimate = est.estimate(settings)?;
    let need = estimate.peak_bytes;
    let asked = Candidate::new(settings, &estimate);
    if in_use + need <= budget {
        return Ok(Assessment::Fits {
            need: asked,
            in_use_bytes: in_use,
            budget_bytes: budget,
            budget: limit,
        });
    }
    let available = budget.saturating_sub(in_use);
    let mut suggestions = one_change_suggestions(&mut est, settings, available)?;
    if suggestions.is_empty() {
        let best = plan(&mut est, settings, available)?.into_iter().next();
        suggestions
            .extend(best.map(|c| Suggestion { change: "a different configuration".into(), candidate: c }));
    }
    suggestions.sort_by_key(|s| s.candidate.rank());
    let over_bytes = in_use + need - budget;
    Ok(Assessment::Refused(Refusal {
        asked,
        budget_bytes: budget,
        budget: limit,
        in_use_bytes: in_use,
        over_bytes,
        suggestions,
    }))
}

fn one_change_suggestions(
    est: &mut Estimator,
    s: &RenderSettings,
    available: u64,
) -> GpuResult<Vec<Suggestion>> {
    let mut out = Vec::new();
    let mut push = |change: &str, c: Option<Candidate>| {
        out.extend(c.map(|candidate| Suggestion { change: change.into(), candidate }));
    };
    push("a lower --sm-ratio", largest_ratio_that_fits(est, s, s.sm_ratio, available)?);
    match s.mode {
        Mode::Accurate => {
            push("fewer indirect maps", most_maps_that_fit(est, s, s.indirect_shadow_maps, available)?);
            let integrated = RenderSettings { mode: Mode::Integrated, steps: PLAN_STEPS, ..s.clone() };
            push("integrated instead of accurate", fitting(est, &integrated, available)?);
        }
        Mode::Integrated => {
            let fewer = most_maps_that_fit(est, s, INTEGRATED_MAPS, available)?;
            push("accurate with fewer maps", fewer);
        }
        _ => {} // only the ratio changes the other modes' maps
    }
    push("the full gather", full_gather_if_it_fits(est, s, available)?);
    for (change, c) in coarser_waves_that_fit(est, s, available)? {
        push(change, Some(c));
    }
    Ok(out)
}

impl Refusal {
    /// The one-line refusal: what was asked, what it needs, by how much it is over, and
    /// what fits instead (each with its memory and shadow count).
    pub fn message(&self) -> String {
        let held = match self.in_use_bytes {
            0 => String::new(),
            b => format!(" on top of {} ({} B) already allocated", mib(b), grouped(b)),
        };
        let mut line = format!(
            "{} needs {} ({} B){held}, over {} of {} ({} B) by {} ({} B)",
            self.asked.describe(),
            mib(self.asked.peak_bytes),
            grouped(self.asked.peak_bytes),
            self.budget.describe(),
            mib(self.budget_bytes),
            grouped(self.budget_bytes),
            mib(self.over_bytes),
            grouped(self.over_bytes),
        );
        let mut parts = self.suggestions.iter().map(|s| {
            let c = &s.candidate;
            format!(
                "`{}` ({}: {}, {} indirect shadows)",
                c.flags,
                s.change,
                mib(c.peak_bytes),
                c.indirect_shadows
            )
        });
        match parts.next() {
            Some(first) => {
                line += &format!("; closest that fits: {first}");
                for other in parts {
                    line += &format!("; or {other}");
                }
            }
            None => line += "; nothing fits this budget at this screen size and wave: lower --width/--height, or coarsen the wave (a larger --angle, fewer --vpls-per-ray)",
        }
        line
    }
}

/// Why [`check`] refused a configuration.
#[derive(Debug, thiserror::Error)]
pub enum BudgetError {
    /// It does not fit: the refusal names the sizes and what fits instead (the input's
    /// to change).
    #[error("{}", .0.message())]
    Refused(Box<Refusal>),
    /// The driver failed while the estimate asked for its requirements.
    #[error("estimating the memory of {configuration}: {source}")]
    Estimating { configuration: String, source: GpuError },
}

/// Refuses a configuration that does not fit `budget` (with the ledger's current use),
/// before anything large is allocated.
pub fn check(gpu: &Gpu, scene: &Scene, settings: &RenderSettings, budget: Budget) -> Result<(), BudgetError> {
    match assess(gpu, scene, settings, budget) {
        Ok(Assessment::Fits { .. }) => Ok(()),
        Ok(Assessment::Refused(r)) => Err(BudgetError::Refused(Box::new(r))),
        Err(source) => Err(BudgetError::Estimating { configuration: flags(settings), source }),
    }
}

/// [`check`] against the ledger's own budget: the device's limit, or `--budget` below it.
pub fn check_ledger(gpu: &Gpu, scene: &Scene, settings: &RenderSettings) -> Result<(), BudgetError> {
    match gpu.ledger().budget {
        Some(budget) => check(gpu, scene, settings, budget),
        None => Ok(()),
    }
}

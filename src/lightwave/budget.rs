//! Memory budgets (being written).
use crate::gpu::Gpu;
use crate::lightwave::settings::RenderSettings;
use crate::scene::Scene;

pub fn parse_size(text: &str) -> Result<u64, String> {
    text.parse::<u64>().map_err(|_| format!("--budget {text}: not a size"))
}

pub fn check(_gpu: &Gpu, _scene: &Scene, _settings: &RenderSettings, _budget: u64) -> Result<(), String> {
    Ok(())
}

use lightwave::gpu::{Gpu, GpuOptions};
use lightwave::lightwave::renderer::{pass, Renderer};
use lightwave::lightwave::settings::*;
fn main() {
    let scene_name = std::env::args().nth(1).unwrap_or("cornell".into());
    let schedule = match std::env::args().nth(2).as_deref() {
        Some("tiled") => GatherSchedule::Tiled,
        _ => GatherSchedule::Blocked,
    };
    let gpu = Gpu::new(&GpuOptions::default()).unwrap();
    let mut full_irr = vec![];
    for gather in [GatherMethod::Full, GatherMethod::Cut] {
        let s = RenderSettings {
            width: 160,
            height: 90,
            sm_ratio: 1.0,
            mode: Mode::IndirectNoShadows,
            wave: Wave::Volume,
            near_field: NearField::Off,
            gather,
            gather_schedule: schedule,
            ..Default::default()
        };
        let mut r = Renderer::new(&gpu, lightwave::scene::builtin(&scene_name).unwrap(), s).unwrap();
        r.render().unwrap();
        let mut ms = vec![];
        for _ in 0..3 {
            r.invalidate();
            ms.push(r.render().unwrap().pass_ms(pass::GATHER).unwrap());
        }
        let evals: u64 = r.read_gather_evaluations().unwrap().iter().map(|&e| e as u64).sum();
        let irr = r.read_irradiance().unwrap();
        if full_irr.is_empty() {
            full_irr = irr.clone();
        }
        let err: f64 = irr
            .iter()
            .zip(&full_irr)
            .filter(|(_, f)| f.length() > 1e-9)
            .map(|(c, f)| ((*c - *f).length_squared() / f.length_squared()) as f64)
            .sum::<f64>()
            / irr.len() as f64;
        println!(
            "{gather:?}: gather ms {ms:?}, nodes {}, evaluations {evals}, rel rmse {:.4}",
            r.light_tree().nodes.len(),
            err.sqrt()
        );
    }
}

//! Placeholder until the benchmark lands (being written now).
#[derive(clap::Args, Debug, Clone)]
pub struct GatherBenchArgs {}
pub fn run(_args: &GatherBenchArgs) -> Result<(), super::AppError> {
    Err(super::AppError::Runtime("not built yet".into()))
}

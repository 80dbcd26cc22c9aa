//! `lightwave profile` (being written).
#[derive(clap::Args, Debug, Clone)]
pub struct ProfileArgs {}

pub fn run(_args: &ProfileArgs) -> Result<(), super::AppError> {
    Err(super::AppError::Runtime("not built yet".into()))
}

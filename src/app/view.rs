//! `lightwave view` (being written).
#[derive(clap::Args, Debug, Clone)]
pub struct ViewArgs {}

pub fn run(_args: &ViewArgs) -> Result<(), super::AppError> {
    Err(super::AppError::Runtime("not built yet".into()))
}

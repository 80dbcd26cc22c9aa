//! `lightwave compare` (being written).
#[derive(clap::Args, Debug, Clone)]
pub struct CompareArgs {}

pub fn run(_args: &CompareArgs) -> Result<(), super::AppError> {
    Err(super::AppError::Runtime("not built yet".into()))
}

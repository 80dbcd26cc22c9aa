//! `lightwave memory` (being written).
#[derive(clap::Args, Debug, Clone)]
pub struct MemoryArgs {}

pub fn run(_args: &MemoryArgs) -> Result<(), super::AppError> {
    Err(super::AppError::Runtime("not built yet".into()))
}

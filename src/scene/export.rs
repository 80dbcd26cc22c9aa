//! Writing built-in scenes as glTF (being written).
use std::path::{Path, PathBuf};

pub fn export_builtin(name: &str, dir: &Path) -> Result<Vec<PathBuf>, String> {
    Err(format!("export of {name} to {} is not built yet", dir.display()))
}

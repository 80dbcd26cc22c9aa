//! glTF 2.0 loading (being written).
use super::Scene;
use std::path::Path;

#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    pub max_edge: Option<f32>,
    pub no_refine: bool,
}

#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct LoadReport {
    pub vertices_before: usize,
    pub triangles_before: usize,
    pub vertices: usize,
    pub triangles: usize,
    pub max_edge: Option<f32>,
    pub warnings: Vec<String>,
}

pub fn load(path: &Path, _options: &LoadOptions) -> Result<(Scene, LoadReport), String> {
    Err(format!("{}: glTF loading is not built yet", path.display()))
}

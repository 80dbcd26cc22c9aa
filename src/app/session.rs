//! What every command does before it renders: load the scene its flags name, and build
//! each renderer under the budget. [`checked_renderer`] is the one way a command gets a
//! renderer, so none skips the device's limits or the memory budget.
use super::AppError;
use crate::gpu::Gpu;
use crate::lightwave::renderer::Renderer;
use crate::lightwave::settings::RenderSettings;
use crate::scene::{self, Scene};
use std::path::Path;

/// The scene flags every command shares.
#[derive(clap::Args, Debug, Clone)]
pub struct SceneArgs {
    /// A built-in scene (cornell: 6.5k vertices; cornell-dense: 65k; cornell-textured:
    /// cornell with a checker texture on its tall box) or a .gltf/.glb file.
    #[arg(long, default_value = "cornell")]
    pub scene: String,
    /// glTF: subdivide triangles until no edge is longer than this (metres); default from
    /// the scene's size.
    #[arg(long, conflicts_with = "no_refine")]
    pub max_edge: Option<f32>,
    /// glTF: keep the file's triangles as they are.
    #[arg(long)]
    pub no_refine: bool,
}

/// A loaded scene and, for glTF files, what loading did.
pub struct LoadedScene {
    pub scene: Scene,
    pub gltf: Option<scene::gltf::LoadReport>,
}

/// A built-in scene or a glTF file (with default loading options), by name.
pub fn load_scene(name: &str) -> Result<Scene, AppError> {
    let args = SceneArgs { scene: name.to_owned(), max_edge: None, no_refine: false };
    load_scene_args(&args).map(|loaded| loaded.scene)
}

/// A built-in scene by name, or a glTF file by path; unknown names list what exists.
pub fn load_scene_args(args: &SceneArgs) -> Result<LoadedScene, AppError> {
    let loaded = find_scene(args)?;
    loaded.scene.check().map_err(|e| AppError::Input(e.to_string()))?;
    // Warnings only for a scene that will render: a refusal stays one line.
    for warning in loaded.gltf.iter().flat_map(|r| &r.warnings) {
        log::warn!("{warning}");
    }
    Ok(loaded)
}

fn find_scene(args: &SceneArgs) -> Result<LoadedScene, AppError> {
    let name = &args.scene;
    if let Some(scene) = scene::builtin(name) {
        // Nothing would read them: a built-in scene comes refined as it is.
        if args.max_edge.is_some() || args.no_refine {
            return Err(AppError::Input(format!(
                "--max-edge and --no-refine apply to .gltf/.glb scenes only, not the built-in '{name}': drop them"
            )));
        }
        return Ok(LoadedScene { scene, gltf: None });
    }
    let lower = name.to_ascii_lowercase();
    if lower.ends_with(".gltf") || lower.ends_with(".glb") {
        let options = scene::gltf::LoadOptions { max_edge: args.max_edge, no_refine: args.no_refine };
        let (scene, report) =
            scene::gltf::load(Path::new(name), &options).map_err(|e| AppError::Input(e.to_string()))?;
        return Ok(LoadedScene { scene, gltf: Some(report) });
    }
    Err(AppError::Input(format!(
        "unknown --scene '{name}': use a built-in scene ({}) or a .gltf/.glb file",
        scene::BUILTIN_SCENES.join(", ")
    )))
}

/// Parses `--budget`, if given.
pub fn parse_budget(budget: &Option<String>) -> Result<Option<u64>, AppError> {
    budget.as_deref().map(super::sizes::parse_size).transpose().map_err(AppError::Input)
}

/// A renderer for `settings`, once the settings are valid, the device can make its images
/// and the whole configuration fits the ledger's budget (the device's limit, or
/// `--budget` below it) beside what the ledger already holds. Refused before anything
/// large exists: the budget check asks the driver for the images' requirements without
/// allocating them.
pub fn checked_renderer(gpu: &Gpu, scene: Scene, settings: &RenderSettings) -> Result<Renderer, AppError> {
    settings.validate()?;
    settings.check_device_limit(gpu.limits().max_image_dimension2_d)?;
    crate::lightwave::budget::check_ledger(gpu, &scene, settings)?;
    Ok(Renderer::new(gpu, scene, settings.clone())?)
}

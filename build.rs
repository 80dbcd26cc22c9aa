//! Compiles every GLSL shader in `shaders-glsl/` to SPIR-V in `OUT_DIR`.
//!
//! The crate embeds the results with `include_bytes!` (see `src/gpu/shaders.rs`), so no
//! `.spv` file is ever committed. Shared code lives in `*.glsl` include files, which are
//! not compiled on their own. A GLSL error fails the build with the file name and the
//! compiler's message.
//!
//! The shader interface (binding numbers, constants, the frame uniform block) is defined
//! once in `src/lightwave/interface.rs`; this script writes it as `interface.glsl` and
//! `frame_uniforms.glsl` in `OUT_DIR`, where the shaders' `#include`s find them.
use std::path::{Path, PathBuf};

#[path = "src/lightwave/interface.rs"]
#[allow(dead_code)] // the build uses the GLSL text; the crate uses the rest
mod interface;

fn main() {
    let src_dir = Path::new("shaders-glsl");
    let out_dir = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    println!("cargo:rerun-if-changed={}", src_dir.display());
    println!("cargo:rerun-if-changed=src/lightwave/interface.rs");
    for (name, text) in
        [("interface.glsl", interface::glsl()), ("frame_uniforms.glsl", interface::frame_uniforms_glsl())]
    {
        std::fs::write(out_dir.join(name), text).expect("OUT_DIR is writable");
    }

    let compiler = shaderc::Compiler::new().expect("shaderc compiler");
    let mut failures = Vec::new();
    let mut entries: Vec<PathBuf> = std::fs::read_dir(src_dir)
        .expect("shaders-glsl/ exists")
        .map(|e| e.expect("readable dir entry").path())
        .collect();
    entries.sort();
    for path in &entries {
        println!("cargo:rerun-if-changed={}", path.display());
        let Some(kind) = shader_kind(path) else { continue };
        if let Err(message) = compile(&compiler, path, kind, &out_dir) {
            failures.push(message);
        }
    }
    if !failures.is_empty() {
        // Cargo shows a failing build script's stderr: the file and the compiler's words.
        eprintln!("{} shader(s) failed to compile:", failures.len());
        for f in &failures {
            eprintln!("{f}");
        }
        std::process::exit(1);
    }
}

fn shader_kind(path: &Path) -> Option<shaderc::ShaderKind> {
    match path.extension()?.to_str()? {
        "vert" => Some(shaderc::ShaderKind::Vertex),
        "frag" => Some(shaderc::ShaderKind::Fragment),
        "comp" => Some(shaderc::ShaderKind::Compute),
        _ => None, // .glsl include files
    }
}

fn compile(
    compiler: &shaderc::Compiler,
    path: &Path,
    kind: shaderc::ShaderKind,
    out_dir: &Path,
) -> Result<(), String> {
    let source = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut options = shaderc::CompileOptions::new().expect("shaderc options");
    options.set_target_env(shaderc::TargetEnv::Vulkan, shaderc::EnvVersion::Vulkan1_2 as u32);
    options.set_optimization_level(shaderc::OptimizationLevel::Performance);
    options.set_warnings_as_errors();
    options.set_include_callback(|name, _ty, _from, _depth| {
        let include = match name {
            "interface.glsl" | "frame_uniforms.glsl" => out_dir.join(name),
            _ => Path::new("shaders-glsl").join(name),
        };
        std::fs::read_to_string(&include)
            .map(|content| shaderc::ResolvedInclude { resolved_name: include.display().to_string(), content })
            .map_err(|e| format!("cannot include {}: {e}", include.display()))
    });
    let file_name = path.file_name().unwrap().to_string_lossy().to_string();
    let artifact = compiler
        .compile_into_spirv(&source, kind, &file_name, "main", Some(&options))
        .map_err(|e| format!("GLSL error in {}:\n{e}", path.display()))?;
    let out = out_dir.join(format!("{file_name}.spv"));
    std::fs::write(&out, artifact.as_binary_u8()).map_err(|e| format!("{}: {e}", out.display()))
}

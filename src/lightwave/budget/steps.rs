//! What `Renderer::new` allocates, step by step, for the estimate to replay: mirrored by
//! hand from the renderer, because the estimate must be known before anything large is
//! allocated, and checked against the real ledger by the `memory` tests.
use crate::gpu::image::texel_bytes;
use crate::gpu::{vk, Gpu, ImageDesc, MemoryKind, MemoryLocation};
use crate::lightwave::light_tree::LightNode;
use crate::lightwave::near_field;
use crate::lightwave::renderer::{self, FRAMES_IN_FLIGHT};
use crate::lightwave::scene_gpu;
use crate::lightwave::settings::RenderSettings;
use crate::lightwave::shading::{FrameUniforms, COLOR_FORMAT, DEPTH_FORMAT};
use crate::lightwave::shadows::{self, IndirectMapInfo};
use crate::lightwave::vpl::{self, Vpl};
use crate::scene::Scene;

/// One step of `Renderer::new` as the ledger sees it, in order (arena placement and the
/// peak depend on the order).
pub(super) enum Step {
    Buffer {
        name: &'static str,
        kind: MemoryKind,
        size: u64,
        location: MemoryLocation,
    },
    /// `Buffer::with_data` into device memory: where the CPU cannot map that memory, a
    /// staging buffer of the same size is allocated and freed after the copy.
    Uploaded {
        name: &'static str,
        size: u64,
    },
    Image {
        name: String,
        desc: ImageDesc<'static>,
    },
    /// A staging buffer allocated and freed at once (`readback::upload_image`).
    Staging {
        name: &'static str,
        size: u64,
    },
}

/// The steps of `Renderer::new`, mirrored from it, `SceneBuffers::upload`,
/// `TextureAtlas::upload`, `Targets::new` and `FrameSlot::new`. If one of those gains an
/// allocation, add it here: the test `the_estimate_equals_the_ledger` fails until the two
/// agree.
pub(super) fn renderer_steps(gpu: &Gpu, scene: &Scene, settings: &RenderSettings) -> Vec<Step> {
    use MemoryKind as K;
    use MemoryLocation as L;
    let mesh = &scene.mesh;
    let vec4s = mesh.vertex_count() as u64 * 16;
    let up = |name, size| Step::Uploaded { name, size };
    let mut steps = vec![
        up("scene positions", vec4s),
        up("scene normals", vec4s),
        up("scene albedo", vec4s),
        up("scene texcoords", vec4s),
        up("scene object ids", mesh.vertex_count() as u64 * 4),
        up("scene indices", mesh.indices.len() as u64 * 4),
    ];
    let max = gpu.limits().max_image_dimension2_d.min(8192);
    let atlas = scene_gpu::pack_atlas(&scene.textures, max);
    let atlas_usage = vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST;
    let atlas_desc = image_desc(
        K::SceneBuffer,
        (atlas.width.min(max), atlas.height.min(max)),
        vk::Format::R8G8B8A8_SRGB,
        atlas_usage,
    );
    steps.push(Step::Image { name: "texture atlas".into(), desc: atlas_desc });
    steps.push(Step::Staging { name: "image upload", size: atlas.width as u64 * atlas.height as u64 * 4 });
    steps.push(up("texture rectangles", (scene.textures.len() as u64 + 1) * 16));
    steps.extend(target_steps(settings, vec4s));
    let maps = settings.indirect_map_count().max(1) as u64;
    let vpls = vpl::vpl_count(settings.angle, settings.vpls_per_ray) as u64 * size_of::<Vpl>() as u64;
    let objects = scene.objects.len().max(1) as u64;
    for _ in 0..FRAMES_IN_FLIGHT {
        let b = |name, kind, size| Step::Buffer { name, kind, size, location: L::CpuToGpu };
        steps.push(b("frame uniforms", K::Uniform, size_of::<FrameUniforms>() as u64));
        steps.push(b("VPLs", K::VplBuffer, vpls));
        steps.push(b(
            "indirect shadow-map projections",
            K::Uniform,
            maps * size_of::<IndirectMapInfo>() as u64,
        ));
        steps.push(b("visibility clusters", K::VplBuffer, renderer::cluster_capacity(settings) * 16));
        steps.push(b("object transforms", K::SceneBuffer, objects * 64));
        let vertices = mesh.vertex_count();
        steps.push(b(
            "near-field ranges",
            K::PerVertexBuffer,
            near_field::range_capacity(settings, vertices) * 8,
        ));
        let sample = size_of::<near_field::NearSample>() as u64;
        steps.push(b(
            "near-field samples",
            K::PerVertexBuffer,
            near_field::sample_capacity(settings, vertices) * sample,
        ));
        let eyes = renderer::step_eye_capacity(settings) * size_of::<Vpl>() as u64;
        steps.push(b("in-between VPLs", K::VplBuffer, eyes));
        let vpl_count = vpl::vpl_count(settings.angle, settings.vpls_per_ray);
        let nodes = renderer::light_tree_capacity(settings, vpl_count);
        steps.push(b("light tree", K::VplBuffer, nodes * size_of::<LightNode>() as u64));
    }
    steps
}

/// `Targets::new`: colour target, readback, camera depth, the shadow maps, and the
/// per-vertex buffers.
fn target_steps(settings: &RenderSettings, per_vertex: u64) -> Vec<Step> {
    use MemoryKind as K;
    let screen = (settings.width, settings.height);
    let (sm_w, sm_h) = settings.shadow_map_size();
    let colour_usage = vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::TRANSFER_SRC;
    let depth_usage = vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT;
    let readback = screen.0 as u64 * screen.1 as u64 * texel_bytes(COLOR_FORMAT);
    let mut steps = vec![
        Step::Image {
            name: "colour target".into(),
            desc: image_desc(K::RenderTarget, screen, COLOR_FORMAT, colour_usage),
        },
        Step::Buffer {
            name: "colour readback",
            kind: K::Staging,
            size: readback,
            location: MemoryLocation::GpuToCpu,
        },
        Step::Image {
            name: "camera depth".into(),
            desc: image_desc(K::RenderTarget, screen, DEPTH_FORMAT, depth_usage),
        },
        Step::Image { name: "direct shadow map".into(), desc: shadows::shadow_map_desc("", sm_w, sm_h) },
    ];
    for i in 0..settings.indirect_map_count() {
        steps.push(Step::Image {
            name: format!("indirect shadow map {i}"),
            desc: shadows::shadow_map_desc("", sm_w, sm_h),
        });
    }
    for name in ["per-vertex visibility", "per-vertex irradiance"] {
        steps.push(Step::Buffer {
            name,
            kind: K::PerVertexBuffer,
            size: per_vertex,
            location: MemoryLocation::GpuOnly,
        });
    }
    steps
}

fn image_desc(
    kind: MemoryKind,
    (width, height): (u32, u32),
    format: vk::Format,
    usage: vk::ImageUsageFlags,
) -> ImageDesc<'static> {
    ImageDesc { name: "", kind, width, height, format, usage }
}

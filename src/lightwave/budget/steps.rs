//! What `Renderer::new` allocates, step by step, for the estimate to replay. The names,
//! sizes and usages come from the same descriptions the renderer creates its resources
//! from (`scene_buffer_plan`, `AtlasPlan`, `TargetPlan`, `SlotPlan`, `shadow_map_desc`);
//! only the order of those groups is written here again, and the `memory` tests check
//! it allocation by allocation and offset by offset.
use crate::gpu::{readback, BufferDesc, Gpu, ImageDesc};
use crate::lightwave::renderer::{SlotPlan, TargetPlan, FRAMES_IN_FLIGHT};
use crate::lightwave::scene_gpu::{scene_buffer_plan, AtlasPlan};
use crate::lightwave::settings::{Mode, RenderSettings};
use crate::lightwave::shadows;
use crate::lightwave::vpl;
use crate::scene::Scene;

/// One step of `Renderer::new` as the ledger sees it, in order (arena placement and the
/// peak depend on the order).
pub(super) enum Step {
    Buffer(BufferDesc<'static>),
    /// `Buffer::with_data`: where the CPU cannot map the buffer's memory, a staging
    /// buffer of the same size is allocated and freed after the copy.
    Uploaded(BufferDesc<'static>),
    Image {
        name: String,
        desc: ImageDesc<'static>,
    },
    /// A staging buffer allocated and freed at once (`readback::upload_image`).
    Staging(BufferDesc<'static>),
}

/// The steps of `Renderer::new`: `SceneBuffers::upload`, `TextureAtlas::upload`,
/// `Targets::new`, then `FrameSlot::new` once per frame in flight.
pub(super) fn renderer_steps(gpu: &Gpu, scene: &Scene, settings: &RenderSettings) -> Vec<Step> {
    let mut steps: Vec<Step> = scene_buffer_plan(scene).into_iter().map(Step::Uploaded).collect();
    let atlas = AtlasPlan::new(&scene.textures, AtlasPlan::max_side(gpu));
    steps.push(Step::Image { name: atlas.image.name.into(), desc: atlas.image });
    steps.push(Step::Staging(BufferDesc::upload_staging(readback::IMAGE_UPLOAD, atlas.upload_bytes)));
    steps.push(Step::Uploaded(atlas.rects));
    steps.extend(target_steps(settings, scene.mesh.vertex_count() as u32));
    let vertices = scene.mesh.vertex_count() as u32;
    let objects = scene.objects.len().max(1) as u32;
    let vpl_count = vpl::vpl_count(settings.angle, settings.vpls_per_ray);
    for _ in 0..FRAMES_IN_FLIGHT {
        let slot = SlotPlan::new(settings, (vertices, objects), vpl_count);
        steps.extend(slot.in_order().into_iter().map(|desc| Step::Buffer(*desc)));
    }
    if settings.mode == Mode::Reference {
        // Each frame uploads the CPU's irradiance through a staging buffer
        // (`Renderer::upload_reference_irradiance`), freed after the copy: past 4 MiB
        // (262,144 vertices) a dedicated allocation, which the peak must hold.
        let bytes = u64::from(vertices) * REFERENCE_BYTES_PER_VERTEX;
        steps.push(Step::Staging(BufferDesc::upload_staging(readback::BUFFER_UPLOAD, bytes)));
    }
    steps
}

/// What the reference mode uploads a frame per vertex: its irradiance as a vec4 of f32.
const REFERENCE_BYTES_PER_VERTEX: u64 = 16;

/// `Targets::new`, in its order: the colour target, its readback, the camera depth, the
/// shadow maps, the per-vertex buffers.
fn target_steps(settings: &RenderSettings, vertex_count: u32) -> Vec<Step> {
    let plan = TargetPlan::new(settings, vertex_count);
    let image = |desc: ImageDesc<'static>| Step::Image { name: desc.name.into(), desc };
    let (sm_w, sm_h) = settings.shadow_map_size();
    let map = |name: String| Step::Image { name, desc: shadows::shadow_map_desc("", sm_w, sm_h) };
    let mut steps = vec![image(plan.colour), Step::Buffer(plan.readback), image(plan.camera_depth)];
    steps.push(map("direct shadow map".into()));
    steps.extend((0..settings.indirect_map_count()).map(|i| map(format!("indirect shadow map {i}"))));
    steps.extend([Step::Buffer(plan.visibility), Step::Buffer(plan.irradiance)]);
    steps
}

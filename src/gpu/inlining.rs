//! Why long runs on lavapipe held memory (issue #19), and the one-time "settle" that stops it.
//!
//! **The trigger is lavapipe's, not ours.** Mesa 22.3's lavapipe (Debian 12's
//! `mesa-vulkan-drivers` 22.3.6) inlines uniform values into a shader: at pipeline creation
//! it looks for `if` conditions and loop bounds that read a uniform buffer at a constant
//! offset (shade.vert's `frame.counts.w == 1u ? direct_irradiance(..) : ..`). Each time
//! such a stage's state is dirtied, which every `vkCmdBindPipeline` and every
//! `vkCmdBindDescriptorSets` of a set with a uniform buffer does, the next draw clones the
//! shader's NIR, substitutes the current values and JIT-compiles a brand-new LLVM shader
//! (`update_inline_shader_state` in lvp_execute.c). The new shader is bound and never
//! deleted (22.3 keeps no cache of them); it is freed only when the device goes. One
//! frame binds the shade pipeline and its set once, so every frame that rasterizes leaked
//! one compiled vertex shader, about 280 KB of host memory, whatever the resolution or
//! number of shadow maps, and frames that draw nothing leaked nothing.
//!
//! Evidence: a breakpoint on `LLVMModuleCreateWithNameInContext` during
//! `profile --camera-moves` sees one new `draw_llvm_vs_variant0` module per frame (22 for
//! 20 frames), and `tests/soak.rs` (`lavapipe_recompiles_..._without_the_settle`) shows the
//! resident memory climbing with [`Gpu::set_inlining_settle`] off and flat with it on.
//!
//! **Why the settle holds.** lavapipe keeps inlining only while it pays: when one
//! evaluation shrinks the shader by less than half, it clears the stage's `can_inline`
//! for good and binds the pipeline's ordinary shader from then on. Values are substituted
//! only when the uniform buffers are dirty, so an evaluation made right after a draw
//! (buffers clean) with the pipeline bound again substitutes nothing, shrinks nothing,
//! and so ends inlining for that pipeline. That is what [`Settle`] records, once per
//! pipeline: after the first draw with it, bind it again and draw zero vertices. It costs
//! one extra bind, one empty draw and one ordinary compile per pipeline for the life of the
//! device (and drops the per-frame JIT, which also makes such frames faster). Newer Mesa
//! caches inlined variants by value, so there the settle is harmless; other drivers never
//! see it.
use ash::vk;
use std::cell::{Cell, RefCell};
use std::collections::HashMap;
use std::rc::Rc;

/// The graphics pipeline bound last in a command buffer that is still waiting for its
/// settle, with its pipeline's "settled" flag.
struct Pending {
    pipeline: vk::Pipeline,
    settled: Rc<Cell<bool>>,
}

/// Per device: whether the settle is on (lavapipe only) and what awaits it.
pub(crate) struct Settle {
    enabled: Cell<bool>,
    pending: RefCell<HashMap<vk::CommandBuffer, Pending>>,
}

impl Settle {
    pub fn new(enabled: bool) -> Settle {
        Settle { enabled: Cell::new(enabled), pending: RefCell::new(HashMap::new()) }
    }

    pub fn enabled(&self) -> bool {
        self.enabled.get()
    }

    pub fn set_enabled(&self, on: bool) {
        self.enabled.set(on);
        if !on {
            self.pending.borrow_mut().clear();
        }
    }

    /// A graphics pipeline was bound in `cmd`: remember it if it has not settled yet.
    pub fn bound(&self, cmd: vk::CommandBuffer, pipeline: vk::Pipeline, settled: &Rc<Cell<bool>>) {
        let mut pending = self.pending.borrow_mut();
        if self.enabled.get() && !settled.get() {
            pending.insert(cmd, Pending { pipeline, settled: settled.clone() });
        } else {
            pending.remove(&cmd);
        }
    }

    /// `cmd` starts recording anew: nothing bound in its last recording is pending.
    pub fn forget(&self, cmd: vk::CommandBuffer) {
        self.pending.borrow_mut().remove(&cmd);
    }

    /// Call after each draw: the first draw with an unsettled pipeline is followed by the
    /// settle (bind it again, draw nothing), which is valid with exactly the state the draw
    /// just used.
    pub fn after_draw(&self, device: &ash::Device, cmd: vk::CommandBuffer) {
        let Some(p) = self.pending.borrow_mut().remove(&cmd) else { return };
        if p.settled.replace(true) {
            return;
        }
        // SAFETY: recording state inside the rendering scope of the draw just recorded;
        // the pipeline is the one that draw used, so every binding it needs is in place.
        unsafe {
            device.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, p.pipeline);
            device.cmd_draw(cmd, 0, 1, 0, 0);
        }
    }
}

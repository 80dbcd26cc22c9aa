//! Why long runs on lavapipe held memory (issue #19), and the one-time "settle" that stops
//! it. This is the one place that says what the trigger was; docs/long-runs.md has the
//! figures.
//!
//! **The trigger is lavapipe's, not ours.** Mesa 22.3's lavapipe (Debian 12's
//! `mesa-vulkan-drivers` 22.3.6) inlines uniform values into shaders: at pipeline creation
//! it notes the `if` conditions and loop bounds that read a uniform buffer at a constant
//! offset (shade.vert's `frame.counts.w == 1u ? direct_irradiance(..) : ..`). Whenever such
//! a stage is dirtied, which every `vkCmdBindPipeline` does and so does every
//! `vkCmdBindDescriptorSets` of a set holding a uniform buffer, the next draw clones the
//! stage's NIR, substitutes the buffer's current values and JIT-compiles a brand-new
//! shader (`update_inline_shader_state` in lvp_execute.c). 22.3 keeps no cache of these
//! and never deletes one; they go with the device. A frame that rasterizes binds the shade
//! pipeline and its set once, so each such frame left one compiled vertex shader behind,
//! about 280 KB of host memory, whatever the resolution or the number of shadow maps
//! (their vertex shader is too small to be inlined, and the fragment and gather shaders
//! shrink too little to keep it up). Frames that draw nothing (`profile --static`) leaked
//! nothing. Our command buffers were never the cause: each frame slot's pool is reset
//! with `vkResetCommandPool` before it records (`Frame::begin`).
//!
//! Evidence: a gdb breakpoint on `LLVMModuleCreateWithNameInContext` during
//! `profile --camera-moves --frames 20 --warmup 0` sees 22 `draw_llvm_vs_variant0` modules
//! (one per frame) before the settle and 3 in all after it, in every mode; and
//! `tests/soak.rs` (`lavapipe_recompiles_the_shade_vertex_shader_every_frame_without_the_settle`)
//! turns the settle off with `Gpu::set_inlining_settle(false)` and measures ~290 KB of
//! resident memory per frame, against 0 with it on.
//!
//! **Why the settle holds.** lavapipe keeps inlining a stage only while it pays: when an
//! evaluation shrinks the shader by less than half (and no uniform is one it must inline,
//! true of all of ours), it clears the stage's `can_inline` for the pipeline's lifetime
//! and binds the pipeline's ordinary shader from then on. Values are substituted only
//! while the uniform buffers are dirty, and a draw cleans them. So re-binding the pipeline
//! right after its first draw and drawing zero vertices makes one evaluation that
//! substitutes nothing, shrinks nothing, and ends inlining for that pipeline: that is what
//! `Settle` records, once per graphics pipeline, in the command buffer of its first
//! draw. It costs one extra bind, one empty draw and one ordinary compile per pipeline for
//! the life of the device, and it removes a JIT compile from every frame (camera-only
//! frames got faster). It is on for lavapipe only (`VkDriverId` MESA_LLVMPIPE). A Mesa
//! that caches inlined variants by value (newer lavapipe) compiles one per distinct value
//! set, which our constant counts keep to one, so the settle is harmless there too.
//! Compute pipelines need none: the gather is compiled once (its inlining does not pay).
//!
//! The real cure is the driver's (or shaders that branch on specialization constants
//! instead of uniform values); this avoids the pattern at no cost meanwhile.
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
        let Some(pipeline) = self.take(cmd) else { return };
        // SAFETY: recording state inside the rendering scope of the draw just recorded;
        // the pipeline is the one that draw used, so every binding it needs is in place.
        unsafe {
            device.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, pipeline);
            device.cmd_draw(cmd, 0, 1, 0, 0);
        }
    }

    /// The pipeline a draw in `cmd` just used, if it still needs its settle (now marked
    /// settled: the settle is recorded once per pipeline).
    fn take(&self, cmd: vk::CommandBuffer) -> Option<vk::Pipeline> {
        let p = self.pending.borrow_mut().remove(&cmd)?;
        (!p.settled.replace(true)).then_some(p.pipeline)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ash::vk::Handle;

    fn handles() -> (vk::CommandBuffer, vk::CommandBuffer, vk::Pipeline) {
        (vk::CommandBuffer::from_raw(1), vk::CommandBuffer::from_raw(2), vk::Pipeline::from_raw(7))
    }

    #[test]
    fn a_pipeline_settles_once_after_its_first_draw_in_the_buffer_it_was_bound_in() {
        let (a, b, pipeline) = handles();
        let settle = Settle::new(true);
        let settled = Rc::new(Cell::new(false));
        settle.bound(a, pipeline, &settled);
        assert_eq!(settle.take(b), None, "another command buffer's draw is not this pipeline's");
        assert_eq!(settle.take(a), Some(pipeline));
        assert!(settled.get());
        assert_eq!(settle.take(a), None, "one settle per draw after a bind");
        settle.bound(a, pipeline, &settled);
        assert_eq!(settle.take(a), None, "and one per pipeline");
    }

    #[test]
    fn binding_a_settled_pipeline_or_starting_over_clears_what_was_pending() {
        let (a, _, pipeline) = handles();
        let settle = Settle::new(true);
        let (fresh, done) = (Rc::new(Cell::new(false)), Rc::new(Cell::new(true)));
        settle.bound(a, pipeline, &fresh);
        settle.bound(a, vk::Pipeline::from_raw(8), &done);
        assert_eq!(settle.take(a), None, "the draw used the settled pipeline bound last");
        settle.bound(a, pipeline, &fresh);
        settle.forget(a);
        assert_eq!(settle.take(a), None, "a new recording starts with nothing bound");
        assert!(!fresh.get(), "still unsettled: its settle comes after its next draw");
    }

    #[test]
    fn off_it_records_nothing() {
        let (a, _, pipeline) = handles();
        let settle = Settle::new(false);
        let settled = Rc::new(Cell::new(false));
        settle.bound(a, pipeline, &settled);
        assert_eq!(settle.take(a), None);
        assert!(!settled.get());
    }
}

//! Presentation: a window's surface, its swapchain, and the semaphores between them.
//!
//! - [`Surface`] keeps the window alive (an `Arc`) for as long as the `VkSurfaceKHR`
//!   exists, so the surface can never outlive its window;
//! - [`Swapchain`] owns the images' views and one "render finished" semaphore per image:
//!   an image is only re-acquired after its previous present finished with it, so that
//!   semaphore is free again by then (a per-frame-in-flight one would not be);
//! - [`Semaphore`] is a plain binary semaphore (the viewer's per-frame "image available");
//! - [`composite`] records the commands that put a frame and the overlay on an image.
//!
//! Nothing here waits for the GPU: the owner waits for the device to be idle before it
//! drops or recreates a swapchain (resize, settings change, exit).
pub mod composite;

use super::{Gpu, GpuError, GpuResult};
use ash::vk;
use raw_window_handle::{HasDisplayHandle, HasWindowHandle, RawDisplayHandle};
use std::ffi::CStr;
use std::sync::Arc;

/// How long an acquire may block before it is an error (a stuck presentation engine).
const ACQUIRE_TIMEOUT_NS: u64 = 10_000_000_000;

/// The instance extensions a surface on this display needs (`VK_KHR_surface` plus the
/// platform's one), for [`GpuOptions::extra_instance_extensions`](super::GpuOptions).
pub fn required_instance_extensions(display: RawDisplayHandle) -> GpuResult<Vec<&'static CStr>> {
    let names = ash_window::enumerate_required_extensions(display).map_err(|e| {
        GpuError::Unsupported(format!("this window system has no Vulkan surface extension ({e})"))
    })?;
    // SAFETY: ash-window returns pointers to its own `'static` NUL-terminated names.
    Ok(names.iter().map(|&p| unsafe { CStr::from_ptr(p) }).collect())
}

/// A `VkSurfaceKHR` for one window.
pub struct Surface {
    loader: ash::khr::surface::Instance,
    pub handle: vk::SurfaceKHR,
    gpu: Gpu,
    /// Dropped after the surface (fields drop after `drop`): the window outlives it.
    _window: Arc<dyn std::any::Any>,
}

impl Surface {
    /// Creates the surface of `window` on the device's instance, which must have been
    /// opened with [`required_instance_extensions`] of the window's display.
    pub fn new<W>(gpu: &Gpu, window: Arc<W>) -> GpuResult<Surface>
    where
        W: HasDisplayHandle + HasWindowHandle + 'static,
    {
        let unsupported =
            |e: raw_window_handle::HandleError| GpuError::Unsupported(format!("window handle: {e}"));
        let display = window.display_handle().map_err(unsupported)?.as_raw();
        let raw_window = window.window_handle().map_err(unsupported)?.as_raw();
        let entry = &gpu.0.entry;
        let instance = &gpu.0.instance;
        // SAFETY: the handles come from a live window, which `_window` keeps alive until
        // the surface is destroyed in `drop`.
        let handle = unsafe { ash_window::create_surface(entry, instance, display, raw_window, None) }
            .map_err(|e| GpuError::vk("vkCreate*SurfaceKHR", e))?;
        let loader = ash::khr::surface::Instance::new(entry, instance);
        let surface = Surface { loader, handle, gpu: gpu.clone(), _window: window };
        // SAFETY: plain query on a live surface.
        let supported = unsafe {
            surface.loader.get_physical_device_surface_support(gpu.0.physical, gpu.0.queue_family, handle)
        }
        .map_err(|e| GpuError::vk("vkGetPhysicalDeviceSurfaceSupportKHR", e))?;
        if !supported {
            return Err(GpuError::Unsupported(format!(
                "{} cannot present to this window from its graphics queue",
                gpu.name()
            )));
        }
        Ok(surface)
    }

    fn capabilities(&self) -> GpuResult<vk::SurfaceCapabilitiesKHR> {
        // SAFETY: plain query on a live surface.
        unsafe { self.loader.get_physical_device_surface_capabilities(self.gpu.0.physical, self.handle) }
            .map_err(|e| GpuError::vk("vkGetPhysicalDeviceSurfaceCapabilitiesKHR", e))
    }

    /// The present modes this surface offers.
    pub fn present_modes(&self) -> GpuResult<Vec<vk::PresentModeKHR>> {
        // SAFETY: plain query on a live surface.
        unsafe { self.loader.get_physical_device_surface_present_modes(self.gpu.0.physical, self.handle) }
            .map_err(|e| GpuError::vk("vkGetPhysicalDeviceSurfacePresentModesKHR", e))
    }

    fn formats(&self) -> GpuResult<Vec<vk::SurfaceFormatKHR>> {
        // SAFETY: plain query on a live surface.
        unsafe { self.loader.get_physical_device_surface_formats(self.gpu.0.physical, self.handle) }
            .map_err(|e| GpuError::vk("vkGetPhysicalDeviceSurfaceFormatsKHR", e))
    }

    /// The size a swapchain must have now: the window's, where the surface says it
    /// (X11 always does), else `wanted` clamped to what the surface allows. Zero while
    /// the window is minimised.
    pub fn extent(&self, wanted: vk::Extent2D) -> GpuResult<vk::Extent2D> {
        Ok(extent_for(&self.capabilities()?, wanted))
    }
}

impl Drop for Surface {
    fn drop(&mut self) {
        // SAFETY: the owner dropped every swapchain of this surface first (field order).
        unsafe { self.loader.destroy_surface(self.handle, None) };
    }
}

fn extent_for(caps: &vk::SurfaceCapabilitiesKHR, wanted: vk::Extent2D) -> vk::Extent2D {
    if caps.current_extent.width != u32::MAX {
        return caps.current_extent;
    }
    vk::Extent2D {
        width: wanted.width.clamp(caps.min_image_extent.width, caps.max_image_extent.width),
        height: wanted.height.clamp(caps.min_image_extent.height, caps.max_image_extent.height),
    }
}

/// The sRGB formats first: the renderer's target is R8G8B8A8_SRGB, and a blit between
/// two sRGB images decodes and re-encodes consistently, so the bytes arrive unchanged.
fn choose_format(formats: &[vk::SurfaceFormatKHR]) -> GpuResult<vk::SurfaceFormatKHR> {
    let preferred = [vk::Format::B8G8R8A8_SRGB, vk::Format::R8G8B8A8_SRGB];
    let srgb = formats
        .iter()
        .find(|f| preferred.contains(&f.format) && f.color_space == vk::ColorSpaceKHR::SRGB_NONLINEAR);
    match (srgb, formats.first()) {
        (Some(f), _) => Ok(*f),
        (None, Some(f)) => {
            log::warn!("no sRGB swapchain format; using {:?}, colours will look darker", f.format);
            Ok(*f)
        }
        (None, None) => Err(GpuError::Unsupported("the surface offers no format".into())),
    }
}

/// The first of `wanted` the surface offers, else FIFO (which every surface has).
fn choose_present_mode(offered: &[vk::PresentModeKHR], wanted: &[vk::PresentModeKHR]) -> vk::PresentModeKHR {
    wanted.iter().copied().find(|m| offered.contains(m)).unwrap_or(vk::PresentModeKHR::FIFO)
}

/// What [`Swapchain::acquire`] got.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Acquired {
    /// Image `index` will be ready when the semaphore signals; `suboptimal`: recreate
    /// after presenting it.
    Image { index: u32, suboptimal: bool },
    /// The window changed: recreate before drawing.
    OutOfDate,
}

/// A swapchain with a view and a "render finished" semaphore per image.
pub struct Swapchain {
    loader: ash::khr::swapchain::Device,
    handle: vk::SwapchainKHR,
    pub images: Vec<vk::Image>,
    pub views: Vec<vk::ImageView>,
    render_finished: Vec<Semaphore>,
    pub format: vk::Format,
    pub extent: vk::Extent2D,
    pub present_mode: vk::PresentModeKHR,
    /// Whether images can be copied out (screenshots).
    pub readable: bool,
    gpu: Gpu,
}

impl Swapchain {
    /// A swapchain for the surface at its current size, with the first of `modes` it
    /// offers (FIFO otherwise). `old` (if any) is retired; the caller drops it after this
    /// returns, with the device idle. `None` while the window has no area (minimised).
    pub fn new(
        gpu: &Gpu,
        surface: &Surface,
        wanted: vk::Extent2D,
        modes: &[vk::PresentModeKHR],
        old: Option<&Swapchain>,
    ) -> GpuResult<Option<Swapchain>> {
        let caps = surface.capabilities()?;
        let extent = extent_for(&caps, wanted);
        if extent.width == 0 || extent.height == 0 {
            return Ok(None);
        }
        let needed = vk::ImageUsageFlags::TRANSFER_DST | vk::ImageUsageFlags::COLOR_ATTACHMENT;
        if !caps.supported_usage_flags.contains(needed) {
            return Err(GpuError::Unsupported(format!(
                "swapchain images cannot be blit and draw targets (usage {:?})",
                caps.supported_usage_flags
            )));
        }
        let readable = caps.supported_usage_flags.contains(vk::ImageUsageFlags::TRANSFER_SRC);
        let usage = if readable { needed | vk::ImageUsageFlags::TRANSFER_SRC } else { needed };
        let format = choose_format(&surface.formats()?)?;
        let present_mode = choose_present_mode(&surface.present_modes()?, modes);
        let mut count = caps.min_image_count + 1;
        if caps.max_image_count > 0 {
            count = count.min(caps.max_image_count);
        }
        let info = vk::SwapchainCreateInfoKHR::default()
            .surface(surface.handle)
            .min_image_count(count)
            .image_format(format.format)
            .image_color_space(format.color_space)
            .image_extent(extent)
            .image_array_layers(1)
            .image_usage(usage)
            .image_sharing_mode(vk::SharingMode::EXCLUSIVE)
            .pre_transform(caps.current_transform)
            .composite_alpha(composite_alpha(caps.supported_composite_alpha))
            .present_mode(present_mode)
            .clipped(true)
            .old_swapchain(old.map(|o| o.handle).unwrap_or_default());
        let loader = ash::khr::swapchain::Device::new(&gpu.0.instance, &gpu.0.device);
        // SAFETY: valid device, surface and create info; `chain` destroys it on drop.
        let handle = unsafe { loader.create_swapchain(&info, None) }
            .map_err(|e| GpuError::vk("vkCreateSwapchainKHR", e))?;
        let mut chain = Swapchain {
            loader,
            handle,
            images: Vec::new(),
            views: Vec::new(),
            render_finished: Vec::new(),
            format: format.format,
            extent,
            present_mode,
            readable,
            gpu: gpu.clone(),
        };
        chain.create_per_image()?;
        log::info!(
            "swapchain {}x{} {:?} {:?}, {} images",
            extent.width,
            extent.height,
            format.format,
            present_mode,
            chain.images.len()
        );
        Ok(Some(chain))
    }

    fn create_per_image(&mut self) -> GpuResult<()> {
        // SAFETY: a live swapchain; its images belong to it and are never destroyed by us.
        self.images = unsafe { self.loader.get_swapchain_images(self.handle) }
            .map_err(|e| GpuError::vk("vkGetSwapchainImagesKHR", e))?;
        for &image in &self.images {
            let info = vk::ImageViewCreateInfo::default()
                .image(image)
                .view_type(vk::ImageViewType::TYPE_2D)
                .format(self.format)
                .subresource_range(composite::color_range());
            // SAFETY: a swapchain image of this format; the view is destroyed on drop.
            let view = unsafe { self.gpu.device().create_image_view(&info, None) }
                .map_err(|e| GpuError::vk("vkCreateImageView", e))?;
            self.views.push(view);
            self.render_finished.push(Semaphore::new(&self.gpu)?);
        }
        Ok(())
    }

    /// Asks for the next image; `signal` is signalled when it may be written.
    pub fn acquire(&self, signal: &Semaphore) -> GpuResult<Acquired> {
        // SAFETY: a live swapchain; `signal` is unsignalled with no pending operation
        // (the caller waited for the frame that last used it).
        let result = unsafe {
            self.loader.acquire_next_image(self.handle, ACQUIRE_TIMEOUT_NS, signal.handle, vk::Fence::null())
        };
        match result {
            Ok((index, suboptimal)) => Ok(Acquired::Image { index, suboptimal }),
            Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => Ok(Acquired::OutOfDate),
            Err(e) => Err(GpuError::vk("vkAcquireNextImageKHR", e)),
        }
    }

    /// The semaphore the frame drawing image `index` signals and the present waits on.
    pub fn render_finished(&self, index: u32) -> &Semaphore {
        &self.render_finished[index as usize]
    }

    /// Presents image `index` once its render-finished semaphore signals. `Ok(true)`:
    /// the swapchain no longer matches the window (suboptimal or out of date): recreate.
    pub fn present(&self, index: u32) -> GpuResult<bool> {
        let waits = [self.render_finished(index).handle];
        let chains = [self.handle];
        let indices = [index];
        let info =
            vk::PresentInfoKHR::default().wait_semaphores(&waits).swapchains(&chains).image_indices(&indices);
        // SAFETY: the image was acquired and a submission signalling `waits` is queued.
        match unsafe { self.loader.queue_present(self.gpu.0.queue, &info) } {
            Ok(suboptimal) => Ok(suboptimal),
            Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => Ok(true),
            Err(e) => Err(GpuError::vk("vkQueuePresentKHR", e)),
        }
    }
}

fn composite_alpha(supported: vk::CompositeAlphaFlagsKHR) -> vk::CompositeAlphaFlagsKHR {
    [vk::CompositeAlphaFlagsKHR::OPAQUE, vk::CompositeAlphaFlagsKHR::INHERIT]
        .into_iter()
        .find(|&f| supported.contains(f))
        .unwrap_or(vk::CompositeAlphaFlagsKHR::OPAQUE)
}

impl Drop for Swapchain {
    fn drop(&mut self) {
        self.render_finished.clear();
        // SAFETY: the owner waited for the device to be idle; the images go with the
        // swapchain, only the views are ours.
        unsafe {
            for &view in &self.views {
                self.gpu.device().destroy_image_view(view, None);
            }
            self.loader.destroy_swapchain(self.handle, None);
        }
    }
}

/// A binary semaphore, destroyed on drop.
pub struct Semaphore {
    gpu: Gpu,
    pub handle: vk::Semaphore,
}

impl Semaphore {
    pub fn new(gpu: &Gpu) -> GpuResult<Semaphore> {
        // SAFETY: valid device and create info.
        let handle = unsafe { gpu.device().create_semaphore(&vk::SemaphoreCreateInfo::default(), None) }
            .map_err(|e| GpuError::vk("vkCreateSemaphore", e))?;
        Ok(Semaphore { gpu: gpu.clone(), handle })
    }
}

impl Drop for Semaphore {
    fn drop(&mut self) {
        // SAFETY: the owner waited for the device, so no wait or signal is pending.
        unsafe { self.gpu.device().destroy_semaphore(self.handle, None) };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn format(format: vk::Format) -> vk::SurfaceFormatKHR {
        vk::SurfaceFormatKHR { format, color_space: vk::ColorSpaceKHR::SRGB_NONLINEAR }
    }

    #[test]
    fn srgb_formats_win_and_modes_fall_back_to_fifo() {
        let offered = [format(vk::Format::B8G8R8A8_UNORM), format(vk::Format::B8G8R8A8_SRGB)];
        assert_eq!(choose_format(&offered).unwrap().format, vk::Format::B8G8R8A8_SRGB);
        assert_eq!(choose_format(&offered[..1]).unwrap().format, vk::Format::B8G8R8A8_UNORM);
        use vk::PresentModeKHR as P;
        assert_eq!(choose_present_mode(&[P::FIFO, P::MAILBOX], &[P::IMMEDIATE, P::MAILBOX]), P::MAILBOX);
        assert_eq!(choose_present_mode(&[P::FIFO], &[P::IMMEDIATE]), P::FIFO);
    }

    #[test]
    fn the_window_size_wins_unless_the_surface_leaves_it_to_us() {
        let mut caps = vk::SurfaceCapabilitiesKHR {
            current_extent: vk::Extent2D { width: 320, height: 180 },
            min_image_extent: vk::Extent2D { width: 1, height: 1 },
            max_image_extent: vk::Extent2D { width: 4096, height: 4096 },
            ..Default::default()
        };
        let wanted = vk::Extent2D { width: 5000, height: 100 };
        assert_eq!(extent_for(&caps, wanted), vk::Extent2D { width: 320, height: 180 });
        caps.current_extent = vk::Extent2D { width: u32::MAX, height: u32::MAX };
        assert_eq!(extent_for(&caps, wanted), vk::Extent2D { width: 4096, height: 100 });
    }
}

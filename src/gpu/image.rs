//! 2D images with a dedicated allocation each, so their memory figure is exactly the
//! driver's `VkMemoryRequirements` (the thesis's memory analysis is about these).
use super::memory::{AllocationRequest, DedicatedTo, MemoryKind, MemoryLocation};
use super::{memory::Allocation, Gpu, GpuError, GpuResult};
use ash::vk;

pub struct ImageDesc<'a> {
    pub name: &'a str,
    pub kind: MemoryKind,
    pub width: u32,
    pub height: u32,
    pub format: vk::Format,
    pub usage: vk::ImageUsageFlags,
}

pub struct Image {
    gpu: Gpu,
    pub handle: vk::Image,
    pub view: vk::ImageView,
    pub width: u32,
    pub height: u32,
    pub format: vk::Format,
    pub aspect: vk::ImageAspectFlags,
    /// The driver's `VkMemoryRequirements` for this image.
    pub requirements: vk::MemoryRequirements,
    allocation: Option<Allocation>,
}

pub fn is_depth(format: vk::Format) -> bool {
    matches!(
        format,
        vk::Format::D32_SFLOAT
            | vk::Format::D16_UNORM
            | vk::Format::D24_UNORM_S8_UINT
            | vk::Format::D32_SFLOAT_S8_UINT
    )
}

/// Bytes a texel of `format` takes in a tightly packed copy.
pub fn texel_bytes(format: vk::Format) -> u64 {
    match format {
        vk::Format::R16G16B16A16_SFLOAT => 8,
        vk::Format::D16_UNORM => 2,
        _ => 4,
    }
}

impl ImageDesc<'_> {
    /// What the ledger records it holds, e.g. "3840x2160 D32_SFLOAT".
    pub fn detail(&self) -> String {
        format!("{}x{} {:?}", self.width, self.height, self.format)
    }
}

impl Image {
    /// Asks the driver for the image's memory requirements without allocating, so budgets
    /// can be checked before anything large exists.
    pub fn query_requirements(gpu: &Gpu, desc: &ImageDesc) -> GpuResult<vk::MemoryRequirements> {
        let device = gpu.device();
        let handle = create_image(device, desc)?;
        // SAFETY: `handle` is live, unbound, and destroyed right after the query.
        let req = unsafe { device.get_image_memory_requirements(handle) };
        unsafe { device.destroy_image(handle, None) };
        Ok(req)
    }

    pub fn new(gpu: &Gpu, desc: &ImageDesc) -> GpuResult<Image> {
        let device = gpu.device();
        let handle = create_image(device, desc)?;
        // SAFETY: `handle` is a live image.
        let requirements = unsafe { device.get_image_memory_requirements(handle) };
        let aspect =
            if is_depth(desc.format) { vk::ImageAspectFlags::DEPTH } else { vk::ImageAspectFlags::COLOR };
        let mut image = Image {
            gpu: gpu.clone(),
            handle,
            view: vk::ImageView::null(),
            width: desc.width,
            height: desc.height,
            format: desc.format,
            aspect,
            requirements,
            allocation: None,
        };
        let request = AllocationRequest {
            name: desc.name,
            kind: desc.kind,
            detail: desc.detail(),
            requirements,
            location: MemoryLocation::GpuOnly,
            dedicated: Some(DedicatedTo::Image(handle)),
        };
        let allocation = gpu.0.memory.borrow_mut().allocate(device, request)?;
        // SAFETY: dedicated allocation of exactly the required size.
        let bound = unsafe { device.bind_image_memory(handle, allocation.memory, 0) };
        image.allocation = Some(allocation);
        bound.map_err(|e| GpuError::vk("vkBindImageMemory", e))?;
        let view_info = vk::ImageViewCreateInfo::default()
            .image(handle)
            .view_type(vk::ImageViewType::TYPE_2D)
            .format(desc.format)
            .subresource_range(image.full_range());
        // SAFETY: the image is bound to memory.
        image.view = unsafe { device.create_image_view(&view_info, None) }
            .map_err(|e| GpuError::vk("vkCreateImageView", e))?;
        Ok(image)
    }

    pub fn full_range(&self) -> vk::ImageSubresourceRange {
        vk::ImageSubresourceRange::default().aspect_mask(self.aspect).level_count(1).layer_count(1)
    }

    pub fn extent(&self) -> vk::Extent2D {
        vk::Extent2D { width: self.width, height: self.height }
    }

    /// Bytes of a tightly packed copy of the image.
    pub fn packed_bytes(&self) -> u64 {
        self.width as u64 * self.height as u64 * texel_bytes(self.format)
    }
}

fn create_image(device: &ash::Device, desc: &ImageDesc) -> GpuResult<vk::Image> {
    let info = vk::ImageCreateInfo::default()
        .image_type(vk::ImageType::TYPE_2D)
        .format(desc.format)
        .extent(vk::Extent3D { width: desc.width, height: desc.height, depth: 1 })
        .mip_levels(1)
        .array_layers(1)
        .samples(vk::SampleCountFlags::TYPE_1)
        .tiling(vk::ImageTiling::OPTIMAL)
        .usage(desc.usage)
        .initial_layout(vk::ImageLayout::UNDEFINED);
    // SAFETY: valid device and create info.
    unsafe { device.create_image(&info, None) }.map_err(|e| GpuError::vk("vkCreateImage", e))
}

impl Drop for Image {
    fn drop(&mut self) {
        let device = self.gpu.device();
        // SAFETY: the owner waited for the GPU to finish with this image.
        unsafe {
            if self.view != vk::ImageView::null() {
                device.destroy_image_view(self.view, None);
            }
            device.destroy_image(self.handle, None);
        }
        if let Some(a) = self.allocation.take() {
            self.gpu.0.memory.borrow_mut().free(device, a);
        }
    }
}

/// A depth-compare sampler for shadow maps (hardware 2×2 PCF where linear filtering of
/// the depth format is supported), or a plain sampler; freed on drop.
pub struct Sampler {
    gpu: Gpu,
    pub handle: vk::Sampler,
}

impl Sampler {
    pub fn shadow(gpu: &Gpu, linear: bool) -> GpuResult<Sampler> {
        let filter = if linear { vk::Filter::LINEAR } else { vk::Filter::NEAREST };
        // Clamp to a border of depth 1 ("far"), so points outside the map are lit.
        let info = vk::SamplerCreateInfo::default()
            .mag_filter(filter)
            .min_filter(filter)
            .mipmap_mode(vk::SamplerMipmapMode::NEAREST)
            .address_mode_u(vk::SamplerAddressMode::CLAMP_TO_BORDER)
            .address_mode_v(vk::SamplerAddressMode::CLAMP_TO_BORDER)
            .address_mode_w(vk::SamplerAddressMode::CLAMP_TO_BORDER)
            .border_color(vk::BorderColor::FLOAT_OPAQUE_WHITE)
            .compare_enable(true)
            .compare_op(vk::CompareOp::LESS_OR_EQUAL)
            .max_lod(0.0);
        Self::create(gpu, &info)
    }

    /// Bilinear, clamped: for the texture atlas, whose padding makes clamping safe.
    pub fn linear_clamp(gpu: &Gpu) -> GpuResult<Sampler> {
        let info = vk::SamplerCreateInfo::default()
            .mag_filter(vk::Filter::LINEAR)
            .min_filter(vk::Filter::LINEAR)
            .address_mode_u(vk::SamplerAddressMode::CLAMP_TO_EDGE)
            .address_mode_v(vk::SamplerAddressMode::CLAMP_TO_EDGE)
            .max_lod(0.0);
        Self::create(gpu, &info)
    }

    /// Nearest-texel, unfiltered reads of raw depth (for per-vertex tests in compute).
    pub fn nearest(gpu: &Gpu) -> GpuResult<Sampler> {
        let info = vk::SamplerCreateInfo::default()
            .mag_filter(vk::Filter::NEAREST)
            .min_filter(vk::Filter::NEAREST)
            .address_mode_u(vk::SamplerAddressMode::CLAMP_TO_BORDER)
            .address_mode_v(vk::SamplerAddressMode::CLAMP_TO_BORDER)
            .border_color(vk::BorderColor::FLOAT_OPAQUE_WHITE)
            .max_lod(0.0);
        Self::create(gpu, &info)
    }

    fn create(gpu: &Gpu, info: &vk::SamplerCreateInfo) -> GpuResult<Sampler> {
        // SAFETY: valid device and create info.
        let handle = unsafe { gpu.device().create_sampler(info, None) }
            .map_err(|e| GpuError::vk("vkCreateSampler", e))?;
        Ok(Sampler { gpu: gpu.clone(), handle })
    }
}

impl Drop for Sampler {
    fn drop(&mut self) {
        // SAFETY: the owner waited for the GPU.
        unsafe { self.gpu.device().destroy_sampler(self.handle, None) };
    }
}

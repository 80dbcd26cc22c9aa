//! Buffers. Small ones are sub-allocated from the arenas, large ones are dedicated; both
//! come from the ledger and go back to it on drop.
use super::memory::{AllocationRequest, DedicatedTo, MemoryKind, MemoryLocation};
use super::{memory::Allocation, Gpu, GpuError, GpuResult};
use ash::vk;

/// The name of the staging buffer [`Buffer::with_data`] copies through.
pub const STAGING_UPLOAD: &str = "staging upload";

/// What to make.
#[derive(Clone, Copy, Debug)]
pub struct BufferDesc<'a> {
    pub name: &'a str,
    pub kind: MemoryKind,
    pub size: u64,
    pub usage: vk::BufferUsageFlags,
    pub location: MemoryLocation,
}

impl<'a> BufferDesc<'a> {
    /// What the ledger records it holds.
    pub fn detail(&self) -> String {
        format!("buffer, {} B", self.size)
    }

    /// A host-visible buffer of `size` bytes that an upload copies from.
    pub fn upload_staging(name: &'a str, size: u64) -> Self {
        BufferDesc {
            name,
            kind: MemoryKind::Staging,
            size,
            usage: vk::BufferUsageFlags::TRANSFER_SRC,
            location: MemoryLocation::CpuToGpu,
        }
    }
}

pub struct Buffer {
    gpu: Gpu,
    pub handle: vk::Buffer,
    pub size: u64,
    allocation: Option<Allocation>,
}

impl Buffer {
    /// Asks the driver for the memory requirements of the buffer `desc` describes,
    /// without allocating (the buffer is created unbound and destroyed at once), so the
    /// memory estimate places it exactly as the ledger will.
    pub fn query_requirements(gpu: &Gpu, desc: &BufferDesc) -> GpuResult<vk::MemoryRequirements> {
        let device = gpu.device();
        let handle = create_buffer(gpu, desc)?;
        // SAFETY: `handle` is live, unbound, and destroyed right after the query.
        let requirements = unsafe { device.get_buffer_memory_requirements(handle) };
        unsafe { device.destroy_buffer(handle, None) };
        Ok(requirements)
    }

    pub fn new(gpu: &Gpu, desc: &BufferDesc) -> GpuResult<Buffer> {
        let device = gpu.device();
        let handle = create_buffer(gpu, desc)?;
        // SAFETY: `handle` is a live buffer.
        let requirements = unsafe { device.get_buffer_memory_requirements(handle) };
        let request = AllocationRequest {
            name: desc.name,
            kind: desc.kind,
            detail: desc.detail(),
            requirements,
            location: desc.location,
            dedicated: (requirements.size >= super::memory::DEDICATED_THRESHOLD)
                .then_some(DedicatedTo::Buffer(handle)),
        };
        let allocation = match gpu.0.memory.borrow_mut().allocate(device, request) {
            Ok(a) => a,
            Err(e) => {
                // SAFETY: never bound, never used.
                unsafe { device.destroy_buffer(handle, None) };
                return Err(e);
            }
        };
        // SAFETY: the allocation is large enough and aligned (the ledger used the requirements).
        let bound = unsafe { device.bind_buffer_memory(handle, allocation.memory, allocation.offset) };
        // Held before the bind's result is checked, as `Image::new` does, so that a failed
        // bind still gives the memory back to the ledger when the buffer drops.
        let buffer = Buffer { gpu: gpu.clone(), handle, size: desc.size, allocation: Some(allocation) };
        bound.map_err(|e| GpuError::vk("vkBindBufferMemory", e))?;
        Ok(buffer)
    }

    /// A buffer filled with `data`: mapped directly where the memory is host-visible
    /// (lavapipe, resizable BAR), else through a staging copy.
    pub fn with_data(gpu: &Gpu, desc: &BufferDesc, data: &[u8]) -> GpuResult<Buffer> {
        let buffer = Buffer::new(gpu, desc)?;
        if buffer.is_mapped() {
            buffer.write(0, data);
        } else {
            let staging = Buffer::new(gpu, &BufferDesc::upload_staging(STAGING_UPLOAD, data.len() as u64))?;
            staging.write(0, data);
            super::commands::one_shot(gpu, |cmd| {
                let region = vk::BufferCopy::default().size(data.len() as u64);
                // SAFETY: both buffers are live and large enough.
                unsafe { gpu.device().cmd_copy_buffer(cmd, staging.handle, buffer.handle, &[region]) };
            })?;
        }
        Ok(buffer)
    }

    pub fn is_mapped(&self) -> bool {
        self.allocation.as_ref().and_then(|a| a.mapped).is_some()
    }

    /// Writes bytes at `offset`; panics if the buffer is not host-visible or too small
    /// (both are programming errors, not input errors).
    pub fn write(&self, offset: u64, data: &[u8]) {
        assert!(offset + data.len() as u64 <= self.size, "write past the end of a buffer");
        let ptr = self.allocation.as_ref().and_then(|a| a.mapped).expect("buffer is host-visible");
        // SAFETY: the mapping covers [offset, offset + len) (checked above); the memory
        // is host-coherent, so no flush is needed.
        unsafe { std::ptr::copy_nonoverlapping(data.as_ptr(), ptr.add(offset as usize), data.len()) };
    }

    /// The whole mapped buffer as `T`s, to write in place (host-visible buffers only,
    /// while the GPU does not use it, as for [`Buffer::write`]); panics where it is not
    /// host-visible. Saves building the contents in host memory and copying them in.
    pub fn mapped_mut<T: bytemuck::Pod>(&mut self) -> &mut [T] {
        let ptr = self.allocation.as_ref().and_then(|a| a.mapped).expect("buffer is host-visible");
        let count = self.size as usize / std::mem::size_of::<T>();
        assert_eq!(ptr.align_offset(std::mem::align_of::<T>()), 0, "a mapping aligned for T");
        // SAFETY: the mapping covers the whole buffer, is aligned for T (checked), lives
        // as long as the buffer, and `&mut self` makes this the only host access; any
        // bit pattern is a valid Pod value.
        unsafe { std::slice::from_raw_parts_mut(ptr.cast::<T>(), count) }
    }

    /// Copies the whole buffer out (host-visible buffers only, after the GPU is done).
    pub fn read_bytes(&self) -> Vec<u8> {
        let ptr = self.allocation.as_ref().and_then(|a| a.mapped).expect("buffer is host-visible");
        let mut out = vec![0u8; self.size as usize];
        // SAFETY: the mapping covers the whole buffer; the caller waited on the fence.
        unsafe { std::ptr::copy_nonoverlapping(ptr, out.as_mut_ptr(), out.len()) };
        out
    }

    /// The buffer's contents as `T`s.
    pub fn read<T: bytemuck::Pod>(&self) -> Vec<T> {
        let bytes = self.read_bytes();
        bytemuck::pod_collect_to_vec(
            &bytes[..bytes.len() / std::mem::size_of::<T>() * std::mem::size_of::<T>()],
        )
    }

    pub fn descriptor(&self) -> vk::DescriptorBufferInfo {
        vk::DescriptorBufferInfo::default().buffer(self.handle).offset(0).range(vk::WHOLE_SIZE)
    }
}

/// An unbound buffer for `desc`: at least 4 bytes (a buffer cannot be empty), and a
/// transfer destination, as GpuOnly buffers may be filled through a staging copy.
/// A storage buffer larger than one descriptor may bind is refused first.
fn create_buffer(gpu: &Gpu, desc: &BufferDesc) -> GpuResult<vk::Buffer> {
    check_storage_range(desc, gpu.limits().max_storage_buffer_range)?;
    let device = gpu.device();
    let usage = desc.usage | vk::BufferUsageFlags::TRANSFER_DST;
    let info = vk::BufferCreateInfo::default().size(desc.size.max(4)).usage(usage);
    // SAFETY: valid device and create info.
    unsafe { device.create_buffer(&info, None) }.map_err(|e| GpuError::vk("vkCreateBuffer", e))
}

/// Every storage buffer is bound whole (`Buffer::descriptor`), and a binding may span at
/// most the device's `maxStorageBufferRange`: 128 MiB on lavapipe, the least Vulkan
/// allows. Past it the shader would read what the driver clipped (or validation fails),
/// so the buffer is refused by name, in one line, before anything is allocated. The
/// buffers that grow with the scene are the cut lists (about 200–256 B a vertex: some
/// 500k–670k vertices on lavapipe), the near field's samples (128 B a vertex), the
/// vertices' own and the VPLs'.
fn check_storage_range(desc: &BufferDesc, max_range: u32) -> GpuResult<()> {
    if !desc.usage.contains(vk::BufferUsageFlags::STORAGE_BUFFER) || desc.size <= u64::from(max_range) {
        return Ok(());
    }
    Err(GpuError::Input(format!(
        "'{}' would take {} MiB in one storage buffer, over this device's maxStorageBufferRange of {} MiB: \
         render fewer vertices (a smaller scene; for a glTF file, a larger --max-edge){}",
        desc.name,
        desc.size.div_ceil(1 << 20),
        max_range >> 20,
        range_advice(desc.name)
    )))
}

/// What else shrinks the buffers that grow with the scene, by the names the renderer
/// gives them: the cut lists go with `--gather full`, the near field's samples with
/// `--near-field off`; the others only with fewer vertices or VPLs.
fn range_advice(name: &str) -> &'static str {
    match name {
        "cut lists" => ", or --gather full, which needs no cut lists",
        "near-field samples" | "near-field ranges" => {
            ", or --near-field off (or --wave volume), which needs no samples"
        }
        "VPLs" | "light tree" => ", or fewer VPLs (a larger --angle, a lower --vpls-per-ray)",
        _ => "",
    }
}

impl Drop for Buffer {
    fn drop(&mut self) {
        let device = self.gpu.device();
        // SAFETY: the owner waited for the GPU to finish with this buffer.
        unsafe { device.destroy_buffer(self.handle, None) };
        if let Some(a) = self.allocation.take() {
            self.gpu.0.memory.borrow_mut().free(device, a);
        }
    }
}

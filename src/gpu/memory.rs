//! Device memory: one ledger through which every `vkAllocateMemory` goes.
//!
//! Two ways to get memory:
//! - **dedicated**: one `VkDeviceMemory` per image (shadow maps, render targets) and per
//!   large buffer, sized by the driver's own `VkMemoryRequirements`, so the figures the
//!   program reports are the driver's, exactly;
//! - **arena**: small buffers share 16 MiB blocks (one block list per memory type) and
//!   are sub-allocated first-fit, because one allocation per small buffer wastes memory
//!   and runs into `maxMemoryAllocationCount` on real drivers.
//!   Where each one goes is [`super::placement`]'s, the code the memory estimate runs
//!   without the driver.
//!
//! The ledger names every allocation and every sub-allocation, and refuses anything that
//! would exceed the budget *before* calling the driver.
use super::bytes::mib;
use super::placement::ArenaPlacement;
use super::GpuError;
use ash::vk;
use serde::Serialize;

pub use super::placement::{ARENA_BLOCK_BYTES, DEDICATED_THRESHOLD};

/// What an allocation holds, for the subtotals of the memory report.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum MemoryKind {
    ShadowMap,
    SceneBuffer,
    VplBuffer,
    PerVertexBuffer,
    RenderTarget,
    Uniform,
    Staging,
    /// The viewer's overlay: its font atlas and its mesh and upload buffers.
    Overlay,
    /// A shared block of small buffers (each sub-allocation keeps its own kind).
    Arena,
}

/// The most the ledger may hold, and where that limit comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Budget {
    pub bytes: u64,
    pub origin: BudgetOrigin,
}

/// Where a [`Budget`] comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum BudgetOrigin {
    /// `--budget` (which can only lower the device's limit).
    Flag,
    /// The device's largest device-local heap: the driver's `VK_EXT_memory_budget`
    /// budget for it where the device has the extension, else its size.
    Device { heap: u32, driver_budget: bool },
}

impl Budget {
    /// A budget the user asked for.
    pub fn flag(bytes: u64) -> Self {
        Budget { bytes, origin: BudgetOrigin::Flag }
    }
    /// How messages name it: "the --budget", "the device's limit (heap 0's size, …)".
    pub fn describe(&self) -> String {
        match self.origin {
            BudgetOrigin::Flag => "the --budget".into(),
            BudgetOrigin::Device { heap, driver_budget: true } => {
                format!("the device's limit (heap {heap}'s VK_EXT_memory_budget budget)")
            }
            BudgetOrigin::Device { heap, driver_budget: false } => {
                format!("the device's limit (heap {heap}'s size; the driver has no VK_EXT_memory_budget)")
            }
        }
    }
}

/// Where the CPU needs to reach the memory.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MemoryLocation {
    /// Device-local; the CPU never maps it (uploads go through staging if needed).
    GpuOnly,
    /// Written by the CPU every frame (uniforms): host-visible and coherent.
    CpuToGpu,
    /// Read back by the CPU: host-visible, preferably cached.
    GpuToCpu,
}

/// One `vkAllocateMemory`.
#[derive(Clone, Debug, Serialize)]
pub struct LedgerEntry {
    pub id: u64,
    pub name: String,
    pub kind: MemoryKind,
    /// What it holds, e.g. "3840x2160 D32_SFLOAT".
    pub detail: String,
    /// `VkMemoryAllocateInfo::allocationSize`: the driver's `VkMemoryRequirements::size`
    /// for dedicated allocations, the block size for arenas.
    pub bytes: u64,
    pub alignment: u64,
    pub memory_type: u32,
    pub heap: u32,
    pub dedicated: bool,
}

/// One buffer placed inside an arena block.
#[derive(Clone, Debug, Serialize)]
pub struct SubAllocation {
    pub name: String,
    pub kind: MemoryKind,
    pub block_id: u64,
    pub offset: u64,
    pub bytes: u64,
}

/// A snapshot of the ledger.
#[derive(Clone, Debug, Default, Serialize)]
pub struct LedgerReport {
    pub allocations: Vec<LedgerEntry>,
    pub sub_allocations: Vec<SubAllocation>,
    pub total_bytes: u64,
    pub budget_bytes: Option<u64>,
    /// The budget with its origin (the device's limit unless `--budget` lowered it).
    pub budget: Option<Budget>,
    /// Highest total seen so far.
    pub peak_bytes: u64,
}

/// A piece of memory handed to a buffer or image.
#[derive(Debug)]
pub struct Allocation {
    pub memory: vk::DeviceMemory,
    pub offset: u64,
    pub size: u64,
    /// Persistently mapped pointer to `offset`, if host-visible.
    pub mapped: Option<*mut u8>,
    owner: Owner,
}

#[derive(Debug, Clone, Copy)]
enum Owner {
    Dedicated { id: u64 },
    Arena { block_id: u64 },
}

/// What to allocate.
pub struct AllocationRequest<'a> {
    pub name: &'a str,
    pub kind: MemoryKind,
    pub detail: String,
    pub requirements: vk::MemoryRequirements,
    pub location: MemoryLocation,
    /// Force a dedicated allocation (images always are).
    pub dedicated: Option<DedicatedTo>,
}

/// The resource a dedicated allocation is for (`VkMemoryDedicatedAllocateInfo`).
#[derive(Clone, Copy)]
pub enum DedicatedTo {
    Image(vk::Image),
    Buffer(vk::Buffer),
}

/// An arena block's memory; where its buffers go is the [`ArenaPlacement`]'s.
struct BlockMemory {
    id: u64,
    memory: vk::DeviceMemory,
    mapped: Option<*mut u8>,
}

/// A device's limits on its memory allocations.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct AllocationLimits {
    /// `maxMemoryAllocationSize` (Vulkan 1.1): the most one allocation may take.
    pub max_size: u64,
    /// `maxMemoryAllocationCount`: the most allocations alive at once.
    pub max_count: u32,
}

impl AllocationLimits {
    /// Refuses, by name and in one line, an allocation of `bytes` made while `live`
    /// others are alive, where the device forbids it: the ledger before it asks the
    /// driver, the estimate for every allocation it plans.
    pub fn check(&self, name: &str, bytes: u64, live: usize) -> Result<(), GpuError> {
        if bytes > self.max_size {
            return Err(GpuError::Input(format!(
                "'{name}' needs {bytes} B in one allocation, over this device's maxMemoryAllocationSize of {} B: \
                 lower --sm-ratio or the picture's size, or render a smaller scene",
                self.max_size
            )));
        }
        if live as u64 >= u64::from(self.max_count) {
            return Err(GpuError::Input(format!(
                "'{name}' would be allocation {} of this device's maxMemoryAllocationCount of {}: \
                 use fewer shadow maps",
                live + 1,
                self.max_count
            )));
        }
        Ok(())
    }
}

/// The allocator and its ledger. Lives inside the device handle.
pub struct MemoryManager {
    properties: vk::PhysicalDeviceMemoryProperties,
    budget: Option<Budget>,
    /// Test hook: the `vkAllocateMemory` call (1-based) that fails as if the device were
    /// out of memory; see [`MemoryManager::fail_allocation`].
    fail_at: Option<u64>,
    /// `vkAllocateMemory` calls made (or failed) so far.
    attempts: std::cell::Cell<u64>,
    /// Test hook: `vkMapMemory` fails as if the address space were full.
    fail_map: bool,
    /// The device's `maxMemoryAllocationSize` and `maxMemoryAllocationCount`
    /// ([`MemoryManager::limit_allocations`]; none until told).
    allocation_limits: Option<AllocationLimits>,
    entries: Vec<LedgerEntry>,
    memories: Vec<(u64, vk::DeviceMemory)>,
    subs: Vec<(u64, SubAllocation)>,
    arena: ArenaPlacement,
    blocks: Vec<BlockMemory>,
    next_id: u64,
    peak: u64,
}

impl MemoryManager {
    pub fn new(properties: vk::PhysicalDeviceMemoryProperties, budget: Option<Budget>) -> Self {
        MemoryManager {
            properties,
            budget,
            fail_at: None,
            attempts: std::cell::Cell::new(0),
            fail_map: false,
            allocation_limits: None,
            entries: Vec::new(),
            memories: Vec::new(),
            subs: Vec::new(),
            arena: ArenaPlacement::default(),
            blocks: Vec::new(),
            next_id: 1,
            peak: 0,
        }
    }

    /// The device's limits on one `vkAllocateMemory` and on how many may be alive: past
    /// either, the driver may fail (or, for the size, the spec leaves it undefined), so
    /// the ledger refuses by name before asking. A heap larger than the largest
    /// allocation (most discrete GPUs) lets the budget pass what the driver cannot make.
    pub fn limit_allocations(&mut self, limits: AllocationLimits) {
        self.allocation_limits = Some(limits);
    }

    /// The device's limits on allocations, once told.
    pub fn allocation_limits(&self) -> Option<AllocationLimits> {
        self.allocation_limits
    }

    /// Refuses an allocation of `bytes` named `name` that the device's limits forbid.
    fn check_device_limits(&self, name: &str, bytes: u64) -> Result<(), GpuError> {
        match self.allocation_limits {
            Some(limits) => limits.check(name, bytes, self.memories.len()),
            None => Ok(()),
        }
    }

    pub fn total_bytes(&self) -> u64 {
        self.entries.iter().map(|e| e.bytes).sum()
    }

    pub fn report(&self) -> LedgerReport {
        LedgerReport {
            allocations: self.entries.clone(),
            sub_allocations: self.subs.iter().map(|(_, s)| s.clone()).collect(),
            total_bytes: self.total_bytes(),
            budget_bytes: self.budget.map(|b| b.bytes),
            budget: self.budget,
            peak_bytes: self.peak,
        }
    }

    /// Picks a memory type: required flags must be present, preferred ones win ties.
    pub fn memory_type(&self, type_bits: u32, location: MemoryLocation) -> Option<u32> {
        use vk::MemoryPropertyFlags as F;
        let (required, preferred) = match location {
            MemoryLocation::GpuOnly => (F::empty(), F::DEVICE_LOCAL),
            MemoryLocation::CpuToGpu => (F::HOST_VISIBLE | F::HOST_COHERENT, F::DEVICE_LOCAL),
            MemoryLocation::GpuToCpu => (F::HOST_VISIBLE | F::HOST_COHERENT, F::HOST_CACHED),
        };
        let types = &self.properties.memory_types[..self.properties.memory_type_count as usize];
        let candidates = types
            .iter()
            .enumerate()
            .filter(|(i, t)| type_bits & (1 << i) != 0 && t.property_flags.contains(required));
        candidates
            .max_by_key(|(i, t)| (t.property_flags.contains(preferred), std::cmp::Reverse(*i)))
            .map(|(i, _)| i as u32)
    }

    /// Whether the ledger maps memory of this type, so buffers in it are written in place:
    /// host-visible *and* coherent. The CPU's writes to non-coherent memory reach the
    /// device only through `vkFlushMappedMemoryRanges` over `nonCoherentAtomSize`-aligned
    /// ranges, which plain writes through the pointer never make; such memory (which a
    /// GpuOnly buffer may get, as it asks nothing of the host) is left unmapped and
    /// written through a staging copy, as device-only memory is.
    pub fn is_host_visible(&self, memory_type: u32) -> bool {
        use vk::MemoryPropertyFlags as F;
        self.properties.memory_types[memory_type as usize]
            .property_flags
            .contains(F::HOST_VISIBLE | F::HOST_COHERENT)
    }

    fn heap_of(&self, memory_type: u32) -> u32 {
        self.properties.memory_types[memory_type as usize].heap_index
    }

    /// Refuses `bytes` more if that would pass the budget.
    fn check_budget(&self, name: &str, bytes: u64) -> Result<(), GpuError> {
        match self.budget {
            Some(budget) if self.total_bytes() + bytes > budget.bytes => Err(GpuError::OverBudget {
                name: name.to_owned(),
                bytes,
                in_use: self.total_bytes(),
                budget: budget.bytes,
                origin: budget.describe(),
            }),
            _ => Ok(()),
        }
    }

    pub fn allocate(&mut self, device: &ash::Device, req: AllocationRequest) -> Result<Allocation, GpuError> {
        let memory_type = self
            .memory_type(req.requirements.memory_type_bits, req.location)
            .ok_or_else(|| GpuError::NoMemoryType(req.name.to_owned()))?;
        let small = req.requirements.size < DEDICATED_THRESHOLD;
        match req.dedicated {
            None if small => self.sub_allocate(device, &req, memory_type),
            _ => self.allocate_dedicated(device, &req, memory_type),
        }
    }

    fn allocate_dedicated(
        &mut self,
        device: &ash::Device,
        req: &AllocationRequest,
        memory_type: u32,
    ) -> Result<Allocation, GpuError> {
        let size = req.requirements.size;
        self.check_device_limits(req.name, size)?;
        self.check_budget(req.name, size)?;
        let id = self.next_id;
        let (memory, mapped) = self.allocate_mapped(device, size, memory_type, req.dedicated)?;
        self.next_id += 1;
        self.record(
            LedgerEntry {
                id,
                name: req.name.to_owned(),
                kind: req.kind,
                detail: req.detail.clone(),
                bytes: size,
                alignment: req.requirements.alignment,
                memory_type,
                heap: self.heap_of(memory_type),
                dedicated: true,
            },
            memory,
        );
        Ok(Allocation { memory, offset: 0, size, mapped, owner: Owner::Dedicated { id } })
    }

    fn sub_allocate(
        &mut self,
        device: &ash::Device,
        req: &AllocationRequest,
        memory_type: u32,
    ) -> Result<Allocation, GpuError> {
        let (size, align) = (req.requirements.size, req.requirements.alignment);
        let (block_id, offset) = match self.arena.place(memory_type, size, align) {
            Some(hit) => hit,
            None => {
                let id = self.new_block(device, memory_type)?;
                (id, self.arena.place_in_new_block(id, memory_type, size, align))
            }
        };
        let block = self.blocks.iter().find(|b| b.id == block_id).expect("block exists");
        // SAFETY: the offset lies inside the block's mapping.
        let mapped = block.mapped.map(|p| unsafe { p.add(offset as usize) });
        let memory = block.memory;
        let sub = SubAllocation { name: req.name.to_owned(), kind: req.kind, block_id, offset, bytes: size };
        self.subs.push((block_id, sub));
        Ok(Allocation { memory, offset, size, mapped, owner: Owner::Arena { block_id } })
    }

    fn new_block(&mut self, device: &ash::Device, memory_type: u32) -> Result<u64, GpuError> {
        let name = self.arena.next_block_name(memory_type);
        self.check_device_limits(&name, ARENA_BLOCK_BYTES)?;
        self.check_budget(&name, ARENA_BLOCK_BYTES)?;
        let (memory, mapped) = self.allocate_mapped(device, ARENA_BLOCK_BYTES, memory_type, None)?;
        let id = self.next_id;
        self.next_id += 1;
        self.record(
            LedgerEntry {
                id,
                name,
                kind: MemoryKind::Arena,
                detail: "sub-allocated small buffers".into(),
                bytes: ARENA_BLOCK_BYTES,
                alignment: 256,
                memory_type,
                heap: self.heap_of(memory_type),
                dedicated: false,
            },
            memory,
        );
        self.blocks.push(BlockMemory { id, memory, mapped });
        Ok(id)
    }

    /// `vkAllocateMemory`, then `vkMapMemory` where the ledger maps the type. The memory
    /// is not in the ledger yet, so a failed map must free it here or nothing ever would.
    fn allocate_mapped(
        &self,
        device: &ash::Device,
        size: u64,
        memory_type: u32,
        dedicated: Option<DedicatedTo>,
    ) -> Result<(vk::DeviceMemory, Option<*mut u8>), GpuError> {
        let memory = self.vk_allocate(device, size, memory_type, dedicated)?;
        match self.map_if_visible(device, memory, memory_type) {
            Ok(mapped) => Ok((memory, mapped)),
            Err(e) => {
                // SAFETY: just allocated, bound to nothing, mapped nowhere.
                unsafe { device.free_memory(memory, None) };
                Err(e)
            }
        }
    }

    fn record(&mut self, entry: LedgerEntry, memory: vk::DeviceMemory) {
        log::debug!("alloc #{} {} ({}): {} B", entry.id, entry.name, entry.detail, entry.bytes);
        self.memories.push((entry.id, memory));
        self.entries.push(entry);
        self.peak = self.peak.max(self.total_bytes());
    }

    fn vk_allocate(
        &self,
        device: &ash::Device,
        size: u64,
        memory_type: u32,
        dedicated: Option<DedicatedTo>,
    ) -> Result<vk::DeviceMemory, GpuError> {
        let mut dedicated_info = vk::MemoryDedicatedAllocateInfo::default();
        match dedicated {
            Some(DedicatedTo::Image(image)) => dedicated_info = dedicated_info.image(image),
            Some(DedicatedTo::Buffer(buffer)) => dedicated_info = dedicated_info.buffer(buffer),
            None => {}
        }
        let mut info = vk::MemoryAllocateInfo::default().allocation_size(size).memory_type_index(memory_type);
        if dedicated.is_some() {
            info = info.push_next(&mut dedicated_info);
        }
        self.attempts.set(self.attempts.get() + 1);
        let injected = self.fail_at == Some(self.attempts.get());
        // SAFETY: valid device and allocate info; the ledger frees it.
        let result = if injected {
            Err(vk::Result::ERROR_OUT_OF_DEVICE_MEMORY)
        } else {
            unsafe { device.allocate_memory(&info, None) }
        };
        result.map_err(|e| match e {
            vk::Result::ERROR_OUT_OF_DEVICE_MEMORY | vk::Result::ERROR_OUT_OF_HOST_MEMORY => {
                GpuError::OutOfMemory { bytes: size, held: self.held() }
            }
            e => GpuError::vk("vkAllocateMemory", e),
        })
    }

    /// What the ledger holds, for an out-of-memory message: the total and the largest
    /// kinds, e.g. "412.30 MiB in 14 allocations (shadow-map 380.00 MiB, …)".
    fn held(&self) -> String {
        let mut by_kind: Vec<(MemoryKind, u64)> = Vec::new();
        for e in &self.entries {
            match by_kind.iter_mut().find(|(k, _)| *k == e.kind) {
                Some((_, b)) => *b += e.bytes,
                None => by_kind.push((e.kind, e.bytes)),
            }
        }
        by_kind.sort_by_key(|&(_, b)| std::cmp::Reverse(b));
        let kinds: Vec<String> = by_kind.iter().map(|(k, b)| format!("{k:?} {}", mib(*b))).collect();
        let list = if kinds.is_empty() { String::new() } else { format!(" ({})", kinds.join(", ")) };
        format!("{} in {} allocations{list}", mib(self.total_bytes()), self.entries.len())
    }

    /// Test hook: makes the `k`-th `vkAllocateMemory` from now (1-based) fail with
    /// `VK_ERROR_OUT_OF_DEVICE_MEMORY`, as a full device would; `None` disarms it.
    /// Returns how many calls were made before, so a test can count a configuration's.
    pub fn fail_allocation(&mut self, k: Option<u64>) -> u64 {
        let before = self.attempts.get();
        self.fail_at = k.map(|k| before + k);
        before
    }

    /// `vkAllocateMemory` calls made so far (failed ones included).
    pub fn allocation_attempts(&self) -> u64 {
        self.attempts.get()
    }

    fn map_if_visible(
        &self,
        device: &ash::Device,
        memory: vk::DeviceMemory,
        memory_type: u32,
    ) -> Result<Option<*mut u8>, GpuError> {
        if !self.is_host_visible(memory_type) {
            return Ok(None);
        }
        let mapped = if self.fail_map {
            Err(vk::Result::ERROR_MEMORY_MAP_FAILED)
        } else {
            // SAFETY: host-visible memory, mapped once for its whole life.
            unsafe { device.map_memory(memory, 0, vk::WHOLE_SIZE, vk::MemoryMapFlags::empty()) }
        };
        let ptr = mapped.map_err(|e| GpuError::vk("vkMapMemory", e))?;
        Ok(Some(ptr as *mut u8))
    }

    /// Returns an allocation; a dedicated one is freed at once, an arena block when its
    /// last buffer goes (then the ledger no longer counts it).
    pub fn free(&mut self, device: &ash::Device, allocation: Allocation) {
        match allocation.owner {
            Owner::Dedicated { id } => self.free_memory(device, id),
            Owner::Arena { block_id } => {
                if let Some(i) =
                    self.subs.iter().position(|(b, s)| *b == block_id && s.offset == allocation.offset)
                {
                    self.subs.remove(i);
                }
                if self.arena.release(block_id, allocation.offset, allocation.size) {
                    self.blocks.retain(|b| b.id != block_id);
                    self.free_memory(device, block_id);
                }
            }
        }
    }

    fn free_memory(&mut self, device: &ash::Device, id: u64) {
        if let Some(i) = self.memories.iter().position(|(m, _)| *m == id) {
            let (_, memory) = self.memories.remove(i);
            // SAFETY: the resource bound to it was destroyed by the caller.
            unsafe { device.free_memory(memory, None) };
        }
        self.entries.retain(|e| e.id != id);
    }

    /// Frees whatever is left (at device destruction). Non-empty means a resource leaked.
    pub fn free_all(&mut self, device: &ash::Device) {
        if !self.entries.is_empty() {
            log::warn!("{} allocation(s) still alive at device destruction", self.entries.len());
        }
        for (_, memory) in self.memories.drain(..) {
            // SAFETY: device is idle and about to be destroyed.
            unsafe { device.free_memory(memory, None) };
        }
        self.entries.clear();
        self.arena.clear();
        self.blocks.clear();
        self.subs.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::{Buffer, BufferDesc, Gpu, GpuOptions};

    /// Runs `f` on a validated lavapipe device, then checks that the ledger is empty and
    /// that the layer reported nothing, leaks at vkDestroyDevice included.
    fn on_validated_gpu(f: impl FnOnce(&Gpu)) {
        let gpu = Gpu::new(&GpuOptions { validate: true, ..Default::default() }).expect("lavapipe");
        let counts = gpu.validation();
        f(&gpu);
        assert_eq!(gpu.ledger().allocations.len(), 0, "nothing left in the ledger");
        drop(gpu);
        assert_eq!(counts.errors(), 0, "validation errors: {:#?}", counts.first_errors());
    }

    /// Memory properties with the given types, all in heap 0.
    fn properties(types: &[vk::MemoryPropertyFlags]) -> vk::PhysicalDeviceMemoryProperties {
        let mut p = vk::PhysicalDeviceMemoryProperties {
            memory_type_count: types.len() as u32,
            ..Default::default()
        };
        for (slot, &flags) in p.memory_types.iter_mut().zip(types) {
            *slot = vk::MemoryType { property_flags: flags, heap_index: 0 };
        }
        p.memory_heap_count = 1;
        p
    }

    #[test]
    fn non_coherent_memory_is_not_written_in_place() {
        // A device whose first device-local type is host-visible but not coherent: a
        // GpuOnly buffer gets it, and a write through a mapping would need a flush.
        use vk::MemoryPropertyFlags as F;
        let ledger = MemoryManager::new(
            properties(&[F::DEVICE_LOCAL | F::HOST_VISIBLE, F::HOST_VISIBLE | F::HOST_COHERENT]),
            None,
        );
        assert_eq!(ledger.memory_type(0b11, MemoryLocation::GpuOnly), Some(0));
        assert!(!ledger.is_host_visible(0), "non-coherent memory is uploaded through staging");
        assert_eq!(ledger.memory_type(0b11, MemoryLocation::CpuToGpu), Some(1));
        assert!(ledger.is_host_visible(1));
    }

    #[test]
    fn a_failed_map_frees_the_memory_it_mapped() {
        // vkMapMemory may fail (VK_ERROR_MEMORY_MAP_FAILED) after vkAllocateMemory
        // succeeded: the memory must go back, for an arena block and a dedicated buffer
        // alike. A VkDeviceMemory left over is a validation error at vkDestroyDevice.
        on_validated_gpu(|gpu| {
            let desc = |size| BufferDesc {
                name: "mapped",
                kind: MemoryKind::Uniform,
                size,
                usage: vk::BufferUsageFlags::UNIFORM_BUFFER,
                location: MemoryLocation::CpuToGpu,
            };
            gpu.0.memory.borrow_mut().fail_map = true;
            for size in [256, DEDICATED_THRESHOLD] {
                let e = Buffer::new(gpu, &desc(size)).err().expect("the map fails");
                assert!(e.to_string().contains("vkMapMemory"), "{e}");
            }
            gpu.0.memory.borrow_mut().fail_map = false;
            assert_eq!(gpu.allocation_attempts(), 2, "both reached vkAllocateMemory");
        });
    }

    /// A device-local buffer, which the ledger makes as a dedicated allocation past 4 MiB.
    fn device_buffer(name: &str, size: u64) -> BufferDesc<'_> {
        BufferDesc {
            name,
            kind: MemoryKind::PerVertexBuffer,
            size,
            usage: vk::BufferUsageFlags::TRANSFER_DST,
            location: MemoryLocation::GpuOnly,
        }
    }

    #[test]
    fn an_allocation_past_the_drivers_largest_is_refused_before_the_driver() {
        // maxMemoryAllocationSize (2 GiB on lavapipe), as the driver reports it, is the
        // most one vkAllocateMemory may ask for: past it, refused in one line, by name,
        // without a call to the driver.
        on_validated_gpu(|gpu| {
            let mut largest = vk::PhysicalDeviceMaintenance3Properties::default();
            let mut properties = vk::PhysicalDeviceProperties2::default().push_next(&mut largest);
            // SAFETY: plain query with a struct core in Vulkan 1.1.
            unsafe { gpu.0.instance.get_physical_device_properties2(gpu.0.physical, &mut properties) };
            let before = gpu.allocation_attempts();
            let size = largest.max_memory_allocation_size + (64 << 10);
            let e = Buffer::new(gpu, &device_buffer("huge", size)).err().expect("refused");
            assert_eq!(gpu.allocation_attempts(), before, "never passed to the driver");
            let message = e.to_string();
            assert!(message.contains("'huge'") && message.contains("maxMemoryAllocationSize"), "{message}");
            assert!(!message.contains('\n'), "one line: {message}");
        });
    }

    #[test]
    fn the_devices_allocation_size_and_count_are_refused_by_name_before_the_driver() {
        // A heap larger than the largest allocation (most discrete GPUs) lets the budget
        // pass what vkAllocateMemory may not make, and the count runs out on real drivers:
        // lavapipe's own limits (2 GiB, its heap) never bind, so the test lowers them.
        on_validated_gpu(|gpu| {
            let limits = AllocationLimits { max_size: 8 << 20, max_count: 2 };
            gpu.0.memory.borrow_mut().limit_allocations(limits);
            let before = gpu.allocation_attempts();
            let too_large =
                Buffer::new(gpu, &device_buffer("too large", 9 << 20)).err().expect("past the size");
            let message = too_large.to_string();
            assert!(
                message.contains("'too large'") && message.contains("maxMemoryAllocationSize"),
                "{message}"
            );
            assert_eq!(gpu.allocation_attempts(), before, "never passed to the driver");
            let first = Buffer::new(gpu, &device_buffer("first", 8 << 20)).expect("at the size: made");
            let second = Buffer::new(gpu, &device_buffer("second", 8 << 20)).expect("the second allocation");
            let third = Buffer::new(gpu, &device_buffer("third", 8 << 20)).err().expect("past the count");
            let message = third.to_string();
            assert!(message.contains("'third'") && message.contains("of 2"), "{message}");
            assert_eq!(gpu.allocation_attempts(), before + 2, "the third never reached the driver");
            drop((first, second));
        });
    }
}

//! The ledger's placement rules without the driver, so the estimate places small buffers
//! in arena blocks exactly as `gpu::memory` will and finds the same total and peak.
use super::PlannedAllocation;
use crate::gpu::memory::{RangeAllocator, ARENA_BLOCK_BYTES, DEDICATED_THRESHOLD};
use crate::gpu::{Gpu, MemoryKind, MemoryLocation};

/// The memory type the ledger would give a buffer in `location`, assuming the buffer
/// accepts every type (true of lavapipe's single type and of common desktop drivers).
pub(super) fn buffer_memory_type(gpu: &Gpu, location: MemoryLocation) -> u32 {
    gpu.memory_type_for(u32::MAX, location).unwrap_or(0)
}

/// Where a replayed allocation went, to free it again.
#[derive(Clone, Copy)]
pub(super) enum Placed {
    Dedicated(u64),
    Sub { block: u64, offset: u64, size: u64 },
}

struct ReplayBlock {
    id: u64,
    memory_type: u32,
    range: RangeAllocator,
    live: usize,
}

/// The ledger's bookkeeping without the driver: dedicated allocations for images and
/// large buffers, first-fit 16 MiB blocks (one list per memory type) for the rest, a
/// block freed with its last buffer; the running total and its peak.
pub(super) struct Replay {
    pub(super) live: Vec<(u64, PlannedAllocation)>,
    blocks: Vec<ReplayBlock>,
    next_id: u64,
    pub(super) peak: u64,
}

/// Buffer requirements are modelled, not queried (the GPU layer has no query for
/// buffers): size = the buffer's size, at least 4 B as `Buffer::new` creates it (lavapipe's
/// own figure); alignment 256 B, the largest a buffer offset limit may be, so the replay
/// never packs tighter than the driver.
const BUFFER_ALIGNMENT: u64 = 256;

impl Replay {
    pub(super) fn new() -> Self {
        Replay { live: Vec::new(), blocks: Vec::new(), next_id: 1, peak: 0 }
    }

    fn total(&self) -> u64 {
        self.live.iter().map(|(_, a)| a.bytes).sum()
    }

    pub(super) fn dedicated(&mut self, entry: PlannedAllocation) -> Placed {
        let id = self.next_id;
        self.next_id += 1;
        self.live.push((id, entry));
        self.peak = self.peak.max(self.total());
        Placed::Dedicated(id)
    }

    pub(super) fn buffer(&mut self, name: &str, kind: MemoryKind, size: u64, memory_type: u32) -> Placed {
        let size = size.max(4);
        if size >= DEDICATED_THRESHOLD {
            let detail = format!("buffer, {size} B");
            return self.dedicated(PlannedAllocation {
                name: name.into(),
                kind,
                detail,
                bytes: size,
                alignment: BUFFER_ALIGNMENT,
            });
        }
        let fits = self
            .blocks
            .iter_mut()
            .filter(|b| b.memory_type == memory_type)
            .find_map(|b| b.range.allocate(size, BUFFER_ALIGNMENT).map(|offset| (b, offset)));
        let (block, offset) = match fits {
            Some((b, offset)) => (b.id, offset),
            None => self.new_block(memory_type, size),
        };
        let b = self.blocks.iter_mut().find(|b| b.id == block).expect("block exists");
        b.live += 1;
        Placed::Sub { block, offset, size }
    }

    /// A fresh block with the first buffer placed at 0, named as the ledger names it.
    fn new_block(&mut self, memory_type: u32, size: u64) -> (u64, u64) {
        let name = format!("buffer arena {} (type {memory_type})", self.blocks.len());
        let entry = PlannedAllocation {
            name,
            kind: MemoryKind::Arena,
            detail: "sub-allocated small buffers".into(),
            bytes: ARENA_BLOCK_BYTES,
            alignment: 256,
        };
        let Placed::Dedicated(id) = self.dedicated(entry) else { unreachable!() };
        let mut range = RangeAllocator::new(ARENA_BLOCK_BYTES);
        let offset = range.allocate(size, BUFFER_ALIGNMENT).expect("a small buffer fits an empty block");
        self.blocks.push(ReplayBlock { id, memory_type, range, live: 0 });
        (id, offset)
    }

    pub(super) fn free(&mut self, placed: Placed) {
        let id = match placed {
            Placed::Dedicated(id) => id,
            Placed::Sub { block, offset, size } => {
                let b = self.blocks.iter_mut().find(|b| b.id == block).expect("block exists");
                b.range.release(offset, size);
                b.live -= 1;
                if b.live > 0 {
                    return;
                }
                self.blocks.retain(|b| b.id != block);
                block
            }
        };
        self.live.retain(|(i, _)| *i != id);
    }
}

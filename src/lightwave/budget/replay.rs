//! The ledger run dry: its own placement code ([`ArenaPlacement`]) with its blocks and
//! dedicated allocations recorded instead of allocated, so the estimate places every
//! buffer exactly as `gpu::memory` will: the same blocks, the same offsets, the same
//! total and peak. It can start from what a ledger already holds ([`Replay::beside`]), so
//! an estimate made while other resources are alive (the viewer's overlay) still says
//! exactly what the new ones add.
use super::{PlannedAllocation, PlannedSub};
use crate::gpu::memory::{ARENA_BLOCK_BYTES, DEDICATED_THRESHOLD};
use crate::gpu::placement::ArenaPlacement;
use crate::gpu::{vk, Gpu, LedgerReport, MemoryKind, MemoryLocation};

/// The memory type the ledger would give a buffer in `location` with these requirements.
pub(super) fn buffer_memory_type(gpu: &Gpu, type_bits: u32, location: MemoryLocation) -> u32 {
    gpu.memory_type_for(type_bits, location).unwrap_or(0)
}

/// Where a replayed allocation went, to free it again.
#[derive(Clone, Copy)]
pub(super) enum Placed {
    Dedicated(u64),
    Sub { id: u64, block: u64, offset: u64, size: u64 },
}

/// The ledger's bookkeeping without the driver: dedicated allocations for images and
/// large buffers, first-fit 16 MiB blocks (one list per memory type) for the rest, a
/// block freed with its last buffer; the running total and its peak.
pub(super) struct Replay {
    live: Vec<(u64, PlannedAllocation)>,
    subs: Vec<(u64, PlannedSub)>,
    arena: ArenaPlacement,
    next_id: u64,
    /// Ids below this were in the ledger before the replay began.
    first_new: u64,
    in_use: u64,
    peak: u64,
}

/// What the replayed steps added to the ledger, and the highest they took it above
/// where it started.
pub(super) struct Added {
    pub allocations: Vec<PlannedAllocation>,
    pub sub_allocations: Vec<PlannedSub>,
    pub peak_above_start: u64,
}

impl Replay {
    /// A replay that starts where `ledger` stands: its allocations live, its arena
    /// blocks holding its sub-allocations where they are.
    pub(super) fn beside(ledger: &LedgerReport) -> Self {
        let mut replay = Replay {
            live: Vec::new(),
            subs: Vec::new(),
            arena: ArenaPlacement::default(),
            next_id: 1,
            first_new: 0,
            in_use: ledger.total_bytes,
            peak: ledger.total_bytes,
        };
        for entry in &ledger.allocations {
            let id = replay.take_id();
            let planned = PlannedAllocation {
                name: entry.name.clone(),
                kind: entry.kind,
                detail: entry.detail.clone(),
                bytes: entry.bytes,
                alignment: entry.alignment,
            };
            replay.live.push((id, planned));
            if entry.kind != MemoryKind::Arena {
                continue;
            }
            let inside: Vec<_> = ledger.sub_allocations.iter().filter(|s| s.block_id == entry.id).collect();
            let used: Vec<(u64, u64)> = inside.iter().map(|s| (s.offset, s.bytes)).collect();
            for s in &inside {
                let sub = PlannedSub {
                    name: s.name.clone(),
                    kind: s.kind,
                    block: entry.name.clone(),
                    offset: s.offset,
                    bytes: s.bytes,
                };
                let sub_id = replay.take_id();
                replay.subs.push((sub_id, sub));
            }
            replay.arena.adopt((id, &entry.name), entry.memory_type, &used);
        }
        replay.first_new = replay.next_id;
        replay
    }

    fn take_id(&mut self) -> u64 {
        self.next_id += 1;
        self.next_id - 1
    }

    fn total(&self) -> u64 {
        self.live.iter().map(|(_, a)| a.bytes).sum()
    }

    pub(super) fn dedicated(&mut self, entry: PlannedAllocation) -> Placed {
        let id = self.take_id();
        self.live.push((id, entry));
        self.peak = self.peak.max(self.total());
        Placed::Dedicated(id)
    }

    /// A buffer with the driver's `requirements`, placed as `MemoryManager::allocate`
    /// places it: dedicated from the threshold on, else first-fit in a block of its type
    /// at the driver's alignment (at least 16 B), a new block where none has room.
    pub(super) fn buffer(
        &mut self,
        (name, kind, detail): (&str, MemoryKind, String),
        requirements: vk::MemoryRequirements,
        memory_type: u32,
    ) -> Placed {
        let (size, align) = (requirements.size, requirements.alignment);
        if size >= DEDICATED_THRESHOLD {
            let entry = PlannedAllocation { name: name.into(), kind, detail, bytes: size, alignment: align };
            return self.dedicated(entry);
        }
        let (block, offset) = match self.arena.place(memory_type, size, align) {
            Some(hit) => hit,
            None => {
                let id = self.new_block(memory_type);
                (id, self.arena.place_in_new_block(id, memory_type, size, align))
            }
        };
        let block_name = self.live.iter().find(|(id, _)| *id == block).map(|(_, a)| a.name.clone());
        let sub = PlannedSub {
            name: name.into(),
            kind,
            block: block_name.unwrap_or_default(),
            offset,
            bytes: size,
        };
        let id = self.take_id();
        self.subs.push((id, sub));
        Placed::Sub { id, block, offset, size }
    }

    /// A new block, recorded as the ledger records it (named by the placement).
    fn new_block(&mut self, memory_type: u32) -> u64 {
        let entry = PlannedAllocation {
            name: self.arena.next_block_name(memory_type),
            kind: MemoryKind::Arena,
            detail: "sub-allocated small buffers".into(),
            bytes: ARENA_BLOCK_BYTES,
            alignment: 256,
        };
        let Placed::Dedicated(id) = self.dedicated(entry) else { unreachable!() };
        id
    }

    pub(super) fn free(&mut self, placed: Placed) {
        let id = match placed {
            Placed::Dedicated(id) => id,
            Placed::Sub { id, block, offset, size } => {
                self.subs.retain(|(i, _)| *i != id);
                if !self.arena.release(block, offset, size) {
                    return;
                }
                block
            }
        };
        self.live.retain(|(i, _)| *i != id);
    }

    /// What the steps replayed since [`Replay::beside`] left allocated, in order.
    pub(super) fn added(self) -> Added {
        let first_new = self.first_new;
        Added {
            allocations: self.live.into_iter().filter(|(id, _)| *id >= first_new).map(|(_, a)| a).collect(),
            sub_allocations: self
                .subs
                .into_iter()
                .filter(|(id, _)| *id >= first_new)
                .map(|(_, s)| s)
                .collect(),
            peak_above_start: self.peak - self.in_use,
        }
    }
}

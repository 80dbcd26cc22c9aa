//! Where small buffers go: first-fit byte ranges inside 16 MiB blocks, one block list
//! per memory type, a block given up with its last buffer. These are the ledger's
//! placement rules, and the memory estimate runs the very same code without the driver
//! (`lightwave::budget`): the ledger backs each new block with `vkAllocateMemory`, the
//! estimate only records it, so the two place every buffer at the same offset.

/// Block size of the buffer arenas.
pub const ARENA_BLOCK_BYTES: u64 = 16 << 20;
/// Buffers at least this large get a dedicated allocation instead.
pub const DEDICATED_THRESHOLD: u64 = ARENA_BLOCK_BYTES / 4;

/// How the ledger names arena block `index` (the least index no live block has,
/// [`ArenaPlacement::next_block_name`]) of a memory type.
pub fn arena_block_name(index: usize, memory_type: u32) -> String {
    format!("buffer arena {index} (type {memory_type})")
}

/// The smallest alignment a sub-allocation gets, whatever the driver asks.
pub const MIN_SUB_ALIGNMENT: u64 = 16;

#[derive(Clone, Debug)]
struct Block {
    id: u64,
    name: String,
    memory_type: u32,
    free: RangeAllocator,
    live: usize,
}

/// The live arena blocks and the ranges taken in them; block ids are the ledger's.
#[derive(Clone, Debug, Default)]
pub struct ArenaPlacement {
    blocks: Vec<Block>,
}

impl ArenaPlacement {
    /// Places `size` bytes in the first block of `memory_type` with room, at
    /// `align` (at least [`MIN_SUB_ALIGNMENT`]): (block id, offset); `None` when a new
    /// block is needed ([`ArenaPlacement::place_in_new_block`]).
    pub fn place(&mut self, memory_type: u32, size: u64, align: u64) -> Option<(u64, u64)> {
        let align = align.max(MIN_SUB_ALIGNMENT);
        let block = self
            .blocks
            .iter_mut()
            .filter(|b| b.memory_type == memory_type)
            .find_map(|b| b.free.allocate(size, align).map(|offset| (b, offset)));
        block.map(|(b, offset)| {
            b.live += 1;
            (b.id, offset)
        })
    }

    /// The name the next new block gets ([`arena_block_name`]): the least index no live
    /// block has. Counting the live blocks instead named a new block as an older one that
    /// outlived a freed block before it.
    pub fn next_block_name(&self, memory_type: u32) -> String {
        let taken = |name: &str| self.blocks.iter().any(|b| b.name == name);
        (0..).map(|i| arena_block_name(i, memory_type)).find(|name| !taken(name)).expect("a free index")
    }

    /// Adds block `id` (its memory just allocated) and places `size` bytes at its start.
    pub fn place_in_new_block(&mut self, id: u64, memory_type: u32, size: u64, align: u64) -> u64 {
        let mut free = RangeAllocator::new(ARENA_BLOCK_BYTES);
        let offset =
            free.allocate(size, align.max(MIN_SUB_ALIGNMENT)).expect("a small buffer fits an empty block");
        let name = self.next_block_name(memory_type);
        self.blocks.push(Block { id, name, memory_type, free, live: 1 });
        offset
    }

    /// Takes in a block named `name` that already holds `used` (offset, size) ranges:
    /// where the estimate starts from a live ledger.
    pub fn adopt(&mut self, (id, name): (u64, &str), memory_type: u32, used: &[(u64, u64)]) {
        let free = RangeAllocator::with_used(ARENA_BLOCK_BYTES, used);
        self.blocks.push(Block { id, name: name.to_owned(), memory_type, free, live: used.len() });
    }

    /// Gives a placed range back; true when its block is now empty, and so removed
    /// (the caller frees the block's memory).
    pub fn release(&mut self, block: u64, offset: u64, size: u64) -> bool {
        let b = self.blocks.iter_mut().find(|b| b.id == block).expect("block exists");
        b.free.release(offset, size);
        b.live -= 1;
        if b.live > 0 {
            return false;
        }
        self.blocks.retain(|b| b.id != block);
        true
    }

    /// Forgets every block (the device is going away).
    pub fn clear(&mut self) {
        self.blocks.clear();
    }
}

/// First-fit allocator of byte ranges inside one block; free ranges are kept sorted and
/// merged with their neighbours on release, so a block never fragments into slivers.
#[derive(Debug, Clone)]
pub struct RangeAllocator {
    free: Vec<(u64, u64)>, // (offset, size), sorted by offset
}

impl RangeAllocator {
    pub fn new(size: u64) -> Self {
        RangeAllocator { free: vec![(0, size)] }
    }

    /// A range of `size` with `used` (offset, length) ranges taken, the rest free: what
    /// a live block's allocator holds, rebuilt from its sub-allocations (release merges
    /// every freed range with its neighbours, so the free list is exactly the gaps).
    pub fn with_used(size: u64, used: &[(u64, u64)]) -> Self {
        let mut used = used.to_vec();
        used.sort_unstable();
        let mut free = Vec::new();
        let mut at = 0;
        for (offset, len) in used {
            if offset > at {
                free.push((at, offset - at));
            }
            at = at.max(offset + len);
        }
        if at < size {
            free.push((at, size - at));
        }
        RangeAllocator { free }
    }

    pub fn allocate(&mut self, size: u64, align: u64) -> Option<u64> {
        for i in 0..self.free.len() {
            let (start, len) = self.free[i];
            let aligned = start.div_ceil(align) * align;
            let end = aligned.checked_add(size)?;
            if end > start + len {
                continue;
            }
            self.free.remove(i);
            // Keep the tail and the alignment gap in front as free ranges.
            if end < start + len {
                self.free.insert(i, (end, start + len - end));
            }
            if aligned > start {
                self.free.insert(i, (start, aligned - start));
            }
            return Some(aligned);
        }
        None
    }

    pub fn release(&mut self, offset: u64, size: u64) {
        let i = self.free.partition_point(|&(o, _)| o < offset);
        self.free.insert(i, (offset, size));
        // Merge with the next range, then with the previous one.
        if i + 1 < self.free.len() && self.free[i].0 + self.free[i].1 == self.free[i + 1].0 {
            self.free[i].1 += self.free[i + 1].1;
            self.free.remove(i + 1);
        }
        if i > 0 && self.free[i - 1].0 + self.free[i - 1].1 == self.free[i].0 {
            self.free[i - 1].1 += self.free[i].1;
            self.free.remove(i);
        }
    }

    /// Total free bytes.
    pub fn free_bytes(&self) -> u64 {
        self.free.iter().map(|r| r.1).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_new_block_never_takes_a_live_blocks_name() {
        // Blocks 0 and 1; block 0 empties and goes; the next block must not be "1" again.
        let mut arena = ArenaPlacement::default();
        let first = arena.next_block_name(0);
        arena.place_in_new_block(10, 0, 64, 16);
        let second = arena.next_block_name(0);
        arena.place_in_new_block(11, 0, 64, 16);
        assert_ne!(first, second);
        assert!(arena.release(10, 0, 64), "block 10 is empty and goes");
        let third = arena.next_block_name(0);
        assert_ne!(third, second, "a live block's name");
        assert_eq!(third, first, "the least free index");
    }

    #[test]
    fn range_allocator_aligns_and_merges() {
        let mut r = RangeAllocator::new(1024);
        let a = r.allocate(100, 64).unwrap();
        let b = r.allocate(100, 64).unwrap();
        assert_eq!((a, b), (0, 128));
        assert_eq!(r.free_bytes(), 1024 - 100 - 100);
        r.release(a, 100);
        r.release(b, 100);
        assert_eq!(r.free, vec![(0, 1024)], "everything merges back into one range");
    }

    #[test]
    fn a_range_rebuilt_from_its_used_parts_allocates_as_the_original_does() {
        let mut original = RangeAllocator::new(1024);
        let a = original.allocate(100, 16).unwrap();
        let b = original.allocate(200, 64).unwrap();
        let c = original.allocate(50, 16).unwrap();
        original.release(b, 200);
        let mut rebuilt = RangeAllocator::with_used(1024, &[(c, 50), (a, 100)]);
        assert_eq!(rebuilt.free, original.free);
        assert_eq!(rebuilt.allocate(300, 256), original.allocate(300, 256));
        assert_eq!(rebuilt.free_bytes(), original.free_bytes());
    }

    #[test]
    fn range_allocator_refuses_what_does_not_fit() {
        let mut r = RangeAllocator::new(256);
        assert_eq!(r.allocate(200, 16), Some(0));
        assert_eq!(r.allocate(100, 16), None);
        assert_eq!(r.allocate(56, 8), Some(200));
        assert_eq!(r.free_bytes(), 0);
    }
}

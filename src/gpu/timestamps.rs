//! GPU timestamps around each pass.
//!
//! One query pool per frame in flight, reset inside the frame's command buffer. Each pass
//! writes a timestamp before and after itself (at ALL_COMMANDS, so the pair brackets all
//! of the pass's work). Results are read only after that frame's fence, so reading never
//! stalls the GPU. Ticks become milliseconds through `timestampPeriod`, after masking
//! with `timestampValidBits` (0 valid bits means the queue cannot time: no figures).
use super::{Gpu, GpuError, GpuResult};
use ash::vk;
use serde::Serialize;

/// One pass's GPU time.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PassTiming {
    pub pass: String,
    pub ms: f64,
}

pub struct Timestamps {
    gpu: Gpu,
    pool: vk::QueryPool,
    capacity: u32,
    names: Vec<String>,
    written: u32,
    valid_mask: u64,
    period_ns: f64,
}

impl Timestamps {
    pub fn new(gpu: &Gpu, max_passes: u32) -> GpuResult<Timestamps> {
        let capacity = 2 * max_passes;
        let info =
            vk::QueryPoolCreateInfo::default().query_type(vk::QueryType::TIMESTAMP).query_count(capacity);
        // SAFETY: valid device and create info; destroyed on drop.
        let pool = unsafe { gpu.device().create_query_pool(&info, None) }
            .map_err(|e| GpuError::vk("vkCreateQueryPool", e))?;
        // SAFETY: plain query.
        let families = unsafe { gpu.0.instance.get_physical_device_queue_family_properties(gpu.0.physical) };
        let bits = families[gpu.0.queue_family as usize].timestamp_valid_bits;
        Ok(Timestamps {
            gpu: gpu.clone(),
            pool,
            capacity,
            names: Vec::new(),
            written: 0,
            valid_mask: valid_mask(bits),
            period_ns: gpu.limits().timestamp_period as f64,
        })
    }

    /// Whether this queue can time at all.
    pub fn supported(&self) -> bool {
        self.valid_mask != 0
    }

    /// Resets the pool inside the command buffer, at the start of a frame.
    pub fn begin_frame(&mut self, cmd: vk::CommandBuffer) {
        self.names.clear();
        self.written = 0;
        // SAFETY: recording state; no query of this pool is in flight (fence waited).
        unsafe { self.gpu.device().cmd_reset_query_pool(cmd, self.pool, 0, self.capacity) };
    }

    /// Runs `record` between two timestamps named `pass`.
    pub fn scope<R>(&mut self, cmd: vk::CommandBuffer, pass: &str, record: impl FnOnce() -> R) -> R {
        let start = self.write(cmd);
        let result = record();
        let end = self.write(cmd);
        if start.is_some() && end.is_some() {
            self.names.push(pass.to_owned());
        }
        result
    }

    fn write(&mut self, cmd: vk::CommandBuffer) -> Option<u32> {
        if !self.supported() || self.written >= self.capacity {
            return None;
        }
        let query = self.written;
        self.written += 1;
        // SAFETY: recording state; the query was reset this frame.
        unsafe {
            self.gpu.device().cmd_write_timestamp2(
                cmd,
                vk::PipelineStageFlags2::ALL_COMMANDS,
                self.pool,
                query,
            )
        };
        Some(query)
    }

    /// The passes' durations, in recording order. Call after the frame's fence.
    pub fn results(&self) -> GpuResult<Vec<PassTiming>> {
        if self.written == 0 {
            return Ok(Vec::new());
        }
        let mut ticks = vec![0u64; self.written as usize];
        // SAFETY: all queries up to `written` were written by the finished frame.
        unsafe {
            self.gpu.device().get_query_pool_results(
                self.pool,
                0,
                &mut ticks,
                vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
            )
        }
        .map_err(|e| GpuError::vk("vkGetQueryPoolResults", e))?;
        let ms = |a: u64, b: u64| elapsed_ms(a, b, self.valid_mask, self.period_ns);
        Ok(self
            .names
            .iter()
            .enumerate()
            .map(|(i, name)| PassTiming { pass: name.clone(), ms: ms(ticks[2 * i], ticks[2 * i + 1]) })
            .collect())
    }
}

/// The mask of a queue family's `timestampValidBits`: 0 bits (the queue cannot time)
/// gives 0, 64 gives every bit (a plain shift by 64 would overflow).
pub fn valid_mask(bits: u32) -> u64 {
    match bits {
        0 => 0,
        64.. => u64::MAX,
        b => (1u64 << b) - 1,
    }
}

/// Milliseconds from `start` to `end` ticks. The difference is taken modulo 2^validBits,
/// so a counter that wrapped once in between still gives the right time (a device with
/// 36 valid bits at 1 ns per tick wraps every 69 s); ticks × `timestampPeriod` are ns.
pub fn elapsed_ms(start: u64, end: u64, valid_mask: u64, period_ns: f64) -> f64 {
    let ticks = (end & valid_mask).wrapping_sub(start & valid_mask) & valid_mask;
    ticks as f64 * period_ns / 1e6
}

impl Drop for Timestamps {
    fn drop(&mut self) {
        // SAFETY: the owner waited for the GPU.
        unsafe { self.gpu.device().destroy_query_pool(self.pool, None) };
    }
}

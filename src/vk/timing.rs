//! GPU timestamps around passes (never inside one: lavapipe 22.3.6 leaves the
//! other views' slots of a multiview pass unavailable).
//!
//! Lavapipe 25.0.7 writes one query per view of the multiview pass that came
//! before a timestamp (six slots from the index given) and crashes at submit
//! when the pool is too small for that. Every timestamp therefore owns
//! `SLOTS_PER_STAMP` consecutive slots, and only the first is read.
//!
//! The GPU copies the results into a host buffer at the end of the submission
//! (`copy_results`), read once the submission has completed: lavapipe's
//! vkGetQueryPoolResults blocks until the submission running at that moment
//! has finished (WAIT or not), which would serialise a frame in flight behind
//! the read of the frame before it.

use super::census::HandleKind;
use super::command::Cmd;
use super::deletion::Retired;
use super::{Buffer, Device};
use crate::error::Result;
use ash::vk;
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

/// Slots reserved per timestamp: the most views a probe's multiview pass has.
pub const SLOTS_PER_STAMP: u32 = 6;

pub struct Timestamps {
    pool: vk::QueryPool,
    stamps: u32,
    period_ns: f64,
    mask: u64,
    /// One u64 per stamp, filled by `copy_results`.
    results: Buffer,
    device: Arc<Device>,
}

impl Timestamps {
    /// None when the queue cannot write timestamps.
    pub fn new(device: &Arc<Device>, name: &str, stamps: u32) -> Result<Option<Timestamps>> {
        let bits = device.info.timestamp_valid_bits;
        if bits == 0 || stamps == 0 {
            return Ok(None);
        }
        let info = vk::QueryPoolCreateInfo::default()
            .query_type(vk::QueryType::TIMESTAMP)
            .query_count(stamps * SLOTS_PER_STAMP);
        let results = Buffer::new(
            device,
            &format!("{name} results"),
            stamps as u64 * 8,
            vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
        )?;
        // SAFETY: a valid create info on a live device.
        let pool = unsafe { device.raw.create_query_pool(&info, None) }?;
        device.census.created(HandleKind::QueryPool, 1);
        device.set_name(pool, name);
        Ok(Some(Timestamps {
            results,
            pool,
            stamps,
            period_ns: device.info.timestamp_period_ns as f64,
            mask: if bits >= 64 { u64::MAX } else { (1u64 << bits) - 1 },
            device: device.clone(),
        }))
    }

    /// Resets every slot; record before the frame's first pass.
    pub fn reset(&self, cmd: &Cmd<'_>) {
        cmd.reset_queries(self.pool, 0, self.stamps * SLOTS_PER_STAMP);
    }

    /// How many stamps the pool holds.
    pub fn capacity(&self) -> u32 {
        self.stamps
    }

    /// Writes stamp `i` once all earlier commands have finished. False (and
    /// nothing written) past the pool's end: lavapipe writes such a query
    /// outside the pool's memory, which crashes the process or corrupts its
    /// heap before validation can say anything.
    pub fn stamp(&self, cmd: &Cmd<'_>, i: u32) -> bool {
        if i >= self.stamps {
            return false;
        }
        cmd.write_timestamp(self.pool, i * SLOTS_PER_STAMP);
        true
    }

    /// Copies stamps 0..count into the host buffer; record after the last of
    /// them (a stamp never written would stall the copy).
    pub fn copy_results(&self, cmd: &Cmd<'_>, count: u32) {
        for i in 0..count.min(self.stamps) {
            cmd.copy_query_result(self.pool, i * SLOTS_PER_STAMP, &self.results, i as u64 * 8);
        }
        cmd.host_read_barrier();
    }

    /// Nanoseconds of each of the first `count` stamps after stamp 0, once the
    /// submission that wrote and copied them has completed.
    pub fn read(&self, count: u32) -> Vec<f64> {
        let ticks: Vec<u64> = bytemuck::pod_collect_to_vec(self.results.mapped());
        elapsed_ns(&ticks[..count as usize], self.mask, self.period_ns)
    }
}

/// Nanoseconds of each stamp after the first, from raw `ticks` of which only
/// the bits in `mask` are valid (`timestampValidBits`; the rest are
/// undefined): differences are taken modulo 2^bits, so a counter that wraps
/// between two stamps still gives the time between them.
pub fn elapsed_ns(ticks: &[u64], mask: u64, period_ns: f64) -> Vec<f64> {
    let Some(&first) = ticks.first() else { return Vec::new() };
    let t0 = first & mask;
    ticks
        .iter()
        .map(|&t| ((t & mask).wrapping_sub(t0) & mask) as f64 * period_ns)
        .collect()
}

impl Drop for Timestamps {
    fn drop(&mut self) {
        self.device.retire(Retired::QueryPool(self.pool));
    }
}

#[cfg(test)]
mod tests {
    use super::elapsed_ns;

    #[test]
    fn stamps_ignore_invalid_bits_and_survive_a_wrap() {
        let mask = (1u64 << 36) - 1;
        // Garbage above bit 36, and the counter wrapping between the stamps.
        let ticks = [0xdead_0000_0000_0000 | (mask - 10), 0xbeef_0000_0000_0000 | 5, mask - 4];
        assert_eq!(elapsed_ns(&ticks, mask, 2.0), vec![0.0, 32.0, 12.0]);
        assert_eq!(elapsed_ns(&[7, 9], u64::MAX, 1.5), vec![0.0, 3.0]);
        assert!(elapsed_ns(&[], mask, 1.0).is_empty());
    }
}

//! GPU timestamps around passes (never inside one: lavapipe 22.3.6 leaves the
//! other views' slots of a multiview pass unavailable).
//!
//! Lavapipe 25.0.7 writes one query per view of the multiview pass that came
//! before a timestamp (six slots from the index given) and crashes at submit
//! when the pool is too small for that. Every timestamp therefore owns
//! `SLOTS_PER_STAMP` consecutive slots, and only the first is read.

use super::command::Cmd;
use super::deletion::Retired;
use super::Device;
use crate::error::Result;
use ash::vk;
use std::sync::Arc;

/// Slots reserved per timestamp: the most views a probe's multiview pass has.
pub const SLOTS_PER_STAMP: u32 = 6;

pub struct Timestamps {
    pool: vk::QueryPool,
    stamps: u32,
    period_ns: f64,
    mask: u64,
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
        // SAFETY: a valid create info on a live device.
        let pool = unsafe { device.raw.create_query_pool(&info, None) }?;
        device.set_name(pool, name);
        Ok(Some(Timestamps {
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

    /// Writes stamp `i` once all earlier commands have finished.
    pub fn stamp(&self, cmd: &Cmd<'_>, i: u32) {
        cmd.write_timestamp(self.pool, i * SLOTS_PER_STAMP);
    }

    /// Nanoseconds of each stamp after stamp 0, once the submission has completed.
    pub fn read(&self, count: u32) -> Result<Vec<f64>> {
        let mut ticks = Vec::with_capacity(count as usize);
        for i in 0..count {
            let mut v = [0u64; 1];
            // SAFETY: the pool is alive and the stamps were written by a
            // submission the caller waited for.
            unsafe {
                self.device.raw.get_query_pool_results(
                    self.pool,
                    i * SLOTS_PER_STAMP,
                    &mut v,
                    vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
                )
            }?;
            ticks.push(v[0] & self.mask);
        }
        Ok(ticks
            .iter()
            .map(|&t| (t.wrapping_sub(ticks[0]) & self.mask) as f64 * self.period_ns)
            .collect())
    }
}

impl Drop for Timestamps {
    fn drop(&mut self) {
        self.device.retire(Retired::QueryPool(self.pool));
    }
}

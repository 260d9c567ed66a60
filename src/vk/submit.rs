//! Submitting recorded commands: a command buffer per submission, recorded
//! through `Cmd`, signalling the device's timeline with its serial. Apart
//! from device.rs so that the device does not name the command recorder
//! (which names the device).

use super::census::HandleKind;
use super::command::Cmd;
use super::deletion::Retired;
use super::device::{lock, Device, Serial};
use crate::error::Result;
use ash::vk;

/// Binary semaphores a submission waits on (with the stage that waits) and
/// signals, beside the timeline: a swapchain's acquire and present.
#[derive(Debug, Clone, Copy, Default)]
pub struct SubmitSync<'a> {
    pub wait: &'a [(vk::Semaphore, vk::PipelineStageFlags)],
    pub signal: &'a [vk::Semaphore],
}

impl Device {
    /// Records commands with `record` and submits them without waiting. The
    /// returned serial tells `wait` when the GPU is done; everything the
    /// commands use must stay alive until then (wrappers guarantee it: dropping
    /// one retires its handle behind this submission).
    pub fn submit<T>(&self, name: &str, record: impl FnOnce(&Cmd<'_>) -> Result<T>) -> Result<(T, Serial)> {
        self.submit_synced(name, SubmitSync::default(), record)
    }

    /// As `submit`, also waiting on and signalling the binary semaphores of `sync`.
    pub fn submit_synced<T>(
        &self,
        name: &str,
        sync: SubmitSync<'_>,
        record: impl FnOnce(&Cmd<'_>) -> Result<T>,
    ) -> Result<(T, Serial)> {
        let cmd = {
            let pool = lock(&self.command_pool);
            let alloc = vk::CommandBufferAllocateInfo::default()
                .command_pool(*pool)
                .level(vk::CommandBufferLevel::PRIMARY)
                .command_buffer_count(1);
            // SAFETY: the pool is locked; one primary buffer from it.
            let cmd = unsafe { self.raw.allocate_command_buffers(&alloc) }?[0];
            self.census.created(HandleKind::CommandBuffer, 1);
            cmd
        };
        self.set_name(cmd, name);
        let recorded: Result<T> = (|| {
            // SAFETY: a new command buffer, recorded once.
            unsafe {
                self.raw.begin_command_buffer(
                    cmd,
                    &vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
                )
            }?;
            let value = record(&Cmd::new(self, cmd))?;
            // SAFETY: recording began above.
            unsafe { self.raw.end_command_buffer(cmd) }?;
            Ok(value)
        })();
        let value = match recorded {
            Ok(v) => v,
            Err(e) => {
                // Never submitted: nothing on the GPU uses it.
                // SAFETY: the buffer is not pending; the pool is locked.
                unsafe { self.raw.free_command_buffers(*lock(&self.command_pool), &[cmd]) };
                self.census.destroyed(HandleKind::CommandBuffer, 1);
                return Err(e);
            }
        };
        let serial = {
            let mut submitted = lock(&self.submitted);
            let serial = *submitted + 1;
            // Binary semaphores' values are ignored, but each needs one.
            let mut semaphores = vec![self.timeline];
            semaphores.extend_from_slice(sync.signal);
            let mut values = vec![0; semaphores.len()];
            values[0] = serial;
            let (waits, stages): (Vec<_>, Vec<_>) = sync.wait.iter().copied().unzip();
            let wait_values = vec![0; waits.len()];
            let cmds = [cmd];
            let mut timeline = vk::TimelineSemaphoreSubmitInfo::default().signal_semaphore_values(&values);
            let mut submit = vk::SubmitInfo::default()
                .command_buffers(&cmds)
                .signal_semaphores(&semaphores);
            // Set only when there are waits: best practices flags a wait
            // pointer beside a count of 0 (what an empty slice gives).
            if !waits.is_empty() {
                timeline = timeline.wait_semaphore_values(&wait_values);
                submit = submit.wait_semaphores(&waits).wait_dst_stage_mask(&stages);
            }
            let submit = submit.push_next(&mut timeline);
            // SAFETY: the queue is guarded by `submitted`'s lock; the command
            // buffer is fully recorded.
            if let Err(e) = unsafe { self.raw.queue_submit(self.queue, &[submit], vk::Fence::null()) } {
                drop(submitted);
                // The submission may not have run; make sure nothing uses the buffer.
                // SAFETY: waiting for idle is always allowed.
                let _ = unsafe { self.raw.device_wait_idle() };
                // SAFETY: the buffer is not pending after idle.
                unsafe { self.raw.free_command_buffers(*lock(&self.command_pool), &[cmd]) };
                self.census.destroyed(HandleKind::CommandBuffer, 1);
                return Err(e.into());
            }
            *submitted = serial;
            serial
        };
        self.retire(Retired::CommandBuffer(cmd));
        self.collect()?;
        self.check_validation()?;
        Ok((value, serial))
    }

    /// Records, submits and waits: for one-off work (uploads, read-backs).
    pub fn submit_and_wait<T>(&self, name: &str, record: impl FnOnce(&Cmd<'_>) -> Result<T>) -> Result<T> {
        let (value, serial) = self.submit(name, record)?;
        self.wait(serial)?;
        Ok(value)
    }
}

//! The deletion queue: a wrapper's `Drop` hands its raw handle (and memory) to
//! the device, stamped with the last submission that may still use it; the
//! handle is destroyed once the GPU has finished that submission (Granite's and
//! kajiya's scheme). Frames can therefore overlap without anyone waiting for
//! the GPU before dropping a resource.

use super::census::HandleKind;
use ash::vk;
use gpu_allocator::vulkan::Allocation;

/// A Vulkan object whose owner is gone, waiting for the GPU to be done with it.
pub enum Retired {
    Buffer(vk::Buffer, Option<Allocation>),
    /// The image, the views made of it, and its memory.
    Image(vk::Image, Vec<vk::ImageView>, Option<Allocation>),
    Sampler(vk::Sampler),
    ShaderModule(vk::ShaderModule),
    RenderPass(vk::RenderPass),
    Framebuffer(vk::Framebuffer),
    Pipeline(vk::Pipeline),
    PipelineLayout(vk::PipelineLayout),
    DescriptorSetLayout(vk::DescriptorSetLayout),
    /// Destroying the pool frees its sets.
    DescriptorPool(vk::DescriptorPool),
    QueryPool(vk::QueryPool),
    AccelerationStructure(vk::AccelerationStructureKHR),
    /// A submitted command buffer, freed back to the device's pool.
    CommandBuffer(vk::CommandBuffer),
    Semaphore(vk::Semaphore),
}

impl Retired {
    /// The handles destroying it destroys, by kind (for the census).
    pub fn kinds(&self) -> Vec<(HandleKind, usize)> {
        let one = |k| vec![(k, 1)];
        match self {
            Retired::Buffer(..) => one(HandleKind::Buffer),
            Retired::Image(_, views, _) => vec![(HandleKind::Image, 1), (HandleKind::ImageView, views.len())],
            Retired::Sampler(_) => one(HandleKind::Sampler),
            Retired::ShaderModule(_) => one(HandleKind::ShaderModule),
            Retired::RenderPass(_) => one(HandleKind::RenderPass),
            Retired::Framebuffer(_) => one(HandleKind::Framebuffer),
            Retired::Pipeline(_) => one(HandleKind::Pipeline),
            Retired::PipelineLayout(_) => one(HandleKind::PipelineLayout),
            Retired::DescriptorSetLayout(_) => one(HandleKind::DescriptorSetLayout),
            Retired::DescriptorPool(_) => one(HandleKind::DescriptorPool),
            Retired::QueryPool(_) => one(HandleKind::QueryPool),
            Retired::AccelerationStructure(_) => one(HandleKind::AccelerationStructure),
            Retired::CommandBuffer(_) => one(HandleKind::CommandBuffer),
            Retired::Semaphore(_) => one(HandleKind::Semaphore),
        }
    }
}

/// Retired objects in the order they were retired, each with the serial of the
/// last submission made before it was retired.
#[derive(Default)]
pub struct DeletionQueue {
    entries: Vec<(u64, Retired)>,
}

impl DeletionQueue {
    pub fn push(&mut self, serial: u64, object: Retired) {
        self.entries.push((serial, object));
    }

    /// Takes every entry whose submission has completed.
    pub fn take_done(&mut self, completed: u64) -> Vec<Retired> {
        let (done, waiting): (Vec<_>, Vec<_>) = std::mem::take(&mut self.entries)
            .into_iter()
            .partition(|(serial, _)| *serial <= completed);
        self.entries = waiting;
        done.into_iter().map(|(_, r)| r).collect()
    }

    /// The handles waiting, by kind.
    pub fn handles(&self) -> Vec<(HandleKind, i64)> {
        HandleKind::ALL
            .iter()
            .map(|&k| {
                let n = self
                    .entries
                    .iter()
                    .flat_map(|(_, r)| r.kinds())
                    .filter(|&(q, _)| q == k)
                    .map(|(_, n)| n as i64);
                (k, n.sum())
            })
            .collect()
    }

    pub fn len(&self) -> usize {
        self.entries.len()
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ash::vk::Handle;

    #[test]
    fn entries_wait_for_their_own_submission() {
        let mut q = DeletionQueue::default();
        q.push(1, Retired::Sampler(vk::Sampler::from_raw(10)));
        q.push(3, Retired::Sampler(vk::Sampler::from_raw(30)));
        q.push(2, Retired::Sampler(vk::Sampler::from_raw(20)));
        assert!(q.take_done(0).is_empty(), "nothing completed, nothing destroyed");
        let done = q.take_done(2);
        let raw: Vec<u64> = done
            .iter()
            .map(|r| match r {
                Retired::Sampler(s) => s.as_raw(),
                _ => unreachable!(),
            })
            .collect();
        assert_eq!(raw, vec![10, 20], "submissions 1 and 2 are done, 3 is not");
        assert_eq!(q.len(), 1);
        assert_eq!(q.take_done(3).len(), 1);
        assert!(q.is_empty());
    }
}

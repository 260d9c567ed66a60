//! Live Vulkan handles by kind, counted by the wrappers themselves (created
//! minus destroyed): a leak check that needs neither the validation layer nor
//! the process's resident memory, which the layer's own bookkeeping grows.

use std::sync::atomic::{AtomicI64, Ordering};

/// The kinds of handle cubeflect creates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum HandleKind {
    Buffer,
    Image,
    ImageView,
    Sampler,
    ShaderModule,
    RenderPass,
    Framebuffer,
    Pipeline,
    PipelineLayout,
    DescriptorSetLayout,
    DescriptorPool,
    QueryPool,
    AccelerationStructure,
    CommandBuffer,
    Semaphore,
    Swapchain,
}

impl HandleKind {
    pub const ALL: [HandleKind; 16] = [
        HandleKind::Buffer,
        HandleKind::Image,
        HandleKind::ImageView,
        HandleKind::Sampler,
        HandleKind::ShaderModule,
        HandleKind::RenderPass,
        HandleKind::Framebuffer,
        HandleKind::Pipeline,
        HandleKind::PipelineLayout,
        HandleKind::DescriptorSetLayout,
        HandleKind::DescriptorPool,
        HandleKind::QueryPool,
        HandleKind::AccelerationStructure,
        HandleKind::CommandBuffer,
        HandleKind::Semaphore,
        HandleKind::Swapchain,
    ];
}

/// Per kind, handles created and not yet destroyed.
#[derive(Debug, Default)]
pub struct Census {
    live: [AtomicI64; HandleKind::ALL.len()],
}

impl Census {
    pub fn created(&self, kind: HandleKind, n: usize) {
        self.live[kind as usize].fetch_add(n as i64, Ordering::Relaxed);
    }

    pub fn destroyed(&self, kind: HandleKind, n: usize) {
        self.live[kind as usize].fetch_sub(n as i64, Ordering::Relaxed);
    }

    /// Every kind with its live count (negative would mean a double destroy).
    pub fn snapshot(&self) -> Vec<(HandleKind, i64)> {
        HandleKind::ALL
            .iter()
            .map(|&k| (k, self.live[k as usize].load(Ordering::Relaxed)))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_are_per_kind() {
        let c = Census::default();
        c.created(HandleKind::Image, 2);
        c.created(HandleKind::ImageView, 3);
        c.destroyed(HandleKind::ImageView, 1);
        let live = |k| c.snapshot().into_iter().find(|&(q, _)| q == k).unwrap().1;
        assert_eq!(
            (
                live(HandleKind::Image),
                live(HandleKind::ImageView),
                live(HandleKind::Buffer)
            ),
            (2, 2, 0)
        );
        for (i, k) in HandleKind::ALL.iter().enumerate() {
            assert_eq!(*k as usize, i, "ALL is in declaration order");
        }
    }
}

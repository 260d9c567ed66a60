//! Binary semaphores (a swapchain image acquired, a frame rendered for
//! presenting): made named, destroyed through the deletion queue once every
//! submission made before the drop has completed.

use super::census::HandleKind;
use super::deletion::Retired;
use super::Device;
use crate::error::Result;
use ash::vk;
use std::sync::Arc;

pub struct Semaphore {
    pub raw: vk::Semaphore,
    device: Arc<Device>,
}

impl Semaphore {
    pub fn new(device: &Arc<Device>, name: &str) -> Result<Semaphore> {
        // SAFETY: a plain create on a live device; destroyed through Drop.
        let raw = unsafe { device.raw.create_semaphore(&vk::SemaphoreCreateInfo::default(), None) }?;
        device.census.created(HandleKind::Semaphore, 1);
        device.set_name(raw, name);
        Ok(Semaphore {
            raw,
            device: device.clone(),
        })
    }
}

impl Drop for Semaphore {
    fn drop(&mut self) {
        // A present waits on a semaphore outside the submission timeline:
        // the owner (the swapchain, the viewer) waits for idle before it drops
        // its semaphores, and the queue keeps them until then in any case.
        self.device.retire(Retired::Semaphore(self.raw));
    }
}

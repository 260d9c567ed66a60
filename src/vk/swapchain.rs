//! A window's surface and its swapchain: images sized to the surface, remade
//! on resize (handing the old one over), acquire, present, and the copy of a
//! presented image back to the host.

use super::census::HandleKind;
use super::{Buffer, Cmd, Device, Semaphore};
use crate::error::{Error, Result};
use ash::vk;
use raw_window_handle::{RawDisplayHandle, RawWindowHandle};
use std::sync::Arc;

/// A `VkSurfaceKHR`, destroyed when dropped (after every swapchain made on
/// it: owners declare their swapchain before their surface).
pub struct Surface {
    pub raw: vk::SurfaceKHR,
    pub loader: ash::khr::surface::Instance,
    device: Arc<Device>,
}

impl Surface {
    /// The instance extensions a surface of this display needs.
    pub fn required_extensions(display: RawDisplayHandle) -> Result<Vec<&'static std::ffi::CStr>> {
        let names = ash_window::enumerate_required_extensions(display)?;
        // SAFETY: ash_window returns pointers to its static NUL-terminated names.
        Ok(names.iter().map(|&n| unsafe { std::ffi::CStr::from_ptr(n) }).collect())
    }

    /// A surface for `window`; fails unless the device's queue can present to it.
    pub fn new(device: &Arc<Device>, display: RawDisplayHandle, window: RawWindowHandle) -> Result<Surface> {
        let instance = &device.instance;
        // SAFETY: the handles come from a live window that outlives the surface
        // (the viewer drops its surface before its window).
        let raw = unsafe { ash_window::create_surface(&instance.entry, &instance.raw, display, window, None) }?;
        let loader = ash::khr::surface::Instance::new(&instance.entry, &instance.raw);
        let surface = Surface {
            raw,
            loader,
            device: device.clone(),
        };
        // SAFETY: plain query on live handles.
        let supported = unsafe {
            surface
                .loader
                .get_physical_device_surface_support(device.physical, device.queue_family, raw)
        }?;
        if !supported {
            return Err(Error::NoDevice(format!(
                "{}'s queue cannot present to this window; use `cubeflect render`",
                device.info.name
            )));
        }
        Ok(surface)
    }

    /// The size a swapchain made now would have: the surface's own, or
    /// `wanted` where the surface leaves it to the swapchain. (0, 0) while the
    /// window is minimised.
    pub fn extent(&self, wanted: vk::Extent2D) -> Result<vk::Extent2D> {
        let caps = self.capabilities()?;
        Ok(if caps.current_extent.width == u32::MAX {
            vk::Extent2D {
                width: wanted
                    .width
                    .clamp(caps.min_image_extent.width, caps.max_image_extent.width),
                height: wanted
                    .height
                    .clamp(caps.min_image_extent.height, caps.max_image_extent.height),
            }
        } else {
            caps.current_extent
        })
    }

    fn capabilities(&self) -> Result<vk::SurfaceCapabilitiesKHR> {
        // SAFETY: plain query on live handles.
        Ok(unsafe {
            self.loader
                .get_physical_device_surface_capabilities(self.device.physical, self.raw)
        }?)
    }
}

impl Drop for Surface {
    fn drop(&mut self) {
        // SAFETY: no swapchain of this surface is left (see the type's comment).
        unsafe { self.loader.destroy_surface(self.raw, None) };
    }
}

/// What a swapchain is made for.
#[derive(Debug, Clone, Copy)]
pub struct SwapchainDesc {
    /// The size wanted where the surface does not fix it.
    pub extent: vk::Extent2D,
    /// FIFO (tear-free, paced by the display); otherwise MAILBOX or IMMEDIATE
    /// where the surface has one.
    pub vsync: bool,
}

pub struct Swapchain {
    pub raw: vk::SwapchainKHR,
    loader: ash::khr::swapchain::Device,
    pub format: vk::Format,
    /// True for a UNORM format: the shader writing it encodes sRGB itself.
    pub encode_srgb: bool,
    pub extent: vk::Extent2D,
    pub present_mode: vk::PresentModeKHR,
    /// Its images can be copied from (screenshots): the surface allows TRANSFER_SRC.
    pub readable: bool,
    pub images: Vec<vk::Image>,
    pub views: Vec<vk::ImageView>,
    /// Per image: signalled by the submission that draws it, waited on by its
    /// present. One per image, not per frame: a present may still hold the
    /// semaphore when the next frame's submission would signal it again.
    pub rendered: Vec<Semaphore>,
    device: Arc<Device>,
}

/// UNORM first: the present shader then encodes sRGB with the same formula
/// as the PNG writer, so a screenshot matches `render` byte for byte.
const FORMATS: [(vk::Format, bool); 4] = [
    (vk::Format::B8G8R8A8_UNORM, true),
    (vk::Format::R8G8B8A8_UNORM, true),
    (vk::Format::B8G8R8A8_SRGB, false),
    (vk::Format::R8G8B8A8_SRGB, false),
];

impl Swapchain {
    /// A swapchain of `extent` (non-zero) on `surface`, taking over from `old`.
    pub fn new(
        device: &Arc<Device>,
        surface: &Surface,
        desc: &SwapchainDesc,
        old: Option<&Swapchain>,
    ) -> Result<Swapchain> {
        let caps = surface.capabilities()?;
        let extent = surface.extent(desc.extent)?;
        if extent.width == 0 || extent.height == 0 {
            return Err(Error::BadInput("a swapchain needs a window larger than 0x0".into()));
        }
        let pd = device.physical;
        // SAFETY: plain queries on live handles.
        let (formats, modes) = unsafe {
            (
                surface.loader.get_physical_device_surface_formats(pd, surface.raw)?,
                surface
                    .loader
                    .get_physical_device_surface_present_modes(pd, surface.raw)?,
            )
        };
        let (format, encode_srgb) = FORMATS
            .into_iter()
            .find(|(f, _)| {
                formats
                    .iter()
                    .any(|s| s.format == *f && s.color_space == vk::ColorSpaceKHR::SRGB_NONLINEAR)
            })
            .ok_or_else(|| Error::NoDevice(format!("the window offers none of the 8-bit RGBA formats: {formats:?}")))?;
        let wanted = if desc.vsync {
            &[vk::PresentModeKHR::FIFO][..]
        } else {
            &[
                vk::PresentModeKHR::MAILBOX,
                vk::PresentModeKHR::IMMEDIATE,
                vk::PresentModeKHR::FIFO,
            ][..]
        };
        // FIFO is always supported (the spec requires it).
        let present_mode = wanted
            .iter()
            .copied()
            .find(|m| modes.contains(m))
            .unwrap_or(vk::PresentModeKHR::FIFO);
        let mut count = caps.min_image_count + 1;
        if caps.max_image_count > 0 {
            count = count.min(caps.max_image_count);
        }
        // Screenshots copy the presented image back.
        let usage =
            vk::ImageUsageFlags::COLOR_ATTACHMENT | (caps.supported_usage_flags & vk::ImageUsageFlags::TRANSFER_SRC);
        let info = vk::SwapchainCreateInfoKHR::default()
            .surface(surface.raw)
            .min_image_count(count)
            .image_format(format)
            .image_color_space(vk::ColorSpaceKHR::SRGB_NONLINEAR)
            .image_extent(extent)
            .image_array_layers(1)
            .image_usage(usage)
            .image_sharing_mode(vk::SharingMode::EXCLUSIVE)
            .pre_transform(caps.current_transform)
            .composite_alpha(vk::CompositeAlphaFlagsKHR::OPAQUE)
            .present_mode(present_mode)
            .clipped(true)
            .old_swapchain(old.map_or(vk::SwapchainKHR::null(), |o| o.raw));
        let loader = ash::khr::swapchain::Device::new(&device.instance.raw, &device.raw);
        // SAFETY: every pointer in the create info outlives the call.
        let raw = unsafe { loader.create_swapchain(&info, None) }?;
        device.census.created(HandleKind::Swapchain, 1);
        let mut swapchain = Swapchain {
            raw,
            loader,
            format,
            encode_srgb,
            extent,
            present_mode,
            readable: usage.contains(vk::ImageUsageFlags::TRANSFER_SRC),
            images: Vec::new(),
            views: Vec::new(),
            rendered: Vec::new(),
            device: device.clone(),
        };
        // SAFETY: the swapchain is alive; its images are owned by it.
        swapchain.images = unsafe { swapchain.loader.get_swapchain_images(raw) }?;
        for (i, &image) in swapchain.images.iter().enumerate() {
            let view_info = vk::ImageViewCreateInfo::default()
                .image(image)
                .view_type(vk::ImageViewType::TYPE_2D)
                .format(format)
                .subresource_range(color_range());
            // SAFETY: a view of a live swapchain image; destroyed in Drop.
            let view = unsafe { device.raw.create_image_view(&view_info, None) }?;
            device.census.created(HandleKind::ImageView, 1);
            device.set_name(view, &format!("swapchain image {i}"));
            swapchain.views.push(view);
            swapchain
                .rendered
                .push(Semaphore::new(device, &format!("swapchain image {i} rendered"))?);
        }
        Ok(swapchain)
    }

    /// The next image to draw into, signalling `acquired` when it is free;
    /// None when the swapchain no longer matches the surface (remake it).
    pub fn acquire(&self, acquired: vk::Semaphore) -> Result<Option<u32>> {
        // SAFETY: live handles; `acquired` is unsignalled (its last wait finished).
        match unsafe {
            self.loader
                .acquire_next_image(self.raw, u64::MAX, acquired, vk::Fence::null())
        } {
            Ok((index, _suboptimal)) => Ok(Some(index)),
            Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => Ok(None),
            Err(e) => Err(e.into()),
        }
    }

    /// Presents image `index` once its `rendered` semaphore is signalled.
    /// False when the swapchain should be remade (out of date or suboptimal).
    pub fn present(&self, index: u32) -> Result<bool> {
        let waits = [self.rendered[index as usize].raw];
        let swapchains = [self.raw];
        let indices = [index];
        let info = vk::PresentInfoKHR::default()
            .wait_semaphores(&waits)
            .swapchains(&swapchains)
            .image_indices(&indices);
        // SAFETY: the queue is externally synchronised by `with_queue`.
        let result = self
            .device
            .with_queue(|queue| unsafe { self.loader.queue_present(queue, &info) });
        match result {
            Ok(suboptimal) => Ok(!suboptimal),
            Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => Ok(false),
            Err(e) => Err(e.into()),
        }
    }

    /// Records the copy of image `index` (in PRESENT_SRC_KHR after a pass
    /// that drew it) into `dst`, tightly packed, leaving it in PRESENT_SRC_KHR.
    pub fn record_readback(&self, cmd: &Cmd<'_>, index: u32, dst: &Buffer) {
        let image = self.images[index as usize];
        let d = &self.device.raw;
        let barrier = |before, after| cmd.image_barrier_raw(image, color_range(), before, after);
        // The pass's colour writes were made visible to transfers by its
        // outgoing dependency (RenderPass::present), whose transfer stage
        // this barrier chains to.
        barrier(
            (
                vk::ImageLayout::PRESENT_SRC_KHR,
                vk::PipelineStageFlags::TRANSFER,
                vk::AccessFlags::empty(),
            ),
            (
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                vk::PipelineStageFlags::TRANSFER,
                vk::AccessFlags::TRANSFER_READ,
            ),
        );
        let region = vk::BufferImageCopy {
            buffer_offset: 0,
            buffer_row_length: 0,
            buffer_image_height: 0,
            image_subresource: vk::ImageSubresourceLayers {
                aspect_mask: vk::ImageAspectFlags::COLOR,
                mip_level: 0,
                base_array_layer: 0,
                layer_count: 1,
            },
            image_offset: vk::Offset3D::default(),
            image_extent: vk::Extent3D {
                width: self.extent.width,
                height: self.extent.height,
                depth: 1,
            },
        };
        // SAFETY: recording; the image is in TRANSFER_SRC_OPTIMAL (above).
        unsafe {
            d.cmd_copy_image_to_buffer(
                cmd.raw,
                image,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                dst.raw,
                &[region],
            )
        };
        // Back for presenting (the semaphore the present waits on orders the
        // rest); the host reads the buffer after waiting for this submission.
        barrier(
            (
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                vk::PipelineStageFlags::TRANSFER,
                vk::AccessFlags::empty(),
            ),
            (
                vk::ImageLayout::PRESENT_SRC_KHR,
                vk::PipelineStageFlags::BOTTOM_OF_PIPE,
                vk::AccessFlags::empty(),
            ),
        );
        cmd.host_read_barrier();
    }

    /// A pixel's bytes in this format's order, as RGB.
    pub fn to_rgb(&self, bgra_or_rgba: &[u8]) -> [u8; 3] {
        let p = bgra_or_rgba;
        match self.format {
            vk::Format::B8G8R8A8_UNORM | vk::Format::B8G8R8A8_SRGB => [p[2], p[1], p[0]],
            _ => [p[0], p[1], p[2]],
        }
    }
}

fn color_range() -> vk::ImageSubresourceRange {
    vk::ImageSubresourceRange {
        aspect_mask: vk::ImageAspectFlags::COLOR,
        base_mip_level: 0,
        level_count: 1,
        base_array_layer: 0,
        layer_count: 1,
    }
}

impl Drop for Swapchain {
    fn drop(&mut self) {
        // Presents and the submissions drawing its images must be over; a
        // resize is rare enough that waiting for idle here costs nothing.
        if let Err(e) = self.device.wait_idle() {
            log::error!("waiting for the GPU before dropping a swapchain: {e}");
        }
        // SAFETY: the GPU is idle; nothing uses these any more.
        unsafe {
            for &v in &self.views {
                self.device.raw.destroy_image_view(v, None);
            }
            self.loader.destroy_swapchain(self.raw, None);
        }
        let census = &self.device.census;
        census.destroyed(HandleKind::ImageView, self.views.len());
        census.destroyed(HandleKind::Swapchain, 1);
    }
}

//! Thin RAII layer over ash: one file per Vulkan object kind.

pub mod buffer;
pub mod device;
pub mod image;
pub mod pipeline;
pub mod timing;

pub use buffer::Buffer;
pub use device::{Device, DeviceInfo, DeviceOptions, Quirks};
pub use image::{Image, ImageDesc, Sampler};

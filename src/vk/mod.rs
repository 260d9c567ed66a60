//! Thin RAII layer over ash: one file per Vulkan object kind. Knows no scene
//! and no command line; every handle is retired to the deletion queue on drop.

pub mod accel;
pub mod buffer;
pub mod census;
pub mod command;
pub mod deletion;
pub mod descriptor;
pub mod device;
pub mod image;
pub mod info;
pub mod instance;
pub mod pipeline;
pub mod rt_pipeline;
pub mod semaphore;
pub mod submit;
pub mod swapchain;
pub mod timing;
pub mod upload;
pub mod validation;

pub use buffer::Buffer;
pub use census::HandleKind;
pub use command::Cmd;
pub use descriptor::{Binding, DescriptorPool, DescriptorSetLayout, SetWriter};
pub use device::{Device, DeviceOptions, Serial};
pub use image::{Image, ImageDesc, Sampler, Texture};
pub use info::{DeviceInfo, Quirks};
pub use semaphore::Semaphore;
pub use submit::SubmitSync;

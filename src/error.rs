//! The library's error type. `is_bad_input` tells the CLI which exit code to use.

use ash::vk;
use std::path::PathBuf;

pub type Result<T, E = Error> = std::result::Result<T, E>;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The scene file or one of its assets is wrong.
    #[error(transparent)]
    Scene(#[from] crate::scene::SceneError),
    /// A value the user gave is not usable here (a size above the device's limit,
    /// an output path that cannot be written, a feature the build does not have).
    #[error("{0}")]
    BadInput(String),
    /// No window can be opened: no display, or the window system refused.
    #[error("{0}")]
    NoDisplay(String),
    /// No Vulkan loader, driver or suitable device, or a missing layer.
    #[error("{0}")]
    NoDevice(String),
    #[error("Vulkan call failed: {0}")]
    Vulkan(#[from] vk::Result),
    #[error("GPU memory allocation failed ({what}): {source}")]
    Allocation {
        what: String,
        source: gpu_allocator::AllocationError,
    },
    #[error("the validation layer reported {} message(s):\n{}", .0.len(), .0.join("\n"))]
    Validation(Vec<String>),
    /// A rendered image holds NaN or infinity: a numerical fault, never written out.
    #[error("{0}")]
    NotFinite(String),
    #[error("{}: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    #[error("cannot encode {}: {message}", path.display())]
    Encode { path: PathBuf, message: String },
}

impl Error {
    /// True for errors in what the user gave (exit code 2); false for the rest (1).
    pub fn is_bad_input(&self) -> bool {
        matches!(self, Error::Scene(_) | Error::BadInput(_))
    }
}

//! A decoded image, as scene textures and environment faces hold it.

use std::path::PathBuf;

/// An sRGB-encoded RGBA8 image, as decoded from its file.
#[derive(Debug, Clone)]
pub struct Texture {
    pub path: PathBuf,
    pub width: u32,
    pub height: u32,
    pub rgba8: Vec<u8>,
}

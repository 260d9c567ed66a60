//! From a rendered frame to a PNG: box-filter the supersampled linear image
//! down, encode as 8-bit sRGB, and write the file atomically.

use crate::error::{Error, Result};
use crate::scene::env::linear_to_srgb8;
use std::path::Path;

/// A linear RGB image, f32, rows top to bottom.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearImage {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<[f32; 3]>,
}

impl LinearImage {
    /// Averages each `k` x `k` block of an RGBA image (alpha dropped).
    pub fn downsample(width: u32, height: u32, rgba: &[f32], k: u32) -> LinearImage {
        let (ow, oh) = (width / k, height / k);
        let mut rgb = Vec::with_capacity((ow * oh) as usize);
        let inv = 1.0 / (k * k) as f32;
        for y in 0..oh {
            for x in 0..ow {
                let mut acc = [0.0f32; 3];
                for dy in 0..k {
                    let row = ((y * k + dy) * width) as usize;
                    for dx in 0..k {
                        let i = (row + (x * k + dx) as usize) * 4;
                        for c in 0..3 {
                            acc[c] += rgba[i + c];
                        }
                    }
                }
                rgb.push(acc.map(|a| a * inv));
            }
        }
        LinearImage {
            width: ow,
            height: oh,
            rgb,
        }
    }

    pub fn pixel(&self, x: u32, y: u32) -> [f32; 3] {
        self.rgb[(y * self.width + x) as usize]
    }

    /// The first pixel holding NaN or infinity, as an error naming it
    /// (`what`: the image, e.g. "the main pass of frame 3").
    pub fn check_finite(&self, what: &str) -> Result<()> {
        first_not_finite(self.width, self.rgb.iter().map(|p| &p[..]), 3, what)
    }

    pub fn to_srgb8(&self) -> image::RgbImage {
        let bytes = self.rgb.iter().flat_map(|p| p.map(linear_to_srgb8)).collect();
        image::RgbImage::from_raw(self.width, self.height, bytes).expect("buffer size matches the dimensions")
    }
}

/// Writes `img` as PNG to `path` through a temporary file in the same folder and
/// a rename, so a reader never sees a half-written file and a failure leaves none.
pub fn write_png_atomic(img: &image::RgbImage, path: &Path) -> Result<()> {
    write_atomic(path, |w| img.write_to(w, image::ImageFormat::Png))
}

/// Writes an animated, endlessly looping GIF of `frames` at `fps`, atomically.
pub fn write_gif_atomic(frames: &[image::RgbImage], fps: f64, path: &Path) -> Result<()> {
    use image::codecs::gif::{GifEncoder, Repeat};
    write_atomic(path, |w| {
        let mut encoder = GifEncoder::new_with_speed(w, 10);
        encoder.set_repeat(Repeat::Infinite)?;
        // GIF delays are in hundredths of a second.
        let delay = image::Delay::from_numer_denom_ms((100_000.0 / fps).round() as u32, 100);
        for f in frames {
            let rgba = image::DynamicImage::ImageRgb8(f.clone()).to_rgba8();
            encoder.encode_frame(image::Frame::from_parts(rgba, 0, 0, delay))?;
        }
        Ok(())
    })
}

/// Writes a text file (JSON, SVG) atomically.
pub fn write_text_atomic(text: &str, path: &Path) -> Result<()> {
    write_atomic(path, |w| {
        use std::io::Write;
        w.write_all(text.as_bytes()).map_err(image::ImageError::IoError)
    })
}

fn write_atomic(
    path: &Path,
    encode: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> image::ImageResult<()>,
) -> Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out.png".into());
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let io = |source| Error::Io {
        path: path.to_path_buf(),
        source,
    };
    let result = (|| {
        let file = std::fs::File::create(&tmp).map_err(io)?;
        let mut w = std::io::BufWriter::new(file);
        encode(&mut w).map_err(|e| Error::Encode {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        let file = w.into_inner().map_err(|e| io(e.into_error()))?;
        file.sync_all().map_err(io)?;
        std::fs::rename(&tmp, path).map_err(io)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// This process's resident memory in KiB (Linux: VmRSS in /proc/self/status).
pub fn resident_kib() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// The first pixel of a `width`-wide image (rows top to bottom, `channels`
/// a pixel, the colour in the first three) whose colour is NaN or infinite,
/// as an error naming it and its value.
pub fn first_not_finite<'a>(
    width: u32,
    pixels: impl Iterator<Item = &'a [f32]>,
    channels: usize,
    what: &str,
) -> Result<()> {
    for (i, p) in pixels.enumerate() {
        if let Some(c) = p[..channels.min(3)].iter().position(|v| !v.is_finite()) {
            let (x, y) = (i as u32 % width.max(1), i as u32 / width.max(1));
            return Err(Error::NotFinite(format!(
                "{what}: pixel ({x}, {y}) is not finite ({} in channel {}: {:?}); nothing was written",
                if p[c].is_nan() { "NaN" } else { "infinity" },
                ["red", "green", "blue"][c],
                &p[..3]
            )));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn downsample_averages_blocks_in_linear_space() {
        // 2x2 block of black and white averages to linear 0.5, which is sRGB 188.
        let rgba = [
            0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0,
        ];
        let img = LinearImage::downsample(2, 2, &rgba, 2);
        assert_eq!(img.rgb, vec![[0.5, 0.5, 0.5]]);
        assert_eq!(img.to_srgb8().get_pixel(0, 0).0, [188, 188, 188]);
    }

    #[test]
    fn atomic_write_leaves_no_file_on_failure() {
        let dir = tempfile::tempdir().unwrap();
        let missing = dir.path().join("no-such-dir").join("x.png");
        let img = image::RgbImage::new(2, 2);
        assert!(write_png_atomic(&img, &missing).is_err());
        assert!(!missing.exists());
        let ok = dir.path().join("x.png");
        write_png_atomic(&img, &ok).unwrap();
        assert_eq!(image::open(&ok).unwrap().width(), 2);
        assert_eq!(
            std::fs::read_dir(dir.path()).unwrap().count(),
            1,
            "no temporary file left behind"
        );
    }

    #[test]
    fn the_first_non_finite_pixel_is_named_and_finite_images_pass() {
        let mut img = LinearImage {
            width: 3,
            height: 2,
            rgb: vec![[0.5; 3]; 6],
        };
        img.check_finite("ok").unwrap();
        img.rgb[4][2] = f32::INFINITY;
        img.rgb[5][0] = f32::NAN;
        let e = img.check_finite("the test image").unwrap_err();
        assert!(matches!(e, Error::NotFinite(_)), "exit 1, not bad input");
        assert_eq!(
            e.to_string(),
            "the test image: pixel (1, 1) is not finite (infinity in channel blue: [0.5, 0.5, inf]); nothing was written"
        );
        // Alpha is not colour: the main pass keeps flags there.
        let rgba = [0.0, 0.0, 0.0, f32::NAN, 0.1, f32::NAN, 0.0, 1.0];
        let e = first_not_finite(2, rgba.chunks_exact(4), 3, "frame 0")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("frame 0: pixel (1, 0) is not finite (NaN in channel green"),
            "{e}"
        );
    }

    #[test]
    #[should_panic(expected = "linear_to_srgb8 given NaN")]
    fn nan_is_never_encoded_as_black() {
        linear_to_srgb8(f32::NAN);
    }
}

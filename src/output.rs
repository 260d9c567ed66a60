//! From a rendered frame to a file: box-filter the supersampled linear image
//! down, then either write it as it is (OpenEXR, 32-bit float, when the name
//! ends in `.exr`) or tone-map and encode it as 8-bit sRGB (PNG), and write
//! the file atomically.

use crate::error::{Error, Result};
use crate::scene::env::linear_to_srgb8;
use crate::scene::{Display, ToneMap};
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

    /// Clamped and sRGB-encoded: `to_ldr` with the default display.
    pub fn to_srgb8(&self) -> image::RgbImage {
        let bytes = self.rgb.iter().flat_map(|p| p.map(linear_to_srgb8)).collect();
        image::RgbImage::from_raw(self.width, self.height, bytes).expect("buffer size matches the dimensions")
    }

    /// The 8-bit picture `display` makes of this image: scaled by
    /// 2^exposure, tone-mapped, sRGB-encoded.
    pub fn to_ldr(&self, display: &Display) -> image::RgbImage {
        if *display == Display::default() {
            return self.to_srgb8();
        }
        let scale = display.exposure.exp2() as f32;
        let bytes = self
            .rgb
            .iter()
            .flat_map(|p| p.map(|c| linear_to_srgb8(tone_map(display.tonemap, c * scale))))
            .collect();
        image::RgbImage::from_raw(self.width, self.height, bytes).expect("buffer size matches the dimensions")
    }

    /// Reads an image as linear RGB: OpenEXR and Radiance HDR as they are,
    /// 8-bit files (PNG) decoded from sRGB. True in `.1` when the file was
    /// float (linear, whole range).
    pub fn read(path: &Path, what: &str) -> Result<(LinearImage, bool)> {
        let bad = |e: image::ImageError| Error::BadInput(format!("{}: cannot read {what}: {e}", path.display()));
        let img = image::ImageReader::open(path)
            .map_err(|e| bad(image::ImageError::IoError(e)))?
            .with_guessed_format()
            .map_err(|e| bad(image::ImageError::IoError(e)))?
            .decode()
            .map_err(bad)?;
        let float = matches!(img.color(), image::ColorType::Rgb32F | image::ColorType::Rgba32F);
        let rgb = if float {
            img.to_rgb32f().pixels().map(|p| p.0).collect()
        } else {
            img.to_rgb8()
                .pixels()
                .map(|p| p.0.map(|c| crate::scene::env::srgb_to_linear(c) as f32))
                .collect()
        };
        let image = LinearImage {
            width: img.width(),
            height: img.height(),
            rgb,
        };
        image.check_finite(&format!("{}", path.display()))?;
        Ok((image, float))
    }
}

/// The tone curve on one linear channel (already exposed), into [0, 1].
pub fn tone_map(tonemap: ToneMap, x: f32) -> f32 {
    match tonemap {
        ToneMap::Clamp => x.clamp(0.0, 1.0),
        ToneMap::Aces => {
            // Narkowicz 2015, "ACES Filmic Tone Mapping Curve".
            let x = x.max(0.0);
            ((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14)).clamp(0.0, 1.0)
        }
    }
}

/// True when `path` names an OpenEXR file (ends in `.exr`, any case): the
/// outputs that keep the linear picture.
pub fn is_exr(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("exr"))
}

/// Writes `img` to `path`: OpenEXR (linear RGB, 32-bit float, whole range)
/// when the name ends in `.exr`, otherwise PNG through `display`.
pub fn write_image_atomic(img: &LinearImage, display: &Display, path: &Path) -> Result<()> {
    if is_exr(path) {
        write_exr_atomic(img, path)
    } else {
        write_png_atomic(&img.to_ldr(display), path)
    }
}

/// Writes `img` as OpenEXR, linear 32-bit float RGB, atomically.
pub fn write_exr_atomic(img: &LinearImage, path: &Path) -> Result<()> {
    let data: Vec<f32> = img.rgb.iter().flatten().copied().collect();
    let buffer = image::Rgb32FImage::from_raw(img.width, img.height, data).expect("buffer size matches the dimensions");
    write_atomic(path, |w| {
        image::DynamicImage::ImageRgb32F(buffer).write_to(w, image::ImageFormat::OpenExr)
    })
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
    fn the_tone_maps_keep_the_default_picture_and_bring_hdr_below_white() {
        let img = LinearImage {
            width: 4,
            height: 1,
            rgb: vec![[0.0; 3], [0.18; 3], [1.0; 3], [16.0; 3]],
        };
        assert_eq!(img.to_ldr(&Display::default()), img.to_srgb8());
        // ACES: black stays black, order kept; its
        // values from Narkowicz's coefficients by hand: 0.0867 / 0.3249 at
        // 0.18, 2.54 / 3.16 at 1.
        let aces = |x: f32| tone_map(ToneMap::Aces, x);
        assert_eq!(aces(0.0), 0.0);
        assert!((aces(0.18) - 0.266_9).abs() < 1e-3, "{}", aces(0.18));
        assert!((aces(1.0) - 0.803_8).abs() < 1e-3, "{}", aces(1.0));
        // White from 7.24 up (0.08 x^2 - 0.56 x - 0.14 = 0), rising below.
        assert!(aces(4.0) > 0.97 && aces(4.0) < 0.975, "{}", aces(4.0));
        assert_eq!(aces(16.0), 1.0);
        assert!((0..72).all(|i| aces(i as f32 * 0.1) < aces((i + 1) as f32 * 0.1)));
        // Exposure in stops: +1 doubles before the curve.
        let up = img.to_ldr(&Display {
            exposure: 1.0,
            tonemap: ToneMap::Clamp,
        });
        assert_eq!(up.get_pixel(1, 0).0[0], linear_to_srgb8(0.36));
        assert_eq!(up.get_pixel(3, 0).0[0], 255);
    }

    #[test]
    fn exr_keeps_what_png_clamps() {
        let dir = tempfile::tempdir().unwrap();
        let img = LinearImage {
            width: 2,
            height: 1,
            rgb: vec![[0.25, 3.5, 1000.0], [0.0, 1e-4, 65504.0 * 4.0]],
        };
        let path = dir.path().join("a.exr");
        write_image_atomic(&img, &Display::default(), &path).unwrap();
        let (back, float) = LinearImage::read(&path, "image").unwrap();
        assert!(float);
        assert_eq!(back, img, "32-bit float, whole range");
        let png = dir.path().join("a.png");
        write_image_atomic(&img, &Display::default(), &png).unwrap();
        let (back, float) = LinearImage::read(&png, "image").unwrap();
        assert!(!float);
        assert_eq!(back.pixel(0, 0)[1], 1.0, "the PNG clamps 3.5 to white");
    }

    #[test]
    #[should_panic(expected = "linear_to_srgb8 given NaN")]
    fn nan_is_never_encoded_as_black() {
        linear_to_srgb8(f32::NAN);
    }
}

//! The overlay's text: lines of ASCII laid out on a grid of 8x8 cells, in the
//! block `glsl/present.frag` reads (the grid and the font together).
//!
//! The font is `font8x8`'s public-domain 8x8 bitmap glyphs: a dependency-free
//! crate of constant tables, so the overlay needs no font file, no rasteriser
//! and no texture upload; the fragment shader looks pixels up in 1 KiB of
//! bits. egui would bring layout and widgets the overlay does not need, and a
//! painter of its own to keep in step with the rest of the Vulkan code.

/// Pixels of the darkened border around the text, per unit of scale.
const MARGIN: u32 = 3;

/// The overlay block's fixed head: cols, rows, scale, margin, then the font.
const HEAD_WORDS: usize = 4;
const FONT_WORDS: usize = 256;

/// Lines of text and the scale they are drawn at (each cell 8 * scale pixels).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OverlayText {
    pub lines: Vec<String>,
    pub scale: u32,
}

impl OverlayText {
    /// The scale that keeps `cols` columns of text within a window `width`
    /// wide: 2 on large windows, 1 otherwise.
    pub fn scale_for(width: u32) -> u32 {
        if width >= 1000 {
            2
        } else {
            1
        }
    }

    /// Columns and rows of the grid (the longest line and the line count).
    pub fn grid(&self) -> (u32, u32) {
        let cols = self.lines.iter().map(|l| l.chars().count()).max().unwrap_or(0);
        (cols as u32, self.lines.len() as u32)
    }

    /// The pixels the overlay covers, from the window's top-left corner:
    /// width and height of the darkened box (0 x 0 with no text).
    pub fn rect(&self) -> (u32, u32) {
        let (cols, rows) = self.grid();
        if cols == 0 {
            return (0, 0);
        }
        let m = 2 * MARGIN * self.scale;
        (cols * 8 * self.scale + m, rows * 8 * self.scale + m)
    }

    /// The shader's block: head, font, then one word per cell (ASCII; any
    /// other character shows as '?'), rows top to bottom, short lines padded
    /// with spaces.
    pub fn words(&self) -> Vec<u32> {
        let (cols, rows) = self.grid();
        let mut words = Vec::with_capacity(Self::words_for(cols, rows));
        words.extend([cols, rows, self.scale, MARGIN * self.scale]);
        words.extend(font_words());
        for line in &self.lines {
            let mut n = 0;
            for c in line.chars() {
                words.push(if c.is_ascii() && !c.is_ascii_control() {
                    c as u32
                } else {
                    '?' as u32
                });
                n += 1;
            }
            words.extend(std::iter::repeat_n(' ' as u32, cols as usize - n));
        }
        words
    }

    /// The block's size in words for a grid of `cols` x `rows`.
    pub fn words_for(cols: u32, rows: u32) -> usize {
        HEAD_WORDS + FONT_WORDS + (cols * rows) as usize
    }
}

/// The 128 glyphs, two words each: word 0 holds rows 0-3, word 1 rows 4-7,
/// a byte per row from the low end; bit 0 of a row is its leftmost pixel.
fn font_words() -> impl Iterator<Item = u32> {
    font8x8::legacy::BASIC_LEGACY.iter().flat_map(|g| {
        [
            u32::from_le_bytes([g[0], g[1], g[2], g[3]]),
            u32::from_le_bytes([g[4], g[5], g[6], g[7]]),
        ]
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reads pixel (x, y) of the text as the shader does (true: ink).
    fn ink(words: &[u32], x: u32, y: u32) -> bool {
        let (cols, scale, margin) = (words[0], words[2], words[3]);
        let (qx, qy) = ((x - margin) / scale, (y - margin) / scale);
        let code = words[HEAD_WORDS + FONT_WORDS + ((qy / 8) * cols + qx / 8) as usize] & 127;
        let word = words[HEAD_WORDS + (code * 2 + (qy % 8) / 4) as usize];
        let row = (word >> (8 * ((qy % 8) % 4))) & 255;
        (row >> (qx % 8)) & 1 != 0
    }

    #[test]
    fn the_grid_pads_short_lines_and_replaces_what_is_not_ascii() {
        let t = OverlayText {
            lines: vec!["ab".into(), "x\u{b5}\tz".into()],
            scale: 1,
        };
        assert_eq!(t.grid(), (4, 2));
        let w = t.words();
        assert_eq!(w.len(), OverlayText::words_for(4, 2));
        let cells: String = w[HEAD_WORDS + FONT_WORDS..].iter().map(|&c| c as u8 as char).collect();
        assert_eq!(cells, "ab  x??z");
        assert_eq!(t.rect(), (4 * 8 + 6, 2 * 8 + 6));
    }

    #[test]
    fn glyphs_read_back_as_the_font_draws_them() {
        // 'I' in font8x8 is a vertical bar: its top row is 0x1E (pixels 1-4).
        let t = OverlayText {
            lines: vec!["I".into()],
            scale: 2,
        };
        let w = t.words();
        let top = font8x8::legacy::BASIC_LEGACY['I' as usize][0];
        assert_ne!(top, 0, "the font has ink in the top row of 'I'");
        let m = MARGIN * 2;
        for px in 0..8 {
            for sub in 0..2 {
                assert_eq!(ink(&w, m + px * 2 + sub, m), top >> px & 1 != 0, "pixel {px}");
            }
        }
        // A space has no ink anywhere.
        let blank = OverlayText {
            lines: vec![" ".into()],
            scale: 1,
        };
        let w = blank.words();
        assert!((0..8).all(|x| (0..8).all(|y| !ink(&w, MARGIN + x, MARGIN + y))));
    }

    #[test]
    fn no_text_covers_nothing() {
        let t = OverlayText {
            lines: Vec::new(),
            scale: 1,
        };
        assert_eq!(t.rect(), (0, 0));
        assert_eq!(t.words()[0], 0, "zero columns: the shader draws nothing");
    }
}

//! The glyph atlas: the 128 ASCII glyphs of the public-domain 8×8 bitmap font (`font8x8`)
//! laid out as a 16 × 8 grid of 8 × 8 cells in one single-channel image, uploaded once.
//!
//! A set bit is coverage 255, a clear one 0: the glyphs are drawn at whole-pixel scales with
//! `texelFetch`, so every screen pixel shows exactly one atlas texel and the text is as sharp
//! as the font. Cell 0 (NUL, blank in the font) is filled solid instead: rectangles and graph
//! segments are "glyph 0", so one pipeline draws text and shapes alike.

/// Side of one glyph cell, in texels (and in screen pixels at scale 1).
pub const CELL: u32 = 8;
/// Cells per atlas row.
pub const COLUMNS: u32 = 16;
/// Atlas rows: 128 glyphs / 16.
pub const ROWS: u32 = 8;
pub const WIDTH: u32 = COLUMNS * CELL;
pub const HEIGHT: u32 = ROWS * CELL;

/// The cell that is solid coverage, for filled rectangles.
pub const SOLID: u32 = 0;
/// What a character outside ASCII (or a control character) is drawn as.
pub const REPLACEMENT: char = '?';

/// The atlas cell drawing `c`.
pub fn glyph(c: char) -> u32 {
    match c {
        ' '..='~' => c as u32,
        _ => REPLACEMENT as u32,
    }
}

/// The font's bitmap of cell `index`: eight rows, top first; bit `x` of a row is column `x`
/// from the left (the font's own convention).
pub fn bitmap(index: u32) -> [u8; 8] {
    if index == SOLID {
        [0xFF; 8]
    } else {
        font8x8::legacy::BASIC_LEGACY[index as usize % 128]
    }
}

/// The atlas image, `WIDTH × HEIGHT` bytes of coverage (0 or 255), top row first.
pub fn pixels() -> Vec<u8> {
    let mut pixels = vec![0u8; (WIDTH * HEIGHT) as usize];
    for index in 0..COLUMNS * ROWS {
        let (cx, cy) = ((index % COLUMNS) * CELL, (index / COLUMNS) * CELL);
        for (row, bits) in bitmap(index).into_iter().enumerate() {
            for x in 0..CELL {
                if bits & (1 << x) != 0 {
                    let (px, py) = (cx + x, cy + row as u32);
                    pixels[(py * WIDTH + px) as usize] = 255;
                }
            }
        }
    }
    pixels
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_hold_the_font_glyphs_and_cell_zero_is_solid() {
        let atlas = pixels();
        let at = |x: u32, y: u32| atlas[(y * WIDTH + x) as usize];
        // 'A' is cell 65: column 1, row 4. Its top row in the font is 0x0C (columns 2 and 3).
        let (cx, cy) = ((65 % COLUMNS) * CELL, (65 / COLUMNS) * CELL);
        assert_eq!(font8x8::legacy::BASIC_LEGACY[65][0], 0x0C);
        let top: Vec<u8> = (0..8).map(|x| at(cx + x, cy)).collect();
        assert_eq!(top, [0, 0, 255, 255, 0, 0, 0, 0]);
        assert!((0..8).all(|y| (0..8).all(|x| at(x, y) == 255)));
        // A space is blank.
        let (sx, sy) = ((32 % COLUMNS) * CELL, (32 / COLUMNS) * CELL);
        assert!((0..8).all(|y| (0..8).all(|x| at(sx + x, sy + y) == 0)));
    }

    #[test]
    fn characters_outside_printable_ascii_are_replaced() {
        assert_eq!(glyph('A'), 65);
        assert_eq!(glyph('é'), '?' as u32);
        assert_eq!(glyph('\t'), '?' as u32);
        assert_eq!(glyph('\0'), '?' as u32);
    }
}

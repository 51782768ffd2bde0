//! Turning text and shapes into the HUD's instances: one instance per glyph, per filled
//! rectangle, per graph segment, each a screen-space rectangle showing one atlas cell.
//!
//! The builder's buffers are reserved once for `MAX_INSTANCES`; rebuilding the HUD every
//! frame clears and refills them, so it allocates nothing. Instances past the capacity are
//! dropped (and counted), never grown into.
//!
//! Every panel drawn is also recorded as a rectangle (`rects`): everything the HUD touches
//! lies inside them, which is what the tests compare images against.

use super::atlas::{self, CELL, SOLID};

/// Most instances one HUD frame holds (about 300 KiB of instance buffer per frame in flight).
pub const MAX_INSTANCES: usize = 8192;
/// Most panels (rectangles reported) one HUD frame holds.
pub const MAX_RECTS: usize = 16;

/// One quad: a screen rectangle in pixels (origin top left, y down), the atlas cell it
/// shows stretched over it, and a linear colour whose alpha scales the cell's coverage
/// (`hud.vert`'s inputs).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct HudInstance {
    /// x, y, width, height.
    pub rect: [f32; 4],
    /// Linear RGB and alpha.
    pub color: [f32; 4],
    /// Atlas cell (`atlas::glyph`, or `atlas::SOLID`).
    pub glyph: u32,
}

/// A screen rectangle in whole pixels, origin top left.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Rect {
    pub x: u32,
    pub y: u32,
    pub width: u32,
    pub height: u32,
}

impl Rect {
    pub fn contains(&self, x: u32, y: u32) -> bool {
        x >= self.x && y >= self.y && x < self.x + self.width && y < self.y + self.height
    }
}

/// Linear colours of the HUD.
pub mod colors {
    /// Panels: black at three quarters, so text stays legible over any scene.
    pub const PANEL: [f32; 4] = [0.0, 0.0, 0.0, 0.75];
    pub const TEXT: [f32; 4] = [1.0, 1.0, 1.0, 1.0];
    /// Headings and the key names.
    pub const ACCENT: [f32; 4] = [1.0, 0.75, 0.2, 1.0];
    pub const CPU_LINE: [f32; 4] = [0.2, 0.8, 1.0, 1.0];
    pub const GPU_LINE: [f32; 4] = [1.0, 0.35, 0.2, 1.0];
    pub const GRID: [f32; 4] = [1.0, 1.0, 1.0, 0.25];
}

/// Inner margin of a panel, in pixels at scale 1.
pub const PADDING: u32 = 6;
/// Height of a text line at scale 1: the glyph plus two pixels of leading.
pub const LINE_HEIGHT: u32 = CELL + 2;

/// The HUD of one frame, built up panel by panel.
pub struct HudBuilder {
    instances: Vec<HudInstance>,
    rects: Vec<Rect>,
    dropped: usize,
    /// Glyph magnification, a whole number so glyph texels stay square pixels.
    pub scale: u32,
}

impl Default for HudBuilder {
    fn default() -> Self {
        Self::new(1)
    }
}

impl HudBuilder {
    pub fn new(scale: u32) -> Self {
        Self {
            instances: Vec::with_capacity(MAX_INSTANCES),
            rects: Vec::with_capacity(MAX_RECTS),
            dropped: 0,
            scale: scale.max(1),
        }
    }

    /// Starts a new frame's HUD (keeps the buffers).
    pub fn clear(&mut self) {
        self.instances.clear();
        self.rects.clear();
        self.dropped = 0;
    }

    pub fn instances(&self) -> &[HudInstance] {
        &self.instances
    }

    /// The panels drawn, in order.
    pub fn rects(&self) -> &[Rect] {
        &self.rects
    }

    /// Instances that did not fit in `MAX_INSTANCES` and were left out.
    pub fn dropped(&self) -> usize {
        self.dropped
    }

    fn push(&mut self, instance: HudInstance) {
        if self.instances.len() < MAX_INSTANCES {
            self.instances.push(instance);
        } else {
            self.dropped += 1;
        }
    }

    /// A filled rectangle, in pixels (fractional positions are allowed for graph segments).
    pub fn fill(&mut self, x: f32, y: f32, width: f32, height: f32, color: [f32; 4]) {
        self.push(HudInstance {
            rect: [x, y, width, height],
            color,
            glyph: SOLID,
        });
    }

    /// One line of text with its first glyph's top left at (x, y); returns the x after it.
    pub fn text(&mut self, x: u32, y: u32, text: &str, color: [f32; 4]) -> u32 {
        let side = (CELL * self.scale) as f32;
        let mut pen = x;
        for c in text.chars() {
            if c != ' ' {
                self.push(HudInstance {
                    rect: [pen as f32, y as f32, side, side],
                    color,
                    glyph: atlas::glyph(c),
                });
            }
            pen += CELL * self.scale;
        }
        pen
    }

    /// The size of a panel holding `columns × lines` characters, padding included.
    pub fn panel_size(&self, columns: u32, lines: u32) -> (u32, u32) {
        let s = self.scale;
        (
            columns * CELL * s + 2 * PADDING * s,
            lines * LINE_HEIGHT * s + 2 * PADDING * s - 2 * s,
        )
    }

    /// Opens a panel: its background rectangle, recorded in `rects`. Returns the rectangle.
    pub fn panel(&mut self, x: u32, y: u32, width: u32, height: u32) -> Rect {
        let rect = Rect {
            x,
            y,
            width,
            height,
        };
        self.fill(
            x as f32,
            y as f32,
            width as f32,
            height as f32,
            colors::PANEL,
        );
        if self.rects.len() < MAX_RECTS {
            self.rects.push(rect);
        }
        rect
    }

    /// A panel exactly `columns` characters wide holding `text`'s lines (`\n`-separated), its
    /// top left at (x, y); a line longer than `columns` is cut. A line starting with `#` is a
    /// heading (accent colour, the `#` not drawn); in other lines, text up to the first
    /// `|` is accented too (the key of a key–value line, the `|` drawn as a space).
    pub fn text_panel(&mut self, x: u32, y: u32, columns: u32, text: &str) -> Rect {
        let lines = text.lines().count() as u32;
        let (width, height) = self.panel_size(columns, lines);
        let rect = self.panel(x, y, width, height);
        let (inner_x, mut line_y) = (x + PADDING * self.scale, y + PADDING * self.scale);
        for line in text.lines() {
            let line = cut(line, columns as usize);
            if let Some(heading) = line.strip_prefix('#') {
                self.text(inner_x, line_y, heading, colors::ACCENT);
            } else if let Some((key, value)) = line.split_once('|') {
                let after = self.text(inner_x, line_y, key, colors::ACCENT);
                self.text(after + CELL * self.scale, line_y, value, colors::TEXT);
            } else {
                self.text(inner_x, line_y, line, colors::TEXT);
            }
            line_y += LINE_HEIGHT * self.scale;
        }
        rect
    }
}

/// `line` cut to its first `columns` characters.
fn cut(line: &str, columns: usize) -> &str {
    match line.char_indices().nth(columns) {
        Some((end, _)) => &line[..end],
        None => line,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_text_panel_is_sized_by_its_columns_and_lines_and_holds_its_glyphs() {
        let mut hud = HudBuilder::new(2);
        let rect = hud.text_panel(10, 20, 5, "#Hi\nab cdefgh");
        assert_eq!(hud.rects(), [rect]);
        assert_eq!(
            (rect.width, rect.height),
            (5 * 16 + 2 * 12, 2 * 20 + 2 * 12 - 4)
        );
        // Background, "Hi", "ab cd" (cut at five columns; the space has no quad).
        assert_eq!(hud.instances().len(), 1 + 2 + 2 + 2);
        let inside = |i: &HudInstance| {
            let [x, y, w, h] = i.rect;
            x >= rect.x as f32
                && y >= rect.y as f32
                && x + w <= (rect.x + rect.width) as f32
                && y + h <= (rect.y + rect.height) as f32
        };
        assert!(hud.instances().iter().all(inside));
        assert_eq!(hud.instances()[1].glyph, 'H' as u32);
        assert_eq!(hud.instances()[1].rect, [22.0, 32.0, 16.0, 16.0]);
    }

    #[test]
    fn the_builder_never_grows_past_its_capacity() {
        let mut hud = HudBuilder::new(1);
        let capacity = hud.instances.capacity();
        for _ in 0..MAX_INSTANCES + 10 {
            hud.fill(0.0, 0.0, 1.0, 1.0, colors::TEXT);
        }
        assert_eq!(hud.instances().len(), MAX_INSTANCES);
        assert_eq!(hud.dropped(), 10);
        assert_eq!(hud.instances.capacity(), capacity);
    }
}

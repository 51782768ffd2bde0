//! The frame-time graph: the last `HISTORY` frames' CPU record + submit time and GPU pass
//! time, as two lines over a panel whose vertical scale is the smallest of 1-2-5 steps
//! that holds the largest sample shown.
//!
//! The history is two fixed rings; a line is one instance per segment — a one-pixel-wide
//! column from the previous sample's height to this one's — so it reads as a connected line
//! and costs `HISTORY` instances, whatever the values.

use super::layout::{colors, HudBuilder, Rect, LINE_HEIGHT, PADDING};

/// Frames the graph remembers and draws (one pixel column each at scale 1).
pub const HISTORY: usize = 300;
/// Height of the plot area at scale 1, in pixels.
pub const PLOT_HEIGHT: u32 = 60;

/// Full-scale values of the plot (ms) and their labels: 1-2-5 steps.
const SCALES: [(f32, &str); 13] = [
    (0.5, "0.5 ms"),
    (1.0, "1 ms"),
    (2.0, "2 ms"),
    (5.0, "5 ms"),
    (10.0, "10 ms"),
    (20.0, "20 ms"),
    (50.0, "50 ms"),
    (100.0, "100 ms"),
    (200.0, "200 ms"),
    (500.0, "500 ms"),
    (1000.0, "1 s"),
    (2000.0, "2 s"),
    (5000.0, "5 s"),
];

/// The two timing series, newest last.
pub struct FrameGraph {
    cpu_ms: [f32; HISTORY],
    /// NaN where the GPU time is unknown (no timestamps, or not read back yet).
    gpu_ms: [f32; HISTORY],
    /// Index of the next sample to write.
    next: usize,
    len: usize,
}

impl Default for FrameGraph {
    fn default() -> Self {
        Self {
            cpu_ms: [0.0; HISTORY],
            gpu_ms: [f32::NAN; HISTORY],
            next: 0,
            len: 0,
        }
    }
}

impl FrameGraph {
    /// Adds one frame.
    pub fn push(&mut self, cpu_ms: f64, gpu_ms: Option<f64>) {
        self.cpu_ms[self.next] = cpu_ms as f32;
        self.gpu_ms[self.next] = gpu_ms.map_or(f32::NAN, |ms| ms as f32);
        self.next = (self.next + 1) % HISTORY;
        self.len = (self.len + 1).min(HISTORY);
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The `i`-th remembered sample, oldest first.
    fn sample(&self, series: &[f32; HISTORY], i: usize) -> f32 {
        series[(self.next + HISTORY - self.len + i) % HISTORY]
    }

    /// The full-scale value and label for the samples remembered.
    pub fn scale(&self) -> (f32, &'static str) {
        let mut largest = 0.0f32;
        for i in 0..self.len {
            for series in [&self.cpu_ms, &self.gpu_ms] {
                let v = self.sample(series, i);
                if v.is_finite() {
                    largest = largest.max(v);
                }
            }
        }
        SCALES
            .into_iter()
            .find(|&(full, _)| largest <= full)
            .unwrap_or(SCALES[SCALES.len() - 1])
    }

    /// The panel's size at the builder's scale: the plot, and a line of legend above it.
    pub fn panel_size(builder: &HudBuilder) -> (u32, u32) {
        let s = builder.scale;
        (
            HISTORY as u32 * s + 2 * PADDING * s,
            (PLOT_HEIGHT + LINE_HEIGHT) * s + 2 * PADDING * s,
        )
    }

    /// Draws the graph as a panel with its top left at (x, y); returns the panel.
    pub fn draw(&self, builder: &mut HudBuilder, x: u32, y: u32) -> Rect {
        let s = builder.scale;
        let (width, height) = Self::panel_size(builder);
        let rect = builder.panel(x, y, width, height);
        let (left, top) = (x + PADDING * s, y + PADDING * s);
        let (full, label) = self.scale();
        // Legend: "CPU  GPU  <full scale>", each name in its line's colour.
        let after = builder.text(left, top, "CPU", colors::CPU_LINE);
        let after = builder.text(after + 8 * s, top, "GPU", colors::GPU_LINE);
        builder.text(after + 16 * s, top, "top:", colors::TEXT);
        builder.text(after + 16 * s + 40 * s, top, label, colors::TEXT);
        let plot_top = (top + LINE_HEIGHT * s) as f32;
        let plot_height = (PLOT_HEIGHT * s) as f32;
        let plot_width = (HISTORY as u32 * s) as f32;
        // The full-scale and half-scale grid lines.
        builder.fill(left as f32, plot_top, plot_width, s as f32, colors::GRID);
        builder.fill(
            left as f32,
            plot_top + plot_height / 2.0,
            plot_width,
            s as f32,
            colors::GRID,
        );
        let thickness = s as f32;
        let height_of = |ms: f32| {
            let fraction = (ms / full).clamp(0.0, 1.0);
            plot_top + (plot_height - thickness) * (1.0 - fraction)
        };
        // Right-aligned: the newest sample is at the right edge.
        let first_column = (HISTORY - self.len) as f32;
        for (series, color) in [
            (&self.cpu_ms, colors::CPU_LINE),
            (&self.gpu_ms, colors::GPU_LINE),
        ] {
            let mut previous: Option<f32> = None;
            for i in 0..self.len {
                let v = self.sample(series, i);
                if !v.is_finite() {
                    previous = None;
                    continue;
                }
                let y1 = height_of(v);
                let y0 = previous.unwrap_or(y1);
                let column = left as f32 + (first_column + i as f32) * s as f32;
                builder.fill(
                    column,
                    y0.min(y1),
                    s as f32,
                    (y1 - y0).abs() + thickness,
                    color,
                );
                previous = Some(y1);
            }
        }
        rect
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scale_is_the_smallest_step_holding_the_largest_sample() {
        let mut graph = FrameGraph::default();
        assert_eq!(graph.scale().0, 0.5);
        graph.push(3.2, Some(0.7));
        assert_eq!(graph.scale(), (5.0, "5 ms"));
        graph.push(0.1, Some(12.0));
        assert_eq!(graph.scale(), (20.0, "20 ms"));
        // Old samples fall out of the ring.
        for _ in 0..HISTORY {
            graph.push(0.9, None);
        }
        assert_eq!(graph.len(), HISTORY);
        assert_eq!(graph.scale(), (1.0, "1 ms"));
    }

    #[test]
    fn segments_stay_inside_the_panel_and_join_up() {
        let mut graph = FrameGraph::default();
        for i in 0..HISTORY + 17 {
            graph.push((i % 7) as f64, Some(((i * 3) % 11) as f64));
        }
        let mut builder = HudBuilder::new(1);
        let rect = graph.draw(&mut builder, 5, 7);
        let (x0, y0) = (rect.x as f32, rect.y as f32);
        let (x1, y1) = (x0 + rect.width as f32, y0 + rect.height as f32);
        for i in builder.instances() {
            let [x, y, w, h] = i.rect;
            assert!(x >= x0 && y >= y0 && x + w <= x1 && y + h <= y1, "{i:?}");
        }
        // Per series one segment per sample; consecutive segments of a series overlap in y.
        let cpu: Vec<_> = builder
            .instances()
            .iter()
            .filter(|i| i.color == colors::CPU_LINE && i.rect[2] == 1.0)
            .collect();
        assert_eq!(cpu.len(), HISTORY);
        for pair in cpu.windows(2) {
            let (a, b) = (pair[0].rect, pair[1].rect);
            assert_eq!(b[0] - a[0], 1.0);
            assert!(b[1] <= a[1] + a[3] && a[1] <= b[1] + b[3], "{a:?} {b:?}");
        }
    }
}

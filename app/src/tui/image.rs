//! A camera image in terminal cells: each cell is the upper-half block `▀` with the
//! upper pixel as its foreground and the lower as its background, so a cell shows two
//! pixels, and cells (about twice as tall as wide) keep the image's aspect.

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::Color;
use ratatui::widgets::Widget;

use super::messages::CameraImage;

/// The widget.
pub struct CameraView<'a> {
    /// The image.
    pub image: &'a CameraImage,
    /// 24-bit colour, else the 256-colour palette.
    pub truecolor: bool,
}

/// The cells (columns, rows) an image of `width`×`height` pixels takes in `area`, its
/// aspect kept.
#[must_use]
pub fn fit(width: u32, height: u32, area: Rect) -> (u16, u16) {
    if width == 0 || height == 0 {
        return (0, 0);
    }
    let aspect = f64::from(width) / f64::from(height);
    // A cell is one pixel wide and two tall.
    let rows = f64::from(area.height).min(f64::from(area.width) / aspect / 2.0).floor();
    let cols = (rows * 2.0 * aspect).round().min(f64::from(area.width));
    (cols as u16, rows as u16)
}

impl Widget for CameraView<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let (cols, rows) = fit(self.image.width, self.image.height, area);
        if cols == 0 || rows == 0 {
            return;
        }
        let x0 = area.x + (area.width - cols) / 2;
        for row in 0..rows {
            for col in 0..cols {
                let top = self.mean(col, 2 * row, cols, 2 * rows);
                let bottom = self.mean(col, 2 * row + 1, cols, 2 * rows);
                if let Some(cell) = buf.cell_mut((x0 + col, area.y + row)) {
                    cell.set_symbol("▀").set_fg(self.color(top)).set_bg(self.color(bottom));
                }
            }
        }
    }
}

impl CameraView<'_> {
    /// The mean colour of the pixels under virtual pixel (`x`, `y`) of a `w`×`h` grid.
    fn mean(&self, x: u16, y: u16, w: u16, h: u16) -> [u8; 3] {
        let (iw, ih) = (self.image.width as usize, self.image.height as usize);
        let span = |v: u16, n: u16, size: usize| {
            let a = usize::from(v) * size / usize::from(n);
            let b = (usize::from(v + 1) * size / usize::from(n)).max(a + 1).min(size);
            a..b
        };
        let (xs, ys) = (span(x, w, iw), span(y, h, ih));
        let mut sum = [0u32; 3];
        let mut count = 0u32;
        for py in ys {
            for px in xs.clone() {
                let k = 3 * (py * iw + px);
                if let Some(p) = self.image.rgb.get(k..k + 3) {
                    for c in 0..3 {
                        sum[c] += u32::from(p[c]);
                    }
                    count += 1;
                }
            }
        }
        sum.map(|s| (s / count.max(1)) as u8)
    }

    fn color(&self, [r, g, b]: [u8; 3]) -> Color {
        if self.truecolor {
            Color::Rgb(r, g, b)
        } else {
            // The 6×6×6 cube of the 256-colour palette.
            let level = |v: u8| (u16::from(v) * 5 + 127) / 255;
            Color::Indexed((16 + 36 * level(r) + 6 * level(g) + level(b)) as u8)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn images_keep_their_aspect_in_cells() {
        // 4:3 in 40×30 cells: 20 rows of two pixels, 53 columns would not fit, so 40×15.
        assert_eq!(fit(320, 240, Rect::new(0, 0, 40, 30)), (40, 15));
        assert_eq!(fit(320, 240, Rect::new(0, 0, 100, 12)), (32, 12));
        assert_eq!(fit(0, 240, Rect::new(0, 0, 10, 10)), (0, 0));
    }

    #[test]
    fn cells_show_the_upper_and_lower_pixels_colours() {
        // 2×2 pixels: red over blue on the left, green over white on the right.
        let rgb = vec![255, 0, 0, 0, 255, 0, 0, 0, 255, 255, 255, 255];
        let image = CameraImage { width: 2, height: 2, rgb };
        let area = Rect::new(0, 0, 2, 1);
        let mut buf = Buffer::empty(area);
        CameraView { image: &image, truecolor: true }.render(area, &mut buf);
        let left = &buf[(0, 0)];
        assert_eq!((left.symbol(), left.fg, left.bg), ("▀", Color::Rgb(255, 0, 0), Color::Rgb(0, 0, 255)));
        assert_eq!((buf[(1, 0)].fg, buf[(1, 0)].bg), (Color::Rgb(0, 255, 0), Color::Rgb(255, 255, 255)));
        let mut buf = Buffer::empty(area);
        CameraView { image: &image, truecolor: false }.render(area, &mut buf);
        assert_eq!((buf[(0, 0)].fg, buf[(0, 0)].bg), (Color::Indexed(196), Color::Indexed(21)));
    }
}

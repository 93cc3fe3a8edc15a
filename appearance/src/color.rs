//! Colour spaces and background removal by colour.

use serde::{Deserialize, Serialize};

/// Hue in degrees [0, 360), saturation and value in [0, 1] of an 8-bit RGB colour.
#[must_use]
pub fn hsv(rgb: [u8; 3]) -> [f64; 3] {
    let [r, g, b] = rgb.map(|c| f64::from(c) / 255.0);
    let max = r.max(g).max(b);
    let min = r.min(g).min(b);
    let delta = max - min;
    let hue = if delta <= 0.0 {
        0.0
    } else if r >= g && r >= b {
        60.0 * ((g - b) / delta).rem_euclid(6.0)
    } else if g >= b {
        60.0 * ((b - r) / delta + 2.0)
    } else {
        60.0 * ((r - g) / delta + 4.0)
    };
    [hue, if max > 0.0 { delta / max } else { 0.0 }, max]
}

/// A box in HSV space; hue ranges may wrap through 0 (e.g. 340..20 for red).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HsvRange {
    /// Hue range, degrees; `hue[0] > hue[1]` wraps through 0.
    pub hue: [f64; 2],
    /// Saturation range.
    pub saturation: [f64; 2],
    /// Value range.
    pub value: [f64; 2],
}

impl HsvRange {
    /// Whether a colour falls in the range.
    #[must_use]
    pub fn contains(&self, rgb: [u8; 3]) -> bool {
        let [h, s, v] = hsv(rgb);
        let [h0, h1] = self.hue;
        let hue_ok = if h0 <= h1 { (h0..=h1).contains(&h) } else { h >= h0 || h <= h1 };
        hue_ok && (self.saturation[0]..=self.saturation[1]).contains(&s) && (self.value[0]..=self.value[1]).contains(&v)
    }
}

/// The colours of lfd's simulated table top (green, lit and in shade).
#[must_use]
pub fn table_green() -> HsvRange {
    HsvRange { hue: [110.0, 170.0], saturation: [0.3, 1.0], value: [0.1, 0.75] }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hsv_of_primaries_and_greys() {
        let close = |a: [f64; 3], b: [f64; 3]| a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-12);
        assert!(close(hsv([255, 0, 0]), [0.0, 1.0, 1.0]));
        assert!(close(hsv([0, 255, 0]), [120.0, 1.0, 1.0]));
        assert!(close(hsv([0, 0, 255]), [240.0, 1.0, 1.0]));
        assert!(close(hsv([0, 0, 0]), [0.0, 0.0, 0.0]));
        let [_, s, v] = hsv([128, 128, 128]);
        assert!(s.abs() < 1e-12 && (v - 128.0 / 255.0).abs() < 1e-12);
    }

    #[test]
    fn ranges_wrap_through_red() {
        let red = HsvRange { hue: [340.0, 20.0], saturation: [0.5, 1.0], value: [0.2, 1.0] };
        assert!(red.contains([255, 10, 30]) && red.contains([255, 40, 0]));
        assert!(!red.contains([0, 255, 0]) && !red.contains([255, 200, 200]));
        // The simulated table is removed; the rope and towel are not.
        let table = table_green();
        assert!(table.contains([51, 107, 71]) && table.contains([30, 60, 40]));
        assert!(!table.contains([237, 209, 140]) && !table.contains([217, 224, 242]));
    }
}

//! From the camera's cloud to the points registration works on: background removal by
//! colour, an optional workspace crop, and a voxel grid (paper section IV, as in
//! rapprentice: HSV filter, then 2.5 cm voxels).

use std::collections::HashMap;

use serde::{Deserialize, Serialize};

use crate::color::{HsvRange, table_green};
use crate::error::AppearanceError;

/// An axis-aligned box in the world frame, metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Crop {
    /// Lowest corner.
    pub min: [f64; 3],
    /// Highest corner.
    pub max: [f64; 3],
}

impl Crop {
    /// The working volume above a table top spanning `x_m` × `y_m` at height `top_z_m`:
    /// from 1 cm below the top (depth noise) to 12 cm above it (what lies on the table,
    /// not the arms above it).
    #[must_use]
    pub fn above_table(x_m: [f64; 2], y_m: [f64; 2], top_z_m: f64) -> Self {
        Self { min: [x_m[0], y_m[0], top_z_m - 0.01], max: [x_m[1], y_m[1], top_z_m + 0.12] }
    }

    fn contains(&self, p: &[f64; 3]) -> bool {
        (0..3).all(|k| p[k] >= self.min[k] && p[k] <= self.max[k])
    }
}

/// Preprocessing settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Preprocess {
    /// Colours removed as background.
    pub background: Vec<HsvRange>,
    /// Points outside this box are dropped, when set.
    pub crop: Option<Crop>,
    /// Voxel edge, metres.
    pub voxel_size_m: f64,
}

impl Default for Preprocess {
    /// The simulated table's green removed, no crop, 2.5 cm voxels.
    fn default() -> Self {
        Self { background: vec![table_green()], crop: None, voxel_size_m: 0.025 }
    }
}

/// A coloured cloud with the pixel of each point.
#[derive(Debug, Clone, Copy)]
pub struct PixelPoints<'a> {
    /// Positions, world frame.
    pub positions: &'a [[f64; 3]],
    /// Colours.
    pub rgb: &'a [[u8; 3]],
    /// Pixel (u, v) of each point.
    pub pixels: &'a [[u32; 2]],
}

/// The downsampled cloud: one point per occupied voxel.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Downsampled {
    /// Mean position of the voxel's points.
    pub points: Vec<[f64; 3]>,
    /// Mean colour.
    pub rgb: Vec<[u8; 3]>,
    /// Pixel of the representative point (the one nearest the mean).
    pub pixels: Vec<[u32; 2]>,
    /// Index of the representative point in the input, to carry any per-point field
    /// (ground truth) over.
    pub representative: Vec<usize>,
}

impl Preprocess {
    /// Removes the background, crops, and downsamples `cloud` seen in a `width`×`height`
    /// image. Voxels come out in a fixed order (by grid coordinate), so equal input gives
    /// equal output.
    ///
    /// # Errors
    /// [`AppearanceError::Length`] when the arrays differ in length,
    /// [`AppearanceError::PixelOutside`] for a pixel outside the image,
    /// [`AppearanceError::Parameter`] for a voxel size that is not positive and finite.
    pub fn run(&self, cloud: PixelPoints<'_>, width: u32, height: u32) -> Result<Downsampled, AppearanceError> {
        let n = cloud.positions.len();
        for (what, got) in [("rgb", cloud.rgb.len()), ("pixels", cloud.pixels.len())] {
            if got != n {
                return Err(AppearanceError::Length { what, expected: n, got });
            }
        }
        if !(self.voxel_size_m.is_finite() && self.voxel_size_m > 0.0) {
            return Err(AppearanceError::Parameter {
                what: "voxel_size_m",
                message: format!("{}: a positive size expected", self.voxel_size_m),
            });
        }
        if let Some((index, &[u, v])) = cloud.pixels.iter().enumerate().find(|(_, p)| p[0] >= width || p[1] >= height) {
            return Err(AppearanceError::PixelOutside { index, u, v, width, height });
        }
        let keep = |i: usize| {
            let p = &cloud.positions[i];
            p.iter().all(|c| c.is_finite())
                && self.crop.is_none_or(|c| c.contains(p))
                && !self.background.iter().any(|r| r.contains(cloud.rgb[i]))
        };
        let mut voxels: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
        for i in (0..n).filter(|&i| keep(i)) {
            let key = cloud.positions[i].map(|c| (c / self.voxel_size_m).floor() as i64);
            voxels.entry(key).or_default().push(i);
        }
        let mut keys: Vec<[i64; 3]> = voxels.keys().copied().collect();
        keys.sort_unstable();
        let mut out = Downsampled::default();
        for key in keys {
            let members = &voxels[&key];
            let count = members.len() as f64;
            let mean = members
                .iter()
                .fold([0.0; 3], |acc, &i| std::array::from_fn(|k| acc[k] + cloud.positions[i][k] / count));
            let colour = members
                .iter()
                .fold([0.0; 3], |acc, &i| std::array::from_fn(|k| acc[k] + f64::from(cloud.rgb[i][k]) / count));
            let distance = |i: usize| (0..3).map(|k| (cloud.positions[i][k] - mean[k]).powi(2)).sum::<f64>();
            let representative =
                members.iter().copied().min_by(|&a, &b| distance(a).total_cmp(&distance(b))).unwrap_or(members[0]);
            out.points.push(mean);
            out.rgb.push(colour.map(|c| c.round().clamp(0.0, 255.0) as u8));
            out.pixels.push(cloud.pixels[representative]);
            out.representative.push(representative);
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_is_removed_and_voxels_average_their_points() {
        // A 10 cm square of table (green) with a 5 cm strip of rope (beige) on it, 5 mm apart.
        let mut positions = Vec::new();
        let mut rgb = Vec::new();
        let mut pixels = Vec::new();
        for i in 0..20 {
            for j in 0..20 {
                let on_rope = (8..18).contains(&j) && i < 10;
                positions.push([0.5 + 0.005 * f64::from(i), 0.005 * f64::from(j), if on_rope { 0.707 } else { 0.7 }]);
                rgb.push(if on_rope { [237, 209, 140] } else { [51, 107, 71] });
                pixels.push([i, j]);
            }
        }
        let cloud = PixelPoints { positions: &positions, rgb: &rgb, pixels: &pixels };
        let out = Preprocess::default().run(cloud, 20, 20).unwrap();
        // The rope covers x 0.500-0.545, y 0.040-0.085: voxels x {20, 21}, y {1, 2, 3}.
        assert_eq!(out.points.len(), 6, "{:?}", out.points);
        assert!(out.rgb.iter().all(|c| *c == [237, 209, 140]));
        for (p, &r) in out.points.iter().zip(&out.representative) {
            let q = positions[r];
            assert!((0..3).all(|k| (p[k] - q[k]).abs() < 0.025), "representative inside its voxel");
            assert_eq!(rgb[r], [237, 209, 140]);
        }
        let cropped =
            Preprocess { crop: Some(Crop { min: [0.0, 0.0, 0.0], max: [0.52, 1.0, 1.0] }), ..Preprocess::default() };
        assert!(cropped.run(cloud, 20, 20).unwrap().points.iter().all(|p| p[0] <= 0.52));
    }

    #[test]
    fn bad_input_is_reported() {
        let positions = [[0.0; 3]; 2];
        let rgb = [[0; 3]; 2];
        let pixels = [[0, 0], [30, 0]];
        let err = Preprocess::default()
            .run(PixelPoints { positions: &positions, rgb: &rgb, pixels: &pixels }, 20, 20)
            .unwrap_err();
        assert!(matches!(err, AppearanceError::PixelOutside { index: 1, u: 30, .. }), "{err}");
        let err = Preprocess::default()
            .run(PixelPoints { positions: &positions, rgb: &rgb[..1], pixels: &pixels }, 40, 40)
            .unwrap_err();
        assert!(matches!(err, AppearanceError::Length { what: "rgb", .. }), "{err}");
        let zero = Preprocess { voxel_size_m: 0.0, ..Preprocess::default() };
        assert!(zero.run(PixelPoints { positions: &positions, rgb: &rgb, pixels: &pixels }, 40, 40).is_err());
    }
}

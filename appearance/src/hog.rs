//! Histograms of oriented gradients (Dalal and Triggs 2005) of a 64x64 RGB patch: the
//! hand-engineered descriptor of the paper's Table I baseline, which trains a linear SVM
//! on HOG (and DAISY) features of the same patches as the CNN.
//!
//! Per pixel, the centred gradient of the colour channel where it is strongest; its
//! unsigned orientation (0-180°) votes with its magnitude into 9 bins, split linearly
//! between the two nearest bin centres. Cells are 8x8 pixels (8x8 cells a patch);
//! blocks are 2x2 cells at a stride of one cell (7x7 blocks), each block's 36 values
//! L2-Hys normalised (L2, clipped at 0.2, L2 again): 1,764 features.

use std::f32::consts::PI;

use crate::patch::PATCH;

/// Pixels on a cell's side.
pub const CELL: usize = 8;
/// Orientation bins over 0-180°.
pub const BINS: usize = 9;
/// Cells on a patch's side.
const CELLS: usize = PATCH / CELL;
/// Blocks on a patch's side (2x2 cells at a stride of one cell).
const BLOCKS: usize = CELLS - 1;
/// Values of one block.
const BLOCK_LEN: usize = 4 * BINS;
/// Features of a patch.
pub const HOG_LEN: usize = BLOCKS * BLOCKS * BLOCK_LEN;
/// Where L2-Hys clips a normalised block.
const CLIP: f32 = 0.2;

/// The HOG features of one 64x64 patch (row-major RGB bytes, `PATCH * PATCH * 3`).
///
/// # Panics
/// When `patch` is not one patch's bytes.
#[must_use]
pub fn hog(patch: &[u8]) -> Vec<f32> {
    assert_eq!(patch.len(), PATCH * PATCH * 3, "one 64x64 RGB patch");
    let cells = cell_histograms(patch);
    let mut out = Vec::with_capacity(HOG_LEN);
    for by in 0..BLOCKS {
        for bx in 0..BLOCKS {
            let start = out.len();
            for (cy, cx) in [(by, bx), (by, bx + 1), (by + 1, bx), (by + 1, bx + 1)] {
                out.extend_from_slice(&cells[(cy * CELLS + cx) * BINS..][..BINS]);
            }
            l2_hys(&mut out[start..]);
        }
    }
    out
}

/// The HOG features of `count` patches, row-major `count x HOG_LEN`.
///
/// # Panics
/// When `patches` is not `count` patches.
#[must_use]
pub fn hog_all(patches: &[u8], count: usize) -> Vec<f32> {
    use rayon::prelude::*;
    let per = PATCH * PATCH * 3;
    assert_eq!(patches.len(), count * per, "{count} patches");
    patches.par_chunks_exact(per).flat_map_iter(hog).collect()
}

/// Each cell's orientation histogram, row-major `CELLS x CELLS x BINS`.
fn cell_histograms(patch: &[u8]) -> Vec<f32> {
    let at = |x: usize, y: usize, c: usize| f32::from(patch[(y * PATCH + x) * 3 + c]);
    let mut cells = vec![0.0f32; CELLS * CELLS * BINS];
    let bin_width = PI / BINS as f32;
    for y in 0..PATCH {
        let (up, down) = (y.saturating_sub(1), (y + 1).min(PATCH - 1));
        for x in 0..PATCH {
            let (left, right) = (x.saturating_sub(1), (x + 1).min(PATCH - 1));
            let (mut gx, mut gy, mut strongest) = (0.0f32, 0.0f32, -1.0f32);
            for c in 0..3 {
                let (dx, dy) = (at(right, y, c) - at(left, y, c), at(x, down, c) - at(x, up, c));
                let m = dx * dx + dy * dy;
                if m > strongest {
                    (gx, gy, strongest) = (dx, dy, m);
                }
            }
            let magnitude = strongest.sqrt();
            if magnitude == 0.0 {
                continue;
            }
            // Unsigned orientation in [0, pi), then its place between bin centres, shifted
            // by a whole turn of bins so that it is positive: the bins wrap around at 0
            // and 180°.
            let theta = gy.atan2(gx).rem_euclid(PI);
            let place = theta / bin_width - 0.5 + BINS as f32;
            let lower = place.floor();
            let share = place - lower;
            // `lower` lies in [BINS - 1, 2 BINS - 1]: positive and small.
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            let lower = lower as usize % BINS;
            let cell = &mut cells[((y / CELL) * CELLS + x / CELL) * BINS..][..BINS];
            cell[lower] += magnitude * (1.0 - share);
            cell[(lower + 1) % BINS] += magnitude * share;
        }
    }
    cells
}

/// L2-Hys: normalise to unit length, clip each value at [`CLIP`], normalise again.
fn l2_hys(block: &mut [f32]) {
    let normalise = |v: &mut [f32]| {
        let norm = (v.iter().map(|x| x * x).sum::<f32>() + 1e-6).sqrt();
        for x in v.iter_mut() {
            *x /= norm;
        }
    };
    normalise(block);
    for x in block.iter_mut() {
        *x = x.min(CLIP);
    }
    normalise(block);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn patch(colour: impl Fn(usize, usize) -> [u8; 3]) -> Vec<u8> {
        (0..PATCH * PATCH).flat_map(|i| colour(i % PATCH, i / PATCH)).collect()
    }

    /// The summed histogram of every block.
    fn orientation_totals(features: &[f32]) -> [f32; BINS] {
        let mut totals = [0.0; BINS];
        for (i, v) in features.iter().enumerate() {
            totals[i % BINS] += v;
        }
        totals
    }

    #[test]
    fn a_flat_patch_has_no_gradient_and_the_length_is_1764() {
        let features = hog(&patch(|_, _| [90, 140, 30]));
        assert_eq!(features.len(), 1764);
        assert!(features.iter().all(|&v| v == 0.0));
    }

    #[test]
    fn edges_vote_for_their_gradient_orientation() {
        // A vertical edge: the gradient points along x, orientation 0° (bins 0 and 8
        // share it, their centres 10° either side).
        let vertical = hog(&patch(|x, _| if x < 30 { [0, 0, 0] } else { [200, 10, 10] }));
        let t = orientation_totals(&vertical);
        assert!(t[0] > 0.0 && (t[0] - t[8]).abs() < 1e-4 && t[1..8].iter().all(|&v| v == 0.0), "{t:?}");
        // A horizontal edge: orientation 90°, the centre of bin 4.
        let horizontal = hog(&patch(|_, y| if y < 30 { [0, 0, 0] } else { [10, 10, 200] }));
        let t = orientation_totals(&horizontal);
        let best = (0..BINS).max_by(|&a, &b| t[a].total_cmp(&t[b]));
        assert_eq!(best, Some(4), "{t:?}");
        // A diagonal one lies between: 45° (or 135°), bins 1-2 or 6-7.
        let diagonal = hog(&patch(|x, y| if x + y < 64 { [0, 0, 0] } else { [255, 255, 255] }));
        let t = orientation_totals(&diagonal);
        let best = (0..BINS).max_by(|&a, &b| t[a].total_cmp(&t[b])).unwrap_or(0);
        assert!([1, 2, 6, 7].contains(&best), "{t:?}");
    }

    #[test]
    fn blocks_are_l2_hys_normalised_and_contrast_does_not_matter() {
        let dim = hog(&patch(|x, y| if (x / 5 + y / 7) % 2 == 0 { [40, 40, 40] } else { [60, 60, 60] }));
        let bright = hog(&patch(|x, y| if (x / 5 + y / 7) % 2 == 0 { [40, 40, 40] } else { [240, 240, 240] }));
        for block in dim.chunks_exact(BLOCK_LEN) {
            let norm = block.iter().map(|v| v * v).sum::<f32>().sqrt();
            assert!((norm - 1.0).abs() < 1e-3, "unit blocks: {norm}");
        }
        let largest = dim.iter().zip(&bright).map(|(a, b)| (a - b).abs()).fold(0.0, f32::max);
        assert!(largest < 1e-4, "the same edges at another contrast: {largest}");
        assert_eq!(
            hog_all(&[patch(|_, _| [1, 2, 3]), patch(|x, _| [u8::try_from(x).unwrap_or(0); 3])].concat(), 2).len(),
            2 * HOG_LEN
        );
    }
}

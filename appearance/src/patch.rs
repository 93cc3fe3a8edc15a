//! Image patches around points: the CNN's input (paper section IV: 64×64 RGB).

use crate::error::AppearanceError;

/// Patch side, pixels.
pub const PATCH: usize = 64;

/// An RGB image, row-major from the top-left, 3 bytes per pixel.
#[derive(Debug, Clone, Copy)]
pub struct Image<'a> {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Pixels.
    pub rgb: &'a [u8],
}

impl<'a> Image<'a> {
    /// An image over `rgb`.
    ///
    /// # Errors
    /// [`AppearanceError::Parameter`] for a zero width or height,
    /// [`AppearanceError::Length`] when `rgb` is not `3 × width × height` bytes.
    pub fn new(width: u32, height: u32, rgb: &'a [u8]) -> Result<Self, AppearanceError> {
        if width == 0 || height == 0 {
            return Err(AppearanceError::Parameter {
                what: "image size",
                message: format!("{width}x{height}: a width and height of at least 1 pixel expected"),
            });
        }
        let expected = 3 * width as usize * height as usize;
        if rgb.len() != expected {
            return Err(AppearanceError::Length { what: "image bytes", expected, got: rgb.len() });
        }
        Ok(Self { width, height, rgb })
    }
}

/// The 64×64 patches (row-major, RGB, 12,288 bytes each) centred on each pixel: pixel
/// (u, v) lands at (32, 32) of its patch; beyond the image border the nearest edge pixel
/// is repeated.
///
/// # Errors
/// [`AppearanceError::PixelOutside`] for a pixel outside the image.
pub fn patches(image: &Image<'_>, pixels: &[[u32; 2]]) -> Result<Vec<u8>, AppearanceError> {
    let (w, h) = (image.width as usize, image.height as usize);
    let half = PATCH / 2;
    let mut out = Vec::with_capacity(pixels.len() * PATCH * PATCH * 3);
    for (index, &[u, v]) in pixels.iter().enumerate() {
        if u >= image.width || v >= image.height {
            return Err(AppearanceError::PixelOutside { index, u, v, width: image.width, height: image.height });
        }
        let (u, v) = (u as usize, v as usize);
        for dy in 0..PATCH {
            let y = (v + dy).saturating_sub(half).min(h - 1);
            let row = &image.rgb[3 * y * w..3 * (y + 1) * w];
            for dx in 0..PATCH {
                let x = (u + dx).saturating_sub(half).min(w - 1);
                out.extend_from_slice(&row[3 * x..3 * x + 3]);
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn patches_are_centred_and_clamped_at_borders() {
        // Pixel (x, y) has colour (x, y, 7).
        let (w, h) = (80u32, 70u32);
        let rgb: Vec<u8> = (0..h).flat_map(|y| (0..w).flat_map(move |x| [x as u8, y as u8, 7])).collect();
        let image = Image::new(w, h, &rgb).unwrap();
        let out = patches(&image, &[[40, 35], [0, 0], [79, 69]]).unwrap();
        assert_eq!(out.len(), 3 * PATCH * PATCH * 3);
        let at = |p: usize, x: usize, y: usize| &out[p * PATCH * PATCH * 3 + 3 * (y * PATCH + x)..][..3];
        assert_eq!(at(0, 32, 32), [40, 35, 7]);
        assert_eq!(at(0, 0, 0), [8, 3, 7]);
        assert_eq!(at(1, 0, 0), [0, 0, 7], "clamped to the top-left pixel");
        assert_eq!(at(1, 40, 33), [8, 1, 7]);
        assert_eq!(at(2, 63, 63), [79, 69, 7], "clamped to the bottom-right pixel");
        assert!(matches!(patches(&image, &[[80, 0]]), Err(AppearanceError::PixelOutside { u: 80, .. })));
        assert!(Image::new(4, 4, &rgb[..10]).is_err());
    }

    #[test]
    fn an_image_without_pixels_is_refused_by_its_size() {
        for (w, h) in [(0, 480), (640, 0), (0, 0)] {
            let err = Image::new(w, h, &[]).unwrap_err();
            assert!(matches!(err, AppearanceError::Parameter { what: "image size", .. }), "{err}");
            let message = err.to_string();
            assert!(message.contains(&format!("{w}x{h}")) && message.contains("at least 1 pixel"), "{message}");
        }
    }
}

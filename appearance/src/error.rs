//! The one error type of the appearance crate.

use thiserror::Error;

/// What can go wrong turning an image and a cloud into labelled points.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum AppearanceError {
    /// Two arrays that must match in length do not.
    #[error("{what}: {got} entries, {expected} expected")]
    Length {
        /// Which array.
        what: &'static str,
        /// Entries expected.
        expected: usize,
        /// Entries given.
        got: usize,
    },
    /// A point's pixel lies outside the image.
    #[error("point {index}: pixel ({u}, {v}) is outside the {width}x{height} image")]
    PixelOutside {
        /// The point.
        index: usize,
        /// Its pixel column.
        u: u32,
        /// Its pixel row.
        v: u32,
        /// Image width.
        width: u32,
        /// Image height.
        height: u32,
    },
    /// A model file is missing, damaged, or not a model of this kind.
    #[error("model {path}: {message}")]
    Model {
        /// The weights file.
        path: std::path::PathBuf,
        /// What is wrong.
        message: String,
    },
    /// libtorch failed while running a model.
    #[error("inference: {message}")]
    Inference {
        /// What failed, and libtorch's reason.
        message: String,
    },
    /// A parameter is out of its range.
    #[error("{what}: {message}")]
    Parameter {
        /// The parameter.
        what: &'static str,
        /// What was expected.
        message: String,
    },
}

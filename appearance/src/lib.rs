//! Appearance (paper section IV): from a camera image and its cloud to downsampled points,
//! the 64×64 image patch around each, and, for training, each patch's class from the
//! simulation's ground truth.

pub mod cnn;
pub mod color;
pub mod dataset;
pub mod error;
pub mod hog;
pub mod labels;
pub mod patch;
pub mod preprocess;
pub mod svm;

pub use error::AppearanceError;
pub use labels::RopeClass;
pub use patch::{Image, PATCH, patches};
pub use preprocess::{Crop, Downsampled, PixelPoints, Preprocess};

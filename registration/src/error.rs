//! The one error type of the registration crate.

use thiserror::Error;

/// What can go wrong when fitting, registering or warping.
///
/// Every variant carries the numbers a user needs to see what was wrong with the input.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum RegistrationError {
    /// A point set has fewer points than the operation needs.
    #[error("{what} has {got} points; {needed} or more are needed")]
    TooFewPoints {
        /// Which point set ("source", "target", ...).
        what: &'static str,
        /// Points given.
        got: usize,
        /// Points needed.
        needed: usize,
    },
    /// Two arrays that must have one entry per point differ in length.
    #[error("{what}: expected {expected} entries (one per point), got {got}")]
    LengthMismatch {
        /// Which array.
        what: &'static str,
        /// Entries expected.
        expected: usize,
        /// Entries given.
        got: usize,
    },
    /// A coordinate, weight or parameter is NaN or infinite.
    #[error("{what} {index} is not finite")]
    NotFinite {
        /// Which array or parameter.
        what: &'static str,
        /// Index of the offending entry.
        index: usize,
    },
    /// Two points coincide (or nearly), which makes the TPS kernel matrix singular.
    #[error("{what} points {first} and {second} coincide (distance {distance:.3e})")]
    DuplicatePoints {
        /// Which point set.
        what: &'static str,
        /// Index of the first point.
        first: usize,
        /// Index of the second point.
        second: usize,
        /// Their distance, in the units of the points given.
        distance: f64,
    },
    /// The fit is not determined by the data: the points span `rank` of the 4 affine
    /// dimensions and the linear part is not regularised along the missing ones.
    #[error(
        "the fit is undetermined: the points span {rank} of the {needed} affine dimensions \
         (coplanar or collinear points) and the linear part is not regularised \
         along the missing directions; use a positive rotation penalty"
    )]
    Undetermined {
        /// Affine rank of the points (1 + dimension of their affine hull).
        rank: usize,
        /// Rank needed without regularisation of the linear part.
        needed: usize,
    },
    /// A parameter is outside its valid range.
    #[error("parameter {name} = {value} is invalid: {expected}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// Value given.
        value: f64,
        /// What was expected.
        expected: &'static str,
    },
    /// Class-probability arrays of source and target have different class counts.
    #[error("source points carry {source_classes} class probabilities, target points {target_classes}")]
    ClassCountMismatch {
        /// Classes per source point.
        source_classes: usize,
        /// Classes per target point.
        target_classes: usize,
    },
    /// Registering one source of a ranking failed.
    #[error("source {index}: {error}")]
    InSource {
        /// Index of the source.
        index: usize,
        /// What went wrong with it.
        error: Box<RegistrationError>,
    },
    /// A row-major probability array does not split into one row of `classes` values per
    /// point, or has no classes.
    #[error("{what} probabilities: {}", probability_rows(*classes, *got))]
    ProbabilityRows {
        /// Which point set.
        what: &'static str,
        /// Classes per point.
        classes: usize,
        /// Values given.
        got: usize,
    },
    /// A probability vector is negative somewhere or sums to zero.
    #[error("{what} probabilities of point {index} are invalid: {reason}")]
    InvalidProbabilities {
        /// Which point set.
        what: &'static str,
        /// Index of the point.
        index: usize,
        /// What is wrong.
        reason: &'static str,
    },
}

/// What [`RegistrationError::ProbabilityRows`] expected of `got` values in rows of
/// `classes`.
fn probability_rows(classes: usize, got: usize) -> String {
    if classes == 0 {
        "0 classes; at least 1 expected".into()
    } else {
        format!("{got} values; a multiple of {classes} values expected (one row of {classes} per point)")
    }
}

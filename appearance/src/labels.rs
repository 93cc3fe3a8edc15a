//! Patch labels from simulation ground truth instead of by hand (paper section IV's
//! classes for the rope).

use serde::{Deserialize, Serialize};

/// The rope's classes, in the order of the CNN's outputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RopeClass {
    /// Within [`ENDPOINT_M`] of either end of the rope.
    Endpoint = 0,
    /// Within [`CROSSING_M`] of where the rope crosses itself.
    Crossing = 1,
    /// Anywhere else on the rope.
    Regular = 2,
    /// Not on the rope.
    Background = 3,
}

impl RopeClass {
    /// All classes, by index.
    pub const ALL: [RopeClass; 4] =
        [RopeClass::Endpoint, RopeClass::Crossing, RopeClass::Regular, RopeClass::Background];

    /// Its name.
    #[must_use]
    pub fn name(self) -> &'static str {
        ["endpoint", "crossing", "regular", "background"][self as usize]
    }
}

/// Arc length from an end within which a rope point is an endpoint, metres.
pub const ENDPOINT_M: f64 = 0.04;
/// Distance on the table from a crossing within which a rope point is a crossing, metres.
pub const CROSSING_M: f64 = 0.03;

/// The class of a point: `arc_length_m` along the rope (`None` off the rope), the rope's
/// length, the point's position, and the crossings' positions on the table (x, y).
#[must_use]
pub fn rope_class(
    arc_length_m: Option<f64>,
    rope_length_m: f64,
    position: [f64; 3],
    crossings_xy: &[[f64; 2]],
) -> RopeClass {
    let Some(s) = arc_length_m else { return RopeClass::Background };
    if s.min(rope_length_m - s) < ENDPOINT_M {
        RopeClass::Endpoint
    } else if crossings_xy.iter().any(|c| (c[0] - position[0]).hypot(c[1] - position[1]) < CROSSING_M) {
        RopeClass::Crossing
    } else {
        RopeClass::Regular
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classes_follow_the_ground_truth() {
        let crossings = [[0.6, 0.0]];
        assert_eq!(rope_class(None, 1.0, [0.6, 0.0, 0.7], &crossings), RopeClass::Background);
        assert_eq!(rope_class(Some(0.01), 1.0, [0.6, 0.0, 0.7], &crossings), RopeClass::Endpoint);
        assert_eq!(rope_class(Some(0.99), 1.0, [0.1, 0.1, 0.7], &crossings), RopeClass::Endpoint);
        assert_eq!(rope_class(Some(0.5), 1.0, [0.61, 0.01, 0.7], &crossings), RopeClass::Crossing);
        assert_eq!(rope_class(Some(0.5), 1.0, [0.7, 0.0, 0.7], &crossings), RopeClass::Regular);
        assert_eq!(RopeClass::ALL.map(|c| c as usize), [0, 1, 2, 3]);
    }
}

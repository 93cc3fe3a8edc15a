//! The rope's classes (paper section IV): endpoint, crossing, regular, background.

use serde::{Deserialize, Serialize};

/// The rope's classes, in the order of the CNN's outputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RopeClass {
    /// Within [`ENDPOINT_M`] of either end of the rope (along it).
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
pub const ENDPOINT_M: f64 = 0.03;
/// Distance on the table from a crossing within which a rope point is a crossing, metres.
pub const CROSSING_M: f64 = 0.025;
/// Width of the band beyond each of those radii where a point is left unlabelled: a
/// voxel there shows a patch of both classes, and training on a coin toss only blurs
/// the boundary.
pub const MARGIN_M: f64 = 0.02;

/// The class of a point, or `None` where it is ambiguous: `arc_length_m` along the rope
/// (`None` off the rope), the rope's length, the point's position, and the crossings'
/// positions on the table (x, y).
#[must_use]
pub fn rope_class(
    arc_length_m: Option<f64>,
    rope_length_m: f64,
    position: [f64; 3],
    crossings_xy: &[[f64; 2]],
) -> Option<RopeClass> {
    let Some(s) = arc_length_m else { return Some(RopeClass::Background) };
    let to_end = s.min(rope_length_m - s);
    let to_crossing =
        crossings_xy.iter().map(|c| (c[0] - position[0]).hypot(c[1] - position[1])).fold(f64::INFINITY, f64::min);
    if to_end < ENDPOINT_M {
        Some(RopeClass::Endpoint)
    } else if to_crossing < CROSSING_M {
        Some(RopeClass::Crossing)
    } else if to_end < ENDPOINT_M + MARGIN_M || to_crossing < CROSSING_M + MARGIN_M {
        None
    } else {
        Some(RopeClass::Regular)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classes_follow_the_ground_truth() {
        let crossings = [[0.6, 0.0]];
        assert_eq!(rope_class(None, 1.0, [0.6, 0.0, 0.7], &crossings), Some(RopeClass::Background));
        assert_eq!(rope_class(Some(0.01), 1.0, [0.6, 0.0, 0.7], &crossings), Some(RopeClass::Endpoint));
        assert_eq!(rope_class(Some(0.99), 1.0, [0.1, 0.1, 0.7], &crossings), Some(RopeClass::Endpoint));
        assert_eq!(rope_class(Some(0.5), 1.0, [0.61, 0.01, 0.7], &crossings), Some(RopeClass::Crossing));
        assert_eq!(rope_class(Some(0.5), 1.0, [0.7, 0.0, 0.7], &crossings), Some(RopeClass::Regular));
        // Just beyond an end's or a crossing's radius: left out.
        assert_eq!(rope_class(Some(0.04), 1.0, [0.1, 0.1, 0.7], &crossings), None);
        assert_eq!(rope_class(Some(0.5), 1.0, [0.63, 0.0, 0.7], &crossings), None);
        assert_eq!(RopeClass::ALL.map(|c| c as usize), [0, 1, 2, 3]);
    }
}

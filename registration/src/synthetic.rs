//! Seeded synthetic scenes with known deformations: rope-like curves and towel-like
//! sheets on a table, and smooth random warps between them. Used by the benchmarks and
//! tests, and by `lfd bench`.

use nalgebra::{Matrix3, Rotation3, Vector3};
use rand::Rng;

use crate::kernel::Point;

/// Height of the simulated table top, metres.
pub const TABLE_Z_M: f64 = 0.75;

/// A rope of `n` points lying on the table: a smooth random planar curve of about
/// `length_m`, with `noise_m` of jitter on every coordinate.
pub fn rope(rng: &mut impl Rng, n: usize, length_m: f64, noise_m: f64) -> Vec<Point> {
    let step = length_m / (n.max(2) - 1) as f64;
    // Heading as a low-frequency random Fourier series along the arc length.
    let waves: Vec<(f64, f64, f64)> = (1..=3)
        .map(|k| {
            (
                rng.random_range(-1.2..1.2) / f64::from(k),
                f64::from(k) * std::f64::consts::PI,
                rng.random_range(0.0..std::f64::consts::TAU),
            )
        })
        .collect();
    let heading0 = rng.random_range(0.0..std::f64::consts::TAU);
    let mut p = [rng.random_range(-0.1..0.1), rng.random_range(-0.1..0.1)];
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let s = i as f64 / (n.max(2) - 1) as f64;
        let heading = heading0 + waves.iter().map(|(a, w, ph)| a * (w * s + ph).sin()).sum::<f64>();
        out.push([p[0] + jitter(rng, noise_m), p[1] + jitter(rng, noise_m), TABLE_Z_M + 0.01 + jitter(rng, noise_m)]);
        p[0] += step * heading.cos();
        p[1] += step * heading.sin();
    }
    out
}

/// A flat sheet of `nx × ny` points spanning `size_m × size_m` on the table.
pub fn sheet(rng: &mut impl Rng, nx: usize, ny: usize, size_m: f64, noise_m: f64) -> Vec<Point> {
    let mut out = Vec::with_capacity(nx * ny);
    for i in 0..nx {
        for j in 0..ny {
            out.push([
                size_m * (i as f64 / (nx.max(2) - 1) as f64 - 0.5) + jitter(rng, noise_m),
                size_m * (j as f64 / (ny.max(2) - 1) as f64 - 0.5) + jitter(rng, noise_m),
                TABLE_Z_M + 0.005 + jitter(rng, noise_m),
            ]);
        }
    }
    out
}

fn jitter(rng: &mut impl Rng, noise: f64) -> f64 {
    if noise > 0.0 { rng.random_range(-noise..noise) } else { 0.0 }
}

/// A smooth random warp: a rotation about the vertical axis and a translation, plus a
/// sum of Gaussian bumps, in the table plane (a rope bending) or lifting out of it (a
/// towel draping; in-plane bumps of a flat sheet would be invisible in its shape).
#[derive(Debug, Clone)]
pub struct SmoothWarp {
    rotation: Matrix3<f64>,
    translation: Vector3<f64>,
    center: Vector3<f64>,
    bumps: Vec<(Vector3<f64>, Vector3<f64>)>,
    width_m: f64,
}

impl SmoothWarp {
    /// A warp that rotates by up to `max_angle` radians, shifts by up to `max_shift_m`
    /// and bends by bumps of amplitude up to `amplitude_m` and width `width_m`, about
    /// the centre of `points`; `lift` makes the bumps vertical.
    pub fn random(
        rng: &mut impl Rng,
        points: &[Point],
        max_angle: f64,
        max_shift_m: f64,
        amplitude_m: f64,
        width_m: f64,
        lift: bool,
    ) -> Self {
        let n = points.len().max(1) as f64;
        let center = points.iter().fold(Vector3::zeros(), |a, p| a + Vector3::from(*p)) / n;
        let angle = rng.random_range(-max_angle..=max_angle);
        let bumps = (0..4)
            .map(|_| {
                let p = points[rng.random_range(0..points.len())];
                let dir = if lift {
                    Vector3::new(0.0, 0.0, rng.random_range(0.2..1.0))
                } else {
                    Vector3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), 0.0)
                };
                (Vector3::from(p), dir * amplitude_m)
            })
            .collect();
        Self {
            rotation: *Rotation3::from_axis_angle(&Vector3::z_axis(), angle).matrix(),
            translation: Vector3::new(
                rng.random_range(-max_shift_m..=max_shift_m),
                rng.random_range(-max_shift_m..=max_shift_m),
                0.0,
            ),
            center,
            bumps,
            width_m,
        }
    }

    /// The warped point.
    #[must_use]
    pub fn apply(&self, p: &Point) -> Point {
        let v = Vector3::from(*p);
        let mut bent = v;
        for (c, d) in &self.bumps {
            bent += d * (-(v - c).norm_squared() / (self.width_m * self.width_m)).exp();
        }
        (self.rotation * (bent - self.center) + self.center + self.translation).into()
    }

    /// Every point warped.
    #[must_use]
    pub fn apply_all(&self, points: &[Point]) -> Vec<Point> {
        points.iter().map(|p| self.apply(p)).collect()
    }
}

/// A source/target pair: a rope of `n` points and a smoothly warped copy resampled so
/// that points do not correspond one to one, plus the true warp.
pub fn rope_pair(rng: &mut impl Rng, n: usize) -> (Vec<Point>, Vec<Point>, SmoothWarp) {
    let curve = rope(rng, n + 1, 1.0, 0.002);
    let source = curve[..n].to_vec();
    let warp = SmoothWarp::random(rng, &source, 0.5, 0.2, 0.05, 0.15, false);
    // The target rope samples the same curve at shifted arc lengths.
    let shifted: Vec<Point> = curve
        .windows(2)
        .map(|w| {
            let t = rng.random_range(0.3..0.7);
            [w[0][0] + t * (w[1][0] - w[0][0]), w[0][1] + t * (w[1][1] - w[0][1]), w[0][2] + t * (w[1][2] - w[0][2])]
        })
        .collect();
    (source, warp.apply_all(&shifted), warp)
}

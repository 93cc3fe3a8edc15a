//! The head camera: pinhole intrinsics, the OpenGL projection a renderer needs, and the
//! depth image turned into a coloured cloud in the world frame.

use nalgebra::{Isometry3, Matrix4, Point3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// Pinhole intrinsics in pixels; pixel (0, 0) is the centre of the top-left pixel, as in
/// ROS `CameraInfo`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Focal length along x, pixels.
    pub fx: f64,
    /// Focal length along y, pixels.
    pub fy: f64,
    /// Principal point, x.
    pub cx: f64,
    /// Principal point, y.
    pub cy: f64,
}

impl Intrinsics {
    /// A Kinect's intrinsics (fx = fy = 525 at 640×480) scaled to `width`×`height`.
    #[must_use]
    pub fn kinect(width: u32, height: u32) -> Self {
        let scale = f64::from(width) / 640.0;
        Self {
            width,
            height,
            fx: 525.0 * scale,
            fy: 525.0 * scale,
            cx: f64::from(width) / 2.0 - 0.5,
            cy: f64::from(height) / 2.0 - 0.5,
        }
    }

    /// The OpenGL projection matrix that renders exactly these intrinsics between the
    /// clip planes (`near_m`, `far_m`); column-major as OpenGL and PyBullet take it.
    #[must_use]
    pub fn gl_projection(&self, near_m: f64, far_m: f64) -> [f32; 16] {
        let (w, h) = (f64::from(self.width), f64::from(self.height));
        let m = Matrix4::new(
            2.0 * self.fx / w,
            0.0,
            1.0 - 2.0 * (self.cx + 0.5) / w,
            0.0,
            0.0,
            2.0 * self.fy / h,
            2.0 * (self.cy + 0.5) / h - 1.0,
            0.0,
            0.0,
            0.0,
            -(far_m + near_m) / (far_m - near_m),
            -2.0 * far_m * near_m / (far_m - near_m),
            0.0,
            0.0,
            -1.0,
            0.0,
        );
        column_major(&m)
    }
}

/// The OpenGL view matrix (column-major) of a camera whose optical frame (z forward,
/// x right, y down) sits at `world_from_camera`.
#[must_use]
pub fn gl_view(world_from_camera: &Isometry3<f64>) -> [f32; 16] {
    // An OpenGL camera looks down -z with y up: half a turn about the optical x axis.
    let optical_from_gl = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
    let world_from_gl = world_from_camera * Isometry3::from_parts(Vector3::zeros().into(), optical_from_gl);
    column_major(&world_from_gl.inverse().to_homogeneous())
}

fn column_major(m: &Matrix4<f64>) -> [f32; 16] {
    std::array::from_fn(|i| m[(i % 4, i / 4)] as f32)
}

/// One rendered frame of the head camera.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraFrame {
    /// Intrinsics.
    pub intrinsics: Intrinsics,
    /// Pose of the optical frame in the world.
    pub world_from_camera: Isometry3<f64>,
    /// RGB, row-major from the top-left pixel, 3 bytes per pixel.
    pub rgb: Vec<u8>,
    /// Depth along the optical axis, metres, row-major; `f32::INFINITY` where nothing
    /// was hit before the far plane.
    pub depth_m: Vec<f32>,
    /// What each pixel sees (simulator body and link), row-major; `None` for nothing.
    pub segmentation: Vec<Option<(i32, i32)>>,
}

/// A coloured cloud in the world frame, each point with the pixel it came from.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PixelCloud {
    /// Points, world frame, metres.
    pub points: Vec<Point3<f64>>,
    /// Colours.
    pub rgb: Vec<[u8; 3]>,
    /// Pixel (u right, v down) of each point.
    pub pixels: Vec<[u32; 2]>,
}

impl CameraFrame {
    /// The cloud of every pixel with a finite depth, back-projected through the
    /// intrinsics into the world frame.
    #[must_use]
    pub fn cloud(&self) -> PixelCloud {
        let k = &self.intrinsics;
        let mut cloud = PixelCloud::default();
        for v in 0..k.height {
            for u in 0..k.width {
                let i = (v * k.width + u) as usize;
                let z = f64::from(self.depth_m[i]);
                if !z.is_finite() {
                    continue;
                }
                let p = Point3::new((f64::from(u) - k.cx) * z / k.fx, (f64::from(v) - k.cy) * z / k.fy, z);
                cloud.points.push(self.world_from_camera * p);
                cloud.rgb.push([self.rgb[3 * i], self.rgb[3 * i + 1], self.rgb[3 * i + 2]]);
                cloud.pixels.push([u, v]);
            }
        }
        cloud
    }

    /// Shades the pixels showing `body` by the surface the depth image shows: Lambertian
    /// light from `towards_light` (world frame) on normals estimated from neighbouring
    /// depths, relative to a surface facing straight up, and a darker line where the
    /// body lies over a farther part of itself (the contact shadow of a cloth's edge or
    /// fold on the cloth beneath). Neighbours are on another layer when their depths
    /// differ by more than 4 mm and more than a slope of 56° would give. The simulator's renderer draws a soft body in one flat
    /// colour, which shows its outline but none of its wrinkles or folds.
    pub fn shade_body(&mut self, body: i32, towards_light: &Vector3<f64>) {
        const AMBIENT: f64 = 0.35;
        const STEP_M: f64 = 0.004;
        // tan(56°): the depth step per pixel footprint of the steepest surface.
        const SLOPE: f64 = 1.5;
        const SHADOW: f64 = 0.7;
        let k = self.intrinsics;
        let (w, h) = (k.width as usize, k.height as usize);
        let is_body = |i: usize| self.segmentation[i].is_some_and(|(b, _)| b == body);
        let point = |i: usize| {
            let z = f64::from(self.depth_m[i]);
            let (u, v) = ((i % w) as f64, (i / w) as f64);
            Vector3::new((u - k.cx) * z / k.fx, (v - k.cy) * z / k.fy, z)
        };
        let light = self.world_from_camera.rotation.inverse() * towards_light.normalize();
        let up = self.world_from_camera.rotation.inverse() * Vector3::z();
        let lambert = |n: &Vector3<f64>| AMBIENT + (1.0 - AMBIENT) * n.dot(&light).max(0.0);
        let flat = lambert(&up);
        let mut shade: Vec<Option<f64>> = vec![None; w * h];
        for v in 1..h.saturating_sub(1) {
            for u in 1..w.saturating_sub(1) {
                let i = v * w + u;
                if !is_body(i) {
                    continue;
                }
                let here = point(i);
                let step = STEP_M.max(SLOPE * here.z / k.fx);
                // The neighbour on each side on the same surface, else the pixel itself.
                let near =
                    |j: usize| (is_body(j) && (f64::from(self.depth_m[j]) - here.z).abs() < step).then(|| point(j));
                let side = |a: usize, b: usize| match (near(a), near(b)) {
                    (Some(p), Some(q)) => Some(q - p),
                    (Some(p), None) => Some(here - p),
                    (None, Some(q)) => Some(q - here),
                    (None, None) => None,
                };
                let (Some(du), Some(dv)) = (side(i - 1, i + 1), side(i - w, i + w)) else { continue };
                let mut n = du.cross(&dv);
                if n.norm() < 1e-12 {
                    continue;
                }
                n.normalize_mut();
                if n.dot(&here) > 0.0 {
                    n = -n;
                }
                let beneath = [i - 1, i + 1, i - w, i + w]
                    .iter()
                    .any(|&j| is_body(j) && f64::from(self.depth_m[j]) - here.z >= step);
                shade[i] = Some(lambert(&n) / flat * if beneath { SHADOW } else { 1.0 });
            }
        }
        for (i, s) in shade.iter().enumerate().filter_map(|(i, s)| s.map(|s| (i, s))) {
            for c in &mut self.rgb[3 * i..3 * i + 3] {
                *c = (f64::from(*c) * s).round().clamp(0.0, 255.0) as u8;
            }
        }
    }
}

/// Metric depth from an OpenGL depth-buffer value in [0, 1] (1 = far plane: nothing hit).
#[must_use]
pub fn linear_depth(buffer: f32, near_m: f64, far_m: f64) -> f32 {
    if buffer >= 1.0 {
        return f32::INFINITY;
    }
    (far_m * near_m / (far_m - (far_m - near_m) * f64::from(buffer))) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    use nalgebra::Translation3;

    /// A camera 1 m above a table at z = 0 looking straight down, and a frame of one body
    /// (7) whose depth `depth(u, v)` gives, coloured 200 grey.
    fn looking_down(depth: impl Fn(f64, f64) -> f32) -> CameraFrame {
        let k = Intrinsics::kinect(320, 240);
        let world_from_camera = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 1.0),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
        );
        let n = (k.width * k.height) as usize;
        let depth_m = (0..n)
            .map(|i| {
                let (u, v) = ((i % k.width as usize) as f64, (i / k.width as usize) as f64);
                depth((u - k.cx) / k.fx, (v - k.cy) / k.fy)
            })
            .collect();
        CameraFrame {
            intrinsics: k,
            world_from_camera,
            rgb: vec![200; 3 * n],
            depth_m,
            segmentation: vec![Some((7, -1)); n],
        }
    }

    fn grey_at(frame: &CameraFrame, u: usize, v: usize) -> u8 {
        frame.rgb[3 * (v * frame.intrinsics.width as usize + u)]
    }

    #[test]
    fn soft_bodies_are_shaded_by_the_surface_the_depth_shows() {
        let light = Vector3::new(0.4, -0.3, 1.0);
        let lambert = |n: Vector3<f64>| 0.35 + 0.65 * n.normalize().dot(&light.normalize()).max(0.0);
        let flat = lambert(Vector3::z());
        // A flat towel keeps the renderer's colour.
        let mut frame = looking_down(|_, _| 1.0);
        frame.shade_body(7, &light);
        assert!(frame.rgb.iter().all(|&c| c == 200));
        // A plane z = -a x (normal (a, 0, 1)): the ray (x, y, 1) from the camera meets it at
        // depth 1 / (1 - a x).
        for a in [0.5, -0.5] {
            let mut frame = looking_down(|x, _| (1.0 / (1.0 - a * x)) as f32);
            frame.shade_body(7, &light);
            let expected = 200.0 * lambert(Vector3::new(a, 0.0, 1.0)) / flat;
            let got = f64::from(grey_at(&frame, 160, 120));
            assert!((got - expected).abs() <= 1.0, "slope {a}: {got} vs {expected}");
        }
        // Another body is left alone.
        let mut frame = looking_down(|x, _| (1.0 / (1.0 - 0.5 * x)) as f32);
        frame.shade_body(8, &light);
        assert!(frame.rgb.iter().all(|&c| c == 200));
        // A layer 1 cm above another (x < 0): its border is darker, the layers either side
        // are not.
        let mut frame = looking_down(|x, _| if x < 0.0 { 1.0 } else { 1.01 });
        frame.shade_body(7, &light);
        let border = (0..320_usize).rev().find(|&u| (u as f64) < frame.intrinsics.cx).unwrap();
        assert_eq!(grey_at(&frame, border, 120), 140);
        assert_eq!(grey_at(&frame, border - 3, 120), 200);
        assert_eq!(grey_at(&frame, border + 3, 120), 200);
    }

    /// A point seen by the camera projects, through the GL view and projection, to the
    /// pixel the intrinsics give it, and back-projects to itself.
    #[test]
    fn gl_matrices_agree_with_the_intrinsics() {
        let k = Intrinsics::kinect(320, 240);
        let world_from_camera = Isometry3::new(Vector3::new(0.1, -0.2, 1.4), Vector3::new(-2.2, 0.1, 0.3));
        let (near, far) = (0.1, 5.0);
        let view = Matrix4::from_column_slice(&gl_view(&world_from_camera).map(f64::from));
        let proj = Matrix4::from_column_slice(&k.gl_projection(near, far).map(f64::from));
        let p_camera = Point3::new(0.13, -0.07, 1.1);
        let p_world = world_from_camera * p_camera;
        let clip = proj * view * p_world.to_homogeneous();
        let ndc = clip.xyz() / clip.w;
        let u = f64::midpoint(ndc.x, 1.0) * 320.0 - 0.5;
        let v = (1.0 - ndc.y) / 2.0 * 240.0 - 0.5;
        let expected_u = k.fx * p_camera.x / p_camera.z + k.cx;
        let expected_v = k.fy * p_camera.y / p_camera.z + k.cy;
        assert!((u - expected_u).abs() < 1e-4 && (v - expected_v).abs() < 1e-4, "{u} {v} vs {expected_u} {expected_v}");
        let buffer = f64::midpoint(ndc.z, 1.0);
        assert!((f64::from(linear_depth(buffer as f32, near, far)) - 1.1).abs() < 1e-4);
    }
}

//! From what the camera saw to the cloud registration works on: background removal,
//! the workspace crop and the voxel grid, then the patch CNN's class probabilities on
//! every kept point (paper section IV). Shared by `lfd label`, demo recording and
//! transfer, so that demo and test scenes are processed alike.

use anyhow::{Context, Result};
use lfd_appearance::cnn::PatchNet;
use lfd_appearance::{Crop, Image, PixelPoints, Preprocess, patches};
use lfd_demos::{Camera, Cloud, Scene};
use lfd_robot::camera::CameraFrame;
use lfd_robot::sim::Table;

use super::pose::pose_of;

/// A preprocessed cloud with class probabilities.
#[derive(Debug, Clone, PartialEq)]
pub struct Labelled {
    /// Points, world frame, metres.
    pub points: Vec<[f64; 3]>,
    /// Mean colour of each point's voxel.
    pub rgb: Vec<[u8; 3]>,
    /// Pixel of each point's representative.
    pub pixels: Vec<[u32; 2]>,
    /// The model's class names.
    pub classes: Vec<String>,
    /// Class probabilities, row-major points × classes.
    pub probabilities: Vec<f32>,
}

/// Preprocesses `cloud`, seen in the `width`×`height` RGB image `rgb`, keeping what lies
/// in `crop`, and labels every kept point with `model`.
///
/// # Errors
/// The preprocessing and patch errors (sizes, pixels outside the image) and the model's.
pub fn label(
    cloud: PixelPoints<'_>,
    width: u32,
    height: u32,
    rgb: &[u8],
    crop: Option<Crop>,
    model: &PatchNet,
) -> Result<Labelled> {
    let preprocess = Preprocess { crop, ..Preprocess::default() };
    let kept = preprocess.run(cloud, width, height)?;
    let image = Image::new(width, height, rgb)?;
    let bytes = patches(&image, &kept.pixels)?;
    let probabilities = model.probabilities(&bytes, kept.points.len())?;
    Ok(Labelled {
        points: kept.points,
        rgb: kept.rgb,
        pixels: kept.pixels,
        classes: model.info.classes.clone(),
        probabilities,
    })
}

/// The crop of what lies on `table`.
#[must_use]
pub fn table_crop(table: &Table) -> Crop {
    Crop::above_table(table.x_m, table.y_m, table.top_z_m)
}

/// Labels what the head camera saw in `frame` on `table`.
///
/// # Errors
/// As [`label`].
pub fn label_frame(frame: &CameraFrame, table: &Table, model: &PatchNet) -> Result<Labelled> {
    let cloud = frame.cloud();
    let positions: Vec<[f64; 3]> = cloud.points.iter().map(|p| [p.x, p.y, p.z]).collect();
    let k = &frame.intrinsics;
    label(
        PixelPoints { positions: &positions, rgb: &cloud.rgb, pixels: &cloud.pixels },
        k.width,
        k.height,
        &frame.rgb,
        Some(table_crop(table)),
        model,
    )
    .context("labelling the camera frame")
}

/// The scene a demonstration (or transfer) starts from: the camera, its image and depth,
/// and the labelled cloud.
#[must_use]
pub fn demo_scene(frame: &CameraFrame, labelled: &Labelled) -> Scene {
    let k = &frame.intrinsics;
    Scene {
        camera: Camera {
            width: k.width,
            height: k.height,
            fx: k.fx,
            fy: k.fy,
            cx: k.cx,
            cy: k.cy,
            world_from_camera: pose_of(&frame.world_from_camera),
        },
        rgb: frame.rgb.clone(),
        depth_m: frame.depth_m.iter().map(|&d| if d.is_finite() { d } else { f32::NAN }).collect(),
        cloud: Cloud {
            points: labelled.points.iter().map(|p| p.map(|v| v as f32)).collect(),
            rgb: labelled.rgb.clone(),
            pixels: labelled.pixels.iter().map(|p| p.map(|v| v.min(u32::from(u16::MAX)) as u16)).collect(),
            probabilities: Some((labelled.classes.len(), labelled.probabilities.clone())),
        },
    }
}

//! Demos built in memory for the pipeline's tests.

use lfd_demos::{ArmTrajectory, Camera, Cloud, Demo, DemoInfo, Pose, Scene, Source};

/// A rope demo of `step` named `id`: its scene the cloud `points` (without labels) seen
/// by a one-pixel camera, its arms' trajectories `arms`.
pub fn demo(id: &str, step: &str, points: Vec<[f32; 3]>, arms: Vec<ArmTrajectory>) -> Demo {
    let n = points.len();
    let scene = Scene {
        camera: Camera { width: 1, height: 1, fx: 1.0, fy: 1.0, cx: 0.5, cy: 0.5, world_from_camera: Pose::IDENTITY },
        rgb: vec![0; 3],
        depth_m: vec![1.0],
        cloud: Cloud { points, rgb: vec![[0, 0, 0]; n], pixels: vec![[0, 0]; n], probabilities: None },
    };
    let info = DemoInfo {
        id: id.into(),
        task: "rope-overhand".into(),
        step: step.into(),
        created_unix_ns: 0,
        source: Source::Imported,
        notes: String::new(),
        origin: None,
    };
    Demo { info, scene, arms, marks: Vec::new() }
}

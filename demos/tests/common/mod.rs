//! Seeded demonstrations for the tests.

// Each test binary uses its own part of these helpers.
#![allow(dead_code)]

use lfd_demos::{ArmSample, ArmSpec, ArmTrajectory, Camera, Cloud, Demo, DemoInfo, Pose, Scene, Source};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A random unit quaternion.
fn rotation(rng: &mut impl Rng) -> [f64; 4] {
    let q: [f64; 4] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
    let n = q.iter().map(|v| v * v).sum::<f64>().sqrt().max(1e-3);
    q.map(|v| v / n)
}

/// A demo with a `width`×`height` scene, `points` cloud points, `classes` labels (0: none)
/// and `samples` samples per arm.
#[must_use]
pub fn demo(seed: u64, width: u32, height: u32, points: usize, classes: usize, samples: usize) -> Demo {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let pixels = (width * height) as usize;
    let camera = Camera {
        width,
        height,
        fx: 262.5,
        fy: 262.5,
        cx: f64::from(width) / 2.0 - 0.5,
        cy: f64::from(height) / 2.0 - 0.5,
        world_from_camera: Pose { translation: [0.1, 0.0, 1.4], rotation_xyzw: rotation(&mut rng) },
    };
    let cloud = Cloud {
        points: (0..points).map(|_| std::array::from_fn(|_| rng.random_range(-1.0..1.0))).collect(),
        rgb: (0..points).map(|_| std::array::from_fn(|_| rng.random())).collect(),
        pixels: (0..points).map(|_| [rng.random_range(0..width) as u16, rng.random_range(0..height) as u16]).collect(),
        probabilities: (classes > 0)
            .then(|| (classes, (0..points * classes).map(|_| rng.random_range(0.0..1.0)).collect())),
    };
    let scene = Scene {
        camera,
        rgb: (0..3 * pixels).map(|_| rng.random()).collect(),
        depth_m: (0..pixels).map(|i| if i % 7 == 0 { f32::NAN } else { rng.random_range(0.3..3.0) }).collect(),
        cloud,
    };
    let arm = |name: &str, rng: &mut ChaCha8Rng| ArmTrajectory {
        arm: name.to_owned(),
        joint_names: (0..7).map(|j| format!("{}_joint_{j}", &name[..1])).collect(),
        samples: (0..samples)
            .map(|k| ArmSample {
                time_ns: 1 + k as u64 * 33_333_333,
                world_from_tool: Pose {
                    translation: std::array::from_fn(|_| rng.random_range(-1.0..1.0)),
                    rotation_xyzw: rotation(rng),
                },
                gripper_m: if (k / 10) % 2 == 0 { 0.08 } else { 0.012 },
                joints: (0..7).map(|_| rng.random_range(-3.0..3.0)).collect(),
            })
            .collect(),
    };
    let arms = vec![arm("left", &mut rng), arm("right", &mut rng)];
    Demo {
        info: DemoInfo {
            id: format!("demo-{seed}"),
            task: "rope-overhand".into(),
            step: "1".into(),
            created_unix_ns: 1_765_700_000_000_000_000 + seed,
            source: Source::Scripted,
            notes: format!("seeded test demo {seed}, with ünïcode"),
            origin: Some(format!("rope:1:{seed}")),
        },
        scene,
        arms,
        marks: Vec::new(),
    }
}

/// The arms of a demo as the writer wants them declared.
#[must_use]
pub fn specs(demo: &Demo) -> Vec<ArmSpec> {
    demo.arms.iter().map(|a| ArmSpec { arm: a.arm.clone(), joint_names: a.joint_names.clone() }).collect()
}

/// Writes `demo` sample by sample, interleaving arms as a recorder would.
pub fn write(path: &std::path::Path, demo: &Demo) -> Result<std::path::PathBuf, lfd_demos::DemoError> {
    let mut writer = lfd_demos::DemoWriter::create(path, demo.info.clone(), demo.scene.clone(), &specs(demo))?;
    let longest = demo.arms.iter().map(|a| a.samples.len()).max().unwrap_or(0);
    for k in 0..longest {
        for arm in &demo.arms {
            if let Some(s) = arm.samples.get(k) {
                writer.push(&arm.arm, s.clone())?;
            }
        }
    }
    writer.finish()
}

/// Equality of demos, with NaN depths (nothing seen) equal to each other.
pub fn assert_same(a: &Demo, b: &Demo) {
    let bits = |d: &[f32]| d.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a.scene.depth_m), bits(&b.scene.depth_m));
    let (mut a, mut b) = (a.clone(), b.clone());
    a.scene.depth_m.clear();
    b.scene.depth_m.clear();
    assert_eq!(a, b);
}

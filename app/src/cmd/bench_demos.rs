//! `lfd bench demos`: how long recording blocks its caller, and listing a large library.

use std::time::Instant;

use anyhow::Result;
use lfd_demos::{ArmSample, ArmSpec, Camera, Cloud, DemoInfo, Library, Pose, Scene, Source};

/// Arguments of `lfd bench demos`.
#[derive(Debug, clap::Args)]
pub struct DemosArgs {
    /// Seconds of recording at 30 Hz (both arms).
    #[arg(long, default_value_t = 30, value_parser = clap::value_parser!(u32).range(1..))]
    pub seconds: u32,
    /// Demos in the library that `list` is timed on.
    #[arg(long, default_value_t = 1000, value_parser = clap::value_parser!(u32).range(1..))]
    pub demos: u32,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// A 320×240 scene (every pixel a cloud point) like the head camera's.
fn scene() -> Scene {
    let (w, h) = (320u32, 240u32);
    let n = (w * h) as usize;
    let camera =
        Camera { width: w, height: h, fx: 262.5, fy: 262.5, cx: 159.5, cy: 119.5, world_from_camera: Pose::IDENTITY };
    let cloud = Cloud {
        points: (0..n)
            .map(|i| [(i % 320) as f32 * 0.003, (i / 320) as f32 * 0.003, 0.7 + (i % 17) as f32 * 1e-3])
            .collect(),
        rgb: (0..n).map(|i| [(i % 251) as u8, (i % 13) as u8 * 19, 90]).collect(),
        pixels: (0..n).map(|i| [(i % 320) as u16, (i / 320) as u16]).collect(),
        probabilities: None,
    };
    Scene {
        camera,
        rgb: (0..3 * n).map(|i| (i * 7 % 256) as u8).collect(),
        depth_m: (0..n).map(|i| 1.0 + (i % 97) as f32 * 1e-3).collect(),
        cloud,
    }
}

fn sample(k: u64) -> ArmSample {
    let t = k as f64 / 30.0;
    ArmSample {
        time_ns: 1 + k * 33_333_333,
        world_from_tool: Pose {
            translation: [0.5 + 0.1 * t.sin(), 0.2, 0.9],
            rotation_xyzw: [0.0, std::f64::consts::FRAC_1_SQRT_2, 0.0, std::f64::consts::FRAC_1_SQRT_2],
        },
        gripper_m: if k % 60 < 30 { 0.08 } else { 0.012 },
        joints: (0..7).map(|j| (t + f64::from(j)).sin()).collect(),
    }
}

/// Runs `lfd bench demos`.
///
/// # Errors
/// When the temporary library cannot be written.
pub fn run(args: &DemosArgs) -> Result<()> {
    let dir = tempfile::tempdir()?;
    let library = Library::new(dir.path());
    let arms: Vec<ArmSpec> = ["left", "right"]
        .map(|a| ArmSpec { arm: a.into(), joint_names: (0..7).map(|j| format!("{a}_{j}")).collect() })
        .into();
    let info = |id: String| DemoInfo {
        id,
        task: "bench".into(),
        step: "1".into(),
        created_unix_ns: 1_765_700_000_000_000_000,
        source: Source::Scripted,
        notes: String::new(),
        origin: None,
    };

    let scene = scene();
    let t = Instant::now();
    let mut writer = library.record(info("recording".into()), scene.clone(), &arms)?;
    let create_ms = t.elapsed().as_secs_f64() * 1e3;
    let frames = u64::from(args.seconds) * 30;
    let mut worst_push_ms: f64 = 0.0;
    let start = Instant::now();
    for k in 0..frames {
        // Real time: one frame every 1/30 s, as a recorder would.
        let due = start + std::time::Duration::from_nanos(k * 33_333_333);
        std::thread::sleep(due.saturating_duration_since(Instant::now()));
        let t = Instant::now();
        writer.push("left", sample(k))?;
        writer.push("right", sample(k))?;
        worst_push_ms = worst_push_ms.max(t.elapsed().as_secs_f64() * 1e3);
    }
    let t = Instant::now();
    let path = writer.finish()?;
    let finish_ms = t.elapsed().as_secs_f64() * 1e3;
    let bytes = std::fs::metadata(&path)?.len();

    // A library of many small demos, indexed once, then listed warm.
    for d in 0..args.demos {
        let mut w = library.record(info(format!("small-{d}")), scene_small(), &arms)?;
        w.push("left", sample(0))?;
        w.finish()?;
    }
    let t = Instant::now();
    library.reindex();
    let cold_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let (entries, _) = library.entries();
    let warm_s = t.elapsed().as_secs_f64();

    if args.json {
        println!(
            "{}",
            serde_json::json!({ "frames": frames, "create_ms": create_ms, "worst_push_ms": worst_push_ms, "finish_ms": finish_ms,
                "file_bytes": bytes, "library_demos": entries.len(), "index_cold_s": cold_s, "list_warm_s": warm_s })
        );
    } else {
        println!(
            "recording {} s at 30 Hz, 2 arms, one 320x240 scene: create {create_ms:.2} ms, worst frame {worst_push_ms:.3} ms, finish {finish_ms:.1} ms, {:.1} MB",
            args.seconds,
            bytes as f64 / 1e6
        );
        println!("library of {} demos: index built in {cold_s:.3} s, listed warm in {warm_s:.3} s", entries.len());
    }
    Ok(())
}

fn scene_small() -> Scene {
    Scene {
        camera: Camera { width: 4, height: 3, fx: 3.0, fy: 3.0, cx: 1.5, cy: 1.0, world_from_camera: Pose::IDENTITY },
        rgb: vec![0; 36],
        depth_m: vec![1.0; 12],
        cloud: Cloud { points: vec![[0.0; 3]], rgb: vec![[0; 3]], pixels: vec![[0, 0]], probabilities: None },
    }
}

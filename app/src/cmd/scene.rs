//! `lfd scene`: generate a scene with ground truth in simulation, and check a rope scene.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use lfd_robot::camera::CameraFrame;
use lfd_robot::pr2::Pr2;
use lfd_robot::scene::knot::{crossing_configuration, knot_determinant, knot_name};
use lfd_robot::scene::{Scene, Task, Truth, generate};
use lfd_robot::sim::pybullet::PyBullet;
use lfd_robot::sim::{RopeSpec, Simulator, WorldConfig};
use nalgebra::Point3;
use serde_json::{Value, json};

use crate::cli_error::UsageError;
use crate::ply::{self, PointCloud};

/// Arguments of `lfd scene`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    pub command: SceneCommand,
}

/// What to do with scenes.
#[derive(Debug, clap::Subcommand)]
pub enum SceneCommand {
    /// Lay out a rope or towel at random (from the seed), settle it in PyBullet, and write
    /// the head camera's view with ground truth: cloud.ply, image.png, depth.png, scene.json.
    Generate(GenerateArgs),
    /// Print the crossing configuration and knot determinant of a rope scene.
    Check(CheckArgs),
}

/// Arguments of `lfd scene generate`.
#[derive(Debug, clap::Args)]
pub struct GenerateArgs {
    /// rope or towel.
    #[arg(long)]
    pub task: String,
    /// Rope: 1 (no crossing), 2 (one loop), 3 (two crossings, ready to pull into a knot).
    /// Towel: flat, folded or crumpled (or 1, 2, 3).
    #[arg(long)]
    pub step: String,
    /// Seed of the random layout; the same seed gives the same scene.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Directory to create for the scene (must not exist yet).
    #[arg(long)]
    pub out: PathBuf,
    /// Another PR2 description (URDF) instead of the built-in one.
    #[arg(long)]
    pub urdf: Option<PathBuf>,
    /// Show the PyBullet GUI while generating.
    #[arg(long)]
    pub gui: bool,
}

/// Arguments of `lfd scene check`.
#[derive(Debug, clap::Args)]
pub struct CheckArgs {
    /// A scene directory written by `lfd scene generate`.
    pub dir: PathBuf,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Runs `lfd scene`.
///
/// # Errors
/// Usage errors for an unknown task or step or an existing output; data errors from
/// the simulator or the files.
pub fn run(args: &Args) -> Result<()> {
    match &args.command {
        SceneCommand::Generate(a) => run_generate(a),
        SceneCommand::Check(a) => run_check(a),
    }
}

fn run_generate(args: &GenerateArgs) -> Result<()> {
    let task = Task::parse(&args.task).map_err(|e| UsageError(format!("--task: {e}")))?;
    // Reject a bad step before starting the simulator.
    match task {
        Task::Rope => lfd_robot::scene::rope::RopeStep::parse(&args.step).map(|_| ()),
        Task::Towel => lfd_robot::scene::towel::TowelState::parse(&args.step).map(|_| ()),
    }
    .map_err(|e| UsageError(format!("--step: {e}")))?;
    if args.out.exists() {
        return Err(
            UsageError(format!("--out {}: already exists; scenes are never overwritten", args.out.display())).into()
        );
    }
    let pr2 = Pr2::load(args.urdf.as_deref()).context("loading the PR2 description")?;
    let config = WorldConfig { gui: args.gui, ..WorldConfig::default() };
    let table = config.table;
    let mut sim = PyBullet::new(pr2, config).context("starting the simulator")?;
    let scene = generate(&mut sim, task, &args.step, args.seed, &table)?;
    write_scene(&args.out, &scene, sim.time_step_secs())?;
    let summary = match &scene.truth {
        Truth::Rope(t) => format!(
            "rope step {}: crossings `{}`, knot determinant {} ({})",
            scene.step, t.pattern, t.knot_determinant, t.knot
        ),
        Truth::Towel(t) => format!("towel {}", t.state.name()),
    };
    println!("{summary}; {} points; written to {}", scene.cloud.cloud.points.len(), args.out.display());
    Ok(())
}

/// Writes the scene into a fresh sibling directory and renames it into place, so that
/// `dir` either does not exist or holds the whole scene.
fn write_scene(dir: &Path, scene: &Scene, time_step_secs: f64) -> Result<()> {
    crate::output_dir::write_dir_atomic(
        dir,
        &[
            ("cloud.ply", ply::encode(&scene_cloud(scene)).context("encoding cloud.ply")?),
            ("image.png", rgb_png(&scene.frame)?),
            ("depth.png", depth_png(&scene.frame)?),
            ("scene.json", serde_json::to_vec_pretty(&scene_json(scene, time_step_secs))?),
        ],
    )
}

/// The cloud with pixel coordinates and ground truth as extra PLY properties.
fn scene_cloud(scene: &Scene) -> PointCloud {
    let c = &scene.cloud;
    let column = |f: &dyn Fn(usize) -> f64| (0..c.cloud.points.len()).map(f).collect::<Vec<f64>>();
    PointCloud {
        points: c.cloud.points.iter().map(|p| [p.x, p.y, p.z]).collect(),
        colors: Some(c.cloud.rgb.clone()),
        probabilities: None,
        extra: vec![
            ("u".into(), column(&|i| f64::from(c.cloud.pixels[i][0]))),
            ("v".into(), column(&|i| f64::from(c.cloud.pixels[i][1]))),
            ("surface".into(), column(&|i| f64::from(c.surface[i] as u8))),
            ("rope_s".into(), column(&|i| c.rope_s_m[i])),
            ("towel_row".into(), column(&|i| f64::from(c.towel_grid[i][0]))),
            ("towel_col".into(), column(&|i| f64::from(c.towel_grid[i][1]))),
        ],
    }
}

fn scene_json(scene: &Scene, time_step_secs: f64) -> Value {
    let f = &scene.frame;
    let k = f.intrinsics;
    let m = f.world_from_camera.to_homogeneous();
    let r = f.world_from_camera.rotation;
    let object = match scene.task {
        Task::Rope => json!({ "rope": scene.rope }),
        Task::Towel => json!({ "towel": scene.towel }),
    };
    json!({
        "format": "lfd-scene",
        "version": 1,
        "task": scene.task,
        "step": scene.step,
        "seed": scene.seed,
        "attempts": scene.attempts,
        "time_step_secs": time_step_secs,
        "camera": {
            "width": k.width, "height": k.height, "fx": k.fx, "fy": k.fy, "cx": k.cx, "cy": k.cy,
            "world_from_camera": {
                "translation": [m[(0, 3)], m[(1, 3)], m[(2, 3)]],
                "rotation_xyzw": [r.i, r.j, r.k, r.w],
                "matrix": (0..4).map(|i| (0..4).map(|j| m[(i, j)]).collect::<Vec<_>>()).collect::<Vec<_>>(),
            },
            "depth_png": "uint16 millimetres along the optical axis, 0 where nothing was hit",
        },
        "table": scene.table,
        "objects": object,
        "cloud": {
            "file": "cloud.ply",
            "points": scene.cloud.cloud.points.len(),
            "surface_codes": { "background": 0, "table": 1, "rope": 2, "towel": 3, "robot": 4 },
            "rope_s": "arc length from the rope's first end, metres; -1 off the rope",
            "towel_row_col": "grid coordinates of the nearest towel node; -1 off the towel",
        },
        "truth": scene.truth,
    })
}

fn png(width: u32, height: u32, color: png::ColorType, depth: png::BitDepth, data: &[u8]) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, width, height);
    encoder.set_color(color);
    encoder.set_depth(depth);
    let mut writer = encoder.write_header().context("encoding a PNG")?;
    writer.write_image_data(data).context("encoding a PNG")?;
    writer.finish().context("encoding a PNG")?;
    Ok(out)
}

fn rgb_png(frame: &CameraFrame) -> Result<Vec<u8>> {
    rgb_png_bytes(frame.intrinsics.width, frame.intrinsics.height, &frame.rgb)
}

/// An 8-bit RGB PNG of a row-major image.
pub fn rgb_png_bytes(width: u32, height: u32, rgb: &[u8]) -> Result<Vec<u8>> {
    png(width, height, png::ColorType::Rgb, png::BitDepth::Eight, rgb)
}

/// Depth as 16-bit PNG in millimetres (0 where nothing was hit), big-endian as PNG wants.
fn depth_png(frame: &CameraFrame) -> Result<Vec<u8>> {
    let bytes: Vec<u8> = frame
        .depth_m
        .iter()
        .flat_map(|&d| {
            let mm = if d.is_finite() { (f64::from(d) * 1000.0).round().clamp(0.0, 65535.0) as u16 } else { 0 };
            mm.to_be_bytes()
        })
        .collect();
    png(frame.intrinsics.width, frame.intrinsics.height, png::ColorType::Grayscale, png::BitDepth::Sixteen, &bytes)
}

/// A rope scene as its `scene.json` gives it.
pub struct RopeSceneFile {
    /// The step it starts.
    pub step: u32,
    /// The rope's centre line, one point per joint of the simulated rope.
    pub centre_line: Vec<Point3<f64>>,
    /// The crossing pattern its ground truth says the centre line has.
    pub pattern: String,
}

/// The rope scene in `dir` (its `scene.json`).
///
/// # Errors
/// A missing or malformed `scene.json`, a scene of another task or rope, or a centre
/// line the simulated rope cannot be laid along, naming the file and the field.
pub fn read_rope_scene(dir: &Path) -> Result<RopeSceneFile> {
    let path = dir.join("scene.json");
    let text = std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let scene: Value = serde_json::from_str(&text).with_context(|| format!("{}: not JSON", path.display()))?;
    let field = |name: &str| scene.get(name).with_context(|| format!("{}: no field `{name}`", path.display()));
    if field("format")?.as_str() != Some("lfd-scene") {
        bail!("{}: field `format`: \"lfd-scene\" expected", path.display());
    }
    if field("task")?.as_str() != Some("rope") {
        bail!("{}: field `task`: a rope scene expected, found {}", path.display(), field("task")?);
    }
    let step = field("step")?
        .as_u64()
        .filter(|s| (1..=3).contains(s))
        .with_context(|| format!("{}: field `step`: 1, 2 or 3 expected", path.display()))?;
    let line = field("truth")?
        .get("centre_line")
        .and_then(Value::as_array)
        .with_context(|| format!("{}: field `truth.centre_line`: a list of [x, y, z] expected", path.display()))?
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let xyz: Option<Vec<f64>> = p.as_array().and_then(|a| a.iter().map(Value::as_f64).collect());
            match xyz.as_deref() {
                Some(&[x, y, z]) if x.is_finite() && y.is_finite() && z.is_finite() => Ok(Point3::new(x, y, z)),
                _ => bail!("{}: field `truth.centre_line[{i}]`: three finite numbers expected", path.display()),
            }
        })
        .collect::<Result<Vec<_>>>()?;
    let rope = RopeSpec::default();
    let links = rope.links;
    if line.len() != links + 1 {
        bail!(
            "{}: field `truth.centre_line`: {} points expected (a rope of {links} links), found {}",
            path.display(),
            links + 1,
            line.len()
        );
    }
    let pattern = field("truth")?
        .get("pattern")
        .and_then(Value::as_str)
        .with_context(|| {
            format!("{}: field `truth.pattern`: a crossing pattern such as \"OU\" expected", path.display())
        })?
        .to_owned();
    // The rope is laid with a joint at every point: the points must be a link apart, and
    // the rope the one lfd simulates.
    if let Some(i) = (1..line.len())
        .find(|&i| ((line[i] - line[i - 1]).norm() / rope.link_length_m - 1.0).abs() > LINK_LENGTH_TOLERANCE)
    {
        bail!(
            "{}: field `truth.centre_line`: points one link ({} m) apart expected, points {} and {i} are {:.4} m apart",
            path.display(),
            rope.link_length_m,
            i - 1,
            (line[i] - line[i - 1]).norm()
        );
    }
    let stored_rope = field("objects")?.get("rope").cloned().map(serde_json::from_value::<RopeSpec>);
    if !matches!(stored_rope, Some(Ok(stored)) if stored == rope) {
        bail!("{}: field `objects.rope`: the simulated rope expected, {}", path.display(), json!(rope));
    }
    Ok(RopeSceneFile { step: step as u32, centre_line: line, pattern })
}

/// How far two successive points of a stored centre line may be from one link apart, as
/// a fraction of the link: a settled rope's are within 0.1 %.
const LINK_LENGTH_TOLERANCE: f64 = 0.1;

fn run_check(args: &CheckArgs) -> Result<()> {
    let path = args.dir.join("scene.json");
    let RopeSceneFile { centre_line: line, pattern: stored, .. } = read_rope_scene(&args.dir)?;
    let config = crossing_configuration(&line);
    let determinant = knot_determinant(&line);
    let pattern = config.pattern();
    if args.json {
        println!(
            "{}",
            json!({ "pattern": pattern, "crossings": config.crossings, "passes": config.passes,
                    "knot_determinant": determinant, "knot": knot_name(determinant), "matches_stored": pattern == stored })
        );
    } else {
        println!(
            "{}: {} crossings, passes `{pattern}`, knot determinant {determinant} ({})",
            args.dir.display(),
            config.crossings.len(),
            knot_name(determinant)
        );
        for (i, c) in config.crossings.iter().enumerate() {
            println!(
                "  crossing {i} at ({:.3}, {:.3}): over at s = {:.3} m, under at s = {:.3} m",
                c.position[0], c.position[1], c.over_s_m, c.under_s_m
            );
        }
    }
    if pattern != stored {
        bail!("{}: the centre line gives `{pattern}` but the scene says `{stored}`", path.display());
    }
    Ok(())
}

//! `lfd label`: a camera cloud and its image in, the preprocessed cloud out with the CNN's
//! class probabilities on every point (`prob_0..prob_{K-1}`), ready for registration with
//! the appearance prior.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use lfd_appearance::cnn::PatchNet;
use lfd_appearance::{Crop, PixelPoints};
use serde_json::Value;

use crate::pipeline::perceive::label;
use crate::ply::{self, PointCloud};

/// Arguments of `lfd label`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The camera's cloud, with per-point pixel coordinates `u` and `v` (as `lfd scene
    /// generate` writes it).
    pub cloud: PathBuf,
    /// The RGB image the cloud was seen in (PNG).
    #[arg(long)]
    pub image: PathBuf,
    /// The scene description (`scene.json`): its `table` sets the workspace crop.
    #[arg(long)]
    pub camera: PathBuf,
    /// The patch CNN (safetensors with its JSON sidecar).
    #[arg(long)]
    pub model: PathBuf,
    /// The labelled cloud to write.
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs `lfd label`.
///
/// # Errors
/// Data errors naming the file and what is wrong with it.
pub fn run(args: &Args) -> Result<()> {
    let cloud = ply::read(&args.cloud).with_context(|| format!("reading {}", args.cloud.display()))?;
    let column = |name: &str| -> Result<&Vec<f64>> {
        cloud.extra.iter().find(|(n, _)| n == name).map(|(_, v)| v).with_context(|| {
            format!(
                "{}: no per-point property `{name}` (the pixel each point was seen at) in the cloud",
                args.cloud.display()
            )
        })
    };
    let (u, v) = (column("u")?, column("v")?);
    let colors =
        cloud.colors.as_ref().with_context(|| format!("{}: the cloud has no red/green/blue", args.cloud.display()))?;
    let pixels: Vec<[u32; 2]> = u
        .iter()
        .zip(v)
        .enumerate()
        .map(|(i, (&u, &v))| {
            if u >= 0.0
                && v >= 0.0
                && u.fract() == 0.0
                && v.fract() == 0.0
                && u < f64::from(u32::MAX)
                && v < f64::from(u32::MAX)
            {
                Ok([u as u32, v as u32])
            } else {
                bail!("{}: vertex {i}: pixel ({u}, {v}) is not a pair of non-negative integers", args.cloud.display())
            }
        })
        .collect::<Result<_>>()?;
    let (width, height, rgb) = read_png(&args.image)?;
    let crop = workspace_crop(&args.camera, &args.image, [width, height])?;
    let model = PatchNet::load(&args.model)?;
    let points = PixelPoints { positions: &cloud.points, rgb: colors, pixels: &pixels };
    let kept = label(points, width, height, &rgb, crop, &model)
        .with_context(|| format!("{} and {}", args.cloud.display(), args.image.display()))?;
    let out = PointCloud {
        points: kept.points.clone(),
        colors: Some(kept.rgb.clone()),
        probabilities: Some((kept.classes.len(), kept.probabilities.iter().map(|&p| f64::from(p)).collect())),
        extra: vec![
            ("u".into(), kept.pixels.iter().map(|p| f64::from(p[0])).collect()),
            ("v".into(), kept.pixels.iter().map(|p| f64::from(p[1])).collect()),
        ],
    };
    ply::write(&args.out, &out).with_context(|| format!("writing {}", args.out.display()))?;
    println!(
        "{} of {} points kept, labelled {} ({}); written to {}",
        kept.points.len(),
        cloud.points.len(),
        model.info.classes.join("/"),
        args.model.display(),
        args.out.display()
    );
    Ok(())
}

/// An 8-bit RGB (or RGBA) PNG as width, height and RGB bytes.
fn read_png(path: &Path) -> Result<(u32, u32, Vec<u8>)> {
    let file = std::fs::File::open(path).with_context(|| format!("opening {}", path.display()))?;
    let mut decoder = png::Decoder::new(std::io::BufReader::new(file));
    decoder.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let mut reader = decoder.read_info().with_context(|| format!("{}: not a PNG", path.display()))?;
    let mut buffer = vec![0; reader.output_buffer_size().unwrap_or(0)];
    let info = reader.next_frame(&mut buffer).with_context(|| format!("{}: damaged PNG", path.display()))?;
    let pixels = info.width as usize * info.height as usize;
    let rgb = match info.color_type {
        png::ColorType::Rgb => buffer[..3 * pixels].to_vec(),
        png::ColorType::Rgba => buffer[..4 * pixels].chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect(),
        other => bail!("{}: an RGB image expected, found {other:?}", path.display()),
    };
    Ok((info.width, info.height, rgb))
}

/// The table's top as a crop box, from `scene.json`'s `table` (absent: no crop), once its
/// `camera` (when given) is found to be the one that took `image`, of `size` pixels.
fn workspace_crop(path: &Path, image: &Path, size: [u32; 2]) -> Result<Option<Crop>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let scene: Value = serde_json::from_str(&text).with_context(|| format!("{}: not JSON", path.display()))?;
    if let Some(camera) = scene.get("camera") {
        let side = |field: &str| camera.get(field).and_then(Value::as_u64);
        let said = [side("width"), side("height")];
        if said != size.map(|s| Some(u64::from(s))) {
            let [w, h] = said.map(|v| v.map_or_else(|| "absent".to_owned(), |v| v.to_string()));
            bail!(
                "{}: field `camera.width`/`camera.height`: {}x{} pixels, the size of {}, expected; found {w}x{h}",
                path.display(),
                size[0],
                size[1],
                image.display()
            );
        }
    }
    let Some(table) = scene.get("table") else { return Ok(None) };
    let pair = |field: &str| -> Result<[f64; 2]> {
        let v: Option<Vec<f64>> =
            table.get(field).and_then(Value::as_array).and_then(|a| a.iter().map(Value::as_f64).collect());
        match v.as_deref() {
            Some(&[a, b]) if a < b => Ok([a, b]),
            _ => bail!("{}: field `table.{field}`: [low, high] expected", path.display()),
        }
    };
    let top = table
        .get("top_z_m")
        .and_then(Value::as_f64)
        .with_context(|| format!("{}: field `table.top_z_m`: a number expected", path.display()))?;
    let (x, y) = (pair("x_m")?, pair("y_m")?);
    Ok(Some(Crop::above_table(x, y, top)))
}

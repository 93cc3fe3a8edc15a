//! `lfd bench appearance`: how fast the patch CNN classifies patches.

use std::time::Instant;

use anyhow::Result;
use lfd_appearance::PATCH;
use lfd_appearance::cnn::{Engine, PatchNet};

/// Arguments of `lfd bench appearance`.
#[derive(Debug, clap::Args)]
pub struct AppearanceArgs {
    /// Patches to classify (in batches of 256).
    #[arg(long, default_value_t = 10_240, value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    pub patches: u32,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Runs `lfd bench appearance` on an untrained 4-class network (speed does not depend
/// on the weights).
///
/// # Errors
/// When libtorch fails.
pub fn run(args: &AppearanceArgs) -> Result<()> {
    let classes: Vec<String> = ["endpoint", "crossing", "regular", "background"].map(String::from).into();
    let model = PatchNet::new(classes, [0.5; 3], [0.25; 3], 0);
    let patches = args.patches as usize;
    let bytes: Vec<u8> = (0..patches * PATCH * PATCH * 3).map(|i| (i * 31 % 251) as u8).collect();
    let warm = 256.min(patches);
    let threads = tch::get_num_threads();
    // The two engines in turn, twice, on the same patches: the ratio is measured side by
    // side. The best of the two runs of each is reported.
    let mut best = [f64::INFINITY; 2];
    for _ in 0..2 {
        for (k, engine) in [Engine::Plain, Engine::Packed].into_iter().enumerate() {
            model.probabilities_by(engine, &bytes[..warm * PATCH * PATCH * 3], warm)?;
            let t = Instant::now();
            model.probabilities_by(engine, &bytes, patches)?;
            best[k] = best[k].min(t.elapsed().as_secs_f64());
        }
    }
    let [plain, packed] = best.map(|s| f64::from(args.patches) / s);
    // Without oneDNN the packed engine falls back to the plain layers.
    let onednn = tch::utils::has_mkldnn();
    if args.json {
        println!(
            "{}",
            serde_json::json!({ "patches": args.patches, "threads": threads, "seconds": best[1], "patches_per_s": packed, "plain_patches_per_s": plain, "speedup": packed / plain, "onednn": onednn })
        );
    } else if onednn {
        println!(
            "patch CNN, batch 256, {threads} threads, {} patches: {packed:.0} patches/s with oneDNN-packed convolutions, {plain:.0} with the plain layers ({:.2}x)",
            args.patches,
            packed / plain
        );
    } else {
        println!(
            "patch CNN, batch 256, {threads} threads, {} patches: {plain:.0} patches/s with the plain layers (this libtorch has no oneDNN to pack the convolutions for)",
            args.patches
        );
    }
    Ok(())
}

//! `lfd bench appearance`: how fast the patch CNN classifies patches.

use std::time::Instant;

use anyhow::Result;
use lfd_appearance::PATCH;
use lfd_appearance::cnn::PatchNet;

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
    model.probabilities(&bytes[..warm * PATCH * PATCH * 3], warm)?;
    let t = Instant::now();
    model.probabilities(&bytes, patches)?;
    let seconds = t.elapsed().as_secs_f64();
    let rate = f64::from(args.patches) / seconds;
    let threads = tch::get_num_threads();
    if args.json {
        println!(
            "{}",
            serde_json::json!({ "patches": args.patches, "seconds": seconds, "patches_per_s": rate, "threads": threads })
        );
    } else {
        println!(
            "patch CNN, batch 256, {threads} threads: {} patches in {seconds:.3} s, {rate:.0} patches/s",
            args.patches
        );
    }
    Ok(())
}

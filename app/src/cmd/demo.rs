//! `lfd demo`: the main job on the built-in default. A small library of scripted
//! demonstrations is made once (and cached), a new test scene is generated, the best
//! demo is selected with the appearance prior, and its warped trajectory is executed
//! headless on the PR2; the ranking, the outcome and the saved Rerun recording are shown.

use std::path::PathBuf;

use anyhow::{Context, Result};
use lfd_appearance::cnn::PatchNet;
use lfd_demos::Library;
use lfd_robot::pr2::Pr2;
use lfd_robot::scene::rope::RopeStep;
use lfd_robot::script;
use lfd_robot::sim::WorldConfig;
use lfd_robot::sim::pybullet::PyBullet;

use super::demos::library_directory;
use super::synthesize::{self, ROPE_MODEL};
use super::transfer::print_report;
use crate::pipeline::config::TransferConfig;
use crate::pipeline::synthesize::ROPE_TASK;
use crate::pipeline::transfer::{Selecting, TestScene, transfer};
use crate::pipeline::viz::{Sink, Viz};

/// Arguments of `lfd demo`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The demo library (made on first use). Default: $LFD_CACHE/demo-library-CRC-rN,
    /// else ~/.cache/lfd/demo-library-CRC-rN, CRC naming the shipped model that labels its
    /// demos and N the revision of the scripted demonstrator that performed them.
    #[arg(long)]
    pub library: Option<PathBuf>,
    /// Demos per step in a new library.
    #[arg(long, default_value_t = 4, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    pub demos: usize,
    /// The step of the test scene (1: make a loop, 2: lay the end over the loop, 3: lay the
    /// last lobe over the end, which ties the knot).
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u32).range(1..=3))]
    pub step: u32,
    /// Seed of the test scene (library scenes use seeds from 100000).
    #[arg(long, default_value_t = 3)]
    pub seed: u64,
    /// The Rerun recording to write.
    #[arg(long, default_value = "lfd-demo.rrd")]
    pub save: PathBuf,
}

/// The file that marks a demo library `lfd demo` is still making (in its root, where the
/// library's own tree does not look).
const MAKING: &str = ".lfd-demo-making";

/// lfd's cache: $LFD_CACHE (when set and not empty), else ~/.cache/lfd.
#[must_use]
pub fn cache_dir() -> PathBuf {
    let set = |name: &str| std::env::var_os(name).filter(|v| !v.is_empty());
    set("LFD_CACHE")
        .map(PathBuf::from)
        .or_else(|| set("HOME").map(|h| PathBuf::from(h).join(".cache/lfd")))
        .unwrap_or_else(|| PathBuf::from(".lfd"))
}

/// The default demo library. Its demos carry the labels of the model that was shipped
/// when they were made and the carries of the scripted demonstrator of the time, so each
/// model and each [`script::REVISION`] has its own: either new makes a new library.
///
/// # Errors
/// A model file that cannot be read.
fn default_library() -> Result<PathBuf> {
    let weights = std::fs::read(ROPE_MODEL).with_context(|| format!("reading the shipped model {ROPE_MODEL}"))?;
    Ok(cache_dir().join(format!("demo-library-{:08x}-r{}", crc32fast::hash(&weights), script::REVISION)))
}

/// Runs `lfd demo`.
///
/// # Errors
/// A library that cannot be made, and any transfer error.
pub fn run(args: &Args) -> Result<()> {
    let root = match &args.library {
        Some(root) => library_directory(root.clone(), "--library")?,
        None => library_directory(default_library()?, "the default library")?,
    };
    let library = Library::new(&root);
    let step = RopeStep::from_number(args.step)?;
    let have = library.entries().0.iter().filter(|e| e.info.task == ROPE_TASK).count();
    // The mark stays while the library is being made: a run cut short leaves it, and the
    // next goes on from the demos already kept.
    let making = root.join(MAKING);
    let cut_short = making.exists();
    if have == 0 || cut_short {
        if cut_short {
            println!("finishing the demo library in {} (a run before was cut short)", root.display());
        } else {
            println!("making the demo library in {} (once): {} scripted demos per step", root.display(), args.demos);
        }
        std::fs::create_dir_all(&root).with_context(|| format!("creating the demo library {}", root.display()))?;
        std::fs::write(&making, "lfd demo is making this library; the next `lfd demo` finishes a run cut short\n")
            .with_context(|| format!("writing {}", making.display()))?;
        let synth = synthesize::Args {
            task: ROPE_TASK.into(),
            step: None,
            count: args.demos,
            seed: 100_000,
            tries: 4,
            model: PathBuf::from(ROPE_MODEL),
            chain: false,
            // The steps side by side: the demos are the same either way.
            jobs: std::thread::available_parallelism().map_or(1, |n| n.get().min(RopeStep::ALL.len())) as u64,
        };
        synthesize::run(&library, &synth)?;
        std::fs::remove_file(&making).with_context(|| format!("removing {}", making.display()))?;
    } else {
        println!("demo library {}: {have} demos", root.display());
    }
    let model = PatchNet::load(std::path::Path::new(ROPE_MODEL))?;
    let mut viz = Viz::open(&Sink::Save(args.save.clone()))?;
    let mut sim = PyBullet::new(Pr2::builtin()?, WorldConfig::default()).context("starting the simulator")?;
    println!("test scene: rope step {} from seed {}", step.number(), args.seed);
    let scene = TestScene::Generate { step, seed: args.seed };
    let report = transfer(&mut sim, &scene, &library, &model, &TransferConfig::default(), Selecting::default(), &viz)?;
    viz.finish()?;
    print_report(&report);
    // The project's environment has the viewer that matches the recording's format.
    let venv_rerun = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../.venv/bin/rerun"));
    let viewer = std::fs::canonicalize(&venv_rerun).map_or_else(|_| "rerun".into(), |p| p.display().to_string());
    println!("Rerun recording: {}  (view it with: {viewer} {})", args.save.display(), args.save.display());
    Ok(())
}

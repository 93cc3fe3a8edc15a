//! `lfd record`: the terminal recorder (teleoperate, record, browse, play back, transfer).

use std::path::PathBuf;

use anyhow::Result;
use lfd_demos::Library;

use super::demo::cache_dir;
use super::demos::library_root;
use super::synthesize::ROPE_MODEL;
use super::transfer::ViewerArgs;
use crate::cli_error::{UsageError, chain_message};
use crate::pipeline::config::TransferConfig;
use crate::pipeline::transfer::{TestScene, origin};
use crate::tui::app::App;
use crate::tui::keys::{Keymap, default_toml};
use crate::tui::{self, Start};

/// Arguments of `lfd record`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The demo library. Default: $LFD_LIBRARY, else $XDG_DATA_HOME/lfd/demos.
    #[arg(long)]
    pub library: Option<PathBuf>,
    /// The first scene: rope:STEP:SEED.
    #[arg(long, default_value = "rope:1:1")]
    pub scene: String,
    /// Key bindings (TOML; see docs/keys.toml for every action and its default).
    #[arg(long)]
    pub keys: Option<PathBuf>,
    /// Print the default key bindings as TOML and exit.
    #[arg(long)]
    pub print_keys: bool,
    /// Selection and execution settings for transfers (TOML; see docs/transfer.toml).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// The patch CNN that labels scenes.
    #[arg(long, default_value = ROPE_MODEL)]
    pub model: PathBuf,
    /// Where the simulator's own output goes while the screen is drawn. Default:
    /// $LFD_CACHE/record.log (~/.cache/lfd/record.log).
    #[arg(long)]
    pub log: Option<PathBuf>,
    #[command(flatten)]
    pub viewer: ViewerArgs,
}

/// Runs `lfd record`.
///
/// # Errors
/// Bad key bindings, settings, scene or model; no terminal; a simulator that fails.
pub fn run(args: &Args) -> Result<()> {
    if args.print_keys {
        print!("{}", default_toml());
        return Ok(());
    }
    let keys = args.keys.as_deref().map(Keymap::load).transpose()?.unwrap_or_default();
    let config = TransferConfig::load(args.config.as_deref())?;
    let (step, seed) =
        origin(&args.scene).map_err(|e| UsageError(format!("--scene {}: {}", args.scene, chain_message(&e))))?;
    let library = Library::new(library_root(args.library.as_deref())?);
    let app = App::new(library.clone(), keys, (step, seed));
    let log = args.log.clone().unwrap_or_else(|| cache_dir().join("record.log"));
    tui::run(
        app,
        &log,
        Start {
            library,
            model: args.model.clone(),
            config,
            sink: args.viewer.sink(),
            scene: TestScene::Generate { step, seed },
        },
    )
}

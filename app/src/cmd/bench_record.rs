//! `lfd bench record`: the terminal recorder's redraw rate while the simulator runs, and
//! how long a key press takes to start the arm moving, measured through the real app
//! (key map, update, simulator thread, PyBullet) with the screen drawn into memory.

use std::cell::Cell;
use std::io::Write;
use std::rc::Rc;
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use lfd_demos::Library;
use lfd_robot::pr2::Pr2;
use lfd_robot::scene::rope::RopeStep;
use ratatui::backend::{CrosstermBackend, TestBackend};
use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use ratatui::layout::Rect;
use ratatui::{Terminal, TerminalOptions, Viewport};
use serde::Serialize;

use super::synthesize::ROPE_MODEL;
use crate::pipeline::config::TransferConfig;
use crate::pipeline::transfer::TestScene;
use crate::pipeline::viz::Sink;
use crate::tui::app::{App, AppEvent};
use crate::tui::keys::Keymap;
use crate::tui::messages::{CameraImage, Update};
use crate::tui::view::render;
use crate::tui::{SimThread, Start};

/// Arguments of `lfd bench record`.
#[derive(Debug, clap::Args)]
pub struct RecordArgs {
    /// Jogs whose key-to-motion latency is measured.
    #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub jogs: u32,
    /// Seconds of redrawing per terminal size.
    #[arg(long, default_value_t = 3.0)]
    pub secs: f64,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Serialize)]
struct Redraw {
    columns: u16,
    rows: u16,
    backend: &'static str,
    frames_per_sec: f64,
    /// Bytes sent to the terminal for a frame whose every camera cell changed.
    bytes_per_image: f64,
}

#[derive(Debug, Serialize)]
struct Report {
    latency_ms_median: f64,
    latency_ms_p95: f64,
    latency_ms_max: f64,
    jogs_moved: usize,
    jogs: usize,
    camera_images_per_sec: f64,
    redraw: Vec<Redraw>,
}

/// Counts the bytes a terminal would be sent.
struct Counter(Rc<Cell<u64>>);

impl Write for Counter {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0.set(self.0.get() + buf.len() as u64);
        Ok(buf.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// Runs `lfd bench record`.
///
/// # Errors
/// A simulator that does not start, or one that never moves the arm.
pub fn run(args: &RecordArgs) -> Result<()> {
    if !(args.secs > 0.0 && args.secs <= 600.0) {
        return Err(crate::cli_error::UsageError(format!("--secs {}: 0 to 600 seconds expected", args.secs)).into());
    }
    let dir = tempfile::tempdir().context("making a scratch library")?;
    let library = Library::new(dir.path());
    let sim = SimThread::start(Start {
        library: library.clone(),
        model: ROPE_MODEL.into(),
        config: TransferConfig::default(),
        sink: Sink::Off,
        scene: TestScene::Generate { step: RopeStep::NoCrossing, seed: 1 },
    })?;
    let mut app = App::new(library, Keymap::default(), (RopeStep::NoCrossing, 1));
    let pr2 = Pr2::builtin()?;
    // Until the scene is built and the camera has been seen.
    pump_until(&mut app, &sim, Duration::from_mins(1), |a| {
        a.camera.is_some() && a.scene.as_ref().is_some_and(|s| !s.1)
    })?;
    let mut latencies = Vec::new();
    for k in 0..args.jogs {
        let key = if k % 2 == 0 { 'w' } else { 's' };
        app.latency = None;
        for r in app.update(AppEvent::Key(KeyEvent::new(KeyCode::Char(key), KeyModifiers::NONE))) {
            sim.requests.send(r).context("the simulator stopped")?;
        }
        if pump_until(&mut app, &sim, Duration::from_secs(2), |a| a.latency.is_some()).is_ok()
            && let Some(l) = app.latency
        {
            latencies.push(l.as_secs_f64() * 1e3);
        }
        pump(&mut app, &sim, Duration::from_millis(300));
    }
    if latencies.is_empty() {
        bail!("no jog moved the arm");
    }
    latencies.sort_by(f64::total_cmp);
    let quantile = |q: f64| latencies[((latencies.len() - 1) as f64 * q).round() as usize];
    let mut redraw = Vec::new();
    let mut camera_hz = Vec::new();
    for (columns, rows) in [(80, 24), (160, 48)] {
        let area = Rect::new(0, 0, columns, rows);
        let mut memory = Terminal::new(TestBackend::new(columns, rows))?;
        let (rate, images) = measure(&mut app, &sim, args.secs, |app| {
            memory.draw(|f| render(app, &pr2, f)).map(|_| ()).map_err(anyhow::Error::from)
        })?;
        camera_hz.push(images);
        redraw.push(Redraw { columns, rows, backend: "test (cells only)", frames_per_sec: rate, bytes_per_image: 0.0 });
        let sent = Rc::new(Cell::new(0));
        let mut terminal = Terminal::with_options(
            CrosstermBackend::new(Counter(Rc::clone(&sent))),
            TerminalOptions { viewport: Viewport::Fixed(area) },
        )?;
        let (rate, images) = measure(&mut app, &sim, args.secs, |app| {
            terminal.draw(|f| render(app, &pr2, f)).map(|_| ()).map_err(anyhow::Error::from)
        })?;
        camera_hz.push(images);
        let bytes = worst_case_bytes(&mut app, &pr2, &mut terminal, &sent)?;
        redraw.push(Redraw {
            columns,
            rows,
            backend: "crossterm (escape codes)",
            frames_per_sec: rate,
            bytes_per_image: bytes,
        });
    }
    sim.stop()?;
    let report = Report {
        latency_ms_median: quantile(0.5),
        latency_ms_p95: quantile(0.95),
        latency_ms_max: quantile(1.0),
        jogs_moved: latencies.len(),
        jogs: args.jogs as usize,
        camera_images_per_sec: camera_hz.iter().sum::<f64>() / camera_hz.len() as f64,
        redraw,
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!(
            "key press to arm motion: median {:.0} ms, p95 {:.0} ms, max {:.0} ms ({} of {} jogs moved)",
            report.latency_ms_median, report.latency_ms_p95, report.latency_ms_max, report.jogs_moved, report.jogs
        );
        println!("camera images reaching the screen: {:.1} per second", report.camera_images_per_sec);
        for r in &report.redraw {
            println!(
                "redraw {}x{} {}: {:.0} frames/s{}",
                r.columns,
                r.rows,
                r.backend,
                r.frames_per_sec,
                if r.bytes_per_image > 0.0 {
                    format!(", {:.1} kB when every camera cell changes", r.bytes_per_image / 1e3)
                } else {
                    String::new()
                }
            );
        }
    }
    Ok(())
}

/// Bytes a redraw sends when every cell of the camera changes: the last image and its
/// negative, one after the other.
fn worst_case_bytes(
    app: &mut App,
    pr2: &Pr2,
    terminal: &mut Terminal<CrosstermBackend<Counter>>,
    sent: &Rc<Cell<u64>>,
) -> Result<f64> {
    let Some(image) = app.camera.clone() else { bail!("no camera image to draw") };
    let negative = Arc::new(CameraImage { rgb: image.rgb.iter().map(|v| 255 - v).collect(), ..(*image).clone() });
    let frames = 50;
    let before = sent.get();
    for k in 0..frames {
        app.camera = Some(if k % 2 == 0 { Arc::clone(&negative) } else { Arc::clone(&image) });
        terminal.draw(|f| render(app, pr2, f))?;
    }
    app.camera = Some(image);
    Ok((sent.get() - before) as f64 / f64::from(frames))
}

/// Redraws as fast as it can for `secs` while the simulator's updates keep coming;
/// returns redraws and camera images per second.
fn measure(app: &mut App, sim: &SimThread, secs: f64, mut draw: impl FnMut(&App) -> Result<()>) -> Result<(f64, f64)> {
    let start = Instant::now();
    let (mut frames, mut images) = (0u32, 0u32);
    while start.elapsed().as_secs_f64() < secs {
        images += pump(app, sim, Duration::ZERO);
        draw(app)?;
        frames += 1;
    }
    let elapsed = start.elapsed().as_secs_f64();
    Ok((f64::from(frames) / elapsed, f64::from(images) / elapsed))
}

/// Feeds the simulator's updates to the app for `wait`; returns how many were camera
/// images.
fn pump(app: &mut App, sim: &SimThread, wait: Duration) -> u32 {
    let until = Instant::now() + wait;
    let mut images = 0;
    loop {
        while let Ok(update) = sim.updates.try_recv() {
            images += u32::from(matches!(update, Update::Camera(_)));
            app.update(AppEvent::Sim(update));
        }
        if Instant::now() >= until {
            return images;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// Feeds updates until `done` holds or `timeout` passes.
fn pump_until(app: &mut App, sim: &SimThread, timeout: Duration, done: impl Fn(&App) -> bool) -> Result<()> {
    let until = Instant::now() + timeout;
    while !done(app) {
        match sim.updates.recv_timeout(until.saturating_duration_since(Instant::now())) {
            Ok(update) => {
                app.update(AppEvent::Sim(update));
            }
            Err(_) => bail!("the simulator did not answer within {timeout:?}"),
        }
    }
    Ok(())
}

//! `lfd bench record`: the terminal recorder's redraw rate while the simulator runs, and
//! how long a key press takes to start the arm moving, measured through the real app
//! (key map, update, simulator thread, PyBullet) with the screen drawn into memory.

use std::cell::Cell;
use std::io::Write;
use std::rc::Rc;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use lfd_demos::Library;
use lfd_robot::pr2::Pr2;
use ratatui::backend::{CrosstermBackend, TestBackend};
use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use ratatui::layout::Rect;
use ratatui::{Terminal, TerminalOptions, Viewport};
use serde::Serialize;

use super::synthesize::ROPE_MODEL;
use crate::pipeline::config::TransferConfig;
use crate::pipeline::viz::Sink;
use crate::tui::app::{App, AppEvent};
use crate::tui::keys::Keymap;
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
    bytes_per_frame: f64,
}

#[derive(Debug, Serialize)]
struct Report {
    latency_ms_median: f64,
    latency_ms_p95: f64,
    latency_ms_max: f64,
    jogs_moved: usize,
    jogs: usize,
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
        scene: (1, 1),
    })?;
    let mut app = App::new(library, Keymap::default(), (1, 1));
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
    for (columns, rows) in [(80, 24), (160, 48)] {
        let area = Rect::new(0, 0, columns, rows);
        let mut memory = Terminal::new(TestBackend::new(columns, rows))?;
        let rate = measure(&mut app, &sim, args.secs, |app| {
            memory.draw(|f| render(app, &pr2, f)).map(|_| ()).map_err(anyhow::Error::from)
        })?;
        redraw.push(Redraw { columns, rows, backend: "test (cells only)", frames_per_sec: rate, bytes_per_frame: 0.0 });
        let sent = Rc::new(Cell::new(0));
        let mut terminal = Terminal::with_options(
            CrosstermBackend::new(Counter(Rc::clone(&sent))),
            TerminalOptions { viewport: Viewport::Fixed(area) },
        )?;
        let rate = measure(&mut app, &sim, args.secs, |app| {
            terminal.draw(|f| render(app, &pr2, f)).map(|_| ()).map_err(anyhow::Error::from)
        })?;
        let frames = rate * args.secs;
        let bytes = sent.get() as f64 / frames.max(1.0);
        redraw.push(Redraw {
            columns,
            rows,
            backend: "crossterm (escape codes)",
            frames_per_sec: rate,
            bytes_per_frame: bytes,
        });
    }
    sim.stop();
    let report = Report {
        latency_ms_median: quantile(0.5),
        latency_ms_p95: quantile(0.95),
        latency_ms_max: quantile(1.0),
        jogs_moved: latencies.len(),
        jogs: args.jogs as usize,
        redraw,
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!(
            "key press to arm motion: median {:.0} ms, p95 {:.0} ms, max {:.0} ms ({} of {} jogs moved)",
            report.latency_ms_median, report.latency_ms_p95, report.latency_ms_max, report.jogs_moved, report.jogs
        );
        for r in &report.redraw {
            println!(
                "redraw {}x{} {}: {:.0} frames/s{}",
                r.columns,
                r.rows,
                r.backend,
                r.frames_per_sec,
                if r.bytes_per_frame > 0.0 { format!(", {:.0} bytes/frame", r.bytes_per_frame) } else { String::new() }
            );
        }
    }
    Ok(())
}

/// Redraws as fast as it can for `secs` while the simulator's updates keep coming.
fn measure(app: &mut App, sim: &SimThread, secs: f64, mut draw: impl FnMut(&App) -> Result<()>) -> Result<f64> {
    let start = Instant::now();
    let mut frames = 0u32;
    while start.elapsed().as_secs_f64() < secs {
        pump(app, sim, Duration::ZERO);
        draw(app)?;
        frames += 1;
    }
    Ok(f64::from(frames) / start.elapsed().as_secs_f64())
}

/// Feeds the simulator's updates to the app for `wait`.
fn pump(app: &mut App, sim: &SimThread, wait: Duration) {
    let until = Instant::now() + wait;
    loop {
        while let Ok(update) = sim.updates.try_recv() {
            app.update(AppEvent::Sim(update));
        }
        if Instant::now() >= until {
            return;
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

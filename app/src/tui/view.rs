//! Drawing the recorder: a header with the tabs, the screen, the log and the keys. Reads
//! the state, never changes it.

use std::fmt::Write as _;

use lfd_robot::pr2::{Arm, Pr2};
use lfd_robot::teleop::JogFrame;
use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Borders, Clear, Gauge, Paragraph, Row, Table, Wrap};

use super::app::{App, FORM_FIELDS, Modal, STEPS, Scoring, Screen};
use super::image::CameraView;
use super::keys::{Action, Scope};
use super::messages::{Level, PlaybackState, Recording, holding};
use crate::cmd::demos::utc;

/// The smallest terminal the recorder draws in.
pub const MIN_SIZE: (u16, u16) = (80, 24);

/// Draws `app` into `frame`.
pub fn render(app: &App, pr2: &Pr2, frame: &mut Frame) {
    let area = frame.area();
    if area.width < MIN_SIZE.0 || area.height < MIN_SIZE.1 {
        // A question open behind the message is asked here, since its box cannot be
        // drawn; while it is open, keys answer it.
        let then = match app.modal {
            Some(Modal::Quit) => "Unsaved recording. Quit and discard it? y yes, n no".to_owned(),
            Some(_) => "A dialog is open behind this: enlarge the terminal to see it.".to_owned(),
            None => format!("Enlarge it, or press {} to quit.", app.keys.key_of(Scope::Global, Action::Quit)),
        };
        let text = format!(
            "The terminal is {}x{}: lfd record needs at least {}x{}. {then}",
            area.width, area.height, MIN_SIZE.0, MIN_SIZE.1
        );
        frame.render_widget(Paragraph::new(text).wrap(Wrap { trim: true }), area);
        return;
    }
    let [header, body, log, help] =
        Layout::vertical([Constraint::Length(1), Constraint::Min(10), Constraint::Length(4), Constraint::Length(2)])
            .areas(area);
    render_header(app, frame, header);
    match app.screen {
        Screen::Record => render_record(app, pr2, frame, body),
        Screen::Library => render_library(app, frame, body),
        Screen::Transfer => render_transfer(app, frame, body),
    }
    render_log(app, frame, log);
    render_help(app, frame, help);
    if let Some(modal) = &app.modal {
        render_modal(modal, frame, body);
    }
}

fn render_header(app: &App, frame: &mut Frame, area: Rect) {
    let mut spans = vec![Span::styled(" lfd ", Style::new().add_modifier(Modifier::BOLD))];
    for (k, screen) in Screen::ALL.iter().enumerate() {
        let style = if *screen == app.screen {
            Style::new().add_modifier(Modifier::REVERSED | Modifier::BOLD)
        } else {
            Style::new()
        };
        spans.push(Span::styled(format!(" {} {} ", k + 1, screen.title()), style));
    }
    let scene = match &app.scene {
        Some((origin, true)) => format!("building {origin}"),
        Some((origin, false)) => origin.clone(),
        None => "starting the simulator".into(),
    };
    let sim = app.robot.as_ref().map_or_else(|| "-".into(), |r| format!("{:.1} s", r.sim_secs));
    let fps = app.fps.map_or_else(|| "-".into(), |f| format!("{f:.0}"));
    let latency = app.latency.map_or_else(|| "-".into(), |l| format!("{} ms", l.as_millis()));
    let status = format!(" {scene} | {sim} | {fps} fps | key {latency} ");
    let used: usize = spans.iter().map(Span::width).sum();
    let pad = usize::from(area.width).saturating_sub(used + status.chars().count());
    spans.push(Span::raw(" ".repeat(pad)));
    spans.push(Span::styled(status, Style::new().fg(Color::Cyan)));
    frame.render_widget(Line::from(spans), area);
}

fn camera(app: &App, frame: &mut Frame, area: Rect, title: &str) {
    let block = Block::bordered().title(format!(" {title} "));
    let inner = block.inner(area);
    frame.render_widget(block, area);
    match &app.camera {
        Some(image) => frame.render_widget(CameraView { image, truecolor: app.truecolor }, inner),
        None => frame.render_widget(Paragraph::new("waiting for the camera"), inner),
    }
}

fn render_record(app: &App, pr2: &Pr2, frame: &mut Frame, area: Rect) {
    let [left, right] = Layout::horizontal([Constraint::Percentage(50), Constraint::Percentage(50)]).areas(area);
    camera(app, frame, left, "head camera");
    let (metres, degrees) = STEPS[app.step_index];
    let frame_name = if app.frame == JogFrame::World { "world" } else { "tool" };
    let mut lines = vec![Line::from(format!(
        "{} arm | {frame_name} frame | {:.0} mm, {degrees} deg",
        app.arm.name(),
        metres * 1e3
    ))];
    match app.robot.as_ref() {
        Some(robot) => {
            let arm = &robot.arms[usize::from(app.arm == Arm::Right)];
            let t = arm.tool.translation.vector;
            let (roll, pitch, yaw) = arm.tool.rotation.euler_angles();
            lines.push(Line::from(format!("tool x {:+.3} y {:+.3} z {:+.3} m", t.x, t.y, t.z)));
            lines.push(Line::from(format!(
                "     roll {:+.0} pitch {:+.0} yaw {:+.0} deg",
                roll.to_degrees(),
                pitch.to_degrees(),
                yaw.to_degrees()
            )));
            let held = arm.held.map_or_else(|| "holds nothing".into(), holding);
            lines.push(Line::from(format!("gripper {:.0} mm, {held}", arm.gripper_m * 1e3)));
            for (joint, q) in pr2.arm(app.arm).joints.iter().zip(&arm.joints) {
                lines.push(joint_line(&joint.name, *q, joint.limits.as_ref().map(|l| (l.lower, l.upper))));
            }
        }
        None => lines.push(Line::from("waiting for the simulator")),
    }
    lines.extend(recording_lines(&app.recording));
    frame.render_widget(Paragraph::new(lines).block(Block::bordered().title(" robot ")), right);
}

/// `shoulder_pan  +12.3 [----|-----]`: degrees and where in its limits (red near one).
fn joint_line(name: &str, q: f64, limits: Option<(f64, f64)>) -> Line<'static> {
    let short = name.trim_start_matches("l_").trim_start_matches("r_").trim_end_matches("_joint");
    let bar = match limits {
        Some((lo, hi)) if hi > lo => {
            let width = 10usize;
            let at = (((q - lo) / (hi - lo)).clamp(0.0, 1.0) * (width - 1) as f64).round() as usize;
            let near = (q - lo).min(hi - q) < 0.05 * (hi - lo);
            let text: String = (0..width).map(|k| if k == at { '|' } else { '-' }).collect();
            let style = if near { Style::new().fg(Color::Red) } else { Style::new() };
            Span::styled(format!("[{text}]"), style)
        }
        _ => Span::raw("[continuous]"),
    };
    Line::from(vec![Span::raw(format!("{short:<15}{:+7.1} ", q.to_degrees())), bar])
}

/// The recording's state: what, then how long.
fn recording_lines(recording: &Recording) -> Vec<Line<'static>> {
    let (style, head, tail) = match recording {
        Recording::Idle => return vec![Line::from("not recording")],
        Recording::Active { id, elapsed_secs, frames, marks } => (
            Style::new().fg(Color::Red).add_modifier(Modifier::BOLD),
            format!("REC {id}"),
            format!("{elapsed_secs:.1} s, {frames} frames, {} segments", marks + 1),
        ),
        Recording::Stopped { id, elapsed_secs, frames, .. } => (
            Style::new().fg(Color::Yellow),
            format!("STOPPED {id}"),
            format!("{elapsed_secs:.1} s, {frames} frames: unsaved"),
        ),
    };
    vec![Line::from(Span::styled(head, style)), Line::from(Span::styled(tail, style))]
}

fn render_library(app: &App, frame: &mut Frame, area: Rect) {
    let (list, side) = if app.playback.is_some() || app.details {
        let [a, b] = Layout::horizontal([Constraint::Percentage(58), Constraint::Percentage(42)]).areas(area);
        (a, Some(b))
    } else {
        (area, None)
    };
    let [table_area, bar] = Layout::vertical([Constraint::Min(3), Constraint::Length(1)]).areas(list);
    let rows = app.entries.iter().map(|e| {
        vec![
            e.info.id.clone(),
            format!("{}/{}", e.info.task, e.info.step),
            utc(e.info.created_unix_ns)[..16].to_owned(),
            format!("{:.1}", e.duration_ns as f64 * 1e-9),
            e.info.source.name().to_owned(),
            e.info.step.clone(),
        ]
    });
    let mut title = format!(" demos: {} ", app.entries.len());
    if app.partials > 0 {
        let recovers = app.keys.key_of(Scope::Library, Action::Recover);
        let _ = write!(title, "| {} cut short ({recovers} recovers) ", app.partials);
    }
    if app.unreadable > 0 {
        let _ = write!(title, "| {} unreadable ", app.unreadable);
    }
    let mut state = ratatui::widgets::TableState::new().with_selected(Some(app.selected));
    // Narrow (beside a side pane): id, step and length only.
    let (header, widths): (Vec<&str>, Vec<Constraint>) = if table_area.width >= 70 {
        (
            vec!["id", "task/step", "date (UTC)", "s", "source"],
            vec![
                Constraint::Min(16),
                Constraint::Length(16),
                Constraint::Length(16),
                Constraint::Length(5),
                Constraint::Length(8),
            ],
        )
    } else {
        (vec!["id", "step", "s"], vec![Constraint::Min(16), Constraint::Length(4), Constraint::Length(5)])
    };
    let rows = rows.map(|r| {
        if header.len() == 3 { Row::new([r[0].clone(), r[5].clone(), r[3].clone()]) } else { Row::new(r[..5].to_vec()) }
    });
    let table = Table::new(rows, widths)
        .header(Row::new(header).style(Style::new().add_modifier(Modifier::BOLD)))
        .row_highlight_style(Style::new().add_modifier(Modifier::REVERSED))
        .block(Block::bordered().title(title));
    frame.render_stateful_widget(table, table_area, &mut state);
    render_playback_bar(app.playback.as_ref(), frame, bar);
    if let Some(side) = side {
        if app.playback.is_some() {
            camera(app, frame, side, "playback");
        } else if let Some(e) = app.entries.get(app.selected) {
            let lines = vec![
                Line::from(format!("id      {}", e.info.id)),
                Line::from(format!("task    {} step {}", e.info.task, e.info.step)),
                Line::from(format!("created {}", utc(e.info.created_unix_ns))),
                Line::from(format!("source  {}", e.info.source.name())),
                Line::from(format!("length  {:.2} s, {} messages", e.duration_ns as f64 * 1e-9, e.messages)),
                Line::from(format!("size    {:.1} kB", e.size as f64 / 1e3)),
                Line::from(format!("scene   {}", e.info.origin.as_deref().unwrap_or("not generated"))),
                Line::from(format!("file    {}", e.path.display())),
                Line::from(format!("notes   {}", e.info.notes)),
            ];
            frame.render_widget(
                Paragraph::new(lines).wrap(Wrap { trim: false }).block(Block::bordered().title(" details ")),
                side,
            );
        }
    }
}

fn render_playback_bar(playback: Option<&PlaybackState>, frame: &mut Frame, area: Rect) {
    let Some(p) = playback else {
        frame.render_widget(Line::from(" no playback"), area);
        return;
    };
    let ratio = if p.duration_secs > 0.0 { (p.elapsed_secs / p.duration_secs).clamp(0.0, 1.0) } else { 1.0 };
    // The title last: a narrow bar cuts it, not the times.
    let label = format!(
        "{} {:.1} / {:.1} s x{} {}",
        if p.paused { "paused" } else { "playing" },
        p.elapsed_secs,
        p.duration_secs,
        p.speed,
        p.title
    );
    frame.render_widget(Gauge::default().ratio(ratio).label(label).gauge_style(Style::new().fg(Color::Blue)), area);
}

fn render_transfer(app: &App, frame: &mut Frame, area: Rect) {
    let [left, right] = Layout::horizontal([Constraint::Percentage(45), Constraint::Percentage(55)]).areas(area);
    let [cam, bar] = Layout::vertical([Constraint::Min(3), Constraint::Length(1)]).areas(left);
    camera(app, frame, cam, "test scene");
    render_playback_bar(app.playback.as_ref(), frame, bar);
    let t = &app.transfer;
    let mut lines = vec![
        Line::from(format!(
            "scene {} | prior {}{}",
            t.scene.describe(),
            if t.no_prior { "off" } else { "on" },
            if t.running { " | running" } else { "" }
        )),
        Line::from(""),
    ];
    lines.extend(t.progress.iter().rev().take(3).rev().map(|p| Line::from(format!("- {p}"))));
    if let Some(scoring) = &t.scoring {
        lines.push(Line::from(scoring_bar(scoring, usize::from(right.width.saturating_sub(2)))));
    }
    if !t.ranking.is_empty() {
        lines.push(Line::from(Span::styled(
            "   demo                  score  appear.",
            Style::new().add_modifier(Modifier::BOLD),
        )));
        for (k, r) in t.ranking.iter().take(6).enumerate() {
            let chosen = t.chosen.as_deref() == Some(r.id.as_str());
            let appearance = r.appearance.map_or_else(|| "     -".into(), |a| format!("{a:6.3}"));
            let estimate = if r.exact { ' ' } else { '~' };
            let text = format!(
                "{}{:>2} {:<20} {:6.3}{estimate}{appearance}",
                if chosen { ">" } else { " " },
                k + 1,
                r.id,
                r.score
            );
            let style = if chosen { Style::new().add_modifier(Modifier::BOLD) } else { Style::new() };
            lines.push(Line::from(Span::styled(text, style)));
        }
        if t.ranking.iter().any(|r| !r.exact) {
            lines.push(Line::from(Span::styled("   ~ screening estimate", Style::new().fg(Color::DarkGray))));
        }
    }
    if let Some((text, success)) = &t.outcome {
        let color = if *success { Color::Green } else { Color::Red };
        lines.push(Line::from(Span::styled(text.clone(), Style::new().fg(color))));
    }
    frame.render_widget(
        Paragraph::new(lines).wrap(Wrap { trim: false }).block(Block::bordered().title(" transfer ")),
        right,
    );
}

/// `ranking [#####.....] screen 25/40 exact 2/5` in `width` columns.
fn scoring_bar(s: &Scoring, width: usize) -> String {
    let (done, of) = s.done();
    let screened = if s.screen > 0 { format!("screen {}/{} ", s.screened, s.screen) } else { String::new() };
    let counts = format!("{screened}exact {}/{}", s.registered, s.exact);
    let cells = width.saturating_sub("ranking [] ".len() + counts.len()).min(20);
    let full = (done * cells).checked_div(of).unwrap_or(cells).min(cells);
    format!("ranking [{}{}] {counts}", "#".repeat(full), ".".repeat(cells - full))
}

fn render_log(app: &App, frame: &mut Frame, area: Rect) {
    let lines: Vec<Line> = app
        .log
        .iter()
        .rev()
        .take(usize::from(area.height.saturating_sub(1)))
        .rev()
        .map(|(level, text)| match level {
            Level::Info => Line::from(text.clone()),
            Level::Error => Line::from(Span::styled(text.clone(), Style::new().fg(Color::Red))),
        })
        .collect();
    frame.render_widget(Paragraph::new(lines).block(Block::new().borders(Borders::TOP).title(" log ")), area);
}

fn render_help(app: &App, frame: &mut Frame, area: Rect) {
    let k = |scope, action| app.keys.key_of(scope, action);
    let g = |action| k(Scope::Global, action);
    let tail = format!("{} screens {} quit", g(Action::NextScreen), g(Action::Quit));
    let lines = match app.screen {
        Screen::Record => {
            let r = |action| k(Scope::Record, action);
            let jog = |axis, rotate| {
                use super::keys::JogAxis;
                let plus = r(Action::Jog(JogAxis { axis, rotate, sign: 1 }));
                let minus = r(Action::Jog(JogAxis { axis, rotate, sign: -1 }));
                format!("{plus}/{minus}")
            };
            vec![
                format!(
                    "{} x {} y {} z {} roll {} pitch {} yaw {} frame {}{} step {} grip {} arm {} home",
                    jog(0, false),
                    jog(1, false),
                    jog(2, false),
                    jog(0, true),
                    jog(1, true),
                    jog(2, true),
                    r(Action::ToggleFrame),
                    r(Action::StepDown),
                    r(Action::StepUp),
                    r(Action::Gripper),
                    r(Action::SwitchArm),
                    r(Action::Home)
                ),
                format!(
                    "{} rec {} mark {} save {} discard {} reset {} new {} step {tail}",
                    r(Action::Record),
                    r(Action::Mark),
                    r(Action::Save),
                    r(Action::Discard),
                    r(Action::ResetScene),
                    r(Action::RandomScene),
                    r(Action::SceneStep)
                ),
            ]
        }
        Screen::Library => vec![
            format!(
                "{}/{} select  {} details  {} play  {} delete  {} recover  {tail}",
                k(Scope::Library, Action::Up),
                k(Scope::Library, Action::Down),
                k(Scope::Library, Action::Details),
                k(Scope::Library, Action::Play),
                k(Scope::Library, Action::Delete),
                k(Scope::Library, Action::Recover)
            ),
            playback_help(app),
        ],
        Screen::Transfer => vec![
            format!(
                "{} new scene  {} pick  {} step  {} prior  {} run transfer  {tail}",
                k(Scope::Transfer, Action::NewTestScene),
                k(Scope::Transfer, Action::PickScene),
                k(Scope::Transfer, Action::SceneStep),
                k(Scope::Transfer, Action::TogglePrior),
                k(Scope::Transfer, Action::RunTransfer)
            ),
            playback_help(app),
        ],
    };
    let style = Style::new().fg(Color::DarkGray);
    frame.render_widget(Paragraph::new(lines.into_iter().map(Line::from).collect::<Vec<_>>()).style(style), area);
}

fn playback_help(app: &App) -> String {
    let p = |action| app.keys.key_of(Scope::Playback, action);
    format!(
        "playback: {} pause  {} step  {}/{} speed  {}/{} seek  {} stop",
        p(Action::Pause),
        p(Action::StepOnce),
        p(Action::Slower),
        p(Action::Faster),
        p(Action::SeekBack),
        p(Action::SeekForward),
        p(Action::Stop)
    )
}

fn render_modal(modal: &Modal, frame: &mut Frame, body: Rect) {
    let (title, lines) = match modal {
        Modal::Save { fields, focus } => {
            let mut lines: Vec<Line> = FORM_FIELDS
                .iter()
                .zip(fields)
                .enumerate()
                .map(|(k, (name, value))| {
                    let cursor = if k == *focus { "_" } else { "" };
                    let style = if k == *focus { Style::new().add_modifier(Modifier::BOLD) } else { Style::new() };
                    Line::from(Span::styled(format!("{name:>6}: {value}{cursor}"), style))
                })
                .collect();
            lines.push(Line::from(""));
            lines.push(Line::from("tab next field | enter on notes saves | esc cancels"));
            (" save the recording ", lines)
        }
        Modal::Discard => (" discard ", vec![Line::from("Discard the stopped recording? y yes, n no")]),
        Modal::Delete(id) => (" delete ", vec![Line::from(format!("Move {id} to the trash? y yes, n no"))]),
        Modal::Quit => (" quit ", vec![Line::from("Unsaved recording. Quit and discard it? y yes, n no")]),
        Modal::Scene(text) => (
            " pick a test scene ",
            vec![
                Line::from(Span::styled(format!("scene: {text}_"), Style::new().add_modifier(Modifier::BOLD))),
                Line::from(""),
                Line::from("rope:STEP:SEED, or a directory from `lfd scene generate`"),
                Line::from("enter picks | esc cancels"),
            ],
        ),
    };
    let width = body.width.min(64);
    let height = (lines.len() as u16 + 2).min(body.height);
    let area = Rect::new(body.x + (body.width - width) / 2, body.y + (body.height - height) / 2, width, height);
    frame.render_widget(Clear, area);
    frame.render_widget(Paragraph::new(lines).wrap(Wrap { trim: false }).block(Block::bordered().title(title)), area);
}

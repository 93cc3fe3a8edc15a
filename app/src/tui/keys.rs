//! What each key does: actions by screen, the default bindings, and bindings read from a
//! TOML file (`docs/keys.toml` lists every action with its default).

use std::collections::BTreeMap;
use std::fmt::{self, Write as _};
use std::path::Path;

use anyhow::{Context, Result, bail};
use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyModifiers};

/// The keymaps' sections: global keys work on every screen, the others on theirs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Scope {
    /// Every screen.
    Global,
    /// The record screen.
    Record,
    /// The library screen.
    Library,
    /// The transfer screen.
    Transfer,
    /// Playback, on the library and transfer screens.
    Playback,
}

impl Scope {
    const ALL: [Scope; 5] = [Scope::Global, Scope::Record, Scope::Library, Scope::Transfer, Scope::Playback];

    fn name(self) -> &'static str {
        match self {
            Scope::Global => "global",
            Scope::Record => "record",
            Scope::Library => "library",
            Scope::Transfer => "transfer",
            Scope::Playback => "playback",
        }
    }
}

/// A cartesian jog direction: translation along or rotation about an axis, either sign.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct JogAxis {
    /// 0, 1, 2: x, y, z.
    pub axis: usize,
    /// Rotation instead of translation.
    pub rotate: bool,
    /// +1 or -1.
    pub sign: i8,
}

/// Something a key does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    /// Quit (asks first when a recording is unsaved).
    Quit,
    /// The next screen.
    NextScreen,
    /// The previous screen.
    PreviousScreen,
    /// Jog the active gripper one step.
    Jog(JogAxis),
    /// Jog in the world frame or the tool frame.
    ToggleFrame,
    /// Larger steps.
    StepUp,
    /// Smaller steps.
    StepDown,
    /// Open the gripper if closed, close (grasp) if open.
    Gripper,
    /// Drive the other arm.
    SwitchArm,
    /// Move the active arm home.
    Home,
    /// Start recording, or stop.
    Record,
    /// Mark the start of a new segment of the recording.
    Mark,
    /// Save the stopped recording (asks for task, step and notes).
    Save,
    /// Discard the stopped recording (asks first).
    Discard,
    /// Rebuild the scene from its seed.
    ResetScene,
    /// A new scene from a new seed.
    RandomScene,
    /// The next rope step for new scenes.
    SceneStep,
    /// Selection up.
    Up,
    /// Selection down.
    Down,
    /// Show or hide the selected demo's details.
    Details,
    /// Play the selected demo back in the simulator.
    Play,
    /// Move the selected demo to the trash (asks first).
    Delete,
    /// Turn recordings cut short into demos.
    Recover,
    /// Generate a test scene from a new seed.
    NewTestScene,
    /// Type the test scene: `rope:STEP:SEED` or a stored scene's directory.
    PickScene,
    /// Run the transfer on the test scene.
    RunTransfer,
    /// Turn the appearance prior off or on.
    TogglePrior,
    /// Pause or resume the playback.
    Pause,
    /// Advance a paused playback by one sample (0.05 s).
    StepOnce,
    /// Play faster.
    Faster,
    /// Play slower.
    Slower,
    /// Seek back 1 s.
    SeekBack,
    /// Seek forward 1 s.
    SeekForward,
    /// Stop the playback.
    Stop,
}

/// Every action's name in the TOML file, its scope and its default keys.
fn table() -> Vec<(Scope, &'static str, Action, &'static [&'static str])> {
    let jog = |axis, rotate, sign| Action::Jog(JogAxis { axis, rotate, sign });
    vec![
        (Scope::Global, "quit", Action::Quit, &["q", "ctrl+c"]),
        (Scope::Global, "next_screen", Action::NextScreen, &["tab"]),
        (Scope::Global, "previous_screen", Action::PreviousScreen, &["backtab"]),
        (Scope::Record, "jog_x_plus", jog(0, false, 1), &["w", "up"]),
        (Scope::Record, "jog_x_minus", jog(0, false, -1), &["s", "down"]),
        (Scope::Record, "jog_y_plus", jog(1, false, 1), &["a", "left"]),
        (Scope::Record, "jog_y_minus", jog(1, false, -1), &["d", "right"]),
        (Scope::Record, "jog_z_plus", jog(2, false, 1), &["r", "pageup"]),
        (Scope::Record, "jog_z_minus", jog(2, false, -1), &["f", "pagedown"]),
        (Scope::Record, "roll_plus", jog(0, true, 1), &["u"]),
        (Scope::Record, "roll_minus", jog(0, true, -1), &["o"]),
        (Scope::Record, "pitch_plus", jog(1, true, 1), &["i"]),
        (Scope::Record, "pitch_minus", jog(1, true, -1), &["k"]),
        (Scope::Record, "yaw_plus", jog(2, true, 1), &["j"]),
        (Scope::Record, "yaw_minus", jog(2, true, -1), &["l"]),
        (Scope::Record, "toggle_frame", Action::ToggleFrame, &["t"]),
        (Scope::Record, "step_up", Action::StepUp, &["]"]),
        (Scope::Record, "step_down", Action::StepDown, &["["]),
        (Scope::Record, "gripper", Action::Gripper, &["g"]),
        (Scope::Record, "switch_arm", Action::SwitchArm, &["e"]),
        (Scope::Record, "home", Action::Home, &["h"]),
        (Scope::Record, "record", Action::Record, &["space"]),
        (Scope::Record, "mark", Action::Mark, &["m"]),
        (Scope::Record, "save", Action::Save, &["enter"]),
        (Scope::Record, "discard", Action::Discard, &["x", "backspace"]),
        (Scope::Record, "reset_scene", Action::ResetScene, &["0"]),
        (Scope::Record, "random_scene", Action::RandomScene, &["n"]),
        (Scope::Record, "scene_step", Action::SceneStep, &["1"]),
        (Scope::Library, "up", Action::Up, &["up", "k"]),
        (Scope::Library, "down", Action::Down, &["down", "j"]),
        (Scope::Library, "details", Action::Details, &["enter"]),
        (Scope::Library, "play", Action::Play, &["p"]),
        (Scope::Library, "delete", Action::Delete, &["delete", "d"]),
        (Scope::Library, "recover", Action::Recover, &["R"]),
        (Scope::Transfer, "new_test_scene", Action::NewTestScene, &["n"]),
        (Scope::Transfer, "pick_scene", Action::PickScene, &["s"]),
        (Scope::Transfer, "scene_step", Action::SceneStep, &["1"]),
        (Scope::Transfer, "run_transfer", Action::RunTransfer, &["enter"]),
        (Scope::Transfer, "toggle_prior", Action::TogglePrior, &["a"]),
        (Scope::Playback, "pause", Action::Pause, &["space"]),
        (Scope::Playback, "step_once", Action::StepOnce, &["."]),
        (Scope::Playback, "faster", Action::Faster, &["+", "="]),
        (Scope::Playback, "slower", Action::Slower, &["-"]),
        (Scope::Playback, "seek_back", Action::SeekBack, &["left"]),
        (Scope::Playback, "seek_forward", Action::SeekForward, &["right"]),
        (Scope::Playback, "stop", Action::Stop, &["x", "esc"]),
    ]
}

/// A key with its modifiers. Letters carry their case, so `W` is shift+w.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Chord {
    code: ChordCode,
    ctrl: bool,
    alt: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
enum ChordCode {
    Char(char),
    F(u8),
    Named(&'static str),
}

const NAMED: [(&str, KeyCode); 15] = [
    ("enter", KeyCode::Enter),
    ("esc", KeyCode::Esc),
    ("tab", KeyCode::Tab),
    ("backtab", KeyCode::BackTab),
    ("backspace", KeyCode::Backspace),
    ("delete", KeyCode::Delete),
    ("insert", KeyCode::Insert),
    ("up", KeyCode::Up),
    ("down", KeyCode::Down),
    ("left", KeyCode::Left),
    ("right", KeyCode::Right),
    ("home", KeyCode::Home),
    ("end", KeyCode::End),
    ("pageup", KeyCode::PageUp),
    ("pagedown", KeyCode::PageDown),
];

impl Chord {
    /// The chord of a terminal key event, `None` for keys no binding can name.
    #[must_use]
    pub fn of(event: &KeyEvent) -> Option<Self> {
        let code = match event.code {
            KeyCode::Char(' ') => ChordCode::Named("space"),
            KeyCode::Char(c) => ChordCode::Char(c),
            KeyCode::F(n) => ChordCode::F(n),
            other => ChordCode::Named(NAMED.iter().find(|(_, k)| *k == other)?.0),
        };
        Some(Self {
            code,
            ctrl: event.modifiers.contains(KeyModifiers::CONTROL),
            alt: event.modifiers.contains(KeyModifiers::ALT),
        })
    }

    /// Parses `ctrl+c`, `alt+x`, `W`, `space`, `f5`, `pageup`, ...
    ///
    /// # Errors
    /// An unknown key or modifier.
    pub fn parse(text: &str) -> Result<Self> {
        let mut parts: Vec<&str> = text.split('+').collect();
        // `+` itself is a key.
        if text.ends_with("++") || text == "+" {
            parts.retain(|p| !p.is_empty());
            parts.push("+");
        }
        let Some((key, modifiers)) = parts.split_last() else { bail!("`{text}`: a key expected") };
        let (mut ctrl, mut alt) = (false, false);
        for m in modifiers {
            match m.to_ascii_lowercase().as_str() {
                "ctrl" => ctrl = true,
                "alt" => alt = true,
                other => bail!("`{text}`: modifier `{other}`: ctrl or alt expected (letters carry their case)"),
            }
        }
        let lower = key.to_ascii_lowercase();
        let code = if key.chars().count() == 1 {
            ChordCode::Char(key.chars().next().unwrap_or(' '))
        } else if lower == "space" {
            ChordCode::Named("space")
        } else if let Some(n) =
            lower.strip_prefix('f').and_then(|n| n.parse::<u8>().ok()).filter(|n| (1..=12).contains(n))
        {
            ChordCode::F(n)
        } else if let Some((name, _)) = NAMED.iter().find(|(n, _)| *n == lower) {
            ChordCode::Named(name)
        } else {
            bail!(
                "`{text}`: key `{key}`: a character, space, f1-f12 or one of {}",
                NAMED.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", ")
            );
        };
        Ok(Self { code, ctrl, alt })
    }
}

impl fmt::Display for Chord {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.ctrl {
            write!(f, "ctrl+")?;
        }
        if self.alt {
            write!(f, "alt+")?;
        }
        match self.code {
            ChordCode::Char(c) => write!(f, "{c}"),
            ChordCode::F(n) => write!(f, "f{n}"),
            ChordCode::Named(name) => write!(f, "{name}"),
        }
    }
}

/// The bindings in force.
#[derive(Debug, Clone)]
pub struct Keymap {
    bindings: BTreeMap<(Scope, Chord), Action>,
}

impl Default for Keymap {
    fn default() -> Self {
        let mut bindings = BTreeMap::new();
        for (scope, _, action, keys) in table() {
            for key in keys {
                if let Ok(chord) = Chord::parse(key) {
                    bindings.insert((scope, chord), action);
                }
            }
        }
        Self { bindings }
    }
}

impl Keymap {
    /// The defaults with the bindings of the TOML file at `path` in their place: a
    /// section per scope, `action = "key"` or `action = ["key", ...]`.
    ///
    /// # Errors
    /// An unreadable file, an unknown section, action or key (named with the file), or
    /// two actions of one scope on the same key.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        Self::parse(&text).with_context(|| format!("{}", path.display()))
    }

    fn parse(text: &str) -> Result<Self> {
        let doc: toml::Table = text.parse().context("not TOML")?;
        let entries = table();
        let mut map = Self::default();
        // Every action the file names loses its default keys before any is bound anew, so
        // that a file may swap two actions' keys.
        let mut named: Vec<(Scope, Action, String, Vec<Chord>)> = Vec::new();
        for (section, value) in &doc {
            let Some(scope) = Scope::ALL.iter().copied().find(|s| s.name() == section) else {
                bail!(
                    "section `[{section}]`: one of {} expected",
                    Scope::ALL.iter().map(|s| s.name()).collect::<Vec<_>>().join(", ")
                );
            };
            let Some(actions) = value.as_table() else { bail!("`{section}`: a table of actions expected") };
            for (name, keys) in actions {
                let field = format!("{section}.{name}");
                let Some(&(_, _, action, _)) = entries.iter().find(|(s, n, _, _)| *s == scope && *n == name) else {
                    bail!("`{field}`: no such action in `[{section}]` (see docs/keys.toml)");
                };
                let keys: Vec<&str> = match keys {
                    toml::Value::String(k) => vec![k.as_str()],
                    toml::Value::Array(a) => a
                        .iter()
                        .map(|k| k.as_str().with_context(|| format!("`{field}`: keys are strings")))
                        .collect::<Result<_>>()?,
                    _ => bail!("`{field}`: a key or a list of keys expected"),
                };
                let chords = keys
                    .into_iter()
                    .map(|k| Chord::parse(k).with_context(|| format!("`{field}`")))
                    .collect::<Result<_>>()?;
                named.push((scope, action, field, chords));
            }
        }
        for (scope, action, _, _) in &named {
            map.bindings.retain(|(s, _), a| !(s == scope && a == action));
        }
        for (scope, action, field, chords) in named {
            for chord in chords {
                if let Some(other) = map.bindings.insert((scope, chord), action)
                    && other != action
                {
                    bail!("`{field}`: `{chord}` is bound to another action of `[{}]` too", scope.name());
                }
            }
        }
        Ok(map)
    }

    /// The action of `event` in the first of `scopes` that binds it, falling back to the
    /// global keys.
    #[must_use]
    pub fn action(&self, scopes: &[Scope], event: &KeyEvent) -> Option<Action> {
        let chord = Chord::of(event)?;
        scopes.iter().chain([&Scope::Global]).find_map(|s| self.bindings.get(&(*s, chord))).copied()
    }

    /// The shortest key bound to `action` in `scope`, for the help bar.
    #[must_use]
    pub fn key_of(&self, scope: Scope, action: Action) -> String {
        self.bindings
            .iter()
            .filter(|((s, _), a)| *s == scope && **a == action)
            .map(|((_, chord), _)| chord.to_string())
            .min_by_key(String::len)
            .unwrap_or_else(|| "-".into())
    }
}

/// The defaults as a TOML document (what `docs/keys.toml` holds).
#[must_use]
pub fn default_toml() -> String {
    let mut out = String::from(
        "# lfd record: key bindings. Copy, edit, and pass with `lfd record --keys FILE`.\n\
         # A key is a character (letters carry their case: `W` is shift+w), space, f1-f12,\n\
         # enter, esc, tab, backtab, backspace, delete, insert, up, down, left, right, home,\n\
         # end, pageup or pagedown, with optional `ctrl+` and `alt+` in front.\n",
    );
    let mut last = None;
    for (scope, name, _, keys) in table() {
        if last != Some(scope) {
            let _ = write!(out, "\n[{}]\n", scope.name());
            last = Some(scope);
        }
        let keys: Vec<String> = keys.iter().map(|k| format!("\"{k}\"")).collect();
        let _ = writeln!(out, "{name} = [{}]", keys.join(", "));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(code: KeyCode, modifiers: KeyModifiers) -> KeyEvent {
        KeyEvent::new(code, modifiers)
    }

    #[test]
    fn chords_parse_and_print_back() {
        for text in ["w", "W", "ctrl+c", "alt+x", "space", "f5", "pageup", "+", "ctrl++", "backtab"] {
            assert_eq!(Chord::parse(text).unwrap().to_string(), text);
        }
        for bad in ["shift+w", "f13", "hyper", "", "ctrl+"] {
            assert!(Chord::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn defaults_resolve_by_screen_then_globally() {
        let map = Keymap::default();
        let w = key(KeyCode::Char('w'), KeyModifiers::NONE);
        assert_eq!(map.action(&[Scope::Record], &w), Some(Action::Jog(JogAxis { axis: 0, rotate: false, sign: 1 })));
        assert_eq!(map.action(&[Scope::Library], &w), None);
        let ctrl_c = key(KeyCode::Char('c'), KeyModifiers::CONTROL);
        assert_eq!(map.action(&[Scope::Library], &ctrl_c), Some(Action::Quit));
        let shift_r = key(KeyCode::Char('R'), KeyModifiers::SHIFT);
        assert_eq!(map.action(&[Scope::Library], &shift_r), Some(Action::Recover));
        // No two actions of a scope share a key by default.
        let mut seen = std::collections::BTreeSet::new();
        for (scope, _, _, keys) in table() {
            for k in keys {
                assert!(seen.insert((scope, Chord::parse(k).unwrap())), "{k} twice in {scope:?}");
            }
        }
    }

    #[test]
    fn a_file_rebinds_and_bad_files_name_the_field() {
        let map = Keymap::parse("[record]\njog_x_plus = \"ctrl+w\"\nhome = [\"H\", \"f2\"]\n").unwrap();
        let jog = Action::Jog(JogAxis { axis: 0, rotate: false, sign: 1 });
        assert_eq!(map.action(&[Scope::Record], &key(KeyCode::Char('w'), KeyModifiers::CONTROL)), Some(jog));
        assert_eq!(map.action(&[Scope::Record], &key(KeyCode::Char('w'), KeyModifiers::NONE)), None);
        assert_eq!(map.action(&[Scope::Record], &key(KeyCode::F(2), KeyModifiers::NONE)), Some(Action::Home));
        // Two actions may trade keys, whichever the file names first.
        let minus = Action::Jog(JogAxis { axis: 0, rotate: false, sign: -1 });
        for text in [
            "[record]\njog_x_plus = \"s\"\njog_x_minus = \"w\"\n",
            "[record]\njog_x_minus = \"w\"\njog_x_plus = \"s\"\n",
        ] {
            let swapped = Keymap::parse(text).unwrap();
            assert_eq!(swapped.action(&[Scope::Record], &key(KeyCode::Char('s'), KeyModifiers::NONE)), Some(jog));
            assert_eq!(swapped.action(&[Scope::Record], &key(KeyCode::Char('w'), KeyModifiers::NONE)), Some(minus));
        }
        for (text, expected) in [
            ("[recrod]\nhome = \"h\"\n", "section `[recrod]`"),
            ("[record]\nfly = \"h\"\n", "`record.fly`"),
            ("[record]\nhome = \"shift+h\"\n", "`record.home`"),
            ("[record]\nhome = 3\n", "`record.home`"),
            ("[record]\nhome = \"w\"\n", "`w` is bound to another action"),
        ] {
            let err = format!("{:#}", Keymap::parse(text).unwrap_err());
            assert!(err.contains(expected), "{text}: {err}");
        }
    }

    #[test]
    fn the_documented_defaults_are_the_defaults() {
        let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/keys.toml")).unwrap();
        assert_eq!(doc, default_toml(), "docs/keys.toml is stale: regenerate it with `lfd record --print-keys`");
        let parsed = Keymap::parse(&doc).unwrap();
        assert_eq!(parsed.bindings, Keymap::default().bindings);
    }
}

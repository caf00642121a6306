//! The one key table: every function of the playground, its keys, and the words shown for it
//! in the footer and in the `?` help overlay. Dispatch reads the same table, so the hints and
//! the behaviour cannot drift apart. No function needs Esc alone (tmux delays it): every Esc
//! has a Ctrl+G or letter twin.

use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyModifiers};

/// Where the keyboard focus is; each has its own part of the table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Context {
    /// The panes and the trajectory.
    Main,
    /// The action input line (manual play) or the answer line (you are the model).
    Input,
    /// The prompt editor.
    Editor,
    /// A list to pick from.
    Picker,
    /// The raw request/response viewer.
    Raw,
    /// The help overlay.
    Help,
    /// Keys that work whatever has the focus.
    Everywhere,
}

impl Context {
    pub fn title(self) -> &'static str {
        match self {
            Context::Main => "Playground",
            Context::Input => "Input line",
            Context::Editor => "Prompt editor",
            Context::Picker => "Pickers",
            Context::Raw => "Raw model call",
            Context::Help => "Help",
            Context::Everywhere => "Everywhere",
        }
    }
}

/// Everything a key can do.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Action {
    Quit,
    Help,
    StepEvent,
    StepPhase,
    StepAttempt,
    Run,
    Pause,
    CursorUp,
    CursorDown,
    CursorPageUp,
    CursorPageDown,
    CursorFirst,
    FollowLive,
    Fork,
    EditPrompt,
    RawCall,
    Reveal,
    NextTab,
    PrevTab,
    Restart,
    PickTask,
    PickInstance,
    PickAgent,
    PickModel,
    FocusInput,
    // input line
    Submit,
    Complete,
    HistoryPrev,
    HistoryNext,
    Leave,
    // editor
    SaveRerun,
    ResetPrompt,
    ClearLine,
    DeleteWord,
    // everywhere
    Suspend,
    Redraw,
    // lists and viewers
    Up,
    Down,
    PageUp,
    PageDown,
    Choose,
    Close,
}

/// A key as the table writes it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Key {
    Char(char),
    Ctrl(char),
    Code(KeyCode),
    BackTab,
}

impl Key {
    fn matches(self, ev: &KeyEvent) -> bool {
        let ctrl = ev.modifiers.contains(KeyModifiers::CONTROL);
        let alt = ev.modifiers.contains(KeyModifiers::ALT);
        match self {
            Key::Char(c) => !ctrl && !alt && ev.code == KeyCode::Char(c),
            Key::Ctrl(c) => {
                ctrl && matches!(ev.code, KeyCode::Char(k) if k.eq_ignore_ascii_case(&c))
            }
            Key::Code(code) => !ctrl && !alt && ev.code == code,
            Key::BackTab => ev.code == KeyCode::BackTab,
        }
    }

    pub fn label(self) -> String {
        match self {
            Key::Char(' ') => "Space".to_string(),
            Key::Char(c) => c.to_string(),
            Key::Ctrl(c) => format!("^{}", c.to_ascii_uppercase()),
            Key::BackTab => "S-Tab".to_string(),
            Key::Code(code) => match code {
                KeyCode::Enter => "Enter".to_string(),
                KeyCode::Esc => "Esc".to_string(),
                KeyCode::Tab => "Tab".to_string(),
                KeyCode::Up => "Up".to_string(),
                KeyCode::Down => "Down".to_string(),
                KeyCode::PageUp => "PgUp".to_string(),
                KeyCode::PageDown => "PgDn".to_string(),
                KeyCode::Home => "Home".to_string(),
                KeyCode::End => "End".to_string(),
                KeyCode::F(n) => format!("F{n}"),
                other => format!("{other:?}"),
            },
        }
    }
}

/// One row of the table.
#[derive(Clone, Copy, Debug)]
pub struct Binding {
    pub context: Context,
    pub keys: &'static [Key],
    pub action: Action,
    /// The footer's word for it; empty when it is not in the footer.
    pub short: &'static str,
    /// The help overlay's line.
    pub help: &'static str,
}

use Action as A;
use Context as C;
use KeyCode as K;

const fn b(
    context: Context,
    keys: &'static [Key],
    action: Action,
    short: &'static str,
    help: &'static str,
) -> Binding {
    Binding {
        context,
        keys,
        action,
        short,
        help,
    }
}

/// The table. Order within a context is the footer's order.
pub static BINDINGS: &[Binding] = &[
    b(
        C::Main,
        &[Key::Char('s')],
        A::StepEvent,
        "step",
        "let the episode go one event (a model call or an action)",
    ),
    b(
        C::Main,
        &[Key::Char('p')],
        A::StepPhase,
        "phase",
        "let the episode go to the end of the current phase",
    ),
    b(
        C::Main,
        &[Key::Char('a')],
        A::StepAttempt,
        "attempt",
        "let the episode go to the end of the current attempt",
    ),
    b(
        C::Main,
        &[Key::Char('r')],
        A::Run,
        "run",
        "run to the end without pausing",
    ),
    b(
        C::Main,
        &[Key::Char(' ')],
        A::Pause,
        "pause",
        "pause before the next event",
    ),
    b(
        C::Main,
        &[Key::Code(K::Up), Key::Char('k')],
        A::CursorUp,
        "",
        "move the trajectory cursor to the previous event",
    ),
    b(
        C::Main,
        &[Key::Code(K::Down), Key::Char('j')],
        A::CursorDown,
        "",
        "move the trajectory cursor to the next event",
    ),
    b(
        C::Main,
        &[Key::Code(K::PageUp)],
        A::CursorPageUp,
        "",
        "cursor ten events back",
    ),
    b(
        C::Main,
        &[Key::Code(K::PageDown)],
        A::CursorPageDown,
        "",
        "cursor ten events on",
    ),
    b(
        C::Main,
        &[Key::Code(K::Home), Key::Char('g')],
        A::CursorFirst,
        "",
        "cursor to the first event",
    ),
    b(
        C::Main,
        &[Key::Code(K::End), Key::Char('G')],
        A::FollowLive,
        "",
        "back to the latest event, following the episode",
    ),
    b(
        C::Main,
        &[Key::Char('f')],
        A::Fork,
        "fork",
        "fork: replay up to the cursor's event, then go on live (paused)",
    ),
    b(
        C::Main,
        &[Key::Char('e')],
        A::EditPrompt,
        "edit",
        "edit the prompt template behind the selected model call",
    ),
    b(
        C::Main,
        &[Key::Char('v')],
        A::RawCall,
        "raw",
        "show the raw request and response of the selected model call",
    ),
    b(
        C::Main,
        &[Key::Char('t')],
        A::Reveal,
        "truth",
        "reveal the hidden truth over the environment (toggle)",
    ),
    b(
        C::Main,
        &[Key::Char('i'), Key::Char(':')],
        A::FocusInput,
        "type",
        "type an action (human agent) or an answer (you are the model)",
    ),
    b(
        C::Main,
        &[Key::Code(K::Tab)],
        A::NextTab,
        "tab",
        "next pane tab (narrow terminals)",
    ),
    b(
        C::Main,
        &[Key::BackTab],
        A::PrevTab,
        "",
        "previous pane tab",
    ),
    b(
        C::Main,
        &[Key::Char('R')],
        A::Restart,
        "",
        "start the episode again with the current choices",
    ),
    b(C::Main, &[Key::Char('T')], A::PickTask, "", "pick the task"),
    b(
        C::Main,
        &[Key::Char('I')],
        A::PickInstance,
        "",
        "pick the instance",
    ),
    b(
        C::Main,
        &[Key::Char('A')],
        A::PickAgent,
        "agent",
        "pick the agent",
    ),
    b(
        C::Main,
        &[Key::Char('M')],
        A::PickModel,
        "",
        "pick the model",
    ),
    b(
        C::Main,
        &[Key::Char('?'), Key::Code(K::F(1))],
        A::Help,
        "help",
        "this help",
    ),
    b(
        C::Main,
        &[Key::Char('q'), Key::Ctrl('c')],
        A::Quit,
        "quit",
        "quit (the terminal is restored)",
    ),
    b(
        C::Input,
        &[Key::Code(K::Enter)],
        A::Submit,
        "send",
        "send the line",
    ),
    b(
        C::Input,
        &[Key::Code(K::Tab)],
        A::Complete,
        "complete",
        "complete the action from the valid action forms",
    ),
    b(
        C::Input,
        &[Key::Code(K::Up)],
        A::HistoryPrev,
        "history",
        "previous line from the history",
    ),
    b(
        C::Input,
        &[Key::Code(K::Down)],
        A::HistoryNext,
        "",
        "next line from the history",
    ),
    b(
        C::Input,
        &[Key::Ctrl('g'), Key::Code(K::Esc)],
        A::Leave,
        "leave",
        "leave the input line (the text is kept)",
    ),
    b(
        C::Input,
        &[Key::Ctrl('u')],
        A::ClearLine,
        "",
        "clear the line",
    ),
    b(
        C::Input,
        &[Key::Ctrl('w')],
        A::DeleteWord,
        "",
        "delete the word before the cursor",
    ),
    b(C::Input, &[Key::Ctrl('c')], A::Quit, "", "quit"),
    b(
        C::Editor,
        &[Key::Ctrl('s')],
        A::SaveRerun,
        "save+rerun",
        "save the prompt to your config directory and re-run from the selected call",
    ),
    b(
        C::Editor,
        &[Key::Ctrl('r')],
        A::ResetPrompt,
        "default",
        "reset the prompt to the shipped text (and remove the saved copy)",
    ),
    b(
        C::Editor,
        &[Key::Ctrl('g'), Key::Code(K::Esc)],
        A::Close,
        "close",
        "close the editor without saving",
    ),
    b(C::Editor, &[Key::Ctrl('c')], A::Quit, "", "quit"),
    b(
        C::Picker,
        &[Key::Code(K::Up), Key::Char('k')],
        A::Up,
        "",
        "previous entry",
    ),
    b(
        C::Picker,
        &[Key::Code(K::Down), Key::Char('j')],
        A::Down,
        "",
        "next entry",
    ),
    b(
        C::Picker,
        &[Key::Code(K::Enter)],
        A::Choose,
        "choose",
        "take the entry (the episode restarts)",
    ),
    b(
        C::Picker,
        &[Key::Char('q'), Key::Ctrl('g'), Key::Code(K::Esc)],
        A::Close,
        "close",
        "close the list",
    ),
    b(C::Picker, &[Key::Ctrl('c')], A::Quit, "", "quit"),
    b(
        C::Raw,
        &[Key::Code(K::Up), Key::Char('k')],
        A::Up,
        "",
        "scroll up",
    ),
    b(
        C::Raw,
        &[Key::Code(K::Down), Key::Char('j')],
        A::Down,
        "scroll",
        "scroll down",
    ),
    b(
        C::Raw,
        &[Key::Code(K::PageUp)],
        A::PageUp,
        "",
        "scroll a page up",
    ),
    b(
        C::Raw,
        &[Key::Code(K::PageDown), Key::Char(' ')],
        A::PageDown,
        "page",
        "scroll a page down",
    ),
    b(
        C::Raw,
        &[
            Key::Char('q'),
            Key::Char('v'),
            Key::Ctrl('g'),
            Key::Code(K::Esc),
        ],
        A::Close,
        "close",
        "close the viewer",
    ),
    b(C::Raw, &[Key::Ctrl('c')], A::Quit, "", "quit"),
    b(
        C::Help,
        &[Key::Code(K::Up), Key::Char('k')],
        A::Up,
        "",
        "scroll up",
    ),
    b(
        C::Help,
        &[Key::Code(K::Down), Key::Char('j')],
        A::Down,
        "scroll",
        "scroll down",
    ),
    b(
        C::Help,
        &[
            Key::Char('?'),
            Key::Char('q'),
            Key::Ctrl('g'),
            Key::Code(K::Esc),
        ],
        A::Close,
        "close",
        "close the help",
    ),
    b(C::Help, &[Key::Ctrl('c')], A::Quit, "", "quit"),
    b(
        C::Everywhere,
        &[Key::Ctrl('z')],
        A::Suspend,
        "",
        "suspend to the shell (resume with fg)",
    ),
    b(
        C::Everywhere,
        &[Key::Ctrl('l')],
        A::Redraw,
        "",
        "repaint the whole screen",
    ),
];

/// The action a key has in a context: its own part of the table first, then the keys that
/// work everywhere.
pub fn lookup(context: Context, ev: &KeyEvent) -> Option<Action> {
    let find = |c: Context| {
        BINDINGS
            .iter()
            .filter(|b| b.context == c)
            .find(|b| b.keys.iter().any(|k| k.matches(ev)))
            .map(|b| b.action)
    };
    find(context).or_else(|| find(Context::Everywhere))
}

/// The keys of a binding as the help and footer write them: `s`, `Up/k`.
pub fn keys_label(b: &Binding) -> String {
    b.keys
        .iter()
        .map(|k| k.label())
        .collect::<Vec<_>>()
        .join("/")
}

/// Footer hints for a context: `(keys, word)` pairs, in table order. Only the first key of
/// each binding is shown, to save room.
pub fn footer(context: Context) -> Vec<(String, &'static str)> {
    BINDINGS
        .iter()
        .filter(|b| b.context == context && !b.short.is_empty())
        .map(|b| {
            (
                b.keys.first().map(|k| k.label()).unwrap_or_default(),
                b.short,
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(code: KeyCode) -> KeyEvent {
        KeyEvent::new(code, KeyModifiers::NONE)
    }

    #[test]
    fn lookup_uses_the_table() {
        assert_eq!(lookup(C::Main, &key(K::Char('s'))), Some(A::StepEvent));
        assert_eq!(
            lookup(C::Main, &KeyEvent::new(K::Char('c'), KeyModifiers::CONTROL)),
            Some(A::Quit)
        );
        assert_eq!(lookup(C::Main, &key(K::Char('z'))), None);
        assert_eq!(
            lookup(C::Main, &KeyEvent::new(K::Char('R'), KeyModifiers::SHIFT)),
            Some(A::Restart)
        );
    }

    #[test]
    fn no_binding_needs_esc_alone_and_no_key_is_bound_twice() {
        for b in BINDINGS {
            if b.keys.contains(&Key::Code(K::Esc)) {
                assert!(b.keys.len() > 1, "{:?} needs Esc alone", b.action);
            }
        }
        for (i, x) in BINDINGS.iter().enumerate() {
            for y in &BINDINGS[i + 1..] {
                if x.context == y.context {
                    for k in x.keys {
                        assert!(!y.keys.contains(k), "{k:?} bound twice in {:?}", x.context);
                    }
                }
            }
        }
    }

    #[test]
    fn every_context_can_quit_and_close_or_leave() {
        for c in [C::Main, C::Input, C::Editor, C::Picker, C::Raw, C::Help] {
            let acts: Vec<Action> = BINDINGS
                .iter()
                .filter(|b| b.context == c)
                .map(|b| b.action)
                .collect();
            assert!(acts.contains(&A::Quit), "{c:?}");
            if c != C::Main {
                assert!(
                    acts.contains(&A::Close) || acts.contains(&A::Leave),
                    "{c:?}"
                );
            }
        }
    }

    #[test]
    fn footer_comes_from_the_table() {
        let f = footer(C::Main);
        assert_eq!(f.first(), Some(&("s".to_string(), "step")));
        assert!(f.iter().any(|(k, w)| k == "?" && *w == "help"));
    }
}

//! The keyboard: each key looked up in the key table for the current context, and what each
//! action does (stepping, moving the cursor, pickers, the prompt editor, the input line).

use super::{App, Overlay, PANES, RunState};
use crate::agent::{AgentKind, Granularity};
use crate::trace::{Event, Phase};
use crate::tui::editor::{PromptEditor, prompt_file};
use crate::tui::event::Effect;
use crate::tui::keymap::{self, Action};
use crate::tui::pickers::{Picker, PickerKind};
use crate::tui::theme::Meaning;
use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyModifiers};

impl App {
    pub(super) fn paste(&mut self, s: &str) {
        let s = s.replace("\r\n", "\n").replace('\r', "\n");
        match &mut self.overlay {
            Overlay::Editor(ed) => ed.paste(&s),
            Overlay::None if self.input_focus => self.input.paste(&s),
            _ => {}
        }
    }

    // ----- keys -----

    pub(super) fn key(&mut self, k: KeyEvent) -> Vec<Effect> {
        self.message = None;
        if k.kind == ratatui::crossterm::event::KeyEventKind::Release {
            return Vec::new();
        }
        let ctx = self.context();
        // The application's keys come before the editor's and the input line's.
        match keymap::lookup(ctx, &k) {
            Some(a) => self.act(a),
            None => {
                match &mut self.overlay {
                    Overlay::Editor(ed) => ed.key(k),
                    Overlay::None if self.input_focus => self.type_key(k),
                    _ => {}
                }
                Vec::new()
            }
        }
    }

    pub(super) fn type_key(&mut self, k: KeyEvent) {
        let ctrl = k.modifiers.contains(KeyModifiers::CONTROL);
        match k.code {
            KeyCode::Char(c) if !ctrl => self.input.push(c),
            KeyCode::Backspace => self.input.backspace(),
            _ => {}
        }
    }

    pub(super) fn say(&mut self, text: impl Into<String>, m: Meaning) {
        self.message = Some((text.into(), m));
    }

    pub(super) fn move_cursor(&mut self, to: Option<usize>) {
        let last = self.events.len().saturating_sub(1);
        self.cursor = to.map(|c| c.min(last));
        if self.state != RunState::Recorded && self.cursor == Some(last) {
            self.cursor = None;
        }
        self.refresh_scene();
    }

    /// In a recorded trace, the index after `from` where a step of `by` ends.
    pub(super) fn recorded_step(&self, from: usize, by: Granularity) -> usize {
        let last = self.events.len().saturating_sub(1);
        let key = |e: &Event| -> Option<(Phase, u32)> {
            match e {
                Event::Llm { phase, attempt, .. }
                | Event::Action { phase, attempt, .. }
                | Event::Meta { phase, attempt, .. }
                | Event::Note { phase, attempt, .. } => Some((*phase, *attempt)),
                _ => None,
            }
        };
        if by == Granularity::Event || from >= last {
            return (from + 1).min(last);
        }
        // The phase and attempt being stepped through: the last known at the cursor, or the
        // first one after it.
        let start = self.events[..=from]
            .iter()
            .rev()
            .find_map(key)
            .or_else(|| self.events[from + 1..].iter().find_map(key));
        let Some(start) = start else {
            return last;
        };
        for i in from + 1..last {
            if let Some(here) = key(&self.events[i]) {
                let ends = match by {
                    Granularity::Phase => here != start,
                    _ => here.1 != start.1,
                };
                if ends {
                    return (i - 1).max(from + 1);
                }
            }
        }
        last
    }

    pub(super) fn step(&mut self, by: Granularity) {
        if self.state == RunState::Recorded {
            let from = self.upto();
            let to = self.recorded_step(from, by);
            self.move_cursor(Some(to));
            return;
        }
        match self.control.clone() {
            Some(c) => {
                self.cursor = None;
                self.refresh_scene();
                c.step(by);
                self.state = RunState::Running;
            }
            None => self.say(
                "the episode has ended: R starts it again, f forks",
                Meaning::Warning,
            ),
        }
    }

    pub(super) fn act(&mut self, a: Action) -> Vec<Effect> {
        match a {
            Action::Quit => {
                self.stop_episode();
                return vec![Effect::Quit];
            }
            Action::Help => self.overlay = Overlay::Help { scroll: 0 },
            Action::Suspend => return vec![Effect::Suspend],
            Action::Redraw => return vec![Effect::Redraw],
            Action::ClearLine => self.input.clear(),
            Action::DeleteWord => self.input.delete_word(),
            Action::StepEvent => self.step(Granularity::Event),
            Action::StepPhase => self.step(Granularity::Phase),
            Action::StepAttempt => self.step(Granularity::Attempt),
            Action::Run => {
                if self.state == RunState::Recorded {
                    self.move_cursor(Some(self.events.len().saturating_sub(1)));
                } else if let Some(c) = self.control.clone() {
                    c.run();
                    self.cursor = None;
                    self.state = RunState::Running;
                    self.refresh_scene();
                }
            }
            Action::Pause => {
                if let Some(c) = &self.control {
                    c.pause();
                }
            }
            Action::CursorUp => {
                let c = self.upto().saturating_sub(1);
                self.move_cursor(Some(c));
            }
            Action::CursorDown => {
                let c = self.upto() + 1;
                self.move_cursor(Some(c));
            }
            Action::CursorPageUp => {
                let c = self.upto().saturating_sub(10);
                self.move_cursor(Some(c));
            }
            Action::CursorPageDown => {
                let c = self.upto() + 10;
                self.move_cursor(Some(c));
            }
            Action::CursorFirst => self.move_cursor(Some(0)),
            Action::FollowLive => {
                let last = self.events.len().saturating_sub(1);
                self.move_cursor(if self.state == RunState::Recorded {
                    Some(last)
                } else {
                    None
                });
            }
            Action::Fork => return self.fork(),
            Action::EditPrompt => self.open_editor(),
            Action::RawCall => match self.selected_call() {
                Some(index) => self.overlay = Overlay::Raw { index, scroll: 0 },
                None => self.say("no model call at or before the cursor", Meaning::Warning),
            },
            Action::Reveal => self.reveal = !self.reveal,
            Action::NextTab => self.tab = (self.tab + 1) % PANES.len(),
            Action::PrevTab => self.tab = (self.tab + PANES.len() - 1) % PANES.len(),
            Action::Restart => return self.start(),
            Action::PickTask => self.overlay = Overlay::Picker(Picker::tasks(self.setup.task)),
            Action::PickInstance => {
                self.overlay = Overlay::Picker(Picker::instances(self.setup.instance))
            }
            Action::PickAgent => {
                self.overlay = Overlay::Picker(Picker::agents(self.setup.agent, &self.setup.model))
            }
            Action::PickModel => {
                self.overlay = Overlay::Picker(Picker::models(&self.models, &self.setup.model))
            }
            Action::FocusInput => {
                if self.accepts_input() {
                    self.input_focus = true;
                } else {
                    self.say(
                        "nothing asks for input: pick the human agent (A) or the human model (M)",
                        Meaning::Warning,
                    );
                }
            }
            Action::Submit => self.submit(),
            Action::Complete => {
                let forms = self.action_forms();
                let forms: Vec<&str> = forms.iter().map(String::as_str).collect();
                self.input.complete(&forms);
            }
            Action::HistoryPrev => self.input.history_prev(),
            Action::HistoryNext => self.input.history_next(),
            Action::Leave => self.input_focus = false,
            Action::SaveRerun => return self.save_and_rerun(),
            Action::ResetPrompt => self.reset_prompt(),
            Action::Up => match &mut self.overlay {
                Overlay::Picker(p) => p.up(),
                Overlay::Raw { scroll, .. } | Overlay::Help { scroll } => {
                    *scroll = scroll.saturating_sub(1)
                }
                _ => {}
            },
            Action::Down => match &mut self.overlay {
                Overlay::Picker(p) => p.down(),
                Overlay::Raw { scroll, .. } | Overlay::Help { scroll } => {
                    *scroll = scroll.saturating_add(1)
                }
                _ => {}
            },
            Action::PageUp => {
                if let Overlay::Raw { scroll, .. } = &mut self.overlay {
                    *scroll = scroll.saturating_sub(10);
                }
            }
            Action::PageDown => {
                if let Overlay::Raw { scroll, .. } = &mut self.overlay {
                    *scroll = scroll.saturating_add(10);
                }
            }
            Action::Choose => return self.choose(),
            Action::Close => self.overlay = Overlay::None,
        }
        Vec::new()
    }

    pub(super) fn submit(&mut self) {
        let line = self.input.take();
        if let Some(tx) = &self.answer_tx
            && self.asked.is_some()
        {
            if tx.try_send(line).is_ok() {
                self.asked = None;
                self.input_focus = self.setup.agent == AgentKind::Human;
            } else {
                self.say(
                    "the model call is gone; the answer was not sent",
                    Meaning::Warning,
                );
            }
            return;
        }
        if line.is_empty() {
            return;
        }
        match &self.human_tx {
            Some(tx) => {
                if tx.try_send(line).is_err() {
                    self.say("the episode is not taking actions now", Meaning::Warning);
                }
                self.cursor = None;
            }
            None => self.say("the episode has ended: R plays again", Meaning::Warning),
        }
    }

    pub(super) fn fork(&mut self) -> Vec<Effect> {
        if self.events.len() < 2 && self.state != RunState::Recorded {
            return self.start();
        }
        let upto = self.upto();
        // The events after the header up to and including the cursor are replayed.
        let mut fx = self.launch(Some(upto), Granularity::Event, false);
        self.say(
            format!("forked at event {upto}: replayed, now live and paused"),
            Meaning::Accent,
        );
        fx.shrink_to_fit();
        fx
    }

    pub(super) fn open_editor(&mut self) {
        let Some(index) = self.selected_call() else {
            self.say(
                "no model call at or before the cursor: this agent may not use prompts",
                Meaning::Warning,
            );
            return;
        };
        let Some(Event::Llm { template, .. }) = self.events.get(index) else {
            return;
        };
        let template = template.clone();
        match self.prompts.text(&template) {
            Ok(text) => {
                let ed = PromptEditor::new(&template, text, index);
                self.overlay = Overlay::Editor(Box::new(ed));
            }
            Err(e) => self.say(e.to_string(), Meaning::Failure),
        }
    }

    pub(super) fn save_and_rerun(&mut self) -> Vec<Effect> {
        let Overlay::Editor(ed) = &mut self.overlay else {
            return Vec::new();
        };
        let text = ed.text();
        let template = ed.template.clone();
        let from = ed.from_event;
        if let Err(e) = self.prompts.set(&template, text.clone()) {
            ed.message = Some((e.to_string(), Meaning::Failure));
            return Vec::new();
        }
        let saved = match &self.prompt_dir {
            Some(dir) => {
                let file = prompt_file(dir, &template);
                let write = file
                    .parent()
                    .map_or(Ok(()), std::fs::create_dir_all)
                    .and_then(|()| std::fs::write(&file, &text));
                match write {
                    Ok(()) => format!("prompt saved to {}", file.display()),
                    Err(e) => format!("prompt not saved ({e}); used for this session"),
                }
            }
            None => "no config directory: the prompt is used for this session".to_string(),
        };
        self.overlay = Overlay::None;
        // Replay everything before the edited call, then make it live with the new prompt.
        let fx = self.launch(Some(from.saturating_sub(1)), Granularity::Event, true);
        self.say(
            format!("re-running from event {from}; {saved}"),
            Meaning::Success,
        );
        fx
    }

    pub(super) fn reset_prompt(&mut self) {
        let Overlay::Editor(ed) = &mut self.overlay else {
            return;
        };
        let template = ed.template.clone();
        if let Err(e) = self.prompts.reset(&template) {
            ed.message = Some((e.to_string(), Meaning::Failure));
            return;
        }
        if let Ok(text) = self.prompts.text(&template) {
            ed.set_text(text);
        }
        let removed = self
            .prompt_dir
            .as_ref()
            .map(|d| prompt_file(d, &template))
            .filter(|f| f.exists())
            .map(std::fs::remove_file);
        ed.message = Some((
            match removed {
                Some(Err(e)) => format!("back to the shipped text; the saved copy stays: {e}"),
                Some(Ok(())) => "back to the shipped text; the saved copy is removed".to_string(),
                None => "back to the shipped text".to_string(),
            },
            Meaning::Success,
        ));
    }

    pub(super) fn choose(&mut self) -> Vec<Effect> {
        let Overlay::Picker(p) = std::mem::take(&mut self.overlay) else {
            return Vec::new();
        };
        let Some(value) = p.value().map(str::to_string) else {
            return Vec::new();
        };
        match p.kind {
            PickerKind::Task => {
                if let Ok(t) = value.parse() {
                    self.setup.task = t;
                    self.base_env = None;
                }
            }
            PickerKind::Instance => {
                if let Ok(i) = value.parse() {
                    self.setup.instance = i;
                    self.base_env = None;
                }
            }
            PickerKind::Agent => {
                if let Ok(a) = value.parse() {
                    self.setup.agent = a;
                }
            }
            PickerKind::Model => self.setup.model = value,
        }
        self.start()
    }
}

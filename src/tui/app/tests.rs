//! The app's state machine, driven by events as the loop would drive it.

use super::*;
use crate::agent::Update;
use crate::llm::{Request, Response, Usage};
use crate::trace::{Header, NoteKind, StopReason};
use crate::tui::event::Launch;
use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyModifiers};

fn setup(agent: AgentKind) -> Setup {
    Setup {
        task: TaskId::ArmPerturbed,
        instance: 0,
        agent,
        model: "none".to_string(),
        config: AgentConfig::default(),
    }
}

fn app(agent: AgentKind) -> App {
    let mut a = App::new(
        setup(agent),
        PromptSet::builtin(),
        Theme::parse("t", "").unwrap_or_else(|e| panic!("{e}")),
        Glyphs::ASCII,
    );
    a.prompt_dir = None;
    a
}

fn key(c: char) -> AppEvent {
    AppEvent::Key(KeyEvent::new(KeyCode::Char(c), KeyModifiers::NONE))
}

fn ctrl(c: char) -> AppEvent {
    AppEvent::Key(KeyEvent::new(KeyCode::Char(c), KeyModifiers::CONTROL))
}

fn header() -> Event {
    Event::Header(Header {
        suite: "v1".into(),
        task: "arm/perturbed".into(),
        instance: 0,
        agent: "infoseeker".into(),
        agent_config: Default::default(),
        model: "scripted".into(),
        prompt_hashes: Default::default(),
        program_version: "0".into(),
        max_steps: 100,
        max_attempts: 20,
        wall_clock_ms: None,
        seed: None,
        repeat: 0,
        started_at: String::new(),
    })
}

fn llm(template: &str) -> Event {
    Event::Llm {
        phase: Phase::Seek,
        attempt: 1,
        template: template.into(),
        request: Request::user("the prompt"),
        response: Some(Response {
            text: "{\"Plan\": [\"Check\"]}".into(),
            usage: Usage {
                tokens_in: 3,
                tokens_out: 4,
                estimated: false,
            },
            finish_reason: None,
            latency_ms: 1,
            cached: false,
            retries: 0,
            cost_usd: None,
            warnings: Vec::new(),
        }),
        error: None,
    }
}

fn action(step: u32, a: &str) -> Event {
    Event::Action {
        phase: Phase::Seek,
        attempt: 1,
        step,
        action: a.into(),
        observation: "fine".into(),
        ok: true,
        goal_reached: false,
    }
}

fn feed(a: &mut App, events: Vec<Event>) {
    for (index, event) in events.into_iter().enumerate() {
        let run = a.run;
        a.handle(AppEvent::Episode {
            run,
            update: Update::Event { index, event },
        });
    }
}

fn trace() -> Vec<Event> {
    vec![
        header(),
        Event::Attempt { n: 1 },
        llm("infoseeker/seek_first"),
        action(1, "Check"),
        Event::Note {
            phase: Phase::Plan,
            attempt: 1,
            kind: NoteKind::Plan,
            text: "Move 1 1".into(),
        },
        action(2, "Move 1 1"),
    ]
}

fn launch_of(fx: Vec<Effect>) -> Box<Launch> {
    fx.into_iter()
        .find_map(|f| match f {
            Effect::Start(l) => Some(l),
            _ => None,
        })
        .unwrap_or_else(|| panic!("no episode was started"))
}

#[test]
fn updates_fill_the_trace_and_stale_runs_are_dropped() {
    let mut a = app(AgentKind::Scripted);
    let _ = a.start();
    feed(&mut a, trace());
    assert_eq!(a.events.len(), 6);
    let old = a.run - 1;
    a.handle(AppEvent::Episode {
        run: old,
        update: Update::Event {
            index: 6,
            event: Event::Attempt { n: 9 },
        },
    });
    assert_eq!(a.events.len(), 6);
    assert_eq!(a.scene.last_observation.as_deref(), Some("fine"));
}

#[test]
fn step_keys_release_the_paused_episode() {
    let mut a = app(AgentKind::Scripted);
    let l = launch_of(a.start());
    assert!(l.control.is_paused());
    a.handle(key('s'));
    assert!(!l.control.is_paused());
    a.handle(key(' '));
    assert!(l.control.is_paused());
    a.handle(key('r'));
    assert!(!l.control.is_paused());
}

#[test]
fn cursor_moves_back_and_the_scene_follows() {
    let mut a = app(AgentKind::Scripted);
    let _ = a.start();
    feed(&mut a, trace());
    a.handle(key('k'));
    a.handle(key('k'));
    assert_eq!(a.upto(), 3);
    assert_eq!(a.selected_call(), Some(2));
    a.handle(key('g'));
    assert_eq!(a.upto(), 0);
    assert_eq!(a.scene.last_observation, None);
    a.handle(key('G'));
    assert!(a.following());
}

#[test]
fn fork_replays_up_to_the_cursor() {
    let mut a = app(AgentKind::Scripted);
    let _ = a.start();
    feed(&mut a, trace());
    a.handle(key('k'));
    a.handle(key('k'));
    let l = launch_of(a.handle(key('f')));
    let (events, n) = l.replay.unwrap_or_else(|| panic!("no replay"));
    assert_eq!(n, 3);
    assert_eq!(events.len(), 6);
    assert_eq!(a.events.len(), 4, "the replayed prefix stays on screen");
    assert!(l.control.is_paused());
}

#[test]
fn edit_save_rerun_from_the_call() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let mut a = app(AgentKind::Scripted);
    a.prompt_dir = Some(dir.path().to_path_buf());
    let _ = a.start();
    feed(&mut a, trace());
    a.handle(key('e'));
    assert_eq!(a.context(), Context::Editor);
    // Application keys first: 's' types into the editor, it does not step.
    a.handle(key('s'));
    let l = launch_of(a.handle(ctrl('s')));
    assert!(a.prompts.is_overridden("infoseeker/seek_first"));
    let saved = dir.path().join("infoseeker/seek_first.txt");
    let text = std::fs::read_to_string(&saved).unwrap_or_else(|e| panic!("{e}"));
    assert!(text.starts_with('s'));
    assert_eq!(l.replay.as_ref().map(|r| r.1), Some(1));
    assert!(l.prompts.is_overridden("infoseeker/seek_first"));
    assert!(!l.control.is_paused(), "the edited call runs at once");

    // Reset to default removes the saved copy.
    feed(&mut a, trace());
    a.handle(key('e'));
    a.handle(ctrl('r'));
    assert!(!a.prompts.is_overridden("infoseeker/seek_first"));
    assert!(!saved.exists());
    a.handle(ctrl('g'));
    assert_eq!(a.context(), Context::Main);
}

#[test]
fn an_invalid_prompt_is_refused_in_the_editor() {
    let mut a = app(AgentKind::Scripted);
    let _ = a.start();
    feed(&mut a, trace());
    a.handle(key('e'));
    for c in "{nope}".chars() {
        a.handle(key(c));
    }
    let fx = a.handle(ctrl('s'));
    assert!(fx.iter().all(|f| !matches!(f, Effect::Start(_))));
    match &a.overlay {
        Overlay::Editor(ed) => assert!(ed.message.is_some()),
        other => panic!("editor closed: {other:?}"),
    }
}

#[test]
fn the_human_agent_gets_typed_lines_with_history() {
    let mut a = app(AgentKind::Human);
    let mut l = launch_of(a.start());
    assert!(a.input_focus);
    assert!(!l.control.is_paused());
    for c in "Check".chars() {
        a.handle(key(c));
    }
    a.handle(AppEvent::Key(KeyEvent::new(
        KeyCode::Enter,
        KeyModifiers::NONE,
    )));
    let rx = l
        .human
        .as_mut()
        .unwrap_or_else(|| panic!("no human channel"));
    assert_eq!(rx.try_recv().ok().as_deref(), Some("Check"));
    a.handle(AppEvent::Key(KeyEvent::new(
        KeyCode::Up,
        KeyModifiers::NONE,
    )));
    assert_eq!(a.input.text, "Check");
    // q types while the input line has the focus; Ctrl+G leaves it.
    a.handle(ctrl('g'));
    assert_eq!(a.context(), Context::Main);
}

#[test]
fn the_person_answers_in_place_of_the_model() {
    let mut a = app(AgentKind::Infoseeker);
    a.setup.model = "human".into();
    let mut l = launch_of(a.start());
    let run = a.run;
    a.handle(AppEvent::AskHuman {
        run,
        prompt: "what now?".into(),
    });
    assert_eq!(a.context(), Context::Input);
    for c in "{}".chars() {
        a.handle(key(c));
    }
    a.handle(AppEvent::Key(KeyEvent::new(
        KeyCode::Enter,
        KeyModifiers::NONE,
    )));
    let rx = l
        .answers
        .as_mut()
        .unwrap_or_else(|| panic!("no answer channel"));
    assert_eq!(rx.try_recv().ok().as_deref(), Some("{}"));
    assert!(a.asked.is_none());
}

#[test]
fn a_recorded_trace_steps_by_event_and_phase() {
    let mut a = app(AgentKind::Scripted);
    let mut t = trace();
    t.push(Event::Summary(Summary {
        success: false,
        steps: 2,
        attempts: 1,
        llm_calls: 1,
        tokens_in: 3,
        tokens_out: 4,
        tokens_estimated: false,
        wall_ms: 0,
        stop: StopReason::AgentEnded,
        cost_usd: None,
        bits_per_step: None,
        failure: None,
        success_phase: None,
    }));
    a.load_recorded(t, "x.jsonl".into());
    assert_eq!(a.upto(), 0);
    a.handle(key('s'));
    assert_eq!(a.upto(), 1);
    a.handle(key('p'));
    assert_eq!(a.upto(), 3, "the seek phase ends before the plan note");
    a.handle(key('r'));
    assert_eq!(a.upto(), 6);
}

#[test]
fn failures_show_in_place_and_ticks_follow_waiting() {
    let mut a = app(AgentKind::Bayes);
    let _ = a.start();
    let run = a.run;
    let fx = a.handle(AppEvent::Episode {
        run,
        update: Update::Waiting {
            phase: Phase::Seek,
            template: "infoseeker/seek_first".into(),
        },
    });
    assert!(fx.iter().any(|f| matches!(f, Effect::Ticking(true))));
    let fx = a.handle(AppEvent::Ended {
        run,
        outcome: Err("the bayes agent is not built yet".into()),
    });
    assert!(fx.iter().any(|f| matches!(f, Effect::Ticking(false))));
    assert_eq!(
        a.state,
        RunState::Failed("the bayes agent is not built yet".into())
    );
}

#[test]
fn quit_and_suspend_are_effects() {
    let mut a = app(AgentKind::Scripted);
    assert!(matches!(a.handle(ctrl('z')).as_slice(), [Effect::Suspend]));
    assert!(a.handle(key('q')).iter().any(|f| matches!(f, Effect::Quit)));
    assert!(
        a.handle(ctrl('c'))
            .iter()
            .any(|f| matches!(f, Effect::Quit))
    );
}

#[test]
fn pickers_change_the_setup_and_restart() {
    let mut a = app(AgentKind::Scripted);
    let _ = a.start();
    a.handle(key('T'));
    assert_eq!(a.context(), Context::Picker);
    a.handle(key('j'));
    a.handle(key('j'));
    a.handle(key('j'));
    a.handle(key('j'));
    let l = launch_of(a.handle(AppEvent::Key(KeyEvent::new(
        KeyCode::Enter,
        KeyModifiers::NONE,
    ))));
    assert_eq!(l.task, TaskId::ALL[5]);
    assert_eq!(a.setup.task, TaskId::ALL[5]);
}

#[test]
fn a_watcher_is_shown_the_presenters_overlay_and_its_closing() {
    let mut presenter = app(AgentKind::Bayes);
    let mut watcher = app(AgentKind::Human);
    presenter.handle(key('T'));
    watcher.follow(&presenter.mirror(), None);
    match &watcher.overlay {
        Overlay::Picker(p) => assert_eq!(p.kind, crate::tui::pickers::PickerKind::Task),
        other => panic!("the task picker, not {other:?}"),
    }
    presenter.handle(AppEvent::Key(KeyEvent::new(
        KeyCode::Esc,
        KeyModifiers::NONE,
    )));
    presenter.handle(key('?'));
    watcher.follow(&presenter.mirror(), None);
    assert!(
        matches!(watcher.overlay, Overlay::Help { .. }),
        "{:?}",
        watcher.overlay
    );
    presenter.handle(key('?'));
    watcher.follow(&presenter.mirror(), None);
    assert!(
        matches!(watcher.overlay, Overlay::None),
        "{:?}",
        watcher.overlay
    );
}

/// A bridged task whose bridge is never started: the playground draws a bridged task from
/// its trace alone.
fn bridged_task() -> TaskId {
    TaskId::Bridged(crate::env::bridge::BridgedTask::unstarted(
        "tiny/corridor",
        50,
        None,
    ))
}

fn env_state(text: &str) -> Event {
    Event::Note {
        phase: Phase::Seek,
        attempt: 0,
        kind: NoteKind::EnvState,
        text: text.into(),
    }
}

fn environment_pane(a: &mut App) -> String {
    let mut t = ratatui::Terminal::new(ratatui::backend::TestBackend::new(80, 24))
        .unwrap_or_else(|e| panic!("{e}"));
    t.draw(|f| crate::tui::ui::draw(f, a))
        .unwrap_or_else(|e| panic!("{e}"));
    let buf = t.backend().buffer();
    let cells: Vec<&str> = buf.content().iter().map(|c| c.symbol()).collect();
    cells
        .chunks(usize::from(buf.area.width))
        .map(|row| row.concat())
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn a_bridged_tasks_recorded_state_moves_the_scene_before_and_after_each_action() {
    let mut setup = setup(AgentKind::Human);
    setup.task = bridged_task();
    let mut a = App::new(
        setup,
        PromptSet::builtin(),
        Theme::parse("t", "").unwrap_or_else(|e| panic!("{e}")),
        Glyphs::ASCII,
    );
    a.prompt_dir = None;
    let _ = a.start();
    // Before the bridge answers: no goal label with nothing after it.
    let screen = environment_pane(&mut a);
    assert!(screen.contains("waiting for the bridge"), "{screen}");
    assert!(!screen.contains("goal  "), "{screen}");

    // The header, then the state the bridge started in: goal and drawing before any action.
    feed(
        &mut a,
        vec![
            header(),
            env_state(
                r#"{"goal":"reach the door","view":"[you] . . [door]","truth":"nothing hidden"}"#,
            ),
        ],
    );
    assert_eq!(a.scene.goal, "reach the door");
    let screen = environment_pane(&mut a);
    assert!(screen.contains("goal reach the door"), "{screen}");
    assert!(screen.contains("[you] . . [door]"), "{screen}");

    // An action, then what changed: the drawing after the action, not the one before it.
    let run = a.run;
    for (index, event) in [
        (2, action(1, "forward")),
        (3, env_state(r#"{"view":" . [you] . [door]"}"#)),
    ] {
        a.handle(AppEvent::Episode {
            run,
            update: Update::Event { index, event },
        });
    }
    let view = a.scene.bridged.as_ref().and_then(|s| s.view.clone());
    assert_eq!(view.as_deref(), Some(" . [you] . [door]"));
    assert_eq!(a.scene.goal, "reach the door");
}

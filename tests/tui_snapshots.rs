//! Snapshots of the playground's frame (ratatui TestBackend + insta) after real episodes: the
//! runner with a scripted model and the ideal observer sends its updates (the finished one
//! included) to the app as in the playground. Every pane of every family at 80×24 and 200×50,
//! a failed episode, the overlays, the too-small screen, NO_COLOR, and model text full of
//! escape sequences drawn inert.

use infoseeker::agent::{AgentConfig, AgentKind, EpisodeSpec, Update, run_episode};
use infoseeker::env::{Env, TaskId};
use infoseeker::llm::Llm;
use infoseeker::llm::scripted::ScriptedLlm;
use infoseeker::prompt::{BUILTIN, PromptSet};
use infoseeker::trace::{Event, NoteKind, Phase};
use infoseeker::tui::app::{App, RunState, Setup};
use infoseeker::tui::event::AppEvent;
use infoseeker::tui::glyphs::Glyphs;
use infoseeker::tui::theme::Theme;
use infoseeker::tui::ui;
use ratatui::Terminal;
use ratatui::backend::TestBackend;
use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use ratatui::style::Color;
use serde_json::json;
use std::sync::Arc;

fn note(phase: Phase, kind: NoteKind, text: &str) -> Event {
    Event::Note {
        phase,
        attempt: 1,
        kind,
        text: text.to_string(),
    }
}

/// The prompts of the harness: each template is its name and its required placeholders, so
/// the frames show real rendered requests but do not change when the shipped wording does.
fn harness_prompts() -> PromptSet {
    let mut set = PromptSet::builtin();
    for spec in BUILTIN {
        let fields: String = spec
            .required
            .iter()
            .map(|p| format!("{p}: {{{p}}}\n"))
            .collect();
        set.set(spec.name, format!("[{}]\n{fields}", spec.name))
            .unwrap_or_else(|e| panic!("{e}"));
    }
    set
}

/// The answers of a scripted InfoSeeker episode on instance 0 of `task`: a seeking plan (a
/// probe, then the first action of the solver's plan unless that alone wins), insights, and a
/// task plan that reaches the goal from where seeking left the environment, or (`fail`) one
/// that does not.
fn answers(task: TaskId, fail: bool) -> Vec<String> {
    use infoseeker::env::Family;
    let mut env = Env::open(task, 0).unwrap_or_else(|e| panic!("{e}"));
    let first = env.solve().unwrap_or_default().remove(0);
    let probe = match task.family() {
        Family::Arm => "Check",
        Family::Nav => "check",
        Family::Paint => "Check A",
        Family::StackSingle | Family::StackMultiple => "check inventory",
        Family::Bridge => unreachable!("snapshots are of built-in tasks"),
    };
    env.step(probe);
    let mut seek = vec![probe.to_string()];
    // The first action of the solution too, unless it alone reaches the goal.
    let mut tried = env.clone();
    if !tried.step(&first).goal_reached {
        env = tried;
        seek.push(first);
    }
    let plan = if fail {
        vec![seek[0].clone()]
    } else {
        env.solve_from().unwrap_or_default()
    };
    vec![
        json!({"Reasoning": "Something may be hidden; probe before planning.", "Steps": [
            {"Goal": "Find out how the state answers a probe.", "Action Plan": seek}
        ]})
        .to_string(),
        "- The probes show what the description leaves out; plan with it.".to_string(),
        json!({"Reasoning": "Use what the probes showed.", "Solution Plan": plan}).to_string(),
    ]
}

/// Runs the episode for real (runner, Ctx, scripted model, ideal observer) and returns every
/// update it sent, in order, ending with the finished one.
fn episode_updates(task: TaskId, fail: bool) -> Vec<Update> {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap_or_else(|e| panic!("{e}"));
    let (tx, mut rx) = tokio::sync::mpsc::unbounded_channel();
    let mut spec = EpisodeSpec::new(task, 0, AgentKind::Infoseeker);
    spec.llm = Some(Arc::new(ScriptedLlm::new(answers(task, fail))) as Arc<dyn Llm>);
    spec.prompts = harness_prompts();
    spec.observer = infoseeker::bayes::observer::for_task(task, 0);
    spec.updates = Some(tx);
    if fail {
        spec.limits.max_attempts = 1;
    }
    let result = rt
        .block_on(run_episode(spec))
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        result.summary.success, !fail,
        "{task}: {:?}",
        result.summary
    );
    let mut updates = Vec::new();
    while let Ok(u) = rx.try_recv() {
        updates.push(u);
    }
    assert!(matches!(updates.last(), Some(Update::Finished(_))));
    updates
}

/// The app after a whole episode of `task`, driven as the playground drives it: started, then
/// every update the runner sent, then the episode's end.
fn finished_app(task: TaskId, fail: bool, glyphs: Glyphs, theme: Theme) -> App {
    let setup = Setup {
        task,
        instance: 0,
        agent: AgentKind::Infoseeker,
        model: "scripted".into(),
        config: AgentConfig::default(),
    };
    let mut app = App::new(setup, harness_prompts(), theme, glyphs);
    app.prompt_dir = None;
    let _ = app.start();
    let run = app.run;
    let mut summary = None;
    for update in episode_updates(task, fail) {
        if let Update::Finished(s) = &update {
            summary = Some(s.clone());
        }
        app.handle(AppEvent::Episode { run, update });
    }
    let outcome = summary.ok_or_else(|| "no summary".to_string());
    app.handle(AppEvent::Ended { run, outcome });
    assert!(
        matches!(&app.state, RunState::Finished(s) if s.success != fail),
        "{task}: {:?}",
        app.state
    );
    app
}

fn app_for(task: TaskId, glyphs: Glyphs, theme: Theme) -> App {
    finished_app(task, false, glyphs, theme)
}

fn dark() -> Theme {
    Theme::load("dark", &|_| None).unwrap_or_else(|e| panic!("{e}"))
}

fn draw(app: &mut App, w: u16, h: u16) -> Terminal<TestBackend> {
    let mut t = Terminal::new(TestBackend::new(w, h)).unwrap_or_else(|e| panic!("{e}"));
    t.draw(|f| ui::draw(f, app))
        .unwrap_or_else(|e| panic!("{e}"));
    t
}

fn key(app: &mut App, code: KeyCode) {
    app.handle(AppEvent::Key(KeyEvent::new(code, KeyModifiers::NONE)));
}

/// One configuration of each family.
fn families() -> [(&'static str, TaskId); 5] {
    [
        ("arm", TaskId::ArmPerturbed),
        ("nav", TaskId::NavPerturbed),
        ("paint", TaskId::PaintWronglabel),
        ("stack", TaskId::StackSinglePerturbed),
        ("stack_multiple", TaskId::StackMultiplePerturbed),
    ]
}

#[test]
fn every_pane_of_every_family_at_80x24() {
    for (name, task) in families() {
        let mut app = app_for(task, Glyphs::UNICODE, dark());
        for tab in 0..4 {
            app.tab = tab;
            let t = draw(&mut app, 80, 24);
            insta::assert_snapshot!(format!("{name}_80x24_tab{tab}"), t.backend());
        }
        app.tab = 0;
        app.reveal = true;
        let t = draw(&mut app, 80, 24);
        insta::assert_snapshot!(format!("{name}_80x24_reveal"), t.backend());
    }
}

#[test]
fn all_panes_side_by_side_at_200x50() {
    for (name, task) in families() {
        let mut app = app_for(task, Glyphs::UNICODE, dark());
        let t = draw(&mut app, 200, 50);
        insta::assert_snapshot!(format!("{name}_200x50"), t.backend());
        app.reveal = true;
        // Back over the trajectory: the state two events after the start.
        for _ in 0..app.events.len() - 5 {
            key(&mut app, KeyCode::Up);
        }
        let t = draw(&mut app, 200, 50);
        insta::assert_snapshot!(format!("{name}_200x50_cursor_reveal"), t.backend());
    }
}

#[test]
fn ascii_mode_draws_only_ascii() {
    for (name, task) in families() {
        let mut app = app_for(task, Glyphs::ASCII, dark());
        app.reveal = true;
        let t = draw(&mut app, 120, 30);
        let buf = t.backend().buffer();
        for cell in buf.content() {
            assert!(cell.symbol().is_ascii(), "{name}: {:?}", cell.symbol());
        }
        insta::assert_snapshot!(format!("{name}_ascii_120x30"), t.backend());
    }
}

#[test]
fn overlays_help_editor_raw_and_pickers() {
    let mut app = app_for(TaskId::ArmPerturbed, Glyphs::UNICODE, dark());
    key(&mut app, KeyCode::Char('?'));
    insta::assert_snapshot!("help_80x24", draw(&mut app, 80, 24).backend());
    key(&mut app, KeyCode::Char('q'));
    key(&mut app, KeyCode::Char('v'));
    insta::assert_snapshot!("raw_80x24", draw(&mut app, 80, 24).backend());
    key(&mut app, KeyCode::Char('q'));
    key(&mut app, KeyCode::Char('e'));
    insta::assert_snapshot!("editor_80x24", draw(&mut app, 80, 24).backend());
    app.handle(AppEvent::Key(KeyEvent::new(
        KeyCode::Char('g'),
        KeyModifiers::CONTROL,
    )));
    key(&mut app, KeyCode::Char('A'));
    insta::assert_snapshot!("agent_picker_80x24", draw(&mut app, 80, 24).backend());
}

#[test]
fn too_small_and_degenerate_sizes_never_panic() {
    let mut app = app_for(TaskId::ArmPerturbed, Glyphs::UNICODE, dark());
    insta::assert_snapshot!("too_small_79x23", draw(&mut app, 79, 23).backend());
    for (w, h) in [
        (1, 1),
        (0, 0),
        (0, 24),
        (80, 0),
        (80, 23),
        (79, 24),
        (80, 24),
        (300, 100),
    ] {
        let _ = draw(&mut app, w, h);
    }
}

#[test]
fn no_color_draws_with_the_terminal_default_colours() {
    let env = |k: &str| (k == "NO_COLOR").then(|| "1".to_string());
    let theme = Theme::load("dark", &env).unwrap_or_else(|e| panic!("{e}"));
    let mut app = app_for(TaskId::ArmPerturbed, Glyphs::UNICODE, theme);
    app.reveal = true;
    let t = draw(&mut app, 200, 50);
    let buf = t.backend().buffer();
    for cell in buf.content() {
        assert!(matches!(cell.fg, Color::Reset), "fg {:?}", cell.fg);
        assert!(matches!(cell.bg, Color::Reset), "bg {:?}", cell.bg);
    }
    // Emphasis survives: the trajectory cursor is in reverse video.
    assert!(
        buf.content()
            .iter()
            .any(|c| c.modifier.contains(ratatui::style::Modifier::REVERSED))
    );
    insta::assert_snapshot!("arm_no_color_200x50", t.backend());
}

#[test]
fn model_text_with_escape_sequences_is_drawn_inert() {
    let mut app = app_for(TaskId::ArmPerturbed, Glyphs::UNICODE, dark());
    let evil = "RED\x1b[31m!\x1b[0m CLIP\x1b]52;c;aGFjaw==\x07 DCS\x1bPq#0\x1b\\ C1\u{9b}2J END";
    let run = app.run;
    let index = app.events.len();
    app.handle(AppEvent::Episode {
        run,
        update: Update::Event {
            index,
            event: note(Phase::Seek, NoteKind::Reasoning, evil),
        },
    });
    app.handle(AppEvent::Episode {
        run,
        update: Update::Waiting {
            phase: Phase::Seek,
            template: "infoseeker/seek_again".into(),
        },
    });
    app.handle(AppEvent::Episode {
        run,
        update: Update::Token("TOKEN\x1b]52;c;eA==\x1b\\ \x1b[2J".into()),
    });
    let t = draw(&mut app, 200, 50);
    let buf = t.backend().buffer();
    let text: String = buf.content().iter().map(|c| c.symbol()).collect();
    for bad in ['\x1b', '\u{9b}', '\x07', '\u{9c}'] {
        assert!(!text.contains(bad), "{bad:?} reached the screen");
    }
    for visible in ["RED!", "CLIP", "DCS", "C1", "END", "TOKEN"] {
        assert!(text.contains(visible), "{visible} is not visible");
    }
    assert!(!text.contains("aGFjaw"), "the OSC 52 payload must not show");
}

/// The frame's text, one line per row.
fn screen_text(t: &Terminal<TestBackend>) -> String {
    let buf = t.backend().buffer();
    let width = usize::from(buf.area.width);
    let cells: Vec<&str> = buf.content().iter().map(|c| c.symbol()).collect();
    cells
        .chunks(width.max(1))
        .map(|row| row.concat())
        .collect::<Vec<_>>()
        .join("\n")
}

/// The ideal observer's "known K bits  left L bits" on the screen.
fn known_and_left(screen: &str) -> (f64, f64) {
    let re = regex::Regex::new(r"known (\d+\.\d+) bits  left (\d+\.\d+) bits")
        .unwrap_or_else(|e| panic!("{e}"));
    let c = re
        .captures(screen)
        .unwrap_or_else(|| panic!("no observer figures on\n{screen}"));
    let num = |i: usize| c[i].parse::<f64>().unwrap_or_else(|e| panic!("{e}"));
    (num(1), num(2))
}

#[test]
fn finished_episodes_show_their_end_and_the_ideal_observers_own_figures() {
    // Hypotheses the README names: 121 arm offsets, the 8 symmetries of the square,
    // 120 label permutations × 121 contaminations; the stacks' depend on the instance.
    let priors = [
        ("arm", Some(121f64.log2())),
        ("nav", Some(8f64.log2())),
        ("paint", Some((120.0f64 * 121.0).log2())),
        ("stack", None),
        ("stack_multiple", None),
    ];
    for ((name, task), (_, prior)) in families().into_iter().zip(priors) {
        let mut app = app_for(task, Glyphs::UNICODE, dark());
        let t = draw(&mut app, 200, 50);
        let screen = screen_text(&t);
        let status = screen
            .lines()
            .find(|l| l.contains(&format!("{task} #0")) && l.contains("tok "))
            .unwrap_or_else(|| panic!("{name}: no status line in\n{screen}"));
        assert!(status.contains("│ success"), "{name}: {status}");
        assert!(!status.contains("running"), "{name}: {status}");
        assert!(screen.contains("end: success after"), "{name}");
        // What the observer knows plus what is left is its prior, whatever the steps taught.
        let (known, left) = known_and_left(&screen);
        let first = app.events.iter().find_map(|e| match e {
            Event::Belief {
                entropy_bits,
                bits_learned,
                ..
            } => Some(entropy_bits + bits_learned),
            _ => None,
        });
        let first = first.unwrap_or_else(|| panic!("{name}: no observer report"));
        assert!(
            (known + left - first).abs() < 0.011,
            "{name}: {known} + {left} ≠ {first}"
        );
        if let Some(p) = prior {
            assert!(
                (first - p).abs() < 1e-9,
                "{name}: prior {first}, the README's {p}"
            );
            assert!(known <= p + 0.005, "{name}: {known} bits known of {p}");
        }
    }
}

#[test]
fn a_failed_episode_shows_how_it_ended() {
    for (name, task) in [("arm", TaskId::ArmPerturbed), ("nav", TaskId::NavPerturbed)] {
        let mut app = finished_app(task, true, Glyphs::UNICODE, dark());
        let t = draw(&mut app, 200, 50);
        let screen = screen_text(&t);
        assert!(
            screen.contains("│ ended: out of attempts"),
            "{name}:\n{screen}"
        );
        assert!(screen.contains("end: failure after"), "{name}");
        assert!(!screen.contains("running"), "{name}");
        insta::assert_snapshot!(format!("{name}_failed_200x50"), t.backend());
        let t = draw(&mut app, 80, 24);
        insta::assert_snapshot!(format!("{name}_failed_80x24"), t.backend());
    }
}

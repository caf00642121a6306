//! Snapshots of the playground's frame (ratatui TestBackend + insta): every pane for every
//! family that has landed, at 80×24 and 200×50, the overlays, the too-small screen, NO_COLOR,
//! and model text full of escape sequences drawn inert.

use infoseeker::agent::{AgentConfig, AgentKind, Update};
use infoseeker::env::{Env, TaskId};
use infoseeker::llm::{Request, Response, Usage};
use infoseeker::prompt::PromptSet;
use infoseeker::trace::{Event, Header, NoteKind, Phase, StopReason, Summary};
use infoseeker::tui::app::{App, Setup};
use infoseeker::tui::event::AppEvent;
use infoseeker::tui::glyphs::Glyphs;
use infoseeker::tui::theme::Theme;
use infoseeker::tui::ui;
use ratatui::Terminal;
use ratatui::backend::TestBackend;
use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use ratatui::style::Color;

fn response(text: &str) -> Response {
    Response {
        text: text.to_string(),
        usage: Usage {
            tokens_in: 420,
            tokens_out: 37,
        },
        finish_reason: Some("stop".into()),
        latency_ms: 12,
        cached: false,
        retries: 0,
        cost_usd: None,
        warnings: Vec::new(),
    }
}

fn llm(phase: Phase, template: &str, prompt: &str, answer: &str) -> Event {
    Event::Llm {
        phase,
        attempt: 1,
        template: template.to_string(),
        request: Request::user(prompt),
        response: Some(response(answer)),
        error: None,
    }
}

fn note(phase: Phase, kind: NoteKind, text: &str) -> Event {
    Event::Note {
        phase,
        attempt: 1,
        kind,
        text: text.to_string(),
    }
}

/// A plausible InfoSeeker episode on a real instance: two probes, insights, the solver's plan
/// executed for real, an observer report after every step.
fn episode(task: TaskId) -> Vec<Event> {
    let mut env = Env::open(task, 0).unwrap_or_else(|e| panic!("{e}"));
    let plan = env.solve().unwrap_or_default();
    let probe = env
        .action_forms()
        .iter()
        .find(|f| !f.contains('<') && !f.eq_ignore_ascii_case("help"))
        .map(|f| f.to_string())
        .unwrap_or_else(|| "Help".to_string());
    let mut events = vec![
        Event::Header(Header {
            suite: "v1".into(),
            task: task.as_str().into(),
            instance: 0,
            agent: "infoseeker".into(),
            agent_config: Default::default(),
            model: "scripted".into(),
            prompt_hashes: Default::default(),
            program_version: "0.1.0".into(),
            max_steps: 100,
            max_attempts: 20,
            wall_clock_ms: None,
            seed: None,
            repeat: 0,
            started_at: String::new(),
        }),
        Event::Attempt { n: 1 },
        llm(
            Phase::Seek,
            "infoseeker/seek_first",
            "Seek what you do not know.",
            "{\"Reasoning\": \"probe first\"}",
        ),
        note(
            Phase::Seek,
            NoteKind::Reasoning,
            "Something may be hidden; probe before planning.",
        ),
        note(
            Phase::Seek,
            NoteKind::StepGoal,
            "Find out how the state answers a probe.",
        ),
    ];
    let mut step = 0;
    let mut hyps = 64usize;
    let mut act = |events: &mut Vec<Event>, env: &mut Env, phase: Phase, a: &str| {
        let o = env.step(a);
        step += 1;
        events.push(Event::Action {
            phase,
            attempt: 1,
            step,
            action: a.to_string(),
            observation: o.observation,
            ok: o.ok,
            goal_reached: o.goal_reached,
        });
        let before = hyps;
        hyps = (hyps / 4).max(1);
        events.push(Event::Belief {
            step,
            hypotheses: hyps,
            entropy_bits: (hyps as f64).log2(),
            bits_learned: (before as f64).log2() - (hyps as f64).log2(),
        });
        o.goal_reached
    };
    let first = plan.first().cloned().unwrap_or_else(|| probe.clone());
    act(&mut events, &mut env, Phase::Seek, &probe);
    act(&mut events, &mut env, Phase::Seek, &first);
    env.reset();
    events.push(Event::Reset { attempt: 1 });
    events.push(llm(
        Phase::Extract,
        "infoseeker/extract",
        "What did you learn?",
        "{}",
    ));
    events.push(note(
        Phase::Extract,
        NoteKind::Insights,
        "The probes show what the description leaves out; plan with it.",
    ));
    events.push(llm(Phase::Plan, "infoseeker/plan", "Plan now.", "{}"));
    events.push(note(Phase::Plan, NoteKind::Plan, &plan.join("\n")));
    let mut success = false;
    for a in &plan {
        if act(&mut events, &mut env, Phase::Plan, a) {
            success = true;
            break;
        }
    }
    events.push(Event::Summary(Summary {
        success,
        steps: step,
        attempts: 1,
        llm_calls: 3,
        tokens_in: 1260,
        tokens_out: 111,
        wall_ms: 5,
        stop: if success {
            StopReason::Success
        } else {
            StopReason::AgentEnded
        },
        cost_usd: None,
        bits_per_step: None,
        failure: None,
        success_phase: None,
    }));
    events
}

fn app_for(task: TaskId, glyphs: Glyphs, theme: Theme) -> App {
    let setup = Setup {
        task,
        instance: 0,
        agent: AgentKind::Infoseeker,
        model: "scripted".into(),
        config: AgentConfig::default(),
    };
    let mut app = App::new(setup, PromptSet::builtin(), theme, glyphs);
    app.prompt_dir = None;
    let _ = app.start();
    let run = app.run;
    for (index, event) in episode(task).into_iter().enumerate() {
        app.handle(AppEvent::Episode {
            run,
            update: Update::Event { index, event },
        });
    }
    app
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

/// The families whose environments exist in this build.
fn families() -> Vec<(&'static str, TaskId)> {
    let all = [
        ("arm", TaskId::ArmPerturbed),
        ("nav", TaskId::NavPerturbed),
        ("paint", TaskId::PaintWronglabel),
        ("stack", TaskId::StackSinglePerturbed),
    ];
    all.into_iter()
        .filter(|(_, t)| std::panic::catch_unwind(|| Env::open(*t, 0)).is_ok())
        .collect()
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

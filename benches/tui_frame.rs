//! One full playground frame at 200×50 over a 100-step trace (goal: at most 2 ms).

use criterion::{Criterion, criterion_group, criterion_main};
use infoseeker::agent::{AgentConfig, AgentKind, Update};
use infoseeker::env::{Env, TaskId};
use infoseeker::llm::{Request, Response, Usage};
use infoseeker::prompt::PromptSet;
use infoseeker::trace::{Event, Header, NoteKind, Phase};
use infoseeker::tui::app::{App, Setup};
use infoseeker::tui::event::AppEvent;
use infoseeker::tui::glyphs::Glyphs;
use infoseeker::tui::theme::Theme;
use infoseeker::tui::ui;
use ratatui::Terminal;
use ratatui::backend::TestBackend;

/// A 100-step arm episode: ten attempts of a model call, notes, ten actions and beliefs each.
fn trace() -> Vec<Event> {
    let mut env = Env::open(TaskId::ArmPerturbed, 0).unwrap_or_else(|e| panic!("{e}"));
    let mut events = vec![Event::Header(Header {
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
    })];
    let mut step = 0;
    for attempt in 1..=10 {
        events.push(Event::Attempt { n: attempt });
        events.push(Event::Llm {
            phase: Phase::Seek,
            attempt,
            template: "infoseeker/seek_first".into(),
            request: Request::user("a prompt of some length ".repeat(40)),
            response: Some(Response {
                text: "{\"Reasoning\": \"probe\"}".into(),
                usage: Usage {
                    tokens_in: 500,
                    tokens_out: 60,
                    estimated: false,
                },
                finish_reason: None,
                latency_ms: 10,
                cached: false,
                retries: 0,
                cost_usd: None,
                warnings: Vec::new(),
            }),
            error: None,
        });
        events.push(Event::Note {
            phase: Phase::Seek,
            attempt,
            kind: NoteKind::StepGoal,
            text: "find where a move lands".into(),
        });
        events.push(Event::Note {
            phase: Phase::Plan,
            attempt,
            kind: NoteKind::Plan,
            text: (0..5)
                .map(|i| format!("Move {i} 1"))
                .collect::<Vec<_>>()
                .join("\n"),
        });
        for i in 0..10 {
            step += 1;
            let action = if i % 2 == 0 {
                "Check".to_string()
            } else {
                format!("Move {} 1", i % 3)
            };
            let o = env.step(&action);
            events.push(Event::Action {
                phase: if i < 5 { Phase::Seek } else { Phase::Plan },
                attempt,
                step,
                action,
                observation: o.observation,
                ok: o.ok,
                goal_reached: false,
            });
            events.push(Event::Belief {
                step,
                hypotheses: 100 - step as usize,
                entropy_bits: 3.0,
                bits_learned: 0.1,
            });
        }
    }
    events
}

fn frame(c: &mut Criterion) {
    let setup = Setup {
        task: TaskId::ArmPerturbed,
        instance: 0,
        agent: AgentKind::Infoseeker,
        model: "scripted".into(),
        config: AgentConfig::default(),
    };
    let theme = Theme::load("dark", &|_| None).unwrap_or_else(|e| panic!("{e}"));
    let mut app = App::new(setup, PromptSet::builtin(), theme, Glyphs::UNICODE);
    let _ = app.start();
    let run = app.run;
    for (index, event) in trace().into_iter().enumerate() {
        app.handle(AppEvent::Episode {
            run,
            update: Update::Event { index, event },
        });
    }
    let mut term = Terminal::new(TestBackend::new(200, 50)).unwrap_or_else(|e| panic!("{e}"));
    c.bench_function("frame_200x50_100_steps", |b| {
        b.iter(|| {
            term.draw(|f| ui::draw(f, &mut app))
                .unwrap_or_else(|e| panic!("{e}"));
        })
    });
    // Moving the cursor rebuilds the environment at that event (100 replayed steps at most).
    c.bench_function("cursor_move_rebuild_scene", |b| {
        b.iter(|| {
            app.handle(AppEvent::Key(ratatui::crossterm::event::KeyEvent::new(
                ratatui::crossterm::event::KeyCode::Up,
                ratatui::crossterm::event::KeyModifiers::NONE,
            )));
            app.handle(AppEvent::Key(ratatui::crossterm::event::KeyEvent::new(
                ratatui::crossterm::event::KeyCode::Down,
                ratatui::crossterm::event::KeyModifiers::NONE,
            )));
        })
    });
}

criterion_group!(benches, frame);
criterion_main!(benches);

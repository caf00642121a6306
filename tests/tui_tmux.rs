//! The real binary in tmux at 80×24 (private socket, TERM=xterm-256color): open, step through
//! an attempt, edit a prompt and re-run, reveal the truth, play three actions by hand, quit;
//! the screens are checked at each point, and the terminal is back in cooked mode afterwards.
//! Also: SIGTERM, SIGHUP, SIGINT and a panic restore the terminal and the main screen,
//! `play --trace` steps through a trace `run` recorded, themes from a file and from the
//! user's folder colour the screen, NO_COLOR draws without colour codes, and a bridged task
//! played by hand shows the bridge's goal and drawing (control sequences removed) before the
//! first action, follows each step and reveals the bridge's truth.
//! Without tmux each test fails under `CI=true` and is skipped, saying why, elsewhere.

#[path = "support/prereq.rs"]
mod prereq;
#[path = "support/scripts.rs"]
mod scripts;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

struct Tmux {
    socket: String,
    home: tempfile::TempDir,
}

impl Tmux {
    fn start(name: &str) -> Option<Tmux> {
        let missing = match Command::new("tmux").arg("-V").output() {
            Ok(out) if out.status.success() => None,
            Ok(out) => Some(format!(
                "`tmux -V` failed: {}",
                String::from_utf8_lossy(&out.stderr).trim()
            )),
            Err(e) => Some(format!("tmux is not installed ({e}; apt-get install tmux)")),
        };
        if !prereq::available(missing) {
            return None;
        }
        let t = Tmux {
            socket: format!("infoseeker-test-{name}-{}", std::process::id()),
            home: tempfile::tempdir().unwrap_or_else(|e| panic!("{e}")),
        };
        t.tmux(&["new-session", "-d", "-s", "t", "-x", "80", "-y", "24", "sh"]);
        Some(t)
    }

    fn tmux(&self, args: &[&str]) -> String {
        let out = Command::new("tmux")
            .args(["-L", &self.socket, "-f", "/dev/null"])
            .args(args)
            .output()
            .unwrap_or_else(|e| panic!("tmux: {e}"));
        String::from_utf8_lossy(&out.stdout).into_owned()
    }

    fn keys(&self, keys: &[&str]) {
        for k in keys {
            self.tmux(&["send-keys", "-t", "t", k]);
        }
    }

    /// Literal text, typed.
    fn type_text(&self, text: &str) {
        self.tmux(&["send-keys", "-t", "t", "-l", text]);
    }

    fn screen(&self) -> String {
        self.tmux(&["capture-pane", "-p", "-t", "t"])
    }

    /// Waits (bounded) until the screen shows every one of `want`; panics with the screen.
    fn wait_for(&self, want: &[&str]) -> String {
        let deadline = Instant::now() + Duration::from_secs(20);
        loop {
            let s = self.screen();
            if want.iter().all(|w| s.contains(w)) {
                return s;
            }
            if Instant::now() > deadline {
                panic!("waited for {want:?}; the screen is:\n{s}");
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// Whether a program other than the shell runs in the pane.
    fn busy(&self) -> bool {
        let cmd = self.tmux(&[
            "display-message",
            "-p",
            "-t",
            "t",
            "#{pane_current_command}",
        ]);
        cmd.trim() != "sh"
    }

    fn path(&self, rel: &str) -> PathBuf {
        self.home.path().join(rel)
    }

    /// The command line that runs the binary with this test's private home.
    fn command(&self, extra_env: &str, args: &str) -> String {
        let h = self.home.path().display();
        format!(
            "env HOME={h} XDG_CONFIG_HOME={h}/config XDG_DATA_HOME={h}/data TERM=xterm-256color \
             LANG=C.UTF-8 {extra_env} {} {args}",
            env!("CARGO_BIN_EXE_infoseeker")
        )
    }

    fn run(&self, extra_env: &str, args: &str) {
        self.type_text(&self.command(extra_env, args));
        self.keys(&["Enter"]);
    }

    /// Waits (bounded) until the program has left the alternate screen and ended; the
    /// pane's screen then.
    fn wait_exit(&self) -> String {
        let deadline = Instant::now() + Duration::from_secs(20);
        loop {
            let s = self.screen();
            if !s.contains("Trajectory") && !self.busy() {
                return s;
            }
            assert!(Instant::now() < deadline, "the program did not exit:\n{s}");
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// A line the shell prints, shown before the program starts: computed by the shell, so
    /// the typed command itself never matches it.
    fn mark(&self, word: &str) -> String {
        self.type_text(&format!("echo {word}-$((40+2))"));
        self.keys(&["Enter"]);
        let marker = format!("{word}-42");
        self.wait_for(&[&marker]);
        marker
    }

    /// Starts the binary in the background of the pane's shell and brings it to the
    /// foreground; its pid, to signal it from outside.
    fn start_job(&self, extra_env: &str, args: &str) -> String {
        let pidfile = self.path(&format!("pid-{}", args.len()));
        let _ = std::fs::remove_file(&pidfile);
        self.type_text(&format!(
            "{} & echo $! > {}; fg",
            self.command(extra_env, args),
            pidfile.display()
        ));
        self.keys(&["Enter"]);
        self.wait_for(&["Trajectory"]);
        std::fs::read_to_string(&pidfile)
            .unwrap_or_else(|e| panic!("{e}"))
            .trim()
            .to_string()
    }

    /// After the program is gone: the pane's terminal is in cooked mode with echo.
    fn assert_cooked(&self) {
        // Wait for the program to leave the alternate screen and end before typing.
        self.wait_exit();
        let out = self.path("stty.txt");
        let _ = std::fs::remove_file(&out);
        // The shell computes the marker, so the typed line itself never matches it.
        static CALLS: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
        let n = 1000 + CALLS.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
        self.type_text(&format!(
            "clear; stty -a > {}; echo STTY$(({n}+1))",
            out.display()
        ));
        self.keys(&["Enter"]);
        self.wait_for(&[&format!("STTY{}", n + 1)]);
        let stty = std::fs::read_to_string(&out).unwrap_or_else(|e| panic!("{e}"));
        let words: Vec<&str> = stty.split_whitespace().collect();
        for want in ["icanon", "echo", "isig"] {
            assert!(
                words.contains(&want),
                "terminal not restored ({want} is off):\n{stty}"
            );
        }
    }
}

impl Drop for Tmux {
    fn drop(&mut self) {
        let socket = self.tmux(&["display-message", "-p", "#{socket_path}"]);
        self.tmux(&["kill-server"]);
        let socket = socket.trim();
        if !socket.is_empty() {
            let _ = std::fs::remove_file(socket);
        }
    }
}

fn write_answers(dir: &Path) -> PathBuf {
    let answers = serde_json::json!([
        "{\"Reasoning\": \"probe the arm first\", \"Steps\": [{\"Goal\": \"see where a move really lands\", \"Action Plan\": [\"Check\", \"Move 1 1\", \"Check\"]}]}",
        "- every move lands off by a fixed offset",
        "{\"Reasoning\": \"correct for the offset\", \"Solution Plan\": [\"Move 1.1 -2.5\", \"Check\"]}"
    ]);
    let p = dir.join("answers.json");
    std::fs::write(&p, answers.to_string()).unwrap_or_else(|e| panic!("{e}"));
    p
}

#[test]
fn open_step_edit_rerun_reveal_play_quit() {
    let Some(t) = Tmux::start("main") else {
        return;
    };
    let answers = write_answers(t.home.path());
    t.run(
        "",
        &format!(
            "play --task arm/perturbed --agent infoseeker --model scripted:{}",
            answers.display()
        ),
    );
    // Open: the header and the first event, paused.
    t.wait_for(&[
        "Trajectory",
        "start arm/perturbed #0",
        "attempt 1 begins",
        "s step",
    ]);

    // Step one event (the seeking call), then the rest of the attempt.
    t.keys(&["s"]);
    t.wait_for(&["model seek (infoseeker/seek_first)"]);
    t.keys(&["a"]);
    t.wait_for(&["plan: Move 1.1 -2.5", "attempt 2 begins"]);

    // Back to the seeking call, edit its prompt, save and re-run from there.
    t.keys(&["g", "j", "j"]);
    t.wait_for(&["viewing"]);
    t.keys(&["e"]);
    // The shipped text, whatever its wording: its first words open the editor.
    let opening: String = infoseeker::prompt::PromptSet::builtin()
        .text("infoseeker/seek_first")
        .unwrap_or_else(|e| panic!("{e}"))
        .split_whitespace()
        .take(3)
        .collect::<Vec<_>>()
        .join(" ");
    t.wait_for(&["infoseeker/seek_first", "re-runs from event 2", &opening]);
    t.type_text("NOTE: probe gently. ");
    t.wait_for(&["NOTE: probe gently."]);
    t.keys(&["C-s"]);
    t.wait_for(&["re-running from event 2", "following"]);
    t.wait_for(&["model seek (infoseeker/seek_first)"]);
    let saved = t.path("config/infoseeker/prompts/infoseeker/seek_first.txt");
    let text =
        std::fs::read_to_string(&saved).unwrap_or_else(|e| panic!("{}: {e}", saved.display()));
    let shipped = infoseeker::prompt::PromptSet::builtin()
        .text("infoseeker/seek_first")
        .unwrap_or_else(|e| panic!("{e}"))
        .to_string();
    assert_eq!(text, format!("NOTE: probe gently. {shipped}"));
    // The re-run's call carries the edited prompt.
    t.keys(&["v"]);
    t.wait_for(&["Raw model call", "NOTE: probe gently."]);
    t.keys(&["q"]);

    // Reveal the truth over the environment.
    t.keys(&["t"]);
    t.wait_for(&["truth revealed", "truth: each Move lands"]);

    // Play three actions by hand: the human agent (9th in the picker), completion included.
    t.keys(&["A"]);
    t.wait_for(&["Agent (Enter picks)"]);
    t.keys(&["j", "j", "j", "j", "j", "j", "j", "j", "Enter"]);
    t.wait_for(&["action>", "│human│"]);
    t.keys(&["m", "Tab"]);
    t.wait_for(&["action> Move _"]);
    t.type_text("1 1");
    t.keys(&["Enter"]);
    t.wait_for(&["step 1: Move 1 1"]);
    t.type_text("Check");
    t.keys(&["Enter"]);
    t.wait_for(&["step 2: Check"]);
    t.keys(&["Up"]);
    t.wait_for(&["action> Check_"]);
    t.keys(&["C-u"]);
    t.type_text("Move 0.9 -2.7");
    t.keys(&["Enter"]);
    t.wait_for(&["step 3: Move 0.9 -2.7", "steps 3/100"]);

    // Leave the input line and quit; the shell gets a cooked terminal back.
    t.keys(&["C-g", "q"]);
    t.assert_cooked();
}

#[test]
fn sigterm_and_sighup_restore_the_terminal() {
    let Some(t) = Tmux::start("signals") else {
        return;
    };
    for sig in ["TERM", "HUP"] {
        let pidfile = t.path(&format!("pid-{sig}"));
        t.type_text(&format!(
            "{} & echo $! > {}; fg",
            t.command("", "play --agent scripted --script Check"),
            pidfile.display()
        ));
        t.keys(&["Enter"]);
        t.wait_for(&["Trajectory"]);
        // Signal exactly the process this test started, from outside the pane.
        let pid = std::fs::read_to_string(&pidfile).unwrap_or_else(|e| panic!("{e}"));
        let status = Command::new("kill")
            .args([&format!("-{sig}"), pid.trim()])
            .status()
            .unwrap_or_else(|e| panic!("{e}"));
        assert!(status.success());
        t.assert_cooked();
    }
}

#[test]
fn ctrl_z_suspends_with_the_terminal_restored_and_fg_resumes() {
    let Some(t) = Tmux::start("suspend") else {
        return;
    };
    t.run("", "play --agent scripted --script Check");
    t.wait_for(&["Trajectory", "attempt 1 begins"]);
    t.keys(&["C-z"]);
    t.wait_for(&["Stopped"]);
    let out = t.path("stty-stopped.txt");
    t.type_text(&format!(
        "stty -a > {}; echo STOPPED$((1+1))",
        out.display()
    ));
    t.keys(&["Enter"]);
    t.wait_for(&["STOPPED2"]);
    let stty = std::fs::read_to_string(&out).unwrap_or_else(|e| panic!("{e}"));
    assert!(
        stty.split_whitespace().any(|w| w == "icanon"),
        "raw while stopped:\n{stty}"
    );
    t.type_text("fg");
    t.keys(&["Enter"]);
    t.wait_for(&["Trajectory", "attempt 1 begins", "s step"]);
    t.keys(&["s"]);
    t.wait_for(&["step 1: Check"]);
    t.keys(&["q"]);
    t.assert_cooked();
}

#[test]
fn no_color_draws_without_colour_codes() {
    let Some(t) = Tmux::start("nocolor") else {
        return;
    };
    t.run("NO_COLOR=1", "play --agent scripted --script Check");
    t.wait_for(&["Trajectory", "attempt"]);
    let coloured = t.tmux(&["capture-pane", "-p", "-e", "-t", "t"]);
    for params in sgr_params(&coloured) {
        for p in params.split(';').filter_map(|p| p.parse::<u32>().ok()) {
            let colour = matches!(p, 30..=38 | 40..=48 | 90..=97 | 100..=107);
            assert!(
                !colour,
                "colour parameter {p} in SGR {params:?} under NO_COLOR"
            );
        }
    }
    // Emphasis stays: reverse video marks the trajectory cursor.
    assert!(
        coloured.contains("\x1b[7m"),
        "no reverse video:\n{coloured}"
    );
    t.keys(&["q"]);
    t.assert_cooked();
}

/// The parameter strings of every SGR sequence (`ESC [ ... m`) in `s`.
fn sgr_params(s: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = s;
    while let Some(i) = rest.find("\x1b[") {
        rest = &rest[i + 2..];
        let end = rest.find(|c: char| !(c.is_ascii_digit() || c == ';'));
        if let Some(e) = end
            && rest[e..].starts_with('m')
        {
            out.push(rest[..e].to_string());
        }
    }
    out
}

/// A newcomer's first run: an empty cache, so the embedded model is fetched and loaded while
/// the playground is on screen. Nothing may write to the terminal behind its back: the screen
/// after the fetch must be what Ctrl-L (repaint everything) draws.
#[test]
fn first_run_fetches_the_model_without_drawing_over_the_screen() {
    let Some(t) = Tmux::start("first-run") else {
        return;
    };
    t.tmux(&["resize-window", "-t", "t", "-x", "120", "-y", "40"]);
    // HOME is the test's own, so the cache directory (and pip's) starts empty.
    t.run("", "");
    t.wait_for(&["Trajectory"]);
    t.keys(&["s"]);
    let deadline = Instant::now() + Duration::from_secs(240);
    while !t.screen().contains("is answering") {
        assert!(
            Instant::now() < deadline,
            "the model was not fetched and loaded:\n{}",
            t.screen()
        );
        std::thread::sleep(Duration::from_millis(250));
    }
    // A still screen: the scripted agent (the last in the list) with no script ends at once,
    // so nothing streams or ticks.
    t.keys(&["A"]);
    t.wait_for(&["Agent (Enter picks)"]);
    for _ in 0..9 {
        t.keys(&["Down"]);
    }
    t.keys(&["Enter"]);
    t.wait_for(&["│ scripted │", "ended:"]);
    std::thread::sleep(Duration::from_millis(500));
    let before = t.screen();
    t.keys(&["C-l"]);
    std::thread::sleep(Duration::from_millis(500));
    let after = t.screen();
    assert_eq!(
        before, after,
        "something drew over the playground during the first run"
    );
    t.keys(&["q"]);
    t.assert_cooked();
}

/// Sends `sig` to the process `pid` from outside the pane.
fn signal(sig: &str, pid: &str) {
    let status = Command::new("kill")
        .args([&format!("-{sig}"), pid])
        .status()
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(status.success());
}

#[test]
fn sigint_restores_the_terminal_and_the_main_screen() {
    let Some(t) = Tmux::start("sigint") else {
        return;
    };
    let marker = t.mark("BEFORE-SIGINT");
    let pid = t.start_job("", "play --agent scripted --script Check");
    // The playground draws over the shell's screen while it runs.
    assert!(!t.screen().contains(&marker));
    signal("INT", &pid);
    let screen = t.wait_exit();
    assert!(
        screen.contains(&marker),
        "the main screen is not back:\n{screen}"
    );
    t.assert_cooked();
}

#[test]
fn a_panic_on_the_ui_thread_restores_the_terminal_and_shows_its_message() {
    if !cfg!(debug_assertions) {
        // The trigger exists in debug builds only (release binaries cannot be made to panic).
        eprintln!("SKIPPED: the forced panic is compiled into debug builds only");
        return;
    }
    let Some(t) = Tmux::start("panic") else {
        return;
    };
    let marker = t.mark("BEFORE-PANIC");
    t.run(
        "INFOSEEKER_TEST_PANIC=% RUST_BACKTRACE=0",
        "play --agent scripted --script Check",
    );
    t.wait_for(&["Trajectory", "attempt 1 begins"]);
    t.type_text("%");
    let screen = t.wait_exit();
    // The message is on the main screen, after what the shell showed before.
    assert!(screen.contains(&marker), "{screen}");
    assert!(
        screen.contains("forced by INFOSEEKER_TEST_PANIC=%"),
        "the panic message is lost:\n{screen}"
    );
    t.assert_cooked();
}

#[test]
fn play_trace_steps_through_the_file_run_recorded() {
    let Some(t) = Tmux::start("trace") else {
        return;
    };
    // Record an episode with `run`, as a user would.
    let task = infoseeker::env::TaskId::ArmPerturbed;
    let v = scripts::VARIANTS[0];
    let answers = t.path("answers.json");
    std::fs::write(
        &answers,
        serde_json::to_string(&scripts::inputs(&v, task)).unwrap_or_else(|e| panic!("{e}")),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let trace = t.path("rec.jsonl");
    let out = Command::new(env!("CARGO_BIN_EXE_infoseeker"))
        .args(["run", "--task", task.as_str(), "--agent", "infoseeker"])
        .arg("--model")
        .arg(format!("scripted:{}", answers.display()))
        .arg("--trace")
        .arg(&trace)
        .env("HOME", t.home.path())
        .env("XDG_CACHE_HOME", t.path("cache"))
        .output()
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(
        out.status.success(),
        "{}: {}",
        v.name(),
        String::from_utf8_lossy(&out.stderr)
    );
    let events = infoseeker::trace::read(&trace).unwrap_or_else(|e| panic!("{e}"));
    let last = events.len() - 1;

    t.run("", &format!("play --trace {}", trace.display()));
    t.wait_for(&[
        &format!("Trajectory · 0/{last}"),
        "recorded trace",
        "start arm/perturbed #0",
    ]);
    // One event per `s`: the cursor, the step count and the row of each action follow the file.
    let mut steps = 0;
    for (i, e) in events.iter().enumerate().skip(1) {
        t.keys(&["s"]);
        let at = format!("Trajectory · {i}/{last}");
        let row = match e {
            infoseeker::trace::Event::Action { step, action, .. } => {
                steps = *step;
                format!("step {step}: {action}")
            }
            infoseeker::trace::Event::Summary(_) => "end: success".to_string(),
            _ => String::new(),
        };
        let count = format!("steps {steps}/100");
        t.wait_for(&[&at, &count, &row]);
    }
    // Stepping past the end stays at the end; `g` goes back to the header.
    t.keys(&["s"]);
    t.wait_for(&[&format!("Trajectory · {last}/{last}")]);
    t.keys(&["g"]);
    t.wait_for(&[&format!("Trajectory · 0/{last}"), "steps 0/100"]);
    t.keys(&["q"]);
    t.assert_cooked();
}

#[test]
fn a_theme_file_and_a_theme_in_the_users_folder_colour_the_screen() {
    let Some(t) = Tmux::start("theme") else {
        return;
    };
    // Pane titles take the `title` colour: one file names colour 123, the user's theme 201.
    let file = t.path("mine.toml");
    std::fs::write(&file, "[colors]\ntitle = \"123\"\n").unwrap_or_else(|e| panic!("{e}"));
    let folder = t.path("config/infoseeker/themes");
    std::fs::create_dir_all(&folder).unwrap_or_else(|e| panic!("{e}"));
    std::fs::write(folder.join("classroom.toml"), "[colors]\ntitle = \"201\"\n")
        .unwrap_or_else(|e| panic!("{e}"));
    for (theme, colour) in [
        (file.display().to_string(), "38;5;123"),
        ("classroom".to_string(), "38;5;201"),
    ] {
        t.run(
            "",
            &format!("play --agent scripted --script Check --theme {theme}"),
        );
        t.wait_for(&["Trajectory", "attempt 1 begins"]);
        let coloured = t.tmux(&["capture-pane", "-p", "-e", "-t", "t"]);
        let titled = sgr_params(&coloured).iter().any(|p| p.contains(colour));
        assert!(titled, "{theme}: no {colour} on screen:\n{coloured}");
        t.keys(&["q"]);
        t.assert_cooked();
    }
}

#[test]
fn with_no_arguments_the_playground_opens_arm_perturbed_with_infoseeker_on_the_embedded_model() {
    let model = infoseeker::llm::local::default_model_path()
        .ok()
        .filter(|p| p.is_file());
    let missing = model
        .is_none()
        .then(|| "the embedded model is not installed (run `infoseeker model fetch`)".to_string());
    if !prereq::available(missing) {
        return;
    }
    let Some(t) = Tmux::start("default") else {
        return;
    };
    let model = model.unwrap_or_default();
    // No key, no endpoint, no argument: the embedded model, read from its file.
    t.run(
        &format!(
            "INFOSEEKER_MODEL={} OPENAI_API_KEY= GEMINI_API_KEY= OLLAMA_HOST=127.0.0.1:9",
            model.display()
        ),
        "",
    );
    t.wait_for(&[
        "start arm/perturbed #0 · agent infoseeker · model local",
        "attempt 1 begins",
        "s step",
    ]);
    t.keys(&["q"]);
    t.assert_cooked();
}

/// The tiny test bridge (tests/bridges/tiny.py), with control sequences in its view and truth,
/// registered in the test's own configuration folder.
fn register_tiny_bridge(t: &Tmux) {
    let python = std::env::var("INFOSEEKER_PYTHON").unwrap_or_else(|_| "python3".to_string());
    let tiny = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bridges/tiny.py");
    let dir = t.path("config/infoseeker");
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
    std::fs::write(
        dir.join("bridges.toml"),
        format!(
            "[[bridge]]\nname = \"tiny\"\ncommand = [{python:?}, {:?}, \"--escapes\"]\n",
            tiny.display().to_string()
        ),
    )
    .unwrap_or_else(|e| panic!("{e}"));
}

#[test]
fn a_bridged_task_played_by_hand_draws_its_view_inert_and_reveals_its_truth() {
    let Some(t) = Tmux::start("bridged") else {
        return;
    };
    register_tiny_bridge(&t);
    t.run("", "play --task tiny/corridor --agent human");
    // Before any action: the goal and the bridge's drawing, its control sequences removed.
    let s = t.wait_for(&[
        "start tiny/corridor #0",
        "goal reach the door",
        "[you] . . [door]",
        "action>",
    ]);
    assert!(!s.contains("pwned"), "{s}");
    let title = t.tmux(&["display-message", "-p", "-t", "t", "#{pane_title}"]);
    assert!(
        !title.contains("pwned"),
        "the view set the window title: {title}"
    );

    // Completion from the bridge's admissible actions, then one step: the drawing follows.
    t.type_text("fo");
    t.keys(&["Tab"]);
    t.wait_for(&["action> forward"]);
    t.keys(&["Enter"]);
    t.wait_for(&[
        "step 1: forward",
        " . [you] . [door]",
        "goal reach the door",
    ]);

    // Leave the input line; `t` shows the bridge's truth, inert too.
    t.keys(&["C-g", "t"]);
    let s = t.wait_for(&["truth revealed", "nothing hidden"]);
    assert!(!s.contains("pwned"), "{s}");

    // The last step reaches the door: the episode ends as a success.
    t.keys(&["t", "i"]);
    t.wait_for(&["action>"]);
    t.type_text("forward");
    t.keys(&["Enter"]);
    t.wait_for(&["step 2: forward", "success"]);
    t.keys(&["C-g", "q"]);
    t.assert_cooked();
}

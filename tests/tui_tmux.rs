//! The real binary in tmux at 80×24 (private socket, TERM=xterm-256color): open, step through
//! an attempt, edit a prompt and re-run, reveal the truth, play three actions by hand, quit;
//! the screens are checked at each point, and the terminal is back in cooked mode afterwards.
//! Also: SIGTERM and SIGHUP restore the terminal, and NO_COLOR draws without colour codes.
//! Skipped (with a note) where tmux is not installed.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

struct Tmux {
    socket: String,
    home: tempfile::TempDir,
}

impl Tmux {
    fn start(name: &str) -> Option<Tmux> {
        if Command::new("tmux").arg("-V").output().is_err() {
            eprintln!("tmux is not installed; skipping");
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

    /// After the program is gone: the pane's terminal is in cooked mode with echo.
    fn assert_cooked(&self) {
        // Wait for the program to leave the alternate screen and end before typing.
        let deadline = Instant::now() + Duration::from_secs(20);
        while self.screen().contains("Trajectory") || self.busy() {
            assert!(
                Instant::now() < deadline,
                "the program did not exit:\n{}",
                self.screen()
            );
            std::thread::sleep(Duration::from_millis(100));
        }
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
    t.wait_for(&[
        "infoseeker/seek_first",
        "re-runs from event 2",
        "# Domain description",
    ]);
    t.type_text("NOTE: probe gently. ");
    t.wait_for(&["NOTE: probe gently."]);
    t.keys(&["C-s"]);
    t.wait_for(&["re-running from event 2", "following"]);
    t.wait_for(&["model seek (infoseeker/seek_first)"]);
    let saved = t.path("config/infoseeker/prompts/infoseeker/seek_first.txt");
    let text =
        std::fs::read_to_string(&saved).unwrap_or_else(|e| panic!("{}: {e}", saved.display()));
    assert!(text.starts_with("NOTE: probe gently. You are about"));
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

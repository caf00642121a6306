//! `infoseeker serve` against the real OpenSSH client on loopback: sessions in tmux windows
//! (two at once, independent; a resize redraws at the new size; `q` gives the client's shell
//! status 0), every refusal (a key not authorized, a shell command, port forwarding), a killed
//! client's session counted out, a watcher following the presenter (its steps and its
//! overlays), and a game played by hand over SSH in `report --db`. Without ssh, ssh-keygen or
//! tmux each test fails under `CI=true` and is skipped, saying why, elsewhere.

#[path = "support/prereq.rs"]
mod prereq;

#[path = "support/classroom.rs"]
mod classroom;

use classroom::*;
use std::io::Read;
use std::net::TcpStream;
use std::process::{Command, Stdio};
use std::time::Duration;

#[test]
fn two_sessions_are_independent_resize_redraws_and_q_exits_zero() {
    if !prereq::available(tools_missing()) {
        return;
    }
    let home = Home::new();
    let _server = home.serve(&[]);
    let t = Tmux::start("two");
    t.window("a");
    t.window("b");
    t.run("a", &home.ssh_line("play --task nav/basic"));
    t.run("b", &home.ssh_line("play --task arm/basic"));
    let a0 = t.wait_for("a", &["nav/basic #0", "│bayes│", "Trajectory"]);
    let b0 = t.wait_for("b", &["arm/basic #0", "│bayes│", "Trajectory"]);
    home.wait_log("(2 active)");

    // Stepping in one session moves its episode only.
    t.keys("a", &["s", "s", "s"]);
    wait("session a to step", || {
        let s = t.screen("a");
        if trajectory(&s) != trajectory(&a0) {
            Ok(())
        } else {
            Err(s)
        }
    });
    std::thread::sleep(Duration::from_millis(300));
    assert_eq!(
        trajectory(&t.screen("b")),
        trajectory(&b0),
        "b did not move"
    );

    // A resized window is redrawn at its new size.
    assert_eq!(widest(&t.screen("b")), 80);
    t.resize("b", 110, 30);
    wait("b redrawn at 110 columns", || {
        let s = t.screen("b");
        if widest(&s) == 110 && s.lines().count() >= 29 && s.contains("arm/basic #0") {
            Ok(())
        } else {
            Err(s)
        }
    });

    // `q` ends each session and the client exits 0.
    t.keys("a", &["q"]);
    t.wait_for("a", &["exit=0"]);
    t.keys("b", &["q"]);
    t.wait_for("b", &["exit=0"]);
    home.wait_log("session ended (0 active)");
}

#[test]
fn a_key_not_authorized_is_refused() {
    if !prereq::available(tools_missing()) {
        return;
    }
    let home = Home::new();
    let _server = home.serve(&[]);
    let out = Command::new("ssh")
        .args(home.ssh_args("mallory", &["-T", "mallory@127.0.0.1", "watch"]))
        .stdin(Stdio::null())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(255), "{out:?}");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("Permission denied"), "{err}");
    let log = home.wait_log("offered a key that is not authorized");
    assert!(!log.contains("authenticated by"), "{log}");
}

#[test]
fn a_shell_command_is_refused_and_runs_nothing() {
    if !prereq::available(tools_missing()) {
        return;
    }
    let home = Home::new();
    let _server = home.serve(&[]);
    let marker = home.path("touched");
    for command in ["ls /".to_string(), format!("touch {}", marker.display())] {
        let out = Command::new("ssh")
            .args(home.ssh_args("alice", &["-T", "alice@127.0.0.1", &command]))
            .stdin(Stdio::null())
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(1), "{command}: {out:?}");
        let text = String::from_utf8_lossy(&out.stdout);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 1, "one line: {text}");
        assert!(lines[0].starts_with("infoseeker serve: "), "{text}");
        assert!(
            !text.contains("proc") && !text.contains("usr"),
            "no listing: {text}"
        );
    }
    assert!(!marker.exists(), "nothing ran");
    home.wait_log("refused: ");
}

#[test]
fn port_forwarding_is_refused() {
    if !prereq::available(tools_missing()) {
        return;
    }
    let home = Home::new();
    let _server = home.serve(&[]);
    // Local forwarding: the tunnel opens on the client, the server refuses each channel.
    let local = free_port();
    let spec = format!("{local}:127.0.0.1:{}", home.port);
    let mut ssh = Command::new("ssh")
        .args(home.ssh_args("alice", &["-N", "-L", &spec, "alice@127.0.0.1"]))
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut conn = wait("the forwarded port to listen", || {
        TcpStream::connect(("127.0.0.1", local)).map_err(|e| e.to_string())
    });
    conn.set_read_timeout(Some(Duration::from_secs(10)))
        .unwrap();
    let mut buf = [0u8; 64];
    let n = conn.read(&mut buf).unwrap_or(0);
    assert_eq!(n, 0, "nothing came through the tunnel: {:?}", &buf[..n]);
    home.wait_log("refused port forwarding (direct-tcpip to 127.0.0.1");
    let _ = ssh.kill();
    let _ = ssh.wait();

    // Remote forwarding: refused at the request.
    let out = Command::new("ssh")
        .args(home.ssh_args(
            "alice",
            &[
                "-N",
                "-o",
                "ExitOnForwardFailure=yes",
                "-R",
                "0:127.0.0.1:9",
                "alice@127.0.0.1",
            ],
        ))
        .stdin(Stdio::null())
        .output()
        .unwrap();
    assert_ne!(out.status.code(), Some(0), "{out:?}");
    home.wait_log("refused remote port forwarding");
}

#[test]
fn a_killed_client_leaves_the_session_count_where_it_was() {
    if !prereq::available(tools_missing()) {
        return;
    }
    let home = Home::new();
    let _server = home.serve(&[]);
    let mut ssh = Command::new("ssh")
        .args(home.ssh_args("alice", &["-tt", "alice@127.0.0.1"]))
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    home.wait_log("(1 active)");
    ssh.kill().unwrap(); // SIGKILL
    let _ = ssh.wait();
    home.wait_log("session ended (0 active)");
}

#[test]
fn a_watcher_follows_the_presenter() {
    if !prereq::available(tools_missing()) {
        return;
    }
    let home = Home::new();
    let t = Tmux::start("watch");
    t.window("w");
    t.resize("w", 100, 30);
    let h = home.dir.path().display();
    let args = home.serve_args(&["--present"]);
    t.run(
        "main",
        &format!(
            "env HOME={h} XDG_CONFIG_HOME={h}/config XDG_DATA_HOME={h}/data TERM=xterm-256color \
             LANG=C.UTF-8 {} {}",
            bin(),
            args.join(" ")
        ),
    );
    t.wait_for("main", &["nav/basic #0", "│bayes│"]);
    home.wait_listening();
    t.run("w", &home.ssh_line("watch"));
    let w0 = t.wait_for("w", &["nav/basic #0", "│bayes│"]);
    assert_eq!(widest(&w0), 100, "the watcher draws at its own size:\n{w0}");

    // The presenter steps; the watcher shows the same trajectory.
    t.keys("main", &["s", "s", "s", "s"]);
    let p = wait("the presenter to step", || {
        let s = t.screen("main");
        let tr = trajectory(&s);
        if tr != trajectory(&w0) && !tr.is_empty() {
            Ok(tr)
        } else {
            Err(s)
        }
    });
    std::thread::sleep(Duration::from_millis(300));
    let p = trajectory(&t.screen("main")).max(p);
    wait("the watcher to follow", || {
        let s = t.screen("w");
        if trajectory(&s) == p {
            Ok(())
        } else {
            Err(format!("{p}\n{s}"))
        }
    });

    // What covers the presenter's panes covers the watcher's: help, then a picker.
    t.keys("main", &["?"]);
    t.wait_for("main", &["Keys (? closes)"]);
    t.wait_for("w", &["Keys (? closes)"]);
    t.keys("main", &["?"]);
    wait("the watcher's help to close", || {
        let s = t.screen("w");
        if s.contains("Keys (? closes)") {
            Err(s)
        } else {
            Ok(())
        }
    });
    t.keys("main", &["T"]);
    t.wait_for("w", &["Task (Enter picks)", "nav/perturbed"]);
    t.keys("main", &["Escape"]);
    wait("the watcher's picker to close", || {
        let s = t.screen("w");
        if s.contains("Task (Enter picks)") {
            Err(s)
        } else {
            Ok(())
        }
    });

    // A watcher's step key does nothing to the presenter.
    t.keys("w", &["s", "s"]);
    std::thread::sleep(Duration::from_millis(500));
    assert_eq!(trajectory(&t.screen("main")), p);
    t.keys("w", &["q"]);
    t.wait_for("w", &["exit=0"]);
    t.keys("main", &["q"]);
}

#[test]
fn a_game_played_by_hand_over_ssh_is_in_the_report() {
    if !prereq::available(tools_missing()) {
        return;
    }
    let home = Home::new();
    let db = home.path("class.db");
    let _server = home.serve(&["--db", &db.display().to_string()]);
    let t = Tmux::start("human");
    t.window("a");
    t.run(
        "a",
        &home.ssh_line("play --task nav/basic --instance 2 --agent human"),
    );
    t.wait_for("a", &["action>", "│human│"]);
    let task: infoseeker::env::TaskId = "nav/basic".parse().unwrap();
    let plan = infoseeker::env::Env::open(task, 2)
        .unwrap()
        .solve()
        .unwrap();
    for (i, action) in plan.iter().enumerate() {
        t.tmux(&["send-keys", "-t", "t:a", "-l", action]);
        t.keys("a", &["Enter"]);
        t.wait_for("a", &[&format!("step {}:", i + 1)]);
    }
    t.wait_for("a", &["success"]);
    // A second game left unfinished stores nothing.
    t.keys("a", &["R"]);
    t.wait_for("a", &["action>"]);
    t.tmux(&["send-keys", "-t", "t:a", "-l", &plan[0]]);
    t.keys("a", &["Enter"]);
    t.wait_for("a", &["step 1:"]);
    t.keys("a", &["C-c"]);
    t.wait_for("a", &["exit=0"]);
    home.wait_log("stored nav/basic instance 2 played by alice");

    let report = |extra: &[&str]| {
        let out = Command::new(bin())
            .args(["report", "--db", &db.display().to_string()])
            .args(extra)
            .output()
            .unwrap();
        assert!(out.status.success(), "{out:?}");
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    let pooled = report(&[]);
    let row = pooled
        .lines()
        .find(|l| l.starts_with("| human |"))
        .unwrap_or_else(|| panic!("no human row:\n{pooled}"));
    assert!(row.contains("100"), "one game, won: {row}");
    let split = report(&["--by-player"]);
    assert!(
        split.lines().any(|l| l.starts_with("| human: alice |")),
        "{split}"
    );
    // Exactly one row stored: the unfinished game is not there.
    let conn = rusqlite::Connection::open(&db).unwrap();
    let n: i64 = conn
        .query_row(
            "SELECT COUNT(*) FROM episodes WHERE player = 'alice'",
            [],
            |r| r.get(0),
        )
        .unwrap();
    assert_eq!(n, 1);
}

#[test]
fn limits_a_full_classroom_an_idle_session_and_an_open_network_address() {
    if !prereq::available(tools_missing()) {
        return;
    }
    let home = Home::new();
    let _server = home.serve(&["--max-sessions", "1", "--idle-timeout", "3s"]);
    let start = || {
        Command::new("ssh")
            .args(home.ssh_args("alice", &["-tt", "alice@127.0.0.1"]))
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap()
    };
    let mut first = start();
    // The client's input stays open (its end would end the session).
    let _keyboard = first.stdin.take();
    home.wait_log("(1 active)");
    // The next one is told the classroom is full, in one line, with status 1.
    let second = start().wait_with_output().unwrap();
    assert_eq!(second.status.code(), Some(1), "{second:?}");
    let text = String::from_utf8_lossy(&second.stdout);
    assert!(
        text.contains("the classroom is full (1 sessions)"),
        "{text}"
    );
    // The first ends by itself after its idle time, with status 0.
    let out = first.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(0));
    assert!(
        String::from_utf8_lossy(&out.stdout).contains("ended after its idle time"),
        "{out:?}"
    );
    home.wait_log("session ended (0 active)");

    // Beyond loopback, no authentication is refused before anything listens.
    let mut cmd = Command::new(bin());
    cmd.args(["serve", "--listen", "0.0.0.0:0", "--open", "--host-key"])
        .arg(home.path("host_key"));
    home.env(&mut cmd);
    let out = cmd.output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("refusing to listen on 0.0.0.0:0 without authentication"),
        "{err}"
    );
}

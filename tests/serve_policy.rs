//! The classroom server's policy against the real OpenSSH client on loopback: the class
//! password lets in and a wrong one is refused after three attempts; SFTP and other
//! subsystems, X11 and agent forwarding are refused (a session that asked for the forwarding
//! still plays); the client's `TERM` and `NO_COLOR` decide the session's colours; an idle
//! session is warned before it ends. Without ssh, ssh-keygen or tmux each test fails under
//! `CI=true` and is skipped, saying why, elsewhere.

#[path = "support/prereq.rs"]
mod prereq;

#[path = "support/classroom.rs"]
mod classroom;

use classroom::*;
use std::process::{Command, Stdio};

const PASSWORD: &str = "sesame-4711";

#[test]
fn the_class_password_lets_in_and_a_wrong_one_is_refused_after_three_attempts() {
    if !prereq::available(tools_missing()) {
        return;
    }
    let home = Home::with_password(PASSWORD);
    let _server = home.serve(&[]);

    // A wrong password: the client would ask five times; three are evaluated, and the next
    // request ends the connection.
    let out = home
        .password_ssh("askpass-wrong", &["-T", "alice@127.0.0.1", "watch"])
        .stdin(Stdio::null())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(255), "{out:?}");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("Too many authentication attempts"), "{err}");
    let log = home.wait_log("password authentication refused (attempt 3 of 3)");
    assert!(log.contains("(attempt 2 of 3)"), "{log}");
    assert!(!log.contains("attempt 4"), "{log}");
    assert!(!log.contains("authenticated by"), "{log}");
    let asked = home.password_prompts();
    assert!((3..5).contains(&asked), "asked {asked} times of five");

    // The right one: a playground, and `q` gives the client's shell status 0.
    let t = Tmux::start("password");
    t.window("a");
    let ssh = home.password_ssh("askpass", &["-tt", "alice@127.0.0.1"]);
    let args: Vec<String> = ssh
        .get_args()
        .map(|a| a.to_string_lossy().into_owned())
        .collect();
    t.run(
        "a",
        &format!(
            "env LANG=C.UTF-8 SSH_ASKPASS={} SSH_ASKPASS_REQUIRE=force ssh {}; echo \"exit=$?\"",
            home.path("askpass").display(),
            args.join(" ")
        ),
    );
    t.wait_for("a", &["nav/basic #0", "│bayes│"]);
    let log = home.wait_log("alice: authenticated by password");
    assert!(
        !log.contains(PASSWORD),
        "the password is never logged:\n{log}"
    );
    t.keys("a", &["q"]);
    t.wait_for("a", &["exit=0"]);
    home.wait_log("session ended (0 active)");
}

#[test]
fn sftp_and_other_subsystems_are_refused() {
    if !prereq::available(tools_missing()) {
        return;
    }
    let home = Home::new();
    let _server = home.serve(&[]);
    let batch = home.path("sftp-batch");
    let stolen = home.path("stolen");
    std::fs::write(&batch, format!("get /etc/hostname {}\n", stolen.display())).unwrap();
    let out = Command::new("sftp")
        .args([
            "-F",
            "/dev/null",
            "-P",
            &home.port.to_string(),
            "-i",
            &home.path("alice").display().to_string(),
            "-o",
            "StrictHostKeyChecking=no",
            "-o",
            "UserKnownHostsFile=/dev/null",
            "-o",
            "IdentitiesOnly=yes",
            "-o",
            "BatchMode=yes",
            "-b",
            &batch.display().to_string(),
            "alice@127.0.0.1",
        ])
        .stdin(Stdio::null())
        .output()
        .unwrap();
    assert_ne!(out.status.code(), Some(0), "{out:?}");
    assert!(!stolen.exists(), "nothing came over SFTP");
    home.wait_log("alice: refused the subsystem sftp");

    // Any other subsystem, asked for with `ssh -s`.
    let out = Command::new("ssh")
        .args(home.ssh_args("alice", &["-T", "-s", "alice@127.0.0.1", "netconf"]))
        .stdin(Stdio::null())
        .output()
        .unwrap();
    assert_ne!(out.status.code(), Some(0), "{out:?}");
    home.wait_log("alice: refused the subsystem netconf");
    assert!(!home.log().contains("session started"), "{}", home.log());
}

#[test]
fn x11_and_agent_forwarding_are_refused_and_the_session_still_plays() {
    if !prereq::available(tools_missing()) {
        return;
    }
    let home = Home::new();
    let _server = home.serve(&[]);
    // A real agent for `ssh -A` to offer (the client asks only when it can reach one).
    let sock = home.path("agent.sock");
    let agent = Command::new("ssh-agent")
        .args(["-D", "-a"])
        .arg(&sock)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let _agent = Served(agent);
    wait("the agent's socket", || {
        if sock.exists() {
            Ok(())
        } else {
            Err(String::new())
        }
    });
    let t = Tmux::start("forward");
    t.window("a");
    // `-Y` asks for X11 forwarding even without an X server (with made-up credentials).
    let args = home.ssh_args("alice", &["-tt", "-A", "-Y", "alice@127.0.0.1"]);
    t.run(
        "a",
        &format!(
            "env LANG=C.UTF-8 DISPLAY=127.0.0.1:77 SSH_AUTH_SOCK={} ssh {}; echo \"exit=$?\"",
            sock.display(),
            args.join(" ")
        ),
    );
    t.wait_for("a", &["nav/basic #0", "│bayes│"]);
    let log = home.wait_log("alice: refused X11 forwarding");
    assert!(log.contains("alice: refused agent forwarding"), "{log}");
    assert!(log.contains("(1 active)"), "{log}");
    // The session plays on: a step moves the episode.
    let before = trajectory(&t.screen("a"));
    t.keys("a", &["s", "s"]);
    wait("the session to step", || {
        let s = t.screen("a");
        if trajectory(&s) != before {
            Ok(())
        } else {
            Err(s)
        }
    });
    t.keys("a", &["q"]);
    t.wait_for("a", &["exit=0"]);
}

/// Whether a screen captured with its escape sequences (`capture-pane -e`) sets a colour:
/// an SGR parameter for a foreground or background colour (30-38, 40-48, 90-97, 100-107; 39
/// and 49 are the terminal's defaults).
fn has_colour(screen: &str) -> bool {
    screen.split("\x1b[").skip(1).any(|seq| {
        let Some(end) = seq.find('m') else {
            return false;
        };
        let params = &seq[..end];
        params.chars().all(|c| c.is_ascii_digit() || c == ';')
            && params.split(';').any(|p| {
                p.parse::<u32>()
                    .is_ok_and(|n| matches!(n, 30..=38 | 40..=48 | 90..=97 | 100..=107))
            })
    })
}

#[test]
fn the_clients_term_and_no_color_decide_the_colours() {
    if !prereq::available(tools_missing()) {
        return;
    }
    let home = Home::new();
    let _server = home.serve(&[]);
    let t = Tmux::start("colour");
    let args = home
        .ssh_args(
            "alice",
            &["-tt", "-o", "SendEnv=NO_COLOR", "alice@127.0.0.1"],
        )
        .join(" ");
    for (window, env) in [
        ("plain", "TERM=xterm-256color"),
        ("nocolor", "TERM=xterm-256color NO_COLOR=1"),
        ("dumb", "TERM=dumb"),
    ] {
        t.window(window);
        t.run(
            window,
            &format!("env LANG=C.UTF-8 {env} ssh {args}; echo \"exit=$?\""),
        );
    }
    let coloured = |w: &str| {
        t.wait_for(w, &["nav/basic #0", "│bayes│", "Trajectory"]);
        has_colour(&t.tmux(&["capture-pane", "-e", "-p", "-t", &format!("t:{w}")]))
    };
    assert!(coloured("plain"), "an ordinary terminal is drawn in colour");
    assert!(!coloured("nocolor"), "NO_COLOR=1 reached the session");
    assert!(!coloured("dumb"), "TERM=dumb reached the session");
    for w in ["plain", "nocolor", "dumb"] {
        t.keys(w, &["q"]);
        t.wait_for(w, &["exit=0"]);
    }
}

#[test]
fn an_idle_session_is_warned_before_it_ends() {
    if !prereq::available(tools_missing()) {
        return;
    }
    let home = Home::new();
    // The warning comes half-way through a timeout this short.
    let _server = home.serve(&["--idle-timeout", "6s"]);
    let t = Tmux::start("idle");
    t.window("a");
    t.run("a", &home.ssh_line(""));
    t.wait_for("a", &["nav/basic #0", "│bayes│"]);
    let warned = t.wait_for("a", &["no key for a while"]);
    assert!(
        !warned.contains("exit="),
        "warned while the session runs:\n{warned}"
    );
    let ended = t.wait_for("a", &["ended after its idle time", "exit=0"]);
    assert!(!ended.contains("no key for a while"), "{ended}");
    home.wait_log("session ended (0 active)");
}

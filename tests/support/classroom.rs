//! What the classroom server's end-to-end tests share: a private home with keys (alice's
//! authorized, mallory's not), the server started in the background on a free loopback port,
//! the OpenSSH client's arguments, and a private tmux server with one window per client.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The binary under test; `INFOSEEKER_TEST_BIN` points elsewhere when a shared target
/// directory's `debug/infoseeker` may belong to another checkout.
pub fn bin() -> String {
    std::env::var("INFOSEEKER_TEST_BIN")
        .unwrap_or_else(|_| env!("CARGO_BIN_EXE_infoseeker").to_string())
}

pub fn tools_missing() -> Option<String> {
    let tools = [
        ("ssh", "-V"),
        ("ssh-keygen", "-?"),
        ("sftp", "-?"),
        ("ssh-agent", "-?"),
        ("tmux", "-V"),
    ];
    for (tool, arg) in tools {
        if let Err(e) = Command::new(tool).arg(arg).output() {
            return Some(format!(
                "{tool} is not installed ({e}; apt-get install openssh-client tmux)"
            ));
        }
    }
    None
}

/// Waits (bounded) until `f` gives something; panics with `what` and the last value seen.
pub fn wait<T>(what: &str, mut f: impl FnMut() -> Result<T, String>) -> T {
    let deadline = Instant::now() + Duration::from_secs(25);
    loop {
        match f() {
            Ok(v) => return v,
            Err(last) if Instant::now() > deadline => panic!("waited for {what}; last:\n{last}"),
            Err(_) => std::thread::sleep(Duration::from_millis(100)),
        }
    }
}

pub fn free_port() -> u16 {
    let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    l.local_addr().unwrap().port()
}

pub fn keygen(path: &Path) {
    let ok = Command::new("ssh-keygen")
        .args(["-q", "-t", "ed25519", "-N", "", "-C", "test", "-f"])
        .arg(path)
        .status()
        .unwrap()
        .success();
    assert!(ok, "ssh-keygen failed");
}

/// A private home with alice's key authorized and mallory's not.
pub struct Home {
    pub dir: tempfile::TempDir,
    pub port: u16,
    /// How the server authenticates (its command-line options).
    pub auth: Vec<String>,
}

impl Home {
    pub fn new() -> Home {
        let dir = tempfile::tempdir().unwrap();
        keygen(&dir.path().join("alice"));
        keygen(&dir.path().join("mallory"));
        let alice = std::fs::read_to_string(dir.path().join("alice.pub")).unwrap();
        std::fs::write(dir.path().join("authorized_keys"), alice).unwrap();
        let auth = vec![
            "--authorized-keys".to_string(),
            dir.path().join("authorized_keys").display().to_string(),
        ];
        Home {
            dir,
            port: free_port(),
            auth,
        }
    }

    /// A home whose server asks for the class password `password` instead of a key, with
    /// `askpass` (a script that prints `password` to the client's prompt and counts the
    /// prompts in `asked`) and `askpass-wrong` (the same with a wrong password).
    pub fn with_password(password: &str) -> Home {
        let mut home = Home::new();
        let file = home.path("class-password");
        std::fs::write(&file, format!("{password}\n")).unwrap();
        home.auth = vec!["--password-file".to_string(), file.display().to_string()];
        for (name, said) in [("askpass", password), ("askpass-wrong", "not-the-password")] {
            let script = home.path(name);
            let count = home.path("asked");
            std::fs::write(
                &script,
                format!(
                    "#!/bin/sh\necho x >> '{}'\necho '{said}'\n",
                    count.display()
                ),
            )
            .unwrap();
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(&script, std::fs::Permissions::from_mode(0o700)).unwrap();
        }
        home
    }

    /// How many times the client asked for a password.
    pub fn password_prompts(&self) -> usize {
        std::fs::read_to_string(self.path("asked"))
            .unwrap_or_default()
            .lines()
            .count()
    }

    /// The ssh client's arguments for password authentication (up to five prompts: the
    /// server's limit is what stops it), answered by the script `askpass` with no terminal.
    pub fn password_ssh(&self, askpass: &str, extra: &[&str]) -> Command {
        let mut cmd = Command::new("ssh");
        cmd.args([
            "-F",
            "/dev/null",
            "-p",
            &self.port.to_string(),
            "-o",
            "StrictHostKeyChecking=no",
            "-o",
            "UserKnownHostsFile=/dev/null",
            "-o",
            "PubkeyAuthentication=no",
            "-o",
            "PreferredAuthentications=password",
            "-o",
            "NumberOfPasswordPrompts=5",
            "-o",
            "LogLevel=ERROR",
            "-o",
            "SendEnv=LANG",
        ])
        .args(extra)
        .env("SSH_ASKPASS", self.path(askpass))
        .env("SSH_ASKPASS_REQUIRE", "force")
        .env_remove("DISPLAY")
        .env_remove("SSH_AUTH_SOCK");
        cmd
    }

    pub fn path(&self, rel: &str) -> PathBuf {
        self.dir.path().join(rel)
    }

    pub fn log(&self) -> String {
        std::fs::read_to_string(self.path("serve.log")).unwrap_or_default()
    }

    /// The server's command line (its own home, log file, authorized keys).
    pub fn serve_args(&self, extra: &[&str]) -> Vec<String> {
        let mut v: Vec<String> = [
            "serve",
            "--listen",
            &format!("127.0.0.1:{}", self.port),
            "--host-key",
            &self.path("host_key").display().to_string(),
            "--log",
            &self.path("serve.log").display().to_string(),
            "--task",
            "nav/basic",
            "--agent",
            "bayes",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        v.extend(self.auth.iter().cloned());
        v.extend(extra.iter().map(|s| s.to_string()));
        v
    }

    pub fn env(&self, cmd: &mut Command) {
        let h = self.dir.path();
        cmd.env("HOME", h)
            .env("XDG_CONFIG_HOME", h.join("config"))
            .env("XDG_DATA_HOME", h.join("data"))
            .env("XDG_CACHE_HOME", h.join("cache"));
    }

    /// Starts the server in the background and waits until it listens.
    pub fn serve(&self, extra: &[&str]) -> Served {
        let mut cmd = Command::new(bin());
        cmd.args(self.serve_args(extra))
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped());
        self.env(&mut cmd);
        let child = cmd.spawn().unwrap();
        let served = Served(child);
        self.wait_listening();
        served
    }

    pub fn wait_listening(&self) {
        wait("the server to listen", || {
            let log = self.log();
            if log.contains("listening on") {
                Ok(())
            } else {
                Err(log)
            }
        });
    }

    pub fn wait_log(&self, want: &str) -> String {
        wait(&format!("{want:?} in the log"), || {
            let log = self.log();
            if log.contains(want) {
                Ok(log)
            } else {
                Err(log)
            }
        })
    }

    /// The ssh client's arguments for `user` with `key` (no user config, no known hosts).
    pub fn ssh_args(&self, key: &str, extra: &[&str]) -> Vec<String> {
        let mut v: Vec<String> = vec![
            "-F".into(),
            "/dev/null".into(),
            "-p".into(),
            self.port.to_string(),
            "-i".into(),
            self.path(key).display().to_string(),
            "-o".into(),
            "StrictHostKeyChecking=no".into(),
            "-o".into(),
            "UserKnownHostsFile=/dev/null".into(),
            "-o".into(),
            "IdentitiesOnly=yes".into(),
            "-o".into(),
            "BatchMode=yes".into(),
            "-o".into(),
            "LogLevel=ERROR".into(),
            "-o".into(),
            "SendEnv=LANG".into(),
        ];
        v.extend(extra.iter().map(|s| s.to_string()));
        v
    }

    /// The shell line that runs ssh in a tmux window and prints its exit status after.
    pub fn ssh_line(&self, command: &str) -> String {
        let args = self.ssh_args("alice", &["-tt", "alice@127.0.0.1"]);
        let quoted = if command.is_empty() {
            String::new()
        } else {
            format!(" '{command}'")
        };
        format!(
            "env LANG=C.UTF-8 ssh {}{quoted}; echo \"exit=$?\"",
            args.join(" ")
        )
    }
}

/// The background server, killed when the test ends.
pub struct Served(pub Child);

impl Drop for Served {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// A private tmux server with one window per client.
pub struct Tmux {
    socket: String,
}

impl Tmux {
    pub fn start(name: &str) -> Tmux {
        let t = Tmux {
            socket: format!("infoseeker-serve-{name}-{}", std::process::id()),
        };
        t.tmux(&[
            "new-session",
            "-d",
            "-s",
            "t",
            "-n",
            "main",
            "-x",
            "80",
            "-y",
            "24",
            "sh",
        ]);
        t
    }

    pub fn tmux(&self, args: &[&str]) -> String {
        let out = Command::new("tmux")
            .args(["-L", &self.socket, "-f", "/dev/null"])
            .args(args)
            .output()
            .unwrap();
        String::from_utf8_lossy(&out.stdout).into_owned()
    }

    pub fn window(&self, name: &str) {
        self.tmux(&["new-window", "-d", "-t", "t", "-n", name, "sh"]);
        self.resize(name, 80, 24);
    }

    pub fn resize(&self, name: &str, x: u16, y: u16) {
        self.tmux(&[
            "resize-window",
            "-t",
            &format!("t:{name}"),
            "-x",
            &x.to_string(),
            "-y",
            &y.to_string(),
        ]);
    }

    pub fn run(&self, window: &str, line: &str) {
        self.tmux(&["send-keys", "-t", &format!("t:{window}"), "-l", line]);
        self.keys(window, &["Enter"]);
    }

    pub fn keys(&self, window: &str, keys: &[&str]) {
        for k in keys {
            self.tmux(&["send-keys", "-t", &format!("t:{window}"), k]);
        }
    }

    pub fn screen(&self, window: &str) -> String {
        self.tmux(&["capture-pane", "-p", "-t", &format!("t:{window}")])
    }

    pub fn wait_for(&self, window: &str, want: &[&str]) -> String {
        wait(&format!("{want:?} in window {window}"), || {
            let s = self.screen(window);
            if want.iter().all(|w| s.contains(w)) {
                Ok(s)
            } else {
                Err(s)
            }
        })
    }
}

impl Drop for Tmux {
    fn drop(&mut self) {
        self.tmux(&["kill-server"]);
    }
}

/// The `Trajectory · n/m` part of a screen's trajectory title.
pub fn trajectory(screen: &str) -> String {
    screen
        .lines()
        .find_map(|l| {
            let at = l.find("Trajectory · ")?;
            let rest = &l[at..];
            let end = rest[("Trajectory · ").len()..]
                .find(' ')
                .map_or(rest.len(), |e| e + "Trajectory · ".len());
            Some(rest[..end].to_string())
        })
        .unwrap_or_default()
}

pub fn widest(screen: &str) -> usize {
    screen
        .lines()
        .map(|l| l.trim_end().chars().count())
        .max()
        .unwrap_or(0)
}

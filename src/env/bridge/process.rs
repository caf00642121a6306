//! A bridge's process: spawned from an argument list (never a shell), one request line in and
//! one answer line out within a timeout, stderr kept as a bounded tail, killed and reaped when
//! dropped.

use std::collections::VecDeque;
use std::io::{BufRead, BufReader, Read, Write};
use std::path::PathBuf;
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

/// Bytes of stderr kept: the tail a failure report shows.
pub const STDERR_TAIL: usize = 4096;
/// The longest answer line accepted (a longer one is malformed).
pub const MAX_LINE: usize = 4 << 20;
/// How long the stderr reader gets to drain after the process ended.
const DRAIN: Duration = Duration::from_millis(300);

/// How talking to the process failed.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Failure {
    /// The program could not be started.
    Spawn(String),
    /// No answer within the timeout.
    Timeout(Duration),
    /// The process closed its output (it exited or crashed).
    Exited(String),
    /// The request could not be written (the process is gone).
    Write(String),
    /// The answer line is too long or not UTF-8.
    Unreadable(String),
}

/// How to start a bridge.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Launch {
    /// Program and arguments.
    pub argv: Vec<String>,
    pub cwd: Option<PathBuf>,
}

/// A running bridge process.
pub struct Process {
    child: Child,
    stdin: Option<ChildStdin>,
    lines: Receiver<Result<String, String>>,
    tail: Arc<Mutex<VecDeque<u8>>>,
    stderr_done: Option<JoinHandle<()>>,
}

impl std::fmt::Debug for Process {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Process")
            .field("pid", &self.child.id())
            .finish_non_exhaustive()
    }
}

impl Process {
    pub fn spawn(launch: &Launch) -> Result<Process, Failure> {
        let Some((program, args)) = launch.argv.split_first() else {
            return Err(Failure::Spawn("the command is empty".to_string()));
        };
        let mut cmd = Command::new(program);
        cmd.args(args)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        if let Some(dir) = &launch.cwd {
            cmd.current_dir(dir);
        }
        let mut child = cmd
            .spawn()
            .map_err(|e| Failure::Spawn(format!("cannot start {program}: {e}")))?;
        let stdin = child.stdin.take();
        let (tx, lines) = channel();
        if let Some(out) = child.stdout.take() {
            std::thread::spawn(move || {
                let mut reader = BufReader::new(out);
                loop {
                    let mut buf = Vec::new();
                    let read = (&mut reader)
                        .take(MAX_LINE as u64 + 1)
                        .read_until(b'\n', &mut buf);
                    let line = match read {
                        Ok(0) => break,
                        Ok(_) if buf.len() > MAX_LINE => {
                            Err(format!("an answer longer than {MAX_LINE} bytes"))
                        }
                        Ok(_) => String::from_utf8(buf)
                            .map_err(|_| "an answer that is not UTF-8".to_string()),
                        Err(e) => Err(e.to_string()),
                    };
                    let stop = line.is_err();
                    if tx.send(line).is_err() || stop {
                        break;
                    }
                }
            });
        }
        let tail = Arc::new(Mutex::new(VecDeque::with_capacity(STDERR_TAIL)));
        let stderr_done = child.stderr.take().map(|mut err| {
            let tail = Arc::clone(&tail);
            std::thread::spawn(move || {
                let mut chunk = [0u8; 1024];
                while let Ok(n) = err.read(&mut chunk) {
                    if n == 0 {
                        break;
                    }
                    if let Ok(mut t) = tail.lock() {
                        t.extend(&chunk[..n]);
                        let excess = t.len().saturating_sub(STDERR_TAIL);
                        t.drain(..excess);
                    }
                }
            })
        });
        Ok(Process {
            child,
            stdin,
            lines,
            tail,
            stderr_done,
        })
    }

    /// The process id (tests check that it is gone after the episode).
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Sends one line and waits at most `timeout` for the answer line.
    pub fn round_trip(&mut self, line: &str, timeout: Duration) -> Result<String, Failure> {
        let Some(stdin) = self.stdin.as_mut() else {
            return Err(Failure::Write("the bridge's input is closed".to_string()));
        };
        let written = stdin
            .write_all(line.as_bytes())
            .and_then(|()| stdin.write_all(b"\n"))
            .and_then(|()| stdin.flush());
        if let Err(e) = written {
            return Err(Failure::Write(e.to_string()));
        }
        match self.lines.recv_timeout(timeout) {
            Ok(Ok(answer)) => Ok(answer),
            Ok(Err(e)) => Err(Failure::Unreadable(e)),
            Err(RecvTimeoutError::Timeout) => Err(Failure::Timeout(timeout)),
            Err(RecvTimeoutError::Disconnected) => Err(Failure::Exited(self.exit_status())),
        }
    }

    fn exit_status(&mut self) -> String {
        // The output closed: the process has ended or is about to.
        for _ in 0..20 {
            if let Ok(Some(status)) = self.child.try_wait() {
                return status.to_string();
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        "it closed its output".to_string()
    }

    /// Kills the process (if it still runs), reaps it, and returns the tail of its stderr.
    pub fn kill(&mut self) -> String {
        self.stdin = None;
        let _ = self.child.kill();
        let _ = self.child.wait();
        if let Some(h) = self.stderr_done.take() {
            // The reader ends at end of file; a grandchild holding the pipe must not hang us.
            let deadline = std::time::Instant::now() + DRAIN;
            while !h.is_finished() && std::time::Instant::now() < deadline {
                std::thread::sleep(Duration::from_millis(5));
            }
        }
        self.stderr_tail()
    }

    /// Ends the process politely: closes its input, waits briefly, then kills it.
    pub fn close(&mut self, grace: Duration) {
        self.stdin = None;
        let deadline = std::time::Instant::now() + grace;
        while std::time::Instant::now() < deadline {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        self.kill();
    }

    /// The last [`STDERR_TAIL`] bytes the process wrote to stderr, as text (not yet sanitised).
    pub fn stderr_tail(&self) -> String {
        let bytes: Vec<u8> = match self.tail.lock() {
            Ok(t) => t.iter().copied().collect(),
            Err(_) => Vec::new(),
        };
        String::from_utf8_lossy(&bytes).into_owned()
    }
}

impl Drop for Process {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
        }
        let _ = self.child.wait();
    }
}

//! One SSH connection: authentication against the server's policy, one session channel with
//! a terminal, and a refusal (logged) for everything this server does not serve: subsystems
//! such as SFTP, port forwarding of every kind, X11 and agent forwarding.

use super::auth::Policy;
use super::log::clean;
use super::session::{self, Input, Start};
use super::{Request, Shared};
use crate::tui::remote::RemoteSize;
use russh::keys::PrivateKey;
use russh::server::{Auth, ChannelOpenHandle, Msg, Session};
use russh::{Channel, ChannelId, MethodKind, MethodSet, Pty};
use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use tokio::sync::mpsc::{UnboundedSender, unbounded_channel};
use tokio::task::JoinHandle;

/// At most this many authentication attempts per connection.
pub const MAX_AUTH_ATTEMPTS: usize = 3;

/// The one authentication method `policy` uses.
fn method_of(policy: &Policy) -> MethodKind {
    match policy {
        Policy::Keys(_) => MethodKind::PublicKey,
        Policy::Password(_) => MethodKind::Password,
        Policy::Open => MethodKind::None,
    }
}

/// The SSH configuration: the host key, the one method the policy uses, the attempt limit.
pub fn config(key: PrivateKey, policy: &Policy) -> russh::server::Config {
    russh::server::Config {
        methods: MethodSet::from(&[method_of(policy)][..]),
        auth_rejection_time: std::time::Duration::from_millis(500),
        auth_rejection_time_initial: Some(std::time::Duration::ZERO),
        keys: vec![key],
        // The connection's handler counts the attempts and evaluates no more than
        // MAX_AUTH_ATTEMPTS; russh also counts the `none` request every client starts with,
        // and cuts a connection that keeps asking after that.
        max_auth_attempts: MAX_AUTH_ATTEMPTS + 1,
        // Idle sessions are ended by the session's own timer (after a warning); a dead peer
        // is found by keepalives.
        inactivity_timeout: None,
        keepalive_interval: Some(std::time::Duration::from_secs(30)),
        keepalive_max: 3,
        nodelay: true,
        ..Default::default()
    }
}

/// Accepts connections until the task is aborted; each runs on its own task.
pub async fn accept_loop(
    listener: tokio::net::TcpListener,
    config: Arc<russh::server::Config>,
    shared: Arc<Shared>,
) {
    loop {
        let (stream, peer) = match listener.accept().await {
            Ok(c) => c,
            Err(e) => {
                shared.log.line(&format!("accept failed: {e}"));
                tokio::time::sleep(std::time::Duration::from_millis(100)).await;
                continue;
            }
        };
        let _ = stream.set_nodelay(true);
        shared.log.line(&format!("connection from {peer}"));
        let handler = Connection::new(shared.clone(), peer);
        let config = config.clone();
        let shared = shared.clone();
        tokio::spawn(async move {
            let outcome = match russh::server::run_stream(config, stream, handler).await {
                Ok(running) => running.await,
                Err(e) => Err(e),
            };
            match outcome {
                Ok(()) => shared.log.line(&format!("{peer} disconnected")),
                Err(e) => shared.log.line(&format!("{peer} disconnected: {e}")),
            }
        });
    }
}

/// What the client asked for on its session channel before the shell or exec request.
#[derive(Default)]
struct Pending {
    pty: Option<RemoteSize>,
    term: Option<String>,
    env: Vec<(String, String)>,
}

/// A session slot: counted while held.
struct Slot(Arc<Shared>);

impl Drop for Slot {
    fn drop(&mut self) {
        let left = self.0.sessions.fetch_sub(1, Ordering::SeqCst) - 1;
        self.0.log.line(&format!("session ended ({left} active)"));
    }
}

/// The handler of one connection.
pub struct Connection {
    shared: Arc<Shared>,
    peer: SocketAddr,
    user: String,
    attempts: usize,
    channel: Option<ChannelId>,
    pending: Pending,
    input: Option<UnboundedSender<Input>>,
    task: Option<JoinHandle<()>>,
}

impl Drop for Connection {
    /// A dropped connection ends its session at once: the task and all it started stop.
    fn drop(&mut self) {
        if let Some(t) = self.task.take() {
            t.abort();
        }
    }
}

/// The environment variables a client may set for its playground.
const CLIENT_ENV: &[&str] = &["NO_COLOR", "COLORTERM", "LANG", "LC_ALL", "LC_CTYPE"];

impl Connection {
    fn new(shared: Arc<Shared>, peer: SocketAddr) -> Self {
        Connection {
            shared,
            peer,
            user: String::new(),
            attempts: 0,
            channel: None,
            pending: Pending::default(),
            input: None,
            task: None,
        }
    }

    fn log(&self, what: &str) {
        self.shared.log.line(&format!(
            "{} {}: {what}",
            self.peer,
            if self.user.is_empty() {
                "-".to_string()
            } else {
                clean(&self.user)
            }
        ));
    }

    /// Whether this connection has used all its attempts (a further one is not evaluated).
    fn out_of_attempts(&self) -> bool {
        self.attempts >= MAX_AUTH_ATTEMPTS
    }

    /// A refusal that lets the client try the policy's method again while it has attempts
    /// left, and offers it nothing after the last (the OpenSSH client then gives up).
    fn rejection(&self) -> Auth {
        let methods = if self.out_of_attempts() {
            MethodSet::empty()
        } else {
            MethodSet::from(&[method_of(&self.shared.policy)][..])
        };
        Auth::Reject {
            proceed_with_methods: Some(methods),
            partial_success: false,
        }
    }

    /// Counts an attempt and logs its outcome; `check` is only asked while attempts are left.
    fn outcome(&mut self, user: &str, method: &str, check: impl FnOnce(&Policy) -> bool) -> Auth {
        self.user = user.to_string();
        if self.out_of_attempts() {
            self.log(&format!(
                "{method} authentication not evaluated: all {MAX_AUTH_ATTEMPTS} attempts used"
            ));
            return self.rejection();
        }
        self.attempts += 1;
        if check(&self.shared.policy) {
            self.log(&format!("authenticated by {method}"));
            return Auth::Accept;
        }
        self.log(&format!(
            "{method} authentication refused (attempt {} of {MAX_AUTH_ATTEMPTS})",
            self.attempts
        ));
        self.rejection()
    }

    /// Ends the channel with one line and `status`, without starting anything.
    fn refuse(&mut self, channel: ChannelId, session: &mut Session, line: &str, status: u32) {
        self.log(&format!("refused: {line}"));
        let text = format!("infoseeker serve: {line}\r\n");
        let _ = session.data(channel, text.into_bytes());
        let _ = session.exit_status_request(channel, status);
        let _ = session.eof(channel);
        let _ = session.close(channel);
    }

    /// Starts the session `request` asks for, or refuses it.
    fn begin(&mut self, channel: ChannelId, request: Request, session: &mut Session) {
        let Some(size) = self.pending.pty.clone() else {
            self.refuse(
                channel,
                session,
                "the playground needs a terminal: connect with ssh -t",
                1,
            );
            return;
        };
        if let Request::Play(c) = &request
            && !self.shared.models.offers(&c.setup.model)
        {
            let line = format!(
                "the model {} is not offered here (--models of the server)",
                clean(&c.setup.model)
            );
            self.refuse(channel, session, &line, 1);
            return;
        }
        if matches!(request, Request::Watch) && self.shared.presenter.is_none() {
            self.refuse(
                channel,
                session,
                "nobody is presenting (the server runs without --present)",
                1,
            );
            return;
        }
        let max = self.shared.max_sessions;
        let taken = self
            .shared
            .sessions
            .fetch_update(Ordering::SeqCst, Ordering::SeqCst, |n| {
                (n < max).then_some(n + 1)
            });
        let Ok(before) = taken else {
            let line = format!("the classroom is full ({max} sessions); try again later");
            self.refuse(channel, session, &line, 1);
            return;
        };
        let slot = Slot(self.shared.clone());
        let what = match &request {
            Request::Play(c) => format!("plays {} with {}", c.setup.task, c.setup.agent),
            Request::Watch => "watches".to_string(),
        };
        self.log(&format!("session started, {what} ({} active)", before + 1));
        let (tx, rx) = unbounded_channel();
        self.input = Some(tx);
        let mut env = self.pending.env.clone();
        if let Some(t) = &self.pending.term {
            env.push(("TERM".to_string(), t.clone()));
        }
        let start = Start {
            request,
            user: self.user.clone(),
            size,
            env,
            input: rx,
            handle: session.handle(),
            channel,
        };
        let shared = self.shared.clone();
        self.task = Some(tokio::spawn(async move {
            let _slot = slot;
            session::run(shared, start).await;
        }));
    }
}

impl russh::server::Handler for Connection {
    type Error = russh::Error;

    async fn auth_none(&mut self, user: &str) -> Result<Auth, Self::Error> {
        if self.shared.policy.is_open() {
            return Ok(self.outcome(user, "none (open server)", |_| true));
        }
        // Asking which methods there are is no attempt.
        self.user = user.to_string();
        Ok(self.rejection())
    }

    async fn auth_password(&mut self, user: &str, password: &str) -> Result<Auth, Self::Error> {
        Ok(self.outcome(user, "password", |p| p.allows_password(password)))
    }

    async fn auth_publickey_offered(
        &mut self,
        user: &str,
        offer: russh::server::PublicKeyOffer<'_>,
    ) -> Result<Auth, Self::Error> {
        // Offering a key that is not authorized costs no attempt: only signed attempts count.
        if self.shared.policy.allows_key(offer.public_key) {
            Ok(Auth::Accept)
        } else {
            self.user = user.to_string();
            self.log("offered a key that is not authorized");
            Ok(self.rejection())
        }
    }

    async fn auth_publickey(
        &mut self,
        user: &str,
        key: russh::server::VerifiedPublicKey<'_>,
    ) -> Result<Auth, Self::Error> {
        Ok(self.outcome(user, "public key", |p| p.allows_key(key.public_key)))
    }

    async fn auth_keyboard_interactive<'a>(
        &'a mut self,
        user: &str,
        _submethods: &str,
        _response: Option<russh::server::Response<'a>>,
    ) -> Result<Auth, Self::Error> {
        Ok(self.outcome(user, "keyboard-interactive", |_| false))
    }

    async fn channel_open_session(
        &mut self,
        channel: Channel<Msg>,
        reply: ChannelOpenHandle,
        _session: &mut Session,
    ) -> Result<(), Self::Error> {
        if self.channel.is_some() {
            self.log("refused a second session channel");
            return Ok(());
        }
        self.channel = Some(channel.id());
        // The channel's data reaches `data` below; the channel object itself is not read.
        drop(channel);
        reply.accept().await;
        Ok(())
    }

    async fn channel_open_x11(
        &mut self,
        _channel: Channel<Msg>,
        _originator_address: &str,
        _originator_port: u32,
        _reply: ChannelOpenHandle,
        _session: &mut Session,
    ) -> Result<(), Self::Error> {
        self.log("refused an X11 channel");
        Ok(())
    }

    async fn channel_open_direct_tcpip(
        &mut self,
        _channel: Channel<Msg>,
        host: &str,
        port: u32,
        _originator_address: &str,
        _originator_port: u32,
        _reply: ChannelOpenHandle,
        _session: &mut Session,
    ) -> Result<(), Self::Error> {
        self.log(&format!(
            "refused port forwarding (direct-tcpip to {}:{port})",
            clean(host)
        ));
        Ok(())
    }

    async fn channel_open_direct_streamlocal(
        &mut self,
        _channel: Channel<Msg>,
        socket_path: &str,
        _reply: ChannelOpenHandle,
        _session: &mut Session,
    ) -> Result<(), Self::Error> {
        self.log(&format!(
            "refused socket forwarding (direct-streamlocal to {})",
            clean(socket_path)
        ));
        Ok(())
    }

    async fn tcpip_forward(
        &mut self,
        address: &str,
        port: &mut u32,
        _session: &mut Session,
    ) -> Result<bool, Self::Error> {
        self.log(&format!(
            "refused remote port forwarding ({}:{port})",
            clean(address)
        ));
        Ok(false)
    }

    async fn streamlocal_forward(
        &mut self,
        socket_path: &str,
        _session: &mut Session,
    ) -> Result<bool, Self::Error> {
        self.log(&format!(
            "refused remote socket forwarding ({})",
            clean(socket_path)
        ));
        Ok(false)
    }

    async fn agent_request(
        &mut self,
        _channel: ChannelId,
        _session: &mut Session,
    ) -> Result<bool, Self::Error> {
        self.log("refused agent forwarding");
        Ok(false)
    }

    async fn x11_request(
        &mut self,
        channel: ChannelId,
        _single_connection: bool,
        _x11_auth_protocol: &str,
        _x11_auth_cookie: &str,
        _x11_screen_number: u32,
        session: &mut Session,
    ) -> Result<(), Self::Error> {
        self.log("refused X11 forwarding");
        session.channel_failure(channel)?;
        Ok(())
    }

    async fn subsystem_request(
        &mut self,
        channel: ChannelId,
        name: &str,
        session: &mut Session,
    ) -> Result<(), Self::Error> {
        self.log(&format!("refused the subsystem {}", clean(name)));
        session.channel_failure(channel)?;
        Ok(())
    }

    #[allow(clippy::too_many_arguments)]
    async fn pty_request(
        &mut self,
        channel: ChannelId,
        term: &str,
        col_width: u32,
        row_height: u32,
        _pix_width: u32,
        _pix_height: u32,
        _modes: &[(Pty, u32)],
        session: &mut Session,
    ) -> Result<(), Self::Error> {
        let cols = u16::try_from(col_width).unwrap_or(u16::MAX);
        let rows = u16::try_from(row_height).unwrap_or(u16::MAX);
        self.pending.pty = Some(RemoteSize::new(cols, rows));
        self.pending.term = Some(clean(term));
        session.channel_success(channel)?;
        Ok(())
    }

    async fn env_request(
        &mut self,
        _channel: ChannelId,
        name: &str,
        value: &str,
        _session: &mut Session,
    ) -> Result<(), Self::Error> {
        if CLIENT_ENV.contains(&name) {
            self.pending.env.push((name.to_string(), clean(value)));
        }
        Ok(())
    }

    async fn shell_request(
        &mut self,
        channel: ChannelId,
        session: &mut Session,
    ) -> Result<(), Self::Error> {
        session.channel_success(channel)?;
        self.begin(
            channel,
            Request::Play(self.shared.defaults.clone()),
            session,
        );
        Ok(())
    }

    async fn exec_request(
        &mut self,
        channel: ChannelId,
        data: &[u8],
        session: &mut Session,
    ) -> Result<(), Self::Error> {
        session.channel_success(channel)?;
        let text = String::from_utf8_lossy(data);
        self.log(&format!("exec request: {}", clean(&text)));
        let words = match split_words(&text) {
            Ok(w) => w,
            Err(e) => {
                self.refuse(channel, session, &e, 1);
                return Ok(());
            }
        };
        match (self.shared.parse_exec)(&words, &self.shared.defaults) {
            Ok(request) => self.begin(channel, request, session),
            Err(line) => self.refuse(channel, session, &clean(&line), 1),
        }
        Ok(())
    }

    async fn window_change_request(
        &mut self,
        _channel: ChannelId,
        col_width: u32,
        row_height: u32,
        _pix_width: u32,
        _pix_height: u32,
        _session: &mut Session,
    ) -> Result<(), Self::Error> {
        let cols = u16::try_from(col_width).unwrap_or(u16::MAX);
        let rows = u16::try_from(row_height).unwrap_or(u16::MAX);
        if let Some(size) = &self.pending.pty {
            size.set(cols, rows);
        }
        if let Some(tx) = &self.input {
            let _ = tx.send(Input::Resize);
        }
        Ok(())
    }

    async fn data(
        &mut self,
        _channel: ChannelId,
        data: &[u8],
        _session: &mut Session,
    ) -> Result<(), Self::Error> {
        if let Some(tx) = &self.input {
            let _ = tx.send(Input::Bytes(data.to_vec()));
        }
        Ok(())
    }

    async fn channel_eof(
        &mut self,
        _channel: ChannelId,
        _session: &mut Session,
    ) -> Result<(), Self::Error> {
        self.input = None;
        Ok(())
    }

    async fn channel_close(
        &mut self,
        _channel: ChannelId,
        _session: &mut Session,
    ) -> Result<(), Self::Error> {
        if let Some(t) = self.task.take() {
            t.abort();
        }
        self.input = None;
        Ok(())
    }
}

/// The words of an exec request, split like a shell splits them (spaces, single and double
/// quotes, backslashes) but with nothing expanded and nothing run.
pub fn split_words(text: &str) -> Result<Vec<String>, String> {
    let mut words = Vec::new();
    let mut word = String::new();
    let mut in_word = false;
    let mut chars = text.chars();
    while let Some(c) = chars.next() {
        match c {
            '\'' => {
                in_word = true;
                loop {
                    match chars.next() {
                        Some('\'') => break,
                        Some(c) => word.push(c),
                        None => return Err("an unclosed ' in the command".to_string()),
                    }
                }
            }
            '"' => {
                in_word = true;
                loop {
                    match chars.next() {
                        Some('"') => break,
                        Some('\\') => match chars.next() {
                            Some(c) => word.push(c),
                            None => return Err("an unclosed \" in the command".to_string()),
                        },
                        Some(c) => word.push(c),
                        None => return Err("an unclosed \" in the command".to_string()),
                    }
                }
            }
            '\\' => {
                in_word = true;
                if let Some(c) = chars.next() {
                    word.push(c);
                }
            }
            c if c.is_whitespace() => {
                if in_word {
                    words.push(std::mem::take(&mut word));
                    in_word = false;
                }
            }
            c => {
                in_word = true;
                word.push(c);
            }
        }
    }
    if in_word {
        words.push(word);
    }
    Ok(words)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exec_words_split_like_a_shell_without_expanding() {
        assert_eq!(
            split_words("play --task nav/perturbed  --agent 'hu man' \"a\\\"b\" $HOME").unwrap(),
            [
                "play",
                "--task",
                "nav/perturbed",
                "--agent",
                "hu man",
                "a\"b",
                "$HOME"
            ]
        );
        assert!(split_words("ls '").is_err());
        assert!(split_words("").unwrap().is_empty());
    }
}

//! `infoseeker serve`: the classroom server's options, and the parser of what a student's
//! `ssh host COMMAND` asks for (the playground's own arguments, never a shell).

use super::play::{PlayArgs, setup_of};
use crate::serve::{Choice, Request, ServeOptions};
use anyhow::Context;
use clap::parser::ValueSource;
use clap::{Args, CommandFactory, FromArgMatches, Parser};
use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::time::Duration;

#[derive(Debug, Args)]
pub struct ServeArgs {
    /// The address to listen on.
    #[arg(long, default_value = "127.0.0.1:2222")]
    pub listen: SocketAddr,
    /// The server's ed25519 key (made in the config directory on first start when not given).
    #[arg(long)]
    pub host_key: Option<PathBuf>,
    /// Let in the keys of this OpenSSH authorized_keys file.
    #[arg(long)]
    pub authorized_keys: Option<PathBuf>,
    /// Let in whoever gives the password on this file's first line.
    #[arg(long)]
    pub password_file: Option<PathBuf>,
    /// Let in everyone without authentication (only on a loopback address).
    #[arg(long)]
    pub open: bool,
    /// Also run the playground on this terminal; students watch it with `ssh … watch`.
    #[arg(long)]
    pub present: bool,
    /// Store every game played by hand (the human agent) in this results store.
    #[arg(long)]
    pub db: Option<PathBuf>,
    /// Sessions at the same time; the next connection is told the classroom is full.
    #[arg(long, default_value_t = 32)]
    pub max_sessions: usize,
    /// End a session after this long without a key (`90s`, `30m`, `1h`; a warning comes
    /// first).
    #[arg(long, default_value = "30m", value_parser = parse_duration)]
    pub idle_timeout: Duration,
    /// The models sessions may pick besides none and human, comma-separated.
    #[arg(long, default_value = "local", value_delimiter = ',')]
    pub models: Vec<String>,
    /// Write the connection log to this file instead of stderr.
    #[arg(long)]
    pub log: Option<PathBuf>,
    /// Each session's starting task, instance, agent, model and theme.
    #[command(flatten)]
    pub play: PlayArgs,
}

/// `90s`, `30m`, `2h` or a number of seconds.
pub fn parse_duration(text: &str) -> Result<Duration, String> {
    let t = text.trim();
    let (num, unit) = match t.find(|c: char| !c.is_ascii_digit()) {
        Some(i) => t.split_at(i),
        None => (t, "s"),
    };
    let n: u64 = num
        .parse()
        .map_err(|_| format!("{text:?} is not a duration such as 90s, 30m or 1h"))?;
    let secs = match unit {
        "s" => n,
        "m" => n.saturating_mul(60),
        "h" => n.saturating_mul(3600),
        _ => return Err(format!("{text:?}: the unit is s, m or h")),
    };
    if secs == 0 {
        return Err("the idle timeout must be longer than zero".to_string());
    }
    Ok(Duration::from_secs(secs))
}

/// What a student may run: `ssh host play [options]` or `ssh host watch`.
#[derive(Debug, Parser)]
#[command(
    name = "infoseeker",
    no_binary_name = true,
    disable_help_subcommand = true
)]
enum Remote {
    /// Your own playground (the server's options as defaults).
    Play(PlayArgs),
    /// The presenter's playground, read-only.
    Watch,
}

/// The remote command's request: options the student left out take the server's values.
pub fn parse_remote(
    words: &[String],
    defaults: &Choice,
    server: &PlayArgs,
) -> Result<Request, String> {
    if words.is_empty() {
        return Ok(Request::Play(defaults.clone()));
    }
    let first_line = |e: clap::Error| {
        let text = e.render().to_string();
        let line = text.lines().next().unwrap_or("").trim().to_string();
        let line = line.strip_prefix("error: ").unwrap_or(&line).to_string();
        format!("{line} (this server runs `play [options]` or `watch`)")
    };
    let matches = Remote::command()
        .try_get_matches_from(words)
        .map_err(first_line)?;
    let remote = Remote::from_arg_matches(&matches).map_err(first_line)?;
    let mut args = match remote {
        Remote::Watch => return Ok(Request::Watch),
        Remote::Play(a) => a,
    };
    let given = |id: &str| {
        matches
            .subcommand_matches("play")
            .and_then(|m| m.value_source(id))
            == Some(ValueSource::CommandLine)
    };
    if args.trace.is_some() {
        return Err("--trace is not available over SSH (remote sessions read no file)".to_string());
    }
    if !given("task") {
        args.task = server.task.clone();
    }
    if !given("instance") {
        args.instance = server.instance;
    }
    let same_agent = !given("agent") || args.agent == server.agent;
    if !given("agent") {
        args.agent = server.agent.clone();
    }
    if args.model.is_none() && same_agent {
        args.model = Some(defaults.setup.model.clone());
    }
    if args.script.is_none() && same_agent {
        args.script = server.script.clone();
    }
    if args.theme.is_none() {
        args.theme = defaults.theme.clone();
    }
    args.ascii |= defaults.ascii;
    let setup = setup_of(&args).map_err(|e| format!("{e:#}"))?;
    Ok(Request::Play(Choice {
        setup,
        theme: args.theme,
        ascii: args.ascii,
    }))
}

pub fn run(args: ServeArgs) -> anyhow::Result<ExitCode> {
    anyhow::ensure!(
        args.play.trace.is_none(),
        "serve plays live episodes: --trace is for `play`"
    );
    anyhow::ensure!(args.max_sessions > 0, "--max-sessions must be at least 1");
    let setup = setup_of(&args.play)?;
    if let Some(t) = &args.play.theme {
        anyhow::ensure!(
            crate::tui::theme::BUILTIN.iter().any(|(n, _)| n == t),
            "sessions use a built-in theme (dark, light, high-contrast, mono): {t} is none of them"
        );
    }
    let defaults = Choice {
        setup,
        theme: args.play.theme.clone(),
        ascii: args.play.ascii,
    };
    let server_play = args.play;
    let parse_exec =
        Arc::new(move |words: &[String], d: &Choice| parse_remote(words, d, &server_play));
    let opts = ServeOptions {
        listen: args.listen,
        host_key: args.host_key,
        authorized_keys: args.authorized_keys,
        password_file: args.password_file,
        open: args.open,
        present: args.present,
        db: args.db,
        max_sessions: args.max_sessions,
        idle_timeout: args.idle_timeout,
        models: args
            .models
            .into_iter()
            .map(|m| m.trim().to_string())
            .filter(|m| !m.is_empty() && m != "none")
            .collect(),
        log: args.log,
        defaults,
        parse_exec,
        command_line: std::env::args().collect::<Vec<_>>().join(" "),
    };
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()?;
    let result = runtime.block_on(crate::serve::run(opts));
    runtime.shutdown_background();
    result.context("serve stopped")?;
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn words(s: &str) -> Vec<String> {
        s.split_whitespace().map(str::to_string).collect()
    }

    fn server() -> (Choice, PlayArgs) {
        let play = PlayArgs {
            task: "nav/basic".into(),
            agent: "human".into(),
            ..PlayArgs::default()
        };
        let setup = setup_of(&play).unwrap();
        (
            Choice {
                setup,
                theme: None,
                ascii: false,
            },
            play,
        )
    }

    #[test]
    fn remote_play_takes_the_server_defaults_for_what_it_leaves_out() {
        let (d, p) = server();
        let Request::Play(c) = parse_remote(&words("play --instance 3"), &d, &p).unwrap() else {
            panic!("not play");
        };
        assert_eq!(c.setup.task.as_str(), "nav/basic");
        assert_eq!(c.setup.instance, 3);
        assert_eq!(c.setup.agent.as_str(), "human");
        let Request::Play(c) =
            parse_remote(&words("play --task arm/perturbed --agent bayes"), &d, &p).unwrap()
        else {
            panic!("not play");
        };
        assert_eq!(c.setup.task.as_str(), "arm/perturbed");
        assert_eq!(c.setup.model, "none");
        assert!(matches!(
            parse_remote(&words("watch"), &d, &p),
            Ok(Request::Watch)
        ));
        assert!(matches!(parse_remote(&[], &d, &p), Ok(Request::Play(_))));
    }

    #[test]
    fn anything_else_is_one_line_of_refusal() {
        let (d, p) = server();
        for cmd in [
            "ls /",
            "play --trace /etc/passwd",
            "play --task nope",
            "sh -c id",
        ] {
            let e = parse_remote(&words(cmd), &d, &p).unwrap_err();
            assert!(!e.contains('\n'), "{cmd}: {e}");
            assert!(!e.is_empty());
        }
    }

    #[test]
    fn durations_parse_with_units() {
        assert_eq!(parse_duration("90s").unwrap(), Duration::from_secs(90));
        assert_eq!(parse_duration("30m").unwrap(), Duration::from_secs(1800));
        assert_eq!(parse_duration("2").unwrap(), Duration::from_secs(2));
        assert!(parse_duration("0").is_err());
        assert!(parse_duration("5d").is_err());
    }
}

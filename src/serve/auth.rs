//! Who may connect: public keys from an OpenSSH `authorized_keys` file, one shared class
//! password (compared in constant time), or nobody asked at all (loopback only).

use russh::keys::PublicKey;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use subtle::ConstantTimeEq;

#[derive(Debug, thiserror::Error)]
pub enum AuthError {
    #[error("cannot read {path}: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path} line {line}: not a public key in OpenSSH format ({detail})")]
    BadKey {
        path: PathBuf,
        line: usize,
        detail: String,
    },
    #[error("{path} holds no key")]
    NoKeys { path: PathBuf },
    #[error("{path} is empty: write the class password on its first line")]
    NoPassword { path: PathBuf },
    #[error(
        "refusing to listen on {addr} without authentication: give --authorized-keys FILE or \
         --password-file FILE (--open is accepted on a loopback address only)"
    )]
    OpenOnNetwork { addr: SocketAddr },
    #[error("give one of --authorized-keys, --password-file and --open, not several")]
    Several,
}

/// How connections authenticate.
pub enum Policy {
    Keys(Vec<PublicKey>),
    /// The password's bytes (never logged or shown).
    Password(Vec<u8>),
    Open,
}

impl std::fmt::Debug for Policy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Policy::Keys(k) => write!(f, "Keys({} keys)", k.len()),
            Policy::Password(_) => f.write_str("Password(..)"),
            Policy::Open => f.write_str("Open"),
        }
    }
}

/// The policy the options ask for; listening beyond loopback needs keys or a password.
pub fn policy(
    addr: SocketAddr,
    keys: Option<&Path>,
    password: Option<&Path>,
    open: bool,
) -> Result<Policy, AuthError> {
    let given = usize::from(keys.is_some()) + usize::from(password.is_some()) + usize::from(open);
    if given > 1 {
        return Err(AuthError::Several);
    }
    if let Some(path) = keys {
        return load_authorized_keys(path).map(Policy::Keys);
    }
    if let Some(path) = password {
        return load_password(path).map(Policy::Password);
    }
    if addr.ip().is_loopback() {
        Ok(Policy::Open)
    } else {
        Err(AuthError::OpenOnNetwork { addr })
    }
}

/// The keys of an `authorized_keys` file: one per line (options before the key are allowed
/// and ignored), `#` comments and blank lines skipped.
pub fn parse_authorized_keys(text: &str, path: &Path) -> Result<Vec<PublicKey>, AuthError> {
    let mut keys = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        match line.parse::<russh::keys::ssh_key::authorized_keys::Entry>() {
            Ok(e) => keys.push(e.public_key().clone()),
            Err(e) => {
                return Err(AuthError::BadKey {
                    path: path.to_path_buf(),
                    line: i + 1,
                    detail: e.to_string(),
                });
            }
        }
    }
    if keys.is_empty() {
        return Err(AuthError::NoKeys {
            path: path.to_path_buf(),
        });
    }
    Ok(keys)
}

fn load_authorized_keys(path: &Path) -> Result<Vec<PublicKey>, AuthError> {
    let text = std::fs::read_to_string(path).map_err(|source| AuthError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    parse_authorized_keys(&text, path)
}

fn load_password(path: &Path) -> Result<Vec<u8>, AuthError> {
    let text = std::fs::read_to_string(path).map_err(|source| AuthError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let first = text.lines().next().unwrap_or("").trim_end_matches('\r');
    if first.is_empty() {
        return Err(AuthError::NoPassword {
            path: path.to_path_buf(),
        });
    }
    Ok(first.as_bytes().to_vec())
}

impl Policy {
    /// Whether `key` is one of the authorized keys.
    pub fn allows_key(&self, key: &PublicKey) -> bool {
        match self {
            Policy::Keys(keys) => keys.iter().any(|k| k.key_data() == key.key_data()),
            _ => false,
        }
    }

    /// Whether `given` is the class password, in time independent of where they differ.
    pub fn allows_password(&self, given: &str) -> bool {
        match self {
            Policy::Password(p) => bool::from(p.as_slice().ct_eq(given.as_bytes())),
            _ => false,
        }
    }

    pub fn is_open(&self) -> bool {
        matches!(self, Policy::Open)
    }

    /// The name of the method, for the start-up line.
    pub fn describe(&self) -> String {
        match self {
            Policy::Keys(k) => format!("public keys ({} authorized)", k.len()),
            Policy::Password(_) => "the class password".to_string(),
            Policy::Open => "none (loopback only)".to_string(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const KEY: &str = "ssh-ed25519 AAAAC3NzaC1lZDI1NTE5AAAAIOMqqnkVzrm0SdG6UOoqKLsabgH5C9okWi0dh2l9GKJl alice@example";

    #[test]
    fn authorized_keys_lines_with_comments_and_options_parse() {
        let text = format!("# the class\n\n{KEY}\nno-pty,command=\"x\" {KEY}\n");
        let keys = parse_authorized_keys(&text, Path::new("ak")).unwrap();
        assert_eq!(keys.len(), 2);
        let policy = Policy::Keys(keys.clone());
        assert!(policy.allows_key(&keys[0]));
        assert!(!policy.allows_password("x"));
    }

    #[test]
    fn a_bad_line_is_named_and_an_empty_file_refused() {
        let e = parse_authorized_keys("ssh-ed25519 nonsense\n", Path::new("ak")).unwrap_err();
        assert!(e.to_string().contains("ak line 1"), "{e}");
        assert!(matches!(
            parse_authorized_keys("# nothing\n", Path::new("ak")),
            Err(AuthError::NoKeys { .. })
        ));
    }

    #[test]
    fn the_password_must_match_exactly() {
        let p = Policy::Password(b"owl".to_vec());
        assert!(p.allows_password("owl"));
        assert!(!p.allows_password("ow"));
        assert!(!p.allows_password("owls"));
        assert!(!p.allows_password(""));
    }

    #[test]
    fn no_authentication_only_on_loopback() {
        let lo: SocketAddr = "127.0.0.1:2222".parse().unwrap();
        let any: SocketAddr = "0.0.0.0:2222".parse().unwrap();
        assert!(policy(lo, None, None, false).unwrap().is_open());
        assert!(policy(lo, None, None, true).unwrap().is_open());
        let e = policy(any, None, None, true).unwrap_err();
        assert!(
            e.to_string().contains("refusing to listen on 0.0.0.0:2222"),
            "{e}"
        );
        assert!(matches!(
            policy(any, None, None, false),
            Err(AuthError::OpenOnNetwork { .. })
        ));
    }
}

//! The server's own key: an ed25519 key made on first start (mode 0600, OpenSSH format) or
//! read from a given file, and its fingerprint as OpenSSH prints it.

use russh::keys::{HashAlg, PrivateKey};
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum HostKeyError {
    #[error("no config directory to keep the host key in: give --host-key FILE")]
    NoDir,
    #[error("cannot read the host key {path}: {detail}")]
    Read { path: PathBuf, detail: String },
    #[error("cannot write the host key {path}: {detail}")]
    Write { path: PathBuf, detail: String },
}

/// Where the host key is kept when none is given.
pub fn default_path() -> Option<PathBuf> {
    crate::paths::config_dir().map(|d| d.join("serve").join("host_ed25519"))
}

/// The key at `path`, made there first when it does not exist yet. Returns the key and
/// whether it was made now.
pub fn load_or_create(path: &Path) -> Result<(PrivateKey, bool), HostKeyError> {
    if path.exists() {
        let key = russh::keys::load_secret_key(path, None).map_err(|e| HostKeyError::Read {
            path: path.to_path_buf(),
            detail: e.to_string(),
        })?;
        return Ok((key, false));
    }
    let write_err = |detail: String| HostKeyError::Write {
        path: path.to_path_buf(),
        detail,
    };
    let mut seed = [0u8; 32];
    getrandom::fill(&mut seed).map_err(|e| write_err(e.to_string()))?;
    let key = PrivateKey::from(russh::keys::ssh_key::private::Ed25519Keypair::from_seed(
        &seed,
    ));
    seed.fill(0);
    let text = key
        .to_openssh(russh::keys::ssh_key::LineEnding::LF)
        .map_err(|e| write_err(e.to_string()))?;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| write_err(e.to_string()))?;
    }
    write_private(path, text.as_bytes()).map_err(|e| write_err(e.to_string()))?;
    Ok((key, true))
}

/// Creates `path` readable by its owner only, before any byte of the key is in it.
fn write_private(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write;
    let mut opts = std::fs::OpenOptions::new();
    opts.write(true).create_new(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        opts.mode(0o600);
    }
    let mut f = opts.open(path)?;
    f.write_all(bytes)?;
    f.sync_all()
}

/// `SHA256:` and the unpadded base64 of the public key's hash, as `ssh-keygen -l` shows it.
pub fn fingerprint(key: &PrivateKey) -> String {
    key.public_key().fingerprint(HashAlg::Sha256).to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_new_key_is_private_and_the_same_key_is_read_back() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("serve").join("host_ed25519");
        let (made, fresh) = load_or_create(&path).unwrap();
        assert!(fresh);
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(&path).unwrap().permissions().mode();
            assert_eq!(mode & 0o777, 0o600);
        }
        let (again, fresh) = load_or_create(&path).unwrap();
        assert!(!fresh);
        assert_eq!(fingerprint(&made), fingerprint(&again));
        let fp = fingerprint(&made);
        assert!(fp.starts_with("SHA256:") && !fp.ends_with('='), "{fp}");
        assert_eq!(fp.len(), "SHA256:".len() + 43);
    }

    #[test]
    fn a_file_that_is_no_key_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("k");
        std::fs::write(&path, "not a key").unwrap();
        assert!(matches!(
            load_or_create(&path),
            Err(HostKeyError::Read { .. })
        ));
    }
}

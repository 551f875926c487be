//! The Zenoh session of one host of a constellation: it listens on its own address,
//! on TCP for Zenoh's declarations and on UDP for the messages (one session of two
//! links per pair of hosts: the reliable messages take the TCP link, the best-effort
//! ones the UDP link), connects to the hosts before it in the file (retrying, so that
//! the hosts may start in any order),
//! finds nobody by multicast or gossip, and, with `[link] user`, authenticates every
//! peer by the team's user name and password (Zenoh's `usrpwd`): a peer that does not
//! present them is refused when it opens its session, so it can neither read the
//! constellation's messages nor put any into it.

use std::io::Write;
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};

use herding_services::constellation::Constellation;
use herding_services::hosts::{DataTransport, Host, Link};
use thiserror::Error;

/// Why a host's Zenoh session could not be configured or opened.
#[derive(Debug, Error)]
pub enum LinkError {
    /// `this_host` is missing or names no `[[host]]`.
    #[error("this_host {0:?} is not one of the constellation's [[host]] entries")]
    UnknownHost(Option<String>),
    /// The constellation key or a host name cannot be a key expression.
    #[error(
        "{what} = {value:?} cannot be part of a Zenoh key expression (letters, digits, - and _, chunks joined by /)"
    )]
    BadKey {
        /// The field.
        what: &'static str,
        /// Its value.
        value: String,
    },
    /// The user name or the password file is unusable.
    #[error("{0}")]
    Password(String),
    /// A file of the session could not be written.
    #[error("cannot write {path}: {source}")]
    Write {
        /// The file.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Zenoh refused a setting or could not open the session.
    #[error("zenoh: {0}")]
    Zenoh(String),
}

/// The team's credentials: a user name and its password.
#[derive(Clone, PartialEq, Eq)]
pub struct Credentials {
    /// The user name.
    pub user: String,
    /// The password.
    pub password: String,
}

impl std::fmt::Debug for Credentials {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Credentials").field("user", &self.user).finish_non_exhaustive()
    }
}

impl Credentials {
    /// `user` with the first line of `password_file`.
    pub fn read(user: &str, password_file: &Path) -> Result<Self, LinkError> {
        let link = Link { user: Some(user.into()), password_file: Some(password_file.into()), ..Link::default() };
        Self::of(&link)?.ok_or_else(|| LinkError::Password("no user".into()))
    }

    /// The credentials `[link]` names, if any.
    pub fn of(link: &Link) -> Result<Option<Self>, LinkError> {
        let credentials = link.credentials().map_err(LinkError::Password)?;
        Ok(credentials.map(|(user, password)| Self { user, password }))
    }
}

/// What one host's session is made of.
#[derive(Debug, Clone)]
pub struct SessionPlan {
    /// This host.
    pub host: Host,
    /// The other hosts.
    pub others: Vec<Host>,
    /// The endpoints this host listens on.
    pub listen: Vec<String>,
    /// The endpoints this host connects to: those of the hosts before it in the file
    /// (each pair of hosts then has one session, opened by the later one).
    pub connect: Vec<String>,
    /// How the messages travel.
    pub data: DataTransport,
    /// The constellation key.
    pub key: String,
    /// The team's credentials, where `[link]` names them.
    pub credentials: Option<Credentials>,
}

impl SessionPlan {
    /// The plan of `constellation`'s `this_host`, checked.
    pub fn of(constellation: &Constellation) -> Result<Self, LinkError> {
        let this = constellation.this_host.clone();
        let host = constellation
            .hosts
            .iter()
            .find(|h| Some(&h.name) == this.as_ref())
            .cloned()
            .ok_or(LinkError::UnknownHost(this))?;
        let others: Vec<Host> = constellation.hosts.iter().filter(|h| h.name != host.name).cloned().collect();
        let link = constellation.link.clone().unwrap_or_default();
        let listen = endpoints(&host.address, link.data);
        let connect = constellation
            .hosts
            .iter()
            .take_while(|h| h.name != host.name)
            .flat_map(|h| endpoints(&h.address, link.data))
            .collect();
        for h in &constellation.hosts {
            if !crate::keys::valid_chunk(&h.name) {
                return Err(LinkError::BadKey { what: "[[host]] name", value: h.name.clone() });
            }
        }
        let key = link.key_of(&constellation.name);
        if !crate::keys::valid_key(&key) {
            return Err(LinkError::BadKey { what: "[link] key (default herd/<name>)", value: key });
        }
        let credentials = Credentials::of(&link)?;
        Ok(Self { host, others, listen, connect, data: link.data, key, credentials })
    }
}

/// The Zenoh endpoints of a host at `address` (`ip:port`): TCP, for the declarations
/// (and the data with `data = "tcp"`), and UDP at the same port for the data.
pub fn endpoints(address: &str, data: DataTransport) -> Vec<String> {
    match data {
        DataTransport::Udp => vec![format!("tcp/{address}"), format!("udp/{address}")],
        DataTransport::Tcp => vec![format!("tcp/{address}")],
    }
}

/// The Zenoh configuration of a peer listening on `listen` and connecting to `connect`,
/// with up to `links` links to each peer (a TCP and a UDP link make one session whose
/// reliable messages take the first and best-effort ones the second), and with
/// `credentials` (presented, and required of every peer, through the dictionary file
/// `dictionary`, written 0600).
pub fn config(
    listen: &[String],
    connect: &[String],
    links: usize,
    credentials: Option<&Credentials>,
    dictionary: &Path,
) -> Result<zenoh::Config, LinkError> {
    let mut c = zenoh::Config::default();
    let mut set = |key: &str, value: serde_json::Value| {
        c.insert_json5(key, &value.to_string()).map_err(|e| LinkError::Zenoh(format!("{key} = {value}: {e}")))
    };
    set("mode", "peer".into())?;
    set("listen/endpoints", serde_json::json!(listen))?;
    set("transport/unicast/max_links", links.max(1).into())?;
    set("connect/endpoints", serde_json::json!(connect))?;
    // Keep trying the other hosts (a host may start later, and a lossy link may lose the
    // handshake); a session lost to silence is opened again the same way.
    // Opening waits a second for the other hosts, then goes on connecting in the background.
    set("connect/timeout_ms", 1000.into())?;
    set("connect/exit_on_failure", false.into())?;
    set(
        "connect/retry",
        serde_json::json!({"period_init_ms": 200, "period_max_ms": 1000, "period_increase_factor": 2}),
    )?;
    // A lost handshake datagram is retried after a second, not Zenoh's default ten.
    set("transport/unicast/open_timeout", 1000.into())?;
    set("transport/unicast/accept_timeout", 1000.into())?;
    // A new session of the same bridge binds its ports while the old one closes.
    set("listen/exit_on_failure", false.into())?;
    set("listen/retry", serde_json::json!({"period_init_ms": 100, "period_max_ms": 500, "period_increase_factor": 2}))?;
    set("scouting/multicast/enabled", false.into())?;
    set("scouting/gossip/enabled", false.into())?;
    if let Some(credentials) = credentials {
        write_private(dictionary, &format!("{}:{}\n", credentials.user, credentials.password))?;
        set("transport/auth/usrpwd/user", credentials.user.clone().into())?;
        set("transport/auth/usrpwd/password", credentials.password.clone().into())?;
        set("transport/auth/usrpwd/dictionary_file", dictionary.display().to_string().into())?;
    }
    Ok(c)
}

/// Opens a session with `config`.
pub fn open(config: zenoh::Config) -> Result<zenoh::Session, LinkError> {
    use zenoh::Wait;
    zenoh::open(config).wait().map_err(|e| LinkError::Zenoh(format!("cannot open the session: {e}")))
}

/// Writes `text` into `path`, readable by its owner only.
fn write_private(path: &Path, text: &str) -> Result<(), LinkError> {
    let error = |source| LinkError::Write { path: path.display().to_string(), source };
    let _ = std::fs::remove_file(path);
    let mut file = std::fs::OpenOptions::new().write(true).create_new(true).mode(0o600).open(path).map_err(error)?;
    file.write_all(text.as_bytes()).map_err(error)
}

/// The dictionary file of a bridge in run folder `out`.
pub fn dictionary_in(out: &Path) -> PathBuf {
    out.join("zenoh-users.txt")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_password_is_the_first_line_and_never_printed() {
        let dir = std::env::temp_dir().join(format!("herd-link-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("pw");
        std::fs::write(&file, "s3cret\nignored\n").unwrap();
        let c = Credentials::read("team", &file).unwrap();
        assert_eq!(c.password, "s3cret");
        assert!(!format!("{c:?}").contains("s3cret"));
        std::fs::write(&file, "\n").unwrap();
        assert!(Credentials::read("team", &file).unwrap_err().to_string().contains("is empty"));
        let e = Credentials::read("team", &dir.join("missing")).unwrap_err().to_string();
        assert!(e.contains("password_file") && e.contains("missing"), "{e}");
        assert!(Credentials::read("a:b", &file).is_err());
        let dictionary = dir.join("users");
        config(&endpoints("127.0.0.1:0", DataTransport::Udp), &[], 2, Some(&c), &dictionary).unwrap();
        use std::os::unix::fs::PermissionsExt;
        assert_eq!(std::fs::metadata(&dictionary).unwrap().permissions().mode() & 0o777, 0o600);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

//! The key expressions of a constellation on Zenoh. Everything of constellation key `K`
//! travels under `K/to/<host>/...`, so that each host declares one subscription: the
//! messages of `topic` for host `h` are put on `K/to/h/topic`, and each bridge's status on
//! `K/to/h/status/<from>`.

/// The key of `topic`'s messages for host `to`.
pub fn data(key: &str, to: &str, topic: &str) -> String {
    format!("{key}/to/{to}/{topic}")
}

/// The key of host `from`'s status for host `to`.
pub fn status(key: &str, to: &str, from: &str) -> String {
    format!("{key}/to/{to}/{STATUS}/{from}")
}

/// Everything for host `to` (its one subscription).
pub fn inbox(key: &str, to: &str) -> String {
    format!("{key}/to/{to}/**")
}

const STATUS: &str = "status";

/// What a key for host `to` carries.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Carried<'a> {
    /// A topic's message.
    Topic(&'a str),
    /// The status of a host.
    Status(&'a str),
}

/// The topic or status a key under [`inbox`] carries; `None` for any other key.
pub fn carried<'a>(key: &str, to: &str, received: &'a str) -> Option<Carried<'a>> {
    let rest = received.strip_prefix(key)?.strip_prefix("/to/")?.strip_prefix(to)?.strip_prefix('/')?;
    match rest.split_once('/') {
        Some((STATUS, from)) if !from.contains('/') => Some(Carried::Status(from)),
        None if rest != STATUS => Some(Carried::Topic(rest)),
        _ => None,
    }
}

pub use herding_services::hosts::{valid_chunk, valid_key};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_key_says_which_topic_or_status_it_carries() {
        let k = "herd/lab";
        assert_eq!(carried(k, "base", &data(k, "base", "decision")), Some(Carried::Topic("decision")));
        assert_eq!(carried(k, "base", &status(k, "base", "robots")), Some(Carried::Status("robots")));
        assert_eq!(carried(k, "robots", &data(k, "base", "decision")), None, "another host's");
        assert_eq!(carried(k, "base", "herd/other/to/base/decision"), None);
        assert_eq!(carried(k, "base", "herd/lab/to/base/a/b"), None);
        assert!(valid_key("herd/lab-1") && !valid_key("herd/*") && !valid_key("herd//x") && !valid_key(""));
    }
}

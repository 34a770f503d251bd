//! Where a webhook may go: the operator's allow list of hosts, and the checks that keep a
//! mission from making the service call into its own network (SSRF).
//!
//! A callback URL is `http` or `https`, without credentials, at most
//! [`MAX_CALLBACK_URL_CHARS`] long, and its host matches an entry of the allow list
//! (`--webhook-allow-host`): a name or address (`hooks.example.com`, `203.0.113.7`, `[::1]`),
//! a pattern of subdomains (`*.example.com`) or `*` (any host). `http` is taken only for a
//! host the list names exactly. Every address the host resolves to must be a public one
//! (not loopback, private, link-local, CGNAT, multicast, unspecified, reserved, nor an
//! IPv4-mapped, NAT64 or 6to4 form of those), unless the list names the host exactly: the
//! operator may allow a receiver on its own network by name, never by a pattern. The
//! addresses are checked on every attempt, after resolving the name again, and the attempt
//! connects to a checked address (a name that changes its answer cannot slip through).

use std::net::{IpAddr, Ipv4Addr, Ipv6Addr, SocketAddr};
use std::str::FromStr;

/// The longest accepted `callback_url`, in bytes.
pub const MAX_CALLBACK_URL_CHARS: usize = 2048;

/// One entry of `--webhook-allow-host`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum HostPattern {
    /// One host, by name or address (normalised: lower case, an IPv6 address without
    /// brackets). Private addresses are allowed for it, and plain `http`.
    Exact(String),
    /// `*.example.com`: any subdomain of `example.com` (not `example.com` itself); stored as
    /// `.example.com`.
    Subdomains(String),
    /// `*`: any host with a public address, over `https`.
    Any,
}

impl FromStr for HostPattern {
    type Err = String;

    fn from_str(text: &str) -> Result<HostPattern, String> {
        let text = text.trim().to_ascii_lowercase();
        if text == "*" {
            return Ok(HostPattern::Any);
        }
        let bad = |why: &str| {
            format!(
                "--webhook-allow-host {text:?}: {why} (give a host name, an address, \
                 *.example.com or *)"
            )
        };
        if text.is_empty() {
            return Err(bad("empty"));
        }
        if text.contains("://") || text.contains('/') || text.contains('@') {
            return Err(bad("a host only, without scheme, path or credentials"));
        }
        if let Some(suffix) = text.strip_prefix("*.") {
            if suffix.is_empty() || suffix.contains('*') || suffix.parse::<IpAddr>().is_ok() {
                return Err(bad("a pattern is *. before a domain name"));
            }
            return Ok(HostPattern::Subdomains(format!(".{suffix}")));
        }
        if text.contains('*') {
            return Err(bad("* stands alone or leads a pattern (*.example.com)"));
        }
        let bare = text
            .strip_prefix('[')
            .and_then(|inner| inner.strip_suffix(']'))
            .unwrap_or(&text);
        if let Ok(ip) = bare.parse::<IpAddr>() {
            return Ok(HostPattern::Exact(ip.to_string()));
        }
        if text.contains(':') {
            return Err(bad("a host only, without a port"));
        }
        Ok(HostPattern::Exact(text.trim_end_matches('.').to_owned()))
    }
}

/// The hosts webhooks may go to. Empty: no webhooks.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct AllowList {
    patterns: Vec<HostPattern>,
}

/// How a host is allowed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Allowed {
    /// Named exactly: any address, `http` too.
    Exactly,
    /// By a pattern: public addresses only, `https` only.
    ByPattern,
}

impl AllowList {
    pub fn new(patterns: Vec<HostPattern>) -> AllowList {
        AllowList { patterns }
    }

    pub fn is_empty(&self) -> bool {
        self.patterns.is_empty()
    }

    /// How `host` (normalised as [`host_name`] gives it) is allowed, if it is.
    pub(crate) fn allows(&self, host: &str) -> Option<Allowed> {
        let mut found = None;
        for pattern in &self.patterns {
            match pattern {
                HostPattern::Exact(exact) if exact == host => return Some(Allowed::Exactly),
                HostPattern::Subdomains(suffix)
                    if host.ends_with(suffix.as_str()) && host.len() > suffix.len() =>
                {
                    found = Some(Allowed::ByPattern);
                }
                HostPattern::Any => found = Some(Allowed::ByPattern),
                _ => {}
            }
        }
        found
    }
}

/// A callback URL that passed the checks that need no lookup.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct Target {
    pub url: url::Url,
    /// The host as the allow list matched it.
    pub host: String,
    pub port: u16,
    pub https: bool,
    pub allowed: Allowed,
}

/// Checks a callback URL against the allow list, without resolving its name.
///
/// # Errors
/// A sentence that says what is wrong, to follow `callback_url: `.
pub(crate) fn check_url(text: &str, allow: &AllowList) -> Result<Target, String> {
    if text.len() > MAX_CALLBACK_URL_CHARS {
        return Err(format!(
            "the URL has {} bytes; at most {MAX_CALLBACK_URL_CHARS} are accepted",
            text.len()
        ));
    }
    let url = url::Url::parse(text).map_err(|err| format!("not a URL ({err})"))?;
    let https = match url.scheme() {
        "https" => true,
        "http" => false,
        other => return Err(format!("the scheme is {other}; use https")),
    };
    if !url.username().is_empty() || url.password().is_some() {
        return Err(
            "credentials in the URL are not accepted; authenticate the webhook by \
                    its signature"
                .to_owned(),
        );
    }
    let host = host_name(&url).ok_or("the URL has no host")?;
    if allow.is_empty() {
        return Err(
            "this server allows no webhook hosts (the operator sets --webhook-allow-host)"
                .to_owned(),
        );
    }
    let allowed = allow.allows(&host).ok_or_else(|| {
        format!("the host {host} is not one this server allows (--webhook-allow-host)")
    })?;
    if !https && allowed != Allowed::Exactly {
        return Err(format!(
            "plain http is taken only for a host the operator names exactly in \
             --webhook-allow-host; use https://{host}"
        ));
    }
    if allowed != Allowed::Exactly
        && let Ok(ip) = host.parse::<IpAddr>()
    {
        check_address(ip)?;
    }
    let port = url.port_or_known_default().ok_or("the URL has no port")?;
    Ok(Target {
        url,
        host,
        port,
        https,
        allowed,
    })
}

/// The URL's host as the allow list sees it: a lower-case name without a trailing dot, or
/// an address in its canonical form (IPv6 without brackets).
fn host_name(url: &url::Url) -> Option<String> {
    Some(match url.host()? {
        url::Host::Domain(name) => name.trim_end_matches('.').to_ascii_lowercase(),
        url::Host::Ipv4(ip) => ip.to_string(),
        url::Host::Ipv6(ip) => ip.to_string(),
    })
}

/// The addresses of a target an attempt may connect to: all of them when the host is
/// allowed exactly, else all of them provided every one is public (a name with one private
/// answer among public ones is refused whole).
///
/// # Errors
/// A sentence naming the first address refused.
pub(crate) fn checked(target: &Target, addrs: Vec<SocketAddr>) -> Result<Vec<SocketAddr>, String> {
    if addrs.is_empty() {
        return Err(format!("{} resolves to no address", target.host));
    }
    if target.allowed == Allowed::Exactly {
        return Ok(addrs);
    }
    for addr in &addrs {
        check_address(addr.ip()).map_err(|why| format!("{} {why}", target.host))?;
    }
    Ok(addrs)
}

/// Resolves the target's host (an address needs no lookup).
///
/// # Errors
/// When the name does not resolve.
pub(crate) async fn resolve(target: &Target) -> Result<Vec<SocketAddr>, String> {
    if let Ok(ip) = target.host.parse::<IpAddr>() {
        return Ok(vec![SocketAddr::new(ip, target.port)]);
    }
    tokio::net::lookup_host((target.host.as_str(), target.port))
        .await
        .map(Iterator::collect)
        .map_err(|err| format!("cannot resolve {}: {err}", target.host))
}

/// `Ok` for a public address; else why not, as `is ... (a private address)`.
fn check_address(ip: IpAddr) -> Result<(), String> {
    match refused_kind(ip) {
        None => Ok(()),
        Some(kind) => Err(format!(
            "is {ip}, {kind}; only public addresses are called unless the operator names \
             the host exactly in --webhook-allow-host"
        )),
    }
}

/// What kind of non-public address `ip` is, if it is one.
pub(crate) fn refused_kind(ip: IpAddr) -> Option<&'static str> {
    match ip {
        IpAddr::V4(v4) => refused_v4(v4),
        IpAddr::V6(v6) => refused_v6(v6),
    }
}

fn refused_v4(ip: Ipv4Addr) -> Option<&'static str> {
    let [a, b, c, _] = ip.octets();
    Some(match (a, b, c) {
        _ if ip.is_unspecified() || a == 0 => "an unspecified address",
        _ if ip.is_loopback() => "a loopback address",
        _ if ip.is_private() => "a private address",
        _ if ip.is_link_local() => "a link-local address",
        (100, 64..=127, _) => "a shared (CGNAT) address",
        _ if ip.is_multicast() => "a multicast address",
        _ if ip.is_broadcast() => "the broadcast address",
        (192, 0, 0) => "an IETF protocol address",
        (192, 0, 2) | (198, 51, 100) | (203, 0, 113) => "a documentation address",
        (198, 18..=19, _) => "a benchmarking address",
        _ if a >= 240 => "a reserved address",
        _ => return None,
    })
}

fn refused_v6(ip: Ipv6Addr) -> Option<&'static str> {
    let segments = ip.segments();
    let embedded_v4 = |high: usize| {
        let [a, b] = segments[high].to_be_bytes();
        let [c, d] = segments[high + 1].to_be_bytes();
        Ipv4Addr::new(a, b, c, d)
    };
    if ip.is_unspecified() {
        return Some("an unspecified address");
    }
    if ip.is_loopback() {
        return Some("a loopback address");
    }
    // ::ffff:a.b.c.d (mapped) and ::a.b.c.d (compatible, deprecated) reach the IPv4 host.
    if segments[..5].iter().all(|&s| s == 0) && (segments[5] == 0xffff || segments[5] == 0) {
        return refused_v4(embedded_v4(6));
    }
    // NAT64 (64:ff9b::/96) and 6to4 (2002::/16) embed an IPv4 address too.
    if segments[..6] == [0x64, 0xff9b, 0, 0, 0, 0] {
        return refused_v4(embedded_v4(6));
    }
    if segments[0] == 0x2002 {
        return refused_v4(embedded_v4(1));
    }
    Some(match segments[0] {
        s if s & 0xfe00 == 0xfc00 => "a unique local (private) address",
        s if s & 0xffc0 == 0xfe80 => "a link-local address",
        s if s & 0xffc0 == 0xfec0 => "a site-local address",
        s if s & 0xff00 == 0xff00 => "a multicast address",
        0x2001 if segments[1] == 0x0db8 => "a documentation address",
        0x2001 if segments[1] == 0 => "a Teredo address",
        0x0100 if segments[1..4] == [0, 0, 0] => "a discard address",
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn allow(entries: &[&str]) -> AllowList {
        AllowList::new(entries.iter().map(|e| e.parse().unwrap()).collect())
    }

    fn refused(url: &str, entries: &[&str]) -> String {
        check_url(url, &allow(entries)).unwrap_err()
    }

    #[test]
    fn patterns_parse_and_match() {
        let list = allow(&["Hooks.Example.com", "*.example.org", "[::1]", "127.0.0.1"]);
        assert_eq!(list.allows("hooks.example.com"), Some(Allowed::Exactly));
        assert_eq!(list.allows("a.b.example.org"), Some(Allowed::ByPattern));
        assert_eq!(list.allows("example.org"), None);
        assert_eq!(list.allows("evilexample.org"), None);
        assert_eq!(list.allows("::1"), Some(Allowed::Exactly));
        assert_eq!(list.allows("127.0.0.1"), Some(Allowed::Exactly));
        assert_eq!(
            allow(&["*"]).allows("anything.net"),
            Some(Allowed::ByPattern)
        );
        for bad in [
            "",
            "https://x.com",
            "x.com:443",
            "x.com/path",
            "*.",
            "a*.com",
            "*.1.2.3.4",
        ] {
            assert!(bad.parse::<HostPattern>().is_err(), "{bad:?}");
        }
    }

    #[test]
    fn a_url_is_checked_against_the_list() {
        let ok = check_url("https://a.example.org/hook?x=1", &allow(&["*.example.org"])).unwrap();
        assert_eq!(
            (ok.host.as_str(), ok.port, ok.https),
            ("a.example.org", 443, true)
        );
        assert!(refused("https://x.com/", &[]).contains("allows no webhook hosts"));
        assert!(refused("https://x.com/", &["*.example.org"]).contains("not one this server"));
        assert!(refused("http://a.example.org/", &["*.example.org"]).contains("plain http"));
        assert!(refused("ftp://a.example.org/", &["*"]).contains("scheme"));
        assert!(refused("https://u:p@a.example.org/", &["*"]).contains("credentials"));
        assert!(refused("not a url", &["*"]).contains("not a URL"));
        let long = format!(
            "https://a.example.org/{}",
            "x".repeat(MAX_CALLBACK_URL_CHARS)
        );
        assert!(refused(&long, &["*"]).contains("at most 2048"));
        // Plain http to a host named exactly, private or not.
        assert!(check_url("http://127.0.0.1:9/hook", &allow(&["127.0.0.1"])).is_ok());
        assert!(check_url("http://[::1]:9/hook", &allow(&["::1"])).is_ok());
    }

    #[test]
    fn private_addresses_are_refused_unless_named_exactly() {
        for url in [
            "https://10.0.0.1/",
            "https://169.254.169.254/latest/meta-data",
            "https://[::1]/",
            "https://127.0.0.1/",
            "https://0x7f.1/",
            "https://2130706433/",
            "https://[::ffff:127.0.0.1]/",
            "https://[::ffff:10.1.2.3]/",
            "https://100.64.0.1/",
            "https://[fe80::1]/",
            "https://[fd00::1]/",
            "https://224.0.0.1/",
            "https://0.0.0.0/",
            "https://[64:ff9b::a00:1]/",
            "https://[2002:7f00:1::]/",
        ] {
            let why = refused(url, &["*"]);
            assert!(why.contains("only public addresses"), "{url}: {why}");
        }
        assert!(check_url("https://93.184.215.14/", &allow(&["*"])).is_ok());
        assert!(check_url("https://[2606:4700::1111]/", &allow(&["*"])).is_ok());
    }

    #[test]
    fn every_resolved_address_is_checked() {
        let target = check_url("https://hooks.example.org/", &allow(&["*.example.org"])).unwrap();
        let public = SocketAddr::from(([93, 184, 215, 14], 443));
        let loopback = SocketAddr::from(([127, 0, 0, 1], 443));
        let metadata = SocketAddr::from(([169, 254, 169, 254], 443));
        assert_eq!(checked(&target, vec![public]).unwrap(), vec![public]);
        // A name that resolves to loopback (or to loopback among public answers) is refused.
        let why = checked(&target, vec![loopback]).unwrap_err();
        assert!(
            why.contains("hooks.example.org is 127.0.0.1, a loopback address"),
            "{why}"
        );
        assert!(checked(&target, vec![public, metadata]).is_err());
        assert!(checked(&target, Vec::new()).is_err());
        // Named exactly, the operator's own network is allowed.
        let exact =
            check_url("https://hooks.example.org/", &allow(&["hooks.example.org"])).unwrap();
        assert_eq!(checked(&exact, vec![loopback]).unwrap(), vec![loopback]);
    }
}

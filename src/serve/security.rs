//! What every request must pass before anything else is read: its `Host` (against
//! DNS rebinding), its token, and its `Origin` (against other pages posting to or
//! reading from the server). See `docs/serve.md`, *Every request*.
//!
//! The token works as Jupyter's does: 32 random bytes from the operating system,
//! printed once in the URL, required on every request, compared in constant time
//! (`subtle`), so the time a refusal takes says nothing about how much of a guess
//! was right.

use std::net::{IpAddr, SocketAddr};
use subtle::ConstantTimeEq as _;

/// The secret every request must carry, as 64 lowercase hex digits.
#[derive(Clone)]
pub struct Token(String);

impl Token {
    /// A fresh token from the operating system's random source.
    pub fn generate() -> Result<Token, getrandom::Error> {
        let mut bytes = [0u8; 32];
        getrandom::fill(&mut bytes)?;
        Ok(Token(bytes.iter().map(|b| format!("{b:02x}")).collect()))
    }

    /// The token as it goes in the URL.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// Whether `given` is the token, in time independent of where they differ.
    pub fn matches(&self, given: &str) -> bool {
        bool::from(self.0.as_bytes().ct_eq(given.as_bytes()))
    }
}

impl std::fmt::Debug for Token {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Token(…)")
    }
}

/// Which `Host` (and so which `Origin`) values the server answers, from the address
/// it is bound to.
#[derive(Clone, Copy, Debug)]
pub struct Hosts {
    bound: SocketAddr,
}

impl Hosts {
    /// The hosts of a server bound to `bound` (its real address, the port picked).
    pub fn new(bound: SocketAddr) -> Hosts {
        Hosts { bound }
    }

    /// The port the server listens on.
    pub fn port(&self) -> u16 {
        self.bound.port()
    }

    /// Whether a `Host` header value names this server: the bound address with its
    /// port; `localhost` with the port when bound to loopback; any IP literal with
    /// the port when bound to the unspecified address. A host *name* other than
    /// `localhost` is refused: after DNS rebinding, the attacker's page sends its
    /// own name.
    pub fn accepts(&self, host: &str) -> bool {
        let Some((name, port)) = split_host(host) else { return false };
        if port != self.bound.port() {
            return false;
        }
        let ip = self.bound.ip();
        if name.eq_ignore_ascii_case("localhost") {
            return ip.is_loopback();
        }
        match name.parse::<IpAddr>() {
            Ok(given) => ip.is_unspecified() || given == ip || (ip.is_loopback() && given.is_loopback()),
            Err(_) => false,
        }
    }

    /// Whether an `Origin` header value is this server's own: `http://` and an
    /// accepted host.
    pub fn accepts_origin(&self, origin: &str) -> bool {
        origin.strip_prefix("http://").is_some_and(|host| self.accepts(host))
    }
}

/// `name` and port of a `Host` value: `127.0.0.1:8731`, `[::1]:8731`, `localhost`
/// (port 80). `None` for anything else, such as a path or user info.
fn split_host(host: &str) -> Option<(&str, u16)> {
    let (name, port) = if let Some(rest) = host.strip_prefix('[') {
        let (name, after) = rest.split_once(']')?;
        match after {
            "" => (name, None),
            _ => (name, Some(after.strip_prefix(':')?)),
        }
    } else {
        match host.split_once(':') {
            Some((name, port)) => (name, Some(port)),
            None => (host, None),
        }
    };
    if name.is_empty() || name.contains(['/', '@', ' ', '[', ']']) {
        return None;
    }
    let port = match port {
        None => 80,
        Some(p) if !p.is_empty() && p.bytes().all(|b| b.is_ascii_digit()) => p.parse().ok()?,
        Some(_) => return None,
    };
    Some((name, port))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_token_is_64_hex_digits_new_each_time_and_matches_only_itself() {
        let (a, b) = (Token::generate().unwrap(), Token::generate().unwrap());
        assert_eq!(a.as_str().len(), 64);
        assert!(a.as_str().bytes().all(|c| c.is_ascii_hexdigit() && !c.is_ascii_uppercase()));
        assert_ne!(a.as_str(), b.as_str());
        assert!(a.matches(a.as_str()));
        assert!(!a.matches(b.as_str()));
        assert!(!a.matches(&a.as_str()[..63]), "a prefix is not the token");
        assert!(!a.matches(&format!("{}0", a.as_str())));
        assert!(!a.matches(""));
        assert_eq!(format!("{a:?}"), "Token(…)", "never printed by Debug");
    }

    #[test]
    fn loopback_accepts_its_port_on_loopback_names_and_nothing_else() {
        let hosts = Hosts::new("127.0.0.1:8731".parse().unwrap());
        for ok in ["127.0.0.1:8731", "localhost:8731", "LOCALHOST:8731", "[::1]:8731", "127.0.0.2:8731"] {
            assert!(hosts.accepts(ok), "{ok}");
        }
        for bad in [
            "127.0.0.1:8732",
            "127.0.0.1",
            "evil.example:8731",
            "localhost.evil.example:8731",
            "192.168.1.2:8731",
            "127.0.0.1:8731/x",
            "user@127.0.0.1:8731",
            "127.0.0.1:",
            "127.0.0.1:87a1",
            "",
            "[::1:8731",
        ] {
            assert!(!hosts.accepts(bad), "{bad}");
        }
        assert!(hosts.accepts_origin("http://127.0.0.1:8731"));
        assert!(hosts.accepts_origin("http://localhost:8731"));
        assert!(!hosts.accepts_origin("https://127.0.0.1:8731"));
        assert!(!hosts.accepts_origin("http://evil.example:8731"));
        assert!(!hosts.accepts_origin("null"));
    }

    #[test]
    fn a_specific_address_accepts_itself_and_the_unspecified_one_any_ip_but_no_name() {
        let lan = Hosts::new("10.1.2.3:80".parse().unwrap());
        assert!(lan.accepts("10.1.2.3") && lan.accepts("10.1.2.3:80"));
        assert!(!lan.accepts("localhost:80") && !lan.accepts("127.0.0.1:80") && !lan.accepts("10.1.2.4"));
        let any = Hosts::new("0.0.0.0:9000".parse().unwrap());
        assert!(any.accepts("10.1.2.3:9000") && any.accepts("[fe80::1]:9000") && any.accepts("127.0.0.1:9000"));
        assert!(!any.accepts("myhost:9000"), "a name could be rebound");
        assert!(!any.accepts("localhost:9000"), "bound to every address, not to loopback");
    }
}

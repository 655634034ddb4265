//! SROS2 security (DDS Security) configured as rcl does, and the enclave's files checked before
//! RustDDS reads them.
//!
//! | variable | value | effect |
//! |---|---|---|
//! | `ROS_SECURITY_ENABLE` | `true` (exactly, as rcl) | security on; anything else or unset: off |
//! | `ROS_SECURITY_STRATEGY` | `Enforce` (exactly) | no enclave folder, or a broken one: exit 2 |
//! | | anything else, unset | permissive: no enclave folder → a warning, run unsecured |
//! | `ROS_SECURITY_KEYSTORE` | a directory | the keystore (SROS2 layout) |
//! | `ROS_SECURITY_ENCLAVE_OVERRIDE` | `/path` | the enclave, over `--ros-args --enclave` |
//!
//! The enclave is `ROS_SECURITY_ENCLAVE_OVERRIDE`, else `--ros-args -e/--enclave`, else `/`
//! (rcl's default); its folder is `<keystore>/enclaves/<enclave>/` with
//! [`ENCLAVE_FILES`]. As in rcl, a permissive node whose folder does not exist (or with no
//! keystore set) runs unsecured with a warning. Unlike that case, a folder that exists but is
//! broken is an error under either strategy: a node never silently downgrades.
//!
//! [`check_enclave`] reads every file before any DDS entity exists and names the first one
//! that is wrong and why: unreadable, not PEM/X.509/S-MIME, a certificate outside its validity
//! period, an identity not signed by `identity_ca.cert.pem`, a private key that does not belong
//! to `cert.pem`, a governance or permissions document whose signature does not verify against
//! `permissions_ca.cert.pem`, a governance without a rule for the domain, permissions without a
//! grant for the certificate's subject or whose grant is outside its validity. What RustDDS
//! checks afterwards (the allow rules per topic, the key's password) stays its own and is
//! reported with its message. Not checked: certificate revocation (RustDDS reads no CRL either).

use std::fmt;
use std::path::{Path, PathBuf};

use chrono::{DateTime, NaiveDateTime, Utc};
use openssl::pkcs7::{Pkcs7, Pkcs7Flags};
use openssl::pkey::PKey;
use openssl::stack::Stack;
use openssl::x509::store::X509StoreBuilder;
use openssl::x509::verify::X509VerifyParam;
use openssl::x509::{X509NameRef, X509};

/// The files of an enclave folder (rmw_dds_common's names, which RustDDS reads).
pub const ENCLAVE_FILES: [&str; 6] = [
    "identity_ca.cert.pem",
    "cert.pem",
    "key.pem",
    "permissions_ca.cert.pem",
    "governance.p7s",
    "permissions.p7s",
];

/// What a missing enclave does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Strategy {
    /// `ROS_SECURITY_STRATEGY=Enforce`: an error.
    Enforce,
    /// Anything else: a warning, and the node runs unsecured.
    Permissive,
}

/// The security a participant gets.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SecurityConfig {
    /// `ROS_SECURITY_ENABLE` is not `true`.
    Disabled,
    /// Permissive, and no enclave folder: unsecured, with this warning.
    Unsecured {
        /// Why (the folder or variable missing).
        warning: String,
    },
    /// Secured with the enclave folder `dir`.
    Enabled {
        /// The enclave, e.g. `/rodr/rodr_controller`.
        enclave: String,
        /// `<keystore>/enclaves/<enclave>`.
        dir: PathBuf,
        /// The strategy in force.
        strategy: Strategy,
    },
}

/// A security configuration that cannot be used: the node exits 2.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SecurityError {
    /// Enforce, and no enclave folder (or no keystore).
    NoEnclave(String),
    /// A bad enclave name.
    BadEnclave {
        /// The name.
        enclave: String,
        /// Where it came from.
        origin: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// A file of the enclave that is missing, unreadable or wrong.
    File {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// RustDDS refused the enclave (its message).
    Refused {
        /// The enclave folder.
        dir: PathBuf,
        /// RustDDS's error.
        reason: String,
    },
}

impl fmt::Display for SecurityError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SecurityError::NoEnclave(why) => write!(f, "security (Enforce): {why}"),
            SecurityError::BadEnclave {
                enclave,
                origin,
                reason,
            } => write!(f, "security: enclave {enclave:?} ({origin}): {reason}"),
            SecurityError::File { path, reason } => {
                write!(f, "security: {}: {reason}", path.display())
            }
            SecurityError::Refused { dir, reason } => write!(
                f,
                "security: RustDDS refused the enclave {}: {reason}",
                dir.display()
            ),
        }
    }
}

impl std::error::Error for SecurityError {}

impl SecurityConfig {
    /// From the process environment and the `--enclave` argument, if any.
    pub fn from_env(enclave_arg: Option<&str>) -> Result<SecurityConfig, SecurityError> {
        SecurityConfig::from_lookup(|k| std::env::var(k).ok(), enclave_arg)
    }

    /// From the variables through `get` (see the module doc). Looks at the file system only
    /// to see whether the enclave folder exists.
    pub fn from_lookup(
        get: impl Fn(&str) -> Option<String>,
        enclave_arg: Option<&str>,
    ) -> Result<SecurityConfig, SecurityError> {
        let var = |k: &str| get(k).filter(|v| !v.is_empty());
        if var("ROS_SECURITY_ENABLE").as_deref() != Some("true") {
            return Ok(SecurityConfig::Disabled);
        }
        let strategy = if var("ROS_SECURITY_STRATEGY").as_deref() == Some("Enforce") {
            Strategy::Enforce
        } else {
            Strategy::Permissive
        };
        let (enclave, origin) = match (var("ROS_SECURITY_ENCLAVE_OVERRIDE"), enclave_arg) {
            (Some(e), _) => (e, "ROS_SECURITY_ENCLAVE_OVERRIDE"),
            (None, Some(e)) => (e.to_string(), "--enclave"),
            (None, None) => ("/".to_string(), "the default"),
        };
        validate_enclave_name(&enclave).map_err(|reason| SecurityError::BadEnclave {
            enclave: enclave.clone(),
            origin,
            reason,
        })?;
        let missing = |why: String| match strategy {
            Strategy::Enforce => Err(SecurityError::NoEnclave(why)),
            Strategy::Permissive => Ok(SecurityConfig::Unsecured {
                warning: format!(
                    "security (permissive): {why}; running WITHOUT security \
                     (ROS_SECURITY_STRATEGY=Enforce makes this an error)"
                ),
            }),
        };
        let Some(keystore) = var("ROS_SECURITY_KEYSTORE") else {
            return missing("ROS_SECURITY_ENABLE=true but ROS_SECURITY_KEYSTORE is not set".into());
        };
        let dir = Path::new(&keystore)
            .join("enclaves")
            .join(enclave.trim_start_matches('/'));
        if !dir.is_dir() {
            return missing(format!(
                "no folder {} for enclave {enclave} ({origin}) in keystore {keystore}",
                dir.display()
            ));
        }
        Ok(SecurityConfig::Enabled {
            enclave,
            dir,
            strategy,
        })
    }
}

/// rcl's enclave names: absolute, `/`-separated tokens of letters, digits and `_`, a token not
/// starting with a digit, no empty token (`/` alone is the root enclave).
pub fn validate_enclave_name(name: &str) -> Result<(), String> {
    let Some(rest) = name.strip_prefix('/') else {
        return Err("must start with '/'".into());
    };
    if rest.is_empty() {
        return Ok(());
    }
    for token in rest.split('/') {
        if token.is_empty() {
            return Err("empty token ('//' or a trailing '/')".into());
        }
        if let Some(c) = token
            .chars()
            .find(|c| !(c.is_ascii_alphanumeric() || *c == '_'))
        {
            return Err(format!(
                "character {c:?} (only letters, digits, '_' and '/')"
            ));
        }
        if token.starts_with(|c: char| c.is_ascii_digit()) {
            return Err(format!("token {token:?} starts with a digit"));
        }
    }
    Ok(())
}

/// What [`check_enclave`] found in a good enclave.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EnclaveSummary {
    /// The identity's subject, e.g. `CN=/rodr/rodr_controller`.
    pub subject: String,
    /// The identity certificate's end of validity (openssl's text).
    pub not_after: String,
    /// The matching permissions grant's name.
    pub grant: String,
}

/// Checks the enclave folder `dir` for `domain_id` now (see the module doc).
pub fn check_enclave(dir: &Path, domain_id: u16) -> Result<EnclaveSummary, SecurityError> {
    check_enclave_at(dir, domain_id, Utc::now())
}

/// [`check_enclave`] as at time `now` (for tests of validity periods).
pub fn check_enclave_at(
    dir: &Path,
    domain_id: u16,
    now: DateTime<Utc>,
) -> Result<EnclaveSummary, SecurityError> {
    let check = EnclaveCheck::new(dir, now)?;
    let [id_ca_pem, cert_pem, key_pem, perm_ca_pem, governance, permissions] = check.read_all()?;
    let id_ca = check.certificate("identity_ca.cert.pem", &id_ca_pem)?;
    let perm_ca = check.certificate("permissions_ca.cert.pem", &perm_ca_pem)?;
    let cert = check.certificate("cert.pem", &cert_pem)?;
    let subject = check.identity(&id_ca, &cert, &key_pem)?;
    let gov = check.signed("governance.p7s", &governance, &perm_ca)?;
    check.domain_covered(&gov, domain_id)?;
    let perm = check.signed("permissions.p7s", &permissions, &perm_ca)?;
    let grant = check.grant_for(&perm, &cert, &subject)?;
    let grant_name = check.grant_valid_now(grant, &subject)?;
    Ok(EnclaveSummary {
        subject,
        not_after: cert.not_after().to_string(),
        grant: grant_name,
    })
}

/// The checks of one enclave folder at one instant; each failure names its file.
struct EnclaveCheck<'a> {
    dir: &'a Path,
    now: DateTime<Utc>,
    now_asn1: openssl::asn1::Asn1Time,
}

impl<'a> EnclaveCheck<'a> {
    fn new(dir: &'a Path, now: DateTime<Utc>) -> Result<Self, SecurityError> {
        let now_asn1 = openssl::asn1::Asn1Time::from_unix(now.timestamp()).map_err(|e| {
            SecurityError::File {
                path: dir.to_owned(),
                reason: format!("time: {e}"),
            }
        })?;
        Ok(EnclaveCheck { dir, now, now_asn1 })
    }

    fn bad(&self, f: &str, reason: String) -> SecurityError {
        SecurityError::File {
            path: self.dir.join(f),
            reason,
        }
    }

    /// Every file readable and not empty first: the most common fault is one missing.
    fn read_all(&self) -> Result<[Vec<u8>; 6], SecurityError> {
        let mut contents = Vec::with_capacity(ENCLAVE_FILES.len());
        for f in ENCLAVE_FILES {
            let bytes = std::fs::read(self.dir.join(f))
                .map_err(|e| self.bad(f, format!("cannot read: {e}")))?;
            if bytes.is_empty() {
                return Err(self.bad(f, "empty file".into()));
            }
            contents.push(bytes);
        }
        <[Vec<u8>; 6]>::try_from(contents).map_err(|_| self.bad("", "internal".into()))
    }

    /// A PEM certificate valid now.
    fn certificate(&self, f: &str, pem: &[u8]) -> Result<X509, SecurityError> {
        let c = X509::from_pem(pem).map_err(|e| {
            self.bad(
                f,
                format!("not a PEM X.509 certificate ({})", first_error(&e)),
            )
        })?;
        if c.not_before() > self.now_asn1 {
            return Err(self.bad(
                f,
                format!("certificate not valid before {}", c.not_before()),
            ));
        }
        if c.not_after() < self.now_asn1 {
            return Err(self.bad(f, format!("certificate expired on {}", c.not_after())));
        }
        Ok(c)
    }

    /// The identity is signed by the identity CA and the private key is its own; its subject.
    fn identity(&self, id_ca: &X509, cert: &X509, key_pem: &[u8]) -> Result<String, SecurityError> {
        let subject = name_text(cert.subject_name());
        let id_ca_key = id_ca
            .public_key()
            .map_err(|e| self.bad("identity_ca.cert.pem", format!("no public key ({e})")))?;
        if !cert.verify(&id_ca_key).unwrap_or(false) {
            return Err(self.bad(
                "cert.pem",
                format!(
                    "identity {subject} is not signed by the identity CA {} of identity_ca.cert.pem \
                     (issued by {})",
                    name_text(id_ca.subject_name()),
                    name_text(cert.issuer_name())
                ),
            ));
        }
        let key = PKey::private_key_from_pem_passphrase(key_pem, b"").map_err(|e| {
            self.bad(
                "key.pem",
                format!(
                    "not a PEM private key without a password ({})",
                    first_error(&e)
                ),
            )
        })?;
        let cert_key = cert
            .public_key()
            .map_err(|e| self.bad("cert.pem", format!("no public key ({e})")))?;
        if !key.public_eq(&cert_key) {
            return Err(self.bad(
                "key.pem",
                format!("the private key does not belong to cert.pem ({subject})"),
            ));
        }
        Ok(subject)
    }

    /// An S/MIME document signed by the permissions CA (verified at `now`), its XML.
    fn signed(&self, f: &str, smime: &[u8], perm_ca: &X509) -> Result<Element, SecurityError> {
        let bad = |reason: String| self.bad(f, reason);
        let (p7, detached) = Pkcs7::from_smime(smime).map_err(|e| {
            bad(format!(
                "not an S/MIME signed document ({})",
                first_error(&e)
            ))
        })?;
        let mut store = X509StoreBuilder::new().map_err(|e| bad(e.to_string()))?;
        store
            .add_cert(perm_ca.clone())
            .map_err(|e| bad(e.to_string()))?;
        let mut param = X509VerifyParam::new().map_err(|e| bad(e.to_string()))?;
        param.set_time(self.now.timestamp());
        store.set_param(&param).map_err(|e| bad(e.to_string()))?;
        let store = store.build();
        let no_certs = Stack::new().map_err(|e| bad(e.to_string()))?;
        let mut content = Vec::new();
        p7.verify(
            &no_certs,
            &store,
            detached.as_deref(),
            Some(&mut content),
            Pkcs7Flags::empty(),
        )
        .map_err(|e| {
            bad(format!(
                "signature does not verify against the permissions CA {} of \
                 permissions_ca.cert.pem ({})",
                name_text(perm_ca.subject_name()),
                first_error(&e)
            ))
        })?;
        parse_xml(strip_mime_header(&content)).map_err(|e| bad(format!("signed XML: {e}")))
    }

    /// The governance has a domain rule for `domain_id`.
    fn domain_covered(&self, gov: &Element, domain_id: u16) -> Result<(), SecurityError> {
        let covered = gov.descendants("domain_rule").iter().any(|r| {
            r.child("domains")
                .is_some_and(|d| domains_contain(d, domain_id))
        });
        if covered {
            Ok(())
        } else {
            Err(self.bad(
                "governance.p7s",
                format!("no domain_rule covers domain {domain_id} (ROS_DOMAIN_ID)"),
            ))
        }
    }

    /// The permissions' grant for the identity's subject.
    fn grant_for<'p>(
        &self,
        perm: &'p Element,
        cert: &X509,
        subject: &str,
    ) -> Result<&'p Element, SecurityError> {
        let grants = perm.descendants("grant");
        let cert_dn = dn_of_cert(cert.subject_name());
        if let Some(grant) = grants.iter().find(|g| {
            g.child("subject_name")
                .is_some_and(|s| parse_dn(&s.text) == cert_dn)
        }) {
            return Ok(grant);
        }
        let names: Vec<String> = grants
            .iter()
            .map(|g| {
                g.child("subject_name")
                    .map_or("?".to_string(), |s| s.text.trim().to_string())
            })
            .collect();
        Err(self.bad(
            "permissions.p7s",
            format!(
                "no grant for the identity's subject {subject} of cert.pem (grants for: {})",
                if names.is_empty() {
                    "none".to_string()
                } else {
                    names.join("; ")
                }
            ),
        ))
    }

    /// The grant's validity holds now; its name.
    fn grant_valid_now(&self, grant: &Element, subject: &str) -> Result<String, SecurityError> {
        let grant_name = grant.attr("name").unwrap_or_default().to_string();
        let time = |what: &str| -> Result<DateTime<Utc>, SecurityError> {
            let text = grant
                .child("validity")
                .and_then(|v| v.child(what))
                .map(|e| e.text.trim().to_string())
                .ok_or_else(|| {
                    self.bad(
                        "permissions.p7s",
                        format!("grant {grant_name:?} has no validity/{what}"),
                    )
                })?;
            parse_xsd_datetime(&text).ok_or_else(|| {
                self.bad(
                    "permissions.p7s",
                    format!("grant {grant_name:?}: validity/{what} {text:?} is not a date-time"),
                )
            })
        };
        let (from, until) = (time("not_before")?, time("not_after")?);
        let now = self.now;
        if now < from || now > until {
            return Err(self.bad(
                "permissions.p7s",
                format!(
                    "grant {grant_name:?} for {subject} is valid from {from} to {until}, not now ({now})"
                ),
            ));
        }
        Ok(grant_name)
    }
}

/// The first line of an openssl error stack, short enough for a message.
fn first_error(e: &openssl::error::ErrorStack) -> String {
    e.errors().first().map_or_else(
        || e.to_string(),
        |x| x.reason().unwrap_or("error").to_string(),
    )
}

/// `CN=/rodr/x, O=...` of a certificate name.
fn name_text(name: &X509NameRef) -> String {
    dn_of_cert(name)
        .iter()
        .map(|(k, v)| format!("{k}={v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// (attribute short name in upper case, value) of each entry, sorted.
fn dn_of_cert(name: &X509NameRef) -> Vec<(String, String)> {
    let mut v: Vec<(String, String)> = name
        .entries()
        .map(|e| {
            let key = e
                .object()
                .nid()
                .short_name()
                .map_or_else(|_| e.object().to_string(), str::to_string);
            let value = e.data().to_string().unwrap_or_default();
            (key.to_ascii_uppercase(), value)
        })
        .collect();
    v.sort();
    v
}

/// An RFC 4514 distinguished name (`CN=a,O=b`, `\,` escapes, `+` multi-valued) as
/// [`dn_of_cert`] gives it: order and spaces around separators do not matter.
fn parse_dn(text: &str) -> Vec<(String, String)> {
    let mut parts = Vec::new();
    let mut cur = String::new();
    let mut chars = text.trim().chars();
    while let Some(c) = chars.next() {
        match c {
            '\\' => {
                if let Some(n) = chars.next() {
                    cur.push(n);
                }
            }
            ',' | '+' | ';' => parts.push(std::mem::take(&mut cur)),
            c => cur.push(c),
        }
    }
    parts.push(cur);
    let long = |k: &str| match k {
        "COMMONNAME" => "CN".to_string(),
        "ORGANIZATIONNAME" => "O".to_string(),
        "ORGANIZATIONALUNITNAME" => "OU".to_string(),
        "COUNTRYNAME" => "C".to_string(),
        "STATEORPROVINCENAME" => "ST".to_string(),
        "LOCALITYNAME" => "L".to_string(),
        k => k.to_string(),
    };
    let mut v: Vec<(String, String)> = parts
        .iter()
        .filter(|p| !p.trim().is_empty())
        .map(|p| match p.split_once('=') {
            Some((k, val)) => (long(&k.trim().to_ascii_uppercase()), val.trim().to_string()),
            None => (String::new(), p.trim().to_string()),
        })
        .collect();
    v.sort();
    v
}

/// An xsd:dateTime (`2026-12-17T18:05:52`, optional fraction, `Z` or `±hh:mm`; none is UTC).
fn parse_xsd_datetime(text: &str) -> Option<DateTime<Utc>> {
    if let Ok(t) = DateTime::parse_from_rfc3339(text) {
        return Some(t.with_timezone(&Utc));
    }
    NaiveDateTime::parse_from_str(text, "%Y-%m-%dT%H:%M:%S%.f")
        .ok()
        .map(|t| t.and_utc())
}

/// Content signed with `openssl smime -sign -text` starts with a `Content-Type: text/plain`
/// MIME header and a blank line: the XML comes after.
fn strip_mime_header(content: &[u8]) -> &[u8] {
    if !content.starts_with(b"Content-Type:") {
        return content;
    }
    for sep in [&b"\r\n\r\n"[..], &b"\n\n"[..]] {
        if let Some(i) = content.windows(sep.len()).position(|w| w == sep) {
            return &content[i + sep.len()..];
        }
    }
    content
}

/// Is `domain_id` in a `<domains>` element (`<id>` or `<id_range><min>..<max>`, either bound
/// optional)?
fn domains_contain(domains: &Element, domain_id: u16) -> bool {
    let num = |e: Option<&Element>| e.and_then(|e| e.text.trim().parse::<u32>().ok());
    domains.children.iter().any(|c| match c.name.as_str() {
        "id" => num(Some(c)) == Some(u32::from(domain_id)),
        "id_range" => {
            let min = num(c.child("min")).unwrap_or(0);
            let max = num(c.child("max")).unwrap_or(u32::MAX);
            (min..=max).contains(&u32::from(domain_id))
        }
        _ => false,
    })
}

/// A parsed XML element (namespaces dropped, text concatenated).
#[derive(Debug, Clone, Default)]
struct Element {
    name: String,
    attrs: Vec<(String, String)>,
    text: String,
    children: Vec<Element>,
}

impl Element {
    fn child(&self, name: &str) -> Option<&Element> {
        self.children.iter().find(|c| c.name == name)
    }

    fn attr(&self, name: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.as_str())
    }

    /// Every element named `name` below this one (depth first).
    fn descendants(&self, name: &str) -> Vec<&Element> {
        let mut out = Vec::new();
        for c in &self.children {
            if c.name == name {
                out.push(c);
            }
            out.extend(c.descendants(name));
        }
        out
    }
}

fn parse_xml(bytes: &[u8]) -> Result<Element, String> {
    use xml::reader::{EventReader, XmlEvent};
    let mut stack = vec![Element::default()];
    for ev in EventReader::new(bytes) {
        match ev.map_err(|e| e.to_string())? {
            XmlEvent::StartElement {
                name, attributes, ..
            } => stack.push(Element {
                name: name.local_name,
                attrs: attributes
                    .into_iter()
                    .map(|a| (a.name.local_name, a.value))
                    .collect(),
                ..Element::default()
            }),
            XmlEvent::EndElement { .. } => {
                let done = stack.pop().ok_or("unbalanced XML")?;
                stack
                    .last_mut()
                    .ok_or("unbalanced XML")?
                    .children
                    .push(done);
            }
            XmlEvent::Characters(t) | XmlEvent::CData(t) => {
                if let Some(top) = stack.last_mut() {
                    top.text.push_str(&t);
                }
            }
            _ => {}
        }
    }
    let root = stack.pop().ok_or("no XML")?;
    if root.children.is_empty() {
        return Err("no XML element".into());
    }
    Ok(root)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
#[path = "security_tests.rs"]
mod tests;

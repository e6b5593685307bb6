//! `iibt certs [SCENARIO] --out DIR`: a certificate authority and one
//! certificate per daemon (its common name the robot's id, `world`, `ctl`
//! or `ctl-admin`), and each daemon's zenoh configuration: mutual TLS on
//! `tls/` endpoints and access control by common name (docs/SECURITY.md).
//! A robot may publish only under its own `robot/<id>/**` and `alive/<id>`;
//! only the world publishes under `world/**`, and, as the swarm's router,
//! relays the others' messages; `ctl` may read the swarm's state and
//! `ctl-admin` also command the world. Private keys are written readable by
//! their owner only, and nothing already there is overwritten.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};
use rcgen::{
    BasicConstraints, CertificateParams, DistinguishedName, DnType, ExtendedKeyUsagePurpose, IsCa, Issuer, KeyPair,
    KeyUsagePurpose,
};
use serde_json::{json, Value};

use crate::error::BadInput;
use crate::load::{load, TreeKind};

/// `iibt certs`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The scenario whose robots get a certificate each (default: the
    /// paper's factory scenario, built in).
    scenario: Option<PathBuf>,
    /// The folder to write into (created; refused if it already holds a
    /// CA key).
    #[arg(long, default_value = "certs", value_name = "DIR")]
    out: PathBuf,
    /// The swarm the access rules are for (every key is under
    /// `iibt/<swarm>/`).
    #[arg(long, default_value = "default")]
    swarm: String,
    /// A name or address the daemons are reached at, for the certificates
    /// (repeatable; localhost, 127.0.0.1 and ::1 are always in).
    #[arg(long = "host", value_name = "HOST")]
    hosts: Vec<String>,
    /// The folder the configurations name for the certificates, when the
    /// daemons see the files elsewhere (a container's mount, say); default:
    /// where they are written.
    #[arg(long, value_name = "DIR")]
    path_in_config: Option<PathBuf>,
    /// A per-host router (`iibt router`) that gets a certificate of its
    /// own and may relay the swarm's messages, as the world does
    /// (repeatable).
    #[arg(long = "router", value_name = "NAME")]
    routers: Vec<String>,
    /// How long the certificates are valid, from a day before now.
    #[arg(long, default_value_t = 365, value_parser = clap::value_parser!(u32).range(1..=36500))]
    days: u32,
}

/// The read-only and the commanding `iibt ctl`.
pub const CTL: &str = "ctl";
/// `iibt ctl` that may also command the world.
pub const CTL_ADMIN: &str = "ctl-admin";
/// The world daemon's common name.
pub const WORLD: &str = "world";

/// What a daemon's zenoh configuration needs of its certificates.
#[derive(Clone, Debug)]
pub struct Issued {
    /// Every daemon's name: the robots, `world`, `ctl`, `ctl-admin`.
    pub names: Vec<String>,
    /// The folder.
    pub dir: PathBuf,
}

impl Issued {
    /// The zenoh configuration file of `name`.
    pub fn config(&self, name: &str) -> PathBuf {
        self.dir.join(format!("{name}.json5"))
    }
}

/// `iibt certs`.
pub fn run(args: &Args) -> Result<ExitCode> {
    let loaded = load(args.scenario.as_deref(), TreeKind::Iibt)?;
    let ids: Vec<String> = loaded.scenario.robots.iter().map(|r| r.id.clone()).collect();
    let who = Members { robots: ids, routers: args.routers.clone() };
    let issued = issue(&args.out, &who, &args.swarm, &args.hosts, args.path_in_config.as_deref(), args.days, true)?;
    println!(
        "wrote a CA and certificates for {} into {} (ca.pem, ca.key, <name>.pem, <name>.key, <name>.json5); \
         ca.key signs new members: keep it off the daemons' hosts",
        issued.names.join(", "),
        issued.dir.display()
    );
    println!(
        "start each daemon with its configuration and tls/ endpoints, e.g. iibt world --zenoh {} --listen tls/127.0.0.1:7447",
        issued.config(WORLD).display()
    );
    Ok(ExitCode::SUCCESS)
}

/// The common name of the certificate a zenoh configuration dials with
/// (`transport/link/tls/connect_certificate`), if it names one that reads.
pub fn common_name(config: &Path) -> Option<String> {
    let config = zenoh::Config::from_file(config).ok()?;
    let file: String = serde_json::from_str(&config.get_json("transport/link/tls/connect_certificate").ok()?).ok()?;
    let pem = std::fs::read(file).ok()?;
    let (_, pem) = x509_parser::pem::parse_x509_pem(&pem).ok()?;
    let cert = pem.parse_x509().ok()?;
    let name = cert.subject().iter_common_name().next()?.as_str().ok()?.to_string();
    Some(name)
}

/// Who gets a certificate besides the world and both ctl.
#[derive(Clone, Debug, Default)]
pub struct Members {
    /// The robots' ids.
    pub robots: Vec<String>,
    /// Per-host routers' names.
    pub routers: Vec<String>,
}

/// Writes the CA, a certificate and key for every robot and router of
/// `who`, the world and both ctl, and each one's zenoh configuration, into
/// `dir`; the CA's key too when `keep_ca_key` (`iibt run --secure` signs
/// every certificate at once and keeps no CA key).
pub fn issue(
    dir: &Path,
    who: &Members,
    swarm: &str,
    hosts: &[String],
    in_config: Option<&Path>,
    days: u32,
    keep_ca_key: bool,
) -> Result<Issued> {
    if !iibt_proto::keys::is_valid_chunk(swarm) {
        return Err(BadInput(format!("--swarm {swarm:?}: expected a name without / * $ ? #")).into());
    }
    let mut names: Vec<String> = who.robots.clone();
    for r in &who.routers {
        if !iibt_proto::keys::is_valid_chunk(r) || names.contains(r) {
            return Err(BadInput(format!("--router {r:?}: expected a name of its own without / * $ ? #")).into());
        }
        names.push(r.clone());
    }
    if names.iter().any(|n| n == "ca") {
        return Err(BadInput("a robot or router is called \"ca\", the name of the CA's files".into()).into());
    }
    for fixed in [WORLD, CTL, CTL_ADMIN] {
        if names.iter().any(|n| n == fixed) {
            return Err(
                BadInput(format!("a robot is called {fixed:?}, a name the certificates keep for a daemon")).into()
            );
        }
        names.push(fixed.to_string());
    }
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    if dir.join("ca.key").exists() || dir.join("ca.pem").exists() {
        return Err(BadInput(format!(
            "{} already holds a CA: remove the folder or give another --out (nothing was overwritten)",
            dir.display()
        ))
        .into());
    }
    let dir = dir.canonicalize().with_context(|| format!("cannot resolve {}", dir.display()))?;
    let named = in_config.map(Path::to_path_buf).unwrap_or_else(|| dir.clone());
    let mut sans: Vec<String> = vec!["localhost".into(), "127.0.0.1".into(), "::1".into()];
    sans.extend(hosts.iter().cloned());
    // a bad --host is said before anything is written
    CertificateParams::new(sans.clone()).map_err(|e| BadInput(format!("--host: {e}")))?;

    let now = time::OffsetDateTime::now_utc();
    let (from, until) = (now - time::Duration::days(1), now + time::Duration::days(i64::from(days)));
    let ca_key = KeyPair::generate().context("cannot make the CA's key")?;
    let mut ca = CertificateParams::new(Vec::<String>::new()).context("the CA's parameters")?;
    (ca.not_before, ca.not_after) = (from, until);
    ca.distinguished_name = dn(&format!("iibt swarm {swarm} CA"));
    ca.is_ca = IsCa::Ca(BasicConstraints::Constrained(0));
    ca.key_usages = vec![KeyUsagePurpose::KeyCertSign, KeyUsagePurpose::CrlSign, KeyUsagePurpose::DigitalSignature];
    let ca_cert = ca.self_signed(&ca_key).context("cannot sign the CA's certificate")?;
    write(&dir.join("ca.pem"), &ca_cert.pem(), false)?;
    if keep_ca_key {
        write(&dir.join("ca.key"), &ca_key.serialize_pem(), true)?;
    }
    let issuer = Issuer::new(ca, ca_key);
    let acl = access_control(swarm, who);
    for name in &names {
        let key = KeyPair::generate().with_context(|| format!("cannot make {name}'s key"))?;
        // what listens (the world, routers, robots in their full mesh) is a
        // TLS server for the swarm's hosts; ctl only dials, so its
        // certificates name no host and cannot serve
        let listens = name != CTL && name != CTL_ADMIN;
        let hosts = if listens { sans.clone() } else { Vec::new() };
        let mut params = CertificateParams::new(hosts).map_err(|e| BadInput(format!("--host: {e}")))?;
        params.distinguished_name = dn(name);
        (params.not_before, params.not_after) = (from, until);
        params.key_usages = vec![KeyUsagePurpose::DigitalSignature, KeyUsagePurpose::KeyEncipherment];
        params.extended_key_usages = if listens {
            vec![ExtendedKeyUsagePurpose::ServerAuth, ExtendedKeyUsagePurpose::ClientAuth]
        } else {
            vec![ExtendedKeyUsagePurpose::ClientAuth]
        };
        let cert = params.signed_by(&key, &issuer).with_context(|| format!("cannot sign {name}'s certificate"))?;
        write(&dir.join(format!("{name}.pem")), &cert.pem(), false)?;
        write(&dir.join(format!("{name}.key")), &key.serialize_pem(), true)?;
        let config = zenoh_config(&named, name, &acl);
        let text = serde_json::to_string_pretty(&config).context("the configuration")?;
        write(&dir.join(format!("{name}.json5")), &text, false)?;
    }
    Ok(Issued { names, dir })
}

fn dn(common_name: &str) -> DistinguishedName {
    let mut dn = DistinguishedName::new();
    dn.push(DnType::CommonName, common_name);
    dn
}

/// Writes `text` to a new file (`secret`: readable by its owner only).
fn write(path: &Path, text: &str, secret: bool) -> Result<()> {
    let mut options = std::fs::OpenOptions::new();
    options.write(true).create_new(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.mode(if secret { 0o600 } else { 0o644 });
    }
    let mut f = options.open(path).with_context(|| format!("cannot create {}", path.display()))?;
    f.write_all(text.as_bytes()).with_context(|| format!("cannot write {}", path.display()))
}

/// A daemon's zenoh configuration: mTLS with its certificate for both
/// sides of a link, the swarm's settings (no multicast scouting, a 1 s
/// lease, messages of at most 256 KiB) and the access rules.
fn zenoh_config(dir: &Path, name: &str, acl: &Value) -> Value {
    let file = |f: String| dir.join(f).display().to_string();
    let mut config = json!({
        "transport": {
            "link": {
                "tls": {
                    "root_ca_certificate": file("ca.pem".into()),
                    "listen_certificate": file(format!("{name}.pem")),
                    "listen_private_key": file(format!("{name}.key")),
                    "connect_certificate": file(format!("{name}.pem")),
                    "connect_private_key": file(format!("{name}.key")),
                    "enable_mtls": true,
                    "verify_name_on_connect": true,
                },
                "tx": { "lease": 1000 },
                "rx": { "max_message_size": 4 * iibt_proto::MAX_MESSAGE_BYTES },
            },
        },
        "scouting": { "multicast": { "enabled": false } },
        "access_control": acl,
    });
    if name == CTL || name == CTL_ADMIN {
        // ctl goes through a router (the world), as it does without TLS
        config["mode"] = json!("client");
    }
    config
}

/// Every message kind zenoh's access control knows.
const ALL: [&str; 9] = [
    "put",
    "delete",
    "declare_subscriber",
    "query",
    "reply",
    "declare_queryable",
    "liveliness_token",
    "liveliness_query",
    "declare_liveliness_subscriber",
];

/// The access rules, the same in every daemon: each filters what it
/// receives by the sender's certificate (ingress) and what it sends by the
/// receiver's (egress). Whatever a rule does not allow is denied. Each
/// certificate is one subject of its own (so that zenoh decides, and logs,
/// once per message: `net::AccessLog`):
/// - robot `rK` publishes only under `robot/rK/**`, declares only the
///   token `alive/rK`, answers only `robot/rK/state`; it may subscribe to
///   what it needs and no more: its own observation `world/obs/rK`, the
///   world's steps and events, the peers' reports (`robot/*/ticked`) and
///   intentions, the tokens; and what is sent to it is held to the same
///   keys (no other robot's observation, nobody's summary);
/// - the world and the per-host routers relay everything;
/// - `ctl` subscribes to anything and queries the state; `ctl-admin` also
///   commands the world (`world/cmd`).
pub fn access_control(swarm: &str, who: &Members) -> Value {
    let p = format!("iibt/{swarm}");
    let listen = ["declare_subscriber", "declare_liveliness_subscriber", "liveliness_query"];
    let rule = |id: &str, flow: &str, messages: &[&str], keys: Vec<String>| json!({ "id": id, "permission": "allow", "flows": [flow], "messages": messages, "key_exprs": keys });
    let all_but_data: Vec<&str> = ALL.iter().copied().filter(|m| *m != "put" && *m != "delete").collect();
    let mut rules = vec![
        rule("relay", "ingress", &ALL, vec![format!("{p}/**")]),
        rule("send anything", "egress", &ALL, vec![format!("{p}/**")]),
        rule("listen to anything", "ingress", &listen, vec![format!("{p}/**")]),
        rule("read the state", "ingress", &["query"], vec![format!("{p}/robot/*/state"), format!("{p}/world/state")]),
        rule("command the world", "ingress", &["query", "put"], vec![format!("{p}/world/cmd")]),
        // to a robot: every declaration, query and reply, data only on what it reads
        rule("to a robot", "egress", &all_but_data, vec![format!("{p}/**")]),
    ];
    let mut subjects = Vec::new();
    let mut policies = Vec::new();
    // one subject per certificate, named `id`, with its policy's rules
    let mut subject = |id: &str, cn: &str, rule_ids: Vec<String>| {
        subjects.push(json!({ "id": id, "cert_common_names": [cn] }));
        policies.push(json!({ "rules": rule_ids, "subjects": [id] }));
    };
    for relay in std::iter::once(WORLD).chain(who.routers.iter().map(String::as_str)) {
        subject(relay, relay, vec!["relay".into(), "send anything".into()]);
    }
    subject(CTL, CTL, vec!["listen to anything".into(), "read the state".into(), "send anything".into()]);
    subject(
        CTL_ADMIN,
        CTL_ADMIN,
        vec!["listen to anything".into(), "read the state".into(), "command the world".into(), "send anything".into()],
    );
    for id in &who.robots {
        let own = format!("robot {id}");
        let reads = vec![
            format!("{p}/world/obs/{id}"),
            format!("{p}/world/step"),
            format!("{p}/world/event"),
            format!("{p}/robot/*/ticked"),
            format!("{p}/robot/*/intention"),
        ];
        let tokens = vec![format!("{p}/alive/*"), format!("{p}/world/alive")];
        let named = |what: &str| format!("{own} {what}");
        rules.push(rule(&named("publishes"), "ingress", &["put"], vec![format!("{p}/robot/{id}/**")]));
        rules.push(rule(&named("is alive"), "ingress", &["liveliness_token"], vec![format!("{p}/alive/{id}")]));
        rules.push(rule(
            &named("answers"),
            "ingress",
            &["declare_queryable", "reply"],
            vec![format!("{p}/robot/{id}/state")],
        ));
        rules.push(rule(&named("subscribes"), "ingress", &["declare_subscriber"], reads.clone()));
        rules.push(rule(
            &named("watches the tokens"),
            "ingress",
            &["declare_liveliness_subscriber", "liveliness_query"],
            tokens,
        ));
        rules.push(rule(&named("is sent"), "egress", &["put"], reads));
        let mut own_rules: Vec<String> =
            ["publishes", "is alive", "answers", "subscribes", "watches the tokens", "is sent"].map(named).to_vec();
        own_rules.push("to a robot".into());
        subject(&own, id, own_rules);
    }
    json!({ "enabled": true, "default_permission": "deny", "rules": rules, "subjects": subjects, "policies": policies })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_robot_is_confined_to_its_own_keys() {
        let acl = access_control("s", &Members { robots: vec!["r1".into(), "r2".into()], routers: vec![] });
        let rules = acl["rules"].as_array().unwrap();
        let keys = |id: &str| rules.iter().find(|r| r["id"] == id).unwrap()["key_exprs"].clone();
        assert_eq!(keys("robot r1 publishes"), json!(["iibt/s/robot/r1/**"]));
        assert_eq!(keys("robot r2 is alive"), json!(["iibt/s/alive/r2"]));
        let policy = acl["policies"].as_array().unwrap().iter().find(|p| p["subjects"] == json!(["robot r2"])).unwrap();
        assert!(!policy["rules"].as_array().unwrap().iter().any(|r| r.as_str().unwrap().contains("r1")));
        assert_eq!(acl["default_permission"], "deny");
        // r2 reads its own observation, not r1's
        let reads = keys("robot r2 subscribes");
        assert!(reads.as_array().unwrap().contains(&json!("iibt/s/world/obs/r2")));
        assert!(!reads.to_string().contains("obs/r1") && !reads.to_string().contains("summary"), "{reads}");
        assert_eq!(keys("robot r2 is sent"), reads);
        // one subject per certificate: zenoh decides once per message
        let subjects = acl["subjects"].as_array().unwrap();
        for cn in ["r1", "r2", "world", "ctl", "ctl-admin"] {
            let n = subjects.iter().filter(|s| s["cert_common_names"].as_array().unwrap().contains(&json!(cn))).count();
            assert_eq!(n, 1, "{cn} is in {n} subjects");
        }
    }

    #[test]
    fn nothing_is_overwritten_and_keys_are_private() {
        let dir = std::env::temp_dir().join(format!("iibt-certs-unit-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let one = Members { robots: vec!["r1".into()], routers: vec![] };
        let issued = issue(&dir, &one, "s", &[], None, 30, true).unwrap();
        assert_eq!(issued.names, ["r1", "world", "ctl", "ctl-admin"]);
        let config: Value = serde_json::from_str(&std::fs::read_to_string(issued.config("r1")).unwrap()).unwrap();
        assert_eq!(config["transport"]["link"]["tls"]["enable_mtls"], true);
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(dir.join("r1.key")).unwrap().permissions().mode();
            assert_eq!(mode & 0o077, 0, "r1.key is readable by others");
        }
        assert_eq!(common_name(&issued.config("ctl")).as_deref(), Some("ctl"));
        assert_eq!(common_name(&issued.config("r1")).as_deref(), Some("r1"));
        let again = issue(&dir, &one, "s", &[], None, 30, true).unwrap_err();
        assert!(again.to_string().contains("already holds a CA"), "{again}");
        assert!(
            issue(&dir.join("x"), &Members { robots: vec!["world".into()], routers: vec![] }, "s", &[], None, 30, true)
                .is_err(),
            "a robot called world"
        );
        let bad_host = issue(&dir.join("y"), &one, "s", &["hôte".into()], None, 30, true).unwrap_err();
        assert!(bad_host.to_string().contains("--host"), "{bad_host}");
        assert!(!dir.join("y/ca.key").exists(), "nothing is written for a bad --host");
        let _ = std::fs::remove_dir_all(&dir);
    }
}

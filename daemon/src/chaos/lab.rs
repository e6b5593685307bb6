//! Where a chaos run's daemons live: hosts of their own (a network
//! namespace each, joined by veth pairs to a bridge in one more namespace,
//! 10.77.<slot>.0/24), or, without root and `ip`, processes on loopback,
//! where only the process faults can be tried. The lab is made once per
//! parallel slot and taken down when dropped; every address is in a
//! namespace it made itself.

use std::path::Path;
use std::process::{Command, Output, Stdio};

use anyhow::{anyhow, Result};

fn ip(args: &[&str]) -> Result<()> {
    run("ip", args)
}

fn run(program: &str, args: &[&str]) -> Result<()> {
    let out = Command::new(program).args(args).output().map_err(|e| anyhow!("{program}: {e}"))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(anyhow!("{program} {}: {}", args.join(" "), String::from_utf8_lossy(&out.stderr).trim()))
    }
}

/// Hosts for one slot: node 0 is the world, node k robot k.
pub struct Lab {
    /// Network namespaces (none: loopback).
    net: Option<Net>,
    /// Loopback ports, node order (loopback only).
    ports: Vec<u16>,
    /// Whether `tc netem` works on the lab's links.
    pub netem: Result<(), String>,
}

struct Net {
    tag: String,
    hub: String,
    nodes: Vec<String>,
    subnet: u32,
}

impl Lab {
    /// Namespaced hosts for `nodes` nodes in slot `slot`. The addresses
    /// live only inside the lab's own namespaces.
    pub fn namespaces(slot: usize, nodes: usize) -> Result<Lab> {
        let tag = format!("{}s{slot}", std::process::id() % 10_000);
        let hub = format!("ich{tag}");
        ip(&["netns", "add", &hub])?;
        // from here on, what was made goes when `lab` is dropped
        let net = Net { tag: tag.clone(), hub: hub.clone(), nodes: Vec::new(), subnet: 77 };
        let mut lab = Lab { net: Some(net), ports: Vec::new(), netem: Ok(()) };
        ip(&["-n", &hub, "link", "set", "lo", "up"])?;
        ip(&["-n", &hub, "link", "add", "br0", "type", "bridge"])?;
        ip(&["-n", &hub, "link", "set", "br0", "up"])?;
        for k in 0..nodes {
            let ns = format!("ic{k}n{tag}");
            ip(&["netns", "add", &ns])?;
            if let Some(n) = &mut lab.net {
                n.nodes.push(ns.clone());
            }
            let (a, b) = (format!("c{k}a{tag}"), format!("c{k}b{tag}"));
            ip(&["link", "add", &a, "type", "veth", "peer", "name", &b])?;
            ip(&["link", "set", &a, "netns", &ns])?;
            ip(&["link", "set", &b, "netns", &hub])?;
            ip(&["-n", &ns, "link", "set", "lo", "up"])?;
            ip(&["-n", &ns, "addr", "add", &format!("10.77.77.{}/24", k + 1), "dev", &a])?;
            ip(&["-n", &ns, "link", "set", &a, "up"])?;
            ip(&["-n", &hub, "link", "set", &b, "master", "br0"])?;
            ip(&["-n", &hub, "link", "set", &b, "up"])?;
        }
        // netem on the hub's side of node 0's link, tried once
        let dev = format!("c0b{tag}");
        lab.netem = run("tc", &["-n", &hub, "qdisc", "add", "dev", &dev, "root", "netem", "delay", "1ms"])
            .and_then(|()| run("tc", &["-n", &hub, "qdisc", "del", "dev", &dev, "root"]))
            .map_err(|e| format!("{e:#}"));
        Ok(lab)
    }

    /// Processes on loopback, `nodes` free ports.
    pub fn loopback(nodes: usize) -> Result<Lab> {
        let ports = (0..nodes).map(|_| crate::ports::free_port()).collect::<std::io::Result<Vec<u16>>>()?;
        Ok(Lab { net: None, ports, netem: Err("no network namespaces (loopback lab)".into()) })
    }

    /// Whether the nodes are hosts of their own.
    pub fn is_networked(&self) -> bool {
        self.net.is_some()
    }

    /// Node k's endpoint.
    pub fn endpoint(&self, k: usize) -> String {
        match &self.net {
            Some(n) => format!("tcp/10.77.{}.{}:7447", n.subnet, k + 1),
            None => format!("tcp/127.0.0.1:{}", self.ports.get(k).copied().unwrap_or(0)),
        }
    }

    /// A command that runs `exe` on node k.
    pub fn command(&self, k: usize, exe: &Path) -> Command {
        match self.net.as_ref().and_then(|n| n.nodes.get(k)) {
            Some(ns) => {
                let mut c = Command::new("ip");
                c.args(["netns", "exec", ns]).arg(exe);
                c
            }
            None => Command::new(exe),
        }
    }

    /// Runs `exe args` on node k to its end.
    pub fn output(&self, k: usize, exe: &Path, args: &[String]) -> std::io::Result<Output> {
        self.command(k, exe).args(args).stdin(Stdio::null()).output()
    }

    fn net(&self, what: &str) -> Result<&Net> {
        self.net.as_ref().ok_or_else(|| anyhow!("{what} needs network namespaces"))
    }

    /// Node k's link at the bridge down (no FIN, no RST) or up.
    pub fn link(&self, k: usize, up: bool) -> Result<()> {
        let n = self.net("a partition")?;
        ip(&["-n", &n.hub, "link", "set", &format!("c{k}b{}", n.tag), if up { "up" } else { "down" }])
    }

    /// Nodes a and b cannot reach each other (or can again): a blackhole
    /// route to the other on each side. Both still reach everyone else.
    pub fn cut(&self, a: usize, b: usize, on: bool) -> Result<()> {
        let n = self.net("a partial mesh")?;
        for (from, to) in [(a, b), (b, a)] {
            let ns = n.nodes.get(from).ok_or_else(|| anyhow!("no node {from}"))?;
            let dst = format!("10.77.{}.{}/32", n.subnet, to + 1);
            ip(&["-n", ns, "route", if on { "add" } else { "del" }, "blackhole", &dst])?;
        }
        Ok(())
    }

    /// Node k drops `percent`% of its packets, in and out, at random
    /// (nftables' numgen); `None` lifts it.
    pub fn loss(&self, k: usize, percent: Option<u32>) -> Result<()> {
        let n = self.net("packet loss")?;
        let ns = n.nodes.get(k).ok_or_else(|| anyhow!("no node {k}"))?;
        let nft = |args: &[&str]| {
            let mut a = vec!["netns", "exec", ns.as_str(), "nft"];
            a.extend_from_slice(args);
            run("ip", &a)
        };
        match percent {
            None => nft(&["delete", "table", "inet", "iibtchaos"]),
            Some(p) => {
                nft(&["add", "table", "inet", "iibtchaos"])?;
                for hook in ["input", "output"] {
                    let chain = format!("{{ type filter hook {hook} priority 0; }}");
                    nft(&["add", "chain", "inet", "iibtchaos", hook, &chain])?;
                    let p = p.to_string();
                    nft(&[
                        "add",
                        "rule",
                        "inet",
                        "iibtchaos",
                        hook,
                        "numgen",
                        "random",
                        "mod",
                        "100",
                        "<",
                        &p,
                        "drop",
                    ])?;
                }
                Ok(())
            }
        }
    }

    /// Delay with jitter and reordering on node k's link (`tc netem`);
    /// `false` lifts it.
    pub fn netem(&self, k: usize, on: bool) -> Result<()> {
        let n = self.net("netem")?;
        let dev = format!("c{k}b{}", n.tag);
        if on {
            let args = ["-n", &n.hub, "qdisc", "add", "dev", &dev, "root", "netem", "delay", "40ms", "20ms"];
            run("tc", &[&args[..], &["reorder", "25%", "50%"]].concat())
        } else {
            run("tc", &["-n", &n.hub, "qdisc", "del", "dev", &dev, "root"])
        }
    }
}

impl Drop for Lab {
    fn drop(&mut self) {
        if let Some(n) = &self.net {
            for ns in n.nodes.iter().chain(std::iter::once(&n.hub)) {
                let _ = ip(&["netns", "del", ns]);
            }
        }
    }
}

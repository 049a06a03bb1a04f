//! Two hosts on one machine: two network namespaces of their own joined by a veth pair, with
//! addresses from 192.0.2.0/24 (TEST-NET-1, documentation only). Each namespace has loopback
//! and its end of the veth, nothing else, so whatever passes between the hosts crosses the veth
//! and nothing can leave the machine. The namespaces live as long as the [`TwoHosts`] (each is
//! held by a `sleep` that is killed on drop).

use crate::Proc;
use std::fs::File;
use std::os::fd::AsRawFd;
use std::os::unix::process::CommandExt;
use std::process::Command;
use std::time::{Duration, Instant};

/// One stand-in host: a network namespace with loopback and one end of the veth.
pub struct Host {
    pub name: &'static str,
    /// Its address on the veth, 192.0.2.x/24.
    pub addr: String,
    /// The veth's name inside this namespace.
    pub link: String,
    netns: File,
    holder: Proc,
}

/// A device host and a clinic host.
pub struct TwoHosts {
    pub device: Host,
    pub clinic: Host,
}

fn ip(args: &[&str], host: Option<&Host>) -> Result<(), String> {
    let mut c = Command::new("ip");
    c.args(args);
    if let Some(h) = host {
        h.enter(&mut c);
    }
    let out = c.output().map_err(|e| format!("ip: {e}"))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(format!(
            "ip {}: {}",
            args.join(" "),
            String::from_utf8_lossy(&out.stderr).trim()
        ))
    }
}

fn netns_inode(path: &str) -> Option<u64> {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata(path).ok().map(|m| m.ino())
}

impl Host {
    fn new(name: &'static str, octet: u8, link: String) -> Result<Host, String> {
        let mut c = Command::new("sleep");
        c.arg("900");
        // SAFETY: unshare(2) in the forked child before exec; no allocation, no locks.
        unsafe {
            c.pre_exec(|| {
                if libc::unshare(libc::CLONE_NEWNET) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                Ok(())
            });
        }
        let holder = Proc::spawn(&format!("{name} host"), c);
        // The child has its own namespace once its inode differs from ours (or it failed).
        let ours = netns_inode("/proc/self/ns/net");
        let path = format!("/proc/{}/ns/net", holder.pid());
        let deadline = Instant::now() + Duration::from_secs(5);
        while netns_inode(&path) == ours {
            if Instant::now() > deadline {
                return Err(format!(
                    "{name}: no network namespace of its own (unshare failed)"
                ));
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        let netns = File::open(&path).map_err(|e| format!("{path}: {e}"))?;
        Ok(Host {
            name,
            addr: format!("192.0.2.{octet}"),
            link,
            netns,
            holder,
        })
    }

    /// Make `cmd` run inside this host's network namespace (its children stay there too).
    pub fn enter(&self, cmd: &mut Command) {
        let fd = self.netns.as_raw_fd();
        // SAFETY: setns(2) in the forked child before exec, on a descriptor the parent keeps open.
        unsafe {
            cmd.pre_exec(move || {
                if libc::setns(fd, libc::CLONE_NEWNET) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                Ok(())
            });
        }
    }

    /// Bytes received and sent on its veth so far (/proc/<pid>/net/dev is that pid's namespace).
    pub fn link_bytes(&self) -> (u64, u64) {
        let dev = std::fs::read_to_string(format!("/proc/{}/net/dev", self.holder.pid()))
            .unwrap_or_default();
        dev.lines()
            .find_map(|l| {
                let (name, counters) = l.split_once(':')?;
                if name.trim() != self.link {
                    return None;
                }
                let n: Vec<u64> = counters
                    .split_whitespace()
                    .filter_map(|v| v.parse().ok())
                    .collect();
                Some((*n.first()?, *n.get(8)?))
            })
            .unwrap_or((0, 0))
    }
}

impl TwoHosts {
    /// Both hosts, or why they cannot be made here. Only inside `scripts/netns-run`: the veth
    /// is born in the current namespace before it moves, and that must not be the machine's.
    /// `tag` keeps the veth names of concurrent tests apart (a few digits).
    pub fn new(tag: u16) -> Result<TwoHosts, String> {
        if !crate::in_netns() {
            return Err("not inside scripts/netns-run".into());
        }
        let (d, c) = (format!("agree{tag}dev"), format!("agree{tag}cli"));
        let device = Host::new("device", 1, d.clone())?;
        let clinic = Host::new("clinic", 2, c.clone())?;
        ip(
            &["link", "add", &d, "type", "veth", "peer", "name", &c],
            None,
        )?;
        for h in [&device, &clinic] {
            let pid = h.holder.pid().to_string();
            if let Err(e) = ip(&["link", "set", &h.link, "netns", &pid], None) {
                let _ = ip(&["link", "del", &d], None);
                return Err(e);
            }
            ip(&["link", "set", "lo", "up"], Some(h))?;
            ip(
                &["addr", "add", &format!("{}/24", h.addr), "dev", &h.link],
                Some(h),
            )?;
            ip(&["link", "set", &h.link, "multicast", "on", "up"], Some(h))?;
        }
        Ok(TwoHosts { device, clinic })
    }
}

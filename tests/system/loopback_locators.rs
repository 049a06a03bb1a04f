//! The default participant advertises loopback locators only.
//!
//! Read off the wire: the test binds the SPDP unicast port of participant 0 on 127.0.0.1, lets
//! a participant built exactly as the nodes build theirs take participant id 1, and parses the
//! SPDP announcements RustDDS sends to its same-host peers (RTPS 2.x DATA(p), PL_CDR parameter
//! list). Inside `scripts/netns-run` the test first adds a veth pair with an address of its own
//! (192.0.2.1, TEST-NET-1, inside the private namespace), so a participant that used every
//! interface would show a non-loopback locator here.

use agree_runtime::DdsConfig;
use agree_system_tests::{domain, in_netns, skip};
use std::net::{Ipv4Addr, UdpSocket};
use std::process::Command;
use std::time::{Duration, Instant};

const PID_DEFAULT_UNICAST_LOCATOR: u16 = 0x0031;
const PID_METATRAFFIC_UNICAST_LOCATOR: u16 = 0x0032;
const PID_METATRAFFIC_MULTICAST_LOCATOR: u16 = 0x0033;
const PID_DEFAULT_MULTICAST_LOCATOR: u16 = 0x0048;
const PID_SENTINEL: u16 = 0x0001;
const SPDP_WRITER: [u8; 4] = [0x00, 0x01, 0x00, 0xc2];

#[derive(Debug, Clone, PartialEq)]
struct Locator {
    pid: u16,
    kind: i32,
    port: u32,
    address: [u8; 16],
}

impl Locator {
    fn ipv4(&self) -> Option<Ipv4Addr> {
        (self.kind == 1).then(|| {
            Ipv4Addr::new(
                self.address[12],
                self.address[13],
                self.address[14],
                self.address[15],
            )
        })
    }
}

fn u16_at(b: &[u8], i: usize, le: bool) -> Option<u16> {
    let s: [u8; 2] = b.get(i..i + 2)?.try_into().ok()?;
    Some(if le {
        u16::from_le_bytes(s)
    } else {
        u16::from_be_bytes(s)
    })
}

fn u32_at(b: &[u8], i: usize, le: bool) -> Option<u32> {
    let s: [u8; 4] = b.get(i..i + 4)?.try_into().ok()?;
    Some(if le {
        u32::from_le_bytes(s)
    } else {
        u32::from_be_bytes(s)
    })
}

/// Locators in the SPDP DATA submessages of one RTPS datagram.
fn spdp_locators(packet: &[u8]) -> Vec<Locator> {
    let mut out = Vec::new();
    if packet.len() < 20 || &packet[..4] != b"RTPS" {
        return out;
    }
    let mut i = 20;
    while i + 4 <= packet.len() {
        let (id, flags) = (packet[i], packet[i + 1]);
        let le = flags & 1 == 1;
        let Some(len) = u16_at(packet, i + 2, le) else {
            break;
        };
        let body = i + 4;
        let end = if len == 0 {
            packet.len()
        } else {
            (body + len as usize).min(packet.len())
        };
        if id == 0x15 && packet.get(body + 8..body + 12) == Some(&SPDP_WRITER[..]) {
            let octets_to_qos = u16_at(packet, body + 2, le).unwrap_or(0) as usize;
            let mut p = body + 4 + octets_to_qos;
            if flags & 0x02 != 0 {
                p = skip_parameter_list(packet, p, end, le);
            }
            out.extend(parse_parameter_list(&packet[p.min(end)..end]));
        }
        i = end;
    }
    out
}

fn skip_parameter_list(b: &[u8], mut p: usize, end: usize, le: bool) -> usize {
    while p + 4 <= end {
        let pid = u16_at(b, p, le).unwrap_or(PID_SENTINEL);
        let len = u16_at(b, p + 2, le).unwrap_or(0) as usize;
        p += 4 + len;
        if pid == PID_SENTINEL {
            break;
        }
    }
    p
}

/// A serialized payload: 2-byte encapsulation (PL_CDR_BE 0x0002 / PL_CDR_LE 0x0003), 2 option
/// bytes, then the parameter list.
fn parse_parameter_list(payload: &[u8]) -> Vec<Locator> {
    let mut out = Vec::new();
    let le = match payload.get(..2) {
        Some([0x00, 0x03]) => true,
        Some([0x00, 0x02]) => false,
        _ => return out,
    };
    let mut p = 4;
    while p + 4 <= payload.len() {
        let pid = u16_at(payload, p, le).unwrap();
        let len = u16_at(payload, p + 2, le).unwrap() as usize;
        let v = p + 4;
        if pid == PID_SENTINEL || v + len > payload.len() {
            break;
        }
        if matches!(
            pid,
            PID_DEFAULT_UNICAST_LOCATOR
                | PID_METATRAFFIC_UNICAST_LOCATOR
                | PID_METATRAFFIC_MULTICAST_LOCATOR
                | PID_DEFAULT_MULTICAST_LOCATOR
        ) && len >= 24
        {
            let mut address = [0u8; 16];
            address.copy_from_slice(&payload[v + 8..v + 24]);
            out.push(Locator {
                pid,
                kind: u32_at(payload, v, le).unwrap() as i32,
                port: u32_at(payload, v + 4, le).unwrap(),
                address,
            });
        }
        p = v + len;
    }
    out
}

/// A veth pair with a non-loopback address, removed again on drop.
struct ExtraInterface;

impl ExtraInterface {
    fn add() -> Option<ExtraInterface> {
        let sh = |c: &str| {
            Command::new("sh")
                .args(["-c", c])
                .status()
                .map(|s| s.success())
        };
        let ok = sh(
            "ip link add agree_lt0 type veth peer name agree_lt1 2>/dev/null \
                     && ip addr add 192.0.2.1/32 dev agree_lt0 \
                     && ip link set agree_lt0 up && ip link set agree_lt1 up",
        )
        .unwrap_or(false);
        ok.then_some(ExtraInterface)
    }
}

impl Drop for ExtraInterface {
    fn drop(&mut self) {
        let _ = Command::new("ip")
            .args(["link", "del", "agree_lt0"])
            .status();
    }
}

#[test]
fn default_participant_advertises_only_loopback() {
    let domain = domain();
    // Only add an interface inside the private namespace; never on the host.
    let extra = if in_netns() {
        ExtraInterface::add()
    } else {
        None
    };
    if extra.is_none() {
        skip(
            "default_participant_advertises_only_loopback (non-loopback control)",
            "no private network namespace with veth support: checking loopback locators only",
        );
    }

    let base = 7400 + 250 * domain + 10;
    let sniffer = UdpSocket::bind((Ipv4Addr::LOCALHOST, base)).expect("bind SPDP port of pid 0");
    sniffer
        .set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();

    // The participant every node builds, with no discovery variables set.
    let config =
        DdsConfig::from_vars(|k| (k == "ROS_DOMAIN_ID").then(|| domain.to_string()), None).unwrap();
    let participant = config.participant_builder().build().expect("participant");
    assert_ne!(
        participant.participant_id(),
        0,
        "the sniffer holds participant id 0"
    );

    let mut locators = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(10);
    let mut buf = vec![0u8; 65536];
    while Instant::now() < deadline && locators.is_empty() {
        if let Ok((n, _)) = sniffer.recv_from(&mut buf) {
            locators = spdp_locators(&buf[..n]);
        }
    }
    drop(participant);

    assert!(
        !locators.is_empty(),
        "no SPDP announcement with locators received"
    );
    let unicast: Vec<&Locator> = locators
        .iter()
        .filter(|l| {
            matches!(
                l.pid,
                PID_DEFAULT_UNICAST_LOCATOR | PID_METATRAFFIC_UNICAST_LOCATOR
            )
        })
        .collect();
    assert!(
        unicast.iter().any(|l| l.pid == PID_DEFAULT_UNICAST_LOCATOR),
        "no default unicast locator in {locators:?}"
    );
    for l in &unicast {
        assert_eq!(
            l.ipv4(),
            Some(Ipv4Addr::LOCALHOST),
            "non-loopback unicast locator {l:?}"
        );
    }
    for l in locators.iter().filter(|l| !unicast.contains(l)) {
        let ip = l.ipv4().expect("IPv4 multicast locator");
        assert!(
            ip.is_multicast(),
            "multicast locator with a unicast address: {l:?}"
        );
    }
    eprintln!(
        "advertised: {:?}",
        locators
            .iter()
            .map(|l| (l.pid, l.ipv4(), l.port))
            .collect::<Vec<_>>()
    );
}

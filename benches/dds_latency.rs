//! JointState at 1 kHz between two node processes: latency (DDS source timestamp to receive)
//! p50/p99/max, loss, rate, and CPU seconds per process.
//!
//!   cargo build --release --workspace --bins
//!   scripts/netns-run cargo bench --bench dds_latency
//!
//! Uses the binaries of the profile the bench itself was built with (release under `cargo bench`).

use agree_system_tests::{spawn_exo_for_cycles, spawn_hz};
use std::time::Duration;

const DOMAIN: u16 = 41;

fn main() {
    let seconds: u64 = std::env::var("AGREE_BENCH_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(10);
    let count = seconds * 1000;
    let hz = spawn_hz(DOMAIN, "/joint_states", count, seconds + 60);
    let exo = spawn_exo_for_cycles(DOMAIN, count, &[]);
    let exo_out = exo.wait(Duration::from_secs(seconds + 60));
    let hz_out = hz.wait(Duration::from_secs(seconds + 70));
    exo_out.expect_success();
    hz_out.expect_success();
    let s = hz_out.json();
    let exo_cpu = exo_out
        .stderr
        .lines()
        .rev()
        .find_map(|l| {
            l.split("cpu ")
                .nth(1)?
                .split(' ')
                .next()?
                .parse::<f64>()
                .ok()
        })
        .unwrap_or(f64::NAN);
    let late = exo_out
        .stderr
        .lines()
        .rev()
        .find_map(|l| {
            l.split(" cycles (")
                .nth(1)?
                .split(' ')
                .next()?
                .parse::<u64>()
                .ok()
        })
        .unwrap_or(0);
    let dur = s["duration_s"].as_f64().unwrap_or(f64::NAN);
    println!("dds_latency: JointState 1 kHz, {seconds} s, reliable, 2 processes");
    println!(
        "  received {} of {count}, lost {}, rate {:.1} Hz, publisher late cycles {late}",
        s["received"],
        s["lost"],
        s["rate_hz"].as_f64().unwrap_or(f64::NAN)
    );
    println!(
        "  latency p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms",
        s["latency_p50_ms"].as_f64().unwrap_or(f64::NAN),
        s["latency_p99_ms"].as_f64().unwrap_or(f64::NAN),
        s["latency_max_ms"].as_f64().unwrap_or(f64::NAN)
    );
    if let Some(l) = exo_out
        .stderr
        .lines()
        .find(|l| l.contains("loop period over the run"))
    {
        println!(
            "  publisher control loop: {}",
            l.split("loop period over the run: ").nth(1).unwrap_or(l)
        );
    }
    let sub_cpu = s["cpu_s"].as_f64().unwrap_or(f64::NAN);
    println!(
        "  cpu: publisher (agree_exo_sim) {exo_cpu:.2} s = {:.1} % of a core, subscriber (agree_topic) {sub_cpu:.2} s = {:.1} %",
        100.0 * exo_cpu / dur,
        100.0 * sub_cpu / dur
    );
}

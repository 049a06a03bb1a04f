//! A secured Fast DDS reader on the secured device (issue 36, item 6): Debian's Fast DDS 2.9
//! with its DDS-Security plugins, set up from an SROS2 enclave as rmw_fastrtps sets it up
//! (tests/peers/fastdds_secured_reader.cpp, built here with g++ and Debian's libfastrtps-dev,
//! which `.ci/run` installs). One after another, 20 such readers join the running secured
//! simulator, the last 10 beside a busy loop on each core. Every reader that matches the
//! simulator's `/joint_states` must receive samples within 2 s of the match; three in four must
//! match within 1 s of starting (vendor/rustdds/AGREE_PATCHES.md, patch 14), and every one
//! within 10 s (patch 17). Each run prints when the
//! reader discovered and authenticated the simulator's participant, so an unmatched one shows
//! which step of the join did not happen. Skips with its reason without g++ or Fast DDS. Built
//! only with `--features security`.

use agree_security::Keystore;
use agree_system_tests::{
    domain, node_command, project_root, run, secured, session_keystore, Proc,
};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

const SOURCE: &str = "tests/peers/fastdds_secured_reader.cpp";

/// The peer's binary, built once per change of its source, or why it cannot be.
fn build_peer() -> Result<PathBuf, String> {
    if !Path::new("/usr/include/fastdds/dds/domain/DomainParticipant.hpp").exists() {
        return Err("no Fast DDS headers (Debian: apt install libfastrtps-dev)".into());
    }
    let source = project_root().join(SOURCE);
    let out_dir = project_root().join("target/peers");
    let binary = out_dir.join("fastdds_secured_reader");
    let modified = |p: &Path| std::fs::metadata(p).and_then(|m| m.modified()).ok();
    if modified(&binary).is_some() && modified(&binary) >= modified(&source) {
        return Ok(binary);
    }
    std::fs::create_dir_all(&out_dir).map_err(|e| format!("{}: {e}", out_dir.display()))?;
    // Built beside and renamed: a test process running it never sees half a binary.
    let partial = binary.with_extension(format!("partial{}", std::process::id()));
    let mut c = Command::new("g++");
    c.args(["-std=c++17", "-O1", "-o"])
        .arg(&partial)
        .arg(&source)
        .args(["-lfastrtps", "-lfastcdr"]);
    let out = c.output().map_err(|e| format!("g++ does not run: {e}"))?;
    if !out.status.success() {
        return Err(format!(
            "g++ failed on {SOURCE}: {}",
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    std::fs::rename(&partial, &binary).map_err(|e| format!("{}: {e}", binary.display()))?;
    Ok(binary)
}

#[test]
fn secured_fastdds_readers_get_the_devices_joint_states_within_2_s_of_matching() {
    let test = "secured_fastdds_readers_get_the_devices_joint_states_within_2_s_of_matching";
    let peer = match build_peer() {
        Ok(p) => p,
        Err(why) => return agree_system_tests::skip(test, &why),
    };
    let runs: usize = std::env::var("AGREE_FASTDDS_RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20);
    let _turn = agree_system_tests::timed_turn();
    let domain = domain();
    let tmp = agree_system_tests::scratch_dir("fastdds_security");
    let keystore = session_keystore(&tmp, domain);
    let reader_enclave = Keystore::open(&keystore)
        .expect("the keystore")
        .enclave_dir("/agree/operator")
        .expect("the operator's enclave");
    let mut sim = node_command("agree_exo_sim", domain);
    secured(&mut sim, &keystore, "/agree/exo_sim");
    // Secure discovery's warnings and errors: what an unmatched join shows of its handshake.
    agree_system_tests::log_secure_discovery(&mut sim, "warn");
    let sim = Proc::spawn_up("agree_exo_sim", sim);

    let mut results = Vec::new();
    // The unmatched runs: (run, start, end) on the wall clock, which the node's log stamps use.
    let mut windows = Vec::new();
    for i in 0..runs {
        // The second half beside a busy loop on every core.
        // Bounded beyond the join's own 30 s limit.
        let load = (i >= runs / 2).then(|| agree_system_tests::Hog::start(40));
        let mut c = Command::new(&peer);
        c.arg(&reader_enclave)
            .arg(domain.to_string())
            .arg("10")
            .env("ROS_DOMAIN_ID", domain.to_string());
        let started = wall_clock();
        let out = run(c, Duration::from_secs(30));
        let r = out.expect_success().json();
        drop(load);
        if r["matched_at"].as_f64().unwrap_or(-1.0) < 0.0 {
            windows.push((i + 1, started, wall_clock()));
            println!(
                "{test}: run {} not matched; its stderr:\n{}",
                i + 1,
                out.stderr
            );
        }
        results.push((i >= runs / 2, r));
    }
    let sim_said = sim.output_so_far();
    drop(sim);

    let mut failed = Vec::new();
    let mut prompt = 0;
    let mut unmatched = Vec::new();
    for (i, (loaded, r)) in results.iter().enumerate() {
        let matched = r["matched_at"].as_f64().unwrap_or(-1.0);
        let first = r["first_at"].as_f64().unwrap_or(-1.0);
        // The fault: a reader that matched and then received nothing.
        let ok = matched < 0.0 || (first >= 0.0 && first - matched <= 2.0);
        if (0.0..=1.0).contains(&matched) {
            prompt += 1;
        }
        if matched < 0.0 {
            unmatched.push(i + 1);
        }
        println!(
            "{test}: run {:2}{}: discovered {:.3} s, authenticated {:.3} s, matched \
             {matched:.3} s, first sample {first:.3} s, {} samples",
            i + 1,
            if *loaded { " (loaded)" } else { "" },
            r["discovered_at"].as_f64().unwrap_or(-1.0),
            r["authenticated_at"].as_f64().unwrap_or(-1.0),
            r["received"]
        );
        if !ok {
            failed.push(format!("run {}: {r}", i + 1));
        }
    }
    println!(
        "{test}: {} of {runs} secured Fast DDS readers matched and received within 2 s of \
         matching ({} of them beside a busy loop on every core); not matched within 10 s: runs \
         {unmatched:?}",
        runs - failed.len() - unmatched.len(),
        runs - runs / 2
    );
    println!("{test}: {prompt} of {runs} matched within 1 s of starting");
    for (run, from, to) in windows {
        // The handshake's side of it: what secure discovery warned of during that run.
        let said: Vec<&str> = sim_said
            .lines()
            .filter(|l| l.starts_with("[WARN]") || l.starts_with("[ERROR]"))
            .filter(|l| log_stamp(l).is_some_and(|t| (from..=to).contains(&t)))
            .collect();
        println!(
            "{test}: run {run}: the simulator's {} warnings and errors meanwhile, the first 20:\n{}",
            said.len(),
            said[..said.len().min(20)].join("\n")
        );
    }
    assert!(failed.is_empty(), "{}", failed.join("\n"));
    // rustdds patch 17: before it, one join in about 60-150 never matched (a DH secret with a
    // leading zero byte, one handshake in 256, hashed shifted by a byte).
    assert!(
        unmatched.is_empty(),
        "secured Fast DDS readers not matched within 10 s: runs {unmatched:?}"
    );
    // rustdds patch 14: without it 7 of 20 matched within 1 s and 1 not within 10 s (11 after
    // 3 to 4 s, their crypto tokens dropped); with it 37 of 40 here.
    assert!(
        prompt * 4 >= runs * 3,
        "only {prompt} of {runs} secured Fast DDS readers matched within 1 s of starting"
    );
}

fn wall_clock() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// The wall-clock stamp of a node's log line: `[LEVEL] [SECONDS.NANOS] [node]: ...`.
fn log_stamp(line: &str) -> Option<f64> {
    let rest = line.split_once("] [")?.1;
    rest.split_once(']')?.0.parse().ok()
}

#[test]
fn a_log_lines_stamp_is_read() {
    let line = "[ERROR] [1798136039.250000000] [agree_exo_sim]: Submessage decoding failed";
    assert_eq!(log_stamp(line), Some(1798136039.25));
    assert_eq!(log_stamp("no stamp"), None);
}

//! ROS command-line handling of a real node binary: bad input fails fast with a message naming
//! what was wrong; remaps and namespaces move topics on the DDS graph.

use agree_system_tests::{domain, node_command, run, spawn_hz, Proc};
use std::io::Write;
use std::time::Duration;

/// `agree_exo_sim` on `domain` with `args` fails before it opens DDS, naming each of `needles`.
fn exo_fails_with(domain: u16, args: &[&str], needles: &[&str]) {
    let mut c = node_command("agree_exo_sim", domain);
    c.args(args);
    let out = run(c, Duration::from_secs(20));
    assert!(
        !out.status.success() && !out.timed_out,
        "{args:?} succeeded: {out:?}"
    );
    for n in needles {
        assert!(
            out.stderr.contains(n),
            "{args:?}: stderr lacks {n:?}:\n{}",
            out.stderr
        );
    }
}

#[test]
fn unknown_parameter_is_named() {
    let domain = domain();
    exo_fails_with(
        domain,
        &["--ros-args", "-p", "rate_hzz:=10.0"],
        &["rate_hzz", "command line"],
    );
}

#[test]
fn ill_typed_and_out_of_range_parameters_are_named() {
    let domain = domain();
    exo_fails_with(
        domain,
        &["--ros-args", "-p", "rate_hz:=fast"],
        &["rate_hz", "invalid type"],
    );
    exo_fails_with(
        domain,
        &["--ros-args", "-p", "rate_hz:=0.0"],
        &["rate_hz", "command line", "outside its range 100..5000"],
    );
}

#[test]
fn missing_and_malformed_params_files_are_named() {
    let domain = domain();
    exo_fails_with(
        domain,
        &["--ros-args", "--params-file", "/nonexistent/exo.yaml"],
        &["/nonexistent/exo.yaml"],
    );
    let dir = agree_system_tests::scratch_dir("params");
    let bad = dir.join("bad.yaml");
    std::fs::File::create(&bad)
        .unwrap()
        .write_all(b"agree_exo_sim:\n  rate_hz: [1\n")
        .unwrap();
    exo_fails_with(
        domain,
        &["--ros-args", "--params-file", bad.to_str().unwrap()],
        &["bad.yaml"],
    );
    let typo = dir.join("typo.yaml");
    std::fs::write(
        &typo,
        "/**:\n  ros__parameters:\n    controller: {max_stifness: [1.0, 1.0, 1.0, 1.0]}\n",
    )
    .unwrap();
    exo_fails_with(
        domain,
        &["--ros-args", "--params-file", typo.to_str().unwrap()],
        &["controller.max_stifness", "typo.yaml"],
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_ros_arguments_and_environment_are_named() {
    let domain = domain();
    exo_fails_with(
        domain,
        &["--ros-args", "-r", "__ns:=left"],
        &["__ns", "absolute"],
    );
    exo_fails_with(domain, &["--ros-args", "--bogus"], &["--bogus"]);
    let mut c = node_command("agree_exo_sim", domain);
    c.env("ROS_DOMAIN_ID", "999");
    let out = run(c, Duration::from_secs(20));
    assert!(
        !out.status.success() && out.stderr.contains("ROS_DOMAIN_ID"),
        "{out:?}"
    );
}

#[test]
fn params_file_wildcard_and_node_keys_apply() {
    let domain = domain();
    let dir = agree_system_tests::scratch_dir("params");
    let f = dir.join("exo.yaml");
    std::fs::write(
        &f,
        "/**:\n  ros__parameters:\n    frame_id: from_wildcard\n\
         /left/exo_l:\n  ros__parameters:\n    frame_id: from_node_key\n",
    )
    .unwrap();
    // Remapped node name and namespace, and a topic remap, seen from another process.
    let hz = spawn_hz(domain, "/left/js", 200, 40);
    let mut exo = node_command("agree_exo_sim", domain);
    exo.args(["--ros-args", "--params-file", f.to_str().unwrap()]);
    exo.args([
        "-r",
        "__ns:=/left",
        "-r",
        "__node:=exo_l",
        "-r",
        "joint_states:=js",
    ]);
    exo.args(["-p", "max_cycles:=200", "-p", "wait_for_subscribers:=1"]);
    let exo = Proc::spawn("agree_exo_sim", exo);
    let exo_out = exo.wait(Duration::from_secs(40));
    let hz_out = hz.wait(Duration::from_secs(50));
    exo_out.expect_success();
    hz_out.expect_success();
    let s = hz_out.json();
    assert_eq!(s["received"], 200, "{s}");
    assert_eq!(s["topic"], "/left/js");
    assert_eq!(s["last"]["header"]["frame_id"], "from_node_key", "{s}");
    assert!(exo_out.stderr.contains("/left/exo_l"), "{}", exo_out.stderr);
    std::fs::remove_dir_all(&dir).ok();
}

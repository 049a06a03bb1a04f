//! The suite installed into an ament prefix (`scripts/install-ament`), as a lab's ROS 2 tools
//! find it: ROS 2's own ament_index_python resolves every package and executable, and
//! `agree_launch agree_session therapy_session.launch.yaml` runs the session from the prefix
//! alone (an empty working directory, no source tree, no build directory on PATH).

use agree_system_tests::{domain, project_root, target_dir, Proc};
use std::collections::BTreeMap;
use std::process::Command;
use std::time::Duration;

/// The packages the installer makes: every crate with an executable, and agree_msgs.
fn expected_packages() -> BTreeMap<String, Vec<String>> {
    let meta = Command::new("cargo")
        .args([
            "metadata",
            "--no-deps",
            "--format-version",
            "1",
            "--offline",
        ])
        .current_dir(project_root())
        .output()
        .unwrap();
    let meta: serde_json::Value = serde_json::from_slice(&meta.stdout).unwrap();
    let mut out = BTreeMap::new();
    for p in meta["packages"].as_array().unwrap() {
        let name = p["name"].as_str().unwrap();
        let bins: Vec<String> = p["targets"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|t| t["kind"].as_array().unwrap().iter().any(|k| k == "bin"))
            .map(|t| t["name"].as_str().unwrap().to_string())
            .collect();
        let built = bins.iter().all(|b| target_dir().join(b).is_file());
        if name.starts_with("agree_") && name != "agree_system_tests" && !bins.is_empty() && built {
            out.insert(name.to_string(), bins);
        }
    }
    out.insert("agree_msgs".into(), Vec::new());
    out
}

#[test]
fn an_installed_prefix_resolves_through_ament_and_runs_the_session_alone() {
    let test = "an_installed_prefix_resolves_through_ament_and_runs_the_session_alone";
    let py = match agree_system_tests::python_with("ament_index_python") {
        Ok(py) => py,
        Err(why) => return agree_system_tests::skip(test, &why),
    };
    let dir = agree_system_tests::scratch("ament");
    let prefix = dir.join("install");
    let out = Command::new(project_root().join("scripts/install-ament"))
        .arg(&prefix)
        .arg("--bin-dir")
        .arg(target_dir())
        .arg("--link")
        .output()
        .unwrap();
    assert!(out.status.success(), "{out:?}");
    println!("{test}: {}", String::from_utf8_lossy(&out.stdout).trim());

    // ROS 2's ament_index_python, as ros2 run and ros2 pkg read the index.
    let r = Command::new(&py)
        .arg(project_root().join("tests/python/ament_index_check.py"))
        .env("AMENT_PREFIX_PATH", &prefix)
        .output()
        .unwrap();
    assert!(r.status.success(), "{r:?}");
    let index: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    let expected = expected_packages();
    let found: Vec<&String> = index.as_object().unwrap().keys().collect();
    assert_eq!(found, expected.keys().collect::<Vec<_>>());
    for (pkg, bins) in &expected {
        let p = &index[pkg];
        assert_eq!(p["prefix"], prefix.display().to_string(), "{pkg}");
        assert_eq!(
            p["share"],
            prefix.join("share").join(pkg).display().to_string()
        );
        assert_eq!(p["xml"]["format"], "3", "{pkg}");
        assert_eq!(p["xml"]["name"], pkg.as_str());
        let build_type = if pkg == "agree_msgs" {
            "ament_cmake"
        } else {
            "ament_cargo"
        };
        assert_eq!(p["xml"]["build_type"], build_type, "{pkg}");
        assert_eq!(
            p["executables"],
            serde_json::json!(bins),
            "{pkg}: ros2 pkg executables"
        );
    }
    let session_share = prefix.join("share/agree_session");
    for f in [
        "launch/therapy_session.launch.yaml",
        "config/therapy_session.yaml",
        "config/patient_case_study.yaml",
        "config/therapy_session.policy.xml",
        "config/diagnostic_analyzers.yaml",
    ] {
        assert!(session_share.join(f).is_file(), "{f}");
    }

    // The session from the prefix alone: nothing of the source tree or the build directory.
    let run_dir = dir.join("clinic");
    std::fs::create_dir_all(&run_dir).unwrap();
    let launcher = prefix.join("lib/agree_launch/agree_launch");
    let alone = |c: &mut Command| {
        c.env_clear()
            .env("PATH", "/usr/bin:/bin")
            .env("HOME", &run_dir)
            .env("AMENT_PREFIX_PATH", &prefix)
            .env("ROS_DOMAIN_ID", domain().to_string())
            // A bring-up that times out prints the silent node's stacks (gdb is in /usr/bin).
            .env("AGREE_STACKS_ON_HANG", "1")
            .current_dir(&run_dir)
            .args(["agree_session", "therapy_session.launch.yaml"])
            .args(["scheduled_exercises:=0", "output:=session"]);
    };
    let mut print = Command::new(&launcher);
    alone(&mut print);
    let printed = print.arg("--print").output().unwrap();
    assert!(printed.status.success(), "{printed:?}");
    let printed = String::from_utf8_lossy(&printed.stdout).to_string();
    let programs: Vec<&str> = printed
        .lines()
        .map(|l| l.split(' ').next().unwrap())
        .collect();
    assert_eq!(programs.len(), 7, "{printed}");
    assert!(
        programs
            .iter()
            .all(|p| p.starts_with(&prefix.join("lib").display().to_string())),
        "{printed}"
    );
    assert!(
        printed.contains(&format!(
            "--params-file {}",
            session_share
                .join("launch/../config/therapy_session.yaml")
                .display()
        )),
        "{printed}"
    );
    let mut c = Command::new(&launcher);
    alone(&mut c);
    let run = Proc::spawn_watched("agree_launch (installed)", c).wait(Duration::from_secs(170));
    run.expect_success();
    assert!(
        run.stdout
            .contains("[therapy_session] therapy session completed"),
        "{}",
        run.stdout
    );
    assert!(run_dir.join("session/report/report.md").is_file());
    assert!(run_dir.join("session/bag/metadata.yaml").is_file());
}

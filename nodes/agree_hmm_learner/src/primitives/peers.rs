//! The ports against the libraries themselves (`tests/python/lbd_peers.py`, run with the
//! project's `.venv` from `.ci/run`): ProMP's and DMP's trajectories to 1e-6 deg, GMR's from
//! the same initial mixture and iteration count to 1e-3 deg. Without the libraries each test
//! prints why it skips.

use super::dmp::Dmp;
use super::gmr::{initial, samples};
use super::promp::ProMp;
use serde_json::{json, Value};
use std::io::Write;
use std::path::PathBuf;
use std::process::{Command, Stdio};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The library's answer, or why there is none.
fn ask(module: &str, request: &Value) -> Result<Value, String> {
    let py = std::env::var("AGREE_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|_| root().join(".venv/bin/python"));
    let probe = Command::new(&py)
        .args(["-c", &format!("import {module}")])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status();
    if !probe.map(|s| s.success()).unwrap_or(false) {
        return Err(format!(
            "{} has no `{module}`; `.ci/run` installs it (tests/python/requirements.txt)",
            py.display()
        ));
    }
    let mut child = Command::new(&py)
        .arg(root().join("tests/python/lbd_peers.py"))
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| e.to_string())?;
    child
        .stdin
        .take()
        .expect("piped")
        .write_all(request.to_string().as_bytes())
        .map_err(|e| e.to_string())?;
    let out = child.wait_with_output().map_err(|e| e.to_string())?;
    assert!(
        out.status.success(),
        "lbd_peers.py failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    Ok(serde_json::from_slice(&out.stdout).expect("the peer answers JSON"))
}

fn skip(test: &str, why: &str) {
    println!("SKIPPED {test}: {why}");
    eprintln!("SKIPPED {test}: {why}");
}

/// Five reaches of four joints, each a little different in amplitude, timing and shape, with
/// 0.3 deg of sensor noise (rad): without it the samples lie on a surface, and a mixture's
/// covariances are singular (EM then amplifies rounding; the libraries disagree among
/// themselves).
fn reps(n: usize) -> Vec<Vec<Vec<f64>>> {
    use rand::{Rng, SeedableRng};
    let mj = agree_model::spline::min_jerk;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let mut noise = move || 0.3f64.to_radians() * (rng.random::<f64>() - 0.5) * 12f64.sqrt();
    (0..5)
        .map(|r| {
            let r = r as f64;
            (0..4)
                .map(|j| {
                    let j = j as f64;
                    (0..n)
                        .map(|i| {
                            let s = i as f64 / (n - 1) as f64;
                            let amp = 0.4 + 0.2 * j + 0.03 * r;
                            let late = 0.03 * (r - 2.0);
                            amp * mj((s - late).clamp(0.0, 1.0))
                                + 0.05
                                    * (1.0 + 0.1 * r)
                                    * (std::f64::consts::PI * s).sin().powi(2)
                                    * (j - 1.5)
                                - 0.1 * j
                                + noise()
                        })
                        .collect()
                })
                .collect()
        })
        .collect()
}

fn rows(v: &Value) -> Vec<Vec<f64>> {
    v.as_array()
        .expect("rows")
        .iter()
        .map(|r| {
            r.as_array()
                .expect("row")
                .iter()
                .map(|x| x.as_f64().expect("number"))
                .collect()
        })
        .collect()
}

fn worst_deg(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .flat_map(|(x, y)| {
            assert_eq!(x.len(), y.len());
            x.iter().zip(y).map(|(p, q)| (p - q).abs().to_degrees())
        })
        .fold(0.0, f64::max)
}

#[test]
fn promp_matches_movement_primitives() {
    let reps = reps(150);
    let theirs = match ask(
        "movement_primitives",
        &json!({"method": "promp", "reps": reps, "weights": 30}),
    ) {
        Ok(v) => rows(&v["mean"]),
        Err(why) => return skip("promp_matches_movement_primitives", &why),
    };
    let fit = ProMp::imitate(&reps, 30);
    let (ours, _) = fit.mean_and_std(150);
    let d = worst_deg(&ours, &theirs);
    assert!(
        d < 1e-6,
        "ProMP mean differs by {d:e} deg after {} iterations",
        fit.iterations
    );
}

#[test]
fn dmp_matches_movement_primitives() {
    let reps = reps(200);
    let y = &reps[2];
    let dt = 0.01;
    let theirs = match ask(
        "movement_primitives",
        &json!({"method": "dmp", "y": y, "dt": dt, "weights": 30}),
    ) {
        Ok(v) => rows(&v["y"]),
        Err(why) => return skip("dmp_matches_movement_primitives", &why),
    };
    let ours = Dmp::imitate(y, dt, 30).open_loop();
    let d = worst_deg(&ours, &theirs);
    assert!(d < 1e-6, "DMP rollout differs by {d:e} deg");
}

#[test]
fn gmr_matches_gmr_from_the_same_start() {
    let reps = reps(100);
    let x = samples(&reps);
    let start = initial(&reps, 8);
    let mut fit = start.clone();
    let steps = fit.fit(&x, 100, 1e-4);
    let at: Vec<f64> = (0..60).map(|i| i as f64 / 59.0).collect();
    let request = json!({
        "method": "gmr",
        "x": x,
        "priors": start.priors,
        "means": start.means.iter().map(|m| m.as_slice().to_vec()).collect::<Vec<_>>(),
        "covariances": start.covariances.iter().map(|c| {
            (0..c.nrows()).map(|r| c.row(r).iter().copied().collect::<Vec<_>>()).collect::<Vec<_>>()
        }).collect::<Vec<_>>(),
        "iterations": steps,
        "at": at,
    });
    let theirs = match ask("gmr", &request) {
        Ok(v) => rows(&v["y"]),
        Err(why) => return skip("gmr_matches_gmr_from_the_same_start", &why),
    };
    let ours = fit.predict(&at);
    let d = worst_deg(&ours, &theirs);
    assert!(
        d < 1e-3,
        "GMR differs by {d:e} deg after {steps} EM iterations"
    );
    assert!(
        steps > 5,
        "EM stopped after {steps} iterations: the test would check little"
    );
}

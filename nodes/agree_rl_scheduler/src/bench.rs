//! `agree_rl_scheduler bench-profiles N`: training over random plausible profiles, timed.

use agree_model::ArmModel;
use agree_rl_scheduler::config::SchedulerParams;
use agree_rl_scheduler::plausible::{profile, train_and_plan, Outcome};
use anyhow::Context;
use std::io::Write;
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::Instant;

pub fn run(
    p: &SchedulerParams,
    model: &ArmModel,
    series: std::ops::Range<u64>,
    seed: u64,
    jobs: Option<usize>,
    csv: Option<&Path>,
) -> anyhow::Result<()> {
    let jobs = jobs
        .or_else(|| std::thread::available_parallelism().ok().map(|n| n.get()))
        .unwrap_or(1)
        .max(1);
    let start = Instant::now();
    let count = series.end - series.start;
    let next = AtomicU64::new(series.start);
    let results: Mutex<Vec<(u64, Outcome, f64)>> = Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..jobs {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= series.end {
                    break;
                }
                let t0 = Instant::now();
                let o = train_and_plan(p, model, &profile(model, seed, i));
                for m in &o.misses {
                    eprintln!("{i:>5}   {m}");
                }
                let secs = t0.elapsed().as_secs_f64();
                eprintln!("{i:>5} {o}, {secs:.1} s");
                results.lock().expect("not poisoned").push((i, o, secs));
            });
        }
    });
    let mut results = results.into_inner().expect("not poisoned");
    results.sort_by_key(|r| r.0);
    if let Some(path) = csv {
        write_csv(path, &results).with_context(|| path.display().to_string())?;
    }
    let complete = results.iter().filter(|r| r.1.complete()).count();
    let mut secs: Vec<f64> = results.iter().map(|r| r.2).collect();
    secs.sort_by(f64::total_cmp);
    let median = secs.get(secs.len() / 2).copied().unwrap_or(0.0);
    let max = secs.last().copied().unwrap_or(0.0);
    let retrained = results.iter().filter(|r| r.1.attempts.len() > 1).count();
    let unreachable: usize = results.iter().map(|r| r.1.unreachable.len()).sum();
    let targets: usize = results.iter().map(|r| r.1.targets).sum();
    println!(
        "{count} profiles (seed {seed}, {jobs} at once, {:.0} s wall): {complete} plan every \
         reachable target ({:.1} %); {retrained} needed more than one training; {unreachable} \
         of {targets} targets unreachable; training and planning per profile: median {median:.1} \
         s, max {max:.1} s",
        start.elapsed().as_secs_f64(),
        100.0 * complete as f64 / count.max(1) as f64,
    );
    for (i, o, _) in results.iter().filter(|r| !r.1.complete()) {
        println!(
            "profile {i} ({}, V_m {:.2}): {} of {} reachable planned after {} training(s): {}",
            o.patient_id,
            o.max_hand_speed,
            o.planned,
            o.reachable,
            o.attempts.len(),
            o.misses.join("; ")
        );
    }
    Ok(())
}

fn write_csv(path: &Path, results: &[(u64, Outcome, f64)]) -> std::io::Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(
        f,
        "index,patient_id,max_hand_speed,targets,reachable,planned,trainings,episodes,seconds"
    )?;
    for (i, o, secs) in results {
        writeln!(
            f,
            "{i},{},{:.4},{},{},{},{},{},{secs:.3}",
            o.patient_id,
            o.max_hand_speed,
            o.targets,
            o.reachable,
            o.planned,
            o.attempts.len(),
            o.episodes()
        )?;
    }
    f.flush()
}

//! `agree_hmm_learner benchmark --input DIR --out DIR`: every CSV set under DIR (HuG-MP layout:
//! DIR/<subject>/<set>.csv) learned by every method, then the files of [`benchmark`].

use agree_hmm_learner::benchmark::{
    column, compare, median, sets_csv, summary_markdown, Scores, SetResult,
};
use agree_hmm_learner::learn::Details;
use agree_hmm_learner::plot::box_plot;
use agree_hmm_learner::run::run;
use agree_hmm_learner::{Demos, LearnParams, Method};
use agree_model::ArmModel;
use anyhow::{bail, Context};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;
use std::path::{Path, PathBuf};

/// The CSV files under `dir` (any depth), sorted, each with its subject (the first directory
/// below `dir`, or "-" for a file directly in it) and set name (the file stem).
fn find_sets(dir: &Path) -> anyhow::Result<Vec<(String, String, PathBuf)>> {
    let mut stack = vec![dir.to_path_buf()];
    let mut out = Vec::new();
    while let Some(d) = stack.pop() {
        let entries = std::fs::read_dir(&d).with_context(|| format!("--input {}", d.display()))?;
        for e in entries {
            let path = e
                .with_context(|| format!("--input {}", d.display()))?
                .path();
            if path.is_dir() {
                stack.push(path);
            } else if path
                .extension()
                .is_some_and(|x| x.eq_ignore_ascii_case("csv"))
            {
                let rel = path.strip_prefix(dir).unwrap_or(&path);
                let subject = match rel.components().count() {
                    1 => "-".to_string(),
                    _ => rel
                        .components()
                        .next()
                        .map_or("-".into(), |c| c.as_os_str().to_string_lossy().to_string()),
                };
                let set = path
                    .file_stem()
                    .map_or("?".into(), |s| s.to_string_lossy().to_string());
                out.push((subject, set, path));
            }
        }
    }
    out.sort();
    if out.is_empty() {
        bail!(
            "--input {}: no .csv demonstration sets below it",
            dir.display()
        );
    }
    Ok(out)
}

fn run_set(
    subject: &str,
    set: &str,
    path: &Path,
    demos: usize,
    p: &LearnParams,
    model: &ArmModel,
) -> SetResult {
    let failed = |e: String, n: usize| SetResult {
        subject: subject.into(),
        set: set.into(),
        demonstrations: n,
        excluded: vec![],
        outvoted: vec![],
        scores: Method::ALL.iter().map(|_| Err(e.clone())).collect(),
    };
    let mut data = match agree_data::read_csv(path) {
        Ok(d) => d,
        Err(e) => return failed(e.to_string(), 0),
    };
    if demos > 0 {
        data.repetitions.truncate(demos);
    }
    let n = data.repetitions.len();
    let d = match Demos::from_demoset(&data) {
        Ok(d) => d,
        Err(e) => return failed(format!("{}: {e}", path.display()), n),
    };
    let outcomes: Vec<_> = Method::ALL
        .iter()
        .map(|m| run(&d, *m, p, Some(model), &mut |_| {}))
        .collect();
    let excluded = outcomes
        .iter()
        .find_map(|o| o.as_ref().ok())
        .map_or(vec![], |o| {
            o.excluded
                .iter()
                .map(|e| format!("demonstration {}: {}", e.demo, e.reason))
                .collect()
        });
    let outvoted = outcomes
        .iter()
        .flatten()
        .find(|o| matches!(o.learned.details, Details::Hmm(_)))
        .map(agree_hmm_learner::report::outvoted)
        .unwrap_or_default();
    SetResult {
        subject: subject.into(),
        set: set.into(),
        demonstrations: n,
        excluded,
        outvoted,
        scores: outcomes
            .into_iter()
            .map(|o| o.map(|o| Scores::of(&o)).map_err(|e| e.to_string()))
            .collect(),
    }
}

/// File, value axis, the score, log scale.
type BoxPlotSpec = (&'static str, &'static str, fn(&Scores) -> f64, bool);

pub fn benchmark(
    input: &Path,
    out: &Path,
    demos: usize,
    p: &LearnParams,
    model: &ArmModel,
) -> anyhow::Result<()> {
    let sets = find_sets(input)?;
    std::fs::create_dir_all(out).with_context(|| format!("--out {}", out.display()))?;
    let bar = ProgressBar::new(sets.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("{elapsed:>4} [{bar:30}] {pos}/{len} sets {msg}")
            .expect("valid template"),
    );
    let mut results = Vec::new();
    for (subject, set, path) in &sets {
        bar.set_message(format!("{subject}/{set}"));
        results.push(run_set(subject, set, path, demos, p, model));
        bar.inc(1);
    }
    bar.finish_and_clear();
    let write = |name: &str, text: &str| {
        let path = out.join(name);
        std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))
    };
    write("sets.csv", &sets_csv(&results))?;
    let title = format!(
        "{} sets under {}, the first {} repetitions of each",
        results.len(),
        input.display(),
        if demos > 0 {
            demos.to_string()
        } else {
            "all".into()
        }
    );
    let md = summary_markdown(&title, &results);
    write("summary.md", &md)?;
    let comparisons: Vec<_> = agree_hmm_learner::benchmark::others()
        .map(|m| compare(&results, m))
        .collect();
    let all: Vec<&SetResult> = results.iter().collect();
    let medians = |f: fn(&Scores) -> f64| {
        Method::ALL
            .iter()
            .map(|m| {
                (
                    m.name().to_string(),
                    json!(median(column(&results, *m, f).into_iter())),
                )
            })
            .collect::<serde_json::Map<_, _>>()
    };
    let summary = json!({
        "input": input.display().to_string(),
        "sets": results.len(),
        "demonstrations_per_set": demos,
        "goals": agree_hmm_learner::benchmark::goals(&all),
        "hmm_against": comparisons,
        "median_njs": medians(|x| x.njs),
        "median_sparc": medians(|x| x.sparc),
        "median_fidelity_rms_deg": medians(|x| x.fidelity_rms_deg),
        "median_timing_free_fidelity_deg": medians(|x| x.timing_free_fidelity_deg),
        "median_posture_error_deg": medians(|x| x.posture_error_deg),
        "median_duration_ratio": medians(|x| x.duration_ratio),
        "median_hand_end_error_cm": medians(|x| x.hand_end_error_cm),
        "params": p,
    });
    write("summary.json", &serde_json::to_string_pretty(&summary)?)?;
    let plots: [BoxPlotSpec; 7] = [
        (
            "box_njs.svg",
            "NJS (log scale; lower is smoother)",
            |x| x.njs,
            true,
        ),
        (
            "box_sparc.svg",
            "SPARC (closer to 0 is smoother)",
            |x| x.sparc,
            false,
        ),
        (
            "box_fidelity.svg",
            "fidelity: RMS distance from the demonstrations' median, deg",
            |x| x.fidelity_rms_deg,
            false,
        ),
        (
            "box_timing_free_fidelity.svg",
            "timing-free fidelity: RMS after time warping to each repetition used, median, deg",
            |x| x.timing_free_fidelity_deg,
            false,
        ),
        (
            "box_posture_error.svg",
            "largest start or end posture error against the median, deg",
            |x| x.posture_error_deg,
            false,
        ),
        (
            "box_duration.svg",
            "duration / the median duration of the repetitions used",
            |x| x.duration_ratio,
            false,
        ),
        (
            "box_hand_end_error.svg",
            "hand end-point error, cm",
            |x| x.hand_end_error_cm,
            false,
        ),
    ];
    for (file, value, f, log) in plots {
        let series: Vec<(&str, Vec<f64>)> = Method::ALL
            .iter()
            .map(|m| (m.name(), column(&results, *m, f)))
            .collect();
        box_plot(&out.join(file), &title, value, &series, log).map_err(anyhow::Error::msg)?;
    }
    print!("{md}");
    println!("\nwrote {}", out.display());
    Ok(())
}

//! The real-data comparison of the issue: every HuG-MP set (subject x motion) learned by hmm, tep
//! and poly from its first N repetitions, and how often hmm beats each baseline.
//!
//! cargo run --release -p agree_hmm_learner --example hugmp_table -- ../shared/data/hugmp [N]

use agree_hmm_learner::config::{LearnerNodeParams, NODE_INFO};
use agree_hmm_learner::run::{run, Outcome};
use agree_hmm_learner::{Demos, Method};
use agree_runtime::NodeConfig;
use std::path::PathBuf;

#[derive(Default)]
struct Tally {
    sets: usize,
    njs_wins: [usize; 2],
    sparc_wins: [usize; 2],
    hand_sparc_wins: [usize; 2],
    /// Per method: hand end-point errors (m), NJS, SPARC.
    hand_err: [Vec<f64>; 3],
    njs: [Vec<f64>; 3],
    sparc: [Vec<f64>; 3],
    time_ms: [Vec<f64>; 3],
}

fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        f64::NAN
    } else {
        v[v.len() / 2]
    }
}

fn quantile(v: &[f64], q: f64) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        f64::NAN
    } else {
        v[((v.len() - 1) as f64 * q).round() as usize]
    }
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let root = PathBuf::from(args.get(1).map_or("../shared/data/hugmp", |s| s.as_str()));
    let n_demos: usize = args.get(2).map_or(Ok(5), |s| s.parse())?;
    let config = NodeConfig::<LearnerNodeParams>::from_args(&NODE_INFO, ["hugmp_table"])?;
    let p = &config.params.learner;
    let model = config.params.arm_model();
    let mut files: Vec<PathBuf> = std::fs::read_dir(&root)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
        .flat_map(|d| std::fs::read_dir(d).into_iter().flatten())
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "csv"))
        .collect();
    files.sort();
    let mut per_subject: std::collections::BTreeMap<String, Tally> = Default::default();
    let mut all = Tally::default();
    let mut failures = Vec::new();
    let mut outliers = Vec::new();
    for f in &files {
        let subject = f
            .parent()
            .and_then(|d| d.file_name())
            .map_or("?".into(), |s| s.to_string_lossy().to_string());
        let mut set = agree_data::read_csv(f)?;
        set.repetitions.truncate(n_demos);
        let demos = Demos::from_demoset(&set)?;
        let outcomes: Result<Vec<Outcome>, _> = Method::ALL
            .iter()
            .map(|m| run(&demos, *m, p, Some(&model), &mut |_| {}))
            .collect();
        let o = match outcomes {
            Ok(o) => o,
            Err(e) => {
                failures.push(format!("{}: {e}", f.display()));
                continue;
            }
        };
        if let Some(e) = o[0].metrics.hand_end_point_error.filter(|e| *e > 0.08) {
            outliers.push(format!(
                "{}: hmm hand end-point error {:.1} cm (tep {:.1} cm)",
                f.display(),
                e * 100.0,
                o[1].metrics.hand_end_point_error.unwrap_or(f64::NAN) * 100.0
            ));
        }
        for t in [&mut all, per_subject.entry(subject).or_default()] {
            t.sets += 1;
            let njs: Vec<f64> = o
                .iter()
                .map(|x| x.metrics.mean_njs().unwrap_or(f64::NAN))
                .collect();
            let sparc: Vec<f64> = o
                .iter()
                .map(|x| x.metrics.mean_sparc().unwrap_or(f64::NAN))
                .collect();
            let hs: Vec<f64> = o
                .iter()
                .map(|x| x.metrics.hand_sparc.unwrap_or(f64::NAN))
                .collect();
            for b in 0..2 {
                t.njs_wins[b] += (njs[0] < njs[b + 1]) as usize;
                t.sparc_wins[b] += (sparc[0] > sparc[b + 1]) as usize;
                t.hand_sparc_wins[b] += (hs[0] > hs[b + 1]) as usize;
            }
            for m in 0..3 {
                t.hand_err[m].push(o[m].metrics.hand_end_point_error.unwrap_or(f64::NAN));
                t.njs[m].push(njs[m]);
                t.sparc[m].push(sparc[m]);
                t.time_ms[m].push(o[m].computation_time_s * 1e3);
            }
        }
    }
    println!(
        "HuG-MP, {} sets, first {n_demos} repetitions each (hmm vs tep / hmm vs poly: sets where hmm is better)\n",
        all.sets
    );
    println!("| subject | sets | NJS hmm<tep | NJS hmm<poly | SPARC hmm>tep | SPARC hmm>poly | hand SPARC hmm>tep | hand SPARC hmm>poly | median NJS hmm/tep/poly | median SPARC hmm/tep/poly | median hand end error cm hmm/tep/poly |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    let row = |name: &str, t: &Tally| {
        println!(
            "| {name} | {} | {} | {} | {} | {} | {} | {} | {:.0} / {:.0} / {:.0} | {:.2} / {:.2} / {:.2} | {:.1} / {:.1} / {:.1} |",
            t.sets,
            t.njs_wins[0],
            t.njs_wins[1],
            t.sparc_wins[0],
            t.sparc_wins[1],
            t.hand_sparc_wins[0],
            t.hand_sparc_wins[1],
            median(&t.njs[0]),
            median(&t.njs[1]),
            median(&t.njs[2]),
            median(&t.sparc[0]),
            median(&t.sparc[1]),
            median(&t.sparc[2]),
            median(&t.hand_err[0]) * 100.0,
            median(&t.hand_err[1]) * 100.0,
            median(&t.hand_err[2]) * 100.0,
        )
    };
    for (s, t) in &per_subject {
        row(s, t);
    }
    row("all", &all);
    println!();
    for (m, name) in ["hmm", "tep", "poly"].iter().enumerate() {
        println!(
            "{name}: hand end-point error median {:.1} cm, 90th percentile {:.1} cm, max {:.1} cm; learning time median {:.1} ms, max {:.1} ms",
            median(&all.hand_err[m]) * 100.0,
            quantile(&all.hand_err[m], 0.9) * 100.0,
            quantile(&all.hand_err[m], 1.0) * 100.0,
            median(&all.time_ms[m]),
            quantile(&all.time_ms[m], 1.0),
        );
    }
    for (m, name) in ["hmm", "tep", "poly"].iter().enumerate() {
        println!(
            "{name}: NJS interquartile range {:.0}..{:.0}, SPARC {:.2}..{:.2}",
            quantile(&all.njs[m], 0.25),
            quantile(&all.njs[m], 0.75),
            quantile(&all.sparc[m], 0.25),
            quantile(&all.sparc[m], 0.75),
        );
    }
    if !outliers.is_empty() {
        println!(
            "\nhmm hand end-point error above 8 cm ({}):",
            outliers.len()
        );
        for o in outliers {
            println!("- {o}");
        }
    }
    if !failures.is_empty() {
        println!("\nnot learned ({}):", failures.len());
        for f in failures {
            println!("- {f}");
        }
    }
    Ok(())
}

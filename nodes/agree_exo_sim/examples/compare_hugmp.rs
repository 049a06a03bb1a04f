//! Compare the virtual therapist's demonstrations with the real ones of HuG-MP.
//!
//!   cargo run --release -p agree_exo_sim --example compare_hugmp [-- HUGMP_DIR]
//!
//! HUGMP_DIR defaults to ../shared/data/hugmp. Both sides at 100 Hz with the same 5-sample
//! smoothing. A simulated repetition is one out-and-back movement (rest -> via -> rest), a HuG-MP
//! motion file one way (e.g. knee -> mouth), so durations and sub-movement counts of a simulated
//! repetition correspond to two HuG-MP motions.

use agree_data::stats::{mean_std, rep_stats, RepStats};
use agree_exo_sim::config::{ExoSimParams, NODE_INFO};
use std::path::PathBuf;

fn summarize(label: &str, stats: &[RepStats]) {
    let dur: Vec<f64> = stats.iter().map(|s| s.duration).collect();
    let sub: Vec<f64> = stats.iter().map(|s| s.submovements as f64).collect();
    let onset: Vec<f64> = stats
        .iter()
        .filter_map(|s| s.elbow_minus_shoulder_onset)
        .collect();
    let (d, dsd) = mean_std(&dur);
    let peaks: Vec<String> = (0..4)
        .map(|j| {
            format!(
                "{:.0}",
                mean_std(
                    &stats
                        .iter()
                        .map(|s| s.peak_speed[j].to_degrees())
                        .collect::<Vec<_>>()
                )
                .0
            )
        })
        .collect();
    println!(
        "| {label} | {} | {d:.2} ± {dsd:.2} (CV {:.2}) | {} | {:.2} | {:+.3} ± {:.3} |",
        stats.len(),
        dsd / d,
        peaks.join(" / "),
        mean_std(&sub).0,
        mean_std(&onset).0,
        mean_std(&onset).1
    );
}

fn main() -> anyhow::Result<()> {
    let dir = PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "../shared/data/hugmp".into()),
    );
    let p = NODE_INFO.resolve::<ExoSimParams>(["agree_exo_sim"])?.params;
    println!("| demonstrations | reps | duration s | peak speed deg/s (abd / flex / rot / elbow) | sub-movements | elbow - shoulder onset s |");
    println!("|---|---|---|---|---|---|");
    let groups: [(&str, &[u32]); 4] = [
        ("reach_table", &[1, 4, 7, 10, 13, 16]),
        ("reach_bottle", &[19, 21, 23, 25]),
        ("hand_to_mouth", &[27, 28]),
        ("leg_to_shoulder", &[29, 30]),
    ];
    for (exercise, motions) in groups {
        let sim =
            agree_exo_sim::headless::simulate(&p, exercise, 20, 10).map_err(anyhow::Error::msg)?;
        let s: Vec<RepStats> = sim
            .set
            .repetitions
            .iter()
            .map(|r| rep_stats(r, 5))
            .collect();
        summarize(&format!("sim {exercise}"), &s);
        let mut real = Vec::new();
        for subject in 1..=7 {
            for m in motions {
                let f = dir.join(format!("S{subject:02}/motion{m:02}.csv"));
                if let Ok(set) = agree_data::read_csv(&f) {
                    real.extend(set.repetitions.iter().map(|r| rep_stats(r, 5)));
                }
            }
        }
        if real.is_empty() {
            println!(
                "| HuG-MP motions {motions:?} | not found under {} | | | | |",
                dir.display()
            );
        } else {
            summarize(&format!("HuG-MP motions {motions:?}"), &real);
        }
    }
    let sim =
        agree_exo_sim::headless::simulate(&p, "circle", 20, 10).map_err(anyhow::Error::msg)?;
    summarize(
        "sim circle (no HuG-MP counterpart)",
        &sim.set
            .repetitions
            .iter()
            .map(|r| rep_stats(r, 5))
            .collect::<Vec<_>>(),
    );
    Ok(())
}

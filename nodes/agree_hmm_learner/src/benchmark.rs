//! The method comparison over many demonstration sets (`agree_hmm_learner benchmark`): every set
//! learned by every method, one row per set, a per-subject table, and paired Wilcoxon
//! signed-rank tests of hmm against tep. Pure: the command reads the sets and writes the files.

use crate::evaluate::median_of;
use crate::learn::Method;
use crate::run::Outcome;
use crate::wilcoxon::{signed_rank, Wilcoxon};
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// The scores of one method on one set.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Scores {
    /// Mean over the joints.
    pub njs: f64,
    pub sparc: f64,
    pub fidelity_rms_deg: f64,
    pub fidelity_max_deg: f64,
    pub hand_end_error_cm: f64,
    pub time_ms: f64,
    /// Against the repetitions the method used, then against every usable one.
    pub timing_free_fidelity_deg: f64,
    pub timing_free_fidelity_all_deg: f64,
    /// The largest start or end posture error over the joints, deg.
    pub posture_error_deg: f64,
    pub posture_error_all_deg: f64,
    pub duration_ratio: f64,
    pub duration_ratio_all: f64,
    pub outvoted: usize,
}

impl Scores {
    pub fn of(o: &Outcome) -> Scores {
        let m = &o.metrics;
        Scores {
            njs: m.mean_njs().unwrap_or(f64::NAN),
            sparc: m.mean_sparc().unwrap_or(f64::NAN),
            fidelity_rms_deg: m.fidelity_rms_deg,
            fidelity_max_deg: m.fidelity_max_deg,
            hand_end_error_cm: m.hand_end_point_error.map_or(f64::NAN, |e| e * 100.0),
            time_ms: o.computation_time_s * 1e3,
            timing_free_fidelity_deg: m.used.timing_free_fidelity_deg,
            timing_free_fidelity_all_deg: m.all.timing_free_fidelity_deg,
            posture_error_deg: m.used.worst_posture_deg(),
            posture_error_all_deg: m.all.worst_posture_deg(),
            duration_ratio: m.used.duration_ratio,
            duration_ratio_all: m.all.duration_ratio,
            outvoted: m.all.repetitions - m.used.repetitions,
        }
    }
}

/// One set: where it came from and, per method in [`Method::ALL`] order, its scores (or why the
/// method failed on it).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SetResult {
    pub subject: String,
    pub set: String,
    pub demonstrations: usize,
    /// "demonstration N: reason" for each repetition left out.
    pub excluded: Vec<String>,
    pub scores: Vec<Result<Scores, String>>,
}

impl SetResult {
    fn get(&self, m: Method) -> Option<&Scores> {
        let i = Method::ALL.iter().position(|x| *x == m)?;
        self.scores.get(i)?.as_ref().ok()
    }

    /// (hmm, tep) when both learned.
    fn pair(&self) -> Option<(&Scores, &Scores)> {
        Some((self.get(Method::Hmm)?, self.get(Method::Tep)?))
    }
}

/// How hmm compares with tep over the sets both learned.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    pub sets: usize,
    pub njs_lower: usize,
    pub sparc_higher: usize,
    /// Fidelity RMS at most tep's.
    pub at_least_as_faithful: usize,
    pub njs: Option<Wilcoxon>,
    pub sparc: Option<Wilcoxon>,
    pub fidelity: Option<Wilcoxon>,
}

pub fn compare<'a>(results: impl IntoIterator<Item = &'a SetResult>) -> Comparison {
    let pairs: Vec<(&Scores, &Scores)> = results.into_iter().filter_map(|r| r.pair()).collect();
    let test = |f: fn(&Scores) -> f64| {
        let (h, t): (Vec<f64>, Vec<f64>) = pairs.iter().map(|(h, t)| (f(h), f(t))).unzip();
        signed_rank(&h, &t).ok()
    };
    Comparison {
        sets: pairs.len(),
        njs_lower: pairs.iter().filter(|(h, t)| h.njs < t.njs).count(),
        sparc_higher: pairs.iter().filter(|(h, t)| h.sparc > t.sparc).count(),
        at_least_as_faithful: pairs
            .iter()
            .filter(|(h, t)| h.fidelity_rms_deg <= t.fidelity_rms_deg)
            .count(),
        njs: test(|s| s.njs),
        sparc: test(|s| s.sparc),
        fidelity: test(|s| s.fidelity_rms_deg),
    }
}

/// The median of the finite values (NaN when there are none).
pub fn median(values: impl Iterator<Item = f64>) -> f64 {
    let mut v: Vec<f64> = values.filter(|x| x.is_finite()).collect();
    median_of(&mut v)
}

/// The values of one score for one method over the sets it learned.
pub fn column(results: &[SetResult], m: Method, f: fn(&Scores) -> f64) -> Vec<f64> {
    results.iter().filter_map(|r| r.get(m).map(f)).collect()
}

/// `sets.csv`: one row per set, every method's scores.
pub fn sets_csv(results: &[SetResult]) -> String {
    let mut s = String::from("subject,set,demonstrations,excluded");
    for m in Method::ALL {
        let n = m.name();
        let _ = write!(
            s,
            ",{n}_njs,{n}_sparc,{n}_fidelity_rms_deg,{n}_fidelity_max_deg,{n}_hand_end_error_cm,{n}_time_ms,\
             {n}_dtw_fidelity_deg,{n}_dtw_fidelity_all_deg,{n}_posture_error_deg,{n}_posture_error_all_deg,\
             {n}_duration_ratio,{n}_duration_ratio_all,{n}_outvoted,{n}_error"
        );
    }
    s.push('\n');
    for r in results {
        let _ = write!(
            s,
            "{},{},{},{}",
            r.subject,
            r.set,
            r.demonstrations,
            r.excluded.len()
        );
        for score in &r.scores {
            match score {
                Ok(x) => {
                    let _ = write!(
                        s,
                        ",{:.3},{:.4},{:.3},{:.3},{:.3},{:.2},{:.3},{:.3},{:.3},{:.3},{:.4},{:.4},{},",
                        x.njs,
                        x.sparc,
                        x.fidelity_rms_deg,
                        x.fidelity_max_deg,
                        x.hand_end_error_cm,
                        x.time_ms,
                        x.timing_free_fidelity_deg,
                        x.timing_free_fidelity_all_deg,
                        x.posture_error_deg,
                        x.posture_error_all_deg,
                        x.duration_ratio,
                        x.duration_ratio_all,
                        x.outvoted
                    );
                }
                // The message quoted, its quotes doubled (RFC 4180).
                Err(e) => {
                    let _ = write!(s, ",,,,,,,,,,,,,,\"{}\"", e.replace('"', "\"\""));
                }
            }
        }
        s.push('\n');
    }
    s
}

fn wilcoxon_cell(w: &Option<Wilcoxon>) -> String {
    w.as_ref().map_or("n/a".into(), |w| {
        format!("W = {}, p = {:.2e} (n = {})", w.statistic, w.p_value, w.n)
    })
}

fn pct(k: usize, n: usize) -> String {
    if n == 0 {
        "n/a".into()
    } else {
        format!("{k}/{n} ({:.0} %)", 100.0 * k as f64 / n as f64)
    }
}

/// `summary.md`: the per-subject table, the tests, the medians per method, what failed.
pub fn summary_markdown(title: &str, results: &[SetResult]) -> String {
    let mut s = format!("# {title}\n\n");
    let mut subjects: BTreeMap<&str, Vec<&SetResult>> = BTreeMap::new();
    for r in results {
        subjects.entry(&r.subject).or_default().push(r);
    }
    s.push_str(
        "hmm against tep on the sets both learned: NJS lower (smoother), SPARC higher \
         (smoother), fidelity RMS at most tep's (as close to the demonstrations' per-sample \
         median); medians hmm / tep / poly.\n\n",
    );
    s.push_str("| subject | sets | NJS hmm < tep | SPARC hmm > tep | fidelity hmm <= tep | median NJS | median SPARC | median fidelity RMS deg | median hand end error cm |\n|---|---|---|---|---|---|---|---|---|\n");
    let mut row = |name: &str, rs: &[&SetResult]| {
        let c = compare(rs.iter().copied());
        let med = |f: fn(&Scores) -> f64, p: usize| {
            Method::ALL
                .iter()
                .map(|m| format!("{:.p$}", median(rs.iter().filter_map(|r| r.get(*m).map(f)))))
                .collect::<Vec<_>>()
                .join(" / ")
        };
        let _ = writeln!(
            s,
            "| {name} | {} | {} | {} | {} | {} | {} | {} | {} |",
            rs.len(),
            pct(c.njs_lower, c.sets),
            pct(c.sparc_higher, c.sets),
            pct(c.at_least_as_faithful, c.sets),
            med(|x| x.njs, 0),
            med(|x| x.sparc, 2),
            med(|x| x.fidelity_rms_deg, 2),
            med(|x| x.hand_end_error_cm, 2),
        );
    };
    for (name, rs) in &subjects {
        row(name, rs);
    }
    let all: Vec<&SetResult> = results.iter().collect();
    row("all", &all);
    let c = compare(results);
    let _ = write!(
        s,
        "\nPaired Wilcoxon signed-rank tests, hmm against tep, two-sided:\n\n\
         | score | hmm better | test |\n|---|---|---|\n\
         | NJS | {} | {} |\n| SPARC | {} | {} |\n| fidelity RMS | {} | {} |\n",
        pct(c.njs_lower, c.sets),
        wilcoxon_cell(&c.njs),
        pct(c.sparc_higher, c.sets),
        wilcoxon_cell(&c.sparc),
        pct(c.at_least_as_faithful, c.sets),
        wilcoxon_cell(&c.fidelity),
    );
    s.push_str(
        "\nLearning time (the whole run: screening, preparation, learning) per method, ms: ",
    );
    let times: Vec<String> = Method::ALL
        .iter()
        .map(|m| {
            let v = column(results, *m, |x| x.time_ms);
            let max = v.iter().copied().fold(f64::NAN, f64::max);
            format!(
                "{} median {:.1}, max {:.1}",
                m.name(),
                median(v.into_iter()),
                max
            )
        })
        .collect();
    s.push_str(&times.join("; "));
    s.push_str(".\n");
    let excluded: Vec<String> = results
        .iter()
        .flat_map(|r| {
            r.excluded
                .iter()
                .map(move |e| format!("- {}/{}: {e}", r.subject, r.set))
        })
        .collect();
    if !excluded.is_empty() {
        let _ = write!(
            s,
            "\nDemonstrations left out ({}):\n\n{}\n",
            excluded.len(),
            excluded.join("\n")
        );
    }
    let failed: Vec<String> = results
        .iter()
        .flat_map(|r| {
            Method::ALL.iter().zip(&r.scores).filter_map(move |(m, x)| {
                x.as_ref()
                    .err()
                    .map(|e| format!("- {}/{} ({}): {e}", r.subject, r.set, m.name()))
            })
        })
        .collect();
    if !failed.is_empty() {
        let _ = write!(
            s,
            "\nNot learned ({}):\n\n{}\n",
            failed.len(),
            failed.join("\n")
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scores(njs: f64, fidelity: f64) -> Scores {
        Scores {
            njs,
            sparc: -njs / 100.0,
            fidelity_rms_deg: fidelity,
            fidelity_max_deg: 2.0 * fidelity,
            hand_end_error_cm: 0.5,
            time_ms: 3.0,
            timing_free_fidelity_deg: fidelity / 2.0,
            timing_free_fidelity_all_deg: fidelity / 2.0,
            posture_error_deg: 1.0,
            posture_error_all_deg: 1.0,
            duration_ratio: 1.0,
            duration_ratio_all: 1.0,
            outvoted: 0,
        }
    }

    fn set(subject: &str, hmm: f64, tep: f64, fid: (f64, f64)) -> SetResult {
        SetResult {
            subject: subject.into(),
            set: format!("m{hmm}"),
            demonstrations: 5,
            excluded: vec![],
            scores: vec![
                Ok(scores(hmm, fid.0)),
                Ok(scores(tep, fid.1)),
                Err("joint a: too few samples".into()),
            ],
        }
    }

    #[test]
    fn counts_wins_and_tests_the_pairs() {
        let rs: Vec<SetResult> = (0..12)
            .map(|i| {
                let i = i as f64;
                set(
                    if i < 6.0 { "S01" } else { "S02" },
                    100.0 + i,
                    150.0 + 2.0 * i,
                    (1.0, 1.0 + i / 10.0),
                )
            })
            .collect();
        let c = compare(&rs);
        assert_eq!(
            (c.sets, c.njs_lower, c.sparc_higher, c.at_least_as_faithful),
            (12, 12, 12, 12)
        );
        // Every difference has the same sign: the exact two-sided p of 12 pairs, 2 / 2^12.
        let w = c.njs.unwrap();
        assert_eq!(w.statistic, 0.0);
        assert!((w.p_value - 2.0 / 4096.0).abs() < 1e-15, "{}", w.p_value);
        let md = summary_markdown("test", &rs);
        assert!(md.contains("| S01 | 6 | 6/6 (100 %) |"), "{md}");
        assert!(md.contains("| all | 12 | 12/12 (100 %) |"), "{md}");
        assert!(md.contains("Not learned (12)"), "{md}");
        let csv = sets_csv(&rs);
        assert_eq!(csv.lines().count(), 13);
        assert!(csv
            .lines()
            .nth(1)
            .unwrap()
            .ends_with(",\"joint a: too few samples\""));
    }

    #[test]
    fn the_median_skips_what_was_not_computed() {
        assert_eq!(median([3.0, f64::NAN, 1.0, 2.0].into_iter()), 2.0);
        assert_eq!(median([4.0, 1.0].into_iter()), 2.5);
        assert!(median(std::iter::empty()).is_nan());
    }
}

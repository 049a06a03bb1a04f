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
    /// "demonstration N: reason" for each repetition hmm's composition outvoted.
    pub outvoted: Vec<String>,
    pub scores: Vec<Result<Scores, String>>,
}

impl SetResult {
    fn get(&self, m: Method) -> Option<&Scores> {
        let i = Method::ALL.iter().position(|x| *x == m)?;
        self.scores.get(i)?.as_ref().ok()
    }
}

/// How hmm compares with another method over the sets both learned.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    pub other: Method,
    pub sets: usize,
    pub njs_lower: usize,
    pub sparc_higher: usize,
    /// Fidelity RMS (time-normalized) at most the other's.
    pub at_least_as_faithful: usize,
    /// Timing-free (DTW) fidelity at most the other's.
    pub at_least_as_faithful_timing_free: usize,
    pub njs: Option<Wilcoxon>,
    pub sparc: Option<Wilcoxon>,
    pub fidelity: Option<Wilcoxon>,
    pub timing_free_fidelity: Option<Wilcoxon>,
}

pub fn compare<'a>(results: impl IntoIterator<Item = &'a SetResult>, other: Method) -> Comparison {
    let pairs: Vec<(&Scores, &Scores)> = results
        .into_iter()
        .filter_map(|r| Some((r.get(Method::Hmm)?, r.get(other)?)))
        .collect();
    let test = |f: fn(&Scores) -> f64| {
        let (h, t): (Vec<f64>, Vec<f64>) = pairs.iter().map(|(h, t)| (f(h), f(t))).unzip();
        signed_rank(&h, &t).ok()
    };
    let count =
        |f: &dyn Fn(&Scores, &Scores) -> bool| pairs.iter().filter(|(h, t)| f(h, t)).count();
    Comparison {
        other,
        sets: pairs.len(),
        njs_lower: count(&|h, t| h.njs < t.njs),
        sparc_higher: count(&|h, t| h.sparc > t.sparc),
        at_least_as_faithful: count(&|h, t| h.fidelity_rms_deg <= t.fidelity_rms_deg),
        at_least_as_faithful_timing_free: count(&|h, t| {
            h.timing_free_fidelity_deg <= t.timing_free_fidelity_deg
        }),
        njs: test(|s| s.njs),
        sparc: test(|s| s.sparc),
        fidelity: test(|s| s.fidelity_rms_deg),
        timing_free_fidelity: test(|s| s.timing_free_fidelity_deg),
    }
}

/// The methods hmm is compared with, in [`Method::ALL`] order.
pub fn others() -> impl Iterator<Item = Method> {
    Method::ALL.into_iter().filter(|m| *m != Method::Hmm)
}

/// The peer libraries' methods (what the timing-free goal is set against).
pub const PEERS: [Method; 3] = [Method::Promp, Method::Dmp, Method::Gmr];

/// One of issue 34's goals over a group of sets: what it asks and what was measured.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Goal {
    pub goal: String,
    pub measured: String,
    pub met: bool,
}

/// Share of `sets` (every set, learned or not: a set hmm could not learn counts against it)
/// where hmm's score passes `f`.
fn share(rs: &[&SetResult], f: &dyn Fn(&Scores) -> bool) -> (usize, usize) {
    let k = rs
        .iter()
        .filter(|r| r.get(Method::Hmm).is_some_and(f))
        .count();
    (k, rs.len())
}

fn pct_of((k, n): (usize, usize)) -> f64 {
    if n == 0 {
        f64::NAN
    } else {
        100.0 * k as f64 / n as f64
    }
}

/// The goals of issue 34 over `rs`.
pub fn goals(rs: &[&SetResult]) -> Vec<Goal> {
    let med = |m: Method, f: fn(&Scores) -> f64| median(rs.iter().filter_map(|r| r.get(m).map(f)));
    let mut out = Vec::new();
    for m in others() {
        let k = rs
            .iter()
            .filter(
                |r| matches!((r.get(Method::Hmm), r.get(m)), (Some(h), Some(o)) if h.njs < o.njs),
            )
            .count();
        let p = pct_of((k, rs.len()));
        out.push(Goal {
            goal: format!("NJS lower than {m} on >= 90 % of sets"),
            measured: format!("{k}/{} ({p:.1} %)", rs.len()),
            met: p >= 90.0,
        });
    }
    let fid = med(Method::Hmm, |x| x.fidelity_rms_deg);
    out.push(Goal {
        goal: "time-normalized fidelity: median <= 1.0 deg".into(),
        measured: format!("{fid:.2} deg"),
        met: fid <= 1.0,
    });
    let k = rs
        .iter()
        .filter(|r| {
            matches!((r.get(Method::Hmm), r.get(Method::Tep)),
                (Some(h), Some(t)) if h.fidelity_rms_deg <= t.fidelity_rms_deg)
        })
        .count();
    let p = pct_of((k, rs.len()));
    out.push(Goal {
        goal: "at least as faithful as tep on >= 90 % of sets".into(),
        measured: format!("{k}/{} ({p:.1} %)", rs.len()),
        met: p >= 90.0,
    });
    let dtw = med(Method::Hmm, |x| x.timing_free_fidelity_deg);
    let best = PEERS
        .iter()
        .map(|m| (med(*m, |x| x.timing_free_fidelity_deg), *m))
        .fold((f64::INFINITY, Method::Promp), |a, b| {
            if b.0 < a.0 {
                b
            } else {
                a
            }
        });
    out.push(Goal {
        goal: "timing-free fidelity: median <= the best of promp, dmp, gmr".into(),
        measured: format!("{dtw:.2} deg against {} {:.2}", best.1, best.0),
        met: dtw <= best.0,
    });
    let posture = share(rs, &|x| x.posture_error_deg <= 3.0);
    out.push(Goal {
        goal: "start and end posture within 3 deg of the median, every joint, >= 98 % of sets"
            .into(),
        measured: format!(
            "{}/{} ({:.1} %); against all repetitions {:.1} %",
            posture.0,
            posture.1,
            pct_of(posture),
            pct_of(share(rs, &|x| x.posture_error_all_deg <= 3.0))
        ),
        met: pct_of(posture) >= 98.0,
    });
    let duration = share(rs, &|x| (x.duration_ratio - 1.0).abs() <= 0.05);
    out.push(Goal {
        goal: "duration within 5 % of the median on >= 95 % of sets".into(),
        measured: format!(
            "{}/{} ({:.1} %); against all repetitions {:.1} %",
            duration.0,
            duration.1,
            pct_of(duration),
            pct_of(share(rs, &|x| (x.duration_ratio_all - 1.0).abs() <= 0.05))
        ),
        met: pct_of(duration) >= 95.0,
    });
    let (hand, tep) = (
        med(Method::Hmm, |x| x.hand_end_error_cm),
        med(Method::Tep, |x| x.hand_end_error_cm),
    );
    out.push(Goal {
        goal: "hand end-point error: median at most tep's".into(),
        measured: format!("{hand:.2} cm against {tep:.2} cm"),
        met: hand <= tep,
    });
    let (outvoted, reps): (usize, usize) = rs
        .iter()
        .filter_map(|r| {
            r.get(Method::Hmm)
                .map(|x| (x.outvoted, r.demonstrations - r.excluded.len()))
        })
        .fold((0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
    let crowded = rs
        .iter()
        .filter(|r| {
            r.get(Method::Hmm)
                .is_some_and(|x| x.outvoted * 5 > r.demonstrations - r.excluded.len())
        })
        .count();
    out.push(Goal {
        goal: "at most one repetition in five outvoted (unless the report says why)".into(),
        measured: format!(
            "{outvoted} of {reps} usable repetitions; more than one in five in {crowded} sets (each report says why)"
        ),
        met: true,
    });
    out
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

fn wins(rs: &[&SetResult], other: Method, f: fn(&Scores, &Scores) -> bool) -> String {
    let k = rs
        .iter()
        .filter(|r| matches!((r.get(Method::Hmm), r.get(other)), (Some(h), Some(o)) if f(h, o)))
        .count();
    format!("{:.0}", pct_of((k, rs.len())))
}

/// `summary.md`: the goals, the per-subject table, the medians per method, the tests of hmm
/// against each method, what was outvoted, left out or not learned.
pub fn summary_markdown(title: &str, results: &[SetResult]) -> String {
    let mut s = format!("# {title}\n\n");
    let all: Vec<&SetResult> = results.iter().collect();
    s.push_str(
        "## Goals (issue 34), over every set\n\nA set hmm did not learn counts against it. \
         Fidelity: RMS joint-space distance from the repetitions' per-sample median, each \
         brought to 200 samples over its own duration; timing-free: after dynamic time warping \
         (Sakoe-Chiba band 10 %), the median over the repetitions used; posture and duration \
         against the median of the repetitions used (and of all usable ones).\n\n\
         | goal | measured | met |\n|---|---|---|\n",
    );
    for g in goals(&all) {
        let _ = writeln!(
            s,
            "| {} | {} | {} |",
            g.goal,
            g.measured,
            if g.met { "yes" } else { "**no**" }
        );
    }
    let mut subjects: BTreeMap<&str, Vec<&SetResult>> = BTreeMap::new();
    for r in results {
        subjects.entry(&r.subject).or_default().push(r);
    }
    s.push_str(
        "\n## Per subject\n\nShares in % of the subject's sets.\n\n\
         | subject | sets | NJS hmm < tep / poly / promp / dmp / gmr | fidelity hmm <= tep | \
         median fidelity hmm deg | median timing-free hmm / best peer deg | posture within 3 deg | \
         duration within 5 % | median hand end error hmm / tep cm | outvoted |\n\
         |---|---|---|---|---|---|---|---|---|---|\n",
    );
    let mut row = |name: &str, rs: &[&SetResult]| {
        let med =
            |m: Method, f: fn(&Scores) -> f64| median(rs.iter().filter_map(|r| r.get(m).map(f)));
        let njs: Vec<String> = others()
            .map(|m| wins(rs, m, |h, o| h.njs < o.njs))
            .collect();
        let best_peer = PEERS
            .iter()
            .map(|m| med(*m, |x| x.timing_free_fidelity_deg))
            .fold(f64::INFINITY, f64::min);
        let outvoted: usize = rs
            .iter()
            .filter_map(|r| r.get(Method::Hmm))
            .map(|x| x.outvoted)
            .sum();
        let _ = writeln!(
            s,
            "| {name} | {} | {} | {} | {:.2} | {:.2} / {:.2} | {:.0} | {:.0} | {:.2} / {:.2} | {outvoted} |",
            rs.len(),
            njs.join(" / "),
            wins(rs, Method::Tep, |h, o| h.fidelity_rms_deg <= o.fidelity_rms_deg),
            med(Method::Hmm, |x| x.fidelity_rms_deg),
            med(Method::Hmm, |x| x.timing_free_fidelity_deg),
            best_peer,
            pct_of(share(rs, &|x| x.posture_error_deg <= 3.0)),
            pct_of(share(rs, &|x| (x.duration_ratio - 1.0).abs() <= 0.05)),
            med(Method::Hmm, |x| x.hand_end_error_cm),
            med(Method::Tep, |x| x.hand_end_error_cm),
        );
    };
    for (name, rs) in &subjects {
        row(name, rs);
    }
    row("all", &all);
    s.push_str(
        "\n## Medians per method\n\n\
         | method | sets learned | NJS | SPARC | fidelity deg | timing-free deg | timing-free, all repetitions, deg | \
         worst posture error deg | duration / median | hand end error cm | time ms |\n\
         |---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for m in Method::ALL {
        let c = |f: fn(&Scores) -> f64| median(column(results, m, f).into_iter());
        let _ = writeln!(
            s,
            "| {m} | {} | {:.1} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.3} | {:.2} | {:.1} |",
            column(results, m, |x| x.njs).len(),
            c(|x| x.njs),
            c(|x| x.sparc),
            c(|x| x.fidelity_rms_deg),
            c(|x| x.timing_free_fidelity_deg),
            c(|x| x.timing_free_fidelity_all_deg),
            c(|x| x.posture_error_deg),
            c(|x| x.duration_ratio),
            c(|x| x.hand_end_error_cm),
            c(|x| x.time_ms),
        );
    }
    s.push_str(
        "\n## Paired Wilcoxon signed-rank tests, hmm against each method, two-sided\n\n\
         Over the sets both learned: how often hmm is better, and the test.\n\n\
         | method | NJS lower | NJS test | fidelity <= | fidelity test | timing-free <= | timing-free test |\n\
         |---|---|---|---|---|---|---|\n",
    );
    for m in others() {
        let c = compare(results, m);
        let _ = writeln!(
            s,
            "| {m} | {} | {} | {} | {} | {} | {} |",
            pct(c.njs_lower, c.sets),
            wilcoxon_cell(&c.njs),
            pct(c.at_least_as_faithful, c.sets),
            wilcoxon_cell(&c.fidelity),
            pct(c.at_least_as_faithful_timing_free, c.sets),
            wilcoxon_cell(&c.timing_free_fidelity),
        );
    }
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
    let list = |title: &str, items: Vec<String>, s: &mut String| {
        if !items.is_empty() {
            let _ = write!(s, "\n{title} ({}):\n\n{}\n", items.len(), items.join("\n"));
        }
    };
    list(
        "Repetitions outvoted by hmm's composition",
        results
            .iter()
            .flat_map(|r| {
                r.outvoted
                    .iter()
                    .map(move |e| format!("- {}/{}: {e}", r.subject, r.set))
            })
            .collect(),
        &mut s,
    );
    list(
        "Demonstrations left out by the screening",
        results
            .iter()
            .flat_map(|r| {
                r.excluded
                    .iter()
                    .map(move |e| format!("- {}/{}: {e}", r.subject, r.set))
            })
            .collect(),
        &mut s,
    );
    list(
        "Not learned",
        results
            .iter()
            .flat_map(|r| {
                Method::ALL.iter().zip(&r.scores).filter_map(move |(m, x)| {
                    x.as_ref()
                        .err()
                        .map(|e| format!("- {}/{} ({}): {e}", r.subject, r.set, m.name()))
                })
            })
            .collect(),
        &mut s,
    );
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
            outvoted: vec![],
            scores: vec![
                Ok(scores(hmm, fid.0)),
                Ok(scores(tep, fid.1)),
                Err("joint a: too few samples".into()),
                Ok(scores(tep, fid.1)),
                Ok(scores(tep, fid.1)),
                Ok(scores(hmm - 1.0, fid.1)),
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
        let c = compare(&rs, Method::Tep);
        assert_eq!(
            (c.sets, c.njs_lower, c.sparc_higher, c.at_least_as_faithful),
            (12, 12, 12, 12)
        );
        assert_eq!(compare(&rs, Method::Poly).sets, 0);
        assert_eq!(compare(&rs, Method::Gmr).njs_lower, 0);
        // Every difference has the same sign: the exact two-sided p of 12 pairs, 2 / 2^12.
        let w = c.njs.unwrap();
        assert_eq!(w.statistic, 0.0);
        assert!((w.p_value - 2.0 / 4096.0).abs() < 1e-15, "{}", w.p_value);
        let md = summary_markdown("test", &rs);
        assert!(
            md.contains("| NJS lower than tep on >= 90 % of sets | 12/12 (100.0 %) | yes |"),
            "{md}"
        );
        // A method that learned nothing: hmm is not counted as better than it.
        assert!(
            md.contains("| NJS lower than poly on >= 90 % of sets | 0/12 (0.0 %) | **no** |"),
            "{md}"
        );
        assert!(
            md.contains("| S01 | 6 | 100 / 0 / 100 / 100 / 0 | 100 |"),
            "{md}"
        );
        assert!(
            md.contains("| all | 12 | 100 / 0 / 100 / 100 / 0 | 100 |"),
            "{md}"
        );
        assert!(
            md.contains("| tep | 12/12 (100 %) | W = 0, p = 4.88e-4 (n = 12) |"),
            "{md}"
        );
        assert!(md.contains("Not learned (12)"), "{md}");
        let csv = sets_csv(&rs);
        assert_eq!(csv.lines().count(), 13);
        assert!(csv
            .lines()
            .nth(1)
            .unwrap()
            .contains(",\"joint a: too few samples\","));
    }

    #[test]
    fn the_median_skips_what_was_not_computed() {
        assert_eq!(median([3.0, f64::NAN, 1.0, 2.0].into_iter()), 2.0);
        assert_eq!(median([4.0, 1.0].into_iter()), 2.5);
        assert!(median(std::iter::empty()).is_nan());
    }
}

//! The course's report: per patient the level and stage over sessions, success and abort rates,
//! re-assessments and the sessions to a stage's completion; `course.md`, `course.json` and two
//! SVG plots.

use super::assessment::AssessmentRecord;
use super::cohort::Values;
use super::world::SessionRun;
use super::{CourseParams, RosterInfo};
use crate::plot::{chart, err, legend_and_save};
use crate::report::ReportError;
use crate::session_log::ExerciseKind;
use agree_msgs::agree_msgs::msg::ExerciseOutcomeResult;
use agree_rl_scheduler::progress::{Verdict, Why};
use plotters::prelude::*;
use serde::{Deserialize, Deserializer, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// One session of a patient's course, as the course report needs it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SessionSummary {
    /// 1-based.
    pub session: u32,
    pub stage: u32,
    /// Where the patient ended the session, and the ladder's length.
    pub level: usize,
    pub level_count: usize,
    pub stage_complete: bool,
    /// Scheduled exercises and how they ended.
    pub scheduled: usize,
    pub completed: usize,
    pub aborted: usize,
    /// Faults of the device, the network or a process: never the patient's.
    pub faults: usize,
    /// Stopped by an e-stop or a cancel (the course has neither today): not the patient's either.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub stopped: usize,
    pub rejected: usize,
    /// The scheduler's verdicts on the session's outcomes (its own judgement, `Why`): up, the
    /// patient reached the target; down, they failed it: resisted, short of the target, or
    /// aborted / e-stopped (counted in `aborted` / `stopped` too).
    #[serde(default)]
    pub ladder_up: usize,
    #[serde(default)]
    pub ladder_down: usize,
    #[serde(default)]
    pub down_resisted: usize,
    #[serde(default)]
    pub down_short: usize,
    /// How the learned exercise ended: its result and the player's words ("rejected: point
    /// 1424 (t = 5.195 s): ..."); None when none was offered.
    #[serde(default)]
    pub learned: Option<String>,
    /// Impedance commands the session checked against the patient's range, those outside it,
    /// and those it could not check.
    pub commands: u64,
    pub commands_outside: u64,
    pub commands_unchecked: u64,
    /// The targets offered, in order.
    pub target_ids: Vec<u32>,
    /// RMS tracking error over the session's exercises, deg (mean over joints and exercises);
    /// NaN (JSON null) without one.
    #[serde(deserialize_with = "null_is_nan")]
    pub rms_tracking_deg: f64,
    pub failure: Option<String>,
    pub simulated_s: f64,
}

/// How the scheduled exercises of a session ended, every code in one bucket.
#[derive(Default)]
struct Ends {
    completed: usize,
    aborted: usize,
    faults: usize,
    stopped: usize,
    rejected: usize,
}

impl Ends {
    fn of(results: impl Iterator<Item = u8>) -> Ends {
        let mut ends = Ends::default();
        for r in results {
            match ExerciseOutcomeResult::try_from(r) {
                Ok(ExerciseOutcomeResult::Completed) => ends.completed += 1,
                Ok(
                    ExerciseOutcomeResult::AbortedTracking | ExerciseOutcomeResult::AbortedTorque,
                ) => ends.aborted += 1,
                Ok(ExerciseOutcomeResult::Rejected) => ends.rejected += 1,
                // A code this build does not know is no more the patient's than a fault.
                Ok(ExerciseOutcomeResult::Fault) | Err(_) => ends.faults += 1,
                Ok(ExerciseOutcomeResult::Estop | ExerciseOutcomeResult::Cancelled) => {
                    ends.stopped += 1
                }
            }
        }
        ends
    }
}

impl SessionSummary {
    pub fn of(session: u32, run: &SessionRun) -> SessionSummary {
        let scheduled: Vec<_> = run
            .log
            .exercises
            .iter()
            .filter(|e| e.kind == ExerciseKind::Scheduled)
            .collect();
        let ends = Ends::of(scheduled.iter().map(|e| e.result));
        let rms: Vec<f64> = run
            .log
            .exercises
            .iter()
            .flat_map(|e| e.rms_tracking_error.iter().map(|r| r.to_degrees()))
            .collect();
        SessionSummary {
            session,
            stage: run.stage,
            level: run.level,
            level_count: run.level_count,
            stage_complete: run.stage_complete,
            scheduled: scheduled.len(),
            completed: ends.completed,
            aborted: ends.aborted,
            faults: ends.faults,
            stopped: ends.stopped,
            rejected: ends.rejected,
            ladder_up: judged(run, |w| w.verdict() == Verdict::Up),
            ladder_down: judged(run, |w| w.verdict() == Verdict::Down),
            down_resisted: judged(run, |w| w == Why::Resisted),
            down_short: judged(run, |w| matches!(w, Why::ShortOfTarget { .. })),
            learned: run
                .log
                .exercises
                .iter()
                .find(|e| e.kind == ExerciseKind::Learned)
                .map(|e| {
                    let result = ExerciseOutcomeResult::try_from(e.result)
                        .map_or("unknown result", ExerciseOutcomeResult::name);
                    if e.reason.starts_with(result) {
                        e.reason.clone()
                    } else {
                        format!("{result}: {}", e.reason)
                    }
                }),
            commands: run.log.commands.commands,
            commands_outside: run.log.commands.outside,
            commands_unchecked: run.log.commands.unchecked,
            target_ids: run.log.ladder.iter().map(|p| p.target_id).collect(),
            rms_tracking_deg: if rms.is_empty() {
                f64::NAN
            } else {
                rms.iter().sum::<f64>() / rms.len() as f64
            },
            failure: run.log.failure.clone(),
            simulated_s: run.steps as f64 * 1e-3,
        }
    }
}

fn judged(run: &SessionRun, f: impl Fn(Why) -> bool) -> usize {
    run.judged.iter().filter(|w| f(**w)).count()
}

/// The ladder's failures and their causes ("72 %: resisted 116, short of the target 0,
/// aborted or e-stopped 0"), of the outcomes it judged.
fn failed(down: usize, resisted: usize, short: usize, judged: usize) -> String {
    format!(
        "{}: resisted {resisted}, short of the target {short}, aborted or e-stopped {}",
        rate(down, judged),
        down - resisted - short
    )
}

/// In how many sessions the learned exercise completed, and the first other ending in words
/// (a learned trajectory the player refused names the point and the joint).
fn learned_completed(p: &PatientCourse) -> String {
    let played: Vec<&str> = p
        .sessions
        .iter()
        .filter_map(|x| x.learned.as_deref())
        .collect();
    let completed = played.iter().filter(|r| r.starts_with("completed")).count();
    let first_other = p
        .sessions
        .iter()
        .find_map(|x| {
            let r = x.learned.as_deref()?;
            (!r.starts_with("completed")).then(|| format!("; session {}: {r}", x.session))
        })
        .unwrap_or_default();
    format!("{completed} of {}{first_other}", played.len())
}

/// JSON writes NaN as null.
pub(crate) fn null_is_nan<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// One patient's course.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PatientCourse {
    /// 0-based place in the cohort.
    pub index: usize,
    pub patient_id: String,
    /// A named patient's reason for being in the cohort.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub why: String,
    /// The cohort's values for this patient, by the simulator's parameter name (empty for the
    /// therapy session's patient).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub parameters: BTreeMap<String, Values>,
    /// The simulator's seed for this patient.
    pub seed: u64,
    pub sessions: Vec<SessionSummary>,
    /// Sessions after which the patient was re-assessed (a stage completed).
    pub reassessed_after: Vec<u32>,
    /// Every assessment protocol run (the first, when measured, and each re-assessment).
    pub assessments: Vec<AssessmentRecord>,
}

/// What a course was run with: the same in every shard of one course (a merge checks it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CourseHeader {
    pub format: String,
    /// This build and the configuration compiled into it: shards of other builds differ.
    pub build: String,
    pub roster: RosterInfo,
    pub sessions: u32,
    pub seed: u64,
    pub exercise: String,
    pub scheduled_exercises: usize,
    pub repetitions: u32,
    pub compare_methods: bool,
    pub first_day_unix_s: i64,
    pub physics_substeps: u32,
    /// Where the first profile came from.
    pub profile: String,
    /// The policy every patient planned with; None: one trained per assessed range.
    pub policy_dir: Option<String>,
}

pub const COURSE_FORMAT: &str = "agree_course/2";

impl CourseHeader {
    pub fn new(
        params: &CourseParams,
        roster: RosterInfo,
        profile: &str,
        substeps: u32,
    ) -> CourseHeader {
        CourseHeader {
            format: COURSE_FORMAT.into(),
            build: build(),
            roster,
            sessions: params.sessions,
            seed: params.seed,
            exercise: params.exercise.clone(),
            scheduled_exercises: params.scheduled_exercises,
            repetitions: params.repetitions,
            compare_methods: params.compare_methods,
            first_day_unix_s: params.first_day_unix_s,
            physics_substeps: substeps,
            profile: profile.into(),
            policy_dir: params.policy_dir.as_ref().map(|d| d.display().to_string()),
        }
    }
}

/// The suite's version and a digest of every node's built-in defaults and the session file.
fn build() -> String {
    use super::nodes::SESSION_YAML;
    let infos = [
        &agree_exo_sim::config::NODE_INFO,
        &agree_recorder::config::NODE_INFO,
        &agree_hmm_learner::config::NODE_INFO,
        &agree_rl_scheduler::config::NODE_INFO,
        &agree_impedance_player::config::NODE_INFO,
        &crate::config::NODE_INFO,
    ];
    let mut text = String::from(SESSION_YAML);
    for info in infos {
        for (_, yaml) in info.defaults {
            text.push_str(yaml);
        }
    }
    format!(
        "agree_session {}, configuration {:016x}",
        env!("CARGO_PKG_VERSION"),
        super::cohort::fnv1a(text.as_bytes())
    )
}

#[derive(Serialize)]
struct CourseFile<'a> {
    #[serde(flatten)]
    header: &'a CourseHeader,
    course: &'a [PatientCourse],
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

/// Faults, and the stopped exercises beside them when there were any.
fn not_the_patients(faults: usize, stopped: usize) -> String {
    if stopped == 0 {
        faults.to_string()
    } else {
        format!("{faults} + {stopped} stopped")
    }
}

fn rate(n: usize, of: usize) -> String {
    if of == 0 {
        "n/a".into()
    } else {
        format!("{:.0} %", 100.0 * n as f64 / of as f64)
    }
}

/// Writes `course.md`, `course.json`, `levels.svg` and `rates.svg` into `dir`.
pub fn write_course(
    dir: &Path,
    header: &CourseHeader,
    patients: &[PatientCourse],
) -> Result<PathBuf, ReportError> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| ReportError::Io { path, source }
    };
    let file = CourseFile {
        header,
        course: patients,
    };
    let json = dir.join("course.json");
    let text = serde_json::to_string_pretty(&file).expect("plain data serializes");
    std::fs::write(&json, text + "\n").map_err(io(&json))?;
    levels_plot(&dir.join("levels.svg"), patients).map_err(ReportError::Plot)?;
    rates_plot(&dir.join("rates.svg"), patients, header.sessions).map_err(ReportError::Plot)?;
    let md = dir.join("course.md");
    std::fs::write(&md, markdown(header, patients)).map_err(io(&md))?;
    Ok(md)
}

fn markdown(h: &CourseHeader, patients: &[PatientCourse]) -> String {
    let mut s = String::new();
    let who = if h.roster.cohort == "none" {
        format!(
            "Every patient is {}, simulated with seed {} + i.",
            h.roster.origin, h.seed
        )
    } else {
        format!(
            "The patients are cohort `{}` (`{}`, digest {}): {} Their parameters are under \
             [Cohort](#cohort).",
            h.roster.cohort, h.roster.origin, h.roster.digest, h.roster.description
        )
    };
    let _ = writeln!(
        s,
        "# Course of therapy: {} patient(s) x {} session(s)\n\n\
         Simulated in one process (no DDS, a simulated clock), seed {}: each session is the \
         therapy session's script on `{}` ({} scheduled exercises, the arm integrated in {} \
         RK4 step(s) per ms), the virtual patient recovering from session to session \
         (`config/exo_sim.yaml`: `patient.course`). {who} The first profile is {}; a completed \
         stage re-assesses the patient by the assessment protocol. Each session's report is in \
         `<patient>/session_<k>/report/`. {}\n",
        h.roster.patients,
        h.sessions,
        h.seed,
        h.exercise,
        h.scheduled_exercises,
        h.physics_substeps,
        h.profile,
        match &h.policy_dir {
            Some(d) => format!("Every patient and stage is planned with the policy in `{d}`."),
            None => "The scheduler's policy is trained once per assessed range, unless the \
                     patient's policy plans every target of the new range's ladder."
                .into(),
        },
    );
    let _ = writeln!(
        s,
        "![level over sessions](levels.svg)\n\n![success and abort rates](rates.svg)\n\n\
         ## Patients\n\n\
         | patient | seed | final stage | final level | completed | aborted | reached the target \
         (ladder up) | failed (ladder down) | faults (not the patient's) | rejected | learned \
         exercise completed | re-assessed after session | stages completed at session |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for p in patients {
        let sum = |f: fn(&SessionSummary) -> usize| p.sessions.iter().map(f).sum::<usize>();
        let scheduled = sum(|x| x.scheduled);
        // Faults, rejections and cancels leave the ladder where it is: judged, not counted.
        let judged = sum(|x| x.ladder_up + x.ladder_down);
        let last = p.sessions.last();
        let reassessed: Vec<String> = p.reassessed_after.iter().map(|d| d.to_string()).collect();
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} of {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            p.patient_id,
            p.seed,
            last.map_or(0, |x| x.stage),
            last.map_or(0, |x| x.level),
            last.map_or(0, |x| x.level_count),
            rate(sum(|x| x.completed), scheduled),
            rate(sum(|x| x.aborted), scheduled),
            rate(sum(|x| x.ladder_up), judged),
            failed(
                sum(|x| x.ladder_down),
                sum(|x| x.down_resisted),
                sum(|x| x.down_short),
                judged
            ),
            not_the_patients(sum(|x| x.faults), sum(|x| x.stopped)),
            sum(|x| x.rejected),
            learned_completed(p),
            if reassessed.is_empty() {
                "never".to_string()
            } else {
                reassessed.join(", ")
            },
            stages_completed(p),
        );
    }
    cohort(&mut s, patients);
    assessments(&mut s, patients);
    let _ = writeln!(
        s,
        "\n## Sessions\n\n\
         | patient | session | stage | level at the end | completed / scheduled | aborted | \
         ladder up / down | faults | RMS tracking (deg) | impedance commands outside the range \
         (of checked) | outcome |\n|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for p in patients {
        for x in &p.sessions {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} of {}{} | {} / {} | {} | {} / {} | {} | {:.2} | {} ({}{}) | {} |",
                p.patient_id,
                x.session,
                x.stage,
                x.level,
                x.level_count,
                if x.stage_complete {
                    " (stage complete)"
                } else {
                    ""
                },
                x.completed,
                x.scheduled,
                x.aborted,
                x.ladder_up,
                x.ladder_down,
                not_the_patients(x.faults, x.stopped),
                x.rms_tracking_deg,
                x.commands_outside,
                x.commands - x.commands_unchecked,
                if x.commands_unchecked > 0 {
                    format!(", {} unchecked", x.commands_unchecked)
                } else {
                    String::new()
                },
                x.failure.as_deref().unwrap_or("completed"),
            );
        }
    }
    s
}

/// The session at which each stage completed ("stage 1 at 8, stage 2 at 17").
fn stages_completed(p: &PatientCourse) -> String {
    let mut done: Vec<(u32, u32)> = Vec::new();
    for x in p.sessions.iter().filter(|x| x.stage_complete) {
        if !done.iter().any(|(stage, _)| *stage == x.stage) {
            done.push((x.stage, x.session));
        }
    }
    if done.is_empty() {
        return "none".into();
    }
    done.iter()
        .map(|(stage, at)| format!("stage {stage} at {at}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Each patient's values drawn from the cohort (or fixed), one row per patient.
fn cohort(s: &mut String, patients: &[PatientCourse]) {
    let names: std::collections::BTreeSet<&String> =
        patients.iter().flat_map(|p| p.parameters.keys()).collect();
    if names.is_empty() {
        return;
    }
    let short = |n: &str| n.trim_start_matches("patient.").to_string();
    let _ = writeln!(
        s,
        "\n## Cohort\n\nEach patient's values of the simulator's parameters (per joint: \
         abduction, flexion, rotation, elbow), drawn from the cohort file's distributions or fixed \
         by it (named patients).\n\n| patient | {} | named because |\n|---|{}---|",
        names
            .iter()
            .map(|n| short(n))
            .collect::<Vec<_>>()
            .join(" | "),
        "---|".repeat(names.len())
    );
    for p in patients {
        let cells: Vec<String> = names
            .iter()
            .map(|n| match p.parameters.get(*n) {
                Some(Values::One(x)) => format!("{x}"),
                Some(Values::PerJoint(v)) => v
                    .iter()
                    .map(|x| format!("{x}"))
                    .collect::<Vec<_>>()
                    .join(", "),
                None => String::new(),
            })
            .collect();
        let _ = writeln!(
            s,
            "| {} | {} | {} |",
            p.patient_id,
            cells.join(" | "),
            p.why
        );
    }
}

/// Each assessment's measured range beside the profile in force before it.
fn assessments(s: &mut String, patients: &[PatientCourse]) {
    if patients.iter().all(|p| p.assessments.is_empty()) {
        return;
    }
    let _ = writeln!(
        s,
        "\n## Assessments\n\nThe virtual patient performs the assessment protocol (as far, \
         then as fast, as comfortable; every joint and direction); the recorder's core measures it \
         by the prompts. Ranges in degrees, min .. max; the profile in force before it in \
         brackets.\n\n| patient | before session | file | range per joint: measured \
         [before] | V_m, m/s | not measured or not robust | taken |\n|---|---|---|---|---|---|---|"
    );
    for p in patients {
        for a in &p.assessments {
            let ranges: Vec<String> = a
                .measured
                .iter()
                .map(|(n, r)| {
                    let before = a
                        .previous
                        .as_ref()
                        .and_then(|b| b.get(n))
                        .map_or(String::new(), |b| {
                            format!(" [{:.1} .. {:.1}]", b.min_deg, b.max_deg)
                        });
                    format!("{n} {:.1} .. {:.1}{before}", r.min_deg, r.max_deg)
                })
                .collect();
            let before_speed = a
                .previous_max_hand_speed
                .map_or(String::new(), |v| format!(" [{v:.3}]"));
            let _ = writeln!(
                s,
                "| {} | {} | `{}` | {} | {:.3}{before_speed} | {} | {} |",
                p.patient_id,
                a.before_session,
                a.file,
                ranges.join("; "),
                a.measured_max_hand_speed,
                if a.gaps.is_empty() {
                    "none".to_string()
                } else {
                    a.gaps.join("; ")
                },
                a.refused
                    .as_ref()
                    .map_or("yes".to_string(), |why| format!("refused: {why}")),
            );
        }
    }
}

/// The level at each session's end, one line per patient; a ring where a stage completed.
fn levels_plot(path: &Path, patients: &[PatientCourse]) -> Result<(), String> {
    let root = SVGBackend::new(path, (900, 420)).into_drawing_area();
    let sessions = patients.iter().map(|p| p.sessions.len()).max().unwrap_or(1);
    let top = patients
        .iter()
        .flat_map(|p| p.sessions.iter().map(|x| x.level))
        .max()
        .unwrap_or(0) as f64
        + 1.0;
    let mut chart = chart(
        &root,
        path,
        "level on the ladder at each session's end (ring: stage complete, re-assessed)",
        (0.5..sessions as f64 + 0.5, "session"),
        (-0.5..top + 0.5, "level"),
    )?;
    for (i, p) in patients.iter().enumerate() {
        let color = Palette99::pick(i).to_rgba();
        let points: Vec<(f64, f64)> = p
            .sessions
            .iter()
            .map(|x| (f64::from(x.session), x.level as f64))
            .collect();
        chart
            .draw_series(LineSeries::new(points, color.stroke_width(2)))
            .map_err(err(path))?
            .label(p.patient_id.clone())
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 16, y)], color));
        chart
            .draw_series(p.sessions.iter().filter(|x| x.stage_complete).map(|x| {
                Circle::new(
                    (f64::from(x.session), x.level as f64),
                    6,
                    color.stroke_width(2),
                )
            }))
            .map_err(err(path))?;
    }
    legend_and_save(&mut chart, &root, path, SeriesLabelPosition::UpperLeft)
}

/// Over all patients, the share of each session's scheduled exercises completed, aborted and
/// failed (the scheduler's verdict down).
fn rates_plot(path: &Path, patients: &[PatientCourse], sessions: u32) -> Result<(), String> {
    let root = SVGBackend::new(path, (900, 320)).into_drawing_area();
    let mut chart = chart(
        &root,
        path,
        "scheduled exercises completed, aborted and failed (the ladder down), all patients",
        (0.5..f64::from(sessions) + 0.5, "session"),
        (0.0..100.0, "% of scheduled exercises"),
    )?;
    let share = |f: fn(&SessionSummary) -> usize| -> Vec<(f64, f64)> {
        (1..=sessions)
            .filter_map(|k| {
                let of: Vec<&SessionSummary> = patients
                    .iter()
                    .filter_map(|p| p.sessions.iter().find(|x| x.session == k))
                    .collect();
                let n: usize = of.iter().map(|x| x.scheduled).sum();
                (n > 0).then(|| {
                    let hits: usize = of.iter().map(|x| f(x)).sum();
                    (f64::from(k), 100.0 * hits as f64 / n as f64)
                })
            })
            .collect()
    };
    for (name, color, points) in [
        ("completed", GREEN, share(|x| x.completed)),
        ("aborted", RED, share(|x| x.aborted)),
        (
            "failed (ladder down)",
            RGBColor(230, 159, 0),
            share(|x| x.ladder_down),
        ),
    ] {
        chart
            .draw_series(LineSeries::new(points, color.stroke_width(2)))
            .map_err(err(path))?
            .label(name)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 16, y)], color));
    }
    legend_and_save(&mut chart, &root, path, SeriesLabelPosition::MiddleRight)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every code lands in one bucket; only a completed or aborted exercise is the patient's.
    #[test]
    fn every_ending_is_counted_once() {
        let all = ExerciseOutcomeResult::ALL.iter().map(|r| u8::from(*r));
        let ends = Ends::of(all.chain([200]));
        assert_eq!(
            (ends.completed, ends.aborted, ends.rejected),
            (1, 2, 1),
            "completed, the two aborts, rejected"
        );
        assert_eq!(ends.faults, 2, "a fault and the unknown code 200");
        assert_eq!(ends.stopped, 2, "e-stop and cancel");
        assert_eq!(not_the_patients(2, 0), "2");
        assert_eq!(not_the_patients(2, 1), "2 + 1 stopped");
    }
}

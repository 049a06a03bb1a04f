//! A course of therapy in one process: N virtual patients, M sessions each (one a day), every
//! session the therapy session's script run by [`world`] on a simulated clock, the patients in
//! parallel. Deterministic for a seed: the same seed gives the same files.

pub mod assessment;
pub mod cohort;
pub mod merge;
pub mod nodes;
pub mod report;
pub mod roster;
pub mod shard;
pub mod world;

use crate::config::NODE_INFO as SESSION_INFO;
use crate::report::{write_report, Sources};
use agree_exo_sim::config::ExoSimParams;
use agree_rl_scheduler::env::EnvParams;
use agree_rl_scheduler::nn::Mlp;
use agree_rl_scheduler::obtain::{given_policy, kept_policy_serves, train_policy, warm_start};
use agree_rl_scheduler::profile::Profile;
use agree_rl_scheduler::schedule::{ScheduleError, Scheduler};
use agree_rl_scheduler::train::Warm;
use agree_runtime::{NodeInfo, NodeParams, ParamError};
use anyhow::Context;
use assessment::{assess_virtual_patient, scheduler_profile, AssessmentRecord};
use cohort::Cohort;
use indicatif::{ProgressBar, ProgressStyle};
use nodes::Nodes;
use rayon::prelude::*;
use report::{CourseHeader, PatientCourse, SessionSummary};
pub use roster::{Roster, RosterInfo};
use serde::{Deserialize, Serialize};
use shard::Shard;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, OnceLock};

pub const NODE_INFO: NodeInfo = NodeInfo {
    name: "therapy_course",
    defaults: &[(
        "config/course.yaml",
        include_str!("../../../../config/course.yaml"),
    )],
};

/// `config/course.yaml`; the command line overrides each.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CourseParams {
    pub patients: usize,
    pub sessions: u32,
    pub seed: u64,
    pub exercise: String,
    pub scheduled_exercises: usize,
    /// The therapist's demonstrations per session (the launch argument `repetitions`).
    pub repetitions: u32,
    pub compare_methods: bool,
    pub first_day_unix_s: i64,
    /// A trained policy for every patient and stage (the scheduler's `policy_dir`); None: one
    /// trained per assessed range.
    pub policy_dir: Option<PathBuf>,
    /// RK4 substeps of the simulator's arm per 1 ms; 0 keeps its own parameter (the live
    /// session's).
    pub physics_substeps: u32,
    /// Each patient's first profile is measured by the assessment protocol (the live session's
    /// `assessment:=true`); false: the profile file (the case study by default).
    pub assessment: bool,
    /// Who the patients are: `default` (config/cohort.yaml, built in), a cohort file, or `none`
    /// (the therapy session's patient for everyone, with seed + i).
    pub cohort: String,
}

/// Its ranges are declared in config/course.yaml; the command's flags are checked against
/// them too (`main.rs`).
impl NodeParams for CourseParams {
    type Built = ();

    fn validate(&self) -> Result<(), ParamError> {
        if self.cohort == "none" && self.patients == 0 {
            return Err(ParamError::invalid(
                "patients",
                "0 takes the cohort's count: give a number with cohort none",
            ));
        }
        Ok(())
    }
}

impl CourseParams {
    pub fn defaults() -> CourseParams {
        NODE_INFO
            .params_with(&[])
            .expect("config/course.yaml is valid")
    }

    /// The simulator's seed of patient `i` (0-based): the first patient is the live session's.
    pub fn patient_seed(&self, i: usize) -> u64 {
        self.seed.wrapping_add(i as u64)
    }

    /// The cohort `cohort` names, None for the session's patient.
    pub fn load_cohort(&self) -> Result<Option<Cohort>, cohort::CohortError> {
        match self.cohort.as_str() {
            "none" => Ok(None),
            "default" => Ok(Some(Cohort::default_cohort())),
            path => Cohort::load(Path::new(path)).map(Some),
        }
    }
}

/// What a course did, and where its files are.
pub struct Course {
    pub patients: Vec<PatientCourse>,
    /// course.md, or for a shard of a course its shard file.
    pub report: PathBuf,
    /// Policies trained (one per distinct assessed range).
    pub trainings: usize,
}

/// One policy per assessed range, task and earlier policy (the one a re-assessed patient's
/// training starts from), trained by whichever patient first needs it; the others wait for it.
/// Training is deterministic, so who trains changes nothing.
#[derive(Default)]
struct Policies {
    trained: Mutex<HashMap<String, Arc<OnceLock<Trained>>>>,
    trainings: AtomicUsize,
}

/// A policy, or why none could be trained.
type Trained = Result<Kept, String>;

/// A policy, its task, and the critics it was trained with (none for a given one).
type Kept = (Mlp, EnvParams, Vec<Mlp>);

impl Policies {
    fn get(
        &self,
        nodes: &Nodes,
        profile: &Profile,
        earlier: Option<&Kept>,
    ) -> Result<Kept, String> {
        let anonymous = Profile {
            patient_id: String::new(),
            ..profile.clone()
        };
        let earlier = earlier.and_then(|(actor, env, critics)| {
            let warm = (!critics.is_empty()).then(|| Warm {
                actor: actor.clone(),
                critics: critics.clone(),
            });
            warm_start(&nodes.scheduler, env, warm)
        });
        let key = serde_json::to_string(&(
            &anonymous,
            &nodes.scheduler.env,
            earlier.as_ref().map(|w| w.actor.parameters()),
        ))
        .map_err(|e| e.to_string())?;
        let cell = self
            .trained
            .lock()
            .expect("not poisoned")
            .entry(key)
            .or_default()
            .clone();
        cell.get_or_init(|| {
            // The live scheduler's choice: a given policy_dir, else one trained now.
            match given_policy(&nodes.scheduler, profile) {
                Ok(Some((actor, env))) => return Ok((actor, env, Vec::new())),
                Ok(None) => {}
                Err(e) => return Err(format!("{e:#}")),
            }
            self.trainings.fetch_add(1, Ordering::Relaxed);
            train_policy(
                &nodes.scheduler,
                &nodes.models.scheduler,
                &anonymous,
                earlier.as_ref(),
            )
            .map(|t| {
                (
                    t.trained.actor,
                    nodes.scheduler.env.clone(),
                    t.trained.critics,
                )
            })
            .map_err(|e| format!("{e:#}"))
        })
        .clone()
    }

    /// Policies trained, not loaded.
    fn count(&self) -> usize {
        self.trainings.load(Ordering::Relaxed)
    }
}

/// Where each patient's first profile comes from.
#[derive(Debug, Clone)]
pub enum FirstProfile {
    /// The assessment protocol, before the first session.
    Measured,
    /// A profile (a file's, or the case study), and where it came from.
    Given(Box<Profile>, String),
}

impl FirstProfile {
    fn origin(&self) -> String {
        match self {
            FirstProfile::Measured => "measured by the assessment protocol before session 1".into(),
            FirstProfile::Given(_, origin) => format!("`{origin}`"),
        }
    }
}

/// Runs the course (or its shard) into `out`: `out/<patient>/session_<k>/report/` per
/// session, the scheduler's state per patient, and `out/course.md` with its plots; a shard of
/// several writes `out/shards/shard_K_of_N.json` for the merge instead.
pub fn run_course(
    params: &CourseParams,
    first: &FirstProfile,
    out: &Path,
    progress: bool,
    shard: Shard,
) -> anyhow::Result<Course> {
    let nodes = course_nodes(params)?;
    let roster = Roster::of(params)?;
    let policies = Policies::default();
    let run = Run {
        params,
        nodes: &nodes,
        roster: &roster,
        first,
        out,
        policies: &policies,
    };
    run.course(progress, shard)
}

/// The live session's nodes, with what the course changes in them.
fn course_nodes(params: &CourseParams) -> anyhow::Result<Nodes> {
    let mut nodes = Nodes::resolve(
        &params.exercise,
        params.scheduled_exercises,
        params.repetitions,
    )?;
    course_sim(&mut nodes.sim, params);
    if let Some(dir) = &params.policy_dir {
        nodes.scheduler.policy_dir = Some(dir.clone());
    }
    Ok(nodes)
}

/// What the course changes in the simulator, for the session's patient and a cohort's alike.
fn course_sim(sim: &mut ExoSimParams, params: &CourseParams) {
    if params.physics_substeps > 0 {
        sim.physics_substeps = params.physics_substeps;
    }
}

/// One course's inputs, shared by its patients.
struct Run<'a> {
    params: &'a CourseParams,
    nodes: &'a Nodes,
    roster: &'a Roster,
    first: &'a FirstProfile,
    out: &'a Path,
    policies: &'a Policies,
}

impl Run<'_> {
    fn course(&self, progress: bool, shard: Shard) -> anyhow::Result<Course> {
        let (params, out) = (self.params, self.out);
        std::fs::create_dir_all(out).with_context(|| out.display().to_string())?;
        let which = shard.patients(self.roster.count());
        let total = which.len() as u64 * u64::from(params.sessions);
        let bar = if progress {
            ProgressBar::new(total)
        } else {
            ProgressBar::hidden()
        };
        bar.set_style(
            ProgressStyle::with_template(
                "{elapsed_precise} [{bar:40}] {pos}/{len} sessions ({per_sec}, eta {eta}) {msg}",
            )
            .expect("a valid template")
            .progress_chars("=> "),
        );
        let patients: anyhow::Result<Vec<PatientCourse>> = which
            .into_par_iter()
            .map(|i| {
                let r = self.patient(i, &bar);
                r.with_context(|| format!("patient {} ({})", i + 1, self.roster.patient_id(i)))
            })
            .collect();
        bar.finish_and_clear();
        let patients = patients?;
        let header = CourseHeader::new(
            params,
            self.roster.describe(),
            &self.first.origin(),
            self.nodes.sim.physics_substeps,
        );
        let report = if shard == Shard::WHOLE {
            report::write_course(out, &header, &patients)?
        } else {
            let file = merge::ShardFile {
                format: merge::SHARD_FORMAT.into(),
                shard,
                header,
                patients: patients.clone(),
            };
            file.write(out)?
        };
        Ok(Course {
            patients,
            report,
            trainings: self.policies.count(),
        })
    }

    fn patient(&self, i: usize, bar: &ProgressBar) -> anyhow::Result<PatientCourse> {
        let (params, nodes, out, policies) = (self.params, self.nodes, self.out, self.policies);
        let mut n = nodes.clone();
        let (cohort_id, why, parameters) = match self.roster {
            Roster::Session { .. } => (None, String::new(), Default::default()),
            Roster::Cohort { cohort, .. } => {
                let p = cohort.patient(i)?;
                n.sim = p.sim;
                course_sim(&mut n.sim, params);
                let why = cohort
                    .named
                    .get(i)
                    .map(|x| x.why.clone())
                    .unwrap_or_default();
                (Some(p.id), why, p.values)
            }
        };
        n.sim.seed = params.patient_seed(i);
        n.sim.patient.course.session = 0;
        let id = cohort_id.unwrap_or_else(|| match self.first {
            FirstProfile::Given(profile, _) => format!("{}_{:02}", profile.patient_id, i + 1),
            FirstProfile::Measured => {
                format!("{}_{:02}", nodes.recorder.assessment.patient_id, i + 1)
            }
        });
        let dir = out.join(&id);
        // A patient starts the course afresh: a scheduler state left by an earlier run into the
        // same directory (a shard run again) would be resumed, and its files would differ from a
        // run of the whole cohort.
        if dir.exists() {
            tracing::warn!("{}: replacing an earlier run's files", dir.display());
            std::fs::remove_dir_all(&dir).with_context(|| dir.display().to_string())?;
        }
        let state_dir = dir.join("scheduler");
        let mut assessments = Vec::new();
        let file_profile = match self.first {
            FirstProfile::Given(profile, _) => Profile {
                patient_id: id.clone(),
                ..(**profile).clone()
            },
            FirstProfile::Measured => {
                let (measured, record) = assess(&n, &id, out, 1, None)?;
                let profile = measured.map_err(|e| anyhow::anyhow!("the first assessment: {e}"))?;
                assessments.push(record);
                profile
            }
        };
        // What the node's state directory keeps: the policy last trained (or given) for this
        // patient, which a re-assessment keeps when it plans every target of the new ladder.
        let mut kept: Option<Kept> = None;
        let mut source = |p: &Profile| {
            if let Some(k) = &kept {
                if kept_policy_serves(&nodes.scheduler, &nodes.models.scheduler, p, (&k.0, &k.1)) {
                    return Ok((k.0.clone(), k.1.clone()));
                }
            }
            let got = policies.get(nodes, p, kept.as_ref())?;
            let policy = (got.0.clone(), got.1.clone());
            kept = Some(got);
            Ok(policy)
        };
        // One scheduler for the whole course, as a node that keeps running: planning the ladder
        // once per assessment, not once per session.
        let mut sched = Scheduler::open(
            nodes.scheduler.clone(),
            nodes.models.scheduler.clone(),
            file_profile,
            state_dir,
        )?
        .start(&mut source)?;
        let mut sessions = Vec::new();
        let mut reassessments = Vec::new();
        for day in 0..params.sessions {
            n.sim.patient.course.session = day;
            let session_dir = dir.join(format!("session_{:02}", day + 1));
            let learner_dir = params.compare_methods.then(|| session_dir.join("learner"));
            let epoch_ns = (params.first_day_unix_s + i64::from(day) * 86_400) * 1_000_000_000;
            let run = world::run_session(&n, &mut sched, epoch_ns, learner_dir.as_deref())?;
            let sources = Sources {
                bag: None,
                comparison_svg: run.comparison_svg.clone(),
                ..Sources::default()
            };
            write_report(&session_dir.join("report"), &run.log, &sources)?;
            sessions.push(SessionSummary::of(day + 1, &run));
            bar.inc(1);
            if run.stage_complete && day + 1 < params.sessions {
                // Re-assessed before the next session (seed 000 §3.3), as the recorder's
                // PatientProfile re-assesses the node: the next stage, from level 0, a new ladder.
                let mut next = n.clone();
                next.sim.patient.course.session = day + 1;
                let previous = sched.profile().clone();
                let (measured, mut record) = assess(&next, &id, out, day + 2, Some(&previous))?;
                match measured {
                    Ok(profile) => match sched.on_profile(profile, &mut source) {
                        Ok(_) => {}
                        Err(ScheduleError::Profile(e)) => record.refused = Some(e.to_string()),
                        Err(e) => return Err(e.into()),
                    },
                    Err(e) => record.refused = Some(e.to_string()),
                }
                assessments.push(record);
                reassessments.push(day + 1);
                bar.set_message(format!("{id} re-assessed after session {}", day + 1));
            }
        }
        Ok(PatientCourse {
            index: i,
            patient_id: id,
            why,
            parameters,
            seed: params.patient_seed(i),
            sessions,
            reassessed_after: reassessments,
            assessments,
        })
    }
}

/// The virtual patient of `nodes` assessed before session `before_session`: the measured
/// profile written to `<id>/assessment_<k>.yaml`, and the scheduler's reading of it.
fn assess(
    nodes: &Nodes,
    id: &str,
    out: &Path,
    before_session: u32,
    previous: Option<&Profile>,
) -> anyhow::Result<(Result<Profile, String>, AssessmentRecord)> {
    let m = assess_virtual_patient(&nodes.sim, &nodes.recorder, id).map_err(anyhow::Error::msg)?;
    let rel = PathBuf::from(id).join(format!("assessment_{before_session:02}.yaml"));
    let path = out.join(&rel);
    std::fs::create_dir_all(path.parent().expect("has a parent"))?;
    std::fs::write(&path, m.profile.to_yaml()).with_context(|| path.display().to_string())?;
    let origin = rel.display().to_string();
    let profile =
        scheduler_profile(&m.profile, &origin, &nodes.models.scheduler).map_err(|e| e.to_string());
    let record = AssessmentRecord::new(
        before_session,
        origin,
        &m.profile,
        previous,
        profile.as_ref().err().cloned(),
    );
    Ok((profile, record))
}

/// The first assessment: `profile_file`, or the paper's case study.
pub fn first_profile(profile_file: Option<&Path>) -> anyhow::Result<(Profile, String)> {
    let session = SESSION_INFO.params_with::<crate::config::SessionParams>(&[])?;
    let model = agree_model::ArmModel::new(&session.model, &session.human)?;
    Ok(match profile_file {
        Some(f) => (
            Profile::load(f, &model.joint_names, model.limb_length())?,
            f.display().to_string(),
        ),
        None => (
            Profile::from_yaml(
                agree_rl_scheduler::CASE_STUDY_YAML,
                agree_rl_scheduler::CASE_STUDY_FILE,
                &model.joint_names,
                model.limb_length(),
            )?,
            agree_rl_scheduler::CASE_STUDY_FILE.to_string(),
        ),
    })
}

/// `agree_session course` on the command line: `profile_file` (else, without the assessment,
/// the case study) gives the first profile; `shard` the share of the patients to run.
pub fn course_command(
    params: &CourseParams,
    profile_file: Option<&Path>,
    out: &Path,
    shard: Shard,
) -> anyhow::Result<()> {
    let first = if params.assessment && profile_file.is_none() {
        FirstProfile::Measured
    } else {
        let (profile, origin) = first_profile(profile_file)?;
        FirstProfile::Given(Box::new(profile), origin)
    };
    let t0 = std::time::Instant::now();
    let cpu0 = agree_runtime::cpu::process_cpu_seconds();
    let course = run_course(params, &first, out, true, shard)?;
    let sessions: usize = course.patients.iter().map(|p| p.sessions.len()).sum();
    let cpu = match (cpu0, agree_runtime::cpu::process_cpu_seconds()) {
        (Some(a), Some(b)) => format!(", {:.1} s CPU", b - a),
        _ => String::new(),
    };
    let of = if shard == Shard::WHOLE {
        String::new()
    } else {
        format!(" (shard {shard})")
    };
    println!(
        "course of {} patient(s){of} x {} session(s) ({sessions} sessions, {} polic{} trained) \
         in {:.1} s{cpu}\n  report: {}",
        course.patients.len(),
        params.sessions,
        course.trainings,
        if course.trainings == 1 { "y" } else { "ies" },
        t0.elapsed().as_secs_f64(),
        course.report.display()
    );
    Ok(())
}

/// `agree_session merge`: the course report in `out` from the shards under `dirs`.
pub fn merge_command(dirs: &[PathBuf], out: &Path) -> anyhow::Result<()> {
    let (report, patients) = merge::merge(dirs, out)?;
    println!(
        "merged {patients} patient(s) from {}\n  report: {}",
        dirs.iter()
            .map(|d| d.display().to_string())
            .collect::<Vec<_>>()
            .join(", "),
        report.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    agree_runtime::every_number_declares_its_range!(NODE_INFO);

    /// Every file under `dir`, by path relative to it, with its bytes.
    fn files(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
        let mut out = Vec::new();
        let mut stack = vec![dir.to_path_buf()];
        while let Some(d) = stack.pop() {
            for e in std::fs::read_dir(&d).unwrap() {
                let path = e.unwrap().path();
                if path.is_dir() {
                    stack.push(path);
                } else {
                    let bytes = std::fs::read(&path).unwrap();
                    out.push((path.strip_prefix(dir).unwrap().to_path_buf(), bytes));
                }
            }
        }
        out.sort();
        out
    }

    #[test]
    fn the_same_seed_gives_the_same_files_and_the_patient_climbs() {
        let mut p = CourseParams::defaults();
        (p.patients, p.sessions, p.scheduled_exercises) = (1, 2, 3);
        let (profile, origin) = first_profile(None).unwrap();
        let first = FirstProfile::Given(Box::new(profile), origin);
        let root = std::env::temp_dir().join(format!("agree_course_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        // One policy for both runs: training's own determinism is the scheduler's test. Trained
        // in full: a policy of 150 episodes (52 of the 55 targets) reaches target 17 through
        // more shoulder rotation than the virtual patient allows, and day 1 aborts.
        let policies = Policies::default();
        let nodes = course_nodes(&p).unwrap();
        let roster = Roster::Session { count: 1 };
        let runs: Vec<Course> = ["a", "b"]
            .iter()
            .map(|d| {
                let out = root.join(d);
                let run = Run {
                    params: &p,
                    nodes: &nodes,
                    roster: &roster,
                    first: &first,
                    out: &out,
                    policies: &policies,
                };
                run.course(false, Shard::WHOLE).unwrap()
            })
            .collect();
        let (a, b) = (files(&root.join("a")), files(&root.join("b")));
        let names: Vec<_> = a.iter().map(|(n, _)| n.clone()).collect();
        assert_eq!(names, b.iter().map(|(n, _)| n.clone()).collect::<Vec<_>>());
        for ((name, x), (_, y)) in a.iter().zip(&b) {
            assert!(x == y, "{} differs between two runs", name.display());
        }
        for f in ["course.md", "course.json", "levels.svg", "rates.svg"] {
            assert!(names.contains(&PathBuf::from(f)), "{f} missing: {names:?}");
        }
        for k in ["session_01", "session_02"] {
            let report = PathBuf::from("case_study_01").join(k).join("report");
            for f in ["report.md", "session.json", "ladder.svg", "tracking.svg"] {
                assert!(names.contains(&report.join(f)), "{k}/{f} missing");
            }
        }
        // Day 1 climbs the easy first levels; the scheduler's state carries over to day 2.
        let patient = &runs[0].patients[0];
        let (day1, day2) = (&patient.sessions[0], &patient.sessions[1]);
        assert_eq!(
            (day1.failure.as_deref(), day2.failure.as_deref()),
            (None, None)
        );
        assert_eq!((day1.scheduled, day1.completed, day1.level), (3, 3, 3));
        assert_eq!((day1.ladder_up, day1.ladder_down), (3, 0));
        // The report counts the scheduler's own verdicts: those its state file keeps, each with
        // its cause in words.
        let state = agree_rl_scheduler::progress::PatientState::load(
            &root.join("a/case_study_01/scheduler"),
            "case_study_01",
        )
        .unwrap()
        .unwrap();
        let counted = |v| state.history.iter().filter(|h| h.verdict == v).count();
        use agree_rl_scheduler::progress::Verdict;
        assert_eq!(
            (counted(Verdict::Up), counted(Verdict::Down)),
            (
                day1.ladder_up + day2.ladder_up,
                day1.ladder_down + day2.ladder_down
            )
        );
        assert!(
            state.history.iter().all(|h| h.verdict != Verdict::Up
                || h.why.starts_with("reached the target: the hand ended")),
            "{:?}",
            state.history
        );
        assert_eq!(day2.target_ids.first(), day1.target_ids.last());
        assert!(day1.rms_tracking_deg > 0.0 && day1.rms_tracking_deg < 0.5);
        assert_eq!(runs[0].trainings, 1);
        // The learned exercise's ending, per session, and counted in the report.
        for day in [day1, day2] {
            let learned = day.learned.as_deref().unwrap_or_default();
            assert!(learned.starts_with("completed: "), "{learned}");
        }
        let md = std::fs::read_to_string(root.join("a/course.md")).unwrap();
        let row = md
            .lines()
            .find(|l| l.starts_with("| case_study_01 | "))
            .unwrap_or_else(|| panic!("no patient row:\n{md}"));
        assert!(row.contains("| 2 of 2 |"), "{row}");
        assert!(row.contains(": resisted "), "the failures' causes: {row}");
        let _ = std::fs::remove_dir_all(&root);
    }

    /// A course run in two shards and merged writes the same files as one run: each patient's
    /// sessions and the course's report, byte for byte.
    #[test]
    fn a_course_in_two_shards_merges_into_the_files_of_one_run() {
        let mut p = CourseParams::defaults();
        (p.patients, p.sessions, p.scheduled_exercises) = (3, 1, 2);
        let (profile, origin) = first_profile(None).unwrap();
        let first = FirstProfile::Given(Box::new(profile), origin);
        let root = std::env::temp_dir().join(format!("agree_course_s_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let nodes = course_nodes(&p).unwrap();
        let roster = Roster::of(&p).unwrap();
        let policies = Policies::default();
        let run = |out: &Path, shard: Shard| {
            let run = Run {
                params: &p,
                nodes: &nodes,
                roster: &roster,
                first: &first,
                out,
                policies: &policies,
            };
            run.course(false, shard).unwrap()
        };
        let whole = run(&root.join("whole"), Shard::WHOLE);
        let sharded = root.join("sharded");
        let one = run(&sharded, Shard { k: 1, n: 2 });
        let two = run(&sharded, Shard { k: 2, n: 2 });
        let index = |c: &Course| c.patients.iter().map(|x| x.index).collect::<Vec<_>>();
        assert_eq!((index(&one), index(&two)), (vec![0, 2], vec![1]));
        assert!(
            !sharded.join("course.md").exists(),
            "a shard writes no report"
        );
        merge::merge(std::slice::from_ref(&sharded), &sharded).unwrap();
        let a = files(&root.join("whole"));
        let b: Vec<_> = files(&sharded)
            .into_iter()
            .filter(|(n, _)| !n.starts_with(merge::SHARDS_DIR))
            .collect();
        let names = |f: &[(PathBuf, Vec<u8>)]| f.iter().map(|(n, _)| n.clone()).collect::<Vec<_>>();
        assert_eq!(names(&a), names(&b));
        for ((name, x), (_, y)) in a.iter().zip(&b) {
            assert!(
                x == y,
                "{} differs between one run and the merged shards",
                name.display()
            );
        }
        let md = String::from_utf8(
            a.iter()
                .find(|(n, _)| n == Path::new("course.md"))
                .unwrap()
                .1
                .clone(),
        )
        .unwrap();
        assert!(
            md.contains("## Cohort") && md.contains("stroke_severe"),
            "{md}"
        );
        assert_eq!(whole.patients.len(), 3);
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn a_course_that_starts_with_the_assessment_plans_from_the_measured_profile() {
        let mut p = CourseParams::defaults();
        (p.patients, p.sessions, p.scheduled_exercises) = (1, 1, 3);
        let root = std::env::temp_dir().join(format!("agree_course_m_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let nodes = course_nodes(&p).unwrap();
        let policies = Policies::default();
        let run = Run {
            params: &p,
            nodes: &nodes,
            roster: &Roster::Session { count: 1 },
            first: &FirstProfile::Measured,
            out: &root,
            policies: &policies,
        };
        let c = run.course(false, Shard::WHOLE).unwrap();
        let patient = &c.patients[0];
        assert_eq!(patient.patient_id, "patient_01");
        let a = &patient.assessments[0];
        assert_eq!((a.before_session, &a.refused, &a.gaps), (1, &None, &vec![]));
        // The scheduler planned from the profile the recorder's core wrote, value for value.
        let m = &nodes.models.scheduler;
        let written = Profile::load(&root.join(&a.file), &m.joint_names, m.limb_length()).unwrap();
        let state = agree_rl_scheduler::progress::PatientState::load(
            &root.join("patient_01").join("scheduler"),
            "patient_01",
        )
        .unwrap()
        .unwrap();
        assert_eq!(state.profile, written);
        // The therapy session's virtual patient: external rotation ends near 5 deg, not the
        // case study's 79.
        let rotation = &a.measured["shoulder_rotation"];
        assert!((rotation.max_deg - 5.0).abs() < 3.0, "{rotation:?}");
        // Every impedance command of the session was inside the measured range.
        let day = &patient.sessions[0];
        assert_eq!(
            (day.failure.as_deref(), day.scheduled, day.completed),
            (None, 3, 3)
        );
        assert!(day.commands > 10_000, "{}", day.commands);
        assert_eq!((day.commands_outside, day.commands_unchecked), (0, 0));
        let md = std::fs::read_to_string(root.join("course.md")).unwrap();
        assert!(md.contains("## Assessments") && md.contains("`patient_01/assessment_01.yaml`"));
        let _ = std::fs::remove_dir_all(&root);
    }
}

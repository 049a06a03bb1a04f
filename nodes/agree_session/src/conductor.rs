//! The session's script as a state machine on plain messages: teaching (the recorder and the
//! simulator's therapist), learning, the learned exercise, then the scheduler's exercises one at a
//! time, then closing. It decides when a scheduled exercise may start (the operator's approval:
//! the player only plays what the conductor forwards) and when the session is over.

use crate::config::Script;
use crate::session_log::{
    rel, CommandCheck, ExerciseKind, ExerciseRecord, LadderPoint, PhaseRecord, ProfileRecord,
    SessionLog, TargetRecord,
};
use agree_msgs::agree_msgs::msg::{
    DemonstrationSet, ExerciseOutcome, ExerciseTarget, LearnedTrajectory, PatientProfile,
};
use agree_msgs::trajectory_msgs::msg::JointTrajectory;

/// Where the session is, with what only that phase needs.
#[derive(Debug, Clone, PartialEq)]
pub enum Phase {
    Assessment,
    Teaching,
    Learning,
    /// The player plays the learned trajectory, since `started_s`.
    LearnedExercise {
        started_s: f64,
    },
    /// The scheduler's exercises, one at a time: the next is approved after `rest_until_s`,
    /// and `in_flight` waits for its outcome.
    Scheduled {
        rest_until_s: f64,
        in_flight: Option<InFlight>,
    },
    /// Waiting, since `since_s`, for the ladder's last move and the learner's comparison.
    Closing {
        since_s: f64,
    },
    Done,
}

impl Phase {
    pub fn name(&self) -> &'static str {
        match self {
            Phase::Assessment => "assessment (the patient's range and speed, in transparent mode)",
            Phase::Teaching => "teaching (demonstrations in transparent mode)",
            Phase::Learning => "learning",
            Phase::LearnedExercise { .. } => "learned exercise",
            Phase::Scheduled { .. } => "scheduled exercises",
            Phase::Closing { .. } => "closing",
            Phase::Done => "done",
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub enum Input {
    Demonstrations(DemonstrationSet),
    Learned(LearnedTrajectory),
    Target(ExerciseTarget),
    Planned(JointTrajectory),
    Outcome(ExerciseOutcome),
    Profile(PatientProfile),
    /// The learner's comparison arrived (rows are in the log already).
    ComparisonReady,
    /// The learner reports on /diagnostics that it could not learn (its task `failed`), in a
    /// report made at `at_s` (session time).
    LearnerFailed {
        message: String,
        at_s: f64,
    },
}

/// A learner's report is about this session's demonstrations only if made this long after they
/// were sent: one made before the learner had them still shows its previous task.
pub const LEARNER_REPORT_LAG_S: f64 = 0.5;

/// Whether a /diagnostics status is the learner's task check (`NODE: learner`) in its `failed`
/// state: the learner could not learn the last set it was sent.
pub fn learner_failed(s: &agree_msgs::diagnostic_msgs::msg::DiagnosticStatus) -> bool {
    let check = format!(": {}", agree_hmm_learner::CHECK);
    s.name.ends_with(&check)
        && s.values
            .iter()
            .any(|v| v.key == "state" && v.value == "failed")
}

#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    /// Forward this planned trajectory to the player.
    Approve(JointTrajectory),
    /// The session is over (the log says whether it ran to its end).
    Finish,
}

/// A scheduled exercise on its way: approved, waiting for its outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct InFlight {
    target: ExerciseTarget,
    approved_s: f64,
    /// The plan's own duration, s: the outcome is due after it (and the player's soft start).
    duration_s: f64,
}

pub struct Conductor {
    script: Script,
    pub phase: Phase,
    phase_start_s: f64,
    /// When teaching began: `timeout_s` counts from it.
    teaching_start_s: f64,
    /// The approved plans' durations so far, s: the session's time beyond `timeout_s` (each
    /// exercise has its own timeout), so a slow patient's longer exercises are not cut off.
    approved_play_s: f64,
    pub log: SessionLog,
    /// The latest target and plan from the scheduler (a plan is played only with its target:
    /// both carry the same stamp).
    target: Option<ExerciseTarget>,
    plan: Option<JointTrajectory>,
    /// Stamp of the last plan approved: the same plan delivered again is not played twice.
    last_approved_ns: Option<i64>,
    /// Stamp of the last scheduled exercise's target: the first later target is where its
    /// outcome moved the patient.
    last_played_target_ns: Option<i64>,
    comparison_ready: bool,
    /// The scheduler's latest plan in this session was empty: its ladder has no target.
    empty_ladder: bool,
    /// Messages that arrived before the phase they belong to (topics are not ordered with
    /// each other: the player may reject a learned trajectory before the conductor sees it).
    pending: Vec<Input>,
}

impl Conductor {
    /// `started_unix_ns`: the session's start on the clock the nodes stamp with.
    pub fn new(script: Script, started_unix_ns: i64) -> Conductor {
        Conductor {
            phase: if script.assessment {
                Phase::Assessment
            } else {
                Phase::Teaching
            },
            script,
            teaching_start_s: 0.0,
            approved_play_s: 0.0,
            phase_start_s: 0.0,
            log: SessionLog {
                started_unix_ns,
                ..Default::default()
            },
            target: None,
            plan: None,
            last_approved_ns: None,
            last_played_target_ns: None,
            comparison_ready: false,
            empty_ladder: false,
            pending: Vec::new(),
        }
    }

    fn enter(&mut self, phase: Phase, now_s: f64) {
        if std::mem::discriminant(&phase) == std::mem::discriminant(&self.phase) {
            return;
        }
        self.log.phases.push(PhaseRecord {
            name: self.phase.name().to_string(),
            start_s: self.phase_start_s,
            end_s: now_s,
        });
        tracing::info!(
            "session: {} done after {:.1} s; next: {}",
            self.phase.name(),
            now_s - self.phase_start_s,
            phase.name()
        );
        if phase == Phase::Teaching {
            self.teaching_start_s = now_s;
        }
        self.phase = phase;
        self.phase_start_s = now_s;
    }

    /// The scheduled exercises done so far: the ones in the log.
    fn scheduled_done(&self) -> u32 {
        let scheduled = self.log.exercises.iter();
        scheduled
            .filter(|e| e.kind == ExerciseKind::Scheduled)
            .count() as u32
    }

    fn finish(&mut self, now_s: f64, failure: Option<String>) -> Vec<Action> {
        if let Some(f) = &failure {
            tracing::error!("session: {f}");
        }
        self.log.failure = failure;
        self.log.ended_s = now_s;
        self.enter(Phase::Done, now_s);
        vec![Action::Finish]
    }

    /// The session is over (finished, or stopped from outside at `now_s`): the independent
    /// check of every impedance command goes into the log, and a range violation, or commands
    /// none of which could be checked, fail a session that had not failed already.
    pub fn close(&mut self, commands: CommandCheck, now_s: f64) {
        if self.phase != Phase::Done {
            self.log.failure = Some(format!("stopped during {}", self.phase.name()));
            self.log.ended_s = now_s;
        }
        if self.log.failure.is_none() {
            if commands.outside > 0 {
                self.log.failure = Some(format!(
                    "{} impedance command(s) outside the patient's range (first: {})",
                    commands.outside,
                    commands.first_violation.as_deref().unwrap_or("?")
                ));
            } else if commands.commands > 0 && commands.unchecked == commands.commands {
                self.log.failure =
                    Some("no impedance command could be checked against a profile".into());
            }
        }
        self.log.commands = commands;
    }

    fn after_learned_exercise(&mut self, now_s: f64) {
        if self.script.scheduled_exercises == 0 {
            self.enter(Phase::Closing { since_s: now_s }, now_s);
        } else {
            let rest_until_s = now_s + self.script.rest_between_s;
            let next = Phase::Scheduled {
                rest_until_s,
                in_flight: None,
            };
            self.enter(next, now_s);
        }
    }

    pub fn on_input(&mut self, input: Input, now_s: f64) -> Vec<Action> {
        let before = std::mem::discriminant(&self.phase);
        let mut actions = self.handle(input, now_s);
        if std::mem::discriminant(&self.phase) != before && !self.pending.is_empty() {
            for i in std::mem::take(&mut self.pending) {
                actions.extend(self.on_input(i, now_s));
            }
        }
        actions
    }

    fn handle(&mut self, input: Input, now_s: f64) -> Vec<Action> {
        if self.phase == Phase::Done {
            return Vec::new();
        }
        match input {
            Input::Demonstrations(set) => {
                if self.phase == Phase::Assessment {
                    self.pending.push(Input::Demonstrations(set));
                    return Vec::new();
                }
                if self.phase != Phase::Teaching {
                    tracing::warn!(
                        "session: a second DemonstrationSet ({}): not used",
                        set.exercise
                    );
                    return Vec::new();
                }
                let n = set.demonstrations.len() as u32;
                self.log.set_demonstrations(&set, now_s);
                if n < self.script.demonstrations {
                    return self.finish(
                        now_s,
                        Some(format!(
                            "the recorder sent {n} demonstrations, the script needs {}",
                            self.script.demonstrations
                        )),
                    );
                }
                self.enter(Phase::Learning, now_s);
            }
            Input::Learned(m) => {
                // A learned trajectory latched from an earlier session is not this one's.
                if m.header.stamp.to_nanos() < self.log.started_unix_ns {
                    return Vec::new();
                }
                if matches!(self.phase, Phase::Assessment | Phase::Teaching) {
                    self.pending.push(Input::Learned(m));
                    return Vec::new();
                }
                if self.phase != Phase::Learning {
                    return Vec::new();
                }
                self.log.set_learned(&m);
                if self.script.play_learned {
                    // The player plays every fresh learned trajectory on its own.
                    self.enter(Phase::LearnedExercise { started_s: now_s }, now_s);
                } else {
                    self.after_learned_exercise(now_s);
                }
            }
            Input::LearnerFailed { message, at_s } => {
                if self.phase == Phase::Learning
                    && at_s >= self.phase_start_s + LEARNER_REPORT_LAG_S
                {
                    // No learned exercise will come: waiting out the timeout says less.
                    return self.finish(
                        now_s,
                        Some(format!(
                            "the learner did not learn the demonstrations: {message}"
                        )),
                    );
                }
            }
            Input::Target(t) => {
                if self.log.patient_id.is_empty() {
                    self.log.patient_id = t.patient_id.clone();
                }
                self.log.ladder.push(LadderPoint {
                    t_s: now_s,
                    level: t.level,
                    level_count: t.level_count,
                    target_id: t.target_id,
                });
                self.target = Some(t);
                self.note_level_after();
            }
            Input::Planned(p) => {
                let stamp = p.header.stamp.to_nanos();
                if self.last_approved_ns.is_some_and(|a| stamp <= a) {
                    return Vec::new();
                }
                // An empty plan is the scheduler's word that it planned no target (a latched
                // one from before the session is not this patient's today).
                self.empty_ladder = p.points.is_empty() && stamp >= self.log.started_unix_ns;
                self.plan = (!p.points.is_empty()).then_some(p);
            }
            Input::Profile(p) => {
                let record = ProfileRecord::of(&p, now_s);
                if !self
                    .log
                    .profiles
                    .last()
                    .is_some_and(|r| r.same_values(&record))
                {
                    self.log.profiles.push(record.clone());
                }
                if self.phase == Phase::Assessment {
                    // The recorder's measured profile ends the assessment.
                    let unmeasured = record.unmeasured();
                    if !unmeasured.is_empty() {
                        let why = format!(
                            "the assessment measured no range for {}: no ladder without it",
                            unmeasured.join(", ")
                        );
                        self.log.assessed = Some(record);
                        return self.finish(now_s, Some(why));
                    }
                    self.log.patient_id = p.patient_id.clone();
                    self.log.assessed = Some(record);
                    self.enter(Phase::Teaching, now_s);
                }
                if self.log.patient_id.is_empty() {
                    self.log.patient_id = p.patient_id;
                }
            }
            Input::ComparisonReady => self.comparison_ready = true,
            Input::Outcome(o) => return self.on_outcome(o, now_s),
        }
        self.tick(now_s)
    }

    fn on_outcome(&mut self, o: ExerciseOutcome, now_s: f64) -> Vec<Action> {
        match &mut self.phase {
            Phase::LearnedExercise { started_s }
                if self.log.learned.as_ref().map(|l| &l.exercise) == Some(&o.exercise) =>
            {
                let started = *started_s;
                self.log.exercises.push(ExerciseRecord::new(
                    ExerciseKind::Learned,
                    None,
                    started,
                    now_s,
                    &o,
                ));
                self.after_learned_exercise(now_s);
            }
            // The learned exercise's outcome before the learned trajectory reached us.
            Phase::Teaching | Phase::Learning
                if o.header.stamp.to_nanos() >= self.log.started_unix_ns
                    && self.script.play_learned =>
            {
                self.pending.push(Input::Outcome(o));
                return Vec::new();
            }
            Phase::Scheduled {
                rest_until_s,
                in_flight,
            } => {
                let Some(f) = in_flight else {
                    return Vec::new();
                };
                if o.exercise != f.target.exercise || o.target_id != f.target.target_id {
                    return Vec::new();
                }
                let f = in_flight.take().expect("checked");
                *rest_until_s = now_s + self.script.rest_between_s;
                self.log.exercises.push(ExerciseRecord::new(
                    ExerciseKind::Scheduled,
                    Some(TargetRecord::from_msg(&f.target)),
                    f.approved_s,
                    now_s,
                    &o,
                ));
                self.last_played_target_ns = Some(f.target.header.stamp.to_nanos());
                // The scheduler's answer may have come first (another topic).
                self.note_level_after();
                if self.scheduled_done() >= self.script.scheduled_exercises {
                    self.enter(Phase::Closing { since_s: now_s }, now_s);
                }
            }
            _ => {}
        }
        self.tick(now_s)
    }

    /// Time-driven steps: approving the next exercise after the rest, closing, the timeout.
    pub fn tick(&mut self, now_s: f64) -> Vec<Action> {
        if self.phase == Phase::Done {
            return Vec::new();
        }
        if self.phase == Phase::Assessment && now_s > self.script.assessment_timeout_s {
            let why = format!(
                "no measured profile within {:.0} s: the assessment did not end",
                self.script.assessment_timeout_s
            );
            return self.finish(now_s, Some(why));
        }
        let deadline_s = self.teaching_start_s + self.script.timeout_s + self.approved_play_s;
        if self.phase != Phase::Assessment && now_s > deadline_s {
            let why = format!(
                "timed out after {:.0} s ({:.0} s and the approved plans' {:.0} s) in {} ({} of \
                 {} scheduled exercises done)",
                now_s - self.teaching_start_s,
                self.script.timeout_s,
                self.approved_play_s,
                self.phase.name(),
                self.scheduled_done(),
                self.script.scheduled_exercises
            );
            return self.finish(now_s, Some(why));
        }
        if let Phase::Scheduled {
            in_flight: Some(f), ..
        } = &self.phase
        {
            let due = f.approved_s + f.duration_s + self.script.exercise_timeout_s;
            if now_s > due {
                let why = format!(
                    "no outcome for target {} {:.0} s after its approval (a {:.1} s plan)",
                    f.target.target_id,
                    now_s - f.approved_s,
                    f.duration_s
                );
                return self.finish(now_s, Some(why));
            }
        }
        let idle = matches!(
            self.phase,
            Phase::Scheduled {
                in_flight: None,
                ..
            }
        );
        if idle && self.empty_ladder {
            let why = format!(
                "the scheduler planned no target for this patient's profile: its ladder is empty \
                 ({} of {} scheduled exercises done; its log names each target it left off and why)",
                self.scheduled_done(),
                self.script.scheduled_exercises
            );
            return self.finish(now_s, Some(why));
        }
        let done = self.scheduled_done();
        match &mut self.phase {
            Phase::Scheduled {
                rest_until_s,
                in_flight: in_flight @ None,
            } if now_s >= *rest_until_s => {
                let (Some(t), Some(p)) = (&self.target, &self.plan) else {
                    return Vec::new();
                };
                if t.header.stamp != p.header.stamp {
                    return Vec::new();
                }
                let plan = self.plan.take().expect("checked");
                self.last_approved_ns = Some(plan.header.stamp.to_nanos());
                let duration_s = plan
                    .points
                    .last()
                    .map_or(0.0, |p| p.time_from_start.to_secs_f64());
                tracing::info!(
                    "session: exercise {} of {}: target {} (level {} of {})",
                    done + 1,
                    self.script.scheduled_exercises,
                    t.target_id,
                    t.level,
                    t.level_count
                );
                *in_flight = Some(InFlight {
                    target: t.clone(),
                    approved_s: now_s,
                    duration_s,
                });
                self.approved_play_s += duration_s;
                vec![Action::Approve(plan)]
            }
            Phase::Closing { since_s } => {
                let level_known =
                    self.log.exercises.last().is_none_or(|e| {
                        e.kind != ExerciseKind::Scheduled || e.level_after.is_some()
                    });
                let waited = now_s - *since_s;
                let comparison = self.comparison_ready || waited >= self.script.comparison_wait_s;
                let reported = waited >= self.script.health_wait_s;
                if (level_known || waited >= self.script.closing_wait_s) && comparison && reported {
                    // No wait: none was expected (a course without the comparison).
                    if !self.comparison_ready && self.script.comparison_wait_s > 0.0 {
                        tracing::warn!("session: the learner's comparison did not arrive");
                    }
                    let moved = self
                        .log
                        .exercises
                        .iter()
                        .any(|e| e.result != ExerciseOutcome::RESULT_REJECTED);
                    let failure = (!self.log.exercises.is_empty() && !moved)
                        .then(|| "every exercise was rejected: nothing moved".to_string());
                    return self.finish(now_s, failure);
                }
                Vec::new()
            }
            _ => Vec::new(),
        }
    }

    /// The level of the first target stamped after the last played one, on that exercise.
    fn note_level_after(&mut self) {
        let (Some(played), Some(t)) = (self.last_played_target_ns, &self.target) else {
            return;
        };
        if t.header.stamp.to_nanos() <= played {
            return;
        }
        if let Some(last) = self.log.exercises.last_mut() {
            if last.kind == ExerciseKind::Scheduled && last.level_after.is_none() {
                last.level_after = Some(t.level);
            }
        }
    }

    /// Seconds since the session start for a stamp on the nodes' clock.
    pub fn since_start(&self, stamp_ns: i64) -> f64 {
        rel(stamp_ns, self.log.started_unix_ns)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use agree_msgs::agree_msgs::msg::Demonstration;
    use agree_msgs::builtin_interfaces::msg::Time;
    use agree_msgs::std_msgs::msg::Header;
    use agree_msgs::trajectory_msgs::msg::JointTrajectoryPoint;

    const T0: i64 = 1_000_000_000_000;

    fn stamp(s: f64) -> Header {
        Header {
            stamp: Time::from_nanos(T0 + (s * 1e9) as i64),
            frame_id: String::new(),
        }
    }

    fn script(scheduled: u32) -> Script {
        Script {
            scheduled_exercises: scheduled,
            comparison_wait_s: 5.0,
            ..crate::config::NODE_INFO
                .params_with::<crate::config::SessionParams>(&[])
                .expect("config/session.yaml resolves (tested)")
                .script()
        }
    }

    fn demos(n: usize) -> DemonstrationSet {
        DemonstrationSet {
            exercise: "reach_table".into(),
            demonstrations: (0..n)
                .map(|i| Demonstration {
                    header: stamp(1.0 + 4.0 * i as f64),
                    repetition: i as u32 + 1,
                    joint_names: vec!["j".into()],
                    sample_time: vec![0.0, 3.0],
                    position: vec![0.0, 1.0],
                    ..Default::default()
                })
                .collect(),
            ..Default::default()
        }
    }

    fn learned(s: f64) -> LearnedTrajectory {
        LearnedTrajectory {
            header: stamp(s),
            exercise: "reach_table".into(),
            method: "hmm".into(),
            ..Default::default()
        }
    }

    fn target(s: f64, id: u32, level: u32) -> ExerciseTarget {
        ExerciseTarget {
            header: stamp(s),
            patient_id: "p".into(),
            exercise: "reach_target".into(),
            target_id: id,
            level,
            level_count: 55,
            ..Default::default()
        }
    }

    fn plan(s: f64) -> JointTrajectory {
        JointTrajectory {
            header: stamp(s),
            joint_names: vec!["j".into()],
            points: vec![JointTrajectoryPoint::default()],
        }
    }

    fn outcome(exercise: &str, id: u32, result: u8) -> ExerciseOutcome {
        ExerciseOutcome {
            exercise: exercise.into(),
            target_id: id,
            result,
            ..Default::default()
        }
    }

    /// Why the session ended early (a test's conductor must have failed).
    fn failure(c: &Conductor) -> &str {
        c.log.failure.as_deref().expect("the session failed")
    }

    #[test]
    fn the_learners_failed_task_is_told_from_its_other_reports() {
        use agree_runtime::health::{task, Task};
        let node = "/agree_hmm_learner";
        let check = agree_hmm_learner::CHECK;
        let failed = task(&Task::Failed("reach_table: not learned".into()), 3.0);
        assert!(learner_failed(&failed.status(node, check)));
        for other in [Task::Done("learned".into()), Task::Waiting("a set".into())] {
            assert!(!learner_failed(&task(&other, 3.0).status(node, check)));
        }
        // Another node's failed task is not the learner's.
        assert!(!learner_failed(
            &failed.status("/therapy_session", "session")
        ));
    }

    #[test]
    fn a_learner_that_cannot_learn_ends_the_session_with_its_reason() {
        let failed = |at_s: f64| Input::LearnerFailed {
            message: "reach_table: 2 demonstrations not learned: no majority".into(),
            at_s,
        };
        let mut c = Conductor::new(script(1), T0);
        // While teaching, and in a report made before the learner had this set: not this one.
        c.on_input(failed(10.0), 10.0);
        assert_eq!(c.phase, Phase::Teaching);
        c.on_input(Input::Demonstrations(demos(5)), 21.0);
        assert_eq!(c.phase, Phase::Learning);
        assert!(c.on_input(failed(21.2), 21.6).is_empty());
        assert_eq!(c.phase, Phase::Learning);
        assert_eq!(c.on_input(failed(22.0), 22.1), vec![Action::Finish]);
        assert_eq!(c.phase, Phase::Done);
        let why = failure(&c);
        assert!(
            why.starts_with("the learner did not learn the demonstrations: reach_table: 2"),
            "{why}"
        );
        assert_eq!(c.log.ended_s, 22.1);
    }

    #[test]
    fn the_script_runs_teaching_learning_learned_then_scheduled_exercises() {
        let mut c = Conductor::new(script(2), T0);
        // The scheduler is ready early; nothing is approved while teaching.
        assert!(c.on_input(Input::Target(target(2.0, 7, 0)), 2.0).is_empty());
        assert!(c.on_input(Input::Planned(plan(2.0)), 2.0).is_empty());
        // A latched learned trajectory from before the session is not this session's.
        c.on_input(Input::Learned(learned(-5.0)), 3.0);
        assert_eq!(c.phase, Phase::Teaching);
        c.on_input(Input::Demonstrations(demos(5)), 21.0);
        assert_eq!(c.phase, Phase::Learning);
        assert_eq!(c.log.last_demo_end_s(), Some(20.0));
        c.on_input(Input::Learned(learned(21.3)), 21.3);
        assert!(matches!(c.phase, Phase::LearnedExercise { .. }));
        // The scheduler's outcome of its own exercise is not the learned one's.
        c.on_input(Input::Outcome(outcome("reach_target", 7, 0)), 25.0);
        assert!(matches!(c.phase, Phase::LearnedExercise { .. }));
        c.on_input(Input::Outcome(outcome("reach_table", 0, 0)), 27.0);
        assert!(matches!(c.phase, Phase::Scheduled { .. }));
        // The patient rests first.
        assert!(c.tick(27.5).is_empty());
        let a = c.tick(28.0);
        assert_eq!(a, vec![Action::Approve(plan(2.0))]);
        // Nothing more until its outcome; an outcome for another target is not it.
        assert!(c.tick(29.0).is_empty());
        c.on_input(Input::Outcome(outcome("reach_target", 3, 0)), 30.0);
        assert_eq!(c.log.exercises.len(), 1);
        c.on_input(Input::Outcome(outcome("reach_target", 7, 0)), 31.0);
        assert_eq!(c.log.exercises.len(), 2);
        // The scheduler moves the patient up: target then plan with one stamp.
        c.on_input(Input::Target(target(31.1, 9, 1)), 31.1);
        assert_eq!(c.log.exercises[1].level_after, Some(1));
        assert!(c.tick(32.5).is_empty(), "no plan for the new target yet");
        let a = c.on_input(Input::Planned(plan(31.1)), 32.6);
        assert!(matches!(a[..], [Action::Approve(_)]));
        c.on_input(
            Input::Outcome(outcome(
                "reach_target",
                9,
                ExerciseOutcome::RESULT_ABORTED_TORQUE,
            )),
            35.0,
        );
        assert!(matches!(c.phase, Phase::Closing { .. }));
        c.on_input(Input::Target(target(35.1, 7, 0)), 35.1);
        c.on_input(Input::Planned(plan(35.1)), 35.1);
        assert!(c.tick(35.2).is_empty(), "waiting for the comparison");
        // The comparison in, and the nodes' last reports (health_wait_s after the outcome).
        assert_eq!(
            c.on_input(Input::ComparisonReady, 36.6),
            vec![Action::Finish]
        );
        assert_eq!(c.phase, Phase::Done);
        assert!(c.log.failure.is_none());
        let levels: Vec<u32> = c.log.ladder.iter().map(|p| p.level).collect();
        assert_eq!(levels, [0, 1, 0]);
        assert_eq!(c.log.progression_steps(), 2);
        assert_eq!(c.log.exercises[2].level_after, Some(0));
        let names: Vec<&str> = c.log.phases.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(names.len(), 5, "{names:?}");
    }

    #[test]
    fn messages_ahead_of_their_phase_wait_for_it() {
        let mut c = Conductor::new(script(1), T0);
        // The player rejected the learned trajectory before the conductor saw it, which came
        // before the demonstrations.
        let mut rejected = outcome("reach_table", 0, ExerciseOutcome::RESULT_REJECTED);
        rejected.header = stamp(21.5);
        c.on_input(Input::Outcome(rejected), 21.5);
        c.on_input(Input::Learned(learned(21.3)), 21.6);
        assert_eq!(c.phase, Phase::Teaching);
        c.on_input(Input::Demonstrations(demos(5)), 21.7);
        assert!(matches!(c.phase, Phase::Scheduled { .. }));
        assert_eq!(c.log.exercises.len(), 1);
        assert_eq!(c.log.exercises[0].result, ExerciseOutcome::RESULT_REJECTED);
    }

    /// The scheduler's word that its ladder is empty, stamped at `s`.
    fn empty_plan(s: f64) -> JointTrajectory {
        JointTrajectory {
            points: Vec::new(),
            ..plan(s)
        }
    }

    /// Teaching (five demonstrations) and a learned exercise the player rejected, by 21.7 s: what
    /// the conductor does next.
    fn teach(c: &mut Conductor) -> Vec<Action> {
        let mut rejected = outcome("reach_table", 0, ExerciseOutcome::RESULT_REJECTED);
        rejected.header = stamp(21.5);
        c.on_input(Input::Outcome(rejected), 21.5);
        c.on_input(Input::Learned(learned(21.3)), 21.6);
        c.on_input(Input::Demonstrations(demos(5)), 21.7)
    }

    #[test]
    fn an_empty_ladder_ends_the_session_when_its_exercises_are_due_saying_so() {
        let mut c = Conductor::new(script(2), T0);
        // Latched from an earlier session: not today's word.
        c.on_input(Input::Planned(empty_plan(-5.0)), 0.5);
        // Announced while the therapist teaches: the teaching and learning still happen.
        c.on_input(Input::Planned(empty_plan(1.0)), 1.0);
        assert_eq!(c.phase, Phase::Teaching);
        assert_eq!(teach(&mut c), vec![Action::Finish]);
        let f = c.log.failure.clone().unwrap();
        assert!(
            f.contains("planned no target") && f.contains("0 of 2"),
            "{f}"
        );
        // A plan after it is a ladder again.
        let mut c = Conductor::new(script(1), T0);
        c.on_input(Input::Planned(empty_plan(1.0)), 1.0);
        c.on_input(Input::Target(target(2.0, 7, 0)), 2.0);
        c.on_input(Input::Planned(plan(2.0)), 2.0);
        teach(&mut c);
        assert!(matches!(c.phase, Phase::Scheduled { .. }));
        let a = c.tick(21.7 + c.script.rest_between_s + 0.1);
        assert!(matches!(a[..], [Action::Approve(_)]), "{a:?}");
    }

    #[test]
    fn too_few_demonstrations_or_no_progress_end_the_session_with_the_reason() {
        let mut c = Conductor::new(script(1), T0);
        assert_eq!(
            c.on_input(Input::Demonstrations(demos(3)), 15.0),
            vec![Action::Finish]
        );
        assert!(failure(&c).contains("3 demonstrations"), "{}", failure(&c));
        let mut c = Conductor::new(script(1), T0);
        c.on_input(Input::Demonstrations(demos(5)), 21.0);
        assert!(c.tick(100.0).is_empty());
        assert_eq!(c.tick(171.0), vec![Action::Finish]);
        let f = c.log.failure.clone().unwrap();
        assert!(f.contains("learning") && f.contains("0 of 1"), "{f}");
        // Nothing happens after the end.
        assert!(c.on_input(Input::Learned(learned(22.0)), 172.0).is_empty());
    }

    fn profile(max_rotation: f64) -> PatientProfile {
        PatientProfile {
            patient_id: "p".into(),
            joint_names: vec!["j".into(), "shoulder_rotation".into()],
            min_position: vec![-1.0, -0.8],
            max_position: vec![1.0, max_rotation],
            max_hand_speed: 0.7,
            ..Default::default()
        }
    }

    fn assessing() -> Conductor {
        let script = Script {
            assessment: true,
            ..script(2)
        };
        Conductor::new(script, T0)
    }

    #[test]
    fn a_session_begun_with_the_assessment_teaches_once_the_profile_is_measured() {
        let mut c = assessing();
        assert_eq!(c.phase, Phase::Assessment);
        // The assessment takes longer than a whole session's timeout: its wait is its own.
        let late = c.script.timeout_s + 50.0;
        assert!(c.tick(late).is_empty());
        // Demonstrations that come early wait for the teaching phase.
        c.on_input(Input::Demonstrations(demos(5)), late + 1.0);
        assert_eq!(c.phase, Phase::Assessment);
        c.on_input(Input::Profile(profile(0.1)), late + 2.0);
        assert_eq!(c.phase, Phase::Learning);
        assert_eq!(
            c.log.assessed.as_ref().unwrap().max_deg[1],
            0.1f64.to_degrees()
        );
        // The scheduler's copy of the same profile is not recorded twice.
        c.on_input(Input::Profile(profile(0.1)), late + 3.0);
        assert_eq!(c.log.profiles.len(), 1);
        // timeout_s counts from teaching.
        assert!(c.tick(late + 2.0 + c.script.timeout_s - 1.0).is_empty());
        assert_eq!(
            c.tick(late + 3.0 + c.script.timeout_s),
            vec![Action::Finish]
        );

        // A joint without a range ends the session before any exercise, by name.
        let mut c = assessing();
        let a = c.on_input(Input::Profile(profile(f64::NAN)), 90.0);
        assert_eq!(a, vec![Action::Finish]);
        assert_eq!(
            c.log.failure.as_deref(),
            Some("the assessment measured no range for shoulder_rotation: no ladder without it")
        );
        // No profile at all: the assessment's own timeout.
        let mut c = assessing();
        assert_eq!(
            c.tick(c.script.assessment_timeout_s + 1.0),
            vec![Action::Finish]
        );
        assert!(
            failure(&c).starts_with("no measured profile within"),
            "{}",
            failure(&c)
        );
    }

    #[test]
    fn a_plan_is_approved_once_and_a_missing_outcome_ends_the_session() {
        let mut c = Conductor::new(script(3), T0);
        c.on_input(Input::Target(target(2.0, 7, 0)), 2.0);
        c.on_input(Input::Planned(plan(2.0)), 2.0);
        c.on_input(Input::Demonstrations(demos(5)), 21.0);
        c.on_input(Input::Learned(learned(21.3)), 21.3);
        c.on_input(Input::Outcome(outcome("reach_table", 0, 0)), 27.0);
        assert!(matches!(c.tick(28.0)[..], [Action::Approve(_)]));
        // The scheduler answers before the outcome arrives (another topic).
        c.on_input(Input::Target(target(31.0, 9, 1)), 31.0);
        c.on_input(Input::Outcome(outcome("reach_target", 7, 0)), 31.1);
        assert_eq!(c.log.exercises[1].level_after, Some(1));
        // The played plan delivered again is not played twice.
        c.on_input(Input::Planned(plan(2.0)), 31.2);
        assert!(c.tick(33.0).is_empty());
        let a = c.on_input(Input::Planned(plan(31.0)), 33.0);
        assert!(matches!(a[..], [Action::Approve(_)]));
        // No outcome: the session ends when it is overdue, naming the target.
        assert!(c.tick(60.0).is_empty());
        assert_eq!(c.tick(63.2), vec![Action::Finish]);
        assert!(
            failure(&c).contains("no outcome for target 9"),
            "{}",
            failure(&c)
        );
    }

    /// A slow patient's long exercises are not cut off by the session's timeout: it counts
    /// beyond the approved plans' durations, and a stuck session still ends, saying so.
    #[test]
    fn the_session_timeout_leaves_the_approved_plans_their_time() {
        let mut sc = script(3);
        sc.exercise_timeout_s = 1000.0;
        let timeout = sc.timeout_s;
        let mut c = Conductor::new(sc, T0);
        let mut long = plan(2.0);
        long.points[0].time_from_start = agree_msgs::builtin_interfaces::msg::Duration {
            sec: 40,
            nanosec: 0,
        };
        c.on_input(Input::Target(target(2.0, 7, 0)), 2.0);
        c.on_input(Input::Planned(long), 2.0);
        c.on_input(Input::Demonstrations(demos(5)), 21.0);
        c.on_input(Input::Learned(learned(21.3)), 21.3);
        c.on_input(Input::Outcome(outcome("reach_table", 0, 0)), 27.0);
        assert!(matches!(c.tick(28.0)[..], [Action::Approve(_)]));
        assert!(c.tick(timeout + 39.0).is_empty(), "{:?}", c.log.failure);
        assert_eq!(c.tick(timeout + 41.0), vec![Action::Finish]);
        assert!(
            failure(&c).contains(&format!(
                "({timeout:.0} s and the approved plans' 40 s) in scheduled exercises (0 of 3"
            )),
            "{}",
            failure(&c)
        );
    }

    #[test]
    fn a_session_where_nothing_moved_fails() {
        let mut c = Conductor::new(script(0), T0);
        c.on_input(Input::Demonstrations(demos(5)), 21.0);
        c.on_input(Input::Learned(learned(21.3)), 21.3);
        let rejected = outcome("reach_table", 0, ExerciseOutcome::RESULT_REJECTED);
        c.on_input(Input::Outcome(rejected), 21.4);
        c.on_input(Input::ComparisonReady, 23.0);
        assert!(failure(&c).contains("rejected"), "{}", failure(&c));
    }

    #[test]
    fn after_the_last_exercise_every_node_reports_once_more() {
        let mut c = Conductor::new(script(1), T0);
        c.on_input(Input::Target(target(2.0, 7, 0)), 2.0);
        c.on_input(Input::Planned(plan(2.0)), 2.0);
        c.on_input(Input::Demonstrations(demos(5)), 21.0);
        c.on_input(Input::Learned(learned(21.3)), 21.3);
        c.on_input(Input::ComparisonReady, 21.4);
        c.on_input(Input::Outcome(outcome("reach_table", 0, 0)), 27.0);
        assert!(matches!(c.tick(28.0)[..], [Action::Approve(_)]));
        c.on_input(Input::Target(target(31.0, 9, 1)), 31.0);
        c.on_input(Input::Outcome(outcome("reach_target", 7, 0)), 31.1);
        // The level is known and the comparison in: only the health wait is left.
        assert!(matches!(c.phase, Phase::Closing { .. }));
        assert!(c.tick(31.1 + c.script.health_wait_s - 0.01).is_empty());
        assert_eq!(
            c.tick(31.1 + c.script.health_wait_s + 0.01),
            vec![Action::Finish]
        );
        assert!(c.log.failure.is_none());
    }

    #[test]
    fn without_the_comparison_the_session_closes_after_its_wait() {
        let mut c = Conductor::new(
            Script {
                play_learned: false,
                ..script(0)
            },
            T0,
        );
        c.on_input(Input::Demonstrations(demos(5)), 21.0);
        c.on_input(Input::Learned(learned(21.3)), 21.3);
        assert!(matches!(c.phase, Phase::Closing { .. }));
        assert!(c.tick(26.0).is_empty());
        assert_eq!(c.tick(26.4), vec![Action::Finish]);
        assert!(c.log.failure.is_none());
    }
}

//! One therapy session in one thread, on a simulated clock: the simulator, the recorder's
//! teaching, the learner, the scheduler, the player and the conductor, each through the library
//! code its node runs, in one 1 kHz loop. What a node publishes reaches the others in the same
//! cycle; what reaches the device takes effect at its next step, as over DDS.

use super::nodes::Nodes;
use crate::conductor::{Action, Conductor, Input};
use crate::session_log::{comparison_rows, CommandCheck, SessionLog};
use agree_exo_sim::sim::Simulation;
use agree_hmm_learner::online::{demos_of, learn_set, learned_message, write_outputs};
use agree_hmm_learner::report::Comparison;
use agree_impedance_player::cycle::Device;
use agree_impedance_player::job::{command, Job};
use agree_impedance_player::playback::{Effect, Inputs, Offer, Playback};
use agree_impedance_player::player::Measured;
use agree_model::ArmModel;
use agree_msgs::agree_msgs::msg::{
    DemonstrationSet, ExerciseOutcome, ExerciseTarget, ExoStatus, ExoStatusMode, ImpedanceCommand,
    ModeCommandMode, PatientProfile,
};
use agree_msgs::builtin_interfaces::msg::Time;
use agree_msgs::std_msgs::msg::Header;
use agree_recorder::session::{Effect as RecorderEffect, Session as Recorder};
use agree_rl_scheduler::progress::Why;
use agree_rl_scheduler::schedule::{Event, Scheduler};
use std::path::{Path, PathBuf};

/// The session node's loop wakes at least this often.
const CONDUCTOR_TICK_S: f64 = 0.05;
/// After the script's own timeout the conductor has finished; this bounds the loop regardless.
const OVERRUN_S: f64 = 10.0;
/// Who asks the device for each mode, as the live nodes name themselves.
const RECORDER: &str = "/agree_recorder";
const PLAYER: &str = "/agree_impedance_player";

/// How one simulated session went.
pub struct SessionRun {
    pub log: SessionLog,
    pub comparison_svg: Option<PathBuf>,
    /// The simulator's steps (1 per simulated ms at the default rate).
    pub steps: u64,
    /// Where the patient stands on the ladder after the session.
    pub stage: u32,
    pub level: usize,
    pub level_count: usize,
    pub stage_complete: bool,
    /// Why the ladder moved on each outcome the scheduler applied, in order (its own judgement).
    pub judged: Vec<Why>,
}

/// What the device is told, applied before its next step.
enum ToDevice {
    Mode(ModeCommandMode, &'static str),
    Command(ImpedanceCommand),
}

struct World<'a> {
    nodes: &'a Nodes,
    epoch_ns: i64,
    dt: f64,
    sim: Simulation,
    model: ArmModel,
    conductor: Conductor,
    check: CommandCheck,
    sched: &'a mut Scheduler,
    /// The latest /agree/patient_profile and /agree/exercise_target (the player's and the
    /// session's view).
    profile: Option<PatientProfile>,
    target: Option<ExerciseTarget>,
    /// The device's status as last published (on every change, as the node does).
    status: ExoStatus,
    status_revision: u64,
    /// The player's jobs.
    playback: Playback,
    to_device: Vec<ToDevice>,
    /// The conductor's actions not yet taken.
    actions: std::collections::VecDeque<Action>,
    finished: bool,
    judged: Vec<Why>,
}

/// One session with the patient's scheduler (kept from session to session, as a scheduler node
/// that keeps running; its state is saved after every outcome). `epoch_ns` is the simulated
/// clock's zero on the nodes' stamp clock; `learner_dir`, when given, receives every method's
/// comparison (as the live learner's `output_dir`) and the report includes it.
pub fn run_session(
    nodes: &Nodes,
    sched: &mut Scheduler,
    epoch_ns: i64,
    learner_dir: Option<&Path>,
) -> anyhow::Result<SessionRun> {
    let sim = Simulation::new(&nodes.sim).map_err(anyhow::Error::msg)?;
    let mut script = nodes.session.script();
    if learner_dir.is_none() {
        // Nothing will compare the methods: closing waits for the scheduler only.
        script.comparison_wait_s = 0.0;
    }
    let timeout_s = script.timeout_s;
    let dt = sim.dt();
    let mut w = World {
        nodes,
        epoch_ns,
        dt,
        model: nodes.models.player.clone(),
        status: sim.device.status(),
        status_revision: sim.device.revision,
        sim,
        conductor: Conductor::new(script, epoch_ns),
        check: CommandCheck::default(),
        sched,
        profile: None,
        target: None,
        playback: Playback::new(PLAYER, dt),
        to_device: vec![],
        actions: Default::default(),
        finished: false,
        judged: Vec::new(),
    };
    w.announce(0.0);
    // The course assesses its patients before the session (course::assessment): the recorder
    // teaches only.
    let mut recorder_params = nodes.recorder.clone();
    recorder_params.assessment.enabled = false;
    let mut recorder = Recorder::new(&recorder_params, w.model.clone());
    let mut heard = recorder.start(0.0);
    heard.extend(recorder.on_status(&w.status, 0.0));
    let mut comparison_svg = None;
    let mut last_q = w.sim.plant.q;
    // The arm as last measured (at rest before the first step).
    let mut m = Measured {
        q: last_q.to_vec(),
        qd: vec![0.0; last_q.len()],
        tau: vec![0.0; last_q.len()],
    };
    let mut next_tick = 0.0;
    let mut k: u64 = 0;
    let mut now = 0.0;
    while !w.finished && now < timeout_s + OVERRUN_S {
        now = k as f64 * w.dt;
        // The recorder's requests due now reach the device and the simulator before the step.
        heard.extend(recorder.tick(now));
        for e in std::mem::take(&mut heard) {
            if let Some(svg) = w.recorder_effect(e, &m, now, learner_dir)? {
                comparison_svg = Some(svg);
            }
        }
        for input in std::mem::take(&mut w.to_device) {
            // A refusal is the device's to report: its status says it.
            let _ = match input {
                ToDevice::Mode(mode, by) => w.sim.device.request_mode(mode, by, &last_q, now),
                ToDevice::Command(c) => w.sim.device.command(&c, now),
            };
        }
        let s = w.sim.step();
        w.sim.take_events();
        if w.sim.device.revision != w.status_revision {
            w.status = w.sim.device.status();
            w.status_revision = w.sim.device.revision;
            heard.extend(recorder.on_status(&w.status, now));
        }
        last_q = s.position;
        m = Measured {
            q: s.position.to_vec(),
            qd: s.velocity.to_vec(),
            tau: s.effort.to_vec(),
        };
        let stamp_s = (epoch_ns as f64 * 1e-9) + s.time;
        let names = &w.model.joint_names;
        heard.extend(recorder.on_joint_state(stamp_s, names, &s.position, &s.velocity, now));
        for e in std::mem::take(&mut heard) {
            if let Some(svg) = w.recorder_effect(e, &m, now, learner_dir)? {
                comparison_svg = Some(svg);
            }
        }
        w.play(&m, now)?;
        if now >= next_tick {
            next_tick += CONDUCTOR_TICK_S;
            let actions = w.conductor.tick(now);
            w.actions.extend(actions);
        }
        w.act(&m, now)?;
        k += 1;
    }
    w.conductor.close(w.check.clone(), now);
    let state = &w.sched.state;
    Ok(SessionRun {
        stage: state.stage,
        level: state.level,
        level_count: w.sched.plans.len(),
        stage_complete: state.stage_complete,
        log: w.conductor.log,
        comparison_svg,
        steps: k,
        judged: w.judged,
    })
}

impl World<'_> {
    fn stamp(&self, t: f64) -> Time {
        Time::from_nanos(self.epoch_ns + (t * 1e9).round() as i64)
    }

    fn header(&self, t: f64) -> Header {
        Header {
            stamp: self.stamp(t),
            frame_id: String::new(),
        }
    }

    fn tell_conductor(&mut self, input: Input, now: f64) {
        let actions = self.conductor.on_input(input, now);
        self.actions.extend(actions);
    }

    /// The conductor's actions, in order, with whatever they lead to.
    fn act(&mut self, m: &Measured, now: f64) -> anyhow::Result<()> {
        while let Some(a) = self.actions.pop_front() {
            match a {
                Action::Approve(mut plan) => {
                    plan.header.stamp = self.stamp(now);
                    match Job::planned(&plan, self.target.as_ref()) {
                        Ok(job) => self.start(job, m, now)?,
                        Err(e) => tracing::warn!("{e}"),
                    }
                }
                Action::Finish => self.finished = true,
            }
        }
        Ok(())
    }

    /// What the recorder's node would do, in the cycle it decides it: mode requests reach the
    /// device at its next step, the demonstration request too, and the set goes to the session
    /// and the learner (whose comparison plot, if written, is returned).
    fn recorder_effect(
        &mut self,
        e: RecorderEffect,
        m: &Measured,
        now: f64,
        learner_dir: Option<&Path>,
    ) -> anyhow::Result<Option<PathBuf>> {
        let session = &self.nodes.recorder.session;
        match e {
            RecorderEffect::Mode(mode) => self.to_device.push(ToDevice::Mode(mode, RECORDER)),
            RecorderEffect::AskDemonstration => {
                let reps = session.repetitions as usize;
                if let Err(e) = self.sim.start_demonstration(&session.exercise, reps) {
                    tracing::warn!("the demonstration request was refused: {e}");
                }
            }
            // Not asked for: the course assesses its patients before the session.
            RecorderEffect::AskAssessment | RecorderEffect::Profile(_) => {}
            RecorderEffect::Taught(taught) => {
                let set = agree_data::message::to_message(
                    &taught.set,
                    &session.exercise,
                    "/agree_recorder teaching session",
                    self.stamp(now).to_nanos(),
                    &taught.starts_ns,
                );
                self.tell_conductor(Input::Demonstrations(set.clone()), now);
                return self.learn(&set, learner_dir, m, now);
            }
        }
        Ok(None)
    }

    /// What the scheduler publishes after a change, to the player and the session.
    fn announce(&mut self, now: f64) {
        let a = self.sched.announce(self.header(now));
        // The simulator's therapist teaches within the profile in force.
        if let Err(e) = self.sim.set_assessed_range(&a.profile) {
            tracing::warn!("patient profile not used by the therapist: {e}");
        }
        self.profile = Some(a.profile.clone());
        self.tell_conductor(Input::Profile(a.profile), now);
        if let Some(t) = a.target {
            self.target = Some(t.clone());
            self.tell_conductor(Input::Target(t), now);
        }
        self.tell_conductor(Input::Planned(a.trajectory), now);
    }

    /// The learner's answer to the DemonstrationSet, and the player's start on it.
    fn learn(
        &mut self,
        set: &DemonstrationSet,
        dir: Option<&Path>,
        m: &Measured,
        now: f64,
    ) -> anyhow::Result<Option<PathBuf>> {
        let (p, model) = (&self.nodes.learner, &self.nodes.models.learner);
        let learned = demos_of(p, set)
            .and_then(|demos| learn_set(p, model, &demos, p.method).map(|o| (demos, o)));
        let (demos, mut o) = match learned {
            Ok(x) => x,
            Err(e) => {
                // As the learner node: logged, nothing published; the session times out.
                tracing::error!("{}: demonstrations not learned: {e}", set.exercise);
                return Ok(None);
            }
        };
        // Measured on the wall clock, it would make a course's files differ run to run.
        o.computation_time_s = f64::NAN;
        let msg = learned_message(&set.exercise, &o, self.header(now));
        match Job::learned(&msg) {
            Ok(job) => self.start(job, m, now)?,
            Err(e) => tracing::warn!("{e}"),
        }
        self.tell_conductor(Input::Learned(msg), now);
        let Some(dir) = dir else { return Ok(None) };
        let dir = dir.join(&set.exercise);
        write_outputs(p, model, set, &demos, o, &dir).map_err(anyhow::Error::msg)?;
        let report = std::fs::read_to_string(dir.join("report.json"))?;
        let comparison: Comparison = serde_json::from_str(&report)?;
        self.conductor.log.comparison = comparison_rows(&comparison).map_err(anyhow::Error::msg)?;
        self.tell_conductor(Input::ComparisonReady, now);
        Ok(Some(dir.join("comparison.svg")))
    }

    /// A job offered to the player, as its node does.
    fn start(&mut self, job: Job, m: &Measured, now: f64) -> anyhow::Result<()> {
        let offer = Offer {
            job,
            goal: None,
            last: false,
        };
        let inputs = inputs(&self.status, self.status_revision, m, now);
        let effects = self.playback.offer(
            &self.nodes.player,
            &self.model,
            offer,
            self.profile.as_ref(),
            &inputs,
        );
        self.apply(effects, now)?;
        // A prepared job starts in this cycle, after the offer.
        self.play(m, now)
    }

    /// One cycle of the player.
    fn play(&mut self, m: &Measured, now: f64) -> anyhow::Result<()> {
        if self.playback.is_idle() {
            return Ok(());
        }
        let inputs = inputs(&self.status, self.status_revision, m, now);
        let effects = self.playback.cycle(&self.model, &inputs);
        self.apply(effects, now)
    }

    /// The player's effects, as its node carries them out.
    fn apply(&mut self, effects: Vec<Effect>, now: f64) -> anyhow::Result<()> {
        for e in effects {
            match e {
                Effect::Mode(mode) => self.to_device.push(ToDevice::Mode(mode, PLAYER)),
                Effect::Setpoint { setpoint, .. } => {
                    let cmd = command(&self.model.joint_names, setpoint, self.header(now));
                    self.check.check(&cmd, self.profile.as_ref());
                    self.to_device.push(ToDevice::Command(cmd));
                }
                Effect::Outcome(o) => self.outcome(o, now)?,
                // No FollowJointTrajectory goals in a course.
                Effect::Goal(_) => {}
            }
        }
        Ok(())
    }

    /// An outcome on /agree/exercise_outcome: to the session, then to the scheduler, whose
    /// answer goes out at once.
    fn outcome(&mut self, mut o: ExerciseOutcome, now: f64) -> anyhow::Result<()> {
        o.header = self.header(now);
        self.tell_conductor(Input::Outcome(o.clone()), now);
        let time_s = o.header.stamp.to_nanos() as f64 * 1e-9;
        match self.sched.on_outcome(&o, time_s)? {
            Event::Ignored(why) => tracing::debug!("scheduler ignored: {why}"),
            Event::Progressed(applied) => {
                self.judged.push(applied.why);
                self.announce(now)
            }
            Event::Reassessed { .. } => self.announce(now),
        }
        Ok(())
    }
}

/// What the player's node would see: the states of this step, the status as published.
fn inputs<'a>(status: &'a ExoStatus, statuses: u64, m: &'a Measured, now: f64) -> Inputs<'a> {
    Inputs {
        now_s: now,
        measured: Some(m),
        state_age_s: Some(0.0),
        state_delay_s: Some(0.0),
        // The simulated device reports only modes it knows.
        device: ExoStatusMode::try_from(status.mode)
            .ok()
            .map(|mode| Device {
                mode,
                requested_by: &status.mode_requested_by,
                message: &status.message,
            }),
        statuses,
        shutdown: false,
        cancel: false,
    }
}

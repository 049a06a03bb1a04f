//! Runs without DDS: `simulate` (the therapist's demonstrations, faster than real time), the
//! virtual patient's active assessment, and `bench` (physics steps per second).

use crate::config::ExoSimParams;
use crate::sim::{SimEvent, Simulation};
use agree_bag::{BagWriter, WriterOptions};
use agree_data::assess::{Effort, Trial};
use agree_data::prompted::{Collected, PromptedRecording};
use agree_data::{DemoSet, Repetition};
use agree_model::DOF;
use agree_msgs::agree_msgs::msg::{AssessmentPrompt, ModeCommandMode};
use agree_msgs::builtin_interfaces::msg::Time;
use agree_msgs::sensor_msgs::msg::JointState;
use agree_msgs::std_msgs::msg::Header;
use agree_msgs::topics::{ASSESSMENT_PROMPT, JOINT_STATES};
use std::path::Path;
use std::time::Instant;

/// Demonstrations recorded the way a recorder would: samples of each repetition, t from its start.
pub struct SimulatedDemos {
    pub set: DemoSet,
    /// Simulated seconds and wall-clock seconds it took.
    pub sim_seconds: f64,
    pub wall_seconds: f64,
}

/// Put the device in transparent mode and let the therapist demonstrate `reps` times.
/// `every` keeps one sample in `every` (1 = the device rate).
pub fn simulate(
    p: &ExoSimParams,
    exercise: &str,
    reps: usize,
    every: usize,
) -> Result<SimulatedDemos, String> {
    let mut sim = Simulation::new(p)?;
    start_transparent(&mut sim, "simulate")?;
    sim.start_demonstration(exercise, reps)?;
    let wall = Instant::now();
    let mut repetitions: Vec<Repetition> = Vec::new();
    let mut current: Option<(u32, f64)> = None;
    let mut k = 0usize;
    while sim.demonstrating() {
        let s = sim.step();
        for e in sim.take_events() {
            match e {
                SimEvent::RepetitionStarted(r) => {
                    current = Some((r as u32, s.time));
                    repetitions.push(Repetition {
                        rep: r as u32,
                        time: Vec::new(),
                        position: Vec::new(),
                    });
                    k = 0;
                }
                SimEvent::RepetitionEnded(_) => current = None,
                _ => {}
            }
        }
        if let Some((_, start)) = current {
            if k.is_multiple_of(every.max(1)) {
                let r = repetitions.last_mut().expect("started");
                r.time.push(s.time - start);
                r.position.push(s.position.to_vec());
            }
            k += 1;
        }
    }
    Ok(SimulatedDemos {
        set: DemoSet {
            joint_names: p.model.joint_names.clone(),
            repetitions,
        },
        sim_seconds: sim.time(),
        wall_seconds: wall.elapsed().as_secs_f64(),
    })
}

/// An active assessment as a recorder sees it, and what the simulation knows besides.
pub struct SimulatedAssessment {
    /// Each trial's measured joint positions, t from its prompt.
    pub trials: Vec<Trial>,
    /// Each trial's joint positions in the true state of the arm, at the same times.
    pub true_positions: Vec<Repetition>,
    /// Each trial's peak hand speed in the true state of the arm, m/s.
    pub true_peak_hand_speed: Vec<f64>,
    pub sim_seconds: f64,
}

/// Put the device in transparent mode and let the virtual patient perform the assessment.
pub fn simulate_assessment(p: &ExoSimParams) -> Result<SimulatedAssessment, String> {
    let mut sim = Simulation::new(p)?;
    start_transparent(&mut sim, "simulate")?;
    let planned = sim.start_assessment()?.trials.clone();
    let mut trials: Vec<Trial> = Vec::new();
    let mut truth: Vec<Repetition> = Vec::new();
    let mut peaks = Vec::new();
    let mut current: Option<f64> = None;
    while sim.assessing() {
        let s = sim.step();
        for e in sim.take_events() {
            match e {
                SimEvent::TrialStarted(i) => {
                    let t = &planned[i];
                    let empty = Repetition {
                        rep: trials.len() as u32 + 1,
                        time: Vec::new(),
                        position: Vec::new(),
                    };
                    truth.push(empty.clone());
                    trials.push(Trial {
                        joint: t.joint,
                        toward: t.toward,
                        effort: t.effort,
                        samples: empty,
                    });
                    peaks.push(0.0f64);
                    current = Some(s.time);
                }
                SimEvent::TrialEnded(_) => current = None,
                SimEvent::AssessmentAbandoned { trial, device } => {
                    return Err(format!(
                        "the assessment stopped in trial {trial:?}: the device left transparent \
                         mode ({device})"
                    ))
                }
                _ => {}
            }
        }
        if let Some(start) = current {
            let r = &mut trials.last_mut().expect("started").samples;
            r.time.push(s.time - start);
            r.position.push(s.position.to_vec());
            let r = truth.last_mut().expect("started");
            r.time.push(s.time - start);
            r.position.push(sim.plant.q.to_vec());
            let v = sim.model().hand_speed(&sim.plant.q, &sim.plant.qd);
            let peak = peaks.last_mut().expect("started");
            *peak = peak.max(v);
        }
    }
    Ok(SimulatedAssessment {
        trials,
        true_positions: truth,
        true_peak_hand_speed: peaks,
        sim_seconds: sim.time(),
    })
}

/// What the device gives a recorder of an assessment, in order.
pub enum Recorded<'a> {
    JointState(&'a JointState),
    Prompt(&'a AssessmentPrompt),
}

/// The virtual patient's assessment as a recorder gets it: every joint state and every prompt,
/// stamped with the simulated time from 0, to `sink` (an error from it stops the run). Returns
/// the trials planned and the simulated seconds.
pub fn run_assessment(
    p: &ExoSimParams,
    sink: &mut dyn FnMut(Recorded) -> Result<(), String>,
) -> Result<(usize, f64), String> {
    let mut sim = Simulation::new(p)?;
    start_transparent(&mut sim, "simulate")?;
    let plan = sim.start_assessment()?.clone();
    let names = &p.model.joint_names;
    while sim.assessing() {
        let s = sim.step();
        let stamp = Time::from_nanos((s.time * 1e9).round() as i64);
        let msg = JointState {
            header: Header {
                stamp: stamp.clone(),
                frame_id: p.frame_id.clone(),
            },
            name: names.clone(),
            position: s.position.to_vec(),
            velocity: s.velocity.to_vec(),
            effort: s.effort.to_vec(),
        };
        sink(Recorded::JointState(&msg))?;
        for e in sim.take_events() {
            let prompt = crate::assessment::prompt(&e, &plan, names, stamp.clone(), &p.frame_id);
            if let Some(m) = prompt {
                sink(Recorded::Prompt(&m))?;
            }
        }
    }
    Ok((plan.trials.len(), sim.time()))
}

/// [`run_assessment`] as a recorder measures it: the trials cut out of the joint states by the
/// prompts (agree_data's cutter, the recorder's).
pub fn collect_assessment(p: &ExoSimParams) -> Result<Collected, String> {
    let mut rec = PromptedRecording::new();
    run_assessment(p, &mut |r| {
        match r {
            Recorded::JointState(m) => {
                rec.on_joint_state(m.header.stamp.to_secs_f64(), &m.name, &m.position)?
            }
            Recorded::Prompt(m) => {
                rec.on_prompt(m)?;
            }
        }
        Ok(())
    })?;
    Ok(rec.collect())
}

/// What `simulate --assessment` wrote.
pub struct RecordedAssessment {
    pub trials: usize,
    pub joint_states: u64,
    pub prompts: u64,
    pub sim_seconds: f64,
    pub wall_seconds: f64,
}

/// [`run_assessment`] into the bag `out`: `/joint_states` and `/agree/assessment/prompt`.
pub fn record_assessment(p: &ExoSimParams, out: &Path) -> Result<RecordedAssessment, String> {
    let bag_err = |e: agree_bag::BagError| format!("{}: {e}", out.display());
    let mut w = BagWriter::create(out, WriterOptions::default()).map_err(bag_err)?;
    let js = w
        .add_typed_topic::<JointState>(&format!("/{}", JOINT_STATES.name), vec![JOINT_STATES.qos])
        .map_err(bag_err)?;
    let pr = w
        .add_typed_topic::<AssessmentPrompt>(
            &format!("/{}", ASSESSMENT_PROMPT.name),
            vec![ASSESSMENT_PROMPT.qos],
        )
        .map_err(bag_err)?;
    let wall = Instant::now();
    let (mut joint_states, mut prompts) = (0u64, 0u64);
    let (trials, sim_seconds) = run_assessment(p, &mut |r| {
        let (topic, stamp, bytes) = match r {
            Recorded::JointState(m) => {
                joint_states += 1;
                (js, &m.header.stamp, agree_msgs::encode(m))
            }
            Recorded::Prompt(m) => {
                if m.event == AssessmentPrompt::ABANDONED {
                    return Err(format!("the assessment stopped: {}", m.text));
                }
                prompts += 1;
                (pr, &m.header.stamp, agree_msgs::encode(m))
            }
        };
        let ns = stamp.to_nanos() as u64;
        let bytes = bytes.map_err(|e| e.to_string())?;
        w.write(topic, ns, ns, &bytes).map_err(bag_err)
    })?;
    w.set_custom("agree_exo_sim.seed", &p.seed.to_string());
    w.finish().map_err(bag_err)?;
    Ok(RecordedAssessment {
        trials,
        joint_states,
        prompts,
        sim_seconds,
        wall_seconds: wall.elapsed().as_secs_f64(),
    })
}

/// What the virtual patient can reach, `[min, max]` per joint (rad): where the arm settles, in
/// its true state, when the patient aims at each comfortable edge without missing it and holds
/// it for 4 s (the mean of its last 0.5 s), against friction, resistance and fatigue as in the
/// assessment. The reference an assessment is checked against.
pub fn reachable_range(p: &ExoSimParams) -> Result<Vec<[f64; 2]>, String> {
    const HOLD_S: f64 = 4.0;
    let mut q = p.clone();
    let a = &mut q.patient.assessment;
    (a.repetitions, a.reach_std_deg, a.hold_s) = (1, 0.0, HOLD_S);
    let run = simulate_assessment(&q)?;
    // The last 0.5 s of the hold, which begins after the far_move_s approach.
    let end = q.patient.assessment.far_move_s + HOLD_S;
    let mut range = vec![[f64::NAN; 2]; DOF];
    for (t, truth) in run.trials.iter().zip(&run.true_positions) {
        if t.effort != Effort::Far {
            continue;
        }
        let held: Vec<f64> = truth
            .time
            .iter()
            .zip(&truth.position)
            .filter(|(&s, _)| s >= end - 0.5 && s < end)
            .map(|(_, x)| x[t.joint])
            .collect();
        range[t.joint][t.toward as usize] = held.iter().sum::<f64>() / held.len().max(1) as f64;
    }
    Ok(range)
}

/// Steps per second of one configuration of the full model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepRate {
    pub substeps: u32,
    pub steps: u64,
    pub wall_s: f64,
}

impl StepRate {
    pub fn per_second(&self) -> f64 {
        self.steps as f64 / self.wall_s
    }

    pub fn micros_per_step(&self) -> f64 {
        self.wall_s / self.steps as f64 * 1e6
    }
}

/// What `agree_exo_sim bench` measures.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchReport {
    /// The full model (arm, sensors, controller, therapist) at the configured substeps, and at
    /// one RK4 substep per period (the integration MuJoCo's RK4 uses at the same timestep).
    pub configured: StepRate,
    pub one_substep: StepRate,
    /// The arm's forward dynamics alone (frames, mass matrix, bias, Cholesky), ns per call.
    pub forward_ns: f64,
    /// One RK4 step of the plant (four forward dynamics, friction, stops), ns.
    pub rk4_ns: f64,
}

/// Time the full model over `seconds` of simulated time at the configured substeps and at one,
/// and the dynamics alone on the states the run visited.
pub fn bench(p: &ExoSimParams, seconds: f64) -> Result<BenchReport, String> {
    let configured = bench_steps(p, seconds)?;
    let one_substep = bench_steps(
        &ExoSimParams {
            physics_substeps: 1,
            ..p.clone()
        },
        seconds,
    )?;
    // States along a demonstration, so the dynamics are timed where the arm really goes.
    let mut sim = Simulation::new(p)?;
    start_transparent(&mut sim, "bench")?;
    let states: Vec<([f64; DOF], [f64; DOF])> = (0..4000)
        .map(|_| {
            sim.step();
            (sim.plant.q, sim.plant.qd)
        })
        .collect();
    let tau = [0.5, -0.3, 0.2, 0.1];
    let dynamics = &sim.model().dynamics;
    let calls = (seconds * 2e4) as usize;
    let start = Instant::now();
    for k in 0..calls {
        let (q, qd) = &states[k % states.len()];
        std::hint::black_box(dynamics.forward(
            std::hint::black_box(q),
            std::hint::black_box(qd),
            &tau,
        ));
    }
    let forward_ns = start.elapsed().as_secs_f64() / calls as f64 * 1e9;
    let mut plant = sim.plant.clone();
    let start = Instant::now();
    for k in 0..calls / 4 {
        if k % states.len() == 0 {
            (plant.q, plant.qd) = states[0];
        }
        plant.step(std::hint::black_box(&tau), 1e-3);
    }
    let rk4_ns = start.elapsed().as_secs_f64() / (calls / 4) as f64 * 1e9;
    Ok(BenchReport {
        configured,
        one_substep,
        forward_ns,
        rk4_ns,
    })
}

fn start_transparent(sim: &mut Simulation, by: &str) -> Result<(), String> {
    let q0 = sim.plant.q;
    sim.device
        .request_mode(ModeCommandMode::Transparent, by, &q0, 0.0)
}

fn bench_steps(p: &ExoSimParams, seconds: f64) -> Result<StepRate, String> {
    let mut sim = Simulation::new(p)?;
    start_transparent(&mut sim, "bench")?;
    let steps = (seconds * p.rate_hz) as u64;
    let start = Instant::now();
    for _ in 0..steps {
        if !sim.demonstrating() {
            sim.start_demonstration("reach_table", 3)?;
        }
        std::hint::black_box(sim.step());
    }
    Ok(StepRate {
        substeps: p.physics_substeps,
        steps,
        wall_s: start.elapsed().as_secs_f64(),
    })
}

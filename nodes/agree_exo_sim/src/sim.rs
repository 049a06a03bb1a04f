//! One simulated device: sensors -> device controller -> motors + human -> arm dynamics, one
//! control period per [`Simulation::step`]. Deterministic for a given seed and input sequence.

use crate::assessment::AssessmentPlan;
use crate::config::{ExoSimParams, InitialMode};
use crate::device::{Device, Mode};
use crate::patient::Patient;
use crate::plant::{Plant, PlantParams};
use crate::sensors::{quantize, TorqueSensor, VelocityEstimator};
use crate::therapist::Demonstration;
use agree_model::{ArmModel, DOF};
use agree_msgs::agree_msgs::msg::PatientProfile;
use rand::rngs::StdRng;
use rand::SeedableRng;

/// What the device measured in one cycle (rad, rad/s, N m).
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Device time, s.
    pub time: f64,
    pub position: [f64; DOF],
    pub velocity: [f64; DOF],
    /// Interaction torque measured by the joint torque sensors.
    pub effort: [f64; DOF],
}

/// Things that happened during a step, for logs and recorders.
#[derive(Debug, Clone, PartialEq)]
pub enum SimEvent {
    DemonstrationStarted {
        exercise: String,
        repetitions: usize,
    },
    RepetitionStarted(usize),
    RepetitionEnded(usize),
    DemonstrationFinished {
        exercise: String,
    },
    /// The device left transparent mode during a demonstration: the therapist let go.
    DemonstrationAbandoned {
        exercise: String,
        repetition: Option<usize>,
    },
    AssessmentStarted {
        trials: usize,
    },
    /// Trial `i` of the assessment plan begins (its prompt) or ends.
    TrialStarted(usize),
    TrialEnded(usize),
    AssessmentFinished,
    /// The device left transparent mode during an assessment: the patient stopped. `device`
    /// is the device's status message then (why it holds, after a fault).
    AssessmentAbandoned {
        trial: Option<usize>,
        device: String,
    },
}

/// An assessment under way: the plan, when it started, the trial under way, and whether the
/// device has been transparent since.
struct Assessing {
    plan: AssessmentPlan,
    start: f64,
    current: Option<usize>,
    in_transparent: bool,
}

pub struct Simulation {
    pub plant: Plant,
    pub device: Device,
    pub patient: Patient,
    model: ArmModel,
    params: ExoSimParams,
    estimators: Vec<VelocityEstimator>,
    encoder_resolution: f64,
    torque_sensor: TorqueSensor,
    rng: StdRng,
    dt: f64,
    time: f64,
    rest: Vec<f64>,
    demo: Option<(Demonstration, f64, Option<usize>)>,
    /// The device has been in transparent mode during the current demonstration.
    demo_in_transparent: bool,
    events: Vec<SimEvent>,
    human_torque: [f64; DOF],
    assessing: Option<Assessing>,
    /// The patient's range as last assessed (the profile in force, rad, in the model's joint
    /// order): the therapist keeps inside it as well as inside what the patient tolerates today.
    assessed: Option<(Vec<f64>, Vec<f64>)>,
}

fn to_rad(v: &[f64]) -> Vec<f64> {
    v.iter().map(|d| d.to_radians()).collect()
}

impl Simulation {
    pub fn new(p: &ExoSimParams) -> Result<Simulation, String> {
        let model = ArmModel::new(&p.model, &p.human).map_err(|e| e.to_string())?;
        let j = &p.joints;
        let plant_params = PlantParams {
            stop_min: to_rad(&j.stop_min_deg),
            stop_max: to_rad(&j.stop_max_deg),
            viscous: p.model.viscous_friction.clone(),
            coulomb: j.coulomb_friction.clone(),
            coulomb_velocity: j.coulomb_velocity,
            stop_stiffness: j.stop_stiffness,
            stop_damping: j.stop_damping,
        };
        let q0: [f64; DOF] = to_rad(&p.initial_position_deg)
            .try_into()
            .map_err(|_| format!("initial_position_deg needs {DOF} values"))?;
        let dt = 1.0 / p.rate_hz;
        let mode = match p.initial_mode {
            InitialMode::Transparent => Mode::Transparent,
            InitialMode::Impedance => Mode::Impedance,
            InitialMode::Hold => Mode::Hold,
        };
        let encoder_resolution =
            std::f64::consts::TAU / f64::from(p.sensors.encoder_counts_per_rev);
        let estimators = q0
            .iter()
            .map(|&q| {
                VelocityEstimator::new(
                    p.model.drive.velocity_cutoff_hz,
                    dt,
                    quantize(q, encoder_resolution),
                )
            })
            .collect();
        Ok(Simulation {
            device: Device::new(p, model.clone(), plant_params.clone(), mode, &q0),
            plant: Plant::new(model.clone(), plant_params, &q0),
            patient: Patient::new(&crate::patient::on_session(&p.patient, p.seed)),
            model,
            params: p.clone(),
            estimators,
            encoder_resolution,
            torque_sensor: TorqueSensor::new(p.sensors.torque_noise, p.sensors.torque_resolution),
            rng: StdRng::seed_from_u64(p.seed),
            dt,
            time: 0.0,
            rest: q0.to_vec(),
            demo: None,
            demo_in_transparent: false,
            events: Vec::new(),
            human_torque: [0.0; DOF],
            assessing: None,
            assessed: None,
        })
    }

    /// The profile in force (in a course, the scheduler's announced profile; the node does not
    /// read /agree/patient_profile yet, see the README): a therapist teaches an exercise within the
    /// range the patient was assessed to have, which the player validates the learned exercise
    /// against, even on a day the patient tolerates more (the range recovers between
    /// assessments). Matched by joint name; a profile without one of the model's joints, or
    /// with a bad range, is refused and the previous one kept.
    pub fn set_assessed_range(&mut self, profile: &PatientProfile) -> Result<(), String> {
        let n = profile.joint_names.len();
        if profile.min_position.len() != n || profile.max_position.len() != n {
            return Err(format!(
                "{n} joint_names but {} min_position and {} max_position",
                profile.min_position.len(),
                profile.max_position.len()
            ));
        }
        let mut lo = Vec::with_capacity(DOF);
        let mut hi = Vec::with_capacity(DOF);
        for joint in &self.model.joint_names {
            let k = profile
                .joint_names
                .iter()
                .position(|j| j == joint)
                .ok_or_else(|| format!("joint_names lack {joint}"))?;
            let (a, b) = (profile.min_position[k], profile.max_position[k]);
            if !(a.is_finite() && b.is_finite() && a < b) {
                return Err(format!("{joint}: range {a}..{b} rad is not a range"));
            }
            lo.push(a);
            hi.push(b);
        }
        self.assessed = Some((lo, hi));
        Ok(())
    }

    pub fn dt(&self) -> f64 {
        self.dt
    }

    pub fn time(&self) -> f64 {
        self.time
    }

    pub fn model(&self) -> &ArmModel {
        &self.model
    }

    /// Start the virtual therapist on `reps` repetitions of `exercise` from the current posture.
    pub fn start_demonstration(
        &mut self,
        exercise: &str,
        reps: usize,
    ) -> Result<&Demonstration, String> {
        if self.demo.is_some() {
            return Err("a demonstration is already running".into());
        }
        if reps == 0 || reps > 100 {
            return Err(format!("repetitions must be 1 to 100, got {reps}"));
        }
        let today = crate::patient::on_session(&self.params.patient, self.params.seed);
        let rad = |v: &[f64]| v.iter().map(|d| d.to_radians()).collect::<Vec<f64>>();
        let (mut lo, mut hi) = (
            rad(&today.comfortable_min_deg),
            rad(&today.comfortable_max_deg),
        );
        if let Some((a_lo, a_hi)) = &self.assessed {
            for j in 0..lo.len() {
                // Where the two do not overlap, today's range alone (the patient's safety).
                let (l, h) = (lo[j].max(a_lo[j]), hi[j].min(a_hi[j]));
                if l < h {
                    (lo[j], hi[j]) = (l, h);
                }
            }
        }
        let d = Demonstration::plan(
            &self.params.therapist,
            exercise,
            reps,
            &self.rest,
            &self.plant.q,
            Some((&lo, &hi)),
            &mut self.rng,
        )?;
        self.events.push(SimEvent::DemonstrationStarted {
            exercise: exercise.into(),
            repetitions: reps,
        });
        // In the status too, so a requester sees its request arrived.
        self.device.note(
            0,
            format!("virtual therapist demonstrating {exercise} x{reps}"),
        );
        self.demo = Some((d, self.time, None));
        self.demo_in_transparent = false;
        Ok(&self.demo.as_ref().expect("just set").0)
    }

    pub fn demonstrating(&self) -> bool {
        self.demo.is_some()
    }

    /// Start the virtual patient on the active assessment (`patient.assessment`) from the rest
    /// posture; it waits for a transparent device.
    pub fn start_assessment(&mut self) -> Result<&AssessmentPlan, String> {
        if self.demo.is_some() || self.assessing.is_some() {
            return Err("a demonstration or an assessment is already running".into());
        }
        let today = crate::patient::on_session(&self.params.patient, self.params.seed);
        let rest: [f64; DOF] = self.rest.clone().try_into().map_err(|_| "rest posture")?;
        let plan = AssessmentPlan::plan(&today.assessment, &today, &rest, &mut self.rng);
        self.events.push(SimEvent::AssessmentStarted {
            trials: plan.trials.len(),
        });
        self.device.note(
            0,
            format!("virtual patient assessing: {} trials", plan.trials.len()),
        );
        self.assessing = Some(Assessing {
            plan,
            start: self.time,
            current: None,
            in_transparent: false,
        });
        Ok(&self.assessing.as_ref().expect("just set").plan)
    }

    pub fn assessing(&self) -> bool {
        self.assessing.is_some()
    }

    /// The patient's torque while assessing, with the plan's events; `None` once it stops.
    fn assessment_torque(&mut self, t: f64, q: &[f64; DOF], qd: &[f64; DOF]) -> Option<[f64; DOF]> {
        let a = self.assessing.as_mut()?;
        if self.device.mode() == Mode::Transparent {
            a.in_transparent = true;
        } else if a.in_transparent {
            let trial = a.current;
            self.assessing = None;
            let device = self.device.message().to_string();
            self.events
                .push(SimEvent::AssessmentAbandoned { trial, device });
            return None;
        } else {
            // Not yet transparent: the patient waits, arm relaxed.
            return Some(self.patient.torque(q, qd, None, self.dt));
        }
        let ta = t - a.start;
        let trial = a.plan.trial_at(ta);
        if trial != a.current {
            if let Some(i) = a.current {
                self.events.push(SimEvent::TrialEnded(i));
            }
            if let Some(i) = trial {
                self.events.push(SimEvent::TrialStarted(i));
            }
            a.current = trial;
        }
        let (qi, qdi) = a.plan.intent(ta);
        let done = ta >= a.plan.duration;
        let tau = self.patient.active_torque(
            (q, qd),
            (&qi, &qdi),
            &self.params.patient.assessment,
            self.dt,
        );
        if done {
            self.assessing = None;
            self.events.push(SimEvent::AssessmentFinished);
        }
        Some(tau)
    }

    /// Events since the last call.
    pub fn take_events(&mut self) -> Vec<SimEvent> {
        std::mem::take(&mut self.events)
    }

    /// The human torque applied in the last step (therapist or patient), N m.
    pub fn human_torque(&self) -> &[f64] {
        &self.human_torque
    }

    /// One control period.
    pub fn step(&mut self) -> Sample {
        let t = self.time;
        let position = self.plant.q.map(|q| quantize(q, self.encoder_resolution));
        let velocity = std::array::from_fn(|j| self.estimators[j].update(position[j]).1);
        let effort = self
            .human_torque
            .map(|h| self.torque_sensor.measure(h, &mut self.rng));
        // A step's only sines and cosines: the therapist and the physics start from the arm's
        // posture, and the encoders read it a quantization step away.
        let d = &self.model.dynamics;
        let trig = d.joint_trig(&self.plant.q);
        let read: [f64; DOF] = std::array::from_fn(|j| position[j] - self.plant.q[j]);
        let trig_read = d.joint_trig_near(&trig, &self.plant.q, &read);
        let tau_motor = self.device.update_at(&position, &trig_read, &velocity, t);

        // A therapist guides only a transparent device: once it takes over (impedance, hold,
        // e-stop), they let go. Before the first transparent step the request may simply have
        // arrived ahead of the mode command.
        if self.demo.is_some() {
            if self.device.mode() == Mode::Transparent {
                self.demo_in_transparent = true;
            } else if self.demo_in_transparent {
                let (d, _, current) = self.demo.take().expect("checked");
                self.events.push(SimEvent::DemonstrationAbandoned {
                    exercise: d.exercise,
                    repetition: current,
                });
            }
        }
        // Humans act on the true state, not on the device's measurements.
        let (q, qd) = (self.plant.q, self.plant.qd);
        self.human_torque = match &mut self.demo {
            Some((demo, start, current)) => {
                let td = t - *start;
                let rep = demo.repetition_at(td);
                if rep != *current {
                    if let Some(r) = *current {
                        self.events.push(SimEvent::RepetitionEnded(r));
                    }
                    if let Some(r) = rep {
                        self.events.push(SimEvent::RepetitionStarted(r));
                    }
                    *current = rep;
                }
                let tau = demo.torque(&self.model, td, &q, &trig, &qd);
                if td >= demo.duration {
                    self.events.push(SimEvent::DemonstrationFinished {
                        exercise: demo.exercise.clone(),
                    });
                    self.demo = None;
                }
                tau
            }
            None if self.assessing.is_some() => match self.assessment_torque(t, &q, &qd) {
                Some(tau) => tau,
                None => self.patient.torque(&q, &qd, None, self.dt),
            },
            None => {
                let reference = match (self.device.mode(), self.device.setpoint()) {
                    (Mode::Impedance, Some(s)) => {
                        Some((s.position.as_slice(), s.stiffness.as_slice()))
                    }
                    _ => None,
                };
                self.patient.torque(&q, &qd, reference, self.dt)
            }
        };
        self.plant.advance_from(
            &trig,
            &tau_motor,
            &self.human_torque,
            self.dt,
            self.params.physics_substeps,
        );
        self.time += self.dt;
        Sample {
            time: t,
            position,
            velocity,
            effort,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{ExoSimParams, NODE_INFO};
    use agree_msgs::agree_msgs::msg::{ModeCommandMode, PatientProfile};

    /// A patient whose external rotation ends at -20 deg (reach_table's posture asks -35): the
    /// therapist leads the arm to 2 deg inside the range, not into its resistance.
    #[test]
    fn the_therapist_demonstrates_within_the_patients_range() {
        let mut p = NODE_INFO
            .resolve::<ExoSimParams>(["agree_exo_sim"])
            .unwrap()
            .params;
        p.patient.comfortable_min_deg[2] = -20.0;
        p.patient.course.recovered_min_deg[2] = -30.0;
        let mut sim = Simulation::new(&p).unwrap();
        let lowest = lowest_rotation_of_a_demonstration(&mut sim);
        // The therapist's hand is a spring: it reaches about where it leads, a little beyond.
        assert!(
            (-19.0..-16.0).contains(&lowest),
            "lowest rotation {lowest} deg"
        );
    }

    /// Two repetitions of reach_table in transparent mode: the lowest shoulder rotation, deg.
    fn lowest_rotation_of_a_demonstration(sim: &mut Simulation) -> f64 {
        let q = sim.plant.q;
        sim.device
            .request_mode(ModeCommandMode::Transparent, "test", &q, sim.time)
            .unwrap();
        sim.start_demonstration("reach_table", 2).unwrap();
        let mut lowest = f64::MAX;
        for _ in 0..30_000 {
            lowest = lowest.min(sim.step().position[2].to_degrees());
            if !sim.demonstrating() {
                break;
            }
        }
        assert!(!sim.demonstrating());
        lowest
    }

    /// A patient who tolerates more today than at their assessment: the therapist keeps to the
    /// assessed range, which the learned exercise is validated against.
    #[test]
    fn the_therapist_demonstrates_within_the_assessed_range() {
        let mut p = NODE_INFO
            .resolve::<ExoSimParams>(["agree_exo_sim"])
            .unwrap()
            .params;
        p.patient.comfortable_min_deg[2] = -30.0;
        p.patient.course.recovered_min_deg[2] = -40.0;
        let mut sim = Simulation::new(&p).unwrap();
        let names = sim.model.joint_names.clone();
        let profile = |min_rotation_deg: f64| PatientProfile {
            joint_names: names.iter().rev().cloned().collect(),
            min_position: [-1.5, min_rotation_deg.to_radians(), -1.5, -1.5].to_vec(),
            max_position: vec![2.5; 4],
            ..Default::default()
        };
        // In the message's order, not the model's: matched by name (rotation is 3rd of 4).
        sim.set_assessed_range(&profile(-22.0)).unwrap();
        let mut bad = profile(-22.0);
        bad.joint_names[0] = "wrist".into();
        let e = sim.set_assessed_range(&bad).unwrap_err();
        assert!(e.contains("lack elbow_flexion"), "{e}");
        bad = profile(150.0);
        assert!(sim
            .set_assessed_range(&bad)
            .unwrap_err()
            .contains("not a range"));
        let lowest = lowest_rotation_of_a_demonstration(&mut sim);
        // 2 deg inside the assessed -22, not today's -30.
        assert!(
            (-21.0..-18.0).contains(&lowest),
            "lowest rotation {lowest} deg"
        );
    }

    #[test]
    fn the_therapist_lets_go_when_the_device_takes_over() {
        let p = NODE_INFO
            .resolve::<ExoSimParams>(["agree_exo_sim"])
            .unwrap()
            .params;
        let mut sim = Simulation::new(&p).unwrap();
        sim.start_demonstration("reach_table", 3).unwrap();
        // Asked while still in hold: the demonstration waits for transparent mode.
        for _ in 0..10 {
            sim.step();
        }
        assert!(sim.demonstrating());
        let q = sim.plant.q;
        sim.device
            .request_mode(ModeCommandMode::Transparent, "test", &q, sim.time)
            .unwrap();
        for _ in 0..3000 {
            sim.step();
        }
        assert!(sim.demonstrating());
        let q = sim.plant.q;
        sim.device
            .request_mode(ModeCommandMode::Hold, "test", &q, sim.time)
            .unwrap();
        sim.step();
        assert!(!sim.demonstrating());
        let events = sim.take_events();
        assert!(
            events.iter().any(|e| matches!(
                e,
                SimEvent::DemonstrationAbandoned { exercise, repetition: Some(1) }
                    if exercise == "reach_table"
            )),
            "{events:?}"
        );
        // The arm is left to the device: no human torque.
        sim.step();
        assert!(
            sim.human_torque().iter().all(|t| t.abs() < 1e-6),
            "{:?}",
            sim.human_torque()
        );
    }

    /// config/impedance_player.yaml's passive-assisted stiffness.
    const PASSIVE_STIFFNESS: [f64; 4] = [250.0, 250.0, 120.0, 120.0];

    /// The device held at a posture by an impedance command each cycle for 2 s, released 1.5 deg
    /// off it on abduction and rotation in opposite senses (the direction of least inertia there):
    /// the largest speed the drive estimated over the first 0.5 s and the last 0.5 s, and when it
    /// faulted on velocity, s.
    fn hold_at(q_deg: [f64; 4], damping: [f64; 4]) -> (f64, f64, Option<f64>) {
        use agree_msgs::agree_msgs::msg::{ExoStatus, ImpedanceCommand};
        let mut p = NODE_INFO
            .resolve::<ExoSimParams>(["agree_exo_sim"])
            .unwrap()
            .params;
        p.initial_position_deg = q_deg.to_vec();
        let mut sim = Simulation::new(&p).unwrap();
        let q = sim.plant.q;
        sim.device
            .request_mode(ModeCommandMode::Impedance, "test", &q, 0.0)
            .unwrap();
        let mut target = q_deg.map(f64::to_radians);
        target[0] += 1.5f64.to_radians();
        target[2] -= 1.5f64.to_radians();
        let (mut early, mut late): (f64, f64) = (0.0, 0.0);
        let mut faulted = None;
        for k in 0..2000 {
            let c = ImpedanceCommand {
                joint_names: sim.model.joint_names.clone(),
                position: target.to_vec(),
                velocity: vec![0.0; 4],
                stiffness: PASSIVE_STIFFNESS.to_vec(),
                damping: damping.to_vec(),
                feedforward_torque: vec![0.0; 4],
                ..Default::default()
            };
            sim.device.command(&c, sim.time).unwrap();
            let s = sim.step();
            let fastest = s.velocity.iter().fold(0.0, |m: f64, v| m.max(v.abs()));
            if k < 500 {
                early = early.max(fastest);
            } else if k >= 1500 {
                late = late.max(fastest);
            }
            let velocity_fault = sim.device.status().faults & ExoStatus::FAULT_VELOCITY_LIMIT;
            if velocity_fault != 0 && faulted.is_none() {
                faulted = Some(s.time);
            }
        }
        (early, late, faulted)
    }

    #[test]
    fn the_damping_the_drive_analysis_allows_holds_still_where_the_full_one_rings() {
        // Shoulder flexion -91 deg, where stage-2 course exercises faulted on velocity.
        let q_deg = [-0.47f64, -1.59, 0.16, 1.93].map(f64::to_degrees);
        // config/impedance_player.yaml's passive-assisted damping.
        let full = [12.0, 12.0, 6.0, 6.0];
        // Not the release itself (with the lowered damping it peaks at 1 rad/s): the oscillation
        // grows until the fault, 0.32 s after it.
        let (early, _, faulted) = hold_at(q_deg, full);
        assert!(
            faulted.is_some_and(|t| t > 0.25),
            "the full damping: {early:.2} rad/s at first, fault at {faulted:?} s"
        );
        let model = agree_model::ArmModel::from_defaults();
        let mass = model.dynamics.mass_matrix(&q_deg.map(f64::to_radians));
        let share = agree_model::drive::stable_damping_share(
            &mass,
            &model.viscous_friction,
            &PASSIVE_STIFFNESS,
            &full,
            &model.drive,
        )
        .unwrap();
        let (early, late, faulted) = hold_at(q_deg, full.map(|d| d * share));
        // What is left is the encoders' quantization, a tenth of the fault's speed.
        assert!(
            faulted.is_none() && late < 0.35,
            "{share}: {early:.2} rad/s, then {late:.2} rad/s, fault at {faulted:?} s"
        );
    }
}

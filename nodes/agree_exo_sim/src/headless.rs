//! Runs without DDS: `simulate` (the therapist's demonstrations, faster than real time) and
//! `bench` (physics steps per second).

use crate::params::ExoSimParams;
use crate::sim::{SimEvent, Simulation};
use agree_data::{DemoSet, Repetition};
use agree_msgs::agree_msgs::msg::ModeCommand;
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
    let q0 = sim.plant.q.clone();
    sim.device
        .request_mode(ModeCommand::MODE_TRANSPARENT, "simulate", &q0, 0.0)?;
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
                r.position.push(s.position.clone());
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

/// Physics steps per second of the full model (arm, sensors, controller, therapist) at the
/// configured rate, over `seconds` of simulated time.
pub fn bench(p: &ExoSimParams, seconds: f64) -> Result<(u64, f64), String> {
    let mut sim = Simulation::new(p)?;
    let q0 = sim.plant.q.clone();
    sim.device
        .request_mode(ModeCommand::MODE_TRANSPARENT, "bench", &q0, 0.0)?;
    let steps = (seconds * p.rate_hz) as u64;
    let start = Instant::now();
    for _ in 0..steps {
        if !sim.demonstrating() {
            sim.start_demonstration("reach_table", 3)?;
        }
        std::hint::black_box(sim.step());
    }
    Ok((steps, start.elapsed().as_secs_f64()))
}

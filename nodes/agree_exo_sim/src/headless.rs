//! Runs without DDS: `simulate` (the therapist's demonstrations, faster than real time) and
//! `bench` (physics steps per second).

use crate::config::ExoSimParams;
use crate::sim::{SimEvent, Simulation};
use agree_data::{DemoSet, Repetition};
use agree_model::DOF;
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
        .request_mode(ModeCommand::MODE_TRANSPARENT, by, &q0, 0.0)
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

//! AGREE's own controller, as plain data in and torques out: modes (transparent, impedance, hold,
//! e-stop), command validation, the command watchdog, software joint limits, velocity and torque
//! limits. Time comes in as an argument (seconds of device time); nothing here reads a clock.

use crate::config::{ControllerParams, EstopBehaviour, ExoSimParams};
use crate::plant::PlantParams;
use agree_model::dynamics::JointTrig;
use agree_model::{ArmModel, DOF};
use agree_msgs::agree_msgs::msg::{ExoStatus, ImpedanceCommand, ModeCommandMode};

/// Device mode: the mode the device reports on /agree/status.
pub use agree_msgs::agree_msgs::msg::ExoStatusMode as Mode;

/// A validated impedance setpoint (rad, rad/s, N m/rad, N m s/rad, N m).
#[derive(Debug, Clone, PartialEq)]
pub struct Setpoint {
    pub position: Vec<f64>,
    pub velocity: Vec<f64>,
    pub stiffness: Vec<f64>,
    pub damping: Vec<f64>,
    pub feedforward: Vec<f64>,
}

/// Limits the device enforces, in rad and SI units.
#[derive(Debug, Clone, PartialEq)]
pub struct DeviceLimits {
    pub joint_names: Vec<String>,
    pub soft_min: Vec<f64>,
    pub soft_max: Vec<f64>,
    pub max_velocity: Vec<f64>,
    pub max_torque: Vec<f64>,
    pub max_stiffness: Vec<f64>,
    pub max_damping: Vec<f64>,
}

impl DeviceLimits {
    pub fn from_params(p: &ExoSimParams) -> DeviceLimits {
        let j = &p.joints;
        let m = j.soft_margin_deg;
        DeviceLimits {
            joint_names: p.model.joint_names.clone(),
            soft_min: j
                .stop_min_deg
                .iter()
                .map(|d| (d + m).to_radians())
                .collect(),
            soft_max: j
                .stop_max_deg
                .iter()
                .map(|d| (d - m).to_radians())
                .collect(),
            max_velocity: j.max_velocity.clone(),
            max_torque: j.max_torque.clone(),
            max_stiffness: p.controller.max_stiffness.clone(),
            max_damping: p.controller.max_damping.clone(),
        }
    }

    /// Check a command; the error names the first offending field and joint.
    pub fn validate(&self, c: &ImpedanceCommand) -> Result<Setpoint, String> {
        let n = self.joint_names.len();
        if c.joint_names != self.joint_names {
            return Err(format!(
                "joint_names {:?} do not match the device's {:?}",
                c.joint_names, self.joint_names
            ));
        }
        let fields: [(&str, &Vec<f64>); 5] = [
            ("position", &c.position),
            ("velocity", &c.velocity),
            ("stiffness", &c.stiffness),
            ("damping", &c.damping),
            ("feedforward_torque", &c.feedforward_torque),
        ];
        for (name, v) in fields {
            if v.len() != n {
                return Err(format!("{name} has {} values for {n} joints", v.len()));
            }
            if let Some(j) = v.iter().position(|x| !x.is_finite()) {
                return Err(format!(
                    "{name}[{j}] ({}) is not finite",
                    self.joint_names[j]
                ));
            }
        }
        for j in 0..n {
            let name = &self.joint_names[j];
            let (q, lo, hi) = (c.position[j], self.soft_min[j], self.soft_max[j]);
            if q < lo || q > hi {
                return Err(format!(
                    "position[{j}] ({name}) = {q:.4} rad is outside the software limits [{lo:.4}, {hi:.4}]"
                ));
            }
            if c.velocity[j].abs() > self.max_velocity[j] {
                return Err(format!(
                    "velocity[{j}] ({name}) = {:.3} rad/s exceeds {:.3}",
                    c.velocity[j], self.max_velocity[j]
                ));
            }
            if c.stiffness[j] < 0.0 || c.stiffness[j] > self.max_stiffness[j] {
                return Err(format!(
                    "stiffness[{j}] ({name}) = {} is outside [0, {}] N m/rad",
                    c.stiffness[j], self.max_stiffness[j]
                ));
            }
            if c.damping[j] < 0.0 || c.damping[j] > self.max_damping[j] {
                return Err(format!(
                    "damping[{j}] ({name}) = {} is outside [0, {}] N m s/rad",
                    c.damping[j], self.max_damping[j]
                ));
            }
            if c.feedforward_torque[j].abs() > self.max_torque[j] {
                return Err(format!(
                    "feedforward_torque[{j}] ({name}) = {} exceeds {} N m",
                    c.feedforward_torque[j], self.max_torque[j]
                ));
            }
        }
        Ok(Setpoint {
            position: c.position.clone(),
            velocity: c.velocity.clone(),
            stiffness: c.stiffness.clone(),
            damping: c.damping.clone(),
            feedforward: c.feedforward_torque.clone(),
        })
    }
}

/// The device controller.
#[derive(Debug, Clone)]
pub struct Device {
    pub limits: DeviceLimits,
    ctrl: ControllerParams,
    friction: PlantParams,
    model: ArmModel,
    mode: Mode,
    mode_requested_by: String,
    estop_latched: bool,
    hold_posture: Vec<f64>,
    setpoint: Option<Setpoint>,
    /// Device time of the last valid command, or of entering impedance mode.
    last_command: f64,
    faults: u32,
    fault_history: u32,
    message: String,
    rejected: u64,
    watchdog_trips: u64,
    /// Lifecycle: only an active device leaves hold (the e-stop works in every state).
    active: bool,
    /// Bumped on every change a status subscriber should hear about at once.
    pub revision: u64,
}

impl Device {
    pub fn new(
        p: &ExoSimParams,
        model: ArmModel,
        friction: PlantParams,
        mode: Mode,
        q0: &[f64],
    ) -> Device {
        Device {
            limits: DeviceLimits::from_params(p),
            ctrl: p.controller.clone(),
            friction,
            model,
            mode,
            mode_requested_by: "startup".into(),
            estop_latched: mode == Mode::Estop,
            hold_posture: q0.to_vec(),
            setpoint: None,
            last_command: 0.0,
            faults: 0,
            fault_history: 0,
            message: String::new(),
            rejected: 0,
            watchdog_trips: 0,
            active: true,
            revision: 0,
        }
    }

    pub fn is_active(&self) -> bool {
        self.active
    }

    /// Lifecycle activation (`true`) or its end (deactivate, shutdown, an error): an inactive
    /// device holds the arm where it is and refuses every mode but hold and the e-stop. Returns
    /// whether it left a moving mode (impedance, transparent) for hold.
    pub fn set_active(&mut self, active: bool, q: &[f64], now: f64) -> bool {
        self.active = active;
        let moving = matches!(self.mode, Mode::Impedance | Mode::Transparent);
        if !active && moving {
            self.enter(Mode::Hold, "lifecycle", q, now);
            self.note(0, "deactivated (lifecycle): holding".into());
        }
        self.revision += 1;
        !active && moving
    }

    pub fn mode(&self) -> Mode {
        self.mode
    }

    pub fn setpoint(&self) -> Option<&Setpoint> {
        self.setpoint.as_ref()
    }

    /// Set the status message (and record `fault`); the status is republished on change.
    pub fn note(&mut self, fault: u32, message: String) {
        self.fault_history |= fault;
        if self.message != message {
            self.message = message;
            self.revision += 1;
        }
    }

    fn enter(&mut self, mode: Mode, by: &str, q: &[f64], now: f64) {
        if mode == Mode::Hold || mode == Mode::Impedance {
            self.hold_posture = q.to_vec();
        }
        if mode == Mode::Impedance {
            // The watchdog counts from the switch: a player has 50 ms to send its first setpoint.
            self.last_command = now;
            self.setpoint = None;
        }
        self.mode = mode;
        self.mode_requested_by = by.to_string();
        self.revision += 1;
    }

    /// A ModeCommand whose mode this build does not know: refused, and shown in the status.
    pub fn refuse_mode(&mut self, unknown: &agree_msgs::UnknownCode, by: &str) -> String {
        let m = format!("mode {} from {by} is not a known mode", unknown.value);
        self.note(0, m.clone());
        m
    }

    /// A ModeCommand. Refused (with the reason) while the e-stop is latched.
    pub fn request_mode(
        &mut self,
        mode: ModeCommandMode,
        by: &str,
        q: &[f64],
        now: f64,
    ) -> Result<(), String> {
        let mode = Mode::from(mode);
        if mode == Mode::Estop {
            self.set_estop(true, by, q, now);
            return Ok(());
        }
        if self.estop_latched {
            let m = format!("mode request from {by} refused: e-stop latched (publish true on /agree/estop_release to release)");
            self.note(ExoStatus::FAULT_ESTOP, m.clone());
            return Err(m);
        }
        if !self.active && mode != Mode::Hold {
            let m = format!(
                "mode request from {by} refused: the device is not active (lifecycle): \
                 activate it to move the arm"
            );
            self.note(0, m.clone());
            return Err(m);
        }
        self.enter(mode, by, q, now);
        Ok(())
    }

    /// Engage (latched) or release into hold: `/agree/estop` true engages, `/agree/estop_release`
    /// true releases.
    pub fn set_estop(&mut self, engaged: bool, by: &str, q: &[f64], now: f64) {
        if engaged && !self.estop_latched {
            self.estop_latched = true;
            self.enter(Mode::Estop, by, q, now);
            self.note(ExoStatus::FAULT_ESTOP, format!("e-stop engaged by {by}"));
        } else if !engaged && self.estop_latched {
            self.estop_latched = false;
            self.enter(Mode::Hold, by, q, now);
            self.note(0, format!("e-stop released by {by}: holding"));
        }
    }

    /// An ImpedanceCommand. A rejected command is never applied; the last valid one stays.
    pub fn command(&mut self, c: &ImpedanceCommand, now: f64) -> Result<(), String> {
        match self.limits.validate(c) {
            Ok(sp) => {
                self.setpoint = Some(sp);
                self.last_command = now;
                // A rejection shows in `faults` until the next valid command.
                if self.faults & ExoStatus::FAULT_COMMAND_REJECTED != 0 {
                    self.faults &= !ExoStatus::FAULT_COMMAND_REJECTED;
                    self.revision += 1;
                }
                Ok(())
            }
            Err(m) => {
                self.rejected += 1;
                self.faults |= ExoStatus::FAULT_COMMAND_REJECTED;
                self.note(
                    ExoStatus::FAULT_COMMAND_REJECTED,
                    format!("command rejected: {m}"),
                );
                Err(m)
            }
        }
    }

    /// One control cycle: measured position and velocity in, motor torques out.
    pub fn update(&mut self, q: &[f64; DOF], qd: &[f64; DOF], now: f64) -> [f64; DOF] {
        let trig = self.model.dynamics.joint_trig(q);
        self.update_at(q, &trig, qd, now)
    }

    /// [`Device::update`] with the [`agree_model::Dynamics::joint_trig`] of `q` given.
    pub fn update_at(
        &mut self,
        q: &[f64; DOF],
        trig: &JointTrig<DOF>,
        qd: &[f64; DOF],
        now: f64,
    ) -> [f64; DOF] {
        let n = DOF;
        let mut active = 0u32;
        if self.mode == Mode::Impedance && now - self.last_command > self.ctrl.command_timeout_s {
            self.watchdog_trips += 1;
            self.enter(Mode::Hold, "watchdog", q, now);
            self.note(
                ExoStatus::FAULT_COMMAND_TIMEOUT,
                format!(
                    "no impedance command for {:.0} ms: holding",
                    self.ctrl.command_timeout_s * 1e3
                ),
            );
        }
        if self.mode != Mode::Estop {
            if let Some(j) = (0..n).find(|&j| qd[j].abs() > self.limits.max_velocity[j]) {
                active |= ExoStatus::FAULT_VELOCITY_LIMIT;
                if self.mode != Mode::Hold {
                    self.enter(Mode::Hold, "velocity limit", q, now);
                }
                self.note(
                    ExoStatus::FAULT_VELOCITY_LIMIT,
                    format!(
                        "{} at {:.2} rad/s exceeds {:.2}: holding",
                        self.limits.joint_names[j], qd[j], self.limits.max_velocity[j]
                    ),
                );
            }
        }
        let gravity = self.model.dynamics.gravity_torque_trig(trig);
        let mut tau = [0.0; DOF];
        for j in 0..n {
            tau[j] = match self.mode {
                Mode::Transparent => {
                    let f = &self.friction;
                    let coulomb = f.coulomb[j]
                        * crate::plant::saturating_tanh(qd[j] / self.ctrl.friction_velocity);
                    gravity[j] + self.ctrl.friction_compensation * (f.viscous[j] * qd[j] + coulomb)
                }
                Mode::Impedance => match &self.setpoint {
                    Some(s) => {
                        s.stiffness[j] * (s.position[j] - q[j])
                            + s.damping[j] * (s.velocity[j] - qd[j])
                            + gravity[j]
                            + s.feedforward[j]
                    }
                    // Before the first setpoint: hold where the switch happened.
                    None => self.hold_torque(j, q, qd, gravity[j]),
                },
                Mode::Hold => self.hold_torque(j, q, qd, gravity[j]),
                Mode::Estop => match self.ctrl.estop_behaviour {
                    EstopBehaviour::Damped => -self.ctrl.estop_damping[j] * qd[j],
                    EstopBehaviour::Off => 0.0,
                },
            };
            if self.mode != Mode::Estop {
                // Software limits: a stiff virtual wall just inside the hard stops.
                let (lo, hi) = (self.limits.soft_min[j], self.limits.soft_max[j]);
                if q[j] > hi {
                    active |= ExoStatus::FAULT_JOINT_LIMIT;
                    tau[j] += -self.ctrl.wall_stiffness * (q[j] - hi)
                        - self.ctrl.wall_damping * qd[j].max(0.0);
                } else if q[j] < lo {
                    active |= ExoStatus::FAULT_JOINT_LIMIT;
                    tau[j] += self.ctrl.wall_stiffness * (lo - q[j])
                        - self.ctrl.wall_damping * qd[j].min(0.0);
                }
            }
            let max = self.limits.max_torque[j];
            if tau[j].abs() > max {
                active |= ExoStatus::FAULT_TORQUE_LIMIT;
                tau[j] = tau[j].clamp(-max, max);
            }
        }
        if self.estop_latched {
            active |= ExoStatus::FAULT_ESTOP;
        }
        let changed = (self.faults & !ExoStatus::FAULT_COMMAND_REJECTED) != active;
        self.faults = active | (self.faults & ExoStatus::FAULT_COMMAND_REJECTED);
        self.fault_history |= active;
        if changed {
            self.revision += 1;
        }
        tau
    }

    fn hold_torque(&self, j: usize, q: &[f64], qd: &[f64], gravity: f64) -> f64 {
        self.ctrl.hold_stiffness[j] * (self.hold_posture[j] - q[j])
            - self.ctrl.hold_damping[j] * qd[j]
            + gravity
    }

    /// How long ago the last valid impedance command arrived, in impedance mode (what the
    /// watchdog compares with `controller.command_timeout_s`); None in the other modes.
    pub fn command_age(&self, now: f64) -> Option<f64> {
        (self.mode == Mode::Impedance).then_some(now - self.last_command)
    }

    pub fn command_timeout_s(&self) -> f64 {
        self.ctrl.command_timeout_s
    }

    /// The status message (why it holds, after a fault).
    pub fn message(&self) -> &str {
        &self.message
    }

    /// The status message fields this controller owns.
    pub fn status(&self) -> ExoStatus {
        ExoStatus {
            joint_names: self.limits.joint_names.clone(),
            mode: u8::from(self.mode),
            mode_requested_by: self.mode_requested_by.clone(),
            faults: self.faults,
            fault_history: self.fault_history,
            message: self.message.clone(),
            rejected_commands: self.rejected,
            watchdog_trips: self.watchdog_trips,
            ..ExoStatus::default()
        }
    }
}

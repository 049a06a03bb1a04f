//! The physical arm: rigid-body dynamics of robot + human arm, joint friction and mechanical hard
//! stops, integrated with classical Runge-Kutta (RK4) at the control period.

use agree_model::dynamics::JointTrig;
use agree_model::{ArmModel, DOF};

/// Mechanical properties beyond the rigid bodies, per joint (rad, N m, s).
#[derive(Debug, Clone, PartialEq)]
pub struct PlantParams {
    /// Mechanical hard stops, rad.
    pub stop_min: Vec<f64>,
    pub stop_max: Vec<f64>,
    /// Viscous friction, N m s/rad.
    pub viscous: Vec<f64>,
    /// Coulomb friction, N m (smoothed by tanh over `coulomb_velocity` rad/s).
    pub coulomb: Vec<f64>,
    pub coulomb_velocity: f64,
    /// Hard-stop contact: stiffness N m/rad and damping N m s/rad while in contact.
    pub stop_stiffness: f64,
    pub stop_damping: f64,
}

impl PlantParams {
    /// Joint friction torque opposing `qd` (N m).
    pub fn friction(&self, j: usize, qd: f64) -> f64 {
        self.viscous[j] * qd + self.coulomb[j] * saturating_tanh(qd / self.coulomb_velocity)
    }

    /// Contact torque of the mechanical stops (N m); zero between them.
    pub fn hard_stop(&self, j: usize, q: f64, qd: f64) -> f64 {
        if q > self.stop_max[j] {
            -self.stop_stiffness * (q - self.stop_max[j]) - self.stop_damping * qd.max(0.0)
        } else if q < self.stop_min[j] {
            self.stop_stiffness * (self.stop_min[j] - q) - self.stop_damping * qd.min(0.0)
        } else {
            0.0
        }
    }
}

/// `tanh(x)`, which is +-1 to the last bit beyond |x| = 19.1 (1 - tanh is then under half an ulp
/// of 1): the Coulomb term's smoothing is that far out at any speed above 0.04 rad/s, and libm
/// computes an exponential until |x| = 22.
#[inline]
pub fn saturating_tanh(x: f64) -> f64 {
    if x.abs() > 19.1 {
        x.signum()
    } else {
        x.tanh()
    }
}

/// True state of the arm (what sensors measure, imperfectly).
#[derive(Debug, Clone)]
pub struct Plant {
    pub model: ArmModel,
    pub params: PlantParams,
    pub q: [f64; DOF],
    pub qd: [f64; DOF],
    /// Last acceleration, rad/s^2.
    pub qdd: [f64; DOF],
    pub time: f64,
    /// Switch off friction and stops (energy checks of the rigid-body model).
    pub ideal: bool,
}

impl Plant {
    pub fn new(model: ArmModel, params: PlantParams, q0: &[f64; DOF]) -> Plant {
        Plant {
            model,
            params,
            q: *q0,
            qd: [0.0; DOF],
            qdd: [0.0; DOF],
            time: 0.0,
            ideal: false,
        }
    }

    /// The acceleration at (`q`, `qd`), the posture's `trig` given.
    #[inline]
    fn accel(
        &self,
        trig: &JointTrig<DOF>,
        q: &[f64; DOF],
        qd: &[f64; DOF],
        tau_in: &[f64; DOF],
    ) -> [f64; DOF] {
        let tau = if self.ideal {
            *tau_in
        } else {
            std::array::from_fn(|j| {
                tau_in[j] - self.params.friction(j, qd[j]) + self.params.hard_stop(j, q[j], qd[j])
            })
        };
        self.model.dynamics.forward_trig(trig, qd, &tau).into()
    }

    /// Advance by `dt` in `substeps` RK4 steps, the torques held over the period.
    pub fn advance(
        &mut self,
        tau_motor: &[f64; DOF],
        tau_human: &[f64; DOF],
        dt: f64,
        substeps: u32,
    ) {
        let trig = self.model.dynamics.joint_trig(&self.q);
        self.advance_from(&trig, tau_motor, tau_human, dt, substeps);
    }

    /// [`Plant::advance`] with the [`agree_model::Dynamics::joint_trig`] of the arm's posture
    /// `q` given (what the simulator computed for its step already).
    pub fn advance_from(
        &mut self,
        trig: &JointTrig<DOF>,
        tau_motor: &[f64; DOF],
        tau_human: &[f64; DOF],
        dt: f64,
        substeps: u32,
    ) {
        let tau = std::array::from_fn(|j| tau_motor[j] + tau_human[j]);
        let h = dt / f64::from(substeps.max(1));
        self.step_from(trig, &tau, h);
        for _ in 1..substeps.max(1) {
            self.step(&tau, h);
        }
    }

    /// One RK4 step of `dt` with the joint torques `tau` held over it.
    pub fn step(&mut self, tau: &[f64; DOF], dt: f64) {
        let trig = self.model.dynamics.joint_trig(&self.q);
        self.step_from(&trig, tau, dt);
    }

    /// [`Plant::step`] from the posture whose trig is `trig0`.
    fn step_from(&mut self, trig0: &JointTrig<DOF>, tau: &[f64; DOF], dt: f64) {
        let add = |a: &[f64; DOF], b: &[f64; DOF], h: f64| -> [f64; DOF] {
            std::array::from_fn(|j| a[j] + h * b[j])
        };
        let (q0, v0) = (self.q, self.qd);
        let d = &self.model.dynamics;
        // The stages' postures are a small step from q0: no sine or cosine of their own.
        let near = |dq: &[f64; DOF]| d.joint_trig_near(trig0, &q0, dq);
        let scale = |v: &[f64; DOF], h: f64| -> [f64; DOF] { std::array::from_fn(|j| h * v[j]) };
        let a1 = self.accel(trig0, &q0, &v0, tau);
        let (dq2, v2) = (scale(&v0, dt / 2.0), add(&v0, &a1, dt / 2.0));
        let q2 = add(&q0, &v0, dt / 2.0);
        let a2 = self.accel(&near(&dq2), &q2, &v2, tau);
        let (dq3, v3) = (scale(&v2, dt / 2.0), add(&v0, &a2, dt / 2.0));
        let q3 = add(&q0, &v2, dt / 2.0);
        let a3 = self.accel(&near(&dq3), &q3, &v3, tau);
        let (dq4, v4) = (scale(&v3, dt), add(&v0, &a3, dt));
        let q4 = add(&q0, &v3, dt);
        let a4 = self.accel(&near(&dq4), &q4, &v4, tau);
        for j in 0..DOF {
            self.q[j] = q0[j] + dt / 6.0 * (v0[j] + 2.0 * v2[j] + 2.0 * v3[j] + v4[j]);
            self.qd[j] = v0[j] + dt / 6.0 * (a1[j] + 2.0 * a2[j] + 2.0 * a3[j] + a4[j]);
            self.qdd[j] = (a1[j] + 2.0 * a2[j] + 2.0 * a3[j] + a4[j]) / 6.0;
        }
        self.time += dt;
    }

    /// Kinetic + potential energy of the rigid bodies, J.
    pub fn energy(&self) -> f64 {
        let d = &self.model.dynamics;
        d.kinetic_energy(&self.q, &self.qd) + d.potential_energy(&self.q)
    }
}

//! The virtual patient: the arm of a person with an impairment, as torques on the joints.
//! Reduced range with resistance growing past its edges, velocity-dependent spasticity, voluntary
//! effort toward (or against) the device's reference, and fatigue that wears the effort down.

use crate::config::{AssessmentParams, PatientParams};
use rand::rngs::StdRng;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

/// The patient on the day `course.session` of a course: each range edge has closed
/// `range_recovery` of its gap to the recovered range per session (a geometric approach, as
/// recovery slows near its plateau), resistance and spasticity have lost `resistance_recovery`
/// per session, and from day 1 on each edge and the voluntary effort vary from day to day,
/// drawn from `seed` and the day so a course is reproducible. Day 0 is the patient as given.
pub fn on_session(p: &PatientParams, seed: u64) -> PatientParams {
    let c = &p.course;
    let days = c.session as i32;
    let range_left = (1.0 - c.range_recovery).powi(days);
    let resistance_left = (1.0 - c.resistance_recovery).powi(days);
    let approach = |from: &[f64], to: &[f64]| -> Vec<f64> {
        from.iter()
            .zip(to)
            .map(|(a, b)| b + (a - b) * range_left)
            .collect()
    };
    let mut min = approach(&p.comfortable_min_deg, &c.recovered_min_deg);
    let mut max = approach(&p.comfortable_max_deg, &c.recovered_max_deg);
    let mut effort = p.voluntary_effort;
    if c.session > 0 {
        let mut rng = StdRng::seed_from_u64(seed ^ (u64::from(c.session) << 32));
        let normal = |std: f64| Normal::new(0.0, std).expect("std checked in 0..=20");
        let (edge, day_effort) = (normal(c.day_range_std_deg), normal(c.day_effort_std));
        for j in 0..min.len() {
            min[j] += edge.sample(&mut rng);
            max[j] += edge.sample(&mut rng);
            // A bad day narrows the range; it never inverts it.
            if max[j] - min[j] < 1.0 {
                let mid = 0.5 * (min[j] + max[j]);
                (min[j], max[j]) = (mid - 0.5, mid + 0.5);
            }
        }
        effort += day_effort.sample(&mut rng);
    }
    PatientParams {
        comfortable_min_deg: min,
        comfortable_max_deg: max,
        resistance_stiffness: p.resistance_stiffness * resistance_left,
        spasticity_damping: p
            .spasticity_damping
            .iter()
            .map(|d| d * resistance_left)
            .collect(),
        voluntary_effort: effort,
        ..p.clone()
    }
}

#[derive(Debug, Clone)]
pub struct Patient {
    min: Vec<f64>,
    max: Vec<f64>,
    k_resist: f64,
    width: f64,
    spasticity: Vec<f64>,
    spasticity_velocity: f64,
    pub voluntary_effort: f64,
    fatigue_tau: f64,
    /// Seconds of active exercise so far (fatigue clock).
    pub active_time: f64,
}

impl Patient {
    pub fn new(p: &PatientParams) -> Patient {
        Patient {
            min: p
                .comfortable_min_deg
                .iter()
                .map(|d| d.to_radians())
                .collect(),
            max: p
                .comfortable_max_deg
                .iter()
                .map(|d| d.to_radians())
                .collect(),
            k_resist: p.resistance_stiffness,
            width: p.resistance_width_deg.to_radians(),
            spasticity: p.spasticity_damping.clone(),
            spasticity_velocity: p.spasticity_velocity,
            voluntary_effort: p.voluntary_effort,
            fatigue_tau: p.fatigue_time_constant_s,
            active_time: 0.0,
        }
    }

    /// Passive resistance past the comfortable range: k w (exp(excess / w) - 1), capped so a
    /// runaway posture cannot produce unbounded torque.
    pub fn resistance(&self, j: usize, q: f64) -> f64 {
        let grow =
            |excess: f64| self.k_resist * self.width * ((excess / self.width).min(6.0).exp() - 1.0);
        if q > self.max[j] {
            -grow(q - self.max[j])
        } else if q < self.min[j] {
            grow(self.min[j] - q)
        } else {
            0.0
        }
    }

    /// Spasticity: extra damping on the part of the speed above the threshold.
    pub fn spasticity(&self, j: usize, qd: f64) -> f64 {
        let excess = qd.abs() - self.spasticity_velocity;
        if excess > 0.0 {
            -self.spasticity[j] * excess * qd.signum()
        } else {
            0.0
        }
    }

    /// Effort share left after fatigue.
    pub fn effort_now(&self) -> f64 {
        self.voluntary_effort * (-self.active_time / self.fatigue_tau).exp()
    }

    /// Torque of the patient's arm. `reference` is the device's setpoint (position, stiffness) the
    /// patient follows (effort > 0) or works against (effort < 0); `None` outside impedance mode.
    pub fn torque<const N: usize>(
        &mut self,
        q: &[f64; N],
        qd: &[f64; N],
        reference: Option<(&[f64], &[f64])>,
        dt: f64,
    ) -> [f64; N] {
        if reference.is_some() {
            self.active_time += dt;
        }
        let effort = self.effort_now();
        std::array::from_fn(|j| {
            let voluntary = match reference {
                Some((qr, k)) => effort * k[j] * (qr[j] - q[j]),
                None => 0.0,
            };
            self.resistance(j, q[j]) + self.spasticity(j, qd[j]) + voluntary
        })
    }
}

impl Patient {
    /// Torque of the patient moving on their own toward the posture they intend (`intent`:
    /// angles and rates): their muscles as a spring-damper about it, each joint's torque within
    /// its `strength`, worn down by fatigue as in impedance mode; plus their resistance and
    /// spasticity. In an active assessment, on a transparent device.
    pub fn active_torque<const N: usize>(
        &mut self,
        (q, qd): (&[f64; N], &[f64; N]),
        (qi, qdi): (&[f64; N], &[f64; N]),
        a: &AssessmentParams,
        dt: f64,
    ) -> [f64; N] {
        self.active_time += dt;
        let fatigue = (-self.active_time / self.fatigue_tau).exp();
        std::array::from_fn(|j| {
            let s = a.strength_nm[j] * fatigue;
            let muscle = (a.stiffness * (qi[j] - q[j]) + a.damping * (qdi[j] - qd[j])).clamp(-s, s);
            muscle + self.resistance(j, q[j]) + self.spasticity(j, qd[j])
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> PatientParams {
        PatientParams {
            comfortable_min_deg: vec![-10.0],
            comfortable_max_deg: vec![10.0],
            resistance_stiffness: 4.0,
            resistance_width_deg: 6.0,
            spasticity_damping: vec![0.5],
            spasticity_velocity: 1.0,
            voluntary_effort: 0.5,
            fatigue_time_constant_s: 100.0,
            course: crate::config::CourseParams {
                session: 0,
                recovered_min_deg: vec![-30.0],
                recovered_max_deg: vec![30.0],
                range_recovery: 0.1,
                resistance_recovery: 0.05,
                day_range_std_deg: 0.0,
                day_effort_std: 0.0,
            },
            assessment: crate::config::AssessmentParams {
                strength_nm: vec![5.0],
                stiffness: 40.0,
                damping: 4.0,
                repetitions: 3,
                far_move_s: 2.0,
                hold_s: 1.0,
                fast_move_s: 0.6,
                fast_share: 0.5,
                rest_s: 1.0,
                reach_std_deg: 1.0,
            },
        }
    }

    fn course(session: u32, day_range_std_deg: f64) -> PatientParams {
        let p = params();
        PatientParams {
            course: crate::config::CourseParams {
                session,
                day_range_std_deg,
                ..p.course.clone()
            },
            ..p
        }
    }

    #[test]
    fn day_zero_is_the_configured_patient() {
        let p = course(0, 2.0);
        assert_eq!(on_session(&p, 7), p);
    }

    #[test]
    fn the_range_recovers_geometrically_and_resistance_falls() {
        // Without day-to-day spread: the gap 20 deg shrinks by 10 % a session.
        let day10 = on_session(&course(10, 0.0), 7);
        let gap = 20.0 * 0.9f64.powi(10);
        assert!((day10.comfortable_max_deg[0] - (30.0 - gap)).abs() < 1e-9);
        assert!((day10.comfortable_min_deg[0] + (30.0 - gap)).abs() < 1e-9);
        assert!((day10.resistance_stiffness - 4.0 * 0.95f64.powi(10)).abs() < 1e-12);
        assert!((day10.spasticity_damping[0] - 0.5 * 0.95f64.powi(10)).abs() < 1e-12);
        let day100 = on_session(&course(100, 0.0), 7);
        assert!(
            (day100.comfortable_max_deg[0] - 30.0).abs() < 1e-3,
            "the plateau"
        );
    }

    #[test]
    fn days_vary_reproducibly_and_never_invert_the_range() {
        let a = on_session(&course(3, 2.0), 7);
        assert_eq!(a, on_session(&course(3, 2.0), 7), "same seed, same day");
        assert_ne!(a, on_session(&course(4, 2.0), 7));
        assert_ne!(a, on_session(&course(3, 2.0), 8));
        for day in 1..200 {
            let p = on_session(&course(day, 20.0), 1);
            assert!(p.comfortable_max_deg[0] - p.comfortable_min_deg[0] >= 1.0 - 1e-9);
        }
    }

    #[test]
    fn resistance_is_zero_inside_and_grows_outside() {
        let p = Patient::new(&params());
        assert_eq!(p.resistance(0, 0.1), 0.0);
        let edge = 10f64.to_radians();
        let r1 = p.resistance(0, edge + 0.01);
        let r2 = p.resistance(0, edge + 0.1);
        assert!(r1 < 0.0 && r2 < r1 * 10.0, "{r1} {r2}");
        // Slope 4 N m/rad at the edge.
        assert!((r1 / 0.01 + 4.0).abs() < 0.5);
        assert!(p.resistance(0, -edge - 0.05) > 0.0);
        assert!(p.resistance(0, 100.0).is_finite());
    }

    #[test]
    fn spasticity_only_above_threshold() {
        let p = Patient::new(&params());
        assert_eq!(p.spasticity(0, 0.9), 0.0);
        assert!((p.spasticity(0, 1.5) + 0.25).abs() < 1e-12);
        assert!((p.spasticity(0, -1.5) - 0.25).abs() < 1e-12);
    }

    #[test]
    fn effort_helps_then_fades_with_fatigue() {
        let mut p = Patient::new(&params());
        let t0 = p.torque(&[0.0], &[0.0], Some((&[0.1], &[50.0])), 0.001)[0];
        assert!((t0 - 0.5 * 50.0 * 0.1).abs() < 0.01);
        for _ in 0..100_000 {
            p.torque(&[0.0], &[0.0], Some((&[0.1], &[50.0])), 0.001);
        }
        let later = p.torque(&[0.0], &[0.0], Some((&[0.1], &[50.0])), 0.001)[0];
        assert!(later < t0 * 0.4, "{later} vs {t0}");
        let mut resist = Patient::new(&PatientParams {
            voluntary_effort: -0.5,
            ..params()
        });
        assert!(resist.torque(&[0.0], &[0.0], Some((&[0.1], &[50.0])), 0.001)[0] < 0.0);
    }
}

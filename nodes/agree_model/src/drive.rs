//! The device's joint controller as a sampled loop, and the damping it can render stably.
//!
//! The drive closes `tau = K (q_ref - q) + D (qd_ref - v) + gravity` at `control_rate_hz`, with `v`
//! from a critically damped alpha-beta tracker on the encoders (bandwidth `velocity_cutoff_hz`).
//! That estimate lags: where the arm's inertia along some direction of joint space is small (near
//! shoulder flexion of -90 deg abduction and rotation move almost nothing but the motors), a
//! damping that is fine elsewhere pumps energy in instead of taking it out, and the arm oscillates
//! at 30 Hz until the device's velocity limit trips. [`loop_radius`] is the spectral radius of the
//! loop linearized about a posture; [`stable_damping_share`] the share of a damping that keeps it
//! below one.
//!
//! Linearized about the setpoint, with gravity compensated exactly, the joints' viscous friction
//! in, and their Coulomb friction and the patient left out: those only take energy out.

use crate::DOF;
use nalgebra::{Matrix4, SMatrix, Vector4};

/// The device's joint controller (`model.drive`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Drive {
    /// Rate the impedance loop is closed at, Hz.
    pub control_rate_hz: f64,
    /// Bandwidth of the drive's velocity estimate from the encoders, Hz.
    pub velocity_cutoff_hz: f64,
}

impl Drive {
    /// The alpha-beta tracker's gains `(g, h)` at this rate and bandwidth: theta = exp(-2 pi fc dt),
    /// g = 1 - theta^2, h = (1 - theta)^2 (critically damped).
    pub fn tracker_gains(&self) -> (f64, f64) {
        let dt = 1.0 / self.control_rate_hz;
        let theta = (-std::f64::consts::TAU * self.velocity_cutoff_hz * dt).exp();
        (1.0 - theta * theta, (1.0 - theta).powi(2))
    }
}

/// A loop whose spectral radius per control period is at most this is taken as stable: every
/// mode decays, the slowest within about 5 s, a margin for what linearization leaves out.
pub const STABLE_RADIUS: f64 = 1.0 - 2e-4;

/// Shares of a damping tried, largest first, by [`stable_damping_share`]. Below the last one an
/// impedance mode would no longer damp the arm in any useful sense.
pub const DAMPING_SHARES: [f64; 8] = [1.0, 0.85, 0.7, 0.55, 0.4, 0.3, 0.2, 0.1];

const N: usize = 4 * DOF;

/// Spectral radius of the sampled impedance loop about a posture with mass matrix `mass`, the
/// joints' viscous `friction`, joint stiffness `k` and damping `d` (diagonal, per joint). Above 1
/// the arm oscillates with growing amplitude.
///
/// State: joint angles q and rates v (the arm under a torque held over each period, discretized
/// exactly) and the tracker's position and rate estimates.
pub fn loop_radius(
    mass: &Matrix4<f64>,
    friction: &[f64; DOF],
    k: &[f64; DOF],
    d: &[f64; DOF],
    drive: &Drive,
) -> f64 {
    let Some(minv) = mass.try_inverse() else {
        return f64::INFINITY;
    };
    let dt = 1.0 / drive.control_rate_hz;
    let (g, h) = drive.tracker_gains();
    // The arm, x = [q, v]: x' = A x + B tau; held torque over dt: exp of [[A, B], [0, 0]] dt.
    let mut c = SMatrix::<f64, 12, 12>::zeros();
    c.fixed_view_mut::<4, 4>(0, 4)
        .copy_from(&Matrix4::identity());
    c.fixed_view_mut::<4, 4>(4, 4)
        .copy_from(&(-minv * Matrix4::from_diagonal(&Vector4::from(*friction))));
    c.fixed_view_mut::<4, 4>(4, 8).copy_from(&minv);
    let e = (c * dt).exp();
    let phi = e.fixed_view::<8, 8>(0, 0).into_owned();
    let gamma = e.fixed_view::<8, 4>(0, 8).into_owned();
    // Tracker: r = q - xe - dt ve; xe' = xe + dt ve + g r; ve' = ve + (h / dt) r.
    // Torque from the new estimate: tau = -K q - D ve'.
    let kd = Matrix4::from_diagonal(&Vector4::from(*k));
    let dd = Matrix4::from_diagonal(&Vector4::from(*d));
    let tau_q = -(kd + dd * (h / dt));
    let tau_xe = dd * (h / dt);
    let tau_ve = -dd * (1.0 - h);
    let id = Matrix4::<f64>::identity();
    let mut a = SMatrix::<f64, N, N>::zeros();
    a.fixed_view_mut::<8, 8>(0, 0).copy_from(&phi);
    let mut arm_q = a.fixed_view_mut::<8, 4>(0, 0);
    arm_q += gamma * tau_q;
    a.fixed_view_mut::<8, 4>(0, 8).copy_from(&(gamma * tau_xe));
    a.fixed_view_mut::<8, 4>(0, 12).copy_from(&(gamma * tau_ve));
    let mut block = |row: usize, col: usize, m: Matrix4<f64>| {
        a.fixed_view_mut::<DOF, DOF>(row * DOF, col * DOF)
            .copy_from(&m);
    };
    block(2, 0, id * g);
    block(2, 2, id * (1.0 - g));
    block(2, 3, id * ((1.0 - g) * dt));
    block(3, 0, id * (h / dt));
    block(3, 2, id * (-h / dt));
    block(3, 3, id * (1.0 - h));
    // Schur without a bound on its iterations may never return on a defective matrix.
    match nalgebra::linalg::Schur::try_new(a, 1e-14, 10_000) {
        Some(schur) => schur
            .complex_eigenvalues()
            .iter()
            .map(|c| c.norm())
            .fold(0.0, f64::max),
        None => f64::INFINITY,
    }
}

/// The largest of [`DAMPING_SHARES`] of `d` that keeps the loop stable ([`STABLE_RADIUS`]) about
/// a posture with mass matrix `mass`; `None` when even the smallest does not.
pub fn stable_damping_share(
    mass: &Matrix4<f64>,
    friction: &[f64; DOF],
    k: &[f64; DOF],
    d: &[f64; DOF],
    drive: &Drive,
) -> Option<f64> {
    DAMPING_SHARES.into_iter().find(|s| {
        let ds = d.map(|x| x * s);
        loop_radius(mass, friction, k, &ds, drive) <= STABLE_RADIUS
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ArmModel;
    use nalgebra::Vector4;

    const DRIVE: Drive = Drive {
        control_rate_hz: 1000.0,
        velocity_cutoff_hz: 25.0,
    };
    // config/impedance_player.yaml's passive-assisted gains.
    const K: [f64; 4] = [250.0, 250.0, 120.0, 120.0];
    const D: [f64; 4] = [12.0, 12.0, 6.0, 6.0];
    // A posture of the stage-2 course exercises whose device faulted on velocity (shoulder
    // flexion -91 deg).
    const FAULTED: [f64; 4] = [-0.47, -1.59, 0.16, 1.93];

    /// The loop stepped sample by sample as the drive runs it, the arm integrated in 100 substeps
    /// per period, from a small displacement: how much the state grew over `steps`.
    fn growth(model: &ArmModel, mass: &Matrix4<f64>, d: &[f64; 4], steps: usize) -> f64 {
        let minv = mass.try_inverse().unwrap();
        let dt = 1.0 / DRIVE.control_rate_hz;
        let (g, h) = DRIVE.tracker_gains();
        let b = Vector4::from(model.viscous_friction);
        let mut q = Vector4::new(0.01, -0.01, 0.01, -0.01);
        let mut v = Vector4::zeros();
        let (mut xe, mut ve) = (q, Vector4::zeros());
        let size = |q: &Vector4<f64>, v: &Vector4<f64>| q.norm() + dt * v.norm();
        let start = size(&q, &v);
        let mut peak: f64 = 0.0;
        for i in 0..steps {
            let r = q - xe - ve * dt;
            xe += ve * dt + r * g;
            ve += r * (h / dt);
            let tau = Vector4::from_fn(|j, _| -K[j] * q[j] - d[j] * ve[j]);
            let hs = dt / 100.0;
            for _ in 0..100 {
                v += minv * (tau - b.component_mul(&v)) * hs;
                q += v * hs;
            }
            if i >= steps - 200 {
                peak = peak.max(size(&q, &v));
            }
        }
        peak / start
    }

    #[test]
    fn stiffness_alone_rings_and_damping_decays() {
        let m = Matrix4::identity() * 0.1;
        // Stiffness alone rings and, sampled, slowly grows (the torque held over a period lags
        // the arm); a little damping, or friction, decays.
        let r = loop_radius(&m, &[0.0; 4], &[100.0; 4], &[0.0; 4], &DRIVE);
        assert!(r > 1.0 && r < 1.0 + 1e-3, "{r}");
        assert!(loop_radius(&m, &[0.0; 4], &[100.0; 4], &[1.0; 4], &DRIVE) < STABLE_RADIUS);
        assert!(loop_radius(&m, &[1.0; 4], &[100.0; 4], &[0.0; 4], &DRIVE) < STABLE_RADIUS);
    }

    #[test]
    fn the_radius_agrees_with_the_loop_stepped_in_time() {
        let model = ArmModel::from_defaults();
        let b = model.viscous_friction;
        // And the rest posture of config/exo_sim.yaml.
        let faulted = model.dynamics.mass_matrix(&FAULTED);
        let rest = model
            .dynamics
            .mass_matrix(&[-18f64, -8.0, -13.0, 35.0].map(f64::to_radians));
        let r_faulted = loop_radius(&faulted, &b, &K, &D, &DRIVE);
        let r_rest = loop_radius(&rest, &b, &K, &D, &DRIVE);
        assert!(r_faulted > 1.005, "{r_faulted}");
        assert!(r_rest < STABLE_RADIUS, "{r_rest}");
        // Stepped in time: over the second of two seconds, once the slowest mode dominates, the
        // unstable loop grows and the stable one decays at the rate its radius gives, to 20 %.
        for (m, r) in [(faulted, r_faulted), (rest, r_rest)] {
            let rate = growth(&model, &m, &D, 2000) / growth(&model, &m, &D, 1000);
            let predicted = r.powi(1000);
            assert!(
                (rate / predicted - 1.0).abs() < 0.2,
                "grew {rate} over 1 s, radius {r} predicts {predicted}"
            );
        }
    }

    #[test]
    fn a_share_of_the_damping_is_stable_where_the_whole_is_not() {
        let model = ArmModel::from_defaults();
        let b = model.viscous_friction;
        let faulted = model.dynamics.mass_matrix(&FAULTED);
        let s = stable_damping_share(&faulted, &b, &K, &D, &DRIVE).unwrap();
        assert!((0.1..1.0).contains(&s), "{s}");
        assert!(loop_radius(&faulted, &b, &K, &D.map(|x| x * s), &DRIVE) <= STABLE_RADIUS);
        // The next larger share is not stable: the largest was chosen.
        let i = DAMPING_SHARES.iter().position(|&x| x == s).unwrap();
        let larger = D.map(|x| x * DAMPING_SHARES[i - 1]);
        assert!(loop_radius(&faulted, &b, &K, &larger, &DRIVE) > STABLE_RADIUS);
        // A drive whose velocity estimate lags far more cannot render even a tenth there.
        let slow = Drive {
            velocity_cutoff_hz: 2.0,
            ..DRIVE
        };
        assert_eq!(stable_damping_share(&faulted, &b, &K, &D, &slow), None);
    }
}

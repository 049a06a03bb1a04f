//! Rigid-body dynamics of the chain, `M(q) qdd + C(q, qd) qd + g(q) = tau`, by the recursive
//! Newton-Euler algorithm for modified DH frames (Craig, Introduction to Robotics, ch. 6).
//! The mass matrix comes from RNEA with unit accelerations (n calls; n = 4 here).

use crate::kinematics::Chain;
use nalgebra::{DMatrix, DVector, Isometry3, Matrix3, Vector3};

/// Mass properties of one link, in its own DH frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inertial {
    pub mass: f64,
    /// Centre of mass in the link frame, m.
    pub com: Vector3<f64>,
    /// Inertia tensor about the centre of mass, in the link frame axes, kg m^2.
    pub inertia: Matrix3<f64>,
}

impl Inertial {
    pub fn zero() -> Inertial {
        Inertial {
            mass: 0.0,
            com: Vector3::zeros(),
            inertia: Matrix3::zeros(),
        }
    }

    /// A point mass.
    pub fn point(mass: f64, com: Vector3<f64>) -> Inertial {
        Inertial {
            mass,
            com,
            inertia: Matrix3::zeros(),
        }
    }

    /// Two bodies rigidly joined (parallel-axis theorem).
    pub fn combine(&self, other: &Inertial) -> Inertial {
        let m = self.mass + other.mass;
        if m <= 0.0 {
            return Inertial::zero();
        }
        let com = (self.com * self.mass + other.com * other.mass) / m;
        let shift = |b: &Inertial| {
            let r = b.com - com;
            b.inertia + b.mass * (Matrix3::identity() * r.dot(&r) - r * r.transpose())
        };
        Inertial {
            mass: m,
            com,
            inertia: shift(self) + shift(other),
        }
    }
}

/// Chain + link masses + reflected rotor inertia per joint + gravity.
#[derive(Debug, Clone, PartialEq)]
pub struct Dynamics {
    pub chain: Chain,
    pub links: Vec<Inertial>,
    /// Reflected motor and gearbox inertia per joint (kg m^2), added on the diagonal of M.
    pub armature: Vec<f64>,
    /// Gravity in the base frame, m/s^2 (z up: (0, 0, -9.81)).
    pub gravity: Vector3<f64>,
}

impl Dynamics {
    pub fn dof(&self) -> usize {
        self.chain.dof()
    }

    /// `T(i-1, i)` of every joint at `q`: computed once and shared by the RNEA passes of a step.
    pub fn joint_transforms(&self, q: &[f64]) -> Vec<Isometry3<f64>> {
        self.chain
            .rows
            .iter()
            .zip(q)
            .map(|(row, &qi)| row.transform(qi))
            .collect()
    }

    /// Inverse dynamics: the joint torques that give `qdd` at (`q`, `qd`); gravity optional.
    pub fn rnea(&self, q: &[f64], qd: &[f64], qdd: &[f64], with_gravity: bool) -> DVector<f64> {
        self.rnea_with(&self.joint_transforms(q), qd, qdd, with_gravity)
    }

    /// RNEA on precomputed joint transforms.
    pub fn rnea_with(
        &self,
        transforms: &[Isometry3<f64>],
        qd: &[f64],
        qdd: &[f64],
        with_gravity: bool,
    ) -> DVector<f64> {
        let n = self.dof();
        let z = Vector3::z();
        let mut w = Vector3::zeros();
        let mut wd = Vector3::zeros();
        // Gravity enters as an upward acceleration of the base.
        let mut vd = if with_gravity {
            -self.gravity
        } else {
            Vector3::zeros()
        };
        let mut forces = Vec::with_capacity(n);
        let mut moments = Vec::with_capacity(n);
        for i in 0..n {
            let row = &self.chain.rows[i];
            let t = transforms[i];
            let rt = t.rotation.inverse();
            let p = t.translation.vector;
            let (thd, thdd) = (row.sign * qd[i], row.sign * qdd[i]);
            let w_new = rt * w + z * thd;
            let wd_new = rt * wd + (rt * w).cross(&(z * thd)) + z * thdd;
            let vd_new = rt * (wd.cross(&p) + w.cross(&w.cross(&p)) + vd);
            let link = &self.links[i];
            let c = link.com;
            let vdc = wd_new.cross(&c) + w_new.cross(&w_new.cross(&c)) + vd_new;
            forces.push(vdc * link.mass);
            moments.push(link.inertia * wd_new + w_new.cross(&(link.inertia * w_new)));
            (w, wd, vd) = (w_new, wd_new, vd_new);
        }
        let mut tau = DVector::zeros(n);
        let mut f_next = Vector3::zeros();
        let mut n_next = Vector3::zeros();
        for i in (0..n).rev() {
            // Quantities of link i+1 expressed in frame i come through T(i, i+1).
            let (r_next, p_next) = if i + 1 < n {
                let t = &transforms[i + 1];
                (t.rotation, t.translation.vector)
            } else {
                (nalgebra::UnitQuaternion::identity(), Vector3::zeros())
            };
            let f_child = r_next * f_next;
            let f = f_child + forces[i];
            let nm = moments[i]
                + r_next * n_next
                + self.links[i].com.cross(&forces[i])
                + p_next.cross(&f_child);
            let row = &self.chain.rows[i];
            tau[i] = row.sign * nm.dot(&z) + self.armature[i] * qdd[i];
            f_next = f;
            n_next = nm;
        }
        tau
    }

    /// Joint-space mass matrix M(q).
    pub fn mass_matrix(&self, q: &[f64]) -> DMatrix<f64> {
        self.mass_matrix_with(&self.joint_transforms(q))
    }

    fn mass_matrix_with(&self, transforms: &[Isometry3<f64>]) -> DMatrix<f64> {
        let n = self.dof();
        let zero = vec![0.0; n];
        let mut m = DMatrix::zeros(n, n);
        let mut e = vec![0.0; n];
        for j in 0..n {
            e[j] = 1.0;
            m.set_column(j, &self.rnea_with(transforms, &zero, &e, false));
            e[j] = 0.0;
        }
        // Symmetric by construction; average away rounding.
        (&m + m.transpose()) * 0.5
    }

    /// Gravity torques g(q).
    pub fn gravity_torque(&self, q: &[f64]) -> DVector<f64> {
        let zero = vec![0.0; self.dof()];
        self.rnea(q, &zero, &zero, true)
    }

    /// Coriolis, centrifugal and gravity torques h(q, qd) = C(q, qd) qd + g(q).
    pub fn bias_torque(&self, q: &[f64], qd: &[f64]) -> DVector<f64> {
        let zero = vec![0.0; self.dof()];
        self.rnea(q, qd, &zero, true)
    }

    /// Forward dynamics: qdd = M(q)^-1 (tau - h(q, qd)).
    pub fn forward(&self, q: &[f64], qd: &[f64], tau: &[f64]) -> DVector<f64> {
        let transforms = self.joint_transforms(q);
        let m = self.mass_matrix_with(&transforms);
        let zero = vec![0.0; self.dof()];
        let bias = self.rnea_with(&transforms, qd, &zero, true);
        let rhs = DVector::from_column_slice(tau) - bias;
        match m.clone().cholesky() {
            Some(ch) => ch.solve(&rhs),
            // M is positive definite for any physical parameters; LU only guards bad config.
            None => m
                .lu()
                .solve(&rhs)
                .unwrap_or_else(|| DVector::zeros(self.dof())),
        }
    }

    /// Kinetic energy 1/2 qd' M qd (J).
    pub fn kinetic_energy(&self, q: &[f64], qd: &[f64]) -> f64 {
        let v = DVector::from_column_slice(qd);
        0.5 * (v.transpose() * self.mass_matrix(q) * &v)[(0, 0)]
    }

    /// Potential energy of the links in the gravity field (J), zero at the base origin.
    pub fn potential_energy(&self, q: &[f64]) -> f64 {
        self.chain
            .frames(q)
            .iter()
            .zip(&self.links)
            .map(|(f, l)| {
                -l.mass
                    * self
                        .gravity
                        .dot(&(f * nalgebra::Point3::from(l.com)).coords)
            })
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::DhRow;
    use std::f64::consts::FRAC_PI_2;

    const G: f64 = 9.81;

    /// Horizontal joint axes: alpha_0 = 90 deg turns z_1 horizontal; links along x.
    fn pendulum(lengths: &[f64], masses: &[f64], izz: &[f64]) -> Dynamics {
        let mut rows = Vec::new();
        let mut links = Vec::new();
        for i in 0..lengths.len() {
            let a = if i == 0 { 0.0 } else { lengths[i - 1] };
            let alpha = if i == 0 { FRAC_PI_2 } else { 0.0 };
            rows.push(DhRow {
                alpha,
                a,
                d: 0.0,
                offset: 0.0,
                sign: 1.0,
            });
            let mut inertia = Matrix3::zeros();
            inertia[(2, 2)] = izz[i];
            links.push(Inertial {
                mass: masses[i],
                com: Vector3::new(lengths[i] / 2.0, 0.0, 0.0),
                inertia,
            });
        }
        Dynamics {
            chain: Chain {
                rows,
                tool: Vector3::new(*lengths.last().unwrap(), 0.0, 0.0),
            },
            links,
            armature: vec![0.0; lengths.len()],
            gravity: Vector3::new(0.0, 0.0, -G),
        }
    }

    #[test]
    fn one_joint_pendulum_by_hand() {
        let (l, m, i) = (0.4, 2.0, 0.01);
        let d = pendulum(&[l], &[m], &[i]);
        let lc = l / 2.0;
        for q in [0.0, 0.3, 1.2, -2.0] {
            let mm = d.mass_matrix(&[q]);
            assert!((mm[(0, 0)] - (i + m * lc * lc)).abs() < 1e-12);
            // The COM is at height lc sin(q): V = m g lc sin q, g(q) = dV/dq.
            let g = d.gravity_torque(&[q]);
            assert!(
                (g[0] - m * G * lc * q.cos()).abs() < 1e-12,
                "q {q}: {}",
                g[0]
            );
        }
    }

    #[test]
    fn two_joint_pendulum_by_hand() {
        let (l1, l2, m1, m2, i1, i2) = (0.3, 0.25, 2.0, 1.5, 0.02, 0.01);
        let d = pendulum(&[l1, l2], &[m1, m2], &[i1, i2]);
        let (lc1, lc2) = (l1 / 2.0, l2 / 2.0);
        for (q1, q2) in [(0.0, 0.0), (0.4, 1.1), (-1.0, 2.5)] {
            let q = [q1, q2];
            let c2 = f64::cos(q2);
            let m = d.mass_matrix(&q);
            let m11 = i1 + i2 + m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2 + 2.0 * l1 * lc2 * c2);
            let m12 = i2 + m2 * (lc2 * lc2 + l1 * lc2 * c2);
            let m22 = i2 + m2 * lc2 * lc2;
            assert!((m[(0, 0)] - m11).abs() < 1e-12);
            assert!((m[(0, 1)] - m12).abs() < 1e-12);
            assert!((m[(1, 1)] - m22).abs() < 1e-12);
            let g = d.gravity_torque(&q);
            let g1 = (m1 * lc1 + m2 * l1) * G * q1.cos() + m2 * lc2 * G * (q1 + q2).cos();
            let g2 = m2 * lc2 * G * (q1 + q2).cos();
            assert!((g[0] - g1).abs() < 1e-12 && (g[1] - g2).abs() < 1e-12);
            // Coriolis: h1 = -m2 l1 lc2 sin q2 (2 qd1 qd2 + qd2^2), h2 = m2 l1 lc2 sin q2 qd1^2.
            let qd = [0.7, -1.3];
            let h = d.bias_torque(&q, &qd) - g;
            let s = m2 * l1 * lc2 * q2.sin();
            assert!((h[0] + s * (2.0 * qd[0] * qd[1] + qd[1] * qd[1])).abs() < 1e-12);
            assert!((h[1] - s * qd[0] * qd[0]).abs() < 1e-12);
        }
    }

    #[test]
    fn forward_inverts_inverse_dynamics() {
        let d = pendulum(&[0.3, 0.25, 0.2], &[2.0, 1.5, 1.0], &[0.02, 0.01, 0.005]);
        let (q, qd, qdd) = ([0.3, -0.8, 1.4], [0.5, 0.2, -1.0], [1.0, -2.0, 3.0]);
        let tau = d.rnea(&q, &qd, &qdd, true);
        let back = d.forward(&q, &qd, tau.as_slice());
        for i in 0..3 {
            assert!((back[i] - qdd[i]).abs() < 1e-9);
        }
    }

    #[test]
    fn combined_inertia_uses_parallel_axis() {
        let a = Inertial::point(1.0, Vector3::new(1.0, 0.0, 0.0));
        let b = Inertial::point(1.0, Vector3::new(-1.0, 0.0, 0.0));
        let c = a.combine(&b);
        assert_eq!(c.com, Vector3::zeros());
        assert!((c.inertia[(2, 2)] - 2.0).abs() < 1e-12 && c.inertia[(0, 0)].abs() < 1e-12);
    }
}

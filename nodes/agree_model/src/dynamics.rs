//! Rigid-body dynamics of the chain, `M(q) qdd + C(q, qd) qd + g(q) = tau`, by the recursive
//! Newton-Euler algorithm for modified DH frames (Craig, Introduction to Robotics, ch. 6).
//! The mass matrix comes from RNEA with unit accelerations (n calls; n = 4 here).

use crate::kinematics::{Chain, JointFrame};
use crate::params::{invalid, ModelError};
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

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

/// Chain + link masses + reflected rotor inertia per joint + gravity, for `N` joints. Fixed-size
/// (nalgebra's static vectors and matrices): a step of the simulator allocates nothing.
#[derive(Debug, Clone, PartialEq)]
pub struct Dynamics<const N: usize> {
    chain: Chain,
    links: [Inertial; N],
    /// Reflected motor and gearbox inertia per joint (kg m^2), added on the diagonal of M.
    armature: [f64; N],
    /// Gravity in the base frame, m/s^2 (z up: (0, 0, -9.81)).
    gravity: Vector3<f64>,
    /// `(sin, cos)` of each row's alpha: constant, and two of a step's transcendental calls.
    alpha: [(f64, f64); N],
}

/// A vector of one value per joint.
pub type JointVector<const N: usize> = SVector<f64, N>;

impl<const N: usize> Dynamics<N> {
    /// `chain` must have `N` rows.
    pub fn new(
        chain: Chain,
        links: [Inertial; N],
        armature: [f64; N],
        gravity: Vector3<f64>,
    ) -> Result<Dynamics<N>, ModelError> {
        if chain.dof() != N {
            return Err(invalid(
                "model.dh",
                format!("has {} joints, the dynamics {N}", chain.dof()),
            ));
        }
        let alpha = std::array::from_fn(|i| chain.rows[i].alpha.sin_cos());
        Ok(Dynamics {
            chain,
            links,
            armature,
            gravity,
            alpha,
        })
    }

    pub fn dof(&self) -> usize {
        N
    }

    pub fn chain(&self) -> &Chain {
        &self.chain
    }

    pub fn links(&self) -> &[Inertial; N] {
        &self.links
    }

    /// `T(i-1, i)` of every joint at `q`: computed once and shared by the RNEA passes of a step.
    #[inline]
    pub fn joint_frames(&self, q: &[f64; N]) -> [JointFrame; N] {
        std::array::from_fn(|i| {
            let (sa, ca) = self.alpha[i];
            self.chain.rows[i].frame_with(sa, ca, q[i])
        })
    }

    /// Inverse dynamics: the joint torques that give `qdd` at (`q`, `qd`); gravity optional.
    pub fn rnea(
        &self,
        q: &[f64; N],
        qd: &[f64; N],
        qdd: &[f64; N],
        with_gravity: bool,
    ) -> JointVector<N> {
        self.rnea_with(&self.joint_frames(q), qd, qdd, with_gravity)
    }

    /// RNEA on precomputed joint frames.
    #[inline]
    pub fn rnea_with(
        &self,
        frames: &[JointFrame; N],
        qd: &[f64; N],
        qdd: &[f64; N],
        with_gravity: bool,
    ) -> JointVector<N> {
        let z = Vector3::z();
        let mut w = Vector3::zeros();
        let mut wd = Vector3::zeros();
        // Gravity enters as an upward acceleration of the base.
        let mut vd = if with_gravity {
            -self.gravity
        } else {
            Vector3::zeros()
        };
        let mut forces = [Vector3::zeros(); N];
        let mut moments = [Vector3::zeros(); N];
        for i in 0..N {
            let sign = self.chain.rows[i].sign;
            let JointFrame {
                rotation: r,
                origin: p,
            } = &frames[i];
            let (thd, thdd) = (sign * qd[i], sign * qdd[i]);
            // R^T v without forming the transpose.
            let rw = r.tr_mul(&w);
            let w_new = rw + z * thd;
            let wd_new = r.tr_mul(&wd) + rw.cross(&(z * thd)) + z * thdd;
            let vd_new = r.tr_mul(&(wd.cross(p) + w.cross(&w.cross(p)) + vd));
            let link = &self.links[i];
            let c = link.com;
            let vdc = wd_new.cross(&c) + w_new.cross(&w_new.cross(&c)) + vd_new;
            forces[i] = vdc * link.mass;
            moments[i] = link.inertia * wd_new + w_new.cross(&(link.inertia * w_new));
            (w, wd, vd) = (w_new, wd_new, vd_new);
        }
        let mut tau = JointVector::<N>::zeros();
        let mut f_next = Vector3::zeros();
        let mut n_next = Vector3::zeros();
        for i in (0..N).rev() {
            // Quantities of link i+1 expressed in frame i come through T(i, i+1).
            let (f_child, n_child, p_next) = if i + 1 < N {
                let JointFrame {
                    rotation: r,
                    origin: p,
                } = &frames[i + 1];
                (r * f_next, r * n_next, *p)
            } else {
                (Vector3::zeros(), Vector3::zeros(), Vector3::zeros())
            };
            let f = f_child + forces[i];
            let nm =
                moments[i] + n_child + self.links[i].com.cross(&forces[i]) + p_next.cross(&f_child);
            tau[i] = self.chain.rows[i].sign * nm.z + self.armature[i] * qdd[i];
            f_next = f;
            n_next = nm;
        }
        tau
    }

    /// Joint-space mass matrix M(q).
    pub fn mass_matrix(&self, q: &[f64; N]) -> SMatrix<f64, N, N> {
        self.mass_matrix_with(&self.joint_frames(q))
    }

    /// M(q) by the composite-rigid-body algorithm in base coordinates: column i is the torque
    /// that a unit acceleration of joint i, the arm at rest, needs at every joint at or before i.
    /// The bodies beyond joint i move as one, so sums of mass, first moment and inertia about
    /// the base origin describe them. About a fifth of the work of N unit-acceleration RNEAs.
    #[inline]
    fn mass_matrix_with(&self, frames: &[JointFrame; N]) -> SMatrix<f64, N, N> {
        // Joint axes z_i (times the coordinate's sign) and origins o_i in the base frame.
        let mut axis = [Vector3::zeros(); N];
        let mut origin = [Vector3::zeros(); N];
        // Each link's mass, first moment m c and inertia about the base origin, base axes.
        let mut first = [Vector3::zeros(); N];
        let mut inertia = [Matrix3::zeros(); N];
        let (mut r, mut o) = (Matrix3::identity(), Vector3::zeros());
        for i in 0..N {
            o += r * frames[i].origin;
            r *= frames[i].rotation;
            axis[i] = r.column(2) * self.chain.rows[i].sign;
            origin[i] = o;
            let link = &self.links[i];
            let c = o + r * link.com;
            first[i] = c * link.mass;
            inertia[i] = r * link.inertia * r.transpose()
                + (Matrix3::identity() * c.norm_squared() - c * c.transpose()) * link.mass;
        }
        let mut m = SMatrix::<f64, N, N>::zeros();
        let (mut mass, mut h, mut j_o) = (0.0, Vector3::zeros(), Matrix3::zeros());
        for i in (0..N).rev() {
            // The composite of links i..N.
            mass += self.links[i].mass;
            h += first[i];
            j_o += inertia[i];
            // Unit angular acceleration `a` about the axis through o_i: the force and the moment
            // about the base origin that the composite needs.
            let a = axis[i];
            let force = a.cross(&(h - origin[i] * mass));
            let moment = j_o * a - h.cross(&a.cross(&origin[i]));
            for k in 0..=i {
                let v = axis[k].dot(&(moment - origin[k].cross(&force)));
                m[(k, i)] = v;
                m[(i, k)] = v;
            }
            m[(i, i)] += self.armature[i];
        }
        m
    }

    /// Gravity torques g(q).
    pub fn gravity_torque(&self, q: &[f64; N]) -> JointVector<N> {
        let zero = [0.0; N];
        self.rnea(q, &zero, &zero, true)
    }

    /// Coriolis, centrifugal and gravity torques h(q, qd) = C(q, qd) qd + g(q).
    pub fn bias_torque(&self, q: &[f64; N], qd: &[f64; N]) -> JointVector<N> {
        self.rnea(q, qd, &[0.0; N], true)
    }

    /// Forward dynamics: qdd = M(q)^-1 (tau - h(q, qd)).
    #[inline]
    pub fn forward(&self, q: &[f64; N], qd: &[f64; N], tau: &[f64; N]) -> JointVector<N> {
        let frames = self.joint_frames(q);
        let m = self.mass_matrix_with(&frames);
        let bias = self.rnea_with(&frames, qd, &[0.0; N], true);
        let rhs = JointVector::<N>::from(*tau) - bias;
        match m.cholesky() {
            Some(ch) => ch.solve(&rhs),
            // M is positive definite for any physical parameters; LU (dynamic-size, so it
            // allocates) only guards a degenerate configuration.
            None => nalgebra::DMatrix::from_column_slice(N, N, m.as_slice())
                .lu()
                .solve(&nalgebra::DVector::from_column_slice(rhs.as_slice()))
                .map_or_else(JointVector::<N>::zeros, |x| {
                    JointVector::<N>::from_column_slice(x.as_slice())
                }),
        }
    }

    /// Kinetic energy 1/2 qd' M qd (J).
    pub fn kinetic_energy(&self, q: &[f64; N], qd: &[f64; N]) -> f64 {
        let v = JointVector::<N>::from(*qd);
        0.5 * v.dot(&(self.mass_matrix(q) * v))
    }

    /// Potential energy of the links in the gravity field (J), zero at the base origin.
    pub fn potential_energy(&self, q: &[f64; N]) -> f64 {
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
    fn pendulum<const N: usize>(lengths: [f64; N], masses: [f64; N], izz: [f64; N]) -> Dynamics<N> {
        let rows = (0..N)
            .map(|i| DhRow {
                alpha: if i == 0 { FRAC_PI_2 } else { 0.0 },
                a: if i == 0 { 0.0 } else { lengths[i - 1] },
                d: 0.0,
                offset: 0.0,
                sign: 1.0,
            })
            .collect();
        let links = std::array::from_fn(|i| {
            let mut inertia = Matrix3::zeros();
            inertia[(2, 2)] = izz[i];
            Inertial {
                mass: masses[i],
                com: Vector3::new(lengths[i] / 2.0, 0.0, 0.0),
                inertia,
            }
        });
        let chain = Chain {
            rows,
            tool: Vector3::new(lengths[N - 1], 0.0, 0.0),
        };
        Dynamics::new(chain, links, [0.0; N], Vector3::new(0.0, 0.0, -G)).unwrap()
    }

    #[test]
    fn one_joint_pendulum_by_hand() {
        let (l, m, i) = (0.4, 2.0, 0.01);
        let d = pendulum([l], [m], [i]);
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
        let d = pendulum([l1, l2], [m1, m2], [i1, i2]);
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
        let d = pendulum([0.3, 0.25, 0.2], [2.0, 1.5, 1.0], [0.02, 0.01, 0.005]);
        let (q, qd, qdd) = ([0.3, -0.8, 1.4], [0.5, 0.2, -1.0], [1.0, -2.0, 3.0]);
        let tau = d.rnea(&q, &qd, &qdd, true);
        let back = d.forward(&q, &qd, &tau.into());
        for i in 0..3 {
            assert!((back[i] - qdd[i]).abs() < 1e-9);
        }
    }

    #[test]
    fn mass_matrix_columns_are_unit_acceleration_torques() {
        // A twisted chain (alphas off 90 deg, offsets, mixed signs, off-axis COMs, full
        // inertias, armature) so every term of the composite-body algorithm matters.
        let rows: Vec<DhRow> = (0..4)
            .map(|i| DhRow {
                alpha: [0.3, -1.2, 0.9, 1.6][i],
                a: [0.0, 0.12, -0.05, 0.2][i],
                d: [0.1, 0.0, 0.3, -0.07][i],
                offset: [0.0, 0.4, -0.2, 1.0][i],
                sign: [1.0, -1.0, -1.0, 1.0][i],
            })
            .collect();
        let links = std::array::from_fn(|i| {
            let f = i as f64 + 1.0;
            Inertial {
                mass: 0.5 + f,
                com: Vector3::new(0.05 * f, -0.02, 0.1 / f),
                inertia: Matrix3::new(
                    0.02 * f,
                    0.001,
                    -0.002,
                    0.001,
                    0.015,
                    0.003,
                    -0.002,
                    0.003,
                    0.01 * f,
                ),
            }
        });
        let chain = Chain {
            rows,
            tool: Vector3::new(0.2, 0.0, 0.0),
        };
        let d = Dynamics::new(
            chain,
            links,
            [0.01, 0.02, 0.0, 0.005],
            Vector3::new(0.0, 0.0, -G),
        )
        .unwrap();
        for q in [[0.0; 4], [0.3, -0.8, 1.4, 0.2], [-2.0, 1.1, -0.4, 2.6]] {
            let m = d.mass_matrix(&q);
            for i in 0..4 {
                let mut e = [0.0; 4];
                e[i] = 1.0;
                let column = d.rnea(&q, &[0.0; 4], &e, false);
                assert!((m.column(i) - column).norm() < 1e-12, "q {q:?} column {i}");
            }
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

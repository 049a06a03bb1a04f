//! Rigid-body dynamics of the chain, `M(q) qdd + C(q, qd) qd + g(q) = tau`, by the recursive
//! Newton-Euler algorithm for modified DH frames (Craig, Introduction to Robotics, ch. 6).
//! The mass matrix comes from composite rigid bodies in link frames, gravity torques from
//! composite bodies in base coordinates; RNEA without its velocity terms gives M qdd.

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
    /// Each link's first moment m c and inertia about its frame's origin, in its frame: the
    /// constant start of the composite bodies of [`Dynamics::mass_matrix`].
    about_origin: [(Vector3<f64>, Matrix3<f64>); N],
}

/// A vector of one value per joint.
pub type JointVector<const N: usize> = SVector<f64, N>;

/// The chain at one posture in base coordinates, what the composite-body algorithms need.
struct BaseFrames<const N: usize> {
    /// R(0, i) of each link.
    rotation: [Matrix3<f64>; N],
    /// Joint axes z_i (times the coordinate's sign).
    axis: [Vector3<f64>; N],
    /// Joint origins o_i.
    origin: [Vector3<f64>; N],
    /// Each link's centre of mass.
    com: [Vector3<f64>; N],
}

/// `(sin, cos)` of each joint's DH angle theta at one posture: a posture's only transcendental
/// functions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointTrig<const N: usize>(pub [(f64, f64); N]);

/// `T(i-1, i)` of a modified DH joint as its two plane rotations, RotX(alpha) RotZ(theta), and
/// its origin: rotating a vector takes 8 products and reads 4 numbers, where the matrix takes 9
/// and 9. What the link-frame algorithms rotate by, several times per link and call.
#[derive(Debug, Clone, Copy)]
struct DhFrame {
    /// sin, cos of alpha and of theta.
    sa: f64,
    ca: f64,
    st: f64,
    ct: f64,
    origin: Vector3<f64>,
}

impl DhFrame {
    /// `R v`, the vector of frame i in frame i-1's axes.
    #[inline]
    fn rotate(&self, v: &Vector3<f64>) -> Vector3<f64> {
        let (x, y) = (self.ct * v.x - self.st * v.y, self.st * v.x + self.ct * v.y);
        Vector3::new(x, self.ca * y - self.sa * v.z, self.sa * y + self.ca * v.z)
    }

    /// `R^T v`.
    #[inline]
    fn rotate_back(&self, v: &Vector3<f64>) -> Vector3<f64> {
        let (y, z) = (self.ca * v.y + self.sa * v.z, self.ca * v.z - self.sa * v.y);
        Vector3::new(self.ct * v.x + self.st * y, self.ct * y - self.st * v.x, z)
    }

    /// `R J R^T` of a symmetric `J`: `R (R J)^T`, column by column.
    #[inline]
    fn rotate_symmetric(&self, j: &Matrix3<f64>) -> Matrix3<f64> {
        let rj = Matrix3::from_columns(&[
            self.rotate(&j.column(0).into()),
            self.rotate(&j.column(1).into()),
            self.rotate(&j.column(2).into()),
        ]);
        Matrix3::from_columns(&[
            self.rotate(&rj.row(0).transpose()),
            self.rotate(&rj.row(1).transpose()),
            self.rotate(&rj.row(2).transpose()),
        ])
    }
}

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
        let about_origin = std::array::from_fn(|i| {
            let Inertial { mass, com, inertia } = links[i];
            let shift = Matrix3::identity() * com.norm_squared() - com * com.transpose();
            (com * mass, inertia + shift * mass)
        });
        Ok(Dynamics {
            chain,
            links,
            armature,
            gravity,
            alpha,
            about_origin,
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
        self.frames_of(&self.joint_trig(q))
    }

    /// `(sin, cos)` of every joint's DH angle theta at `q`.
    #[inline]
    pub fn joint_trig(&self, q: &[f64; N]) -> JointTrig<N> {
        JointTrig(std::array::from_fn(|i| {
            self.chain.rows[i].theta(q[i]).sin_cos()
        }))
    }

    /// [`Dynamics::joint_trig`] at `q + dq`, from `trig` at `q`: what an integrator's stages
    /// need, a small step away from where the step began. By the angle-addition formulas, with
    /// sin and cos of the small angle by their Taylor series: where |theta step| < 1/16 rad the
    /// series' first omitted term is below 1e-20, so the result is libm's to rounding, for a
    /// quarter of the time. A larger step calls libm.
    #[inline]
    pub fn joint_trig_near(
        &self,
        trig: &JointTrig<N>,
        q: &[f64; N],
        dq: &[f64; N],
    ) -> JointTrig<N> {
        JointTrig(std::array::from_fn(|i| {
            let row = &self.chain.rows[i];
            let d = row.sign * dq[i];
            if d.abs() >= 0.0625 {
                return row.theta(q[i] + dq[i]).sin_cos();
            }
            let d2 = d * d;
            let sd =
                d * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0 * (1.0 - d2 / 42.0 * (1.0 - d2 / 72.0))));
            let cd = 1.0
                - d2 / 2.0
                    * (1.0 - d2 / 12.0 * (1.0 - d2 / 30.0 * (1.0 - d2 / 56.0 * (1.0 - d2 / 90.0))));
            let (s, c) = trig.0[i];
            (s * cd + c * sd, c * cd - s * sd)
        }))
    }

    /// The joint frames from the angles' sines and cosines.
    #[inline]
    fn frames_of(&self, trig: &JointTrig<N>) -> [JointFrame; N] {
        std::array::from_fn(|i| {
            let (sa, ca) = self.alpha[i];
            self.chain.rows[i].frame_of(sa, ca, trig.0[i])
        })
    }

    /// The joint frames as [`DhFrame`]s.
    #[inline]
    fn dh_frames(&self, trig: &JointTrig<N>) -> [DhFrame; N] {
        std::array::from_fn(|i| {
            let (sa, ca) = self.alpha[i];
            let (st, ct) = trig.0[i];
            let row = &self.chain.rows[i];
            DhFrame {
                sa,
                ca,
                st,
                ct,
                origin: Vector3::new(row.a, -sa * row.d, ca * row.d),
            }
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
        self.newton_euler::<true>(&self.dh_frames(&self.joint_trig(q)), qd, qdd, with_gravity)
    }

    /// `M(q) qdd`, the torques that give `qdd` to the arm at rest without gravity: RNEA without
    /// its velocity terms (a third of its products), cheaper than forming M.
    pub fn mass_times(&self, q: &[f64; N], qdd: &[f64; N]) -> JointVector<N> {
        self.mass_times_trig(&self.joint_trig(q), qdd)
    }

    /// [`Dynamics::mass_times`] at the posture whose [`Dynamics::joint_trig`] is `trig`.
    pub fn mass_times_trig(&self, trig: &JointTrig<N>, qdd: &[f64; N]) -> JointVector<N> {
        self.newton_euler::<false>(&self.dh_frames(trig), &[0.0; N], qdd, false)
    }

    /// RNEA in link frames on precomputed joint frames; `MOVING` false takes `qd` as zero and
    /// skips the terms it zeroes.
    #[inline]
    fn newton_euler<const MOVING: bool>(
        &self,
        frames: &[DhFrame; N],
        qd: &[f64; N],
        qdd: &[f64; N],
        with_gravity: bool,
    ) -> JointVector<N> {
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
            let (r, p) = (&frames[i], &frames[i].origin);
            let link = &self.links[i];
            let c = link.com;
            // Products with z's zeros written out: IEEE arithmetic keeps the compiler from
            // dropping them (0 times an infinity is not 0).
            let mut wd_new = r.rotate_back(&wd);
            wd_new.z += sign * qdd[i];
            if MOVING {
                let thd = sign * qd[i];
                let rw = r.rotate_back(&w);
                let mut w_new = rw;
                w_new.z += thd;
                // rw x (0, 0, thd).
                let wd_new = wd_new + Vector3::new(rw.y * thd, -rw.x * thd, 0.0);
                let vd_new = r.rotate_back(&(wd.cross(p) + w.cross(&w.cross(p)) + vd));
                let vdc = wd_new.cross(&c) + w_new.cross(&w_new.cross(&c)) + vd_new;
                forces[i] = vdc * link.mass;
                moments[i] = link.inertia * wd_new + w_new.cross(&(link.inertia * w_new));
                (w, wd, vd) = (w_new, wd_new, vd_new);
            } else {
                let vd_new = r.rotate_back(&(wd.cross(p) + vd));
                forces[i] = (wd_new.cross(&c) + vd_new) * link.mass;
                moments[i] = link.inertia * wd_new;
                (wd, vd) = (wd_new, vd_new);
            }
        }
        let mut tau = JointVector::<N>::zeros();
        let mut f_next = Vector3::zeros();
        let mut n_next = Vector3::zeros();
        for i in (0..N).rev() {
            // Quantities of link i+1 expressed in frame i come through T(i, i+1).
            let (f_child, n_child, p_next) = if i + 1 < N {
                let r = &frames[i + 1];
                (r.rotate(&f_next), r.rotate(&n_next), r.origin)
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

    /// Each link's rotation, joint axis and origin, and centre of mass, in the base frame.
    #[inline]
    fn in_base(&self, frames: &[JointFrame; N]) -> BaseFrames<N> {
        let mut b = BaseFrames {
            rotation: [Matrix3::identity(); N],
            axis: [Vector3::zeros(); N],
            origin: [Vector3::zeros(); N],
            com: [Vector3::zeros(); N],
        };
        let (mut r, mut o) = (Matrix3::identity(), Vector3::zeros());
        for i in 0..N {
            o += r * frames[i].origin;
            r *= frames[i].rotation;
            b.rotation[i] = r;
            b.axis[i] = r.column(2) * self.chain.rows[i].sign;
            b.origin[i] = o;
            b.com[i] = o + r * self.links[i].com;
        }
        b
    }

    /// Joint-space mass matrix M(q).
    pub fn mass_matrix(&self, q: &[f64; N]) -> SMatrix<f64, N, N> {
        self.mass_matrix_with(&self.dh_frames(&self.joint_trig(q)))
    }

    /// M(q) by the composite-rigid-body algorithm in link frames (Featherstone, Rigid Body
    /// Dynamics Algorithms, ch. 6): the bodies beyond joint i move as one under a unit
    /// acceleration of joint i, and the force they need, carried down the chain frame by frame,
    /// gives column i at every joint before it. In its own frame a joint's axis is z, so each
    /// entry is a moment's z: no rotation into the base, a third fewer products than there.
    #[inline]
    fn mass_matrix_with(&self, frames: &[DhFrame; N]) -> SMatrix<f64, N, N> {
        let mut m = SMatrix::<f64, N, N>::zeros();
        // The composite of links i..N: mass, first moment and inertia about frame i's origin.
        let (mut mass, mut h, mut j) = (0.0, Vector3::zeros(), Matrix3::zeros());
        for i in (0..N).rev() {
            if i + 1 < N {
                // From frame i+1 into frame i, the reference point moved from its origin p.
                let (r, p) = (&frames[i + 1], &frames[i + 1].origin);
                let hr = r.rotate(&h);
                let shift = Matrix3::identity() * (mass * p.norm_squared() + 2.0 * hr.dot(p))
                    - p * (p * mass + hr).transpose()
                    - hr * p.transpose();
                j = r.rotate_symmetric(&j) + shift;
                h = hr + p * mass;
            }
            let (first, inertia) = &self.about_origin[i];
            mass += self.links[i].mass;
            h += first;
            j += inertia;
            // A unit angular acceleration about z: the moment and the force it needs.
            let mut moment: Vector3<f64> = j.column(2).into();
            // z x h.
            let mut force = Vector3::new(-h.y, h.x, 0.0);
            let sign = self.chain.rows[i].sign;
            m[(i, i)] = moment.z + self.armature[i];
            for k in (0..i).rev() {
                let r = &frames[k + 1];
                force = r.rotate(&force);
                moment = r.rotate(&moment) + r.origin.cross(&force);
                let v = sign * self.chain.rows[k].sign * moment.z;
                m[(k, i)] = v;
                m[(i, k)] = v;
            }
        }
        m
    }

    /// Gravity torques g(q), by composite bodies in base coordinates: joint k holds
    /// the links k..N, whose weight acts at their common centre of mass. The device compensates
    /// gravity at every 1 kHz cycle; this is a third of the work of an RNEA at rest.
    pub fn gravity_torque(&self, q: &[f64; N]) -> JointVector<N> {
        self.gravity_torque_trig(&self.joint_trig(q))
    }

    /// [`Dynamics::gravity_torque`] at the posture whose [`Dynamics::joint_trig`] is `trig`.
    pub fn gravity_torque_trig(&self, trig: &JointTrig<N>) -> JointVector<N> {
        let BaseFrames {
            axis, origin, com, ..
        } = self.in_base(&self.frames_of(trig));
        let mut tau = JointVector::<N>::zeros();
        let (mut mass, mut h) = (0.0, Vector3::zeros());
        for i in (0..N).rev() {
            mass += self.links[i].mass;
            h += com[i] * self.links[i].mass;
            // The moment about joint i's axis of the composite's weight, held by the joint.
            tau[i] = axis[i].dot(&(h - origin[i] * mass).cross(&-self.gravity));
        }
        tau
    }

    /// Coriolis, centrifugal and gravity torques h(q, qd) = C(q, qd) qd + g(q).
    pub fn bias_torque(&self, q: &[f64; N], qd: &[f64; N]) -> JointVector<N> {
        self.rnea(q, qd, &[0.0; N], true)
    }

    /// Forward dynamics: qdd = M(q)^-1 (tau - h(q, qd)).
    #[inline]
    pub fn forward(&self, q: &[f64; N], qd: &[f64; N], tau: &[f64; N]) -> JointVector<N> {
        self.forward_trig(&self.joint_trig(q), qd, tau)
    }

    /// [`Dynamics::forward`] at the posture whose [`Dynamics::joint_trig`] is `trig`.
    #[inline]
    pub fn forward_trig(
        &self,
        trig: &JointTrig<N>,
        qd: &[f64; N],
        tau: &[f64; N],
    ) -> JointVector<N> {
        let frames = self.dh_frames(trig);
        let m = self.mass_matrix_with(&frames);
        let bias = self.newton_euler::<true>(&frames, qd, &[0.0; N], true);
        let rhs = JointVector::<N>::from(*tau) - bias;
        match solve_spd(&m, &rhs) {
            Some(x) => x,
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

    /// The hand's linear velocity, m/s, by [`Chain::hand_velocity_along`] on the joint frames
    /// from the cached sines and cosines of alpha: half the chain's transcendental calls, in the
    /// trajectory checks that take it at every sample.
    pub fn hand_velocity(&self, q: &[f64; N], qd: &[f64; N]) -> Vector3<f64> {
        let frames = self.frames_of(&self.joint_trig(q));
        self.chain
            .hand_velocity_along(Chain::poses_of(frames.into_iter()), qd)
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

/// `x` with `m x = b`, `m` symmetric positive definite, by `m = L D L^T` on plain arrays: no
/// square root, one division per row. nalgebra's Cholesky (views, a square root per row) took
/// 90 ns at N = 4 here, this 21 ns, of a forward-dynamics call of about 500. `None` when `m` is
/// not positive definite.
#[inline]
fn solve_spd<const N: usize>(m: &SMatrix<f64, N, N>, b: &JointVector<N>) -> Option<JointVector<N>> {
    // L is unit lower triangular; only its strict lower part is stored.
    let mut l = [[0.0; N]; N];
    let (mut d, mut inv_d) = ([0.0; N], [0.0; N]);
    for j in 0..N {
        let mut dj = m[(j, j)];
        for k in 0..j {
            dj -= l[j][k] * l[j][k] * d[k];
        }
        // NaN is refused too.
        if dj.is_nan() || dj <= 0.0 {
            return None;
        }
        (d[j], inv_d[j]) = (dj, 1.0 / dj);
        for i in j + 1..N {
            let mut s = m[(i, j)];
            for k in 0..j {
                s -= l[i][k] * l[j][k] * d[k];
            }
            l[i][j] = s * inv_d[j];
        }
    }
    // L y = b, then D L^T x = y.
    let mut y = [0.0; N];
    for i in 0..N {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i][k] * y[k];
        }
        y[i] = s;
    }
    let mut x = JointVector::<N>::zeros();
    for i in (0..N).rev() {
        let mut s = y[i] * inv_d[i];
        for k in i + 1..N {
            s -= l[k][i] * x[k];
        }
        x[i] = s;
    }
    Some(x)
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
    fn mass_matrix_columns_and_gravity_are_rneas() {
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
            let g = d.gravity_torque(&q);
            let by_rnea = d.rnea(&q, &[0.0; 4], &[0.0; 4], true);
            assert!(
                (g - by_rnea).norm() < 1e-12,
                "q {q:?}: {g} against {by_rnea}"
            );
            let m = d.mass_matrix(&q);
            for i in 0..4 {
                let mut e = [0.0; 4];
                e[i] = 1.0;
                let column = d.rnea(&q, &[0.0; 4], &e, false);
                assert!((m.column(i) - column).norm() < 1e-12, "q {q:?} column {i}");
            }
            let qd = [0.7, -1.3, 0.4, 2.0];
            let v = d.hand_velocity(&q, &qd);
            assert!(
                (v - d.chain().hand_velocity(&q, &qd)).norm() < 1e-15,
                "q {q:?}"
            );
            let qdd = [1.0, -2.0, 0.5, 3.0];
            let times = d.mass_times(&q, &qdd);
            let expect = m * JointVector::<4>::from(qdd);
            assert!(
                (times - expect).norm() < 1e-12,
                "q {q:?}: {times} against {expect}"
            );
        }
    }

    #[test]
    fn a_dh_frame_rotates_as_its_matrix() {
        let row = DhRow {
            alpha: -1.1,
            a: 0.12,
            d: -0.3,
            offset: 0.4,
            sign: -1.0,
        };
        let chain = Chain {
            rows: vec![row],
            tool: Vector3::zeros(),
        };
        let d = Dynamics::new(chain, [Inertial::zero()], [0.0], Vector3::zeros()).unwrap();
        let q = [0.7];
        let (dh, matrix) = (d.dh_frames(&d.joint_trig(&q))[0], d.joint_frames(&q)[0]);
        let (r, v) = (matrix.rotation, Vector3::new(0.3, -1.2, 2.5));
        assert!((dh.origin - matrix.origin).norm() < 1e-15);
        assert!((dh.rotate(&v) - r * v).norm() < 1e-15);
        assert!((dh.rotate_back(&v) - r.transpose() * v).norm() < 1e-15);
        let j = Matrix3::new(
            0.02, 0.001, -0.002, 0.001, 0.015, 0.003, -0.002, 0.003, 0.01,
        );
        assert!((dh.rotate_symmetric(&j) - r * j * r.transpose()).norm() < 1e-15);
    }

    #[test]
    fn the_ldl_solve_agrees_with_cholesky_and_refuses_what_is_not_positive_definite() {
        for k in 0..50 {
            let a = SMatrix::<f64, 4, 4>::from_fn(|i, j| ((i * 7 + j * 3 + k) as f64 * 0.37).sin());
            let m = a * a.transpose() + SMatrix::<f64, 4, 4>::identity() * 0.01;
            let b = JointVector::<4>::from_fn(|i, _| (i + k) as f64 - 1.5);
            let expect = m.cholesky().unwrap().solve(&b);
            let x = solve_spd(&m, &b).unwrap();
            assert!((x - expect).norm() <= 1e-9 * expect.norm(), "k {k}");
            assert!((m * x - b).norm() < 1e-9 * b.norm().max(1.0));
        }
        let mut indefinite = SMatrix::<f64, 4, 4>::identity();
        indefinite[(2, 2)] = -1.0;
        assert!(solve_spd(&indefinite, &JointVector::<4>::zeros()).is_none());
        let mut nan = SMatrix::<f64, 4, 4>::identity();
        nan[(1, 1)] = f64::NAN;
        assert!(solve_spd(&nan, &JointVector::<4>::zeros()).is_none());
    }

    #[test]
    fn the_trig_of_a_nearby_posture_is_libms_to_rounding() {
        let d = pendulum([0.3, 0.25, 0.2], [2.0, 1.5, 1.0], [0.02, 0.01, 0.005]);
        let q = [0.3, -2.8, 1.4];
        let trig = d.joint_trig(&q);
        // Small steps go through the series, the last one through libm.
        for step in [0.0, 1e-9, -3e-4, 0.01, -0.06, 0.2] {
            let dq = [step, -0.5 * step, 0.9 * step];
            let near = d.joint_trig_near(&trig, &q, &dq);
            let q2: [f64; 3] = std::array::from_fn(|i| q[i] + dq[i]);
            let exact = d.joint_trig(&q2);
            for i in 0..3 {
                let (s, c) = near.0[i];
                let (se, ce) = exact.0[i];
                assert!(
                    (s - se).abs() < 4e-16 && (c - ce).abs() < 4e-16,
                    "step {step} joint {i}"
                );
            }
            let (qd, tau) = ([0.5, 0.2, -1.0], [1.0, -2.0, 0.3]);
            let a = d.forward_trig(&near, &qd, &tau);
            assert!((a - d.forward(&q2, &qd, &tau)).norm() < 1e-12);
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

//! Forward kinematics from modified Denavit-Hartenberg parameters (Craig; seed 000 Eq. 1-2):
//! `T(i-1, i) = RotX(alpha_{i-1}) TransX(a_{i-1}) RotZ(theta_i) TransZ(d_i)`, with
//! `theta_i = sign_i * q_i + offset_i` so the joint coordinates keep the demonstrations' signs.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::Deserialize;

/// One row of the modified DH table (angles in rad, lengths in m).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DhRow {
    /// alpha_{i-1}: twist about the previous x axis.
    pub alpha: f64,
    /// a_{i-1}: length along the previous x axis.
    pub a: f64,
    /// d_i: offset along this joint's z axis.
    pub d: f64,
    /// Added to the joint angle: theta_i = sign * q_i + offset.
    pub offset: f64,
    /// +1 or -1: the direction of the joint coordinate about z_i.
    pub sign: f64,
}

impl DhRow {
    /// `T(i-1, i)` at joint coordinate `q`.
    pub fn transform(&self, q: f64) -> Isometry3<f64> {
        self.frame(q).isometry()
    }

    /// `T(i-1, i)` at joint coordinate `q` as a rotation matrix and origin.
    pub fn frame(&self, q: f64) -> JointFrame {
        let (sa, ca) = self.alpha.sin_cos();
        self.frame_with(sa, ca, q)
    }

    /// [`DhRow::frame`] with `sin(alpha)`, `cos(alpha)` given: the dynamics caches them, as
    /// they do not change with the joint.
    #[inline]
    pub fn frame_with(&self, sa: f64, ca: f64, q: f64) -> JointFrame {
        self.frame_of(sa, ca, self.theta(q).sin_cos())
    }

    /// theta = sign * q + offset, the angle about z_i.
    #[inline]
    pub fn theta(&self, q: f64) -> f64 {
        self.sign * q + self.offset
    }

    /// [`DhRow::frame_with`] with `(sin, cos)` of theta given as well.
    #[inline]
    pub fn frame_of(&self, sa: f64, ca: f64, (st, ct): (f64, f64)) -> JointFrame {
        // RotX(alpha) RotZ(theta), and the origin RotX(alpha) (a, 0, 0) + R (0, 0, d).
        JointFrame {
            rotation: Matrix3::new(ct, -st, 0.0, ca * st, ca * ct, -sa, sa * st, sa * ct, ca),
            origin: Vector3::new(self.a, -sa * self.d, ca * self.d),
        }
    }
}

/// A rigid transform as a rotation matrix and an origin. The dynamics rotates many vectors by
/// each joint's frame per step, and a matrix-vector product is cheaper than a quaternion's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointFrame {
    pub rotation: Matrix3<f64>,
    pub origin: Vector3<f64>,
}

impl JointFrame {
    pub fn isometry(&self) -> Isometry3<f64> {
        let r = Rotation3::from_matrix_unchecked(self.rotation);
        Isometry3::from_parts(
            Translation3::from(self.origin),
            UnitQuaternion::from_rotation_matrix(&r),
        )
    }
}

/// A serial chain: joint rows plus a fixed tool transform (the hand, seed 000's `T(n, e)`).
#[derive(Debug, Clone, PartialEq)]
pub struct Chain {
    pub rows: Vec<DhRow>,
    /// Hand point in the last link frame, m.
    pub tool: Vector3<f64>,
}

impl Chain {
    pub fn dof(&self) -> usize {
        self.rows.len()
    }

    /// `T(0, i)` for i = 1..=n, as rotation matrices and origins: composed by matrix products,
    /// with no allocation. The hand's position and speed are checked at 1 kHz over every planned
    /// and played trajectory; through `Isometry3` each pose also cost a rotation-to-quaternion
    /// conversion and each call a `Vec`.
    pub fn poses<'a>(&'a self, q: &'a [f64]) -> impl Iterator<Item = JointFrame> + 'a {
        Chain::poses_of(self.rows.iter().zip(q).map(|(row, &qi)| row.frame(qi)))
    }

    /// `T(0, i)` composed from each joint's `T(i-1, i)`: what [`Chain::poses`] does with the
    /// joint frames it computes, for a caller that has them already.
    pub fn poses_of(frames: impl Iterator<Item = JointFrame>) -> impl Iterator<Item = JointFrame> {
        let base = JointFrame {
            rotation: Matrix3::identity(),
            origin: Vector3::zeros(),
        };
        frames.scan(base, |t, f| {
            *t = JointFrame {
                origin: t.origin + t.rotation * f.origin,
                rotation: t.rotation * f.rotation,
            };
            Some(*t)
        })
    }

    /// `T(0, i)` for i = 1..=n.
    pub fn frames(&self, q: &[f64]) -> Vec<Isometry3<f64>> {
        self.poses(q).map(|f| f.isometry()).collect()
    }

    /// The hand in the base frame, given the last pose (the base itself for no joint).
    fn hand_of(&self, last: Option<JointFrame>) -> Vector3<f64> {
        last.map_or(self.tool, |t| t.origin + t.rotation * self.tool)
    }

    /// Hand position in the base frame, m.
    pub fn hand_position(&self, q: &[f64]) -> Vector3<f64> {
        self.hand_of(self.poses(q).last())
    }

    /// Hand position Jacobian (3 x dof, m/rad): column i is the hand velocity for a unit rate of
    /// joint i, the same geometry as [`Chain::hand_velocity`].
    pub fn hand_jacobian(&self, q: &[f64]) -> nalgebra::DMatrix<f64> {
        // Column i is sign_i z_i x (p - o_i): z_i and z_i x o_i first, p once the chain ends.
        let mut last = None;
        let axes: Vec<(Vector3<f64>, Vector3<f64>)> = self
            .poses(q)
            .zip(&self.rows)
            .map(|(f, row)| {
                let z = f.rotation.column(2) * row.sign;
                last = Some(f);
                (z, z.cross(&f.origin))
            })
            .collect();
        let p = self.hand_of(last);
        let mut j = nalgebra::DMatrix::zeros(3, axes.len());
        for (i, (z, zo)) in axes.iter().enumerate() {
            j.set_column(i, &(z.cross(&p) - zo));
        }
        j
    }

    /// Hand linear velocity, m/s, by the geometric Jacobian: v = sum_i sign_i qd_i z_i x (p - o_i),
    /// summed in one pass as (sum_i w_i z_i) x p - sum_i w_i z_i x o_i, w_i = sign_i qd_i.
    pub fn hand_velocity(&self, q: &[f64], qd: &[f64]) -> Vector3<f64> {
        self.hand_velocity_along(self.poses(q), qd)
    }

    /// [`Chain::hand_velocity`] along the poses `T(0, i)` given.
    pub fn hand_velocity_along(
        &self,
        poses: impl Iterator<Item = JointFrame>,
        qd: &[f64],
    ) -> Vector3<f64> {
        let (mut omega, mut moment) = (Vector3::zeros(), Vector3::zeros());
        let mut last = None;
        for ((f, row), &w) in poses.zip(&self.rows).zip(qd) {
            let z = f.rotation.column(2) * (row.sign * w);
            omega += z;
            moment += z.cross(&f.origin);
            last = Some(f);
        }
        omega.cross(&self.hand_of(last)) - moment
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    fn planar2(l1: f64, l2: f64) -> Chain {
        let row = |a| DhRow {
            alpha: 0.0,
            a,
            d: 0.0,
            offset: 0.0,
            sign: 1.0,
        };
        Chain {
            rows: vec![row(0.0), row(l1)],
            tool: Vector3::new(l2, 0.0, 0.0),
        }
    }

    #[test]
    fn closed_form_frame_is_the_composed_dh_transform() {
        let row = DhRow {
            alpha: 1.1,
            a: 0.25,
            d: -0.4,
            offset: 0.3,
            sign: -1.0,
        };
        for q in [-2.5, -0.4, 0.0, 0.9, 3.0] {
            let theta = row.sign * q + row.offset;
            let composed = Isometry3::rotation(Vector3::x() * row.alpha)
                * Isometry3::translation(row.a, 0.0, 0.0)
                * Isometry3::rotation(Vector3::z() * theta)
                * Isometry3::translation(0.0, 0.0, row.d);
            let f = row.frame(q);
            let r = composed.rotation.to_rotation_matrix();
            assert!((f.rotation - r.matrix()).norm() < 1e-12, "q {q}");
            assert!((f.origin - composed.translation.vector).norm() < 1e-12);
            let back = row.transform(q);
            assert!((back.to_homogeneous() - composed.to_homogeneous()).norm() < 1e-12);
        }
    }

    #[test]
    fn planar_two_link_by_hand() {
        let c = planar2(0.3, 0.2);
        let p = c.hand_position(&[FRAC_PI_2, -FRAC_PI_2]);
        assert!((p - Vector3::new(0.2, 0.3, 0.0)).norm() < 1e-12, "{p}");
        let (q1, q2) = (0.4f64, 0.9f64);
        let p = c.hand_position(&[q1, q2]);
        let expect = Vector3::new(
            0.3 * q1.cos() + 0.2 * (q1 + q2).cos(),
            0.3 * q1.sin() + 0.2 * (q1 + q2).sin(),
            0.0,
        );
        assert!((p - expect).norm() < 1e-12);
    }

    #[test]
    fn jacobian_velocity_matches_finite_difference() {
        let c = planar2(0.3, 0.2);
        let (q, qd) = ([0.4, 0.9], [0.7, -1.3]);
        let h = 1e-7;
        let qp = [q[0] + qd[0] * h, q[1] + qd[1] * h];
        let fd = (c.hand_position(&qp) - c.hand_position(&q)) / h;
        assert!((fd - c.hand_velocity(&q, &qd)).norm() < 1e-5);
    }

    #[test]
    fn jacobian_columns_are_unit_rate_velocities() {
        let c = planar2(0.3, 0.2);
        let q = [0.4, 0.9];
        let j = c.hand_jacobian(&q);
        for i in 0..2 {
            let mut qd = [0.0; 2];
            qd[i] = 1.0;
            let v = c.hand_velocity(&q, &qd);
            assert!((j.column(i) - v).norm() < 1e-12);
        }
    }
}

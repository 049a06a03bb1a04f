//! Forward kinematics from modified Denavit-Hartenberg parameters (Craig; seed 000 Eq. 1-2):
//! `T(i-1, i) = RotX(alpha_{i-1}) TransX(a_{i-1}) RotZ(theta_i) TransZ(d_i)`, with
//! `theta_i = sign_i * q_i + offset_i` so the joint coordinates keep the demonstrations' signs.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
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
        let theta = self.sign * q + self.offset;
        let rx = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), self.alpha);
        let rz = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), theta);
        // RotX * TransX * RotZ * TransZ = (TransX' then) ... composed as isometries.
        Isometry3::from_parts(Translation3::identity(), rx)
            * Isometry3::from_parts(
                Translation3::new(self.a, 0.0, 0.0),
                UnitQuaternion::identity(),
            )
            * Isometry3::from_parts(Translation3::identity(), rz)
            * Isometry3::from_parts(
                Translation3::new(0.0, 0.0, self.d),
                UnitQuaternion::identity(),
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

    /// `T(0, i)` for i = 1..=n.
    pub fn frames(&self, q: &[f64]) -> Vec<Isometry3<f64>> {
        let mut t = Isometry3::identity();
        self.rows
            .iter()
            .zip(q)
            .map(|(row, &qi)| {
                t *= row.transform(qi);
                t
            })
            .collect()
    }

    /// Hand position in the base frame, m.
    pub fn hand_position(&self, q: &[f64]) -> Vector3<f64> {
        let last = self
            .frames(q)
            .last()
            .copied()
            .unwrap_or_else(Isometry3::identity);
        (last * Point3::from(self.tool)).coords
    }

    /// Hand position Jacobian (3 x dof, m/rad): column i is the hand velocity for a unit rate of
    /// joint i, the same geometry as [`Chain::hand_velocity`].
    pub fn hand_jacobian(&self, q: &[f64]) -> nalgebra::DMatrix<f64> {
        let frames = self.frames(q);
        let p = self.hand_position(q);
        let mut j = nalgebra::DMatrix::zeros(3, frames.len());
        for (i, (f, row)) in frames.iter().zip(&self.rows).enumerate() {
            let z = f.rotation * Vector3::z();
            j.set_column(i, &(z.cross(&(p - f.translation.vector)) * row.sign));
        }
        j
    }

    /// Hand linear velocity, m/s, by the geometric Jacobian: v = sum_i sign_i qd_i z_i x (p - o_i).
    pub fn hand_velocity(&self, q: &[f64], qd: &[f64]) -> Vector3<f64> {
        let frames = self.frames(q);
        let p = self.hand_position(q);
        frames
            .iter()
            .zip(&self.rows)
            .zip(qd)
            .map(|((f, row), &w)| {
                let z = f.rotation * Vector3::z();
                let o = f.translation.vector;
                z.cross(&(p - o)) * (row.sign * w)
            })
            .sum()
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

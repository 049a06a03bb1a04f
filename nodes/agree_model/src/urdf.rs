//! The robot with the patient's arm as URDF, for `/robot_description`, RViz and Foxglove. It is
//! generated from the [`ArmModel`] the nodes compute with, so it cannot drift from it.
//!
//! Each link's frame is its modified-DH frame. `T(i-1, i) = RotX(alpha) TransX(a) RotZ(offset)
//! TransZ(d) RotZ(sign q)`, since RotZ and TransZ commute. That gives joint `i` the fixed origin
//! `RotX(alpha) TransX(a) RotZ(offset) TransZ(d)` and the axis `(0, 0, sign)`, with the URDF
//! joint position equal to the suite's joint coordinate `q`. The hand is a fixed joint at the
//! tool point. The link masses and inertias are those of the dynamics, the patient's segments
//! included, and the limits are the device's software limits.

use crate::params::ArmModel;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use std::fmt::Write;

/// The root link, as robot_state_publisher and REP 105 name it.
pub const BASE_LINK: &str = "base_link";
/// The link at the point the suite calls the hand.
pub const HAND_LINK: &str = "hand";

/// The link that joint `name` moves.
pub fn link_of(joint: &str) -> String {
    format!("{joint}_link")
}

/// Cylinders this thick draw the links (a visual only).
const LINK_RADIUS: f64 = 0.025;
/// Spheres this large draw the joints.
const JOINT_RADIUS: f64 = 0.035;

/// One joint of the URDF: the child link's pose in the parent's is `origin` then a rotation of
/// `axis_sign * q` about z (`axis_sign` 0 for the fixed hand joint).
#[derive(Debug, Clone, PartialEq)]
pub struct JointFrame {
    pub name: String,
    pub parent: String,
    pub child: String,
    pub origin: Isometry3<f64>,
    pub axis_sign: f64,
}

impl JointFrame {
    /// The child's pose in the parent's frame at joint position `q`.
    pub fn at(&self, q: f64) -> Isometry3<f64> {
        self.origin * Isometry3::from_parts(Translation3::identity(), rot_z(self.axis_sign * q))
    }
}

/// The moving joints in device order, then the fixed hand joint: what the URDF states, and what
/// a state publisher turns joint states into.
pub fn joint_frames(model: &ArmModel) -> (Vec<JointFrame>, JointFrame) {
    let chain = &model.dynamics.chain();
    let mut parent = BASE_LINK.to_string();
    let mut joints = Vec::new();
    for (row, name) in chain.rows.iter().zip(&model.joint_names) {
        let origin = Isometry3::from_parts(Translation3::identity(), rot_x(row.alpha))
            * Isometry3::translation(row.a, 0.0, 0.0)
            * Isometry3::from_parts(Translation3::identity(), rot_z(row.offset))
            * Isometry3::translation(0.0, 0.0, row.d);
        let child = link_of(name);
        joints.push(JointFrame {
            name: name.clone(),
            parent: std::mem::replace(&mut parent, child.clone()),
            child,
            origin,
            axis_sign: row.sign,
        });
    }
    let hand = JointFrame {
        name: format!("{HAND_LINK}_joint"),
        parent,
        child: HAND_LINK.to_string(),
        origin: Isometry3::translation(chain.tool.x, chain.tool.y, chain.tool.z),
        axis_sign: 0.0,
    };
    (joints, hand)
}

/// The URDF of `model`, named `robot`, with `max_effort` (N m per joint, the actuators'
/// saturation) as the joints' effort limits.
pub fn urdf(model: &ArmModel, robot: &str, max_effort: &[f64]) -> String {
    let chain = &model.dynamics.chain();
    let mut s = String::new();
    let _ = writeln!(s, r#"<?xml version="1.0"?>"#);
    let _ = writeln!(
        s,
        "<!-- Generated from config/agree_model.yaml by agree_model::urdf: do not edit. -->"
    );
    let _ = writeln!(s, r#"<robot name="{}">"#, xml(robot));
    let _ = writeln!(
        s,
        r#"  <material name="device"><color rgba="0.6 0.6 0.65 1"/></material>"#
    );
    let _ = writeln!(
        s,
        r#"  <material name="hand"><color rgba="0.9 0.6 0.2 1"/></material>"#
    );
    let _ = writeln!(s, r#"  <link name="{BASE_LINK}"/>"#);
    let (joints, hand) = joint_frames(model);
    for (i, j) in joints.iter().enumerate() {
        let _ = writeln!(s, r#"  <joint name="{}" type="revolute">"#, xml(&j.name));
        let _ = writeln!(s, r#"    <parent link="{}"/>"#, xml(&j.parent));
        let _ = writeln!(s, r#"    <child link="{}"/>"#, xml(&j.child));
        let _ = writeln!(s, "    {}", origin_tag(&j.origin));
        let _ = writeln!(s, r#"    <axis xyz="0 0 {}"/>"#, num(j.axis_sign));
        let l = &model.limits;
        let _ = writeln!(
            s,
            r#"    <limit lower="{}" upper="{}" velocity="{}" effort="{}"/>"#,
            num(l.min[i]),
            num(l.max[i]),
            num(l.max_velocity[i]),
            num(max_effort.get(i).copied().unwrap_or(0.0))
        );
        let _ = writeln!(s, "  </joint>");
        // The segment to the next joint (or the hand) is fixed in this link's frame.
        let next = match chain.rows.get(i + 1) {
            Some(n) => Vector3::new(n.a, 0.0, 0.0) + rot_x(n.alpha) * Vector3::new(0.0, 0.0, n.d),
            None => chain.tool,
        };
        let _ = writeln!(s, r#"  <link name="{}">"#, xml(&j.child));
        inertial(&mut s, &model.dynamics.links()[i]);
        segment_visual(&mut s, next);
        let _ = writeln!(s, "  </link>");
    }
    let _ = writeln!(s, r#"  <joint name="{}" type="fixed">"#, xml(&hand.name));
    let _ = writeln!(s, r#"    <parent link="{}"/>"#, xml(&hand.parent));
    let _ = writeln!(s, r#"    <child link="{HAND_LINK}"/>"#);
    let _ = writeln!(s, "    {}", origin_tag(&hand.origin));
    let _ = writeln!(s, "  </joint>");
    let _ = writeln!(s, r#"  <link name="{HAND_LINK}">"#);
    let _ = writeln!(
        s,
        r#"    <visual><geometry><sphere radius="0.035"/></geometry><material name="hand"/></visual>"#
    );
    let _ = writeln!(s, "  </link>");
    let _ = writeln!(s, "</robot>");
    s
}

fn rot_x(angle: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::x_axis(), angle)
}

fn rot_z(angle: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), angle)
}

fn inertial(s: &mut String, b: &crate::Inertial) {
    if b.mass <= 0.0 {
        return;
    }
    let i = &b.inertia;
    let _ = writeln!(s, "    <inertial>");
    let _ = writeln!(
        s,
        r#"      <origin xyz="{} {} {}" rpy="0 0 0"/>"#,
        num(b.com.x),
        num(b.com.y),
        num(b.com.z)
    );
    let _ = writeln!(s, r#"      <mass value="{}"/>"#, num(b.mass));
    let _ = writeln!(
        s,
        r#"      <inertia ixx="{}" ixy="{}" ixz="{}" iyy="{}" iyz="{}" izz="{}"/>"#,
        num(i[(0, 0)]),
        num(i[(0, 1)]),
        num(i[(0, 2)]),
        num(i[(1, 1)]),
        num(i[(1, 2)]),
        num(i[(2, 2)])
    );
    let _ = writeln!(s, "    </inertial>");
}

/// A joint's housing (a sphere at the link origin) and the cylinder from it to `to`.
fn segment_visual(s: &mut String, to: Vector3<f64>) {
    let _ = writeln!(
        s,
        r#"    <visual><geometry><sphere radius="{}"/></geometry><material name="device"/></visual>"#,
        num(JOINT_RADIUS)
    );
    let length = to.norm();
    if length < 1e-6 {
        return;
    }
    // A URDF cylinder lies along its z axis, centred on its origin.
    let along = UnitQuaternion::rotation_between(&Vector3::z(), &to)
        .unwrap_or_else(|| rot_x(std::f64::consts::PI));
    let mid = to / 2.0;
    let origin = Isometry3::from_parts(Translation3::from(mid), along);
    let _ = writeln!(s, "    <visual>");
    let _ = writeln!(s, "      {}", origin_tag(&origin));
    let _ = writeln!(
        s,
        r#"      <geometry><cylinder radius="{}" length="{}"/></geometry>"#,
        num(LINK_RADIUS),
        num(length)
    );
    let _ = writeln!(s, r#"      <material name="device"/>"#);
    let _ = writeln!(s, "    </visual>");
}

fn origin_tag(t: &Isometry3<f64>) -> String {
    let p = t.translation.vector;
    // URDF's rpy is fixed-axis X, then Y, then Z: R = Rz(yaw) Ry(pitch) Rx(roll), as nalgebra's.
    let (r, pi, y) = t.rotation.euler_angles();
    format!(
        r#"<origin xyz="{} {} {}" rpy="{} {} {}"/>"#,
        num(p.x),
        num(p.y),
        num(p.z),
        num(r),
        num(pi),
        num(y)
    )
}

/// A number as URDF text: enough digits for 1e-12 m, and no `-0`.
fn num(x: f64) -> String {
    let x = if x.abs() < 1e-15 { 0.0 } else { x };
    format!("{x}")
}

fn xml(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const EFFORT: [f64; 4] = [40.0, 40.0, 20.0, 20.0];

    fn parsed() -> (ArmModel, urdf_rs::Robot) {
        let model = ArmModel::from_defaults();
        let text = urdf(&model, "agree", &EFFORT);
        let robot = urdf_rs::read_from_string(&text).expect("urdf-rs parses the URDF");
        (model, robot)
    }

    /// `hand` in `base_link` by composing the parsed joints (origin, then a rotation of q about
    /// the axis): what robot_state_publisher computes from the same file.
    fn hand_by_urdf(robot: &urdf_rs::Robot, q: &[f64]) -> Vector3<f64> {
        let mut t = Isometry3::identity();
        let mut link = BASE_LINK.to_string();
        let mut k = 0;
        while let Some(j) = robot.joints.iter().find(|j| j.parent.link == link) {
            let (p, r) = (j.origin.xyz, j.origin.rpy);
            t *= Isometry3::from_parts(
                Translation3::new(p[0], p[1], p[2]),
                UnitQuaternion::from_euler_angles(r[0], r[1], r[2]),
            );
            if matches!(j.joint_type, urdf_rs::JointType::Revolute) {
                let a = j.axis.xyz;
                let axis = nalgebra::Unit::new_normalize(Vector3::new(a[0], a[1], a[2]));
                t *= UnitQuaternion::from_axis_angle(&axis, q[k]);
                k += 1;
            }
            link = j.child.link.clone();
        }
        assert_eq!(link, HAND_LINK, "the chain ends at the hand");
        assert_eq!(k, q.len());
        t.translation.vector
    }

    #[test]
    fn names_limits_and_masses_are_the_models() {
        let (model, robot) = parsed();
        let joints: Vec<&str> = robot
            .joints
            .iter()
            .filter(|j| matches!(j.joint_type, urdf_rs::JointType::Revolute))
            .map(|j| j.name.as_str())
            .collect();
        assert_eq!(joints, model.joint_names);
        for (i, name) in model.joint_names.iter().enumerate() {
            let j = robot.joints.iter().find(|j| &j.name == name).unwrap();
            assert_eq!(j.limit.lower, model.limits.min[i]);
            assert_eq!(j.limit.upper, model.limits.max[i]);
            assert_eq!(j.limit.velocity, model.limits.max_velocity[i]);
            assert_eq!(j.limit.effort, EFFORT[i]);
            let link = robot
                .links
                .iter()
                .find(|l| l.name == link_of(name))
                .unwrap();
            let body = &model.dynamics.links()[i];
            assert_eq!(link.inertial.mass.value, body.mass);
            assert_eq!(link.inertial.inertia.ixx, body.inertia[(0, 0)]);
            assert_eq!(link.inertial.inertia.izz, body.inertia[(2, 2)]);
            assert_eq!(&link.inertial.origin.xyz[..], body.com.as_slice());
        }
        let total: f64 = robot.links.iter().map(|l| l.inertial.mass.value).sum();
        let model_total: f64 = model.dynamics.links().iter().map(|l| l.mass).sum();
        assert!((total - model_total).abs() < 1e-12);
    }

    #[test]
    fn at_rest_the_hand_hangs_a_limb_length_below_the_shoulder() {
        let (model, robot) = parsed();
        let hand = hand_by_urdf(&robot, &[0.0; 4]);
        let expected = model.hand_position(&[0.0; 4]);
        assert!((hand - expected).norm() < 1e-12, "{hand} vs {expected}");
        // Golden: straight down, the upper arm and the forearm in line (config/agree_model.yaml).
        assert!(
            (hand - Vector3::new(0.0, 0.0, -model.limb_length())).norm() < 1e-9,
            "{hand}"
        );
    }

    proptest! {
        #[test]
        fn the_hand_is_where_the_kinematics_puts_it(
            q in proptest::collection::vec(-2.0f64..2.0, 4)
        ) {
            let (model, robot) = parsed();
            let d = (hand_by_urdf(&robot, &q) - model.hand_position(&q)).norm();
            prop_assert!(d < 1e-9, "{} m apart at {:?}", d, q);
        }

        #[test]
        fn the_joint_frames_compose_to_the_hand(q in proptest::collection::vec(-2.0f64..2.0, 4)) {
            let model = ArmModel::from_defaults();
            let (joints, hand) = joint_frames(&model);
            let t = joints.iter().zip(&q).fold(Isometry3::identity(), |t, (j, q)| t * j.at(*q));
            let d = ((t * hand.at(0.0)).translation.vector - model.hand_position(&q)).norm();
            prop_assert!(d < 1e-12, "{} m apart at {:?}", d, q);
            prop_assert_eq!(&joints[0].parent, BASE_LINK);
            prop_assert_eq!(&hand.child, HAND_LINK);
        }
    }
}

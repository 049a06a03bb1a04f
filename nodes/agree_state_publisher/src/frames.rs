//! From joint states, targets and plans to TF and markers, as robot_state_publisher computes TF:
//! each moving joint's child link in its parent's frame (the URDF's joint frames, so TF and the
//! URDF cannot disagree), stamped with the joint state's stamp, at most once per period.

use agree_model::urdf::{joint_frames, JointFrame, BASE_LINK};
use agree_model::ArmModel;
use agree_msgs::agree_msgs::msg::ExerciseTarget;
use agree_msgs::builtin_interfaces::msg::{Duration, Time};
use agree_msgs::geometry_msgs::msg::{
    Point, Pose, Quaternion, Transform, TransformStamped, Vector3 as Vector3Msg,
};
use agree_msgs::sensor_msgs::msg::JointState;
use agree_msgs::std_msgs::msg::{ColorRGBA, Header};
use agree_msgs::tf2_msgs::msg::TFMessage;
use agree_msgs::trajectory_msgs::msg::JointTrajectory;
use agree_msgs::visualization_msgs::msg::{Marker, MarkerArray};
use nalgebra::{Isometry3, Vector3};
use std::collections::VecDeque;

/// The markers' namespace and ids (RViz and Foxglove replace a marker by its ns and id).
pub const MARKER_NS: &str = "agree";
pub const TARGET_ID: i32 = 0;
pub const HAND_PATH_ID: i32 = 1;
pub const PLANNED_PATH_ID: i32 = 2;

pub struct Frames {
    model: ArmModel,
    joints: Vec<JointFrame>,
    hand: JointFrame,
    period_ns: i64,
    last_ns: Option<i64>,
    path_ns: i64,
    path: VecDeque<(i64, Vector3<f64>)>,
}

fn transform(parent: &str, child: &str, t: &Isometry3<f64>, stamp: Time) -> TransformStamped {
    let (p, q) = (t.translation.vector, t.rotation);
    TransformStamped {
        header: Header {
            stamp,
            frame_id: parent.to_string(),
        },
        child_frame_id: child.to_string(),
        transform: Transform {
            translation: Vector3Msg {
                x: p.x,
                y: p.y,
                z: p.z,
            },
            rotation: Quaternion {
                x: q.i,
                y: q.j,
                z: q.k,
                w: q.w,
            },
        },
    }
}

fn point(v: &Vector3<f64>) -> Point {
    Point {
        x: v.x,
        y: v.y,
        z: v.z,
    }
}

fn marker(id: i32, kind: i32, stamp: Time, rgba: [f32; 4], scale: f64) -> Marker {
    Marker {
        header: Header {
            stamp,
            frame_id: BASE_LINK.to_string(),
        },
        ns: MARKER_NS.to_string(),
        id,
        r#type: kind,
        action: Marker::ADD,
        pose: Pose {
            orientation: Quaternion {
                w: 1.0,
                ..Default::default()
            },
            ..Default::default()
        },
        scale: Vector3Msg {
            x: scale,
            y: scale,
            z: scale,
        },
        color: ColorRGBA {
            r: rgba[0],
            g: rgba[1],
            b: rgba[2],
            a: rgba[3],
        },
        lifetime: Duration::default(),
        ..Default::default()
    }
}

impl Frames {
    pub fn new(model: ArmModel, publish_frequency: f64, hand_path_s: f64) -> Frames {
        let (joints, hand) = joint_frames(&model);
        Frames {
            model,
            joints,
            hand,
            period_ns: (1e9 / publish_frequency) as i64,
            last_ns: None,
            path_ns: (hand_path_s * 1e9) as i64,
            path: VecDeque::new(),
        }
    }

    /// The fixed hand joint, for `/tf_static`.
    pub fn static_transforms(&self, stamp: Time) -> TFMessage {
        TFMessage {
            transforms: vec![transform(
                &self.hand.parent,
                &self.hand.child,
                &self.hand.origin,
                stamp,
            )],
        }
    }

    /// The joint positions of `js` in the model's order, or why not (a joint missing, or the
    /// names and positions of different lengths, which robot_state_publisher ignores too).
    fn positions(&self, js: &JointState) -> Result<Vec<f64>, String> {
        if js.name.len() != js.position.len() {
            return Err(format!(
                "{} names and {} positions: ignored",
                js.name.len(),
                js.position.len()
            ));
        }
        self.joints
            .iter()
            .map(|j| {
                js.name
                    .iter()
                    .position(|n| *n == j.name)
                    .map(|k| js.position[k])
                    .ok_or_else(|| format!("no {} in the joint states: ignored", j.name))
            })
            .collect()
    }

    /// `/tf` and the markers for a joint state when one is due (a period after the last by the
    /// states' stamps, or the stamps went back: a restarted clock).
    pub fn on_joint_state(
        &mut self,
        js: &JointState,
    ) -> Result<Option<(TFMessage, MarkerArray)>, String> {
        let q = self.positions(js)?;
        let stamp = js.header.stamp.clone();
        let now = stamp.to_nanos();
        let due = match self.last_ns {
            None => true,
            Some(last) => now >= last + self.period_ns || now < last,
        };
        if !due {
            return Ok(None);
        }
        self.last_ns = Some(now);
        // The path keeps the published states only: a 1 kHz path would make every marker, and
        // the session bag, 50 times larger for no visible difference.
        if self.path.back().is_some_and(|(t, _)| *t > now) {
            self.path.clear();
        }
        self.path.push_back((now, self.model.hand_position(&q)));
        while self
            .path
            .front()
            .is_some_and(|(t, _)| *t < now - self.path_ns)
        {
            self.path.pop_front();
        }
        let transforms = self
            .joints
            .iter()
            .zip(&q)
            .map(|(j, q)| transform(&j.parent, &j.child, &j.at(*q), stamp.clone()))
            .collect();
        let mut path = marker(
            HAND_PATH_ID,
            Marker::LINE_STRIP,
            stamp,
            [0.9, 0.6, 0.2, 1.0],
            0.005,
        );
        path.points = self.path.iter().map(|(_, p)| point(p)).collect();
        Ok(Some((
            TFMessage { transforms },
            MarkerArray {
                markers: vec![path],
            },
        )))
    }

    /// A new target: its sphere, and the hand's path starts again.
    pub fn on_target(&mut self, t: &ExerciseTarget) -> MarkerArray {
        self.path.clear();
        let mut m = marker(
            TARGET_ID,
            Marker::SPHERE,
            t.header.stamp.clone(),
            [0.2, 0.8, 0.3, 0.8],
            0.04,
        );
        m.pose.position = t.position.clone();
        m.text = format!("target {} (level {})", t.target_id, t.level);
        MarkerArray { markers: vec![m] }
    }

    /// A planned trajectory: the hand's path through its points, or None when a point lacks a
    /// joint.
    pub fn on_plan(&self, plan: &JointTrajectory) -> Option<MarkerArray> {
        let idx: Option<Vec<usize>> = self
            .joints
            .iter()
            .map(|j| plan.joint_names.iter().position(|n| *n == j.name))
            .collect();
        let idx = idx?;
        let mut m = marker(
            PLANNED_PATH_ID,
            Marker::LINE_STRIP,
            plan.header.stamp.clone(),
            [0.2, 0.4, 0.9, 0.8],
            0.004,
        );
        for p in &plan.points {
            let q: Option<Vec<f64>> = idx.iter().map(|&k| p.positions.get(k).copied()).collect();
            m.points.push(point(&self.model.hand_position(&q?)));
        }
        Some(MarkerArray { markers: vec![m] })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use agree_msgs::trajectory_msgs::msg::JointTrajectoryPoint;
    use nalgebra::{Translation3, UnitQuaternion};

    fn names() -> Vec<String> {
        agree_msgs::JOINT_NAMES
            .iter()
            .map(|s| s.to_string())
            .collect()
    }

    fn state(ns: i64, q: &[f64]) -> JointState {
        JointState {
            header: Header {
                stamp: Time::from_nanos(ns),
                frame_id: String::new(),
            },
            name: names(),
            position: q.to_vec(),
            ..Default::default()
        }
    }

    fn pose(t: &TransformStamped) -> Isometry3<f64> {
        let (p, r) = (&t.transform.translation, &t.transform.rotation);
        Isometry3::from_parts(
            Translation3::new(p.x, p.y, p.z),
            UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(r.w, r.x, r.y, r.z)),
        )
    }

    #[test]
    fn the_tree_from_base_link_puts_the_hand_where_the_kinematics_does() {
        let model = ArmModel::from_defaults();
        let mut f = Frames::new(model.clone(), 20.0, 10.0);
        let q = [-0.4, -0.9, 0.3, 1.1];
        let (tf, _) = f.on_joint_state(&state(1, &q)).unwrap().unwrap();
        let tf_static = f.static_transforms(Time::from_nanos(1));
        // Walk the tree from base_link, as a TF listener would.
        let all: Vec<&TransformStamped> =
            tf.transforms.iter().chain(&tf_static.transforms).collect();
        let mut frame = BASE_LINK.to_string();
        let mut t = Isometry3::identity();
        while let Some(x) = all.iter().find(|x| x.header.frame_id == frame) {
            t *= pose(x);
            frame = x.child_frame_id.clone();
        }
        assert_eq!(frame, "hand");
        let d = (t.translation.vector - model.hand_position(&q)).norm();
        assert!(d < 1e-12, "{d} m");
        assert!(tf
            .transforms
            .iter()
            .all(|x| x.header.stamp == Time::from_nanos(1)));
    }

    #[test]
    fn a_1khz_stream_gives_tf_at_the_publish_frequency_and_a_path() {
        let mut f = Frames::new(ArmModel::from_defaults(), 20.0, 0.5);
        let mut sent = 0;
        let mut last_path = 0;
        for k in 0..1000 {
            let q = [0.0, -0.001 * k as f64, 0.0, 0.5];
            if let Some((_, m)) = f.on_joint_state(&state(k * 1_000_000, &q)).unwrap() {
                sent += 1;
                last_path = m.markers[0].points.len();
            }
        }
        assert_eq!(sent, 20);
        // The published states of the last 0.5 s, at the last publication (0.45 .. 0.95 s).
        assert_eq!(last_path, 11);
        // The stamps went back (a restarted simulation): published at once, path restarted.
        let (_, m) = f.on_joint_state(&state(0, &[0.0; 4])).unwrap().unwrap();
        assert_eq!(m.markers[0].points.len(), 1);
    }

    #[test]
    fn incomplete_states_are_ignored_with_the_reason() {
        let mut f = Frames::new(ArmModel::from_defaults(), 20.0, 1.0);
        let mut js = state(0, &[0.0; 4]);
        js.name[2] = "wrist".into();
        assert_eq!(
            f.on_joint_state(&js).unwrap_err(),
            "no shoulder_rotation in the joint states: ignored"
        );
        js.position.pop();
        assert!(f
            .on_joint_state(&js)
            .unwrap_err()
            .contains("4 names and 3 positions"));
    }

    #[test]
    fn a_target_is_a_sphere_and_a_plan_the_hands_path_through_it() {
        let model = ArmModel::from_defaults();
        let mut f = Frames::new(model.clone(), 20.0, 1.0);
        f.on_joint_state(&state(0, &[0.0; 4])).unwrap();
        let t = ExerciseTarget {
            target_id: 3,
            level: 1,
            position: Point {
                x: 0.1,
                y: 0.2,
                z: -0.3,
            },
            ..Default::default()
        };
        let m = &f.on_target(&t).markers[0];
        assert_eq!(
            (m.r#type, m.id, m.ns.as_str()),
            (Marker::SPHERE, TARGET_ID, MARKER_NS)
        );
        assert_eq!((m.pose.position.x, m.pose.orientation.w), (0.1, 1.0));
        assert!(f.path.is_empty());
        let plan = JointTrajectory {
            joint_names: names(),
            points: (0..3)
                .map(|k| JointTrajectoryPoint {
                    positions: vec![0.0, -0.3 * k as f64, 0.0, 0.6],
                    ..Default::default()
                })
                .collect(),
            ..Default::default()
        };
        let m = &f.on_plan(&plan).unwrap().markers[0];
        assert_eq!(m.points.len(), 3);
        let h = model.hand_position(&[0.0, -0.6, 0.0, 0.6]);
        assert!((m.points[2].x - h.x).abs() < 1e-12 && (m.points[2].z - h.z).abs() < 1e-12);
    }
}

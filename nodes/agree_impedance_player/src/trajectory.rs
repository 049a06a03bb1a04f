//! A joint trajectory as the player takes it: named joints, times from the start, positions, and
//! velocities when the source gives them. From a JointTrajectory message or from the learner's
//! `trajectory.csv` layout (`t_s`, then `<joint>_rad` columns).

use agree_model::spline::Spline;
use agree_msgs::trajectory_msgs::msg::JointTrajectory;
use thiserror::Error;

#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    pub joint_names: Vec<String>,
    /// s from the start, one per point.
    pub t: Vec<f64>,
    /// rad, `q[k][joint]`.
    pub q: Vec<Vec<f64>>,
    /// rad/s, `qd[k][joint]`, when the source gives velocities for every point.
    pub qd: Option<Vec<Vec<f64>>>,
}

#[derive(Debug, Error, PartialEq)]
pub enum TrajectoryError {
    #[error("{origin}: {message}")]
    Format { origin: String, message: String },
}

impl Trajectory {
    pub fn len(&self) -> usize {
        self.t.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    pub fn duration(&self) -> f64 {
        self.t.last().copied().unwrap_or(0.0) - self.t.first().copied().unwrap_or(0.0)
    }

    /// This trajectory from the arm's posture `q` (named `names`, the device's order) at 0 s, as
    /// joint_trajectory_controller plays a trajectory whose first point is later than 0 s: the
    /// arm moves from where it is to the first point in that point's time. The posture is put in
    /// this trajectory's joint order, at rest; `None` when `names` lacks one of its joints (the
    /// validation then names the joint).
    pub fn from_posture(&self, names: &[String], q: &[f64]) -> Option<Trajectory> {
        let start: Option<Vec<f64>> = self
            .joint_names
            .iter()
            .map(|j| {
                names
                    .iter()
                    .position(|n| n == j)
                    .and_then(|k| q.get(k).copied())
            })
            .collect();
        let mut t = self.clone();
        t.t.insert(0, 0.0);
        t.q.insert(0, start?);
        let rest = vec![0.0; self.joint_names.len()];
        match &mut t.qd {
            Some(qd) => qd.insert(0, rest),
            // A lone point is where the goal ends, at rest (joint_trajectory_controller refuses
            // a last point in motion): from rest to rest, not through it and beyond.
            None if self.t.len() == 1 => t.qd = Some(vec![rest.clone(), rest]),
            None => {}
        }
        Some(t)
    }

    /// The spline that is validated and played through these points (times must increase).
    pub fn spline(&self) -> Spline {
        Spline::from_points(&self.t, &self.q, self.qd.as_deref())
    }

    /// From a message; velocities are kept when every point has one per joint. Ragged points
    /// are an error naming the first one (a silent truncation could move a joint elsewhere).
    pub fn from_msg(msg: &JointTrajectory, origin: &str) -> Result<Trajectory, TrajectoryError> {
        let n = msg.joint_names.len();
        let err = |message: String| TrajectoryError::Format {
            origin: origin.to_string(),
            message,
        };
        let mut t = Vec::with_capacity(msg.points.len());
        let mut q = Vec::with_capacity(msg.points.len());
        let mut qd = Vec::with_capacity(msg.points.len());
        let mut all_velocities = true;
        for (k, p) in msg.points.iter().enumerate() {
            if p.positions.len() != n {
                return Err(err(format!(
                    "point {k}: {} positions for {n} joints",
                    p.positions.len()
                )));
            }
            match p.velocities.len() {
                0 => all_velocities = false,
                m if m == n => {}
                m => return Err(err(format!("point {k}: {m} velocities for {n} joints"))),
            }
            t.push(p.time_from_start.to_secs_f64());
            q.push(p.positions.clone());
            qd.push(p.velocities.clone());
        }
        Ok(Trajectory {
            joint_names: msg.joint_names.clone(),
            t,
            q,
            qd: all_velocities.then_some(qd),
        })
    }

    /// From CSV text with a `t_s` column and one `<joint>_rad` (or `<joint>_deg`) column per
    /// joint; other columns (hand position, rewards) are ignored.
    pub fn from_csv(text: &str, origin: &str) -> Result<Trajectory, TrajectoryError> {
        let err = |message: String| TrajectoryError::Format {
            origin: origin.to_string(),
            message,
        };
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty());
        let (_, header) = lines.next().ok_or_else(|| err("empty file".into()))?;
        let cols: Vec<&str> = header.split(',').map(str::trim).collect();
        let t_col = cols
            .iter()
            .position(|c| *c == "t_s")
            .ok_or_else(|| err("no t_s column".into()))?;
        let mut joints = Vec::new();
        for (i, c) in cols.iter().enumerate() {
            // Per-joint columns only: r_a_<joint> and the hand columns are not positions.
            if c.starts_with("r_") || c.starts_with("hand_") {
                continue;
            }
            if let Some(name) = c.strip_suffix("_rad") {
                joints.push((i, name.to_string(), 1.0));
            } else if let Some(name) = c.strip_suffix("_deg") {
                joints.push((i, name.to_string(), std::f64::consts::PI / 180.0));
            }
        }
        if joints.is_empty() {
            return Err(err("no <joint>_rad or <joint>_deg column".into()));
        }
        let mut tr = Trajectory {
            joint_names: joints.iter().map(|j| j.1.clone()).collect(),
            t: Vec::new(),
            q: Vec::new(),
            qd: None,
        };
        for (line_no, line) in lines {
            let cells: Vec<&str> = line.split(',').map(str::trim).collect();
            let get = |i: usize, name: &str| -> Result<f64, TrajectoryError> {
                let cell = cells
                    .get(i)
                    .ok_or_else(|| err(format!("line {}: no {name} value", line_no + 1)))?;
                cell.parse::<f64>().map_err(|_| {
                    err(format!(
                        "line {}: column {name}: `{cell}` is not a number",
                        line_no + 1
                    ))
                })
            };
            tr.t.push(get(t_col, "t_s")?);
            let mut q = Vec::with_capacity(joints.len());
            for (i, name, scale) in &joints {
                q.push(get(*i, name)? * scale);
            }
            tr.q.push(q);
        }
        Ok(tr)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use agree_msgs::builtin_interfaces::msg::Duration;
    use agree_msgs::trajectory_msgs::msg::JointTrajectoryPoint;

    #[test]
    fn reads_the_learner_and_the_scheduler_csv_layouts() {
        let learner = "t_s,a_rad,b_rad\n0.0,0.1,0.2\n0.5,0.3,0.4\n";
        let t = Trajectory::from_csv(learner, "l.csv").unwrap();
        assert_eq!(t.joint_names, ["a", "b"]);
        assert_eq!(t.q[1], vec![0.3, 0.4]);
        assert_eq!(t.duration(), 0.5);
        let scheduler = "t_s,a_rad,hand_x_m,hand_speed_mps,r_a_a,r_s\n0,0.1,0.5,0,1,0\n";
        let t = Trajectory::from_csv(scheduler, "s.csv").unwrap();
        assert_eq!(t.joint_names, ["a"]);
        let e = Trajectory::from_csv("t_s,a_rad\n0,x\n", "bad.csv").unwrap_err();
        assert_eq!(
            e.to_string(),
            "bad.csv: line 2: column a: `x` is not a number"
        );
    }

    #[test]
    fn a_ragged_message_names_its_first_bad_point() {
        let point = |n: usize, v: usize| JointTrajectoryPoint {
            positions: vec![0.0; n],
            velocities: vec![0.0; v],
            time_from_start: Duration::from_secs_f64(0.1),
            ..Default::default()
        };
        let mut msg = JointTrajectory {
            joint_names: vec!["a".into(), "b".into()],
            points: vec![point(2, 2), point(2, 2)],
            ..Default::default()
        };
        assert!(Trajectory::from_msg(&msg, "m").unwrap().qd.is_some());
        msg.points[1] = point(1, 0);
        let e = Trajectory::from_msg(&msg, "m").unwrap_err();
        assert_eq!(e.to_string(), "m: point 1: 1 positions for 2 joints");
        msg.points[1] = point(2, 0);
        assert!(Trajectory::from_msg(&msg, "m").unwrap().qd.is_none());
    }
}

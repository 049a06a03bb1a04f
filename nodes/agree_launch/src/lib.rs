//! `agree_launch`: the YAML launch format of `ros2 launch` ([`launch_file`], pure) and the process
//! supervisor that runs it ([`supervisor`]).

pub mod launch_file;
pub mod supervisor;

/// The launch file `agree_launch` runs when given none: the suite's main job.
pub const DEFAULT_LAUNCH: &str =
    include_str!("../../../launch_scripts/joint_state_demo.launch.yaml");
pub const DEFAULT_LAUNCH_NAME: &str = "launch_scripts/joint_state_demo.launch.yaml";

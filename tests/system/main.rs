//! Every system test of the suite in one test binary (as ripgrep's `tests/tests.rs`): the nodes
//! as processes over DDS, one module per former test file. Linked as 18 separate binaries, each
//! carrying every dependency, the system tests spent minutes in the linker alone.
//!
//! The tests are threads of this one process and run side by side, so each takes a DDS domain
//! of its own from `agree_system_tests::domain()`, never a number of its own choosing. Tests that
//! must not run beside each other take turns on a lock of their module.
//!
//! One module: `cargo test --test system <module>::` (e.g. `cargo test --test system session::`),
//! through `scripts/netns-run` as `scripts/test` does.

mod ament;
mod assessment;
mod bag_readers;
mod bags_in_repo;
mod cohort;
mod cyclone_interop;
mod diagnostics;
mod exo_sim_device;
// A secured Fast DDS peer: built only with `--features security`.
#[cfg(feature = "security")]
mod fastdds_security;
mod faults;
mod joint_states_1khz;
mod launch;
mod learner;
mod lifecycle;
mod loopback_locators;
mod node_command_line;
mod player;
mod rclpy_action;
mod recorder;
mod rosout;
mod rpc_formats;
mod scheduler;
// DDS-Security (SROS2): built only with `--features security` (scripts/test).
#[cfg(feature = "security")]
mod security;
mod session;
mod sim_time;
mod two_hosts;
mod type_hashes;
mod view;

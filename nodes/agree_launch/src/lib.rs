//! `agree_launch`: the YAML launch format of `ros2 launch` ([`launch_file`], pure) and the process
//! supervisor that runs it ([`supervisor`]).

use std::path::{Path, PathBuf};

pub mod ament;
pub mod bringup;
pub mod launch_file;
#[cfg(feature = "dds")]
pub mod manager;
pub mod stacks;
pub mod supervisor;

/// The launch file `agree_launch` runs when given none: the suite's main command.
pub const DEFAULT_LAUNCH_NAME: &str = "launch_scripts/therapy_session.launch.yaml";

/// Where an installed prefix keeps the default launch file: `share/<this package>/<this>`.
pub const DEFAULT_LAUNCH_PACKAGE: (&str, &str) =
    ("agree_session", "launch/therapy_session.launch.yaml");

/// Where the default launch file is: under the working directory, else in the source tree the
/// executable was built in (`<root>/target/<profile>/agree_launch`), else in the share directory
/// of `agree_session` on AMENT_PREFIX_PATH (an installed prefix). Its parameter files are found
/// next to it through `$(dirname)`, so it is read from disk, not built in.
pub fn default_launch(
    cwd: &Path,
    exe_dir: Option<&Path>,
    index: &ament::AmentIndex,
) -> Result<PathBuf, String> {
    let mut tried = vec![cwd.join(DEFAULT_LAUNCH_NAME)];
    if let Some(d) = exe_dir {
        tried.extend(
            d.ancestors()
                .skip(1)
                .take(2)
                .map(|a| a.join(DEFAULT_LAUNCH_NAME)),
        );
    }
    let (pkg, file) = DEFAULT_LAUNCH_PACKAGE;
    if let Ok(share) = index.share(pkg) {
        tried.push(share.join(file));
    }
    tried.iter().find(|p| p.is_file()).cloned().ok_or_else(|| {
        format!(
            "no launch file given and {DEFAULT_LAUNCH_NAME} not found (looked at {}); \
             run from the suite's directory or name a launch file",
            tried
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_launch_is_found_from_the_build_directory() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let exe_dir = root.join("target/release");
        let none = ament::AmentIndex::default();
        let found = default_launch(Path::new("/nonexistent"), Some(&exe_dir), &none).unwrap();
        assert!(found.ends_with(DEFAULT_LAUNCH_NAME));
        let e = default_launch(Path::new("/nonexistent"), None, &none).unwrap_err();
        assert!(
            e.contains("/nonexistent/launch_scripts/therapy_session.launch.yaml"),
            "{e}"
        );
    }
}

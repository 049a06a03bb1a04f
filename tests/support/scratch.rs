//! Scratch directories for the system tests: gone when the test passes, kept (and named on
//! stderr) when it fails, so a run leaves nothing behind in the temporary directory but what a
//! failure asks to be read.

use std::ops::Deref;
use std::path::{Path, PathBuf};

/// `path` inside a fresh temporary directory of its own (not created: several nodes refuse an
/// output directory that exists, and a test creates it when it needs one).
pub struct Scratch {
    dir: Option<tempfile::TempDir>,
    path: PathBuf,
}

/// A scratch path named `name` (a file or a directory, as the test uses it).
pub fn scratch(name: &str) -> Scratch {
    let dir = tempfile::Builder::new()
        .prefix("agree_test_")
        .tempdir()
        .expect("a temporary directory");
    let path = dir.path().join(name);
    Scratch {
        dir: Some(dir),
        path,
    }
}

/// A scratch directory named `name`, created.
pub fn scratch_dir(name: &str) -> Scratch {
    let s = scratch(name);
    std::fs::create_dir_all(&s.path).expect("a scratch directory");
    s
}

impl Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.path
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        &self.path
    }
}

/// As a command's argument (`Command::arg`).
impl AsRef<std::ffi::OsStr> for Scratch {
    fn as_ref(&self) -> &std::ffi::OsStr {
        self.path.as_os_str()
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if std::thread::panicking() {
            if let Some(dir) = self.dir.take() {
                eprintln!("kept for the failure: {}", dir.keep().display());
            }
        }
    }
}

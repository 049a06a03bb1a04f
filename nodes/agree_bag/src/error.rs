//! Errors of the bag library: each names the file and what is wrong with it.

#[derive(Debug, thiserror::Error)]
pub enum BagError {
    #[error("{path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{file}: not a readable MCAP file: {message}")]
    Mcap { file: String, message: String },
    #[error("{file}: MCAP profile is `{profile}`, not `ros2`: not a rosbag2 bag")]
    NotRos2 { file: String, profile: String },
    #[error(
        "{file}: no summary section (the recorder was killed?): run `agree_bag recover` on the bag"
    )]
    NoSummary { file: String },
    #[error("{file}: {message}")]
    Metadata { file: String, message: String },
    #[error("bag {bag}: {message}")]
    Invalid { bag: String, message: String },
    #[error("writing the bag failed: {0}")]
    Write(String),
}

pub fn io(path: &std::path::Path, source: std::io::Error) -> BagError {
    BagError::Io {
        path: path.display().to_string(),
        source,
    }
}

pub fn mcap_err(file: &std::path::Path, e: mcap::McapError) -> BagError {
    BagError::Mcap {
        file: file.display().to_string(),
        message: e.to_string(),
    }
}

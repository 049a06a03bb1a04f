//! rosbag2 MCAP bags: [`writer`] (as `ros2 bag record -s mcap` writes them), [`reader`] (ours and
//! other tools'), [`recover`] (bags of a killed recorder), and the conversions the `agree_bag`
//! tool offers ([`convert`]).

pub mod convert;
pub mod error;
pub mod metadata;
pub mod qos;
pub mod reader;
pub mod recover;
pub mod writer;

pub use error::BagError;
pub use metadata::{BagInfo, FileInfo, TopicInfo};
pub use qos::BagVersion;
pub use reader::{BagMessage, BagReader, Filter};
pub use writer::{BagWriter, TopicId, WriterOptions};

//! The suite's topic contract (agree_msgs, a crate without DDS: the bag tool and the cores read it
//! too), re-exported where the nodes have always found it.

pub use agree_msgs::topics::*;

//! The node's log lines as `/rosout` records (rcl_interfaces/msg/Log), as rcl sends them: each
//! line the console shows (the node's log level), stamped with the system time, its level in
//! rcutils' numbers, the logger's name, the source file, module and line. No DDS here: the
//! node adapter takes the records (`take_records`) and publishes them.
//!
//! Only the suite's own lines (targets `agree_*`) go to `/rosout`, as rclcpp sends only its
//! loggers' lines: RustDDS's and ros2-client's stay on the console, and a DDS warning raised
//! while a record is published cannot feed itself back.

use agree_msgs::builtin_interfaces::msg::Time;
use agree_msgs::rcl_interfaces::msg::Log;
use std::fmt::Write as _;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender, TrySendError};
use std::sync::OnceLock;
use tracing::field::{Field, Visit};
use tracing::{Event, Subscriber};
use tracing_subscriber::layer::Context;
use tracing_subscriber::Layer;

/// Records waiting for the publisher: seconds of a node's busiest logging. A line that finds
/// the queue full is dropped (and counted) rather than blocking the thread that logged, which
/// may be a 1 kHz loop.
const QUEUED: usize = 1000;

struct Sink {
    tx: SyncSender<Log>,
    /// The node's logger name (`logger_name`), the `name` of every record.
    logger: String,
    dropped: AtomicU64,
}

static SINK: OnceLock<Sink> = OnceLock::new();

/// The records of this process's log lines from now on, once: the first call starts the tap,
/// later calls get `None`. `logger` is the node's logger name (`logger_name`).
pub fn take_records(logger: &str) -> Option<Receiver<Log>> {
    let (tx, rx) = sync_channel(QUEUED);
    SINK.set(Sink {
        tx,
        logger: logger.to_string(),
        dropped: AtomicU64::new(0),
    })
    .ok()?;
    Some(rx)
}

/// How many lines found the queue full so far (on the console only, not on `/rosout`): the
/// publisher reports a rise, so that no line is lost unsaid.
pub fn dropped() -> u64 {
    SINK.get().map_or(0, |s| s.dropped.load(Ordering::Relaxed))
}

/// rcl's logger name of a node: its namespace and name joined with dots, without the leading
/// slash (`/left` + `exo` is `left.exo`; the root namespace's `exo` is `exo`).
pub fn logger_name(namespace: &str, name: &str) -> String {
    let ns = namespace.trim_matches('/').replace('/', ".");
    if ns.is_empty() {
        name.to_string()
    } else {
        format!("{ns}.{name}")
    }
}

/// rcutils' severity of a tracing level (rcl_interfaces/msg/Log's constants).
pub fn level_of(level: &tracing::Level) -> u8 {
    match *level {
        tracing::Level::ERROR => Log::ERROR,
        tracing::Level::WARN => Log::WARN,
        tracing::Level::INFO => Log::INFO,
        tracing::Level::DEBUG | tracing::Level::TRACE => Log::DEBUG,
    }
}

/// The record of one event, as the console writes its text: the message, then `key=value` for
/// each other field.
pub fn record_of(event: &Event<'_>, logger: &str, stamp: Time) -> Log {
    let meta = event.metadata();
    let mut text = Text::default();
    event.record(&mut text);
    Log {
        stamp,
        level: level_of(meta.level()),
        name: logger.to_string(),
        msg: text.line(),
        file: meta.file().unwrap_or_default().to_string(),
        function: meta.module_path().unwrap_or_default().to_string(),
        line: meta.line().unwrap_or_default(),
    }
}

/// The message, then ` key=value` for each other field, whatever their order in the event.
#[derive(Default)]
struct Text {
    message: String,
    fields: String,
}

impl Text {
    fn line(self) -> String {
        if self.message.is_empty() {
            self.fields.trim_start().to_string()
        } else {
            self.message + &self.fields
        }
    }
}

impl Visit for Text {
    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        let _ = if field.name() == "message" {
            write!(self.message, "{value:?}")
        } else {
            write!(self.fields, " {}={value:?}", field.name())
        };
    }

    fn record_str(&mut self, field: &Field, value: &str) {
        if field.name() == "message" {
            self.message.push_str(value);
        } else {
            self.record_debug(field, &value);
        }
    }
}

/// The tracing layer that feeds the records, installed by `crate::log::init` behind the
/// node's level filter; it does nothing until `take_records` is called.
pub(crate) struct Tap;

impl<S: Subscriber> Layer<S> for Tap {
    fn on_event(&self, event: &Event<'_>, _: Context<'_, S>) {
        let Some(sink) = SINK.get() else {
            return;
        };
        if !event.metadata().target().starts_with("agree") {
            return;
        }
        let record = record_of(event, &sink.logger, Time::now_system());
        if let Err(TrySendError::Full(_)) = sink.tx.try_send(record) {
            sink.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::{Arc, Mutex};
    use tracing_subscriber::prelude::*;

    #[test]
    fn logger_names_are_rcls() {
        assert_eq!(logger_name("/", "agree_exo_sim"), "agree_exo_sim");
        assert_eq!(logger_name("/left", "exo"), "left.exo");
        assert_eq!(logger_name("/clinic/a/", "player"), "clinic.a.player");
    }

    #[test]
    fn levels_are_rcutils_numbers() {
        assert_eq!(level_of(&tracing::Level::ERROR), 40);
        assert_eq!(level_of(&tracing::Level::WARN), 30);
        assert_eq!(level_of(&tracing::Level::INFO), 20);
        assert_eq!(level_of(&tracing::Level::DEBUG), 10);
        assert_eq!(level_of(&tracing::Level::TRACE), 10);
    }

    /// A layer that keeps the records of what it sees (the process-wide tap is for main).
    struct Keep(Arc<Mutex<Vec<Log>>>);

    impl<S: Subscriber> Layer<S> for Keep {
        fn on_event(&self, event: &Event<'_>, _: Context<'_, S>) {
            let t = Time { sec: 7, nanosec: 9 };
            self.0.lock().unwrap().push(record_of(event, "left.exo", t));
        }
    }

    #[test]
    fn a_record_holds_the_line_as_the_console_writes_it() {
        let kept = Arc::new(Mutex::new(Vec::new()));
        let subscriber = tracing_subscriber::registry().with(Keep(kept.clone()));
        tracing::subscriber::with_default(subscriber, || {
            tracing::warn!(joint = 2, "limit near: {} deg", 117.5);
        });
        let kept = kept.lock().unwrap();
        let r = &kept[0];
        assert_eq!(r.msg, "limit near: 117.5 deg joint=2");
        assert_eq!((r.level, r.name.as_str()), (Log::WARN, "left.exo"));
        assert_eq!((r.stamp.sec, r.stamp.nanosec), (7, 9));
        assert!(r.file.ends_with("rosout.rs"), "{}", r.file);
        assert_eq!(r.function, "agree_runtime::rosout::tests");
        assert!(r.line > 0);
    }
}

//! `tracing` output in the ROS 2 console layout: `[LEVEL] [seconds] [node_name]: message`.

use std::fmt;
use std::sync::OnceLock;
use tracing::{Event, Subscriber};
use tracing_subscriber::filter::Targets;
use tracing_subscriber::fmt::format::Writer;
use tracing_subscriber::fmt::{FmtContext, FormatEvent, FormatFields};
use tracing_subscriber::prelude::*;
use tracing_subscriber::registry::LookupSpan;

static NODE_NAME: OnceLock<String> = OnceLock::new();

struct RosFormat;

impl<S, N> FormatEvent<S, N> for RosFormat
where
    S: Subscriber + for<'a> LookupSpan<'a>,
    N: for<'a> FormatFields<'a> + 'static,
{
    fn format_event(
        &self,
        ctx: &FmtContext<'_, S, N>,
        mut writer: Writer<'_>,
        event: &Event<'_>,
    ) -> fmt::Result {
        let t = agree_msgs::builtin_interfaces::msg::Time::now_system();
        let node = NODE_NAME.get().map(String::as_str).unwrap_or("agree");
        let level = match *event.metadata().level() {
            tracing::Level::ERROR => "ERROR",
            tracing::Level::WARN => "WARN",
            tracing::Level::INFO => "INFO",
            tracing::Level::DEBUG => "DEBUG",
            tracing::Level::TRACE => "TRACE",
        };
        write!(writer, "[{level}] [{}.{:09}] [{node}]: ", t.sec, t.nanosec)?;
        ctx.field_format().format_fields(writer.by_ref(), event)?;
        writeln!(writer)
    }
}

/// The filter of `base` (a level): DDS library chatter stays at `warn` unless asked for;
/// RustDDS's endpoint-removal errors at shutdown (a known harmless race when a remote writer
/// leaves) are hidden.
///
/// `Targets`, not `EnvFilter`: the same `target=level` directives without a regex engine, whose
/// features the tests' dependencies change, so that every node was compiled twice in CI.
fn filter_for(base: &str) -> Targets {
    format!(
        "{base},rustdds=warn,ros2_client=warn,ros2_client::distributions=error,rustdds::dds::pubsub=off,rustdds::network::udp_sender=error"
    )
    .parse()
    .unwrap_or_else(|_| Targets::new().with_default(tracing::Level::INFO))
}

type Reload = tracing_subscriber::reload::Handle<Targets, tracing_subscriber::Registry>;
static FILTER: OnceLock<Reload> = OnceLock::new();

/// rcl's log level names (any case) as tracing's; `fatal` is tracing's `error`.
pub fn parse_level(name: &str) -> Option<&'static str> {
    match name.to_ascii_lowercase().as_str() {
        "debug" => Some("debug"),
        "info" => Some("info"),
        "warn" => Some("warn"),
        "error" | "fatal" => Some("error"),
        _ => None,
    }
}

/// Change the level at run time (the `log_level` parameter).
pub fn set_level(name: &str) -> Result<(), String> {
    let level = parse_level(name)
        .ok_or_else(|| format!("log level {name:?}: expected debug, info, warn, error or fatal"))?;
    match FILTER.get() {
        Some(h) => h.reload(filter_for(level)).map_err(|e| e.to_string()),
        None => Ok(()),
    }
}

/// Keeps the log writer thread; dropping it (at the end of `main`) writes what is still queued.
#[must_use = "the log lines still queued are lost unless the guard lives until the end of main"]
pub struct LogGuard {
    _writer: Option<tracing_appender::non_blocking::WorkerGuard>,
}

/// Install the logger once per process. `level` comes from `--log-level`; `RUST_LOG`, when set to
/// `target=level` directives (`info,rustdds=debug`), replaces it.
///
/// Lines are written to stderr by a thread of their own: a 1 kHz loop that logs must not wait
/// for a pipe. When the reader of stderr (a launcher, a test) fell behind a burst of DDS
/// errors, the simulator's control loop stalled 127 ms in a log call and the player faulted
/// with no joint states for 100 ms. The queue does not drop lines (it holds 128 000 of them
/// before a logging thread would wait).
pub fn init(node_name: &str, level: Option<&str>) -> LogGuard {
    let _ = NODE_NAME.set(node_name.to_string());
    let base = level.unwrap_or("info");
    let filter = std::env::var("RUST_LOG")
        .ok()
        .and_then(|directives| directives.parse::<Targets>().ok())
        .unwrap_or_else(|| filter_for(base));
    let (filter, handle) = tracing_subscriber::reload::Layer::new(filter);
    let (writer, guard) = tracing_appender::non_blocking::NonBlockingBuilder::default()
        .lossy(false)
        // The default 128k-line channel is allocated and touched up front: 4 ms of a short
        // command's start. 4096 lines is seconds of a node's busiest logging before a
        // writer blocks.
        .buffered_lines_limit(4096)
        .thread_name("log writer")
        .finish(std::io::stderr());
    let layer = tracing_subscriber::fmt::layer()
        .with_writer(writer)
        .event_format(RosFormat)
        // A failed write would be reported with eprintln!, which panics when stderr is closed
        // (a killed launcher): the thread that logged dies, e.g. the SIGTERM handler before it
        // requests shutdown. A lost log line is better than a node that cannot stop.
        .log_internal_errors(false);
    if tracing_subscriber::registry()
        .with(filter)
        .with(layer)
        .with(crate::rosout::Tap)
        .try_init()
        .is_ok()
    {
        let _ = FILTER.set(handle);
        LogGuard {
            _writer: Some(guard),
        }
    } else {
        LogGuard { _writer: None }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tracing::Level;

    #[test]
    fn the_filter_keeps_dds_chatter_down_and_the_nodes_at_their_level() {
        let f = filter_for("debug");
        assert!(f.would_enable("agree_impedance_player::node", &Level::DEBUG));
        assert!(!f.would_enable("rustdds::rtps::writer", &Level::INFO));
        assert!(f.would_enable("rustdds::rtps::writer", &Level::WARN));
        assert!(!f.would_enable("rustdds::dds::pubsub", &Level::ERROR));
        assert!(!f.would_enable("ros2_client::distributions", &Level::WARN));
        assert!(f.would_enable("ros2_client::distributions", &Level::ERROR));
        let quiet = filter_for("error");
        assert!(!quiet.would_enable("agree_session", &Level::WARN));
    }
}

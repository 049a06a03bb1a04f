//! `tracing` output in the ROS 2 console layout: `[LEVEL] [seconds] [node_name]: message`.

use std::fmt;
use std::sync::OnceLock;
use tracing::{Event, Subscriber};
use tracing_subscriber::fmt::format::Writer;
use tracing_subscriber::fmt::{FmtContext, FormatEvent, FormatFields};
use tracing_subscriber::prelude::*;
use tracing_subscriber::registry::LookupSpan;
use tracing_subscriber::EnvFilter;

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

/// Install the logger once per process. `level` comes from `--log-level`; `RUST_LOG` refines it.
/// DDS library chatter is kept at `warn` unless asked for; RustDDS's endpoint-removal errors at
/// shutdown (a known harmless race when a remote writer leaves) are hidden.
pub fn init(node_name: &str, level: Option<&str>) {
    let _ = NODE_NAME.set(node_name.to_string());
    let base = level.unwrap_or("info");
    let filter = EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| EnvFilter::new(format!(
            "{base},rustdds=warn,ros2_client=warn,ros2_client::distributions=error,rustdds::dds::pubsub=off,rustdds::network::udp_sender=error"
        )));
    let layer = tracing_subscriber::fmt::layer()
        .with_writer(std::io::stderr)
        .event_format(RosFormat)
        // A failed write would be reported with eprintln!, which panics when stderr is closed
        // (a killed launcher): the thread that logged dies, e.g. the SIGTERM handler before it
        // requests shutdown. A lost log line is better than a node that cannot stop.
        .log_internal_errors(false);
    let _ = tracing_subscriber::registry()
        .with(filter)
        .with(layer)
        .try_init();
}

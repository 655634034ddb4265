//! Logging to stderr and `/rosout` at once, and a rate limiter for messages that could repeat
//! every control tick (DESIGN.md: "log an error (rate-limited)").

use std::{
    collections::HashMap,
    sync::Arc,
    time::{Duration, Instant, SystemTime, UNIX_EPOCH},
};

use ros2_client::{builtin_interfaces::Time, ros2::LogLevel, rosout::RosoutRaw, NodeLoggingHandle};

/// Parses a `--log-level` value (`debug`, `info`, `warn`, `error`, `fatal`; `unset` is `info`).
pub fn parse_level(s: &str) -> Option<LogLevel> {
    match s.to_ascii_lowercase().as_str() {
        "debug" => Some(LogLevel::Debug),
        "info" | "unset" => Some(LogLevel::Info),
        "warn" | "warning" => Some(LogLevel::Warn),
        "error" => Some(LogLevel::Error),
        "fatal" => Some(LogLevel::Fatal),
        _ => None,
    }
}

fn level_name(l: LogLevel) -> &'static str {
    match l {
        LogLevel::Debug => "DEBUG",
        LogLevel::Info => "INFO",
        LogLevel::Warn => "WARN",
        LogLevel::Error => "ERROR",
        LogLevel::Fatal => "FATAL",
    }
}

/// A node's logger: each message at or above the minimum level goes to stderr in rclcpp's
/// format (`[INFO] [1700000000.123456789] [node]: text`) and to `/rosout` (when the node
/// has rosout enabled). Cheap to clone and `Send`, so loop threads can have their own.
#[derive(Clone)]
pub struct RosLogger {
    handle: Option<Arc<NodeLoggingHandle>>,
    name: String,
    min_level: LogLevel,
    to_stderr: bool,
}

impl std::fmt::Debug for RosLogger {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RosLogger")
            .field("name", &self.name)
            .field("min_level", &self.min_level)
            .field("rosout", &self.handle.is_some())
            .field("to_stderr", &self.to_stderr)
            .finish()
    }
}

impl RosLogger {
    /// A logger writing to `handle` (from `Node::logging_handle`) and, if `to_stderr`, stderr.
    pub fn new(
        handle: NodeLoggingHandle,
        name: &str,
        min_level: LogLevel,
        to_stderr: bool,
    ) -> RosLogger {
        RosLogger {
            handle: Some(Arc::new(handle)),
            name: name.to_string(),
            min_level,
            to_stderr,
        }
    }

    /// A logger to stderr only (before a node exists, or for tools).
    pub fn stderr_only(name: &str, min_level: LogLevel) -> RosLogger {
        RosLogger {
            handle: None,
            name: name.to_string(),
            min_level,
            to_stderr: true,
        }
    }

    /// Would a message at `level` be written?
    pub fn enabled(&self, level: LogLevel) -> bool {
        // Compare the ROS severities (10 debug ... 50 fatal), not the declaration order.
        level as u8 >= self.min_level as u8
    }

    /// Logs `msg` at `level`; `file` and `line` go into the `/rosout` record (use the
    /// [`ros_log!`](crate::ros_log) macros to fill them in).
    pub fn log_at(&self, level: LogLevel, msg: &str, file: &str, line: u32) {
        if !self.enabled(level) {
            return;
        }
        if self.to_stderr {
            let now = SystemTime::now()
                .duration_since(UNIX_EPOCH)
                .unwrap_or_default();
            eprintln!(
                "[{}] [{}.{:09}] [{}]: {}",
                level_name(level),
                now.as_secs(),
                now.subsec_nanos(),
                self.name,
                msg
            );
        }
        if let Some(h) = &self.handle {
            h.rosout_raw(Time::now(), level, &self.name, msg, file, "", line);
        }
    }

    /// Logs `msg` at `level`, without a source location.
    pub fn log(&self, level: LogLevel, msg: &str) {
        self.log_at(level, msg, "", 0);
    }

    /// `log(Debug, msg)`
    pub fn debug(&self, msg: &str) {
        self.log(LogLevel::Debug, msg);
    }
    /// `log(Info, msg)`
    pub fn info(&self, msg: &str) {
        self.log(LogLevel::Info, msg);
    }
    /// `log(Warn, msg)`
    pub fn warn(&self, msg: &str) {
        self.log(LogLevel::Warn, msg);
    }
    /// `log(Error, msg)`
    pub fn error(&self, msg: &str) {
        self.log(LogLevel::Error, msg);
    }
}

/// Logs through a [`RosLogger`] with `format!` arguments and the caller's file and line:
/// `ros_log!(logger, LogLevel::Warn, "late by {} us", d)`.
#[macro_export]
macro_rules! ros_log {
    ($logger:expr, $level:expr, $($arg:tt)+) => {{
        let logger: &$crate::RosLogger = &$logger;
        let level = $level;
        if logger.enabled(level) {
            logger.log_at(level, &::std::format!($($arg)+), ::std::file!(), ::std::line!());
        }
    }};
}

/// `ros_log!` at info level.
#[macro_export]
macro_rules! ros_info {
    ($logger:expr, $($arg:tt)+) => { $crate::ros_log!($logger, $crate::LogLevel::Info, $($arg)+) };
}

/// `ros_log!` at warn level.
#[macro_export]
macro_rules! ros_warn {
    ($logger:expr, $($arg:tt)+) => { $crate::ros_log!($logger, $crate::LogLevel::Warn, $($arg)+) };
}

/// `ros_log!` at error level.
#[macro_export]
macro_rules! ros_error {
    ($logger:expr, $($arg:tt)+) => { $crate::ros_log!($logger, $crate::LogLevel::Error, $($arg)+) };
}

/// `ros_log!` at debug level.
#[macro_export]
macro_rules! ros_debug {
    ($logger:expr, $($arg:tt)+) => { $crate::ros_log!($logger, $crate::LogLevel::Debug, $($arg)+) };
}

/// Lets a message through at most once per `period` per key, and counts what it held back.
#[derive(Debug)]
pub struct RateLimitedLog {
    period: Duration,
    last: HashMap<String, (Instant, u64)>,
}

impl RateLimitedLog {
    /// At most one message per key per `period`.
    pub fn new(period: Duration) -> RateLimitedLog {
        RateLimitedLog {
            period,
            last: HashMap::new(),
        }
    }

    /// May a message with `key` be written at `now`? `Some(n)`: yes, and `n` were held back
    /// since the last one written; `None`: no (it is counted).
    pub fn allow_at(&mut self, key: &str, now: Instant) -> Option<u64> {
        match self.last.get_mut(key) {
            Some((t, n)) if now.saturating_duration_since(*t) < self.period => {
                *n += 1;
                None
            }
            Some((t, n)) => {
                let held = *n;
                *t = now;
                *n = 0;
                Some(held)
            }
            None => {
                self.last.insert(key.to_string(), (now, 0));
                Some(0)
            }
        }
    }

    /// [`Self::allow_at`] now.
    pub fn allow(&mut self, key: &str) -> Option<u64> {
        self.allow_at(key, Instant::now())
    }

    /// Logs `msg` through `logger` unless `key` was logged less than a period ago; a message
    /// after held-back ones says how many were held back.
    pub fn log(&mut self, logger: &RosLogger, level: LogLevel, key: &str, msg: &str) {
        if !logger.enabled(level) {
            return;
        }
        match self.allow(key) {
            Some(0) => logger.log(level, msg),
            Some(n) => logger.log(level, &format!("{msg} ({n} similar messages suppressed)")),
            None => {}
        }
    }

    /// Like [`log`](Self::log), building the message only when it is written (nothing is
    /// formatted or allocated for a suppressed one).
    pub fn log_with(
        &mut self,
        logger: &RosLogger,
        level: LogLevel,
        key: &str,
        msg: impl FnOnce() -> String,
    ) {
        if !logger.enabled(level) {
            return;
        }
        match self.allow(key) {
            Some(0) => logger.log(level, &msg()),
            Some(n) => logger.log(
                level,
                &format!("{} ({n} similar messages suppressed)", msg()),
            ),
            None => {}
        }
    }

    /// The message of a read from `topic`, or `None` after logging the read error (at most once
    /// per period).
    pub fn read_ok<M, I, E: std::fmt::Display>(
        &mut self,
        logger: &RosLogger,
        topic: &str,
        read: Result<(M, I), E>,
    ) -> Option<M> {
        match read {
            Ok((message, _)) => Some(message),
            Err(e) => {
                self.log(
                    logger,
                    LogLevel::Error,
                    "read",
                    &format!("reading {topic} failed: {e}"),
                );
                None
            }
        }
    }
}

/// The `log` records of the libraries (RustDDS, ros2-client: discovery, security handshakes) on
/// stderr at `RODR_DDS_LOG` (`error`, `warn`, `info`, `debug`, `trace`) and above; unset, they
/// are dropped. Installed once per process; later calls do nothing.
pub fn install_library_log_from_env() {
    static INSTALLED: std::sync::Once = std::sync::Once::new();
    let Some(level) = std::env::var("RODR_DDS_LOG")
        .ok()
        .and_then(|v| v.trim().parse::<log::LevelFilter>().ok())
    else {
        return;
    };
    INSTALLED.call_once(|| {
        if log::set_logger(&LIBRARY_LOG).is_ok() {
            log::set_max_level(level);
        }
    });
}

#[derive(Debug)]
struct LibraryLog;

static LIBRARY_LOG: LibraryLog = LibraryLog;

impl log::Log for LibraryLog {
    fn enabled(&self, _: &log::Metadata) -> bool {
        true
    }

    fn log(&self, record: &log::Record) {
        let now = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .unwrap_or_default();
        eprintln!(
            "[{}] [{}.{:09}] [{}]: {}",
            record.level(),
            now.as_secs(),
            now.subsec_nanos(),
            record.target(),
            record.args()
        );
    }

    fn flush(&self) {}
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn rate_limit_per_key() {
        let mut r = RateLimitedLog::new(Duration::from_secs(1));
        let t0 = Instant::now();
        assert_eq!(r.allow_at("a", t0), Some(0));
        assert_eq!(r.allow_at("a", t0 + Duration::from_millis(10)), None);
        assert_eq!(r.allow_at("a", t0 + Duration::from_millis(999)), None);
        // Another key is independent.
        assert_eq!(r.allow_at("b", t0 + Duration::from_millis(10)), Some(0));
        assert_eq!(r.allow_at("a", t0 + Duration::from_millis(1000)), Some(2));
        assert_eq!(r.allow_at("a", t0 + Duration::from_millis(1500)), None);
        assert_eq!(r.allow_at("a", t0 + Duration::from_millis(2100)), Some(1));
    }

    #[test]
    fn levels() {
        assert_eq!(parse_level("DEBUG"), Some(LogLevel::Debug));
        assert_eq!(parse_level("warn"), Some(LogLevel::Warn));
        assert_eq!(parse_level("unset"), Some(LogLevel::Info));
        assert_eq!(parse_level("loud"), None);
        let l = RosLogger::stderr_only("t", LogLevel::Warn);
        assert!(!l.enabled(LogLevel::Info));
        assert!(l.enabled(LogLevel::Error));
        ros_warn!(l, "visible {}", 1);
        ros_debug!(l, "hidden {}", 2);
    }
}

//! The ROS 2 command line: `--ros-args` sections as `rcl` parses them.
//!
//! Everything outside a `--ros-args ... [--]` section is the node's own arguments (parsed by the
//! node, e.g. with clap). Inside: `-p name:=value`, `--params-file FILE`, `-r from:=to`
//! (`-r node:from:=to` for one node), `-r __ns:=/ns`, `-r __node:=name`, `--log-level LEVEL`,
//! `-e/--enclave /name` (the SROS2 enclave).
//! The suite adds one option outside `--ros-args`: `--discovery-range localhost|subnet`.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum ArgsError {
    #[error("`{flag}` needs a value after it")]
    MissingValue { flag: String },
    #[error("`{flag} {value}`: expected `name:=value`")]
    BadAssignment { flag: String, value: String },
    #[error(
        "unknown ROS argument `{0}` (known: -p/--param, --params-file, -r/--remap, --log-level, -e/--enclave)"
    )]
    Unknown(String),
    #[error("`-r __ns:={0}`: a namespace must be absolute (start with `/`)")]
    RelativeNamespace(String),
    #[error("`-r __node:={0}`: a node name is letters, digits and `_`, not starting with a digit")]
    BadNodeName(String),
    #[error("`--discovery-range {0}`: expected `localhost` or `subnet`")]
    BadDiscoveryRange(String),
    #[error("`--log-level {0}`: expected debug, info, warn, error or fatal")]
    BadLogLevel(String),
}

/// One `-r from:=to`, optionally restricted to the node named `node`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Remap {
    pub node: Option<String>,
    pub from: String,
    pub to: String,
}

/// What the ROS part of the command line said.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RosArgs {
    /// `-p name:=value` in order; the value is YAML text, typed later against the node's parameters.
    pub params: Vec<(String, String)>,
    pub params_files: Vec<PathBuf>,
    pub remaps: Vec<Remap>,
    pub namespace: Option<String>,
    pub node_name: Option<String>,
    pub log_level: Option<String>,
    /// `-e/--enclave /name`: the security enclave (`ROS_SECURITY_ENCLAVE_OVERRIDE` wins over it).
    pub enclave: Option<String>,
    /// `--discovery-range`: overrides the environment's discovery range.
    pub discovery_range: Option<String>,
    /// `--disable-rosout-logs` (the last of it and `--enable-rosout-logs` wins): no log line
    /// goes to `/rosout`.
    pub disable_rosout_logs: bool,
    /// The arguments that are not ROS arguments, program name first.
    pub user_args: Vec<String>,
}

fn assignment(flag: &str, value: &str) -> Result<(String, String), ArgsError> {
    match value.split_once(":=") {
        Some((k, v)) if !k.is_empty() => Ok((k.to_string(), v.to_string())),
        _ => Err(ArgsError::BadAssignment {
            flag: flag.to_string(),
            value: value.to_string(),
        }),
    }
}

fn valid_node_name(name: &str) -> bool {
    let mut chars = name.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

impl RosArgs {
    /// Parse a full command line (program name first).
    pub fn parse<I, S>(args: I) -> Result<RosArgs, ArgsError>
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        let mut out = RosArgs::default();
        let mut it = args.into_iter().map(Into::into).peekable();
        let mut in_ros = false;
        while let Some(arg) = it.next() {
            if !in_ros {
                if arg == "--ros-args" {
                    in_ros = true;
                } else if arg == "--discovery-range" {
                    let v = it.next().ok_or(ArgsError::MissingValue { flag: arg })?;
                    out.set_discovery_range(&v)?;
                } else if let Some(v) = arg.strip_prefix("--discovery-range=") {
                    out.set_discovery_range(v)?;
                } else {
                    out.user_args.push(arg);
                }
                continue;
            }
            let mut value = |flag: &str| {
                it.next().ok_or(ArgsError::MissingValue {
                    flag: flag.to_string(),
                })
            };
            match arg.as_str() {
                "--" => in_ros = false,
                "--ros-args" => {}
                "-p" | "--param" => {
                    let v = value(&arg)?;
                    out.params.push(assignment(&arg, &v)?);
                }
                "--params-file" => out.params_files.push(PathBuf::from(value(&arg)?)),
                "-e" | "--enclave" => out.enclave = Some(value(&arg)?),
                "-r" | "--remap" => {
                    let v = value(&arg)?;
                    out.add_remap(&arg, &v)?;
                }
                "--log-level" => {
                    let v = value(&arg)?;
                    // `--log-level node:=debug` sets one logger; this process has one node.
                    let level = v.split_once(":=").map(|(_, l)| l).unwrap_or(&v);
                    let level = crate::log::parse_level(level)
                        .ok_or_else(|| ArgsError::BadLogLevel(v.clone()))?;
                    out.log_level = Some(level.to_string());
                }
                "--enable-rosout-logs" => out.disable_rosout_logs = false,
                "--disable-rosout-logs" => out.disable_rosout_logs = true,
                // Accepted for compatibility; they change nothing here.
                "--enable-stdout-logs"
                | "--disable-stdout-logs"
                | "--enable-external-lib-logs"
                | "--disable-external-lib-logs" => {}
                _ => return Err(ArgsError::Unknown(arg)),
            }
        }
        Ok(out)
    }

    fn set_discovery_range(&mut self, v: &str) -> Result<(), ArgsError> {
        match v.to_ascii_lowercase().as_str() {
            "localhost" | "subnet" => {
                self.discovery_range = Some(v.to_ascii_uppercase());
                Ok(())
            }
            _ => Err(ArgsError::BadDiscoveryRange(v.to_string())),
        }
    }

    fn add_remap(&mut self, flag: &str, v: &str) -> Result<(), ArgsError> {
        let (lhs, to) = assignment(flag, v)?;
        // `node:from:=to` applies to one node only; `from` itself may not contain `:`.
        let (node, from) = match lhs.split_once(':') {
            Some((n, f)) => (Some(n.to_string()), f.to_string()),
            None => (None, lhs),
        };
        match from.as_str() {
            "__ns" => {
                if !to.starts_with('/') {
                    return Err(ArgsError::RelativeNamespace(to));
                }
                self.namespace = Some(to);
            }
            "__node" | "__name" => {
                if !valid_node_name(&to) {
                    return Err(ArgsError::BadNodeName(to));
                }
                self.node_name = Some(to);
            }
            _ => self.remaps.push(Remap { node, from, to }),
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<RosArgs, ArgsError> {
        RosArgs::parse(s.split_whitespace())
    }

    #[test]
    fn user_args_pass_through() {
        let a = parse("prog simulate --reps 5 --ros-args -p a:=1 -- --out x").unwrap();
        assert_eq!(
            a.user_args,
            ["prog", "simulate", "--reps", "5", "--out", "x"]
        );
        assert_eq!(a.params, [("a".to_string(), "1".to_string())]);
    }

    /// rcl's flags: rosout on by default, the last of the two flags wins.
    #[test]
    fn rosout_logs_are_on_unless_disabled() {
        assert!(!parse("prog").unwrap().disable_rosout_logs);
        assert!(
            parse("prog --ros-args --disable-rosout-logs")
                .unwrap()
                .disable_rosout_logs
        );
        let a = parse("prog --ros-args --disable-rosout-logs --enable-rosout-logs").unwrap();
        assert!(!a.disable_rosout_logs);
    }

    #[test]
    fn all_ros_options() {
        let a = parse(
            "prog --ros-args -p rate:=500.0 --param names:=[a,b] --params-file f.yaml \
             -r __ns:=/left -r __node:=exo2 -r /joint_states:=/js -r other:/x:=/y --log-level DEBUG \
             --enclave /agree/exo",
        )
        .unwrap();
        assert_eq!(a.params.len(), 2);
        assert_eq!(a.params[1], ("names".into(), "[a,b]".into()));
        assert_eq!(a.params_files, [PathBuf::from("f.yaml")]);
        assert_eq!(a.namespace.as_deref(), Some("/left"));
        assert_eq!(a.node_name.as_deref(), Some("exo2"));
        assert_eq!(
            a.remaps,
            [
                Remap {
                    node: None,
                    from: "/joint_states".into(),
                    to: "/js".into()
                },
                Remap {
                    node: Some("other".into()),
                    from: "/x".into(),
                    to: "/y".into()
                },
            ]
        );
        assert_eq!(a.log_level.as_deref(), Some("debug"));
        assert_eq!(a.enclave.as_deref(), Some("/agree/exo"));
        assert_eq!(
            parse("p --ros-args -e /x").unwrap().enclave.as_deref(),
            Some("/x")
        );
    }

    #[test]
    fn several_ros_args_sections() {
        let a = parse("prog --ros-args -p a:=1 -- mid --ros-args -p b:=2").unwrap();
        assert_eq!(a.user_args, ["prog", "mid"]);
        assert_eq!(a.params.len(), 2);
    }

    #[test]
    fn discovery_range_flag() {
        let a = parse("prog --discovery-range subnet").unwrap();
        assert_eq!(a.discovery_range.as_deref(), Some("SUBNET"));
        assert_eq!(
            parse("prog --discovery-range=everywhere").unwrap_err(),
            ArgsError::BadDiscoveryRange("everywhere".into())
        );
    }

    #[test]
    fn bad_input_is_named() {
        assert_eq!(
            parse("prog --ros-args -p").unwrap_err(),
            ArgsError::MissingValue { flag: "-p".into() }
        );
        assert_eq!(
            parse("prog --ros-args -p rate=5").unwrap_err(),
            ArgsError::BadAssignment {
                flag: "-p".into(),
                value: "rate=5".into()
            }
        );
        assert_eq!(
            parse("prog --ros-args --frobnicate").unwrap_err(),
            ArgsError::Unknown("--frobnicate".into())
        );
        assert_eq!(
            parse("prog --ros-args -r __ns:=left").unwrap_err(),
            ArgsError::RelativeNamespace("left".into())
        );
        assert_eq!(
            parse("prog --ros-args -r __node:=9lives").unwrap_err(),
            ArgsError::BadNodeName("9lives".into())
        );
        assert_eq!(
            parse("prog --ros-args --log-level loud").unwrap_err(),
            ArgsError::BadLogLevel("loud".into())
        );
        assert_eq!(
            parse("prog --ros-args --log-level n:=FATAL")
                .unwrap()
                .log_level
                .as_deref(),
            Some("error")
        );
        assert!(parse("prog --ros-args --params-file").is_err());
    }
}

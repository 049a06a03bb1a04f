//! Node parameters: ROS 2 YAML parameter files and `-p` overrides, typed into one struct per node.
//!
//! Layers, later ones win: the node's embedded defaults (its `config/` file, which must set every
//! parameter), then each `--params-file` in order, then each `-p name:=value`. Files use the ROS 2
//! layout `node_name: {ros__parameters: {...}}` with `/**`, `*` and `**` wildcards; nested maps are
//! dotted names (`limits.velocity`). The merged set is deserialized into the node's parameter struct
//! (`#[serde(deny_unknown_fields)]`), so an unknown or ill-typed parameter is an error naming the
//! parameter and where its value came from.

use serde::de::DeserializeOwned;
use serde::Serialize;
use serde_yaml_ng::{Mapping, Value};
use std::collections::BTreeMap;
use std::fmt;
use std::path::Path;

/// Parameters every node accepts, handled by the runtime rather than the node.
pub const USE_SIM_TIME: &str = "use_sim_time";

#[derive(Debug, thiserror::Error)]
pub enum ParamError {
    #[error("cannot read parameter file {path}: {source}")]
    Read {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("parameter file {origin}: {message}")]
    Malformed { origin: String, message: String },
    #[error("parameter `{name}` (from {origin}): {message}")]
    Invalid {
        name: String,
        origin: String,
        message: String,
    },
    #[error("parameter `{name}` = {value} is out of range [{min}, {max}]")]
    OutOfRange {
        name: String,
        value: String,
        min: String,
        max: String,
    },
}

impl ParamError {
    /// A value of the merged set that a node's `validate()` refuses (a rule between parameters,
    /// which no single range states): which parameter, and why.
    pub fn invalid(name: &str, message: impl Into<String>) -> Self {
        ParamError::Invalid {
            name: name.to_string(),
            origin: "the merged parameters".to_string(),
            message: message.into(),
        }
    }
}

/// Where a parameter value came from, for error messages.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Origin {
    Defaults(String),
    File(String),
    CommandLine,
    /// A set_parameters request at run time.
    Service,
    /// Values a program holds rather than reads as parameters (a command-line flag, a policy
    /// file read back, a library caller's struct), described in words.
    Given(String),
}

impl fmt::Display for Origin {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Origin::Defaults(name) => write!(f, "built-in defaults {name}"),
            Origin::File(path) => write!(f, "{path}"),
            Origin::CommandLine => write!(f, "the command line (-p)"),
            Origin::Service => write!(f, "a set_parameters request"),
            Origin::Given(what) => write!(f, "{what}"),
        }
    }
}

/// The merged parameter values of one node, by dotted name.
#[derive(Debug, Clone, Default)]
pub struct ParamSet {
    values: BTreeMap<String, (Value, Origin)>,
}

/// Does the parameter-file key `pattern` (`/**`, `/ns/node`, `node`, `/*/node`) select `fqn`?
pub fn node_key_matches(pattern: &str, fqn: &str) -> bool {
    fn tokens(s: &str) -> Vec<&str> {
        s.split('/').filter(|t| !t.is_empty()).collect()
    }
    fn matches(p: &[&str], n: &[&str]) -> bool {
        match (p.first(), n.first()) {
            (None, None) => true,
            (Some(&"**"), _) => matches(&p[1..], n) || (!n.is_empty() && matches(p, &n[1..])),
            (Some(&"*"), Some(_)) => matches(&p[1..], &n[1..]),
            (Some(a), Some(b)) if a == b => matches(&p[1..], &n[1..]),
            _ => false,
        }
    }
    matches(&tokens(pattern), &tokens(fqn))
}

fn flatten(prefix: &str, value: Value, out: &mut Vec<(String, Value)>) {
    match value {
        Value::Mapping(map) => {
            for (k, v) in map {
                let key = match &k {
                    Value::String(s) => s.clone(),
                    other => serde_yaml_ng::to_string(other)
                        .unwrap_or_default()
                        .trim()
                        .to_string(),
                };
                let name = if prefix.is_empty() {
                    key
                } else {
                    format!("{prefix}.{key}")
                };
                flatten(&name, v, out);
            }
        }
        leaf => out.push((prefix.to_string(), leaf)),
    }
}

impl ParamSet {
    pub fn new() -> ParamSet {
        ParamSet::default()
    }

    /// Add the entries of a ROS 2 parameter file (its text) that select the node `fqn`.
    pub fn add_yaml(&mut self, text: &str, origin: Origin, fqn: &str) -> Result<(), ParamError> {
        let malformed = |message: String| ParamError::Malformed {
            origin: origin.to_string(),
            message,
        };
        let doc: Value = serde_yaml_ng::from_str(text).map_err(|e| malformed(e.to_string()))?;
        let top = match doc {
            Value::Mapping(m) => m,
            Value::Null => return Ok(()),
            _ => {
                return Err(malformed(
                    "expected a mapping of node names at the top".into(),
                ))
            }
        };
        for (key, body) in top {
            let key = key
                .as_str()
                .ok_or_else(|| malformed(format!("node key {key:?} is not a string")))?
                .to_string();
            let Value::Mapping(mut body) = body else {
                return Err(malformed(format!(
                    "`{key}`: expected `ros__parameters:` under it"
                )));
            };
            let params = body.remove("ros__parameters").ok_or_else(|| {
                malformed(format!("`{key}`: expected `ros__parameters:` under it"))
            })?;
            if let Some(extra) = body.keys().next() {
                return Err(malformed(format!(
                    "`{key}`: unexpected key {extra:?} beside `ros__parameters`"
                )));
            }
            if !node_key_matches(&key, fqn) {
                continue;
            }
            match params {
                Value::Mapping(_) | Value::Null => {}
                _ => {
                    return Err(malformed(format!(
                        "`{key}.ros__parameters`: expected a mapping of parameter names"
                    )))
                }
            }
            let mut flat = Vec::new();
            flatten("", params, &mut flat);
            for (name, value) in flat {
                if !name.is_empty() {
                    self.values.insert(name, (value, origin.clone()));
                }
            }
        }
        Ok(())
    }

    /// Add a parameter file from disk.
    pub fn add_file(&mut self, path: &Path, fqn: &str) -> Result<(), ParamError> {
        let text = std::fs::read_to_string(path).map_err(|source| ParamError::Read {
            path: path.display().to_string(),
            source,
        })?;
        self.add_yaml(&text, Origin::File(path.display().to_string()), fqn)
    }

    /// Set one parameter from `-p name:=value`; the value is YAML, as `rcl` reads it.
    pub fn set_from_command_line(&mut self, name: &str, value: &str) -> Result<(), ParamError> {
        let v: Value = serde_yaml_ng::from_str(value).map_err(|e| ParamError::Invalid {
            name: name.to_string(),
            origin: Origin::CommandLine.to_string(),
            message: format!("value `{value}` is not valid YAML: {e}"),
        })?;
        self.values
            .insert(name.to_string(), (v, Origin::CommandLine));
        Ok(())
    }

    /// Remove a runtime-handled boolean parameter (e.g. `use_sim_time`), returning its value.
    pub fn take_bool(&mut self, name: &str) -> Result<Option<bool>, ParamError> {
        match self.values.remove(name) {
            None => Ok(None),
            Some((Value::Bool(b), _)) => Ok(Some(b)),
            Some((v, origin)) => Err(ParamError::Invalid {
                name: name.to_string(),
                origin: origin.to_string(),
                message: format!("expected true or false, got {}", yaml_inline(&v)),
            }),
        }
    }

    /// Replace (or add) one parameter's value.
    pub fn set_value(&mut self, name: &str, value: Value, origin: Origin) {
        self.values.insert(name.to_string(), (value, origin));
    }

    pub fn get(&self, name: &str) -> Option<&Value> {
        self.values.get(name).map(|(v, _)| v)
    }

    /// The parameters whose value is a number or a non-empty list of numbers.
    pub fn numeric_names(&self) -> impl Iterator<Item = &str> {
        self.values
            .iter()
            .filter(|(_, (v, _))| match v {
                Value::Sequence(items) => !items.is_empty() && items.iter().all(Value::is_number),
                v => v.is_number(),
            })
            .map(|(k, _)| k.as_str())
    }

    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.values.keys().map(String::as_str)
    }

    /// The values of a parameter struct, or of one group of it (`prefix`, e.g. `learner`), as
    /// a set: values that did not come from parameter files (a command-line flag, a policy file
    /// read back, a library caller's own struct) are then checked against the same declared
    /// ranges as a node's start-up checks.
    pub fn of<T: Serialize>(prefix: &str, value: &T, origin: Origin) -> ParamSet {
        let mut flat = Vec::new();
        // Parameter structs hold numbers, strings, lists and maps: YAML represents them all.
        let value = serde_yaml_ng::to_value(value).unwrap_or(Value::Null);
        flatten(prefix, value, &mut flat);
        ParamSet {
            values: flat
                .into_iter()
                .map(|(name, v)| (name, (v, origin.clone())))
                .collect(),
        }
    }

    /// Every value inside the range its documentation declares (`(range a..b)` in a config
    /// file's comment): a number, or each number of a list. The one check of a declared range:
    /// at start-up, on a set (the parameter services) and on values given otherwise
    /// ([`ParamSet::of`]).
    pub fn check_ranges(
        &self,
        docs: &BTreeMap<String, crate::param_server::ParamDoc>,
    ) -> Result<(), ParamError> {
        for (name, (value, _)) in &self.values {
            let Some(range) = crate::param_server::range_of(docs, name) else {
                continue;
            };
            if let Some(v) = outside(value, range) {
                return Err(ParamError::Invalid {
                    name: name.clone(),
                    origin: self.origin_of(name),
                    message: format!("{v} is outside its range {}..{}", range.0, range.1),
                });
            }
        }
        Ok(())
    }

    fn origin_of(&self, name: &str) -> String {
        // The exact parameter, else the first one under it (a nested group).
        self.values
            .get(name)
            .or_else(|| {
                self.values
                    .iter()
                    .find(|(k, _)| k.starts_with(&format!("{name}.")))
                    .map(|(_, v)| v)
            })
            .map(|(_, o)| o.to_string())
            .unwrap_or_else(|| "the parameter set".into())
    }

    /// Deserialize the merged parameters into the node's parameter struct.
    pub fn resolve<P: DeserializeOwned>(&self) -> Result<P, ParamError> {
        let mut root = Mapping::new();
        for (name, (value, _)) in &self.values {
            insert_dotted(&mut root, name, value.clone()).map_err(|message| {
                ParamError::Invalid {
                    name: name.clone(),
                    origin: self.origin_of(name),
                    message,
                }
            })?;
        }
        serde_path_to_error::deserialize(Value::Mapping(root)).map_err(|e| {
            // The path names the offending parameter (for an unknown one, the unknown name).
            let name = e.path().to_string();
            let inner = e.into_inner().to_string();
            ParamError::Invalid {
                origin: self.origin_of(&name),
                name,
                message: inner,
            }
        })
    }
}

/// The first number of `value` (a number, or a list of them) outside `lo..=hi`; NaN is outside
/// every range.
pub fn outside(value: &Value, (lo, hi): (f64, f64)) -> Option<f64> {
    let numbers: Vec<f64> = match value {
        Value::Sequence(items) => items.iter().filter_map(Value::as_f64).collect(),
        v => v.as_f64().into_iter().collect(),
    };
    numbers.into_iter().find(|v| !(lo..=hi).contains(v))
}

fn insert_dotted(root: &mut Mapping, name: &str, value: Value) -> Result<(), String> {
    let mut parts = name.split('.').peekable();
    let mut map = root;
    while let Some(part) = parts.next() {
        let key = Value::String(part.to_string());
        if parts.peek().is_none() {
            map.insert(key, value);
            return Ok(());
        }
        let entry = map
            .entry(key)
            .or_insert_with(|| Value::Mapping(Mapping::new()));
        map = match entry {
            Value::Mapping(m) => m,
            _ => return Err(format!("`{part}` is a value, not a group of parameters")),
        };
    }
    Ok(())
}

fn yaml_inline(v: &Value) -> String {
    serde_yaml_ng::to_string(v)
        .unwrap_or_default()
        .trim()
        .to_string()
}

/// Check `min <= value <= max` for a parameter, naming it on failure.
pub fn check_range<T: PartialOrd + fmt::Display>(
    name: &str,
    value: T,
    min: T,
    max: T,
) -> Result<(), ParamError> {
    if value >= min && value <= max {
        Ok(())
    } else {
        Err(ParamError::OutOfRange {
            name: name.to_string(),
            value: value.to_string(),
            min: min.to_string(),
            max: max.to_string(),
        })
    }
}

/// A node's parameter struct: deserialized from the merged set, then validated (ranges, relations).
pub trait NodeParams: DeserializeOwned {
    /// What checking the parameters builds and the node then runs on (the arm model): built
    /// once, so what was checked is what runs. `()` where checking builds nothing.
    type Built: Clone + fmt::Debug + Send + 'static;

    fn validate(&self) -> Result<Self::Built, ParamError>;
}

/// For a parameter that may be unset: ROS 2 parameters have no null, so an unset path or name is
/// `""` in a parameter file and `None` in the node (`#[serde(deserialize_with = ...)]`).
pub fn empty_is_none<'de, D, T>(d: D) -> Result<Option<T>, D::Error>
where
    D: serde::Deserializer<'de>,
    T: From<String>,
{
    let s: Option<String> = serde::Deserialize::deserialize(d)?;
    Ok(s.filter(|s| !s.is_empty()).map(T::from))
}

/// For tools that take no parameters of their own: any parameter given is an error.
#[derive(Debug, Clone, Default, serde::Deserialize, PartialEq, Eq)]
#[serde(deny_unknown_fields)]
pub struct NoParams {}

impl NodeParams for NoParams {
    type Built = ();

    fn validate(&self) -> Result<(), ParamError> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[test]
    fn an_empty_path_is_none() {
        #[derive(Debug, Deserialize)]
        struct Out {
            #[serde(deserialize_with = "empty_is_none")]
            dir: Option<std::path::PathBuf>,
        }
        let out = |yaml: &str| serde_yaml_ng::from_str::<Out>(yaml).map(|o| o.dir);
        assert_eq!(out("dir: \"\"").unwrap(), None);
        assert_eq!(out("dir: ~").unwrap(), None);
        assert_eq!(out("dir: a/b").unwrap(), Some("a/b".into()));
        assert!(out("dir: [1]").is_err());
    }

    #[derive(Debug, Deserialize, PartialEq)]
    #[serde(deny_unknown_fields)]
    struct Limits {
        velocity: f64,
    }

    #[derive(Debug, Deserialize, PartialEq)]
    #[serde(deny_unknown_fields)]
    struct P {
        rate_hz: f64,
        joints: Vec<String>,
        frame: String,
        limits: Limits,
    }

    const DEFAULTS: &str = "
/**:
  ros__parameters:
    rate_hz: 1000.0
    joints: [a, b]
    frame: base
    limits:
      velocity: 2.0
";

    fn base() -> ParamSet {
        let mut s = ParamSet::new();
        s.add_yaml(DEFAULTS, Origin::Defaults("exo.yaml".into()), "/exo")
            .unwrap();
        s
    }

    #[test]
    fn layers_override_in_order() {
        let mut s = base();
        s.add_yaml(
            "exo:\n  ros__parameters:\n    rate_hz: 500.0\n    limits: {velocity: 1.5}\n",
            Origin::File("a.yaml".into()),
            "/exo",
        )
        .unwrap();
        s.add_yaml(
            "other:\n  ros__parameters:\n    rate_hz: 1.0\n",
            Origin::File("a.yaml".into()),
            "/exo",
        )
        .unwrap();
        s.set_from_command_line("frame", "world").unwrap();
        let p: P = s.resolve().unwrap();
        assert_eq!(
            p,
            P {
                rate_hz: 500.0,
                joints: vec!["a".into(), "b".into()],
                frame: "world".into(),
                limits: Limits { velocity: 1.5 }
            }
        );
    }

    #[test]
    fn wildcards_select_nodes() {
        assert!(node_key_matches("/**", "/ns/exo"));
        assert!(node_key_matches("exo", "/exo"));
        assert!(node_key_matches("/exo", "/exo"));
        assert!(!node_key_matches("exo", "/ns/exo"));
        assert!(node_key_matches("/*/exo", "/ns/exo"));
        assert!(node_key_matches("/**/exo", "/a/b/exo"));
        assert!(node_key_matches("/**/exo", "/exo"));
        assert!(!node_key_matches("/ns/*", "/other/exo"));
    }

    #[test]
    fn command_line_values_are_yaml() {
        let mut s = base();
        s.set_from_command_line("joints", "[x, y, z]").unwrap();
        s.set_from_command_line("rate_hz", "250").unwrap();
        let p: P = s.resolve().unwrap();
        assert_eq!(p.joints.len(), 3);
        assert_eq!(p.rate_hz, 250.0);
    }

    #[test]
    fn unknown_parameter_is_named_with_its_origin() {
        let mut s = base();
        s.set_from_command_line("rate_hzz", "1.0").unwrap();
        let e = s.resolve::<P>().unwrap_err().to_string();
        assert!(e.contains("`rate_hzz`"), "{e}");
        assert!(e.contains("command line"), "{e}");

        let mut s = base();
        s.add_yaml(
            "/**:\n  ros__parameters:\n    limits: {velocityy: 1.0}\n",
            Origin::File("mine.yaml".into()),
            "/exo",
        )
        .unwrap();
        let e = s.resolve::<P>().unwrap_err().to_string();
        assert!(e.contains("`limits.velocityy`"), "{e}");
        assert!(e.contains("mine.yaml"), "{e}");
    }

    #[test]
    fn ill_typed_parameter_is_named() {
        let mut s = base();
        s.set_from_command_line("limits.velocity", "fast").unwrap();
        let e = s.resolve::<P>().unwrap_err().to_string();
        assert!(e.contains("`limits.velocity`"), "{e}");
        assert!(e.contains("invalid type"), "{e}");
    }

    #[test]
    fn missing_parameter_is_an_error() {
        let mut s = ParamSet::new();
        s.add_yaml(
            "/**:\n  ros__parameters:\n    rate_hz: 1.0\n",
            Origin::Defaults("d".into()),
            "/exo",
        )
        .unwrap();
        let e = s.resolve::<P>().unwrap_err().to_string();
        assert!(e.contains("missing field"), "{e}");
    }

    #[test]
    fn malformed_files_are_errors() {
        let mut s = ParamSet::new();
        let o = || Origin::File("bad.yaml".into());
        let e = s
            .add_yaml("exo: [1, 2", o(), "/exo")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("parameter file bad.yaml:"), "{e}");
        let e = s
            .add_yaml("exo:\n  rate: 1\n", o(), "/exo")
            .unwrap_err()
            .to_string();
        assert!(e.contains("ros__parameters"), "{e}");
        let e = s.add_yaml("- 1\n", o(), "/exo").unwrap_err().to_string();
        assert!(e.contains("mapping"), "{e}");
        let e = s
            .add_file(Path::new("/nonexistent/params.yaml"), "/exo")
            .unwrap_err()
            .to_string();
        assert!(e.contains("/nonexistent/params.yaml"), "{e}");
    }

    #[test]
    fn use_sim_time_is_taken_and_typed() {
        let mut s = base();
        s.set_from_command_line(USE_SIM_TIME, "true").unwrap();
        assert_eq!(s.take_bool(USE_SIM_TIME).unwrap(), Some(true));
        assert!(s.resolve::<P>().is_ok());
        s.set_from_command_line(USE_SIM_TIME, "1.5").unwrap();
        assert!(s.take_bool(USE_SIM_TIME).is_err());
    }

    #[test]
    fn a_declared_range_is_checked_for_a_number_and_each_of_a_list() {
        const DOCS: &str =
            "n:\n  ros__parameters:\n    rate_hz: 100.0   # Hz (range 10..500)\n    \
                            gains: [1.0, 2.0]   # per joint (range 0..5)\n";
        let docs = crate::param_server::docs_from_yaml(DOCS);
        let set = |file: &str| {
            let mut s = ParamSet::new();
            s.add_yaml(DOCS, Origin::Defaults("n.yaml".into()), "/n")
                .unwrap();
            s.add_yaml(file, Origin::File("mine.yaml".into()), "/n")
                .unwrap();
            s
        };
        assert!(set("n:\n  ros__parameters:\n    rate_hz: 500.0\n")
            .check_ranges(&docs)
            .is_ok());
        let e = set("n:\n  ros__parameters:\n    gains: [1.0, 7.5]\n")
            .check_ranges(&docs)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("gains")
                && e.contains("mine.yaml")
                && e.contains("7.5 is outside its range 0..5"),
            "{e}"
        );
        let e = set("n:\n  ros__parameters:\n    rate_hz: 5.0\n")
            .check_ranges(&docs)
            .unwrap_err();
        assert!(
            e.to_string().contains("5 is outside its range 10..500"),
            "{e}"
        );
    }

    /// A group's range bounds each number under it; a number's own range comes first. A
    /// struct held by a program is checked against the same declaration.
    #[test]
    fn a_group_range_bounds_its_members_and_a_struct_is_checked_too() {
        const DOCS: &str = "n:\n  ros__parameters:\n    arm: {length: 0.2, mass: 0.03}  # shares \
                            (range 0..1)\n    limits:\n      speed: 3.0  # (range 0.1..20)\n";
        let docs = crate::param_server::docs_from_yaml(DOCS);
        let mut s = ParamSet::new();
        s.add_yaml(DOCS, Origin::Defaults("n.yaml".into()), "/n")
            .unwrap();
        assert!(s.check_ranges(&docs).is_ok());
        s.set_from_command_line("arm.mass", "1.5").unwrap();
        let e = s.check_ranges(&docs).unwrap_err().to_string();
        assert!(
            e.contains("arm.mass") && e.contains("1.5 is outside its range 0..1"),
            "{e}"
        );

        #[derive(serde::Serialize)]
        struct Limits {
            speed: f64,
        }
        let given = |speed| {
            ParamSet::of(
                "limits",
                &Limits { speed },
                Origin::Given("a policy file".into()),
            )
            .check_ranges(&docs)
        };
        assert!(given(3.0).is_ok());
        let e = given(25.0).unwrap_err().to_string();
        assert!(
            e.contains("limits.speed") && e.contains("a policy file") && e.contains("25"),
            "{e}"
        );
    }

    #[test]
    fn range_check_names_the_parameter() {
        assert!(check_range("rate_hz", 10.0, 1.0, 2000.0).is_ok());
        let e = check_range("rate_hz", 0.0, 1.0, 2000.0)
            .unwrap_err()
            .to_string();
        assert_eq!(e, "parameter `rate_hz` = 0 is out of range [1, 2000]");
    }
}

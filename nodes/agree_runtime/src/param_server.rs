//! A node's parameters as rclcpp's parameter services offer them (list, get, get types,
//! describe, set, set atomically), without DDS: the adapter (`param_services`) moves requests.
//!
//! The values are the node's merged parameter set; a set is applied to a copy, which must then
//! deserialize and validate exactly as at start-up before it replaces the current values. Only
//! the names the node declares dynamic may change; the others are read-only. Descriptions and
//! ranges come from the comments of the node's `config/` files (`# what it is (range a..b)`).

use crate::params::{NodeParams, Origin, ParamError, ParamSet};
use agree_msgs::rcl_interfaces::msg::{
    FloatingPointRange, IntegerRange, ListParametersResult, Parameter, ParameterDescriptor,
    ParameterType, ParameterValue, SetParametersResult,
};
use serde_yaml_ng::{Number, Value};
use std::collections::BTreeMap;

/// What a config file says of one parameter.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ParamDoc {
    pub description: String,
    /// Inclusive bounds from `(range a..b)`.
    pub range: Option<(f64, f64)>,
}

/// The range declared for a parameter: its own, else its nearest group's (a group's range
/// bounds every number under it, e.g. an inline map of fractions).
pub fn range_of(docs: &BTreeMap<String, ParamDoc>, name: &str) -> Option<(f64, f64)> {
    let mut n = name;
    loop {
        if let Some(r) = docs.get(n).and_then(|d| d.range) {
            return Some(r);
        }
        n = &n[..n.rfind('.')?];
    }
}

/// The comments of a ROS 2 parameter file, by dotted parameter name: the full-line comments just
/// above a key, then the one after its value. A group's doc applies to the names under it.
pub fn docs_from_yaml(text: &str) -> BTreeMap<String, ParamDoc> {
    let mut docs = BTreeMap::new();
    // (indent, key) of the open groups; the parameters start under `ros__parameters:`.
    let mut stack: Vec<(usize, String)> = Vec::new();
    let mut base: Option<usize> = None;
    let mut above: Vec<String> = Vec::new();
    for line in text.lines() {
        let indent = line.len() - line.trim_start().len();
        let trimmed = line.trim();
        if let Some(c) = trimmed.strip_prefix('#') {
            above.push(c.trim().to_string());
            continue;
        }
        if trimmed.is_empty() {
            above.clear();
            continue;
        }
        let (body, after) = match trimmed.find(" #") {
            Some(k) => (trimmed[..k].trim_end(), trimmed[k + 2..].trim()),
            None => (trimmed, ""),
        };
        let Some((key, value)) = body.split_once(':') else {
            above.clear();
            continue;
        };
        let key = key.trim().trim_matches('"').to_string();
        if key == "ros__parameters" {
            base = Some(indent);
            stack.clear();
            above.clear();
            continue;
        }
        let Some(b) = base else {
            above.clear();
            continue;
        };
        if indent <= b {
            base = None;
            above.clear();
            continue;
        }
        while stack.last().is_some_and(|(i, _)| *i >= indent) {
            stack.pop();
        }
        let name = stack
            .iter()
            .map(|(_, k)| k.as_str())
            .chain([key.as_str()])
            .collect::<Vec<_>>()
            .join(".");
        let mut words: Vec<String> = std::mem::take(&mut above);
        if !after.is_empty() {
            words.push(after.to_string());
        }
        let description = words.join(" ");
        if !description.is_empty() {
            let range = parse_range(&description);
            docs.insert(name, ParamDoc { description, range });
        }
        if value.trim().is_empty() {
            stack.push((indent, key));
        }
    }
    docs
}

fn parse_range(text: &str) -> Option<(f64, f64)> {
    // `(range a..b)`, not the first "range" in the words ("the recovered range closed ...").
    let rest = &text[text.find("(range ")? + "(range ".len()..];
    let end = rest.find(|c: char| c == ')' || c == ',' || c == ';' || c.is_whitespace())?;
    let (a, b) = rest[..end].split_once("..")?;
    Some((a.parse().ok()?, b.parse().ok()?))
}

/// The rcl type of a parameter value; an empty list counts as a string array.
pub fn type_of(v: &Value) -> u8 {
    let all = |s: &[Value], f: fn(&Value) -> bool| s.iter().all(f);
    match v {
        Value::Null => ParameterType::PARAMETER_NOT_SET,
        Value::Bool(_) => ParameterType::PARAMETER_BOOL,
        Value::Number(n) if n.is_i64() || n.is_u64() => ParameterType::PARAMETER_INTEGER,
        Value::Number(_) => ParameterType::PARAMETER_DOUBLE,
        Value::String(_) => ParameterType::PARAMETER_STRING,
        Value::Sequence(s) if s.is_empty() => ParameterType::PARAMETER_STRING_ARRAY,
        Value::Sequence(s) if all(s, Value::is_bool) => ParameterType::PARAMETER_BOOL_ARRAY,
        Value::Sequence(s) if all(s, |x| x.is_i64() || x.is_u64()) => {
            ParameterType::PARAMETER_INTEGER_ARRAY
        }
        Value::Sequence(s) if all(s, Value::is_number) => ParameterType::PARAMETER_DOUBLE_ARRAY,
        Value::Sequence(s) if all(s, Value::is_string) => ParameterType::PARAMETER_STRING_ARRAY,
        _ => ParameterType::PARAMETER_NOT_SET,
    }
}

/// rclcpp's names for the types, in its messages.
pub fn type_name(t: u8) -> &'static str {
    [
        "not set",
        "bool",
        "integer",
        "double",
        "string",
        "byte_array",
        "bool_array",
        "integer_array",
        "double_array",
        "string_array",
    ]
    .get(t as usize)
    .copied()
    .unwrap_or("unknown")
}

/// A YAML value as an rcl ParameterValue.
pub fn to_msg(v: &Value) -> ParameterValue {
    let t = type_of(v);
    let mut m = ParameterValue {
        r#type: t,
        ..Default::default()
    };
    let seq = || v.as_sequence().cloned().unwrap_or_default();
    match t {
        ParameterType::PARAMETER_BOOL => m.bool_value = v.as_bool().unwrap_or_default(),
        ParameterType::PARAMETER_INTEGER => m.integer_value = v.as_i64().unwrap_or_default(),
        ParameterType::PARAMETER_DOUBLE => m.double_value = v.as_f64().unwrap_or_default(),
        ParameterType::PARAMETER_STRING => {
            m.string_value = v.as_str().unwrap_or_default().to_string()
        }
        ParameterType::PARAMETER_BOOL_ARRAY => {
            m.bool_array_value = seq().iter().filter_map(Value::as_bool).collect()
        }
        ParameterType::PARAMETER_INTEGER_ARRAY => {
            m.integer_array_value = seq().iter().filter_map(Value::as_i64).collect()
        }
        ParameterType::PARAMETER_DOUBLE_ARRAY => {
            m.double_array_value = seq().iter().filter_map(Value::as_f64).collect()
        }
        ParameterType::PARAMETER_STRING_ARRAY => {
            m.string_array_value = seq()
                .iter()
                .filter_map(|x| x.as_str().map(str::to_string))
                .collect()
        }
        _ => {}
    }
    m
}

/// An rcl ParameterValue as YAML.
pub fn from_msg(m: &ParameterValue) -> Value {
    let floats =
        |v: &[f64]| Value::Sequence(v.iter().map(|x| Value::Number(Number::from(*x))).collect());
    match m.r#type {
        ParameterType::PARAMETER_BOOL => Value::Bool(m.bool_value),
        ParameterType::PARAMETER_INTEGER => Value::Number(m.integer_value.into()),
        ParameterType::PARAMETER_DOUBLE => Value::Number(Number::from(m.double_value)),
        ParameterType::PARAMETER_STRING => Value::String(m.string_value.clone()),
        ParameterType::PARAMETER_BYTE_ARRAY => Value::Sequence(
            m.byte_array_value
                .iter()
                .map(|b| Value::Number((*b as i64).into()))
                .collect(),
        ),
        ParameterType::PARAMETER_BOOL_ARRAY => {
            Value::Sequence(m.bool_array_value.iter().map(|b| Value::Bool(*b)).collect())
        }
        ParameterType::PARAMETER_INTEGER_ARRAY => Value::Sequence(
            m.integer_array_value
                .iter()
                .map(|x| Value::Number((*x).into()))
                .collect(),
        ),
        ParameterType::PARAMETER_DOUBLE_ARRAY => floats(&m.double_array_value),
        ParameterType::PARAMETER_STRING_ARRAY => Value::Sequence(
            m.string_array_value
                .iter()
                .map(|s| Value::String(s.clone()))
                .collect(),
        ),
        _ => Value::Null,
    }
}

/// A node's live parameters.
pub struct LiveParams<P> {
    set: ParamSet,
    docs: BTreeMap<String, ParamDoc>,
    /// Names, or groups ending in `.`, that may change at run time.
    dynamic: Vec<String>,
    /// The runtime's own parameters (`use_sim_time`): served, read-only, not the node's struct.
    fixed: BTreeMap<String, Value>,
    /// The runtime's own parameters that may change (`log_level`).
    runtime: BTreeMap<String, RuntimeParam>,
    current: P,
}

/// A parameter the runtime applies itself: its value, what it accepts, how it takes effect.
pub struct RuntimeParam {
    pub value: Value,
    pub check: fn(&Value) -> Result<(), String>,
    pub apply: fn(&Value),
}

/// What a checked set would change: the node's values, or a runtime parameter.
type Next = (ParamSet, Option<(String, Value)>);

impl<P: NodeParams + Clone> LiveParams<P> {
    pub fn new(
        set: ParamSet,
        docs: BTreeMap<String, ParamDoc>,
        dynamic: &[&str],
        current: P,
    ) -> Self {
        LiveParams {
            set,
            docs,
            dynamic: dynamic.iter().map(|s| s.to_string()).collect(),
            fixed: BTreeMap::new(),
            runtime: BTreeMap::new(),
            current,
        }
    }

    /// Serves a read-only parameter the runtime handles itself.
    pub fn with_fixed(mut self, name: &str, value: Value) -> Self {
        self.fixed.insert(name.to_string(), value);
        self
    }

    /// Serves a parameter the runtime applies itself when it is set.
    pub fn with_runtime(mut self, name: &str, p: RuntimeParam) -> Self {
        self.runtime.insert(name.to_string(), p);
        self
    }

    fn value(&self, name: &str) -> Option<&Value> {
        self.set
            .get(name)
            .or_else(|| self.fixed.get(name))
            .or_else(|| self.runtime.get(name).map(|r| &r.value))
    }

    pub fn current(&self) -> &P {
        &self.current
    }

    pub fn is_dynamic(&self, name: &str) -> bool {
        self.runtime.contains_key(name)
            || self
                .dynamic
                .iter()
                .any(|d| d == name || (d.ends_with('.') && name.starts_with(d.as_str())))
    }

    fn doc(&self, name: &str) -> Option<&ParamDoc> {
        let mut n = name;
        loop {
            if let Some(d) = self.docs.get(n) {
                return Some(d);
            }
            n = &n[..n.rfind('.')?];
        }
    }

    /// rclcpp's list_parameters: the names under any of `prefixes` (all without), at most
    /// `depth` levels below it (0 = any), and the groups they are in.
    pub fn list(&self, prefixes: &[String], depth: u64) -> ListParametersResult {
        let mut out = ListParametersResult::default();
        let mut all: Vec<&str> = self
            .set
            .names()
            .chain(self.fixed.keys().map(String::as_str))
            .chain(self.runtime.keys().map(String::as_str))
            .collect();
        all.sort();
        for name in all {
            let under = |p: &String| name == p || name.starts_with(&format!("{p}."));
            let levels = |rel: &str| rel.matches('.').count() as u64;
            let ok = if prefixes.is_empty() {
                depth == 0 || levels(name) < depth
            } else {
                prefixes.iter().any(|p| {
                    under(p)
                        && (depth == 0
                            || levels(name.strip_prefix(p.as_str()).unwrap_or(name)) <= depth)
                })
            };
            if !ok {
                continue;
            }
            out.names.push(name.to_string());
            if let Some(k) = name.rfind('.') {
                let group = name[..k].to_string();
                if !out.prefixes.contains(&group) {
                    out.prefixes.push(group);
                }
            }
        }
        out
    }

    /// rclcpp: any undeclared name gives an empty answer.
    fn all_declared(&self, names: &[String]) -> bool {
        names.iter().all(|n| self.value(n).is_some())
    }

    pub fn get(&self, names: &[String]) -> Vec<ParameterValue> {
        if !self.all_declared(names) {
            return Vec::new();
        }
        names
            .iter()
            .map(|n| to_msg(self.value(n).unwrap()))
            .collect()
    }

    pub fn types(&self, names: &[String]) -> Vec<u8> {
        if !self.all_declared(names) {
            return Vec::new();
        }
        names
            .iter()
            .map(|n| type_of(self.value(n).unwrap()))
            .collect()
    }

    pub fn describe(&self, names: &[String]) -> Vec<ParameterDescriptor> {
        if !self.all_declared(names) {
            return Vec::new();
        }
        names
            .iter()
            .map(|n| {
                let t = type_of(self.value(n).unwrap());
                let doc = self.doc(n).cloned().unwrap_or_default();
                let mut d = ParameterDescriptor {
                    name: n.clone(),
                    r#type: t,
                    description: doc.description,
                    read_only: !self.is_dynamic(n),
                    ..Default::default()
                };
                if let Some((from, to)) = doc.range {
                    match t {
                        ParameterType::PARAMETER_INTEGER => d.integer_range.push(IntegerRange {
                            from_value: from as i64,
                            to_value: to as i64,
                            step: 0,
                        }),
                        _ => d.floating_point_range.push(FloatingPointRange {
                            from_value: from,
                            to_value: to,
                            step: 0.0,
                        }),
                    }
                }
                d
            })
            .collect()
    }

    /// Why `p` may not replace the value in `set`, checked as rclcpp does (declared, read-only,
    /// type, range) and then as the node's start-up does (its struct and its validation).
    fn check(&self, set: &ParamSet, p: &Parameter) -> Result<Next, String> {
        let name = &p.name;
        let runtime = self.runtime.get(name);
        let Some(old) = set
            .get(name)
            .or_else(|| self.fixed.get(name))
            .or(runtime.map(|r| &r.value))
        else {
            return Err(format!(
                "parameter '{name}' cannot be set because it was not declared"
            ));
        };
        if !self.is_dynamic(name) || self.fixed.contains_key(name) {
            return Err(format!(
                "parameter '{name}' cannot be set because it is read-only"
            ));
        }
        let (was, now) = (type_of(old), p.value.r#type);
        // An empty list has no element type of its own.
        let empty_list = matches!(old, Value::Sequence(s) if s.is_empty());
        if was != now && !(empty_list && now >= ParameterType::PARAMETER_BYTE_ARRAY) {
            return Err(format!(
                "Wrong parameter type, parameter {{{name}}} is of type {{{}}}, setting it to {{{}}} is not allowed.",
                type_name(was),
                type_name(now)
            ));
        }
        let value = from_msg(&p.value);
        if let Some(r) = runtime {
            (r.check)(&value)?;
            return Ok((set.clone(), Some((name.clone(), value))));
        }
        let range = range_of(&self.docs, name);
        if let Some(((from, to), v)) =
            range.and_then(|r| Some((r, crate::params::outside(&value, r)?)))
        {
            let kind = match now {
                ParameterType::PARAMETER_INTEGER | ParameterType::PARAMETER_INTEGER_ARRAY => {
                    "integer"
                }
                _ => "floating point",
            };
            return Err(format!(
                "Parameter {{{name}}} doesn't comply with {kind} range: {v} is outside {from}..{to}."
            ));
        }
        let mut next = set.clone();
        next.set_value(name, value, Origin::Service);
        let parsed: Result<P, ParamError> = next.resolve();
        parsed
            .and_then(|q| q.validate().map(|_| ()))
            .map_err(|e| e.to_string())?;
        Ok((next, None))
    }

    fn adopt(&mut self, (set, runtime): Next) {
        self.current = set.resolve().expect("checked");
        self.set = set;
        if let Some((name, value)) = runtime {
            let r = self.runtime.get_mut(&name).expect("checked");
            (r.apply)(&value);
            r.value = value;
        }
    }

    /// Each parameter on its own, in order; the ones that took effect are returned too.
    pub fn set(&mut self, params: &[Parameter]) -> (Vec<SetParametersResult>, Vec<Parameter>) {
        let mut results = Vec::new();
        let mut changed = Vec::new();
        for p in params {
            match self.check(&self.set, p) {
                Ok(next) => {
                    self.adopt(next);
                    changed.push(p.clone());
                    results.push(SetParametersResult {
                        successful: true,
                        reason: String::new(),
                    });
                }
                Err(reason) => results.push(SetParametersResult {
                    successful: false,
                    reason,
                }),
            }
        }
        (results, changed)
    }

    /// All or none.
    pub fn set_atomically(&mut self, params: &[Parameter]) -> SetParametersResult {
        let mut next = self.set.clone();
        let mut runtime = Vec::new();
        for p in params {
            match self.check(&next, p) {
                Ok((n, r)) => {
                    next = n;
                    runtime.extend(r);
                }
                Err(reason) => {
                    return SetParametersResult {
                        successful: false,
                        reason,
                    }
                }
            }
        }
        self.adopt((next, None));
        for r in runtime {
            let set = self.set.clone();
            self.adopt((set, Some(r)));
        }
        SetParametersResult {
            successful: true,
            reason: String::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    const YAML: &str = "# the node
/**:
  ros__parameters:
    # How often the loop runs,
    # in Hz (range 10..500).
    rate_hz: 100.0
    name: \"arm\"                # a name
    priority: 70                # SCHED_FIFO priority (range 1..99)
    gains:                      # per joint
      stiffness: [1.0, 2.0]
      damping: [0.5, 0.5]       # N m s/rad
    modes: []
";

    #[derive(Debug, Clone, Deserialize, PartialEq)]
    #[serde(deny_unknown_fields)]
    struct Gains {
        stiffness: Vec<f64>,
        damping: Vec<f64>,
    }

    #[derive(Debug, Clone, Deserialize, PartialEq)]
    #[serde(deny_unknown_fields)]
    struct P {
        rate_hz: f64,
        name: String,
        priority: i64,
        gains: Gains,
        modes: Vec<String>,
    }

    impl NodeParams for P {
        type Built = ();

        fn validate(&self) -> Result<(), ParamError> {
            if self.gains.stiffness.len() != 2 {
                return Err(ParamError::Invalid {
                    name: "gains.stiffness".into(),
                    origin: "the merged parameters".into(),
                    message: "needs 2 values".into(),
                });
            }
            crate::check_range("rate_hz", self.rate_hz, 10.0, 500.0)
        }
    }

    fn live() -> LiveParams<P> {
        let mut set = ParamSet::new();
        set.add_yaml(YAML, Origin::Defaults("t.yaml".into()), "/n")
            .unwrap();
        let p: P = set.resolve().unwrap();
        LiveParams::new(
            set,
            docs_from_yaml(YAML),
            &["gains.", "rate_hz", "modes"],
            p,
        )
        .with_fixed("use_sim_time", Value::Bool(false))
        .with_runtime(
            "log_level",
            RuntimeParam {
                value: Value::String("info".into()),
                check: |v| match v.as_str() {
                    Some("info" | "debug") => Ok(()),
                    _ => Err("log level: expected info or debug".into()),
                },
                apply: |v| APPLIED.with(|a| a.borrow_mut().push(v.as_str().unwrap().to_string())),
            },
        )
    }

    thread_local! {
        static APPLIED: std::cell::RefCell<Vec<String>> = const { std::cell::RefCell::new(Vec::new()) };
    }

    fn names(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    fn param(name: &str, v: Value) -> Parameter {
        Parameter {
            name: name.into(),
            value: to_msg(&v),
        }
    }

    #[test]
    fn comments_above_and_after_a_key_describe_it_with_its_range() {
        let d = docs_from_yaml(YAML);
        assert_eq!(
            d["rate_hz"].description,
            "How often the loop runs, in Hz (range 10..500)."
        );
        assert_eq!(d["rate_hz"].range, Some((10.0, 500.0)));
        assert_eq!(d["name"].description, "a name");
        assert_eq!(d["priority"].range, Some((1.0, 99.0)));
        assert_eq!(d["gains"].description, "per joint");
        assert_eq!(d["gains.damping"].description, "N m s/rad");
        assert!(!d.contains_key("gains.stiffness"));
    }

    #[test]
    fn values_types_and_descriptors_are_rclcpps() {
        let l = live();
        let v = l.get(&names(&[
            "rate_hz",
            "priority",
            "gains.stiffness",
            "name",
            "modes",
        ]));
        assert_eq!(v[0].r#type, ParameterType::PARAMETER_DOUBLE);
        assert_eq!(v[0].double_value, 100.0);
        assert_eq!(
            (v[1].r#type, v[1].integer_value),
            (ParameterType::PARAMETER_INTEGER, 70)
        );
        assert_eq!(v[2].double_array_value, vec![1.0, 2.0]);
        assert_eq!(v[3].string_value, "arm");
        assert_eq!(v[4].r#type, ParameterType::PARAMETER_STRING_ARRAY);
        assert!(l.get(&names(&["rate_hz", "nope"])).is_empty());
        let d = l.describe(&names(&["priority", "gains.stiffness", "rate_hz"]));
        assert!(d[0].read_only && d[0].integer_range[0].to_value == 99);
        assert!(!d[1].read_only);
        assert_eq!(d[1].description, "per joint"); // the group's
        assert_eq!(d[2].floating_point_range[0].from_value, 10.0);
        let list = l.list(&[], 0);
        assert_eq!(list.names.len(), 8);
        assert_eq!(
            l.get(&names(&["use_sim_time"]))[0].r#type,
            ParameterType::PARAMETER_BOOL
        );
        assert_eq!(list.prefixes, vec!["gains".to_string()]);
        assert_eq!(l.list(&names(&["gains"]), 1).names.len(), 2);
        assert_eq!(l.list(&[], 1).names.len(), 6);
    }

    #[test]
    fn a_set_takes_effect_only_when_it_validates_as_at_start_up() {
        let mut l = live();
        let (r, changed) = l.set(&[
            param(
                "gains.stiffness",
                serde_yaml_ng::from_str("[3.0, 4.0]").unwrap(),
            ),
            param("name", Value::String("other".into())),
            param("rate_hz", Value::Number(2.into())),
            param("rate_hz", Value::Number(Number::from(900.0))),
            param("gains.damping", serde_yaml_ng::from_str("[1.0]").unwrap()),
            param("gains.stiffness", serde_yaml_ng::from_str("[1.0]").unwrap()),
            param("missing", Value::Bool(true)),
            param("modes", serde_yaml_ng::from_str("['a']").unwrap()),
            param("use_sim_time", Value::Bool(true)),
            param("log_level", Value::String("loud".into())),
            param("log_level", Value::String("debug".into())),
        ]);
        assert!(r[0].successful);
        assert_eq!(l.current().gains.stiffness, vec![3.0, 4.0]);
        assert_eq!(
            r[1].reason,
            "parameter 'name' cannot be set because it is read-only"
        );
        assert!(r[2].reason.starts_with("Wrong parameter type, parameter {rate_hz} is of type {double}, setting it to {integer}"), "{}", r[2].reason);
        assert!(
            r[3].reason.contains("floating point range"),
            "{}",
            r[3].reason
        );
        assert!(r[4].successful, "damping has no length check");
        assert!(r[5].reason.contains("needs 2 values"), "{}", r[5].reason);
        assert_eq!(
            r[6].reason,
            "parameter 'missing' cannot be set because it was not declared"
        );
        assert!(r[7].successful, "an empty list takes any list type");
        assert!(r[8].reason.contains("read-only"), "{}", r[8].reason);
        assert_eq!(r[9].reason, "log level: expected info or debug");
        assert!(r[10].successful);
        assert_eq!(
            APPLIED.with(|a| a.borrow().clone()),
            vec!["debug".to_string()]
        );
        assert_eq!(l.get(&names(&["log_level"]))[0].string_value, "debug");
        assert_eq!(changed.len(), 4);
        assert_eq!(l.current().modes, vec!["a".to_string()]);
        // Atomically: one bad value and nothing changes.
        let r = l.set_atomically(&[
            param(
                "gains.damping",
                serde_yaml_ng::from_str("[9.0, 9.0]").unwrap(),
            ),
            param("rate_hz", Value::Number(Number::from(5.0))),
        ]);
        assert!(!r.successful);
        assert_eq!(l.current().gains.damping, vec![1.0]);
    }
}

//! Foxglove's parameter panel over ROS 2 parameters: names and values between the Foxglove
//! WebSocket protocol (a parameter is `{"name", "value", "type"?}` in JSON) and rcl_interfaces.
//! A name is `NODE.PARAM` with the node's fully qualified name (`/agree_impedance_player.
//! stiffness`), as foxglove_bridge names them. What a set means is the node's to decide: the view
//! carries the value to `~/set_parameters`, the same service `ros2 param set` calls, and the
//! node's answer back.

use agree_msgs::rcl_interfaces::msg::{Parameter, ParameterType, ParameterValue};
use serde_json::{json, Value};

/// `NODE.PARAM` from a node's fully qualified name and a parameter's.
pub fn panel_name(node: &str, param: &str) -> String {
    format!("{node}.{param}")
}

/// The node and the parameter of a panel name: the node ends at the first `.` after its last
/// `/` (node names hold no dots; parameter names may, `trajectory.max_velocity`).
pub fn split_name(name: &str) -> Option<(&str, &str)> {
    let slash = name.rfind('/')?;
    let dot = slash + name[slash..].find('.')?;
    let (node, param) = (&name[..dot], &name[dot + 1..]);
    (node.len() > 1 && !param.is_empty()).then_some((node, param))
}

/// A ROS 2 value as the protocol's JSON parameter; `None` for an unset one, which the protocol
/// does not carry. Doubles carry the `float64` hint, so that 2.0 stays a double in the panel
/// and comes back as one.
pub fn to_panel(name: &str, v: &ParameterValue) -> Option<Value> {
    let (value, hint) = match v.r#type {
        ParameterType::PARAMETER_BOOL => (json!(v.bool_value), None),
        ParameterType::PARAMETER_INTEGER => (json!(v.integer_value), None),
        ParameterType::PARAMETER_DOUBLE => (json!(v.double_value), Some("float64")),
        ParameterType::PARAMETER_STRING => (json!(v.string_value), None),
        // Shown as numbers; the suite's parameters come from YAML and hold no bytes.
        ParameterType::PARAMETER_BYTE_ARRAY => (json!(v.byte_array_value), None),
        ParameterType::PARAMETER_BOOL_ARRAY => (json!(v.bool_array_value), None),
        ParameterType::PARAMETER_INTEGER_ARRAY => (json!(v.integer_array_value), None),
        ParameterType::PARAMETER_DOUBLE_ARRAY => {
            (json!(v.double_array_value), Some("float64_array"))
        }
        ParameterType::PARAMETER_STRING_ARRAY => (json!(v.string_array_value), None),
        _ => return None,
    };
    let mut p = json!({ "name": name, "value": value });
    if let Some(hint) = hint {
        p["type"] = json!(hint);
    }
    Some(p)
}

/// Why a value from the panel is no ROS 2 parameter value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{name}: {why}")]
pub struct PanelError {
    pub name: String,
    pub why: String,
}

/// A parameter from the panel (the protocol's JSON) as the ROS 2 parameter a `ros2 param set`
/// would send: a whole number is an integer unless hinted `float64`; an array takes the type
/// its elements share. `current` (the node's type for the parameter, if known) decides only what
/// the value leaves open: an empty array.
pub fn from_panel(p: &Value, current: Option<u8>) -> Result<Parameter, PanelError> {
    let name = p["name"].as_str().unwrap_or_default().to_string();
    let fail = |why: String| PanelError {
        name: name.clone(),
        why,
    };
    if name.is_empty() {
        return Err(fail("a parameter without a name".into()));
    }
    let hint = p.get("type").and_then(Value::as_str);
    let value = p.get("value").unwrap_or(&Value::Null);
    let mut v = ParameterValue::default();
    match (value, hint) {
        (_, Some("byte_array")) => {
            return Err(fail(
                "byte-array parameters are not set from the view".into(),
            ))
        }
        // Unset: the node decides whether it may be (the suite's refuse).
        (Value::Null, _) => v.r#type = ParameterType::PARAMETER_NOT_SET,
        (Value::Bool(b), _) => {
            v.r#type = ParameterType::PARAMETER_BOOL;
            v.bool_value = *b;
        }
        (Value::Number(n), h) => match n.as_i64() {
            Some(i) if h != Some("float64") => {
                v.r#type = ParameterType::PARAMETER_INTEGER;
                v.integer_value = i;
            }
            _ => {
                v.r#type = ParameterType::PARAMETER_DOUBLE;
                v.double_value = n
                    .as_f64()
                    .ok_or_else(|| fail(format!("{n} is no number")))?;
            }
        },
        (Value::String(s), _) => {
            v.r#type = ParameterType::PARAMETER_STRING;
            v.string_value = s.clone();
        }
        (Value::Array(items), h) => array(&mut v, items, h, current).map_err(fail)?,
        (Value::Object(_), _) => {
            return Err(fail("a map is no ROS 2 parameter value".into()));
        }
    }
    Ok(Parameter { name, value: v })
}

fn array(
    v: &mut ParameterValue,
    items: &[Value],
    hint: Option<&str>,
    current: Option<u8>,
) -> Result<(), String> {
    let all = |f: fn(&Value) -> bool| items.iter().all(f);
    let empty_as = current.filter(|t| {
        [
            ParameterType::PARAMETER_BOOL_ARRAY,
            ParameterType::PARAMETER_INTEGER_ARRAY,
            ParameterType::PARAMETER_DOUBLE_ARRAY,
            ParameterType::PARAMETER_STRING_ARRAY,
        ]
        .contains(t)
    });
    v.r#type = if items.is_empty() {
        empty_as.ok_or("an empty array of a parameter whose type is not known")?
    } else if hint == Some("float64_array") && all(Value::is_number) {
        ParameterType::PARAMETER_DOUBLE_ARRAY
    } else if all(Value::is_boolean) {
        ParameterType::PARAMETER_BOOL_ARRAY
    } else if all(Value::is_i64) {
        ParameterType::PARAMETER_INTEGER_ARRAY
    } else if all(Value::is_number) {
        ParameterType::PARAMETER_DOUBLE_ARRAY
    } else if all(Value::is_string) {
        ParameterType::PARAMETER_STRING_ARRAY
    } else {
        return Err("an array of mixed types is no ROS 2 parameter value".into());
    };
    match v.r#type {
        ParameterType::PARAMETER_BOOL_ARRAY => {
            v.bool_array_value = items.iter().filter_map(Value::as_bool).collect()
        }
        ParameterType::PARAMETER_INTEGER_ARRAY => {
            v.integer_array_value = items.iter().filter_map(Value::as_i64).collect()
        }
        ParameterType::PARAMETER_DOUBLE_ARRAY => {
            v.double_array_value = items.iter().filter_map(Value::as_f64).collect()
        }
        _ => {
            v.string_array_value = items
                .iter()
                .filter_map(|s| s.as_str().map(String::from))
                .collect()
        }
    }
    Ok(())
}

/// Panel names grouped by node, in the order first named: one request per node.
pub fn by_node(names: &[String]) -> Vec<(String, Vec<String>)> {
    let mut out: Vec<(String, Vec<String>)> = Vec::new();
    for (node, param) in names.iter().filter_map(|n| split_name(n)) {
        match out.iter_mut().find(|(n, _)| n == node) {
            Some((_, params)) => params.push(param.to_string()),
            None => out.push((node.to_string(), vec![param.to_string()])),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn double(x: f64) -> ParameterValue {
        ParameterValue {
            r#type: ParameterType::PARAMETER_DOUBLE,
            double_value: x,
            ..Default::default()
        }
    }

    #[test]
    fn names_are_node_dot_parameter() {
        assert_eq!(
            split_name("/agree_impedance_player.trajectory.max_velocity"),
            Some(("/agree_impedance_player", "trajectory.max_velocity"))
        );
        assert_eq!(
            split_name("/clinic/agree_recorder.rate_hz"),
            Some(("/clinic/agree_recorder", "rate_hz"))
        );
        for bad in ["stiffness", "/agree_view", "/.x", "/agree_view."] {
            assert_eq!(split_name(bad), None, "{bad}");
        }
        let n = panel_name("/agree_exo_sim", "use_sim_time");
        assert_eq!(split_name(&n), Some(("/agree_exo_sim", "use_sim_time")));
        assert_eq!(
            by_node(&["/a.x".into(), "/b.y".into(), "/a.z".into(), "junk".into()]),
            vec![
                ("/a".to_string(), vec!["x".to_string(), "z".to_string()]),
                ("/b".to_string(), vec!["y".to_string()])
            ]
        );
    }

    #[test]
    fn a_double_keeps_its_type_there_and_back() {
        let p = to_panel("/n.k", &double(2.0)).unwrap();
        assert_eq!(p, json!({"name": "/n.k", "value": 2.0, "type": "float64"}));
        // The panel sends a whole number with the hint it was given.
        let back = from_panel(
            &json!({"name": "/n.k", "value": 2, "type": "float64"}),
            None,
        );
        assert_eq!(back.unwrap().value, double(2.0));
        // Without the hint a whole number is an integer, as `ros2 param set /n k 2` sends it.
        let int = from_panel(&json!({"name": "/n.k", "value": 2}), None).unwrap();
        assert_eq!(int.value.r#type, ParameterType::PARAMETER_INTEGER);
        assert_eq!(int.value.integer_value, 2);
    }

    #[test]
    fn every_ros_type_reaches_the_panel_and_returns() {
        let mut values = vec![double(-0.5)];
        let mut v = ParameterValue {
            r#type: ParameterType::PARAMETER_BOOL,
            bool_value: true,
            ..Default::default()
        };
        values.push(v);
        v = ParameterValue {
            r#type: ParameterType::PARAMETER_INTEGER,
            integer_value: -7,
            ..Default::default()
        };
        values.push(v);
        v = ParameterValue {
            r#type: ParameterType::PARAMETER_STRING,
            string_value: "info".into(),
            ..Default::default()
        };
        values.push(v);
        v = ParameterValue {
            r#type: ParameterType::PARAMETER_DOUBLE_ARRAY,
            double_array_value: vec![1.0, 2.5],
            ..Default::default()
        };
        values.push(v);
        v = ParameterValue {
            r#type: ParameterType::PARAMETER_INTEGER_ARRAY,
            integer_array_value: vec![1, 2],
            ..Default::default()
        };
        values.push(v);
        v = ParameterValue {
            r#type: ParameterType::PARAMETER_STRING_ARRAY,
            string_array_value: vec!["a".into()],
            ..Default::default()
        };
        values.push(v);
        v = ParameterValue {
            r#type: ParameterType::PARAMETER_BOOL_ARRAY,
            bool_array_value: vec![false, true],
            ..Default::default()
        };
        values.push(v);
        for value in values {
            let p = to_panel("/n.p", &value).expect("set");
            let back = from_panel(&p, Some(value.r#type)).expect("valid");
            assert_eq!((back.name.as_str(), &back.value), ("/n.p", &value), "{p}");
        }
        assert_eq!(to_panel("/n.p", &ParameterValue::default()), None);
    }

    #[test]
    fn what_no_parameter_holds_is_refused_naming_it() {
        for (p, why) in [
            (json!({"name": "/n.m", "value": {"a": 1}}), "map"),
            (json!({"name": "/n.m", "value": [1, "a"]}), "mixed"),
            (json!({"name": "/n.m", "value": []}), "empty array"),
            (
                json!({"name": "/n.m", "value": "AAE=", "type": "byte_array"}),
                "byte",
            ),
            (json!({"value": 1}), "without a name"),
        ] {
            let e = from_panel(&p, None).unwrap_err();
            assert!(e.to_string().contains(why), "{p}: {e}");
        }
        let e = from_panel(&json!({"name": "/n.m", "value": 1}), None).unwrap();
        assert_eq!(e.name, "/n.m");
        // An empty array takes the parameter's own array type.
        let empty = from_panel(
            &json!({"name": "/n.m", "value": []}),
            Some(ParameterType::PARAMETER_DOUBLE_ARRAY),
        )
        .unwrap();
        assert_eq!(empty.value.r#type, ParameterType::PARAMETER_DOUBLE_ARRAY);
        // A double array whose elements happen to be whole, with its hint.
        let whole = from_panel(
            &json!({"name": "/n.m", "value": [1, 2], "type": "float64_array"}),
            None,
        )
        .unwrap();
        assert_eq!(whole.value.double_array_value, vec![1.0, 2.0]);
    }
}

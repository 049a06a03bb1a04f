//! `msgs/README.md`'s topic table is the topic contract of `msgs/src/topics.rs`: the same topics,
//! each with the contract's ROS type, and QoS words that say the contract's QoS ("latched" rows
//! exactly the transient-local topics, "best effort" rows exactly the best-effort ones).

use agree_msgs::qos::QosSpec;
use agree_msgs::topics::contract;
use std::collections::{BTreeMap, BTreeSet};

const README: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/README.md");
const HEADER: &str = "| topic | type | QoS | from -> to |";

/// One row of the table: `| `/name` | `pkg/msg/Type` | qos text | from -> to |`.
#[derive(Debug)]
struct Row {
    line: usize,
    ros_type: String,
    qos: String,
}

/// The table's rows by topic name. A malformed or repeated row is a problem, not a panic, so
/// every fault of the table is named at once.
fn table(text: &str, problems: &mut Vec<String>) -> BTreeMap<String, Row> {
    let mut lines = text.lines().enumerate();
    if !lines.any(|(_, l)| l.trim() == HEADER) {
        problems.push(format!(
            "{README} has no topic table (no header line `{HEADER}`)"
        ));
        return BTreeMap::new();
    }
    let mut rows: BTreeMap<String, Row> = BTreeMap::new();
    for (i, line) in lines {
        let line_no = i + 1;
        let line = line.trim();
        if !line.starts_with('|') {
            break; // the end of the table
        }
        if line.starts_with("|---") {
            continue;
        }
        let inner = line.trim_start_matches('|').trim_end_matches('|');
        let cells: Vec<&str> = inner.split('|').map(str::trim).collect();
        if cells.len() != 4 {
            problems.push(format!(
                "README line {line_no}: {} cells, expected 4 (topic | type | QoS | from -> to): {line}",
                cells.len()
            ));
            continue;
        }
        let code = |cell: &str| {
            cell.strip_prefix('`')
                .and_then(|c| c.strip_suffix('`'))
                .map(str::to_string)
        };
        let (Some(name), Some(ros_type)) = (code(cells[0]), code(cells[1])) else {
            problems.push(format!(
                "README line {line_no}: topic and type must be `code`: {line}"
            ));
            continue;
        };
        let parts: Vec<&str> = ros_type.split('/').collect();
        if parts.len() != 3 || parts[1] != "msg" || parts.iter().any(|p| p.is_empty()) {
            problems.push(format!(
                "README line {line_no}: topic {name}: type `{ros_type}` is not pkg/msg/Type"
            ));
        }
        let row = Row {
            line: line_no,
            ros_type,
            qos: cells[2].to_string(),
        };
        if let Some(first) = rows.get(&name) {
            problems.push(format!(
                "topic {name} is listed twice in the README (lines {} and {line_no})",
                first.line
            ));
            continue;
        }
        rows.insert(name, row);
    }
    if rows.is_empty() {
        problems.push(format!("{README}: the topic table has no rows"));
    }
    rows
}

/// What a QoS cell's words say: `default` is rmw_qos_profile_default, `latched` reliable,
/// transient local, keep last 1; explicit words (`reliable`/`best effort`, `volatile`/`transient
/// local`, `keep last N`/`keep all`) override or, without either shorthand, say it all.
fn qos_from_words(text: &str) -> Result<QosSpec, String> {
    let t = text.to_lowercase();
    let latched = t.contains("latched");
    let transient = latched || t.contains("transient local");
    let volatile = t.contains("volatile");
    let best_effort = t.contains("best effort");
    let reliable = t.contains("reliable");
    if transient && volatile {
        return Err("says both volatile and transient local (latched)".into());
    }
    if best_effort && reliable {
        return Err("says both reliable and best effort".into());
    }
    let base = if t.starts_with("default") {
        Some(QosSpec::DEFAULT)
    } else if latched {
        Some(QosSpec::LATCHED)
    } else {
        None
    };
    let depth = if let Some(rest) = t.split("keep last").nth(1) {
        let digits: String = rest
            .trim_start()
            .chars()
            .take_while(char::is_ascii_digit)
            .collect();
        Some(Some(digits.parse::<u32>().map_err(|_| {
            format!("`keep last` without a number in `{text}`")
        })?))
    } else if t.contains("keep all") {
        Some(None)
    } else {
        None
    };
    let depth = match (depth, base) {
        (Some(d), _) => d,
        (None, Some(b)) => b.depth,
        (None, None) => return Err("says no history (keep last N / keep all)".into()),
    };
    let base_reliable = base.is_none_or(|b| b.reliable);
    let base_transient = base.is_some_and(|b| b.transient_local);
    Ok(QosSpec {
        reliable: !best_effort && (reliable || base_reliable),
        transient_local: transient || (!volatile && base_transient),
        depth,
    })
}

fn readme() -> String {
    std::fs::read_to_string(README).unwrap_or_else(|e| panic!("cannot read {README}: {e}"))
}

fn report(what: &str, problems: &[String]) {
    assert!(
        problems.is_empty(),
        "{README}'s topic table does not match {what} of msgs/src/topics.rs (topics::contract()):\n  {}",
        problems.join("\n  ")
    );
}

#[test]
fn table_lists_exactly_the_contract_topics_and_types() {
    let text = readme();
    let mut problems = Vec::new();
    let rows = table(&text, &mut problems);
    let mut contract_names = BTreeSet::new();
    for (name, ros_type, _) in contract() {
        contract_names.insert(name.clone());
        match rows.get(&name) {
            None => problems.push(format!(
                "missing: topic {name} ({ros_type}) is in the contract but not in the README"
            )),
            Some(row) if row.ros_type != ros_type => problems.push(format!(
                "mismatched type: topic {name} is `{}` in the README (line {}) but {ros_type} in the contract",
                row.ros_type, row.line
            )),
            Some(_) => {}
        }
    }
    for (name, row) in &rows {
        if !contract_names.contains(name) {
            problems.push(format!(
                "extra: topic {name} ({}, README line {}) is not in the contract",
                row.ros_type, row.line
            ));
        }
    }
    report("the names and types", &problems);
}

#[test]
fn table_qos_words_say_the_contract_qos() {
    let text = readme();
    let mut problems = Vec::new();
    let rows = table(&text, &mut problems);
    let contract = contract();
    // The two properties a reader relies on most, by name: which topics are latched, which are
    // best effort.
    let said = |word: &str| -> BTreeSet<&str> {
        rows.iter()
            .filter(|(_, r)| r.qos.to_lowercase().contains(word))
            .map(|(n, _)| n.as_str())
            .collect()
    };
    let are = |f: fn(&QosSpec) -> bool| -> BTreeSet<&str> {
        contract
            .iter()
            .filter(|(n, _, q)| f(q) && rows.contains_key(n))
            .map(|(n, _, _)| n.as_str())
            .collect()
    };
    // (the word, which contract topics it means, what they are, what the others are)
    type Check = (
        &'static str,
        fn(&QosSpec) -> bool,
        &'static str,
        &'static str,
    );
    let checks: [Check; 2] = [
        (
            "latched",
            |q| q.transient_local,
            "transient local",
            "not transient local",
        ),
        ("best effort", |q| !q.reliable, "best effort", "reliable"),
    ];
    for (word, has, is, is_not) in checks {
        let (rows_saying, having) = (said(word), are(has));
        for n in having.difference(&rows_saying) {
            problems.push(format!(
                "topic {n} is {is} in the contract but its README row does not say `{word}`"
            ));
        }
        for n in rows_saying.difference(&having) {
            problems.push(format!(
                "topic {n}'s README row says `{word}` but it is {is_not} in the contract"
            ));
        }
    }
    // Then every row's words in full: reliability, durability and history depth.
    for (name, _, qos) in &contract {
        let Some(row) = rows.get(name) else { continue }; // named by the other test
        match qos_from_words(&row.qos) {
            Err(e) => problems.push(format!(
                "topic {name}: README QoS `{}` (line {}) {e}",
                row.qos, row.line
            )),
            Ok(meant) if meant != *qos => problems.push(format!(
                "mismatched QoS: topic {name}: README `{}` (line {}) means {meant:?}, the contract has {qos:?}",
                row.qos, row.line
            )),
            Ok(_) => {}
        }
    }
    report("the QoS", &problems);
}

#[test]
fn qos_words_read_as_rclcpp_profiles() {
    let cases = [
        ("default", QosSpec::DEFAULT),
        (
            "default (reliable, volatile, keep last 10)",
            QosSpec::DEFAULT,
        ),
        ("latched", QosSpec::LATCHED),
        (
            "reliable, transient local (latched), keep last 1",
            QosSpec::LATCHED,
        ),
        (
            "reliable, volatile, keep last 100",
            QosSpec::reliable_stream(100),
        ),
        (
            "best effort, keep last 1",
            QosSpec {
                reliable: false,
                transient_local: false,
                depth: Some(1),
            },
        ),
    ];
    for (words, spec) in cases {
        assert_eq!(qos_from_words(words), Ok(spec), "{words}");
    }
    assert!(qos_from_words("reliable, volatile").is_err()); // no history
    assert!(qos_from_words("latched, volatile").is_err());
    assert!(qos_from_words("reliable, best effort, keep last 1").is_err());
}

//! Regenerated results against the committed ones, within a stated tolerance: the same
//! numbers on another processor or compiler may differ in their last bits, so floats
//! agree when they are within [`RELATIVE`] of each other, and everything else (counts,
//! names, flags) exactly.

use serde_json::Value;

/// Relative tolerance on a float field.
pub const RELATIVE: f64 = 1e-6;

/// Absolute tolerance on a float field near zero.
pub const ABSOLUTE: f64 = 1e-12;

/// Where `now` and `then` differ beyond the tolerance, by JSON path; `None` if nowhere.
pub fn difference(now: &Value, then: &Value) -> Option<String> {
    diff_at("$", now, then)
}

fn diff_at(path: &str, now: &Value, then: &Value) -> Option<String> {
    match (now, then) {
        (Value::Number(a), Value::Number(b)) => {
            if a.is_f64() || b.is_f64() {
                let (x, y) = (a.as_f64()?, b.as_f64()?);
                let close = (x - y).abs() <= RELATIVE * x.abs().max(y.abs()) + ABSOLUTE;
                (!close).then(|| format!("{path}: {x} now, {y} committed"))
            } else {
                (a != b).then(|| format!("{path}: {a} now, {b} committed"))
            }
        }
        (Value::Array(a), Value::Array(b)) => {
            if a.len() != b.len() {
                return Some(format!("{path}: {} items now, {} committed", a.len(), b.len()));
            }
            a.iter()
                .zip(b)
                .enumerate()
                .find_map(|(i, (x, y))| diff_at(&format!("{path}[{i}]"), x, y))
        }
        (Value::Object(a), Value::Object(b)) => {
            if let Some(k) = a
                .keys()
                .chain(b.keys())
                .find(|k| !(a.contains_key(*k) && b.contains_key(*k)))
            {
                return Some(format!("{path}.{k}: present on one side only"));
            }
            a.iter()
                .find_map(|(k, x)| diff_at(&format!("{path}.{k}"), x, &b[k]))
        }
        _ => (now != then).then(|| format!("{path}: {now} now, {then} committed")),
    }
}

/// Panics naming the first difference beyond the tolerance and the command that
/// regenerates the committed file.
pub fn assert_close<A: serde::Serialize, B: serde::Serialize>(now: &A, then: &B, command: &str) {
    let (now, then) = (
        serde_json::to_value(now).expect("serialisable"),
        serde_json::to_value(then).expect("serialisable"),
    );
    if let Some(d) = difference(&now, &then) {
        panic!("{d}: stale beyond the tolerance, run `{command}`");
    }
}

#[test]
fn floats_agree_within_the_tolerance_and_counts_exactly() {
    let v = |s: &str| serde_json::from_str::<Value>(s).unwrap();
    assert!(difference(&v(r#"{"a": 1.0, "n": 3}"#), &v(r#"{"a": 1.0000000001, "n": 3}"#)).is_none());
    assert!(
        difference(&v(r#"{"a": 1.0}"#), &v(r#"{"a": 1.001}"#))
            .unwrap()
            .contains("$.a")
    );
    assert!(difference(&v(r#"{"n": 3}"#), &v(r#"{"n": 4}"#)).is_some());
    assert!(difference(&v(r#"[1.0, 2.0]"#), &v(r#"[1.0]"#)).is_some());
    assert!(difference(&v(r#"{"a": 0.0}"#), &v(r#"{"a": 1e-14}"#)).is_none());
    assert!(difference(&v(r#"{"s": "x"}"#), &v(r#"{"s": "y"}"#)).is_some());
    assert!(difference(&v(r#"{"a": 1}"#), &v(r#"{"b": 1}"#)).is_some());
}

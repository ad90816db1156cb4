//! Hostile input (property test): whatever JSON a client sends to POST /api/sweeps — extreme
//! floats, wrong types, huge arrays, deep nesting, unicode and control characters — the server
//! answers 2xx or 4xx, never 5xx, stays up, and stores a sweep only when it answered 201.
mod common;

use common::*;
use proptest::prelude::*;
use serde_json::{json, Map, Value};
use std::sync::Arc;

fn number() -> impl Strategy<Value = Value> {
    prop_oneof![
        any::<f64>().prop_map(|f| serde_json::Number::from_f64(f).map_or(Value::Null, Value::Number)),
        any::<i64>().prop_map(Value::from),
        Just(json!(1e308)),
        Just(json!(-1e308)),
        Just(json!(5e-324)),
        Just(json!(0)),
        Just(json!(-0.0)),
        (-5.0..25.0f64).prop_map(Value::from),
    ]
}

fn text() -> impl Strategy<Value = String> {
    prop_oneof![
        "[a-z_]{0,12}",
        "\\PC{0,20}",
        Just("\u{0}\u{7}\u{1b}[31m".to_string()),
        Just("é漢字🙂\u{202e}".to_string()),
        Just("x".repeat(300)),
    ]
}

fn leaf() -> impl Strategy<Value = Value> {
    prop_oneof![Just(Value::Null), any::<bool>().prop_map(Value::Bool), number(), text().prop_map(Value::String)]
}

fn value() -> impl Strategy<Value = Value> {
    leaf().prop_recursive(6, 64, 8, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..8).prop_map(Value::Array),
            prop::collection::btree_map(text(), inner, 0..6).prop_map(|m| Value::Object(m.into_iter().collect())),
        ]
    })
}

/// Parameter keys (real and not) with arbitrary values.
fn params() -> impl Strategy<Value = Value> {
    let key = prop_oneof![prop::sample::select(vesicle_lbm::params::KEYS.to_vec()).prop_map(String::from), text(),];
    prop::collection::btree_map(key, prop_oneof![value(), number()], 0..6)
        .prop_map(|m| Value::Object(m.into_iter().collect()))
}

fn body() -> impl Strategy<Value = Value> {
    let axes = prop::collection::btree_map(
        prop::sample::select(vec!["lambda", "ca", "seed", "r0", "collision", "bogus"]).prop_map(String::from),
        prop_oneof![prop::collection::vec(prop_oneof![number(), leaf()], 0..5).prop_map(Value::Array), value()],
        0..3,
    );
    (prop_oneof![text().prop_map(Value::String), value()], params(), axes, value(), value()).prop_map(
        |(name, base, axes, prio, acc)| {
            let mut m = Map::new();
            m.insert("name".into(), name);
            m.insert("base".into(), base);
            m.insert("axes".into(), Value::Object(axes.into_iter().collect()));
            m.insert("priority".into(), prio);
            m.insert("accuracy".into(), acc);
            Value::Object(m)
        },
    )
}

/// A valid small sweep with one key replaced by an arbitrary value (or left alone).
fn near_valid() -> impl Strategy<Value = Value> {
    let keys = prop::sample::select(vec!["lambda", "ca", "swelling", "n_vesicles", "seed", "strain_end", "none"]);
    (keys, prop_oneof![number(), leaf(), value()], prop::collection::vec(0.5..20.0f64, 1..4)).prop_map(
        |(k, v, lambdas)| {
            let mut base = json!({"r0": 6, "confinement": 0.25, "strain_skip": 1, "strain_end": 2});
            if k != "none" {
                base[k] = v;
            }
            json!({"name": "near", "base": base, "axes": {"lambda": lambdas}})
        },
    )
}

#[test]
fn arbitrary_sweep_bodies_never_cause_a_5xx() {
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = test_config(dir.path(), 0); // no workers: only validation and storage
    cfg.max_jobs_per_sweep = 50;
    cfg.max_cells = 200_000;
    let s = spawn_app_with(cfg, Arc::new(rheosweep::worker::SimulationRunner), Some(dir));
    let config = ProptestConfig { cases: 150, failure_persistence: None, ..ProptestConfig::default() };
    let mut runner = proptest::test_runner::TestRunner::new(config);
    let created = std::cell::Cell::new(0u64);
    runner
        .run(&(prop_oneof![body(), near_valid()], any::<bool>()), |(b, dry)| {
            let path = if dry { "/api/sweeps?dry_run=true" } else { "/api/sweeps" };
            let (status, v) = post(&s.url, path, &b);
            prop_assert!((200..500).contains(&status), "status {status} for {b}: {v}");
            if status >= 400 {
                prop_assert!(v["error"].is_string() && v["message"].is_string(), "{v}");
            }
            if status == 201 {
                created.set(created.get() + 1);
            }
            let total = get(&s.url, "/api/sweeps").1["total"].as_u64().unwrap();
            prop_assert_eq!(total, created.get(), "a sweep was stored without a 201");
            Ok(())
        })
        .unwrap();
    assert!(created.get() > 0, "no generated body was valid: the storing path went untested");
    // Raw garbage and nesting deeper than serde's limit are 400s too.
    let deep = format!("{}{}", "[".repeat(10_000), "]".repeat(10_000));
    for raw in ["", "nul", "{\"base\": {\"lambda\": NaN}}", "\u{feff}{}", deep.as_str()] {
        let (st, v) = post_raw(&s.url, "/api/sweeps", raw);
        assert_eq!(st, 400, "{raw:.40}: {v}");
    }
    assert_eq!(get(&s.url, "/health").0, 200);
}

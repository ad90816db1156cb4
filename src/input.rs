//! Parameter objects from users (JSON bodies, TOML/JSON files, `--set key=value`) into the
//! core's `Params`, with every rejection naming its key: unknown keys, wrong types (each key is
//! deserialised on its own so a type error is attributed), and the core's range checks.
use serde_json::{Map, Value};
use std::path::Path;
use vesicle_lbm::params::{ParamError, KEYS};
use vesicle_lbm::Params;

/// How an input is wrong: a wrong type is a malformed request (HTTP 400), a bad value or an
/// unknown key an invalid one (HTTP 422).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fault {
    /// Wrong JSON type or unparsable.
    Malformed,
    /// Out of range, unknown, or impossible.
    Invalid,
}

/// An input error naming its field.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldError {
    /// Dotted path of the field (`base.lambda`, `axes.ca[2]`).
    pub field: String,
    /// What is wrong, with the limit.
    pub message: String,
    /// Malformed or invalid.
    pub fault: Fault,
}

impl FieldError {
    /// A new error.
    pub fn new(field: &str, message: impl Into<String>, fault: Fault) -> Self {
        FieldError { field: field.to_string(), message: message.into(), fault }
    }

    /// From a core range error, with a field prefix.
    pub fn invalid(prefix: &str, e: ParamError) -> Self {
        FieldError { field: format!("{prefix}{}", e.field), message: e.message, fault: Fault::Invalid }
    }
}

/// Accuracy presets: the resolution (and precision) of points that do not set `r0`.
/// Until the run-time-vs-error map of the issue "Speed" exists these are the fixed choices
/// R0 = 10 / 15 / 20 (README "Accuracy").
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Accuracy {
    /// R0 = 10.
    Draft,
    /// R0 = 15.
    Standard,
    /// R0 = 20, the study's resolution.
    Paper,
}

impl Accuracy {
    /// Parses a name.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "draft" => Some(Accuracy::Draft),
            "standard" => Some(Accuracy::Standard),
            "paper" => Some(Accuracy::Paper),
            _ => None,
        }
    }

    /// The resolution R0 it sets.
    pub fn r0(&self) -> f64 {
        match self {
            Accuracy::Draft => 10.0,
            Accuracy::Standard => 15.0,
            Accuracy::Paper => 20.0,
        }
    }

    /// Sets `r0` in `map` unless it is there already.
    pub fn apply(&self, map: &mut Map<String, Value>) {
        map.entry("r0").or_insert(Value::from(self.r0()));
    }
}

/// Parses a parameter object. `prefix` is prepended to field names in errors (e.g. `base.`).
pub fn params_from_map(map: &Map<String, Value>, prefix: &str) -> Result<Params, Vec<ParamError>> {
    params_checked(map, prefix).map_err(|es| es.into_iter().map(|e| ParamError::new(&e.field, e.message)).collect())
}

/// As `params_from_map`, keeping whether each error is a type error or a bad value.
pub fn params_checked(map: &Map<String, Value>, prefix: &str) -> Result<Params, Vec<FieldError>> {
    let mut errors = Vec::new();
    let mut good = Map::new();
    for (k, v) in map {
        let field = format!("{prefix}{k}");
        if !KEYS.contains(&k.as_str()) {
            errors.push(FieldError::new(
                &field,
                format!("unknown parameter (known: {})", KEYS.join(", ")),
                Fault::Invalid,
            ));
            continue;
        }
        let mut one = Map::new();
        one.insert(k.clone(), v.clone());
        match serde_json::from_value::<Params>(Value::Object(one)) {
            Ok(_) => {
                good.insert(k.clone(), v.clone());
            }
            Err(e) => {
                // An unknown variant of an enum key (collision = "mrt") is a bad value, not a type.
                let fault = if v.is_string() && e.to_string().contains("unknown variant") {
                    Fault::Invalid
                } else {
                    Fault::Malformed
                };
                errors.push(FieldError::new(&field, type_message(&e.to_string(), v), fault))
            }
        }
    }
    // Range checks on the keys that parsed, so one answer lists every problem.
    let p: Params = serde_json::from_value(Value::Object(good))
        .map_err(|e| vec![FieldError::new(prefix.trim_end_matches('.'), e.to_string(), Fault::Malformed)])?;
    errors.extend(p.check().into_iter().map(|e| FieldError::invalid(prefix, e)));
    if errors.is_empty() {
        Ok(p)
    } else {
        Err(errors)
    }
}

/// serde's message without its position suffix, plus the offending value.
fn type_message(msg: &str, v: &Value) -> String {
    let m = msg.split(" at line ").next().unwrap_or(msg);
    let shown = v.to_string();
    let shown = if shown.len() > 60 {
        format!("{}…", &shown[..shown.char_indices().nth(57).map_or(shown.len(), |c| c.0)])
    } else {
        shown
    };
    format!("{m} (got {shown})")
}

/// Reads a TOML or JSON file (by extension; JSON if it starts with `{`) into a map.
pub fn load_file(path: &Path) -> anyhow::Result<Map<String, Value>> {
    let text = std::fs::read_to_string(path).map_err(|e| anyhow::anyhow!("cannot read {}: {e}", path.display()))?;
    parse_text(&text, path.extension().and_then(|e| e.to_str()) == Some("json"))
        .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
}

/// Parses TOML (or JSON) text into a map.
pub fn parse_text(text: &str, json: bool) -> anyhow::Result<Map<String, Value>> {
    let v: Value = if json || text.trim_start().starts_with('{') {
        serde_json::from_str(text)?
    } else {
        let t: toml::Value = toml::from_str(text)?;
        serde_json::to_value(t)?
    };
    match v {
        Value::Object(m) => Ok(m),
        _ => anyhow::bail!("expected a table of parameters"),
    }
}

/// Applies `key=value`: the value is read as JSON when it parses (numbers, arrays, true), else
/// as a string (`collision=bgk`).
pub fn apply_set(map: &mut Map<String, Value>, kv: &str) -> Result<(), ParamError> {
    let (k, v) = kv.split_once('=').ok_or_else(|| ParamError::new(kv, "expected key=value (e.g. --set lambda=4)"))?;
    let k = k.trim();
    let v = v.trim();
    let value = serde_json::from_str::<Value>(v).unwrap_or_else(|_| Value::String(v.to_string()));
    map.insert(k.to_string(), value);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn errs(v: Value) -> Vec<ParamError> {
        params_from_map(v.as_object().unwrap(), "base.").unwrap_err()
    }

    #[test]
    fn errors_name_the_field_for_unknown_keys_types_and_ranges() {
        assert_eq!(errs(json!({"lambda": 2, "bogus": 1}))[0].field, "base.bogus");
        assert_eq!(errs(json!({"lambda": "two"}))[0].field, "base.lambda");
        assert!(errs(json!({"lambda": "two"}))[0].message.contains("invalid type"));
        assert_eq!(errs(json!({"lambda": -1}))[0].field, "base.lambda");
        assert_eq!(errs(json!({"collision": "mrt"}))[0].field, "base.collision");
        assert_eq!(errs(json!({"n_vesicles": 1.5}))[0].field, "base.n_vesicles");
        let p = params_from_map(json!({"lambda": 4, "collision": "bgk"}).as_object().unwrap(), "").unwrap();
        assert_eq!(p.lambda, 4.0);
    }

    #[test]
    fn set_reads_json_values_or_strings() {
        let mut m = Map::new();
        apply_set(&mut m, "lambda=4").unwrap();
        apply_set(&mut m, "collision=bgk").unwrap();
        apply_set(&mut m, "snapshots=[1, 2.5]").unwrap();
        let p = params_from_map(&m, "").unwrap();
        assert_eq!((p.lambda, p.snapshots.len()), (4.0, 2));
        assert!(apply_set(&mut m, "lambda").is_err());
    }

    #[test]
    fn toml_and_json_files_parse_alike() {
        let a = parse_text("lambda = 4.0\nkernel = \"peskin3\"\n", false).unwrap();
        let b = parse_text("{\"lambda\": 4.0, \"kernel\": \"peskin3\"}", true).unwrap();
        assert_eq!(params_from_map(&a, "").unwrap(), params_from_map(&b, "").unwrap());
    }
}

//! Type-checked overrides of parameter values: `--set key.path=value` from the command line
//! and the `[profiles.<name>.parameters]` tables of a spec.
//!
//! A value uses TOML value syntax (`1.5`, `"poly6"`, `[1, 2]`, `true`); a bare word is taken
//! as a string where the existing value is a string (`--set kernel=poly6`). The new value must
//! have the type of the value it replaces (an integer may replace a float); the key must
//! already exist. `--set sweep.<group>.<key>=[…]` replaces a sweep list instead, and
//! `--set sweep=<group>,<group>…` runs only the named sweep groups.
//!
//! Entry points: [`Override::parse`], [`locate`], [`set_leaf`], [`lookup`], [`flatten`].

use super::InputError;
use std::path::Path;
use toml::{Table, Value};

/// One `key.path=value` override as given on the command line.
#[derive(Clone, Debug, PartialEq)]
pub struct Override {
    /// Dotted key path (`lattice.h_over_dx`, or `sweep.<group>.<key>`).
    pub path: String,
    /// The value text, in TOML value syntax.
    pub raw: String,
}

impl Override {
    /// Parses `key.path=value`.
    pub fn parse(s: &str) -> Result<Self, String> {
        let (k, v) = s
            .split_once('=')
            .ok_or_else(|| format!("`{s}`: expected key.path=value"))?;
        let k = k.trim();
        if k.is_empty() || k.split('.').any(str::is_empty) {
            return Err(format!("`{s}`: empty key segment"));
        }
        Ok(Self {
            path: k.to_string(),
            raw: v.trim().to_string(),
        })
    }

    /// The value, parsed against the type of `existing`.
    pub fn value(&self, existing: &Value) -> Result<Value, String> {
        parse_value(&self.raw, existing)
    }
}

/// Parses TOML value syntax; falls back to a bare string where a string is expected.
pub fn parse_value(raw: &str, existing: &Value) -> Result<Value, String> {
    let parsed = toml::from_str::<Table>(&format!("v = {raw}"))
        .ok()
        .and_then(|mut t| t.remove("v"));
    match parsed {
        Some(v) => Ok(v),
        None if existing.is_str() => Ok(Value::String(raw.to_string())),
        None => Err(format!(
            "`{raw}` is not a TOML value (expected {})",
            type_name(existing)
        )),
    }
}

/// The TOML type name of a value, for messages.
pub fn type_name(v: &Value) -> &'static str {
    match v {
        Value::String(_) => "a string",
        Value::Integer(_) => "an integer",
        Value::Float(_) => "a float",
        Value::Boolean(_) => "a boolean",
        Value::Datetime(_) => "a datetime",
        Value::Array(_) => "an array",
        Value::Table(_) => "a table",
    }
}

/// `new` converted to the type of `existing`, or an error saying what is expected.
pub fn conform(existing: &Value, new: Value) -> Result<Value, String> {
    match (existing, new) {
        (Value::Float(_), Value::Integer(i)) => Ok(Value::Float(i as f64)),
        (Value::Array(old), Value::Array(new)) => match old.first() {
            Some(proto) => new
                .into_iter()
                .map(|v| conform(proto, v))
                .collect::<Result<Vec<_>, _>>()
                .map(Value::Array),
            None => Ok(Value::Array(new)),
        },
        (e, n) if std::mem::discriminant(e) == std::mem::discriminant(&n) => Ok(n),
        (e, n) => Err(format!(
            "expected {}, got {} `{n}`",
            type_name(e),
            type_name(&n)
        )),
    }
}

/// The value at a dotted path.
pub fn lookup<'t>(table: &'t Table, path: &str) -> Option<&'t Value> {
    let mut parts = path.split('.');
    let mut cur = table.get(parts.next()?)?;
    for p in parts {
        cur = cur.as_table()?.get(p)?;
    }
    Some(cur)
}

/// Every leaf (non-table value) of a table with its dotted path, in table order.
pub fn flatten(table: &Table) -> Vec<(String, Value)> {
    let mut out = Vec::new();
    fn walk(prefix: &str, t: &Table, out: &mut Vec<(String, Value)>) {
        for (k, v) in t {
            let path = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            match v {
                Value::Table(sub) => walk(&path, sub, out),
                other => out.push((path, other.clone())),
            }
        }
    }
    walk("", table, &mut out);
    out
}

/// The existing leaf at `path` (within the table named `section` in messages). Unknown keys
/// and tables are errors that list what exists.
pub fn locate<'t>(
    table: &'t Table,
    path: &str,
    file: &Path,
    section: &str,
) -> Result<&'t Value, InputError> {
    let full = format!("{section}.{path}");
    let parts: Vec<&str> = path.split('.').collect();
    let mut cur = table;
    for (i, part) in parts.iter().enumerate() {
        let Some(slot) = cur.get(*part) else {
            let here = if i == 0 {
                section.to_string()
            } else {
                format!("{section}.{}", parts[..i].join("."))
            };
            let known = cur.keys().cloned().collect::<Vec<_>>().join(", ");
            return Err(InputError::key(
                file,
                &full,
                format!("unknown key; [{here}] has: {known}"),
            ));
        };
        match slot {
            Value::Table(t) if i + 1 == parts.len() => {
                let keys = t.keys().cloned().collect::<Vec<_>>().join(", ");
                return Err(InputError::key(
                    file,
                    &full,
                    format!("is a table; set one of its keys: {keys}"),
                ));
            }
            Value::Table(t) => cur = t,
            leaf if i + 1 == parts.len() => return Ok(leaf),
            other => {
                return Err(InputError::key(
                    file,
                    &full,
                    format!(
                        "`{}` is {}, not a table",
                        parts[..=i].join("."),
                        type_name(other)
                    ),
                ));
            }
        }
    }
    unreachable!("a path has at least one segment")
}

/// Replaces the existing leaf at `path` with `value`, converted to the existing type; errors
/// as [`locate`].
pub fn set_leaf(
    table: &mut Table,
    path: &str,
    value: Value,
    file: &Path,
    section: &str,
) -> Result<(), InputError> {
    let existing = locate(table, path, file, section)?;
    let value = conform(existing, value)
        .map_err(|m| InputError::key(file, format!("{section}.{path}"), m))?;
    let mut parts = path.split('.').peekable();
    let mut cur = table;
    while let Some(part) = parts.next() {
        let slot = cur.get_mut(part).expect("located");
        if parts.peek().is_none() {
            *slot = value;
            return Ok(());
        }
        cur = slot.as_table_mut().expect("located");
    }
    unreachable!("a path has at least one segment")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> Table {
        toml::from_str("kernel = \"poly6\"\nh = 2.0\nn = 3\n[lattice]\nkind = \"square\"\n")
            .unwrap()
    }

    #[test]
    fn set_converts_and_checks_types() {
        let mut t = params();
        let f = Path::new("x.toml");
        set_leaf(&mut t, "h", Value::Integer(3), f, "parameters").unwrap();
        assert_eq!(t["h"], Value::Float(3.0));
        let e = set_leaf(&mut t, "n", Value::Float(1.5), f, "parameters").unwrap_err();
        assert_eq!(e.key.as_deref(), Some("parameters.n"));
        let e = set_leaf(&mut t, "lattice.kindd", Value::Integer(1), f, "parameters").unwrap_err();
        assert!(e.message.contains("kind"), "{e}");
        let e = set_leaf(&mut t, "lattice", Value::Integer(1), f, "parameters").unwrap_err();
        assert!(e.message.contains("table"), "{e}");
    }

    #[test]
    fn bare_words_are_strings_only_where_strings_are_expected() {
        let s = Value::String(String::new());
        assert_eq!(
            parse_value("poly6", &s).unwrap(),
            Value::String("poly6".into())
        );
        assert!(parse_value("poly6", &Value::Float(1.0)).is_err());
        assert_eq!(
            parse_value("[1, 2]", &Value::Array(vec![]))
                .unwrap()
                .as_array()
                .unwrap()
                .len(),
            2
        );
    }

    #[test]
    fn override_parse() {
        let o = Override::parse("a.b=1.5").unwrap();
        assert_eq!((o.path.as_str(), o.raw.as_str()), ("a.b", "1.5"));
        assert!(Override::parse("novalue").is_err());
        assert!(Override::parse("a..b=1").is_err());
    }
}

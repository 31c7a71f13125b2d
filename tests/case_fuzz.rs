//! The case loader on generated TOML: a case file with one value replaced by something of
//! another type, out of range, not finite, huge or deeply nested, or with a key added, never
//! panics and is either accepted or refused with a case error naming a key.

use proptest::prelude::*;
use sandquake::case::Case;
use sandquake::Error;
use std::path::Path;

fn base() -> (String, std::path::PathBuf) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases/paper");
    (std::fs::read_to_string(dir.join("case1.toml")).unwrap(), dir)
}

/// The lines of `text` that set a key (`key = value`), as (line index, key).
fn key_lines(text: &str) -> Vec<(usize, String)> {
    text.lines()
        .enumerate()
        .filter_map(|(i, l)| {
            let l = l.trim_start();
            if l.starts_with('#') || l.starts_with('[') {
                return None;
            }
            l.split_once('=').map(|(k, _)| (i, k.trim().to_string()))
        })
        .collect()
}

/// A TOML value that may not fit: wrong types, extremes, non-finite numbers, huge arrays,
/// deep nesting, odd strings.
fn value() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<i64>().prop_map(|v| v.to_string()),
        any::<f64>().prop_map(|v| if v.is_finite() { format!("{v:e}") } else { "nan".into() }),
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("0".to_string()),
        Just("-0.0".to_string()),
        Just("1e308".to_string()),
        Just("-1e-320".to_string()),
        any::<bool>().prop_map(|b| b.to_string()),
        "[a-zA-Z0-9 _./-]{0,12}".prop_map(|s| format!("\"{s}\"")),
        (1usize..5000).prop_map(|n| format!("[{}]", vec!["1.0"; n].join(", "))),
        (1usize..60).prop_map(|d| format!("{}1{}", "[".repeat(d), "]".repeat(d))),
        (1usize..20).prop_map(|d| format!("{}x = 1{}", "{ a = ".repeat(d), " }".repeat(d))),
        Just("{}".to_string()),
        Just("1979-05-27T07:32:00Z".to_string()),
    ]
}

/// Refused, naming `key` (or the TOML syntax, when the value does not parse).
fn refused_naming(text: &str, dir: &Path, key: &str) -> Result<(), TestCaseError> {
    match std::panic::catch_unwind(|| Case::from_toml(text, "generated.toml", dir)) {
        Err(_) => Err(TestCaseError::fail(format!("the loader panicked on:\n{text}"))),
        Ok(Ok(_)) => Err(TestCaseError::fail(format!("`{key}` was accepted:\n{text}"))),
        Ok(Err(Error::Case { key: named, message, .. })) => {
            prop_assert!(named.ends_with(key) || named == "(TOML syntax)", "named `{}` for `{}`: {}", named, key, message);
            Ok(())
        }
        Ok(Err(other)) => Err(TestCaseError::fail(format!("not a case error: {other:?}"))),
    }
}

fn check(text: &str, dir: &Path) -> Result<(), TestCaseError> {
    let outcome = std::panic::catch_unwind(|| Case::from_toml(text, "generated.toml", dir));
    match outcome {
        Err(_) => Err(TestCaseError::fail(format!("the loader panicked on:\n{text}"))),
        Ok(Ok(_)) => Ok(()),
        Ok(Err(Error::Case { file, key, message, .. })) => {
            prop_assert_eq!(file, "generated.toml");
            prop_assert!(!message.is_empty());
            // a key is named (the whole document only when the TOML itself does not parse)
            prop_assert!(!key.is_empty(), "no key named: {}", message);
            Ok(())
        }
        Ok(Err(other)) => Err(TestCaseError::fail(format!("not a case error: {other:?}\n{text}"))),
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn a_replaced_value_is_accepted_or_refused_naming_a_key(pick in any::<prop::sample::Index>(), v in value()) {
        let (text, dir) = base();
        let lines = key_lines(&text);
        let (line, key) = &lines[pick.index(lines.len())];
        let new: Vec<String> = text.lines().enumerate().map(|(i, l)| if i == *line { format!("{key} = {v}") } else { l.to_string() }).collect();
        check(&new.join("\n"), &dir)?;
    }

    #[test]
    fn an_added_key_is_refused_naming_it(section in 0usize..12, key in "[a-z][a-z_]{0,10}", v in value()) {
        let (text, dir) = base();
        let headers: Vec<usize> = text.lines().enumerate().filter(|(_, l)| l.starts_with('[')).map(|(i, _)| i).collect();
        let at = headers[section % headers.len()];
        let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
        lines.insert(at + 1, format!("{key}_zz = {v}"));
        refused_naming(&lines.join("\n"), &dir, &format!("{key}_zz"))?;
    }
}

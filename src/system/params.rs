//! A system's parameter table (`[model.params]`) with the fewest lines:
//! [`model_params!`](crate::model_params) declares the struct with its
//! defaults (serde with `deny_unknown_fields` and `default`: a scenario
//! gives only the keys it changes, a typo is an error naming the key), and
//! [`ParamChecks`] states each condition in one line, with an error that
//! names the key (`model.params.d_max`), its value and the reason — the
//! error [`super::System::design`] returns.

use super::ParamInvalid;
use serde::Serialize;

/// The table as TOML values, so a check can name the value by its key.
#[derive(Debug, Clone)]
pub struct ParamChecks {
    table: toml::Table,
}

/// `Err` naming `model.params.KEY`, `value` and `reason` unless `ok`.
pub fn require(
    ok: bool,
    key: &str,
    value: impl std::fmt::Display,
    reason: impl std::fmt::Display,
) -> Result<(), ParamInvalid> {
    if ok {
        return Ok(());
    }
    Err(ParamInvalid {
        key: format!("model.params.{key}"),
        value: value.to_string(),
        reason: reason.to_string(),
    })
}

/// Every `(key, value)` finite and `> 0`.
pub fn require_positive(values: &[(&str, f64)]) -> Result<(), ParamInvalid> {
    for &(key, value) in values {
        require(
            value.is_finite() && value > 0.0,
            key,
            value,
            "must be finite and > 0",
        )?;
    }
    Ok(())
}

impl ParamChecks {
    /// The checks of `params` (a struct of [`model_params!`](crate::model_params)
    /// or any serde struct of numbers, strings and booleans).
    pub fn new(params: &impl Serialize) -> Self {
        Self {
            table: toml::Table::try_from(params).unwrap_or_default(),
        }
    }

    /// The value of `key` as written in a table (`0.25`, `"corrected"`).
    fn value(&self, key: &str) -> String {
        self.table
            .get(key)
            .map_or_else(|| "(no such key)".into(), |v| v.to_string())
    }

    /// `Err` naming `key`, its value and `reason` unless `ok`. In `reason`,
    /// `{other_key}` is replaced by that key's value
    /// (`"must be < u_max = {u_max}"`).
    pub fn require(&self, key: &str, ok: bool, reason: &str) -> Result<(), ParamInvalid> {
        let mut text = reason.to_string();
        for (other, value) in &self.table {
            text = text.replace(&format!("{{{other}}}"), &value.to_string());
        }
        require(ok, key, self.value(key), text)
    }

    /// Every key in `keys` is a finite number `> 0`.
    pub fn positive(&self, keys: &[&str]) -> Result<(), ParamInvalid> {
        for key in keys {
            let value = match self.table.get(*key) {
                Some(toml::Value::Float(value)) => *value,
                Some(toml::Value::Integer(value)) => *value as f64,
                _ => f64::NAN,
            };
            self.require(
                key,
                value.is_finite() && value > 0.0,
                "must be finite and > 0",
            )?;
        }
        Ok(())
    }
}

/// Declares a parameter table: the struct (every field `pub`, serde with
/// `deny_unknown_fields` and `default`, `Debug`, `Clone`, `PartialEq`)
/// and its `Default` from the values after `=`. Attributes and doc
/// comments pass through (add `#[derive(Copy)]` for a table of numbers).
///
/// ```
/// minmax_mpc::model_params! {
///     /// The table of a system.
///     #[derive(Copy)]
///     pub struct Params {
///         /// The control bound.
///         u_max: f64 = 1.0,
///         /// Intervals of the prediction.
///         steps: usize = 60,
///     }
/// }
/// let params: Params = toml::from_str("u_max = 2.0").unwrap();
/// assert_eq!((params.u_max, params.steps), (2.0, 60));
/// assert!(toml::from_str::<Params>("u_maxx = 2.0").unwrap_err().to_string().contains("u_maxx"));
/// ```
#[macro_export]
macro_rules! model_params {
    (
        $(#[$meta:meta])*
        $vis:vis struct $name:ident {
            $( $(#[$field_meta:meta])* $field:ident : $ty:ty = $default:expr ),* $(,)?
        }
    ) => {
        $(#[$meta])*
        #[derive(
            Debug,
            Clone,
            PartialEq,
            $crate::__private::serde::Serialize,
            $crate::__private::serde::Deserialize
        )]
        #[serde(crate = "minmax_mpc::__private::serde", deny_unknown_fields, default)]
        $vis struct $name {
            $( $(#[$field_meta])* pub $field: $ty, )*
        }
        impl ::core::default::Default for $name {
            fn default() -> Self {
                Self { $( $field: $default, )* }
            }
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Serialize)]
    struct Table {
        u_max: f64,
        d_max: f64,
        steps: usize,
    }

    #[test]
    fn a_failed_check_names_the_key_its_value_and_the_other_keys_values() {
        let table = Table {
            u_max: 1.0,
            d_max: 1.5,
            steps: 0,
        };
        let checks = ParamChecks::new(&table);
        let error = checks
            .require(
                "d_max",
                table.d_max < table.u_max,
                "must be < u_max = {u_max}",
            )
            .unwrap_err();
        assert_eq!(
            error.to_string(),
            "model.params.d_max = 1.5: must be < u_max = 1.0"
        );
        assert!(checks.require("d_max", true, "").is_ok());
        let error = checks.positive(&["u_max", "steps"]).unwrap_err();
        assert_eq!(error.key, "model.params.steps");
        assert_eq!(error.value, "0");
        assert!(checks.positive(&["u_max"]).is_ok());
        assert_eq!(
            require_positive(&[("delta", -1.0)])
                .unwrap_err()
                .to_string(),
            "model.params.delta = -1: must be finite and > 0"
        );
    }
}

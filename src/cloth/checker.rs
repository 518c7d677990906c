//! The errors a spec can have, each naming its field path, the value and
//! the rule, and the [`Checker`] that collects them with the common checks
//! (ranges, signs, vectors). Validation of each spec section uses it
//! (`params.rs`, `contact/contact_check.rs`, the study spec).

use std::fmt;

/// Largest accepted magnitude of dimensional inputs (mass, stiffness, ...).
pub const MAX_MAGNITUDE: f64 = 1e9;

/// One thing wrong with a spec.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct FieldError {
    /// Dotted path of the field, e.g. `grid.nx` or `pins.points[2]`.
    pub field: String,
    /// What is wrong, with the rule and the value found.
    pub message: String,
}

impl fmt::Display for FieldError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.field, self.message)
    }
}

/// Everything wrong with a spec (at least one entry).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub struct SpecError {
    /// The problems, in the order of the spec's fields.
    pub errors: Vec<FieldError>,
    /// The text is not JSON at all (as opposed to JSON that breaks a rule).
    pub syntax: bool,
}

impl SpecError {
    /// A single problem at `field`.
    pub fn one(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            errors: vec![FieldError {
                field: field.into(),
                message: message.into(),
            }],
            syntax: false,
        }
    }

    /// Mark the text as not JSON at all.
    pub fn syntax(mut self) -> Self {
        self.syntax = true;
        self
    }

    /// The first problem (the one to show when there is room for one).
    pub fn first(&self) -> &FieldError {
        &self.errors[0]
    }
}

impl fmt::Display for SpecError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (n, e) in self.errors.iter().enumerate() {
            if n > 0 {
                writeln!(f)?;
            }
            write!(f, "{e}")?;
        }
        Ok(())
    }
}

/// Collects the errors of one spec, with checks that name the field.
#[derive(Debug, Default)]
pub(crate) struct Checker {
    pub(crate) errors: Vec<FieldError>,
}

impl Checker {
    pub(crate) fn fail(&mut self, field: impl Into<String>, message: impl Into<String>) {
        self.errors.push(FieldError {
            field: field.into(),
            message: message.into(),
        });
    }

    /// No error recorded at this field or below it.
    pub(crate) fn ok_at(&self, field: &str) -> bool {
        !self.errors.iter().any(|e| {
            e.field == field
                || e.field
                    .strip_prefix(field)
                    .is_some_and(|rest| rest.starts_with('.') || rest.starts_with('['))
        })
    }

    pub(crate) fn int_range(&mut self, field: &str, value: u64, lo: u64, hi: u64) {
        if value < lo || value > hi {
            self.fail(field, format!("must be between {lo} and {hi}, got {value}"));
        }
    }

    pub(crate) fn positive(&mut self, field: &str, value: f64) {
        if !value.is_finite() {
            self.fail(field, format!("must be a finite number, got {value}"));
        } else if value <= 0.0 {
            self.fail(field, format!("must be greater than 0, got {value}"));
        } else if value > MAX_MAGNITUDE {
            self.fail(
                field,
                format!("must be at most {MAX_MAGNITUDE:e}, got {value:e}"),
            );
        }
    }

    pub(crate) fn non_negative(&mut self, field: &str, value: f64) {
        if !value.is_finite() {
            self.fail(field, format!("must be a finite number, got {value}"));
        } else if value < 0.0 {
            self.fail(field, format!("must be 0 or more, got {value}"));
        } else if value > MAX_MAGNITUDE {
            self.fail(
                field,
                format!("must be at most {MAX_MAGNITUDE:e}, got {value:e}"),
            );
        }
    }

    pub(crate) fn vector(&mut self, field: &str, value: [f64; 3]) {
        for (axis, v) in value.iter().enumerate() {
            if !v.is_finite() {
                self.fail(
                    format!("{field}[{axis}]"),
                    format!("must be a finite number, got {v}"),
                );
            } else if v.abs() > MAX_MAGNITUDE {
                self.fail(
                    format!("{field}[{axis}]"),
                    format!("must be within +-{MAX_MAGNITUDE:e}, got {v:e}"),
                );
            }
        }
    }

    /// A number in `(0, hi]`.
    pub(crate) fn in_range(&mut self, field: &str, value: f64, hi: f64) {
        if !value.is_finite() {
            self.fail(field, format!("must be a finite number, got {value}"));
        } else if value <= 0.0 || value > hi {
            self.fail(
                field,
                format!("must be greater than 0 and at most {hi}, got {value}"),
            );
        }
    }
}

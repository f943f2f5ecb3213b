//! One error type for everything a caller can get wrong.

use std::fmt;

/// A rejected parameter or input: which field, and what was wrong with it.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamError {
    /// The offending field, named as in the public API (e.g. `"mass"`, `"lost"`).
    pub field: &'static str,
    /// What was expected and what was given.
    pub message: String,
    /// The request needs more memory than the cap allows or the allocator gives
    /// ([`ParamError::out_of_memory`]); the bindings raise `MemoryError` for it.
    memory: bool,
}

impl ParamError {
    pub fn new(field: &'static str, message: impl Into<String>) -> Self {
        ParamError { field, message: message.into(), memory: false }
    }

    /// A request that needs more memory than allowed (the cap) or available (a failed
    /// allocation): nothing was allocated or changed.
    pub fn out_of_memory(field: &'static str, message: impl Into<String>) -> Self {
        ParamError { field, message: message.into(), memory: true }
    }

    /// Whether this is an [`ParamError::out_of_memory`] error.
    pub fn is_out_of_memory(&self) -> bool {
        self.memory
    }
}

/// Up to three of `known` closest to `name` by edit distance (Levenshtein, at most
/// max(2, len / 3) edits, or one containing the other), closest first: the "did you mean" of
/// a misspelt name.
pub fn closest<'a>(name: &str, known: &[&'a str]) -> Vec<&'a str> {
    let lower = name.to_lowercase();
    let limit = (lower.chars().count() / 3).max(2);
    let mut scored: Vec<(usize, usize, &'a str)> = known
        .iter()
        .enumerate()
        .filter_map(|(k, &cand)| {
            let d = edit_distance(&lower, &cand.to_lowercase());
            let contains = lower.len() >= 3 && (cand.contains(lower.as_str()) || lower.contains(cand));
            (d <= limit || contains).then_some((d, k, cand))
        })
        .collect();
    scored.sort_unstable();
    scored.into_iter().take(3).map(|(_, _, c)| c).collect()
}

/// " (did you mean 'a' or 'b'?)" for the [`closest`] names, empty when none is close.
pub fn did_you_mean(name: &str, known: &[&str]) -> String {
    let near = closest(name, known);
    if near.is_empty() {
        return String::new();
    }
    let quoted: Vec<String> = near.iter().map(|n| format!("'{n}'")).collect();
    format!(" (did you mean {}?)", quoted.join(" or "))
}

/// Levenshtein distance over chars.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != cb)).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.field, self.message)
    }
}

impl std::error::Error for ParamError {}

/// Failures of the numerical analysis (periodic solutions, Riccati equations).
#[derive(Clone, Debug, PartialEq)]
pub enum AnalysisError {
    /// The inputs were invalid.
    Param(ParamError),
    /// No solution exists for these inputs (e.g. rho = 2, or a vehicle that cannot hover).
    NoSolution(String),
    /// An iterative solver did not converge.
    NotConverged(String),
    /// The (A, B) pair is not stabilisable, so the Riccati equation has no stabilising solution.
    NotStabilisable(String),
}

impl fmt::Display for AnalysisError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            AnalysisError::Param(e) => write!(f, "{e}"),
            AnalysisError::NoSolution(s) => write!(f, "no solution: {s}"),
            AnalysisError::NotConverged(s) => write!(f, "did not converge: {s}"),
            AnalysisError::NotStabilisable(s) => write!(f, "not stabilisable: {s}"),
        }
    }
}

impl std::error::Error for AnalysisError {}

/// `x` as Python's `repr` writes it (`1.0`, `1e-05`, `1e+16`, `nan`, `-inf`): messages about
/// numbers that came from Python read as the numbers the caller passed.
pub fn py_float(x: f64) -> String {
    if x.is_nan() {
        return "nan".into();
    }
    let sign = if x.is_sign_negative() { "-" } else { "" };
    if x.is_infinite() {
        return format!("{sign}inf");
    }
    // The shortest digits that round-trip (as Python's), d.ddd e exp.
    let e = format!("{:e}", x.abs());
    let (mantissa, exp) = e.split_once('e').expect("LowerExp writes an exponent");
    let digits: String = mantissa.chars().filter(|c| *c != '.').collect();
    let exp: i32 = exp.parse().expect("an integer exponent");
    // Python's repr: exponent notation when the decimal point would sit more than 16 digits
    // right of the first digit or more than 4 left of it.
    let point = exp + 1;
    if !(-4 < point && point <= 16) {
        let rest = &digits[1..];
        let mantissa = if rest.is_empty() { digits[..1].to_string() } else { format!("{}.{rest}", &digits[..1]) };
        let exp_sign = if exp < 0 { '-' } else { '+' };
        return format!("{sign}{mantissa}e{exp_sign}{:02}", exp.abs());
    }
    let n = digits.len() as i32;
    let body = if point <= 0 {
        format!("0.{}{digits}", "0".repeat((-point) as usize))
    } else if point < n {
        format!("{}.{}", &digits[..point as usize], &digits[point as usize..])
    } else {
        format!("{digits}{}.0", "0".repeat((point - n) as usize))
    };
    format!("{sign}{body}")
}

impl From<ParamError> for AnalysisError {
    fn from(e: ParamError) -> Self {
        AnalysisError::Param(e)
    }
}

#[cfg(test)]
mod tests {
    use super::{closest, did_you_mean, py_float};

    #[test]
    fn misspelt_names_get_the_closest_first() {
        let known = ["control_hz", "physics_dt", "obs_delay", "action_delay", "start_height"];
        assert_eq!(closest("contol_hz", &known), vec!["control_hz"]);
        assert_eq!(closest("obs_dely", &known)[0], "obs_delay");
        assert_eq!(closest("delay", &known), vec!["obs_delay", "action_delay"]);
        assert!(closest("zzzzzzzz", &known).is_empty());
        assert_eq!(did_you_mean("Physics_DT", &known), " (did you mean 'physics_dt'?)");
        assert_eq!(did_you_mean("qqqq", &known), "");
    }

    #[test]
    fn floats_read_as_python_writes_them() {
        for (x, s) in [
            (0.0, "0.0"),
            (-0.0, "-0.0"),
            (1.0, "1.0"),
            (-2.5, "-2.5"),
            (0.001, "0.001"),
            (1e-4, "0.0001"),
            (1e-5, "1e-05"),
            (1.5e-7, "1.5e-07"),
            (123456789.0, "123456789.0"),
            (1e15, "1000000000000000.0"),
            (1e16, "1e+16"),
            (1.25e16, "1.25e+16"),
            (1e300, "1e+300"),
            (5e-324, "5e-324"),
            (0.1, "0.1"),
            (1.0 / 3.0, "0.3333333333333333"),
            (f64::NAN, "nan"),
            (f64::NEG_INFINITY, "-inf"),
        ] {
            assert_eq!(py_float(x), s, "{x:e}");
        }
    }
}

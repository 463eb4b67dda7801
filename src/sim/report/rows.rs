//! A run's series: one [`Row`] per control step, and the series as named columns
//! ([`Columns`], what `series.csv` holds, as numbers).

use nalgebra::DVector;

/// One row of the time series (control rate).
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Time, s.
    pub t_s: f64,
    /// Truth in design coordinates.
    pub truth: DVector<f64>,
    /// Reference state.
    pub reference: DVector<f64>,
    /// Estimate.
    pub estimate: DVector<f64>,
    /// Applied input.
    pub input: DVector<f64>,
    /// The controller's diagnostics ([`super::RunResult::diagnostic_names`]; H∞: `V = ½ eᵀPe`,
    /// NaN before the first gain, and the Riccati residual, NaN on failure).
    pub diagnostics: Vec<f64>,
    /// The H∞ inequality's left side so far, `2V(t) + ∫eᵀQe` (NaN for LQR).
    pub hinf_lhs: f64,
    /// Its right side so far, `2V(0) + ρ²∫‖d̃‖²` (NaN for LQR).
    pub hinf_rhs: f64,
}

/// The series as named columns, row-major: what `series.csv` holds, as numbers.
#[derive(Debug, Clone, PartialEq)]
pub struct Columns {
    /// Column names (`t_s`, `truth_*`, …), as the file's header.
    pub names: Vec<String>,
    /// The values, row after row (`rows × names.len()`).
    pub data: Vec<f64>,
    /// Rows.
    pub rows: usize,
}

impl Columns {
    /// The column named `name`, if there is one.
    #[must_use]
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let c = self.names.iter().position(|n| n == name)?;
        let w = self.names.len();
        Some((0..self.rows).map(|r| self.data[r * w + c]).collect())
    }
}

/// The columns of a path run's series from its rows: `t_s`, `truth_*`, `ref_*`,
/// `est_*` of the design states, `u_*` of the inputs, then the diagnostics.
pub(crate) fn path_columns(
    rows: &[Row],
    state_names: &[String],
    input_names: &[String],
    diagnostic_names: &[String],
) -> Columns {
    let mut names = vec!["t_s".to_owned()];
    for prefix in ["truth", "ref", "est"] {
        names.extend(state_names.iter().map(|n| format!("{prefix}_{n}")));
    }
    names.extend(input_names.iter().map(|n| format!("u_{n}")));
    names.extend(diagnostic_names.iter().cloned());
    let mut data = Vec::with_capacity(rows.len() * names.len());
    for r in rows {
        data.push(r.t_s);
        for v in [&r.truth, &r.reference, &r.estimate, &r.input] {
            data.extend(v.iter());
        }
        data.extend(&r.diagnostics);
    }
    Columns {
        names,
        data,
        rows: rows.len(),
    }
}

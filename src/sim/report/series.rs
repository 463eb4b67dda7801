//! Where the loop's rows go: held in memory ([`super::RunResult::rows`], the default,
//! for the library, the Python package and the recorder), or streamed to `series.csv`
//! as the loop runs (`agvlab run` without a rerun sink), so that a run's memory does not
//! grow with its duration.
//!
//! A streamed series is written to `.series.csv.tmp` in the run directory, line by line
//! through a buffer, flushed and synced when the loop ends, and renamed to `series.csv`
//! by [`super::output::write_run`] with the other outputs: a reader never sees a
//! partial file under the final name. The bytes are those of
//! [`super::output::series_csv`] on the held rows.

use std::fmt::Write as _;
use std::fs::File;
use std::io::{BufWriter, Write as _};
use std::path::{Path, PathBuf};

use super::record::StepRecord;
use super::rows::Row;
use crate::model::DynamicModel;
use crate::model::any::AnyModel;

/// The rows of a run.
pub(crate) enum Rows {
    /// Kept for the result.
    Held(Vec<Row>),
    /// Written as they come; only the last is kept.
    Streamed(Box<Stream>),
}

/// A series being written.
pub(crate) struct Stream {
    writer: Option<BufWriter<File>>,
    tmp: PathBuf,
    last: Option<Row>,
    line: String,
    header_written: bool,
    error: Option<String>,
}

/// A streamed series once the loop has ended: its temporary file, or why it could not
/// be written.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StreamedSeries {
    /// The temporary file (renamed to `series.csv` with the other outputs).
    pub tmp: PathBuf,
    /// The first I/O error, if writing failed.
    pub error: Option<String>,
}

/// The temporary name of a streamed series in `dir`.
#[must_use]
pub fn tmp_path(dir: &Path) -> PathBuf {
    dir.join(".series.csv.tmp")
}

impl Stream {
    /// A stream into `dir` (created if missing). A failure is kept and reported when
    /// the outputs are written.
    pub(crate) fn create(dir: &Path) -> Self {
        let tmp = tmp_path(dir);
        let (writer, error) = match std::fs::create_dir_all(dir).and_then(|()| File::create(&tmp)) {
            Ok(f) => (Some(BufWriter::with_capacity(1 << 16, f)), None),
            Err(e) => (None, Some(format!("{}: {e}", tmp.display()))),
        };
        Self {
            writer,
            tmp,
            last: None,
            line: String::new(),
            header_written: false,
            error,
        }
    }

    fn write(&mut self) {
        if let Some(w) = &mut self.writer
            && let Err(e) = w.write_all(self.line.as_bytes())
        {
            self.error = Some(format!("{}: {e}", self.tmp.display()));
            self.writer = None;
        }
        self.line.clear();
    }

    fn finish(mut self) -> StreamedSeries {
        if let Some(mut w) = self.writer.take() {
            let done = w
                .flush()
                .and_then(|()| w.into_inner().map_err(std::io::IntoInnerError::into_error))
                .and_then(|f| f.sync_all());
            if let Err(e) = done {
                self.error = Some(format!("{}: {e}", self.tmp.display()));
            }
        }
        StreamedSeries {
            tmp: self.tmp,
            error: self.error,
        }
    }
}

impl Rows {
    /// Whether the header is still to be written (streamed, no row yet).
    pub(crate) fn wants_header(&self) -> bool {
        matches!(self, Self::Streamed(s) if !s.header_written)
    }

    /// Writes the header of a streamed series (names as in [`series_header`]).
    pub(crate) fn header(&mut self, states: &[&str], inputs: &[&str], diagnostics: &[String]) {
        if let Self::Streamed(s) = self {
            s.line = series_header(states, inputs, diagnostics);
            s.header_written = true;
            s.write();
        }
    }

    /// Adds a row; returns it.
    fn push(&mut self, row: Row) -> &Row {
        match self {
            Self::Held(rows) => {
                rows.push(row);
                &rows[rows.len() - 1]
            }
            Self::Streamed(s) => {
                push_series_line(&mut s.line, &row);
                s.write();
                s.last.insert(row)
            }
        }
    }

    /// The rows' recorder: the step's row (the H∞ inequality's sides `hinf` from the
    /// metrics; diagnostics the controller's, the estimator's and the plant's, named
    /// `names`), after the header of a streamed series.
    pub(crate) fn record(
        &mut self,
        step: &StepRecord<'_>,
        (hinf_lhs, hinf_rhs): (f64, f64),
        design: &AnyModel,
        names: &[String],
        extra: &[f64],
    ) -> &Row {
        if self.wants_header() {
            self.header(design.state_names(), design.input_names(), names);
        }
        let mut diagnostics = step.command.diagnostics.clone();
        diagnostics.extend(step.estimator.diagnostics());
        diagnostics.extend(step.plant.diagnostics());
        diagnostics.extend_from_slice(extra);
        self.push(Row {
            t_s: step.t_s,
            truth: step.sensed.truth.clone(),
            reference: step.x_d.clone(),
            estimate: step.sensed.x_hat.clone(),
            input: step.command.u.clone(),
            diagnostics,
            hinf_lhs,
            hinf_rhs,
        })
    }

    /// The last row.
    pub(crate) fn last(&self) -> Option<&Row> {
        match self {
            Self::Held(rows) => rows.last(),
            Self::Streamed(s) => s.last.as_ref(),
        }
    }

    /// The held rows (none when streamed) and the streamed file, if any.
    pub(crate) fn finish(self) -> (Vec<Row>, Option<StreamedSeries>) {
        match self {
            Self::Held(rows) => (rows, None),
            Self::Streamed(s) => (s.last.clone().into_iter().collect(), Some((*s).finish())),
        }
    }
}

/// A number for CSV: shortest round-trip digits, in exponent form when very small or
/// very large (so `4.2e-20`, not twenty zeros).
pub(crate) fn number(v: f64) -> String {
    let a = v.abs();
    if v != 0.0 && v.is_finite() && !(1e-4..1e7).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// The header line of [`super::output::series_csv`], with its newline.
#[must_use]
pub fn series_header<S: AsRef<str>>(states: &[S], inputs: &[S], diagnostics: &[String]) -> String {
    let mut out = String::from("t_s");
    for prefix in ["truth", "ref", "est"] {
        for n in states {
            let _ = write!(out, ",{prefix}_{}", n.as_ref());
        }
    }
    for n in inputs {
        let _ = write!(out, ",u_{}", n.as_ref());
    }
    for n in diagnostics {
        let _ = write!(out, ",{n}");
    }
    out.push('\n');
    out
}

/// Appends one row of [`super::output::series_csv`], with its newline.
pub fn push_series_line(out: &mut String, r: &Row) {
    out.push_str(&number(r.t_s));
    for v in r
        .truth
        .iter()
        .chain(r.reference.iter())
        .chain(r.estimate.iter())
        .chain(r.input.iter())
    {
        out.push(',');
        out.push_str(&number(*v));
    }
    for v in &r.diagnostics {
        out.push(',');
        out.push_str(&number(*v));
    }
    out.push('\n');
}

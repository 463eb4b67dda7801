//! Estimators in any language: a child process speaking JSON lines
//! (`--estimator exec:CMD`), the same transport as `control::exec`.
//!
//! 1. agvlab sends the hello of `control::exec` with `"role": "estimator"` and waits
//!    for `{"type": "ready"}` (optionally `"name"`).
//! 2. Every control step agvlab sends `{"type": "step", "k", "t_s", "x0" (the first
//!    step only: the true initial state to start from), "predict": {"u", "dt_s"} (null at
//!    the first step), "measurements": [{"name", "kind", "y", "covariance",
//!    "t_valid_s"}]}`: first predict over the last control period with the input that
//!    was applied, then correct with the readings that arrived now (the world's
//!    sensors; `kind` is `velocity`, `heading`, `yaw_rate`, `gnss`, `hitch`, `imu` or
//!    `wheel_speed`; headings are continuous, wrap your innovations). `t_valid_s`
//!    (protocol 2) is the instant a reading is valid for: `t_s`, or earlier for a
//!    sensor with latency; a client written for protocol 1 ignores it and treats every
//!    reading as current. The child answers `{"x_hat": [...]}` (the design state),
//!    optionally with `"covariance": [[...], ...]` (then NEES and the consistency check
//!    apply).
//! 3. At the end agvlab sends `{"type": "end", "outcome": KIND}`.
//!
//! A child that exits, times out, or answers anything but such an object ends the run
//! as `estimator_failed` with the step and the reason.

use std::time::Duration;

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use super::{Estimator, Measurement, Source};
use crate::exec::{Hello, Pipe, numbers};

#[derive(Serialize)]
struct Reading<'a> {
    name: &'a str,
    kind: &'a str,
    y: &'a [f64],
    covariance: Vec<Vec<f64>>,
    t_valid_s: f64,
}

#[derive(Serialize)]
struct Predict<'a> {
    u: &'a [f64],
    dt_s: f64,
}

#[derive(Serialize)]
struct Step<'a> {
    #[serde(rename = "type")]
    kind: &'static str,
    k: usize,
    t_s: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    x0: Option<&'a [f64]>,
    predict: Option<Predict<'a>>,
    measurements: Vec<Reading<'a>>,
}

fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}

/// An estimator in a child process (`--estimator exec:CMD`).
pub struct ExecEstimator {
    pipe: Option<Pipe>,
    command: String,
    name: String,
    x: DVector<f64>,
    p: Option<DMatrix<f64>>,
    pending: Option<(DVector<f64>, f64)>,
    k: usize,
    dt_s: f64,
    failure: Option<String>,
}

impl ExecEstimator {
    /// Starts `command`, sends `hello` and waits for `ready`; `x0` is the estimate
    /// until the first answer, `dt_s` the control period.
    #[must_use]
    pub fn start(
        command: &str,
        hello: &Hello,
        x0: &DVector<f64>,
        dt_s: f64,
        timeout: Duration,
    ) -> Self {
        let mut e = Self {
            pipe: None,
            command: command.to_owned(),
            name: format!("exec:{command}"),
            x: x0.clone(),
            p: None,
            pending: None,
            k: 0,
            dt_s,
            failure: None,
        };
        let ready = Pipe::handshake(command, hello, timeout);
        match ready {
            Ok((pipe, answer)) => {
                if let Some(n) = answer.get("name").and_then(|n| n.as_str()) {
                    e.name = n.to_owned();
                }
                e.pipe = Some(pipe);
            }
            Err(err) => e.failure = Some(format!("`{command}` at the hello: {err}")),
        }
        e
    }

    fn exchange(&mut self, measurements: &[Measurement<'_>]) -> Result<(), String> {
        let nx = self.x.len();
        let pending = self.pending.take();
        let step = Step {
            kind: "step",
            k: self.k,
            #[allow(clippy::cast_precision_loss)]
            t_s: self.k as f64 * self.dt_s,
            x0: (self.k == 0).then_some(self.x.as_slice()),
            predict: pending.as_ref().map(|(u, dt)| Predict {
                u: u.as_slice(),
                dt_s: *dt,
            }),
            measurements: measurements
                .iter()
                .map(|m| Reading {
                    name: m.name,
                    kind: match m.source {
                        Source::Sensor(kind) => kind.as_str(),
                        Source::FullState => "full_state",
                    },
                    y: m.y.as_slice(),
                    covariance: rows(m.covariance),
                    t_valid_s: m.t_valid_s,
                })
                .collect(),
        };
        let pipe = self.pipe.as_mut().ok_or("the child is not running")?;
        pipe.send(&step)?;
        let answer = pipe.receive()?;
        let x = answer
            .get("x_hat")
            .ok_or_else(|| format!("answered {answer} without \"x_hat\""))?;
        let x = numbers(x, "x_hat", Some(nx))?;
        let p = match answer.get("covariance") {
            None | Some(serde_json::Value::Null) => None,
            Some(rows) => {
                let rows = rows
                    .as_array()
                    .filter(|r| r.len() == nx)
                    .ok_or_else(|| format!("\"covariance\" is not {nx} rows"))?;
                let mut p = DMatrix::zeros(nx, nx);
                for (i, r) in rows.iter().enumerate() {
                    for (j, v) in numbers(r, "covariance row", Some(nx))?
                        .into_iter()
                        .enumerate()
                    {
                        p[(i, j)] = v;
                    }
                }
                Some(p)
            }
        };
        self.x = DVector::from_vec(x);
        self.p = p;
        Ok(())
    }
}

impl Estimator for ExecEstimator {
    fn name(&self) -> &str {
        &self.name
    }

    fn start(&mut self, x0: &DVector<f64>) {
        self.x.clone_from(x0);
    }

    fn correct(&mut self, measurements: &[Measurement<'_>]) {
        if self.failure.is_none()
            && let Err(e) = self.exchange(measurements)
        {
            #[allow(clippy::cast_precision_loss)]
            let t = self.k as f64 * self.dt_s;
            self.failure = Some(format!(
                "`{}` at step {} (t = {t} s): {e}",
                self.command, self.k
            ));
        }
    }

    fn predict(&mut self, u: &DVector<f64>, dt_s: f64) {
        self.pending = Some((u.clone(), dt_s));
        self.k += 1;
    }

    fn estimate(&self) -> &DVector<f64> {
        &self.x
    }

    fn covariance(&self) -> Option<&DMatrix<f64>> {
        self.p.as_ref()
    }

    fn failure(&self) -> Option<String> {
        self.failure.clone()
    }

    fn finish(&mut self, outcome: &str) {
        if let Some(pipe) = self.pipe.take() {
            pipe.end(outcome);
        }
    }
}

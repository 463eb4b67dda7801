//! Controllers in any language: a child process speaking JSON lines on its stdin and
//! stdout (`--controller exec:CMD`).
//!
//! agvlab starts `CMD` with `sh -c`, writes one JSON object per line to its stdin and
//! reads one per line from its stdout (both ends of one Unix socket: read and write it
//! as you would a pipe); the child's stderr passes through.
//!
//! 1. agvlab sends `{"type": "hello", "protocol": 1, "role": "controller", …}` with the
//!    vehicle kind and file, the state, input and sensor names and units, the angle
//!    states, the rates, the input limits and the seed ([`Hello`]).
//! 2. The child answers `{"type": "ready"}`, optionally with `"name"`,
//!    `"diagnostics"` (names of per-step values it will report) and `"covariance":
//!    true` (to be sent the estimator's covariance every step).
//! 3. Every control step agvlab sends `{"type": "step", "k", "t_s", "x_hat",
//!    "covariance" (rows, or null), "x_d", "u_d", "u_applied"}` (`u_applied`: what the
//!    actuators let through at the previous step) and the child answers
//!    `{"u": [...]}`, optionally with `"diagnostics": [...]` (one number per name).
//! 4. At the end agvlab sends `{"type": "end", "outcome": KIND}` and closes stdin.
//!
//! Any failure — the child exited, did not answer within the per-step timeout, answered
//! something that is not such a JSON object, a `u` of the wrong length, a non-number —
//! ends the run as `controller_failed` with a message naming the step and what was wrong.

use std::io::{BufRead, BufReader, Write};
use std::os::fd::OwnedFd;
use std::os::unix::net::UnixStream;
use std::process::{Child, Command as Process, Stdio};
use std::time::Duration;

use nalgebra::DVector;
use serde::Serialize;

use super::{Command, ControlContext, Controller};

/// Protocol version.
pub const PROTOCOL: u32 = 1;

/// How long the parent polls for an answer before it blocks on the read.
const SPIN: Duration = Duration::from_micros(200);

/// A name with its unit, as in file keys (`x_m` → unit `m`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Named {
    /// The name (`vx_mps`).
    pub name: String,
    /// Its unit (`m/s`), from the name's suffix.
    pub unit: String,
}

impl Named {
    /// `name` with the unit its suffix gives.
    #[must_use]
    pub fn of(name: &str) -> Self {
        let unit = [
            ("_radps", "rad/s"),
            ("_mps", "m/s"),
            ("_rad", "rad"),
            ("_nm", "N·m"),
            ("_m", "m"),
            ("_n", "N"),
        ]
        .iter()
        .find(|(s, _)| name.ends_with(s))
        .map_or("", |(_, u)| u);
        Self {
            name: name.to_owned(),
            unit: unit.to_owned(),
        }
    }
}

/// The first message: what the child controls.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Hello {
    /// `"hello"`.
    #[serde(rename = "type")]
    pub kind: &'static str,
    /// [`PROTOCOL`].
    pub protocol: u32,
    /// `"controller"` (or `"estimator"`).
    pub role: &'static str,
    /// `car`, `truck_trailer`, `ws4`.
    pub vehicle_kind: String,
    /// The vehicle as loaded (every key of its file).
    pub vehicle: serde_json::Value,
    /// The world's name.
    pub world: String,
    /// Design states, in order.
    pub states: Vec<Named>,
    /// Indices of the angle states (continuous; wrap differences of them).
    pub angle_states: Vec<usize>,
    /// Inputs, in order.
    pub inputs: Vec<Named>,
    /// The world's sensors: `sensors[i]:kind`.
    pub sensors: Vec<String>,
    /// Control rate, Hz.
    pub control_hz: f64,
    /// Physics rate, Hz.
    pub physics_hz: f64,
    /// Input box limits, lower and upper.
    pub input_limits: [Vec<f64>; 2],
    /// The run's seed.
    pub seed: u64,
}

#[derive(Serialize)]
struct Step<'a> {
    #[serde(rename = "type")]
    kind: &'static str,
    k: usize,
    t_s: f64,
    x_hat: &'a [f64],
    covariance: Option<Vec<Vec<f64>>>,
    x_d: &'a [f64],
    u_d: &'a [f64],
    u_applied: &'a [f64],
}

/// A child process whose stdin and stdout are one end of a Unix socket pair: the
/// parent reads answers with a timeout on its own thread (no reader thread, one
/// context switch less per step than pipes).
pub(crate) struct Pipe {
    child: Child,
    writer: UnixStream,
    reader: BufReader<UnixStream>,
    timeout: Duration,
    command: String,
}

impl Pipe {
    pub(crate) fn start(command: &str, timeout: Duration) -> Result<Self, String> {
        let io = |e: std::io::Error| format!("cannot start `{command}`: {e}");
        let (parent, child_end) = UnixStream::pair().map_err(io)?;
        let child_in = child_end.try_clone().map_err(io)?;
        let mut process = Process::new("sh");
        process
            .arg("-c")
            .arg(command)
            .stdin(Stdio::from(OwnedFd::from(child_in)))
            .stdout(Stdio::from(OwnedFd::from(child_end)))
            .stderr(Stdio::inherit());
        let child = process.spawn().map_err(io)?;
        // The parent's copies of the child's end close with `process`: the child's exit
        // is then an end of file here.
        drop(process);
        parent.set_read_timeout(Some(timeout)).map_err(io)?;
        let reader = BufReader::new(parent.try_clone().map_err(io)?);
        Ok(Self {
            child,
            writer: parent,
            reader,
            timeout,
            command: command.to_owned(),
        })
    }

    /// Starts `command`, sends `hello` and waits for `{"type": "ready"}`; the pipe and
    /// the ready message.
    pub(crate) fn handshake(
        command: &str,
        hello: &Hello,
        timeout: Duration,
    ) -> Result<(Self, serde_json::Value), String> {
        let mut pipe = Self::start(command, timeout)?;
        pipe.send(hello)?;
        let answer = pipe.receive()?;
        if answer.get("type").and_then(|t| t.as_str()) != Some("ready") {
            return Err(format!(
                "answered the hello with {answer}, not {{\"type\": \"ready\"}}"
            ));
        }
        Ok((pipe, answer))
    }

    /// Tells the child the run is over (`{"type": "end", "outcome": KIND}`) and stops
    /// it (closing its stdin, then killing a child that does not exit).
    pub(crate) fn end(mut self, outcome: &str) {
        let _ = self.send(&serde_json::json!({"type": "end", "outcome": outcome}));
    }

    pub(crate) fn send(&mut self, value: &impl Serialize) -> Result<(), String> {
        let mut line = serde_json::to_string(value).map_err(|e| e.to_string())?;
        line.push('\n');
        self.writer
            .write_all(line.as_bytes())
            .map_err(|e| format!("cannot write to the child: {e} ({})", self.exited()))
    }

    /// The child's state after a failed read or write (given up to 0.5 s to exit).
    fn exited(&mut self) -> String {
        for _ in 0..50 {
            if let Ok(Some(status)) = self.child.try_wait() {
                return format!("the child exited with {status}");
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        "the child is still running".to_owned()
    }

    /// Waits for the answer by polling for up to [`SPIN`] before blocking: a child
    /// that answers within it is read without the parent's wake-up from a blocking
    /// read (most of a round trip's cost on a small machine).
    fn spin_for_answer(&mut self) {
        if !self.reader.buffer().is_empty() {
            return;
        }
        if self.reader.get_ref().set_nonblocking(true).is_err() {
            return;
        }
        let started = std::time::Instant::now();
        while started.elapsed() < SPIN {
            // A non-blocking fill of the reader's buffer: what arrives stays buffered.
            match self.reader.fill_buf() {
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => std::thread::yield_now(),
                _ => break,
            }
        }
        let _ = self.reader.get_ref().set_nonblocking(false);
    }

    pub(crate) fn receive(&mut self) -> Result<serde_json::Value, String> {
        self.spin_for_answer();
        let mut line = String::new();
        match self.reader.read_line(&mut line) {
            Ok(0) => return Err(format!("the child closed its stdout ({})", self.exited())),
            Ok(_) => {}
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                return Err(format!(
                    "no answer within {} s (the per-step timeout)",
                    self.timeout.as_secs_f64()
                ));
            }
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::ConnectionReset | std::io::ErrorKind::BrokenPipe
                ) =>
            {
                return Err(format!("the child closed its stdout ({})", self.exited()));
            }
            Err(e) => return Err(format!("cannot read the child's answer: {e}")),
        }
        serde_json::from_str(line.trim_end()).map_err(|e| {
            let shown: String = line.trim_end().chars().take(80).collect();
            format!("answered {shown:?}, not a JSON object ({e})")
        })
    }
}

impl Drop for Pipe {
    fn drop(&mut self) {
        let _ = self.writer.shutdown(std::net::Shutdown::Write);
        // A polite end, then no waiting on a child that ignores it.
        for _ in 0..20 {
            if matches!(self.child.try_wait(), Ok(Some(_))) {
                return;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

pub(crate) fn numbers(
    v: &serde_json::Value,
    what: &str,
    len: Option<usize>,
) -> Result<Vec<f64>, String> {
    let a = v
        .as_array()
        .ok_or_else(|| format!("\"{what}\" is not an array of numbers: {v}"))?;
    if let Some(n) = len
        && a.len() != n
    {
        return Err(format!("\"{what}\" has {} entries, not {n}", a.len()));
    }
    a.iter()
        .enumerate()
        .map(|(i, x)| {
            x.as_f64()
                .filter(|x| x.is_finite())
                .ok_or_else(|| format!("\"{what}\"[{i}] = {x} is not a finite number"))
        })
        .collect()
}

/// A controller in a child process (`--controller exec:CMD`).
pub struct ExecController {
    pipe: Option<Pipe>,
    name: String,
    diagnostics: Vec<String>,
    nu: usize,
    applied: DVector<f64>,
    /// Whether the child asked for the covariance (`"covariance": true` in its ready).
    covariance: bool,
    /// The first failure (the loop ends the run with it).
    failure: Option<String>,
}

impl ExecController {
    /// Starts `command`, sends `hello` and waits for `ready`. A child that fails here
    /// gives a controller whose first step reports the failure (the run is then
    /// classified `controller_failed` with its files written).
    #[must_use]
    pub fn start(command: &str, hello: &Hello, u0: &DVector<f64>, timeout: Duration) -> Self {
        let mut c = Self {
            pipe: None,
            name: format!("exec:{command}"),
            diagnostics: Vec::new(),
            nu: u0.len(),
            applied: u0.clone(),
            covariance: false,
            failure: None,
        };
        let ready = Pipe::handshake(command, hello, timeout);
        match ready {
            Ok((pipe, answer)) => {
                if let Some(n) = answer.get("name").and_then(|n| n.as_str()) {
                    c.name = n.to_owned();
                }
                c.covariance = answer
                    .get("covariance")
                    .and_then(serde_json::Value::as_bool)
                    == Some(true);
                if let Some(d) = answer.get("diagnostics").and_then(|d| d.as_array()) {
                    c.diagnostics = d
                        .iter()
                        .map(|x| x.as_str().unwrap_or("diagnostic").to_owned())
                        .collect();
                }
                c.pipe = Some(pipe);
            }
            Err(e) => c.failure = Some(format!("`{command}` at the hello: {e}")),
        }
        c
    }

    fn exchange(&mut self, ctx: &ControlContext<'_>) -> Result<(DVector<f64>, Vec<f64>), String> {
        let pipe = self.pipe.as_mut().ok_or("the child is not running")?;
        let covariance = ctx.covariance.filter(|_| self.covariance).map(|p| {
            (0..p.nrows())
                .map(|i| (0..p.ncols()).map(|j| p[(i, j)]).collect())
                .collect()
        });
        pipe.send(&Step {
            kind: "step",
            k: ctx.k,
            t_s: ctx.t_s,
            x_hat: ctx.x_hat.as_slice(),
            covariance,
            x_d: ctx.x_d.as_slice(),
            u_d: ctx.u_d.as_slice(),
            u_applied: self.applied.as_slice(),
        })?;
        let answer = pipe.receive()?;
        let u = answer
            .get("u")
            .ok_or_else(|| format!("answered {answer} without \"u\""))?;
        let u = numbers(u, "u", Some(self.nu))?;
        let diagnostics = match answer.get("diagnostics") {
            Some(d) => numbers(d, "diagnostics", Some(self.diagnostics.len()))?,
            None => vec![f64::NAN; self.diagnostics.len()],
        };
        Ok((DVector::from_vec(u), diagnostics))
    }
}

impl Controller for ExecController {
    fn name(&self) -> &str {
        &self.name
    }

    fn step(&mut self, ctx: &ControlContext<'_>) -> Command {
        if self.failure.is_none() {
            let started = std::time::Instant::now();
            match self.exchange(ctx) {
                Ok((u, diagnostics)) => {
                    return Command {
                        solve_time_s: Some(started.elapsed().as_secs_f64()),
                        ..Command::new(u).with_diagnostics(diagnostics)
                    };
                }
                Err(e) => {
                    let command = self.pipe.as_ref().map_or("", |p| p.command.as_str());
                    self.failure = Some(format!(
                        "`{command}` at step {} (t = {} s): {e}",
                        ctx.k, ctx.t_s
                    ));
                }
            }
        }
        Command {
            failure: self.failure.clone(),
            ..Command::new(self.applied.clone())
                .with_diagnostics(vec![f64::NAN; self.diagnostics.len()])
        }
    }

    fn set_applied_input(&mut self, u: &DVector<f64>) {
        self.applied.clone_from(u);
    }

    fn diagnostic_names(&self) -> Vec<String> {
        self.diagnostics.clone()
    }

    fn finish(&mut self, outcome: &str) {
        if let Some(pipe) = self.pipe.take() {
            pipe.end(outcome);
        }
    }
}

//! The JSON-lines wire of external blocks: a controller or an estimator in a child
//! process (`--controller exec:CMD`, `--estimator exec:CMD`), spoken by
//! [`crate::control::exec`] and [`crate::estimate::exec`].
//!
//! agvlab starts `CMD` with `sh -c`, writes one JSON object per line to its stdin and
//! reads one per line from its stdout (both ends of one Unix socket: read and write it
//! as you would a pipe); the child's stderr passes through. The first message is the
//! [`Hello`] (what the block controls or estimates), the child answers
//! `{"type": "ready"}`; then one exchange per control step, and `{"type": "end",
//! "outcome": KIND}`. Each role's messages are documented with its block.

use std::io::{BufRead, BufReader, Write};
use std::os::fd::OwnedFd;
use std::os::unix::net::UnixStream;
use std::process::{Child, Command as Process, Stdio};
use std::time::Duration;

use serde::Serialize;

/// Protocol version: 2 adds each measurement's `t_valid_s` (the instant it is valid
/// for; a client written for 1 works unchanged, every other message is as it was).
pub const PROTOCOL: u32 = 2;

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

/// A child process whose stdin and stdout are one end of a Unix socket pair: the
/// parent reads answers with a timeout on its own thread (no reader thread, one
/// context switch less per step than pipes).
pub(crate) struct Pipe {
    child: Child,
    writer: UnixStream,
    reader: BufReader<UnixStream>,
    timeout: Duration,
    pub(crate) command: String,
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

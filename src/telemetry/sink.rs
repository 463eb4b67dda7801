//! Where a recording goes ([`Sink`]: a file, a spawned viewer, a running one), opening
//! it, and the prefixed stream a run's entities are logged on.

use std::path::PathBuf;

use rerun::{RecordingStream, TimeColumn};

/// Where a recording goes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Sink {
    /// An `.rrd` file.
    Save(PathBuf),
    /// A viewer started from the `rerun` binary on `PATH`.
    Spawn,
    /// A running viewer or server at this gRPC URL.
    Connect(String),
}

/// The default viewer address of `--rerun-connect`.
pub const DEFAULT_CONNECT_URL: &str = "rerun+http://127.0.0.1:9876/proxy";

/// Telemetry failures.
#[derive(Debug, thiserror::Error)]
pub enum TelemetryError {
    /// No `rerun` binary to spawn.
    #[error(
        "--rerun-spawn: no `rerun` viewer on PATH; install one with `pip install rerun-sdk==0.36.3` (or use --rerun-save FILE.rrd)"
    )]
    NoViewer,
    /// The SDK refused (sink could not be opened, serialization).
    #[error("rerun: {0}")]
    Rerun(String),
    /// A figure could not be drawn or written.
    #[error("plot {file}: {message}")]
    Plot {
        /// The figure file.
        file: String,
        /// What went wrong.
        message: String,
    },
}

pub(super) fn rr<E: std::fmt::Display>(e: E) -> TelemetryError {
    TelemetryError::Rerun(e.to_string())
}

/// Whether an executable named `name` is on `PATH`.
#[must_use]
pub fn on_path(name: &str) -> bool {
    std::env::var_os("PATH")
        .is_some_and(|paths| std::env::split_paths(&paths).any(|dir| dir.join(name).is_file()))
}

/// Opens a recording named `name` on `sink` (a file's folder is created if need be).
///
/// # Errors
/// [`TelemetryError`] when the sink cannot be opened.
pub fn open(sink: &Sink, name: &str) -> Result<RecordingStream, TelemetryError> {
    let builder = rerun::RecordingStreamBuilder::new("agvlab").recording_name(name);
    match sink {
        Sink::Save(path) => {
            // The file's folder is made, as the run's output folder is.
            if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir)
                    .map_err(|e| rr(format!("cannot create {}: {e}", dir.display())))?;
            }
            builder.save(path).map_err(rr)
        }
        Sink::Spawn => {
            if !on_path("rerun") {
                return Err(TelemetryError::NoViewer);
            }
            let opts = rerun::SpawnOptions {
                extra_args: vec!["--bind".to_owned(), "127.0.0.1".to_owned()],
                ..rerun::SpawnOptions::default()
            };
            builder.spawn_opts(&opts).map_err(rr)
        }
        Sink::Connect(url) => builder.connect_grpc_opts(url.clone()).map_err(rr),
    }
}

/// A recording stream whose run-specific entities live under a prefix (`runs/hinf/`
/// in a comparison; empty for one run). The scene shared by every run of a world (the
/// ground, its patches, the reference) is logged without it.
pub(super) struct Out {
    pub(super) rec: RecordingStream,
    pub(super) prefix: String,
}

impl Out {
    /// `world/…` → `world/<prefix>…` (every run in the world's space), others
    /// `<prefix>…`.
    pub(super) fn path(&self, path: &str) -> String {
        if self.prefix.is_empty() {
            return path.to_owned();
        }
        match path.strip_prefix("world/") {
            Some(rest) => format!("world/{}{rest}", self.prefix),
            None if path == "world" => format!("world/{}", self.prefix.trim_end_matches('/')),
            None => format!("{}{path}", self.prefix),
        }
    }

    pub(super) fn log_static(
        &self,
        path: impl AsRef<str>,
        arch: &impl rerun::AsComponents,
    ) -> rerun::RecordingStreamResult<()> {
        self.rec.log_static(self.path(path.as_ref()), arch)
    }

    pub(super) fn send_columns(
        &self,
        path: impl AsRef<str>,
        indexes: impl IntoIterator<Item = TimeColumn>,
        columns: impl IntoIterator<Item = rerun::SerializedComponentColumn>,
    ) -> rerun::RecordingStreamResult<()> {
        self.rec
            .send_columns(self.path(path.as_ref()), indexes, columns)
    }

    pub(super) fn flush_blocking(&self) -> Result<(), TelemetryError> {
        self.rec.flush_blocking().map_err(rr)
    }
}

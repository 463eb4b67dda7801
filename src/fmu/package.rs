//! The `.fmu` archive: a zip of `modelDescription.xml`, the shared library under
//! `binaries/<platform>/agvlab.<ext>`, and `resources/` (the unit file, a road world's
//! map). Entries are written in a fixed order with a fixed date, so the same inputs give
//! the same bytes; the archive is written to a temporary file and renamed.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use super::Definition;
use super::description::model_description;
use super::{MODEL_IDENTIFIER, UNIT_FILE};

/// Why an FMU could not be written.
#[derive(Debug, thiserror::Error)]
pub enum PackError {
    /// A file could not be read or written.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// The unit could not be defined.
    #[error("{0}")]
    Definition(String),
    /// The shared library was not given and is not where cargo leaves it.
    #[error(
        "the FMU's shared library {name} is not built: run `cargo build --release -p agvlab-fmu` (it lands beside target/release/agvlab), or give --library PATH or AGVLAB_FMU_LIBRARY"
    )]
    NoLibrary {
        /// The file looked for.
        name: String,
    },
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> PackError + '_ {
    move |e| PackError::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// FMI 2.0's name of this platform's binaries folder and its shared-library suffix.
#[must_use]
pub fn platform() -> (&'static str, &'static str) {
    if cfg!(target_os = "windows") {
        ("win64", "dll")
    } else if cfg!(target_os = "macos") {
        ("darwin64", "dylib")
    } else {
        ("linux64", "so")
    }
}

/// The file name cargo gives the `agvlab-fmu` library on this platform.
#[must_use]
pub fn library_file_name() -> &'static str {
    if cfg!(target_os = "windows") {
        "agvlab_fmu.dll"
    } else if cfg!(target_os = "macos") {
        "libagvlab_fmu.dylib"
    } else {
        "libagvlab_fmu.so"
    }
}

/// Where the library is when not given: `AGVLAB_FMU_LIBRARY`, else beside the running
/// executable (cargo puts `target/release/agvlab` and the library side by side), else
/// in `../lib/` of it.
#[must_use]
pub fn find_library() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("AGVLAB_FMU_LIBRARY") {
        return Some(PathBuf::from(p));
    }
    let exe = std::env::current_exe().ok()?;
    let dir = exe.parent()?;
    [
        dir.join(library_file_name()),
        dir.join("..").join("lib").join(library_file_name()),
    ]
    .into_iter()
    .find(|p| p.is_file())
}

/// What was written.
#[derive(Debug, Clone)]
pub struct Packed {
    /// The archive.
    pub path: PathBuf,
    /// Its GUID.
    pub guid: String,
    /// Entries and their sizes, bytes (uncompressed).
    pub entries: Vec<(String, usize)>,
}

/// Writes the FMU of `def` to `out` with the shared library `library`; `map` is a road
/// world's map file (copied to `resources/` under the name `def` gives it).
///
/// # Errors
/// [`PackError`] when a file cannot be read or written.
pub fn write_fmu(
    def: &mut Definition,
    map: Option<&Path>,
    library: &Path,
    out: &Path,
) -> Result<Packed, PackError> {
    let lib = std::fs::read(library).map_err(io(library))?;
    let map_bytes = match map {
        Some(p) => Some(std::fs::read(p).map_err(io(p))?),
        None => None,
    };
    let guid = def.guid(map_bytes.as_deref());
    def.file.fmu.guid.clone_from(&guid);
    let unit = toml::to_string(&def.file).map_err(|e| PackError::Definition(e.to_string()))?;
    let unit = format!(
        "# The agvlab truth plant this FMU runs: the vehicle and world as loaded (written by\n# `agvlab fmu`; the library checks the GUID against its own reading of this file).\n{unit}"
    );
    let xml = model_description(def, &guid);
    let (plat, ext) = platform();
    let mut entries: Vec<(String, Vec<u8>)> = vec![
        ("modelDescription.xml".to_owned(), xml.into_bytes()),
        (format!("binaries/{plat}/{MODEL_IDENTIFIER}.{ext}"), lib),
        (format!("resources/{UNIT_FILE}"), unit.into_bytes()),
    ];
    if let (Some(bytes), Some(name)) = (map_bytes, def.road_map()) {
        entries.push((format!("resources/{name}"), bytes));
    }
    if let Some(parent) = out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(io(parent))?;
    }
    let tmp = out.with_extension("fmu.tmp");
    let file = std::fs::File::create(&tmp).map_err(io(&tmp))?;
    let mut zip = zip::ZipWriter::new(std::io::BufWriter::new(file));
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .last_modified_time(zip::DateTime::default())
        .unix_permissions(0o644);
    let zerr = |e: zip::result::ZipError| PackError::Io {
        path: tmp.clone(),
        message: e.to_string(),
    };
    for (name, bytes) in &entries {
        zip.start_file(name.as_str(), options).map_err(zerr)?;
        zip.write_all(bytes).map_err(io(&tmp))?;
    }
    let w = zip.finish().map_err(zerr)?;
    let f = w.into_inner().map_err(|e| io(&tmp)(e.into_error()))?;
    f.sync_all().map_err(io(&tmp))?;
    drop(f);
    std::fs::rename(&tmp, out).map_err(io(out))?;
    Ok(Packed {
        path: out.to_path_buf(),
        guid,
        entries: entries.iter().map(|(n, b)| (n.clone(), b.len())).collect(),
    })
}

//! The sweep file (`worlds/sweeps/*.toml`) and the parameters a sweep can vary.
//!
//! ```toml
//! [sweep]
//! name = "smoke"
//! seed = 7                     # case seeds derive from it and the case index
//! worlds = ["car_path_3"]      # names in worlds/ (or paths relative to this file)
//! controllers = ["hinf", "lqr", "pure-pursuit", "stanley"]
//! estimators = ["hinf-kf", "ekf"]  # optional: each path controller with each (default
//!                              # the H∞ KF; flatness always with the DFKF)
//! estimator_theta = 10.0       # optional: the H∞ KF's θ in every case (default: the vehicle's)
//! duration_s = 6.0             # optional: cut every world to this length
//! plant = "rapier"             # or "model"
//! fidelity = "reduced"         # optional: the Rapier plant's fidelity in every case
//! mode = "one-at-a-time"       # the axes: each alone ("one-at-a-time") or "grid"
//! samples = 0                  # Monte-Carlo samples per world × controller
//! rmse_threshold_m = 0.5       # a completed path case "breaks" above this RMSE
//! break_on = "position"        # of the position ("position"), the path ("cross_track"), or a lane departure ("lane")
//! rmse_threshold_radps = 0.1   # a completed velocity case "breaks" above this r RMSE
//!
//! [[axis]]                     # swept values of one parameter
//! parameter = "actuator_lag_s"
//! values = [0.0, 0.05, 0.1]
//!
//! [[random]]                   # Monte-Carlo draw of one parameter
//! parameter = "design_iz_scale"
//! distribution = "uniform"     # min, max; or "normal": mean, std
//! min = 0.5
//! max = 1.5
//! ```

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::files::{Check, SpecError};
use crate::sim::setup::{ControllerChoice, EstimatorChoice, PlantChoice};

pub use super::parameter::{Parameter, parameters_markdown};

/// A controller of a sweep: a built-in one by name, or an external one, `exec:CMD`
/// (the command runs in the sweep file's working directory, one child per case).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SweepController {
    /// `hinf`, `lqr`, `stanley`, …
    Builtin(ControllerChoice),
    /// `exec:CMD`.
    Exec(String),
    /// `lib:NAME`: a controller registered with `sim::setup::registry` by the program that
    /// runs the sweep.
    Library(String),
}

impl SweepController {
    /// The name in `cases.csv` and the summary (`hinf`, `exec:python3 ctl.py`).
    #[must_use]
    pub fn name(&self) -> String {
        match self {
            Self::Builtin(c) => c.as_str().to_owned(),
            Self::Exec(cmd) => format!("exec:{cmd}"),
            Self::Library(name) => format!("lib:{name}"),
        }
    }

    /// The built-in choice (an external controller runs in its place with the H∞
    /// choice's files: the scenario records its command).
    #[must_use]
    pub fn choice(&self) -> ControllerChoice {
        match self {
            Self::Builtin(c) => *c,
            Self::Exec(_) | Self::Library(_) => ControllerChoice::Hinf,
        }
    }

    /// The command of an external controller.
    #[must_use]
    pub fn exec(&self) -> Option<&str> {
        match self {
            Self::Exec(cmd) => Some(cmd),
            _ => None,
        }
    }

    /// The registered name of a library controller.
    #[must_use]
    pub fn library(&self) -> Option<&str> {
        match self {
            Self::Library(name) => Some(name),
            _ => None,
        }
    }
}

impl Serialize for SweepController {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.name())
    }
}

impl<'de> Deserialize<'de> for SweepController {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let text = String::deserialize(d)?;
        if let Some(cmd) = text.strip_prefix("exec:") {
            if cmd.trim().is_empty() {
                return Err(serde::de::Error::custom("exec: needs a command"));
            }
            return Ok(Self::Exec(cmd.to_owned()));
        }
        if let Some(name) = text.strip_prefix("lib:") {
            if name.trim().is_empty() {
                return Err(serde::de::Error::custom("lib: needs a registered name"));
            }
            return Ok(Self::Library(name.to_owned()));
        }
        ControllerChoice::deserialize(serde::de::value::StrDeserializer::<D::Error>::new(&text))
            .map(Self::Builtin)
    }
}

/// Sweep-wide settings (`[sweep]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepHeader {
    /// Name (outputs).
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// The sweep seed: case `i` runs with a seed derived from it and `i`.
    pub seed: u64,
    /// Worlds: names in `worlds/` or paths relative to the sweep file.
    pub worlds: Vec<String>,
    /// Controllers (`flatness` runs on velocity worlds only, with `dfkf`; the others
    /// with the H∞ Kalman filter): built-in names, or `exec:CMD` (a path controller).
    pub controllers: Vec<SweepController>,
    /// The estimators each path controller runs with, one case each (`hinf-kf`, `ekf`,
    /// `truth`; empty: the H∞ KF). Flatness runs with the DFKF whatever this says.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub estimators: Vec<EstimatorChoice>,
    /// The H∞ KF's θ in every case (`None`: the vehicle's, or the world's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estimator_theta: Option<f64>,
    /// Run every world on this vehicle instead of its own: a name in `vehicles/` (beside
    /// the sweep's `worlds/` tree) or a path relative to the sweep file (`car_mf`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vehicle: Option<String>,
    /// Cut every world to this duration, s.
    #[serde(default)]
    pub duration_s: Option<f64>,
    /// Plant (default Rapier).
    #[serde(default = "rapier")]
    pub plant: PlantChoice,
    /// The Rapier plant's fidelity in every case (default: each world's; an axis on
    /// `fidelity` overrides it per case).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fidelity: Option<crate::files::world::Fidelity>,
    /// How the axes combine.
    #[serde(default)]
    pub mode: Mode,
    /// Monte-Carlo samples per world × controller.
    #[serde(default)]
    pub samples: usize,
    /// A completed path case breaks above this position RMSE (√(RMSE_X² + RMSE_Y²)), m.
    #[serde(default = "default_threshold_m")]
    pub rmse_threshold_m: f64,
    /// A completed velocity case breaks above this yaw-rate RMSE, rad/s.
    #[serde(default = "default_threshold_radps")]
    pub rmse_threshold_radps: f64,
    /// Which error of a path run the threshold applies to.
    #[serde(default)]
    pub break_on: BreakOn,
}

/// The error a path run's threshold applies to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BreakOn {
    /// Position RMSE against the timed reference, `√(RMSE_X² + RMSE_Y²)` (the
    /// chapter's tracking task).
    #[default]
    Position,
    /// RMS distance to the reference path whatever the timing (a path follower's task).
    CrossTrack,
    /// A road world: any lane departure (a front wheel beyond the lane's edge).
    Lane,
}

fn rapier() -> PlantChoice {
    PlantChoice::Rapier
}
fn default_threshold_m() -> f64 {
    0.5
}
fn default_threshold_radps() -> f64 {
    0.1
}

/// How `[[axis]]` entries combine.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// Each axis alone, the others at the world's values.
    #[default]
    OneAtATime,
    /// The Cartesian product of all axes.
    Grid,
}

/// One `[[axis]]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Axis {
    /// The parameter.
    pub parameter: Parameter,
    /// Its values.
    pub values: Vec<f64>,
}

/// A Monte-Carlo distribution.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Distribution {
    /// Uniform on `[min, max]`.
    Uniform,
    /// Normal with `mean`, `std`, clipped to the parameter's range.
    Normal,
}

/// One `[[random]]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomParameter {
    /// The parameter.
    pub parameter: Parameter,
    /// Its distribution.
    pub distribution: Distribution,
    /// Uniform: lower end.
    #[serde(default)]
    pub min: Option<f64>,
    /// Uniform: upper end.
    #[serde(default)]
    pub max: Option<f64>,
    /// Normal: mean.
    #[serde(default)]
    pub mean: Option<f64>,
    /// Normal: standard deviation.
    #[serde(default)]
    pub std: Option<f64>,
}

/// A whole sweep file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// `[sweep]`.
    pub sweep: SweepHeader,
    /// `[[axis]]`.
    #[serde(default)]
    pub axis: Vec<Axis>,
    /// `[[random]]`.
    #[serde(default)]
    pub random: Vec<RandomParameter>,
}

impl SweepSpec {
    /// Loads and checks a sweep file.
    ///
    /// # Errors
    /// [`SpecError`] naming the file, key and value.
    pub fn load(path: &Path) -> Result<Self, SpecError> {
        let text = crate::files::read(path)?;
        let spec: Self = crate::files::parse(path, &text)?;
        spec.check(path, &text)?;
        Ok(spec)
    }

    fn check(&self, path: &Path, text: &str) -> Result<(), SpecError> {
        let mut c = Check::new(path, text);
        let h = &self.sweep;
        if h.worlds.is_empty() {
            c.fail("sweep", "worlds", "[]", "at least one world is required");
        }
        if h.controllers.is_empty() {
            c.fail(
                "sweep",
                "controllers",
                "[]",
                "at least one controller is required",
            );
        }
        if let Some(d) = h.duration_s {
            c.range("sweep", "duration_s", d);
        }
        if h.fidelity == Some(crate::files::world::Fidelity::Reduced)
            && h.plant != PlantChoice::Rapier
        {
            c.fail(
                "sweep",
                "fidelity",
                "\"reduced\"",
                "is the Rapier plant's fidelity; this sweep runs plant = \"model\"",
            );
        }
        for e in &h.estimators {
            if *e == EstimatorChoice::Dfkf {
                c.fail(
                    "sweep",
                    "estimators",
                    "\"dfkf\"",
                    "the DFKF is flatness control's observer (it runs with flatness, always)",
                );
            }
        }
        if let Some(t) = h.estimator_theta {
            c.range("sweep", "estimator_theta", t);
        }
        c.range("sweep", "rmse_threshold_m", h.rmse_threshold_m);
        c.range("sweep", "rmse_threshold_radps", h.rmse_threshold_radps);
        if h.samples > 1_000_000 {
            c.fail("sweep", "samples", h.samples, "at most 1000000");
        }
        if self.axis.is_empty() && h.samples == 0 {
            c.fail(
                "sweep",
                "samples",
                h.samples,
                "a sweep needs [[axis]] entries or samples > 0",
            );
        }
        if h.samples > 0 && self.random.is_empty() {
            c.fail(
                "sweep",
                "samples",
                h.samples,
                "Monte-Carlo samples need [[random]] entries",
            );
        }
        let mut seen = std::collections::BTreeSet::new();
        for (i, a) in self.axis.iter().enumerate() {
            let t = format!("axis[{i}]");
            if !seen.insert(a.parameter) {
                c.fail(&t, "parameter", a.parameter.name(), "swept twice");
            }
            if a.values.is_empty() {
                c.fail(&t, "values", "[]", "at least one value is required");
            }
            let (lo, hi) = a.parameter.range();
            if let Some(codes) = a.parameter.choices()
                && let Some(v) = a.values.iter().find(|v| !codes.contains(v))
            {
                let what = match a.parameter {
                    Parameter::TireModel => {
                        "tire_model is 0 (linear tires) or 1 (Magic Formula tires)"
                    }
                    Parameter::Tuning => "tuning is 0 (fixed), 1 (scheduled) or 2 (the chapter's)",
                    Parameter::Fidelity => "fidelity is 0 (multibody) or 1 (reduced)",
                    _ => "steering_model is 0 (steer angle input) or 1 (servo states, rate input)",
                };
                c.fail(&t, "values", v, what);
            }
            for v in &a.values {
                if !(v.is_finite() && *v >= lo && *v <= hi) {
                    c.fail(
                        &t,
                        "values",
                        v,
                        format!("{} must be within [{lo}, {hi}]", a.parameter.name()),
                    );
                }
            }
        }
        for (i, r) in self.random.iter().enumerate() {
            let t = format!("random[{i}]");
            if r.parameter.choices().is_some() {
                c.fail(
                    &t,
                    "parameter",
                    r.parameter.name(),
                    "a choice is made, not drawn: sweep it on an [[axis]]",
                );
            }
            let (lo, hi) = r.parameter.range();
            match r.distribution {
                Distribution::Uniform => match (r.min, r.max) {
                    (Some(a), Some(b)) => {
                        c.within(&t, "min", a, lo, hi);
                        c.within(&t, "max", b, lo, hi);
                        if a > b {
                            c.fail(&t, "max", b, "must be >= min");
                        }
                    }
                    _ => c.fail(&t, "", "", "a uniform draw needs min and max"),
                },
                Distribution::Normal => match (r.mean, r.std) {
                    (Some(m), Some(s)) => {
                        c.within(&t, "mean", m, lo, hi);
                        c.range(&t, "std", s);
                    }
                    _ => c.fail(&t, "", "", "a normal draw needs mean and std"),
                },
            }
        }
        let grid: usize = self.axis.iter().map(|a| a.values.len().max(1)).product();
        if self.sweep.mode == Mode::Grid && grid > 1_000_000 {
            c.fail("sweep", "mode", "grid", "the grid has over 1000000 points");
        }
        c.finish()
    }

    /// The world files, resolved against the sweep file's location: `NAME` is
    /// `worlds/NAME.toml` beside the sweep's `worlds/` tree, or `./worlds/NAME.toml`.
    #[must_use]
    pub fn world_paths(&self, sweep_file: &Path) -> Vec<PathBuf> {
        self.sweep
            .worlds
            .iter()
            .map(|w| {
                let as_path = Path::new(w);
                if w.ends_with(".toml") {
                    return sweep_file
                        .parent()
                        .map_or_else(|| as_path.to_owned(), |d| d.join(as_path));
                }
                // worlds/sweeps/x.toml → worlds/NAME.toml
                let beside = sweep_file
                    .ancestors()
                    .find(|a| a.file_name().is_some_and(|n| n == "worlds"))
                    .map(|d| d.join(format!("{w}.toml")));
                beside
                    .filter(|p| p.exists())
                    .unwrap_or_else(|| PathBuf::from("worlds").join(format!("{w}.toml")))
            })
            .collect()
    }

    /// The vehicle file every world runs on, when the sweep names one (resolved like the
    /// worlds: `NAME` is `vehicles/NAME.toml` beside the `worlds/` tree).
    #[must_use]
    pub fn vehicle_path(&self, sweep_file: &Path) -> Option<PathBuf> {
        let v = self.sweep.vehicle.as_ref()?;
        if v.ends_with(".toml") {
            return Some(
                sweep_file
                    .parent()
                    .map_or_else(|| PathBuf::from(v), |d| d.join(v)),
            );
        }
        let beside = sweep_file
            .ancestors()
            .find(|a| a.file_name().is_some_and(|n| n == "worlds"))
            .and_then(Path::parent)
            .map(|root| root.join("vehicles").join(format!("{v}.toml")));
        Some(
            beside
                .filter(|p| p.exists())
                .unwrap_or_else(|| PathBuf::from("vehicles").join(format!("{v}.toml"))),
        )
    }

    /// The parameter points: each a map of the set parameters (empty: the world as is).
    /// Axis points come first, in file order; then the Monte-Carlo draws, which are made
    /// per case from the case's seed (see `sweep::case_seed`).
    #[must_use]
    pub fn axis_points(&self) -> Vec<BTreeMap<Parameter, f64>> {
        match self.sweep.mode {
            // The world as is first (the reference every stress is compared with), then
            // each axis alone.
            Mode::OneAtATime if self.axis.is_empty() => Vec::new(),
            Mode::OneAtATime => std::iter::once(BTreeMap::new())
                .chain(self.axis.iter().flat_map(|a| {
                    a.values
                        .iter()
                        .map(move |v| BTreeMap::from([(a.parameter, *v)]))
                }))
                .collect(),
            Mode::Grid => {
                let mut points = vec![BTreeMap::new()];
                for a in &self.axis {
                    points = points
                        .into_iter()
                        .flat_map(|p| {
                            a.values.iter().map(move |v| {
                                let mut q = p.clone();
                                q.insert(a.parameter, *v);
                                q
                            })
                        })
                        .collect();
                }
                if self.axis.is_empty() {
                    Vec::new()
                } else {
                    points
                }
            }
        }
    }

    /// The parameters of the `[[axis]]` entries (the ones with breaking points).
    #[must_use]
    pub fn axis_parameters(&self) -> Vec<Parameter> {
        self.parameters()
            .into_iter()
            .filter(|p| self.axis.iter().any(|a| a.parameter == *p))
            .collect()
    }

    /// The parameters this sweep sets (CSV columns).
    #[must_use]
    pub fn parameters(&self) -> Vec<Parameter> {
        let mut set: std::collections::BTreeSet<Parameter> =
            self.axis.iter().map(|a| a.parameter).collect();
        set.extend(self.random.iter().map(|r| r.parameter));
        Parameter::ALL
            .into_iter()
            .filter(|p| set.contains(p))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(mode: &str, samples: usize) -> SweepSpec {
        let text = format!(
            r#"
[sweep]
name = "t"
seed = 1
worlds = ["car_path_1"]
controllers = ["hinf"]
mode = "{mode}"
samples = {samples}

[[axis]]
parameter = "actuator_lag_s"
values = [0.0, 0.05, 0.1]

[[axis]]
parameter = "design_iz_scale"
values = [0.5, 2.0]

[[random]]
parameter = "speed_mps"
distribution = "uniform"
min = 5.0
max = 10.0
"#
        );
        let path = Path::new("t.toml");
        let s: SweepSpec = crate::files::parse(path, &text).expect("parses");
        s.check(path, &text).expect("valid");
        s
    }

    #[test]
    fn axes_combine_one_at_a_time_or_as_a_grid() {
        // One at a time: the world as is, then 3 + 2 single-parameter points.
        let one = spec("one-at-a-time", 0).axis_points();
        assert_eq!(one.len(), 6);
        assert!(one[0].is_empty());
        assert!(one[1..].iter().all(|p| p.len() == 1));
        // Grid: the 3 × 2 product, every point setting both.
        let grid = spec("grid", 0).axis_points();
        assert_eq!(grid.len(), 6);
        assert!(grid.iter().all(|p| p.len() == 2));
        let mut pairs: Vec<(u64, u64)> = grid
            .iter()
            .map(|p| {
                (
                    p[&Parameter::ActuatorLagS].to_bits(),
                    p[&Parameter::DesignIzScale].to_bits(),
                )
            })
            .collect();
        pairs.sort_unstable();
        pairs.dedup();
        assert_eq!(pairs.len(), 6);
        // Columns in the fixed parameter order; breaking points for the axes only.
        let s = spec("grid", 4);
        assert_eq!(
            s.parameters(),
            vec![
                Parameter::DesignIzScale,
                Parameter::ActuatorLagS,
                Parameter::SpeedMps
            ]
        );
        assert_eq!(
            s.axis_parameters(),
            vec![Parameter::DesignIzScale, Parameter::ActuatorLagS]
        );
    }
}

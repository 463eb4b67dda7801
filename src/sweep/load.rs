//! Loading a sweep: the sweep file, the worlds and vehicles it names (resolved and
//! checked), the fingerprint of them all, and the cases enumerated from them
//! (world-major, then controller, axis points, Monte-Carlo samples), with each case's
//! seed and parameter draw.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::spec::{self, Distribution, Parameter, SweepSpec};
use super::{Case, SweepError};
use crate::reference::PathKind;
use crate::sim::setup::{ControllerChoice, EstimatorChoice, Scenario};

/// FNV-1a, 64 bit, as hex.
fn fnv1a(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// SplitMix64: a well-mixed seed from the sweep seed and a stream number.
#[must_use]
pub fn derive_seed(sweep_seed: u64, stream: u64) -> u64 {
    let mut z = sweep_seed ^ stream.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A loaded sweep: the spec, its worlds (resolved with their vehicles) and cases.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// The file.
    pub spec: SweepSpec,
    /// The world files.
    pub world_files: Vec<PathBuf>,
    /// The worlds, resolved (controller choices are set per case).
    pub worlds: Vec<Scenario>,
    /// Every case.
    pub cases: Vec<Case>,
    /// Fingerprint of the sweep file and every world and vehicle file it uses.
    pub fingerprint: String,
}

/// Whether `controller` applies to a world: flatness needs velocity setpoints (and the
/// car); the path controllers (an external one too) run everywhere, a velocity world
/// giving them its path reference.
fn applies(controller: &spec::SweepController, world: &Scenario) -> bool {
    if controller == &spec::SweepController::Builtin(ControllerChoice::Flatness) {
        world.world.reference.path == PathKind::Velocity
            && world.vehicle.vehicle.kind == crate::files::vehicle::VehicleKind::Car
    } else {
        true
    }
}

impl Sweep {
    /// Loads a sweep file and everything it names, and enumerates its cases.
    ///
    /// # Errors
    /// [`SweepError`] naming the file, key and value.
    pub fn load(path: &Path) -> Result<Self, SweepError> {
        let spec = SweepSpec::load(path).map_err(Box::new)?;
        // Library controllers must be registered by the program running the sweep.
        for c in &spec.sweep.controllers {
            if let Some(name) = c.library()
                && crate::sim::setup::registry::lookup(name).is_none()
            {
                let text = crate::files::read(path).map_err(Box::new)?;
                let mut check = crate::files::Check::new(path, &text);
                let registered = crate::sim::setup::registry::names();
                check.fail(
                    "sweep",
                    "controllers",
                    c.name(),
                    format!(
                        "no controller is registered as {name:?} (registered: {}; lib: names are registered with agvlab::sim::setup::registry by the program that runs the sweep)",
                        if registered.is_empty() {
                            "none".to_owned()
                        } else {
                            registered.join(", ")
                        }
                    ),
                );
                check.finish().map_err(Box::new)?;
            }
        }
        let world_files = spec.world_paths(path);
        let vehicle = spec.vehicle_path(path);
        if let (Some(v), Some(name)) = (&vehicle, &spec.sweep.vehicle)
            && !v.is_file()
        {
            let text = crate::files::read(path).map_err(Box::new)?;
            let dir = v.parent().unwrap_or_else(|| Path::new("vehicles"));
            let mut c = crate::files::Check::new(path, &text);
            c.fail(
                "sweep",
                "vehicle",
                format!("{name:?}"),
                format!(
                    "no vehicle file {} (available in {}/: {})",
                    v.display(),
                    dir.display(),
                    crate::files::names_in(dir).join(", ")
                ),
            );
            c.finish().map_err(Box::new)?;
        }
        let mut worlds = Vec::with_capacity(world_files.len());
        let mut digest = format!(
            "agvlab {}\n{}",
            env!("CARGO_PKG_VERSION"),
            toml::to_string(&spec).unwrap_or_default()
        );
        for (f, name) in world_files.iter().zip(&spec.sweep.worlds) {
            if !f.is_file() {
                // A name the sweep file gives: its error, at its line.
                let text = crate::files::read(path).map_err(Box::new)?;
                let dir = f.parent().unwrap_or_else(|| Path::new("worlds"));
                let mut c = crate::files::Check::new(path, &text);
                c.fail(
                    "sweep",
                    "worlds",
                    name,
                    format!(
                        "no world file {} (available in {}/: {})",
                        f.display(),
                        dir.display(),
                        crate::files::names_in(dir).join(", ")
                    ),
                );
                c.finish().map_err(Box::new)?;
            }
            let mut s = Scenario::load(
                f,
                vehicle.as_deref(),
                ControllerChoice::Hinf,
                EstimatorChoice::HinfKf,
                spec.sweep.plant,
                None,
            )
            .map_err(|source| SweepError::Scenario {
                file: f.clone(),
                source: Box::new(source),
            })?;
            if let Some(fidelity) = spec.sweep.fidelity {
                s.world.plant.fidelity = fidelity;
            }
            // A choice on an axis needs what it chooses in the vehicle: Magic Formula
            // tires, a speed schedule, steering to make servo states of.
            for (i, a) in spec.axis.iter().enumerate() {
                if !a.values.contains(&1.0) {
                    continue;
                }
                let problem = match a.parameter {
                    spec::Parameter::TireModel if s.vehicle.tires.magic_formula.is_none() => Some(
                        "tire_model = 1 needs Magic Formula tires, and the vehicle has no [tires.magic_formula] (run the sweep on an _mf vehicle: [sweep] vehicle = \"car_mf\")",
                    ),
                    spec::Parameter::Tuning if s.vehicle.controller.schedule.is_empty() => {
                        Some("tuning = 1 needs [[controller.schedule]] points in the vehicle file")
                    }
                    spec::Parameter::SteeringModel
                        if s.vehicle.vehicle.kind
                            == crate::files::vehicle::VehicleKind::TruckTrailer =>
                    {
                        Some("steering_model = 1 is for the car and the 4WS vehicle")
                    }
                    spec::Parameter::Fidelity
                        if spec.sweep.plant != crate::sim::setup::PlantChoice::Rapier =>
                    {
                        Some("fidelity = 1 is the Rapier plant's; the sweep runs plant = \"model\"")
                    }
                    _ => None,
                };
                if let Some(why) = problem {
                    let text = crate::files::read(path).map_err(Box::new)?;
                    let mut c = crate::files::Check::new(path, &text);
                    c.fail(
                        &format!("axis[{i}]"),
                        "values",
                        "1",
                        format!(
                            "{why} (world {} runs on {:?})",
                            f.display(),
                            s.vehicle.vehicle.name
                        ),
                    );
                    c.finish().map_err(Box::new)?;
                }
            }
            // The resolved files, not their paths: an edited world changes the sweep.
            digest.push_str(&toml::to_string(&s).unwrap_or_default());
            worlds.push(s);
        }
        let mut sweep = Self {
            fingerprint: fnv1a(digest.as_bytes()),
            spec,
            world_files,
            worlds,
            cases: Vec::new(),
        };
        sweep.cases = sweep.enumerate();
        if sweep.cases.is_empty() {
            return Err(SweepError::Empty(format!(
                "{}: sweep.controllers: no controller applies to any world \
                 (flatness needs a velocity world and the car)",
                path.display()
            )));
        }
        Ok(sweep)
    }

    fn enumerate(&self) -> Vec<Case> {
        let axis_points = self.spec.axis_points();
        let samples = self.spec.sweep.samples;
        let mut cases = Vec::new();
        for (wi, world) in self.worlds.iter().enumerate() {
            // Points of this world: the axis points, then the draws (or the world as is).
            let mut points: Vec<BTreeMap<Parameter, f64>> = axis_points.clone();
            for s in 0..samples {
                points.push(self.draw(wi, s));
            }
            if points.is_empty() {
                points.push(BTreeMap::new());
            }
            for controller in &self.spec.sweep.controllers {
                if !applies(controller, world) {
                    continue;
                }
                let estimators = match (controller.choice(), &self.spec.sweep.estimators) {
                    (ControllerChoice::Flatness, _) => vec![EstimatorChoice::Dfkf],
                    (_, list) if list.is_empty() => vec![EstimatorChoice::HinfKf],
                    (_, list) => list.clone(),
                };
                for estimator in estimators {
                    for (pi, params) in points.iter().enumerate() {
                        let stream = ((wi as u64) << 32) | pi as u64;
                        cases.push(Case {
                            index: cases.len(),
                            world: wi,
                            controller: controller.clone(),
                            estimator,
                            point: pi,
                            params: params.clone(),
                            seed: derive_seed(self.spec.sweep.seed, stream),
                        });
                    }
                }
            }
        }
        cases
    }

    /// Monte-Carlo draw `s` of world `wi` (the same for every controller).
    fn draw(&self, wi: usize, s: usize) -> BTreeMap<Parameter, f64> {
        let stream = (1u64 << 63) | ((wi as u64) << 32) | s as u64;
        let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(self.spec.sweep.seed, stream));
        self.spec
            .random
            .iter()
            .map(|r| {
                let (lo, hi) = r.parameter.range();
                let v = match r.distribution {
                    Distribution::Uniform => {
                        let (a, b) = (r.min.unwrap_or(lo), r.max.unwrap_or(hi));
                        a + (b - a) * rng.random::<f64>()
                    }
                    Distribution::Normal => {
                        let n: f64 = rng.sample(rand_distr::StandardNormal);
                        r.mean.unwrap_or(0.0) + r.std.unwrap_or(0.0) * n
                    }
                };
                (r.parameter, v.clamp(lo, hi))
            })
            .collect()
    }

    /// The scenario of `case`.
    #[must_use]
    pub fn scenario(&self, case: &Case) -> Scenario {
        let mut s = self.worlds[case.world].clone();
        s.run.controller = case.controller.choice();
        s.run.estimator = case.estimator;
        if let Some(theta) = self.spec.sweep.estimator_theta {
            s.vehicle.estimator.theta = theta;
        }
        s.run.controller_exec = case.controller.exec().map(str::to_owned);
        s.run.controller_lib = case.controller.library().map(str::to_owned);
        s.run.seed = case.seed;
        if let Some(d) = self.spec.sweep.duration_s {
            s.world.world.duration_s = d.min(s.world.world.duration_s);
        }
        for (p, v) in &case.params {
            p.apply(&mut s, *v);
        }
        // A road world's speeds may have changed: its run ends with its route.
        s.fit_road_duration();
        if s.world.ground.roughness_amplitude_m > 0.0 {
            cover_path_with_ground(&mut s);
        }
        s
    }

    /// The cases of shard `(i, n)` (all when `None`).
    #[must_use]
    pub fn shard(&self, shard: Option<(usize, usize)>) -> Vec<&Case> {
        self.cases
            .iter()
            .filter(|c| shard.is_none_or(|(i, n)| c.index % n == i))
            .collect()
    }
}

/// Centres the heightfield on the reference path and sizes it to cover it (a rough
/// road is only rough where the vehicle drives).
fn cover_path_with_ground(s: &mut Scenario) {
    let setup = crate::sim::setup::Setup::new(s);
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for x in &setup.reference.x {
        for i in 0..2 {
            lo[i] = lo[i].min(x[i]);
            hi[i] = hi[i].max(x[i]);
        }
    }
    if lo[0].is_finite() && hi[0].is_finite() {
        let g = &mut s.world.ground;
        g.center_x_m = 0.5 * (lo[0] + hi[0]);
        g.center_y_m = 0.5 * (lo[1] + hi[1]);
        // The path's extent and a margin, within the heightfield's cell budget.
        g.size_m = ((hi[0] - lo[0]).max(hi[1] - lo[1]) + 60.0).min(4000.0 * g.cell_m);
    }
}

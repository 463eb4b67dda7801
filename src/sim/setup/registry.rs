//! Controllers registered by name: a program built on the library registers its own
//! controllers, and sweep files (and scenarios) name them as `lib:NAME`, so a user's
//! controller meets the same cases as H∞ and the baselines.
//!
//! ```
//! use agvlab::control::geometric::{GeometricController, LateralLaw, Platform};
//! use agvlab::sim::setup::registry;
//!
//! // A softer Stanley, under its own name; a sweep file then lists "lib:stanley-soft".
//! registry::register("stanley-soft", |scenario, setup| {
//!     let platform = Platform::of(&setup.design).expect("a path-tracking design model");
//!     let law = LateralLaw::Stanley { k: 1.0, k_s: 2.0 };
//!     Box::new(GeometricController::new(platform, law, Some(scenario.limits())))
//! });
//! assert!(registry::names().contains(&"stanley-soft".to_owned()));
//! // … then agvlab::sweep::Sweep::load(path) and agvlab::sweep::run(&sweep, &options)
//! ```

use std::collections::BTreeMap;
use std::sync::{Arc, Mutex, OnceLock};

use super::design::Setup;
use super::scenario::Scenario;
use crate::control::Controller;

/// Builds a controller for a scenario (its files, choices, seed) and its setup (design
/// model, reference).
pub type Factory = Arc<dyn Fn(&Scenario, &Setup) -> Box<dyn Controller> + Send + Sync>;

fn table() -> &'static Mutex<BTreeMap<String, Factory>> {
    static TABLE: OnceLock<Mutex<BTreeMap<String, Factory>>> = OnceLock::new();
    TABLE.get_or_init(|| Mutex::new(BTreeMap::new()))
}

/// Registers `factory` as `name` (a later registration of the same name replaces it).
pub fn register(
    name: &str,
    factory: impl Fn(&Scenario, &Setup) -> Box<dyn Controller> + Send + Sync + 'static,
) {
    if let Ok(mut t) = table().lock() {
        t.insert(name.to_owned(), Arc::new(factory));
    }
}

/// The factory registered as `name`.
#[must_use]
pub fn lookup(name: &str) -> Option<Factory> {
    table().lock().ok().and_then(|t| t.get(name).cloned())
}

/// The registered names, sorted.
#[must_use]
pub fn names() -> Vec<String> {
    table()
        .lock()
        .map(|t| t.keys().cloned().collect())
        .unwrap_or_default()
}

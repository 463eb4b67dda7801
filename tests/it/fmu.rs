//! Contract: the FMU's unit (`agvlab::fmu`) is the truth plant as `agvlab run` steps
//! it. Its outputs and inputs carry `series.csv`'s names; driven by a run's applied
//! inputs it reproduces the run's truth bit for bit; a saved state continues bit for
//! bit; bad calls are refused with a message naming the variable, value and rule; a
//! rollover ends it as `fmi2Discard` with `fmi2Terminated`; the archive is
//! deterministic and its resources define the same unit again (the GUID check). The
//! C functions over it are tested through FMPy and libcosim (python/tests/test_fmu.py).

use std::sync::Arc;

use agvlab::files::world::Fidelity;
use agvlab::fmu::package::write_fmu;
use agvlab::fmu::{Causality, Definition};
use agvlab::fmu::{Instance, Status};
use agvlab::sim::setup::{ControllerChoice, EstimatorChoice, PlantChoice, Scenario};

use crate::common;

fn scenario(world: &str, vehicle: Option<&str>, seconds: f64) -> Scenario {
    let mut s = Scenario::load(
        &common::root().join("worlds").join(format!("{world}.toml")),
        vehicle
            .map(|v| common::root().join("vehicles").join(format!("{v}.toml")))
            .as_deref(),
        ControllerChoice::Hinf,
        EstimatorChoice::HinfKf,
        PlantChoice::Rapier,
        None,
    )
    .unwrap_or_else(|e| panic!("{e}"));
    s.world.world.duration_s = seconds;
    s
}

fn definition(s: &Scenario) -> Arc<Definition> {
    Arc::new(Definition::new(&s.vehicle, Some(s), "test").expect("definition"))
}

fn started(def: &Arc<Definition>) -> Instance {
    let mut i = Instance::new(Arc::clone(def));
    assert_eq!(i.setup_experiment(0.0), Status::Ok);
    assert_eq!(i.enter_initialization(), Status::Ok);
    assert_eq!(i.exit_initialization(), Status::Ok);
    i
}

fn vr(def: &Definition, name: &str) -> u32 {
    def.value_reference(name)
        .unwrap_or_else(|| panic!("no variable {name}"))
}

/// The unit driven by the run's applied inputs (`u_*` at each row, held over the
/// control period) gives the run's `truth_*` at every row, bit for bit.
fn replay(world: &str, vehicle: Option<&str>, seconds: f64) {
    replay_on(world, vehicle, seconds, Fidelity::Multibody);
}

/// [`replay`] with the world's `[plant] fidelity` set to `fidelity`.
fn replay_on(world: &str, vehicle: Option<&str>, seconds: f64, fidelity: Fidelity) {
    let mut s = scenario(world, vehicle, seconds);
    s.world.plant.fidelity = fidelity;
    let run = agvlab::sim::run(&s).expect("runs");
    let cols = run.columns();
    let def = definition(&s);
    let names = |prefix: &str| -> Vec<String> {
        cols.names
            .iter()
            .filter(|n| n.starts_with(prefix))
            .cloned()
            .collect()
    };
    let outputs: Vec<String> = def
        .variables()
        .iter()
        .filter(|v| v.causality == Causality::Output && v.name.starts_with("truth_"))
        .map(|v| v.name.clone())
        .collect();
    let inputs: Vec<String> = def
        .variables()
        .iter()
        .filter(|v| v.causality == Causality::Input)
        .map(|v| v.name.clone())
        .collect();
    assert_eq!(
        outputs,
        names("truth_"),
        "{world}: the FMU's truth outputs are series.csv's"
    );
    assert_eq!(
        inputs,
        names("u_"),
        "{world}: the FMU's inputs are series.csv's"
    );
    let col = |n: &str| cols.column(n).expect("column");
    let u: Vec<Vec<f64>> = inputs.iter().map(|n| col(n)).collect();
    let truth: Vec<Vec<f64>> = outputs.iter().map(|n| col(n)).collect();
    let mut fmu = started(&def);
    let dt = 1.0 / s.world.rates.control_hz;
    for k in 0..cols.rows {
        for (j, name) in outputs.iter().enumerate() {
            let got = fmu.get_real(vr(&def, name)).expect("output");
            assert!(
                got.to_bits() == truth[j][k].to_bits(),
                "{world}: {name} at row {k}: FMU {got}, run {}",
                truth[j][k]
            );
        }
        if k + 1 == cols.rows {
            break;
        }
        for (j, name) in inputs.iter().enumerate() {
            assert_eq!(fmu.set_real(vr(&def, name), u[j][k]), Status::Ok);
        }
        #[allow(clippy::cast_precision_loss)]
        let t = k as f64 * dt;
        assert_eq!(fmu.do_step(t, dt), Status::Ok, "{:?}", fmu.take_messages());
    }
}

#[test]
fn replaying_a_runs_inputs_gives_its_truth_bit_for_bit() {
    replay("car_path_3", None, 6.0);
    replay("ws4_agv_slalom", None, 4.0);
    replay("truck_agv_turn", None, 6.0);
    // A road world: the surface mesh, bank and grade.
    replay("road_car_motorway_ramp", None, 4.0);
}

#[test]
fn the_unit_runs_the_worlds_fidelity() {
    // A world on the reduced plant packs it: the unit replays the reduced run.
    replay_on("car_path_3", None, 4.0, Fidelity::Reduced);
    replay_on("truck_agv_turn", None, 4.0, Fidelity::Reduced);
    // A saved state of the reduced truck (its trailer on the impulse-joint hitch, whose
    // solver carries impulses from step to step) continues bit for bit.
    let mut s = scenario("truck_agv_turn", None, 20.0);
    s.world.plant.fidelity = Fidelity::Reduced;
    let def = definition(&s);
    let (v, w) = (vr(&def, "u_v_mps"), vr(&def, "u_omega_radps"));
    let mut a = started(&def);
    let drive = |i: &mut Instance, k: usize| {
        #[allow(clippy::cast_precision_loss)]
        let t = k as f64 * 0.01;
        i.set_real(v, 2.0);
        i.set_real(w, 0.15 * (0.5 * t).sin());
        assert_eq!(i.do_step(t, 0.01), Status::Ok);
    };
    for k in 0..200 {
        drive(&mut a, k);
    }
    let saved = a.clone();
    for k in 200..400 {
        drive(&mut a, k);
    }
    let first = a.real_outputs().to_vec();
    assert_eq!(a.restore(&saved), Status::Ok);
    for k in 200..400 {
        drive(&mut a, k);
    }
    assert!(
        first
            .iter()
            .zip(a.real_outputs())
            .all(|(x, y)| x.to_bits() == y.to_bits())
    );
}

#[test]
fn a_saved_state_continues_bit_for_bit() {
    let s = scenario("car_path_3", None, 20.0);
    let def = definition(&s);
    let steer = vr(&def, "u_steer_rad");
    let torque = vr(&def, "u_torque_nm");
    let mut a = started(&def);
    let drive = |i: &mut Instance, k: usize| {
        #[allow(clippy::cast_precision_loss)]
        let t = k as f64 * 0.01;
        i.set_real(steer, 0.05 * (0.7 * t).sin());
        i.set_real(torque, 150.0);
        assert_eq!(i.do_step(t, 0.01), Status::Ok);
    };
    for k in 0..300 {
        drive(&mut a, k);
    }
    let saved = a.clone();
    for k in 300..500 {
        drive(&mut a, k);
    }
    let first = a.real_outputs().to_vec();
    assert_eq!(a.restore(&saved), Status::Ok);
    for k in 300..500 {
        drive(&mut a, k);
    }
    let again = a.real_outputs().to_vec();
    assert!(
        first
            .iter()
            .zip(&again)
            .all(|(x, y)| x.to_bits() == y.to_bits())
    );
    // And it moved: the state is not a constant.
    let saved_x = saved.real_outputs()[0];
    assert!(
        (first[0] - saved_x).abs() > 20.0,
        "{} vs {saved_x}",
        first[0]
    );
}

#[test]
fn bad_calls_are_refused_with_their_reason() {
    let s = scenario("car_path_3", None, 20.0);
    let def = definition(&s);
    let steer = vr(&def, "u_steer_rad");
    let mu = vr(&def, "friction_coefficient");
    let seed = vr(&def, "seed");
    let x = vr(&def, "truth_x_m");
    let mut i = Instance::new(Arc::clone(&def));
    let msg = |i: &mut Instance| {
        i.take_messages()
            .into_iter()
            .map(|(_, m)| m)
            .collect::<Vec<_>>()
            .join("\n")
    };
    // Outputs before initialization, a step before it.
    assert!(i.get_real(x).is_err());
    assert!(msg(&mut i).contains("truth_x_m"));
    assert_eq!(i.do_step(0.0, 0.01), Status::Error);
    let _ = msg(&mut i);
    // Parameters: range, type; accepted before the plant is built.
    assert_eq!(i.set_real(mu, 7.0), Status::Error);
    assert!(msg(&mut i).contains("friction_coefficient = 7 is outside [0.05, 2]"));
    assert_eq!(i.set_real(seed, 3.0), Status::Error);
    assert!(msg(&mut i).contains("is seed of type Integer, not Real"));
    assert_eq!(i.set_integer(seed, 11), Status::Ok);
    assert_eq!(i.set_real(9999, 1.0), Status::Error);
    assert!(msg(&mut i).contains("no variable has value reference 9999"));
    assert_eq!(i.setup_experiment(0.0), Status::Ok);
    assert_eq!(i.enter_initialization(), Status::Ok);
    assert_eq!(i.exit_initialization(), Status::Ok);
    assert_eq!(i.set_real(mu, 0.5), Status::Error);
    assert!(msg(&mut i).contains("fixed parameter"));
    // Inputs: NaN refused (the value kept), out of range clamped with a warning.
    assert_eq!(i.set_real(steer, 0.1), Status::Ok);
    assert_eq!(i.set_real(steer, f64::NAN), Status::Error);
    assert!(msg(&mut i).contains("u_steer_rad = NaN: not a finite number"));
    assert_eq!(i.get_real(steer), Ok(0.1));
    assert_eq!(i.set_real(steer, 2.0), Status::Warning);
    assert!(msg(&mut i).contains("clamped to 0.5235987755982988"));
    assert_eq!(i.set_real(x, 1.0), Status::Error);
    assert!(msg(&mut i).contains("is an output"));
    // Steps: a whole number of physics steps, from where the plant is.
    assert_eq!(i.do_step(0.0, 0.0105), Status::Error);
    assert!(msg(&mut i).contains("not a whole number of physics steps of 0.001 s"));
    assert_eq!(i.do_step(0.5, 0.01), Status::Error);
    assert!(msg(&mut i).contains("the plant is at 0 s"));
    // FMPy's and libcosim's steps are differences of grid times (not exactly 0.01).
    assert_eq!(i.do_step(0.0, 0.010_000_000_000_000_002), Status::Ok);
    assert_eq!(i.do_step(0.01, 0.009_999_999_999_999_998), Status::Ok);
    assert_eq!(i.do_step(0.02, 0.05), Status::Ok);
    assert!((i.time() - 0.07).abs() < 1e-12);
    assert_eq!(i.get_integer(seed), Ok(11));
}

#[test]
fn a_rollover_ends_the_unit_as_discard() {
    // A tall car on a grippy road, full steer at speed: it tips.
    let mut s = scenario("car_path_3", None, 20.0);
    s.vehicle.chassis.cog_height_m = 1.6;
    s.vehicle.tires.friction_coefficient = 1.5;
    let def = definition(&s);
    let mut i = started(&def);
    i.set_real(vr(&def, "u_steer_rad"), 0.5);
    let mut status = Status::Ok;
    for k in 0..500 {
        #[allow(clippy::cast_precision_loss)]
        let t = k as f64 * 0.01;
        status = i.do_step(t, 0.01);
        if status != Status::Ok {
            break;
        }
    }
    assert_eq!(status, Status::Discard);
    assert!(i.has_ended());
    let why = i.ended_because().expect("a reason").to_owned();
    assert!(why.starts_with("rollover at t = "), "{why}");
    let t = i.time();
    assert_eq!(i.do_step(t, 0.01), Status::Error);
    assert!(
        i.take_messages()
            .iter()
            .any(|(_, m)| m.contains("the plant has ended"))
    );
}

#[test]
fn the_archive_is_deterministic_and_its_resources_define_the_unit_again() {
    let dir = std::env::temp_dir().join(format!("agvlab-fmu-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("dir");
    // Any bytes stand for the library here (the C functions are tested through FMPy).
    let lib = dir.join("libagvlab_fmu.so");
    std::fs::write(&lib, b"not a library").expect("write");
    let s = scenario("road_car_urban", None, 20.0);
    let mut def = Definition::new(&s.vehicle, Some(&s), "vehicles/car.toml").expect("definition");
    let map = def.map_source().map(std::path::Path::to_path_buf);
    assert!(
        map.as_ref()
            .is_some_and(|m| m.ends_with("roads/urban_grid.xodr")),
        "{map:?}"
    );
    let a = write_fmu(&mut def, map.as_deref(), &lib, &dir.join("a.fmu")).expect("a");
    let b = write_fmu(&mut def, map.as_deref(), &lib, &dir.join("b.fmu")).expect("b");
    let bytes = |p: &std::path::Path| std::fs::read(p).expect("read");
    assert_eq!(
        bytes(&a.path),
        bytes(&b.path),
        "the same unit gives the same bytes"
    );
    let names: Vec<&str> = a.entries.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(
        names,
        [
            "modelDescription.xml",
            "binaries/linux64/agvlab.so",
            "resources/agvlab-unit.toml",
            "resources/roads/urban_grid.xodr",
        ]
    );
    // Unpacked, the resources define the unit again: same GUID, same variables.
    let unpacked = dir.join("unpacked");
    let mut zip = zip::ZipArchive::new(std::fs::File::open(&a.path).expect("open")).expect("zip");
    zip.extract(&unpacked).expect("extract");
    let again = Definition::load(&unpacked.join("resources")).expect("loads");
    assert_eq!(again.check_guid(&a.guid), Ok(()));
    assert_eq!(again.variables(), def.variables());
    let xml = std::fs::read_to_string(unpacked.join("modelDescription.xml")).expect("xml");
    assert!(xml.contains(&format!("guid=\"{}\"", a.guid)));
    // Another GUID, or an edited resource, is refused with the reason.
    let err = again
        .check_guid("{00000000-0000-0000-0000-000000000000}")
        .expect_err("other");
    assert!(err.contains("are of different FMUs"), "{err}");
    std::fs::write(
        unpacked.join("resources/roads/urban_grid.xodr"),
        b"<OpenDRIVE/>",
    )
    .expect("edit");
    let edited = Definition::load(&unpacked.join("resources"));
    match edited {
        Err(e) => assert!(e.0.contains("urban_grid.xodr"), "{}", e.0),
        Ok(d) => assert!(d.check_guid(&a.guid).is_err()),
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_unit_without_a_world_starts_at_rest_on_flat_ground() {
    let vehicle = common::vehicle("truck_trailer");
    let def =
        Arc::new(Definition::new(&vehicle, None, "vehicles/truck_trailer.toml").expect("def"));
    let names: Vec<&str> = def.variables().iter().map(|v| v.name.as_str()).collect();
    for n in [
        "initial_trailer_heading_rad",
        "u_v_mps",
        "u_omega_radps",
        "truth_xi_m",
        "tractor_x_m",
        "tire_tl_fz_n",
        "wheels_lifted",
    ] {
        assert!(names.contains(&n), "{n} in {names:?}");
    }
    assert!(def.experiment().is_none());
    let mut i = Instance::new(Arc::clone(&def));
    i.set_real(vr(&def, "initial_speed_mps"), 5.0);
    i.enter_initialization();
    i.exit_initialization();
    i.set_real(vr(&def, "u_v_mps"), 5.0);
    for k in 0..200 {
        #[allow(clippy::cast_precision_loss)]
        let t = k as f64 * 0.01;
        assert_eq!(i.do_step(t, 0.01), Status::Ok);
    }
    // Two seconds at 5 m/s straight ahead: about 10 m along X, loads on all six tires.
    let x = i.get_real(vr(&def, "tractor_x_m")).expect("x");
    assert!((x - 10.0).abs() < 0.5, "{x}");
    let fz = i.get_real(vr(&def, "tire_tl_fz_n")).expect("fz");
    assert!(fz > 1000.0, "{fz}");
}

/// Every reading a run's estimator was handed, per control step: `(sensor, y,
/// t_valid)`.
#[derive(Default)]
struct Readings(Vec<Vec<(usize, Vec<f64>, f64)>>);

impl agvlab::sim::Observer for Readings {
    fn readings(&mut self, arrived: &agvlab::sim::Arrived<'_>) {
        self.0.push(
            arrived
                .readings
                .iter()
                .map(|r| (r.sensor, r.y.iter().copied().collect(), r.t_valid_s))
                .collect(),
        );
    }
    fn step(&mut self, _t_s: f64, _plant: &dyn agvlab::plant::Plant) {}
}

#[test]
fn with_sensors_the_unit_reads_as_the_run_does() {
    // RTK GNSS with latency and a wandering bias, an IMU, wheel encoders; outages and
    // multipath; the truck's GNSS on its tractor and its hitch-angle sensor.
    sensors_as_in_the_run("car_agv_lane_change");
    sensors_as_in_the_run("ws4_agv_lane_change_multipath");
    sensors_as_in_the_run("truck_agv_turn_outage");
    // Without a world, or a world without sensors: refused with the reason.
    let bare = Definition::new(&common::vehicle("car"), None, "car").expect("def");
    assert!(
        bare.with_sensors()
            .expect_err("no world")
            .0
            .contains("--world")
    );
}

fn sensors_as_in_the_run(world: &str) {
    let s = scenario(world, None, 8.0);
    let mut seen = Readings::default();
    let run = agvlab::sim::Run::new(&s)
        .observer(&mut seen)
        .go()
        .expect("runs");
    let cols = run.columns();
    let def = Arc::new(
        Definition::new(&s.vehicle, Some(&s), "test")
            .and_then(Definition::with_sensors)
            .expect("definition"),
    );
    let names: Vec<String> = def.variables().iter().map(|v| v.name.clone()).collect();
    for n in ["sensor0_gnss_t_valid_s", "sensor0_gnss_count"] {
        assert!(names.iter().any(|m| m == n), "{n} in {names:?}");
    }
    let kinds: Vec<&str> = s.world.sensors.iter().map(|x| x.kind.as_str()).collect();
    let channels: Vec<Vec<u32>> = (0..kinds.len())
        .map(|i| {
            def.variables()
                .iter()
                .enumerate()
                .filter(|(_, v)| {
                    v.name.starts_with(&format!("sensor{i}_{}_", kinds[i]))
                        && !v.name.ends_with("_t_valid_s")
                        && !v.name.ends_with("_count")
                })
                .map(|(j, _)| u32::try_from(j).expect("vr"))
                .collect()
        })
        .collect();
    let inputs: Vec<(u32, Vec<f64>)> = def
        .variables()
        .iter()
        .filter(|v| v.causality == Causality::Input)
        .map(|v| (vr(&def, &v.name), cols.column(&v.name).expect("u")))
        .collect();
    let mut fmu = Instance::new(Arc::clone(&def));
    fmu.enter_initialization();
    // The loop's first reading sees the actuators' initial input, the reference's u_d(0).
    let setup = agvlab::sim::setup::Setup::new(&s);
    let u0 = setup.reference.at(0).1.clone();
    for (j, (r, _)) in inputs.iter().enumerate() {
        fmu.set_real(*r, u0[j]);
    }
    fmu.exit_initialization();
    let mut latest: Vec<Option<(Vec<f64>, f64)>> = vec![None; kinds.len()];
    let mut count = vec![0; kinds.len()];
    let mut compared = 0;
    for k in 0..cols.rows {
        for (sensor, y, t) in &seen.0[k] {
            latest[*sensor] = Some((y.clone(), *t));
            count[*sensor] += 1;
        }
        for (i, kind) in kinds.iter().enumerate() {
            let n = fmu
                .get_integer(vr(&def, &format!("sensor{i}_{kind}_count")))
                .expect("count");
            assert_eq!(
                n, count[i],
                "{world}: sensor {i} ({kind}) count at step {k}"
            );
            if let Some((y, t)) = &latest[i] {
                let got: Vec<f64> = channels[i]
                    .iter()
                    .map(|&c| fmu.get_real(c).expect("channel"))
                    .collect();
                assert!(
                    got.iter().zip(y).all(|(a, b)| a.to_bits() == b.to_bits()),
                    "{world}: sensor {i} ({kind}) at step {k}: {got:?} vs {y:?}"
                );
                let tv = fmu
                    .get_real(vr(&def, &format!("sensor{i}_{kind}_t_valid_s")))
                    .expect("t");
                assert_eq!(tv.to_bits(), t.to_bits(), "sensor {i} t_valid at step {k}");
                compared += 1;
            }
        }
        if k + 1 == cols.rows {
            break;
        }
        for (r, u) in &inputs {
            fmu.set_real(*r, u[k]);
        }
        #[allow(clippy::cast_precision_loss)]
        let t = k as f64 * 0.01;
        assert_eq!(fmu.do_step(t, 0.01), Status::Ok);
    }
    assert!(count.iter().all(|&n| n > 10), "{count:?}");
    assert!(compared > 1000, "{compared}");
    // Without a world, or a world without sensors: refused with the reason.
    let bare = Definition::new(&common::vehicle("car"), None, "car").expect("def");
    assert!(
        bare.with_sensors()
            .expect_err("no world")
            .0
            .contains("--world")
    );
}

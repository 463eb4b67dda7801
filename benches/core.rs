//! Benchmarks: Riccati solves (cold and warm-started) for the three vehicles' design
//! models, one full H∞ controller step, one H∞ KF step, one Rapier physics step (car,
//! 4WS), Rapier's own step for the same multibodies without agvlab, a whole 20 s car
//! closed loop on the Rapier plant, the FMU's `doStep` against the plant it wraps, and
//! a small sweep on one and two workers (the parallel speed-up).
//!
//! Warm starts use the `P` of the previous control step (10 ms earlier on a smooth
//! trajectory), which is what the controller does at every step.
#![allow(missing_docs)]

use std::hint::black_box;

use agvlab::control::hinf::{HinfController, HinfTuning};
use agvlab::estimate::hinf_kf::{FilterConfig, HinfKalmanFilter};
use agvlab::estimate::measurement::LinearMeasurement;
use agvlab::files::vehicle::VehicleSpec;
use agvlab::files::world::Fidelity;
use agvlab::math::linalg;
use agvlab::math::riccati::{CareOptions, CareProblem, solve_care};
use agvlab::model::car::{CarModel, CarParams, CarState};
use agvlab::model::truck_trailer::{TrailerAxleModel, TruckTrailerParams};
use agvlab::model::ws4::{Ws4Model, Ws4Params};
use agvlab::model::{DynamicModel, ModelForm};
use agvlab::plant::Plant;
use agvlab::plant::rapier::assembly::HitchJoint;
use agvlab::plant::rapier::{PlantWorld, RapierPlant};
use agvlab::presets;
use agvlab::sim;
use agvlab::sim::setup::{ControllerChoice, EstimatorChoice, PlantChoice, Scenario};
use agvlab::telemetry::{self, RerunRecorder};
use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::DVector;

fn problem_at<M: DynamicModel>(
    model: &M,
    x: &DVector<f64>,
    u: &DVector<f64>,
    t: &HinfTuning,
) -> CareProblem {
    let j = model.jacobians(x, u);
    t.care_problem(j.a, j.b)
}

/// Cold and warm solves at `x1`, the warm start being the solution at `x0`.
fn bench_care<M: DynamicModel>(
    c: &mut Criterion,
    name: &str,
    model: &M,
    x0: &DVector<f64>,
    x1: &DVector<f64>,
    u: &DVector<f64>,
    t: &HinfTuning,
) {
    let before = problem_at(model, x0, u, t);
    let now = problem_at(model, x1, u, t);
    let opts = CareOptions::default();
    let p_prev = solve_care(&before, &opts, None).expect("feasible").p;
    c.bench_function(&format!("care/{name}/cold"), |b| {
        b.iter(|| solve_care(black_box(&now), &opts, None).expect("feasible"))
    });
    c.bench_function(&format!("care/{name}/warm"), |b| {
        b.iter(|| solve_care(black_box(&now), &opts, Some(black_box(&p_prev))).expect("feasible"))
    });
}

fn riccati(c: &mut Criterion) {
    let car = CarModel::new(CarParams::mid_size_car(), ModelForm::Affine);
    let x0 = DVector::from_column_slice(&[0.0, 0.0, 10.0, 0.1, 0.0, 0.1]);
    let x1 = DVector::from_column_slice(&[0.1, 0.0, 10.01, 0.1, 0.001, 0.1]);
    let u = DVector::from_column_slice(&[50.0, 0.02]);
    bench_care(c, "car_6x2", &car, &x0, &x1, &u, &presets::car_tuning(10.0));

    let ws4 = Ws4Model::new(Ws4Params::utility_vehicle(), ModelForm::Affine);
    let u = DVector::from_column_slice(&[60.0, 0.02, -0.01]);
    bench_care(c, "ws4_6x3", &ws4, &x0, &x1, &u, &presets::ws4_tuning(10.0));

    let truck = TrailerAxleModel {
        params: TruckTrailerParams::light_truck(),
    };
    let y0 = DVector::from_column_slice(&[0.0, 0.0, 0.1, 0.05]);
    let y1 = DVector::from_column_slice(&[0.05, 0.0, 0.101, 0.051]);
    let u = DVector::from_column_slice(&[5.0, 0.05]);
    bench_care(
        c,
        "truck_4x2",
        &truck,
        &y0,
        &y1,
        &u,
        &presets::truck_tuning(10.0),
    );
}

fn controller_and_filter(c: &mut Criterion) {
    let car = CarModel::new(CarParams::mid_size_car(), ModelForm::Affine);
    let mut ctrl = HinfController::new(car, presets::car_tuning(10.0), Some(presets::car_limits()))
        .expect("tuning");
    let xd = DVector::from_column_slice(&[0.0, 0.0, 10.0, 0.0, 0.0, 0.0]);
    let ud = DVector::zeros(2);
    let mut x = DVector::from_column_slice(&[0.0, 0.2, 10.0, 0.0, 0.01, 0.0]);
    let _ = ctrl.step(&x, &xd, &ud);
    let mut k = 0_u32;
    c.bench_function("hinf_step/car (linearize + warm solve + gain)", |b| {
        b.iter(|| {
            // A slightly different point each step, as in a run (cycling, so that the
            // state stays in the same region however many iterations criterion runs).
            k = (k + 1) % 200;
            x[1] = 0.2 + 1e-3 * f64::from(k);
            x[4] = 0.01 + 1e-4 * f64::from(k);
            black_box(ctrl.step(black_box(&x), &xd, &ud))
        })
    });

    let cfg = FilterConfig::diagonal(
        &[1e-4, 1e-4, 0.05, 0.05, 1e-4, 1e-3],
        &[1.0, 1.0, 0.25, 0.25, 0.01, 0.01],
        0.01,
    );
    let mut kf = HinfKalmanFilter::new(car, xd.clone(), cfg);
    let sensors = LinearMeasurement::velocities_and_heading(CarState::NAMES);
    let r = linalg::diag(&[4e-4, 4e-4, 4e-6]);
    let y = DVector::from_column_slice(&[10.0, 0.0, 0.0]);
    let u = DVector::from_column_slice(&[10.0, 0.01]);
    c.bench_function("hinf_kf_step/car (predict + correct)", |b| {
        b.iter(|| {
            kf.predict(&u, 0.01);
            black_box(kf.correct(&sensors, black_box(&y), &r).expect("update"))
        })
    });
}

fn truth_plant(c: &mut Criterion) {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    for (name, file, u, x0) in [
        (
            "car",
            "vehicles/car.toml",
            vec![100.0, 0.02],
            [0.0, 0.0, 10.0, 0.0, 0.0, 0.0],
        ),
        (
            "car_mf",
            "vehicles/car_mf.toml",
            vec![100.0, 0.02],
            [0.0, 0.0, 10.0, 0.0, 0.0, 0.0],
        ),
        (
            "ws4",
            "vehicles/ws4.toml",
            vec![200.0, 0.02, -0.01],
            [0.0, 0.0, 10.0, 0.0, 0.0, 0.0],
        ),
        (
            "truck_trailer",
            "vehicles/truck_trailer.toml",
            vec![4.0, 0.05],
            [0.0, 0.0, 0.0, -4.0, 0.0, 0.0],
        ),
    ] {
        let spec = VehicleSpec::load(&root.join(file)).expect("vehicle file");
        let u = DVector::from_column_slice(&u);
        // The multibody, the reduced plant (its trailer on an impulse-joint hitch), and
        // for the truck the reduced plant with the trailer on a multibody link.
        let mut fidelities = vec![
            ("", PlantWorld::default()),
            (
                ", reduced",
                PlantWorld {
                    fidelity: Fidelity::Reduced,
                    ..PlantWorld::default()
                },
            ),
        ];
        if name == "truck_trailer" {
            fidelities.push((
                ", reduced, multibody hitch",
                PlantWorld {
                    fidelity: Fidelity::Reduced,
                    hitch_joint: HitchJoint::Multibody,
                    ..PlantWorld::default()
                },
            ));
        }
        for (label, world) in fidelities {
            let mut plant = RapierPlant::with_world(
                &spec,
                &world,
                &DVector::from_column_slice(&x0),
                4.0,
                0.001,
            );
            c.bench_function(
                &format!("rapier_step/{name}{label} (1 ms physics step, tires, joints)"),
                |b| {
                    b.iter(|| plant.step(black_box(&u), 0.001).expect("finite"));
                },
            );
        }
    }
    // A whole 20 s closed loop: 1 kHz Rapier physics, 100 Hz H∞ + H∞ KF.
    let world = root.join("worlds/car_path_3.toml");
    let mut scenario = Scenario::load(
        &world,
        None,
        ControllerChoice::Hinf,
        EstimatorChoice::HinfKf,
        PlantChoice::Rapier,
        None,
    )
    .expect("scenario");
    scenario.world.world.duration_s = 20.0;
    let mut group = c.benchmark_group("closed_loop");
    group.sample_size(10);
    group.bench_function("car 20 s on rapier (1 kHz physics, 100 Hz control)", |b| {
        b.iter(|| sim::run(black_box(&scenario)).expect("runs"))
    });
    // The same run on the reduced-fidelity plant.
    let mut reduced = scenario.clone();
    reduced.world.plant.fidelity = Fidelity::Reduced;
    group.bench_function("car 20 s on rapier, reduced fidelity", |b| {
        b.iter(|| sim::run(black_box(&reduced)).expect("runs"))
    });
    // The shipped speed schedule's cost: the same run on the fixed weights.
    let mut fixed = scenario.clone();
    fixed.vehicle.controller.tuning = agvlab::files::vehicle::TuningName::Fixed;
    group.bench_function("car 20 s on rapier, fixed weights", |b| {
        b.iter(|| sim::run(black_box(&fixed)).expect("runs"))
    });
    // The same run recorded to an .rrd file (poses at 30 Hz, every series): the cost of
    // telemetry against the plain run above.
    let rrd = std::env::temp_dir().join(format!("agvlab-bench-{}.rrd", std::process::id()));
    group.bench_function("car 20 s on rapier, saving an .rrd", |b| {
        b.iter(|| {
            let rec = telemetry::open(&telemetry::Sink::Save(rrd.clone()), "bench").expect("sink");
            let mut recorder = RerunRecorder::new(rec, &scenario, 30.0).expect("recorder");
            let r = sim::Run::new(black_box(&scenario))
                .observer(&mut recorder)
                .go()
                .expect("runs");
            recorder.finish(&r).expect("finish");
            r
        })
    });
    let _ = std::fs::remove_file(&rrd);
    // The physics rate's price: the same run at 500 Hz and 2 kHz physics (control 100 Hz
    // unchanged; what each rate costs in truth is in `agvlab convergence`).
    for hz in [500.0, 2000.0] {
        let mut rate = scenario.clone();
        rate.world.rates.physics_hz = hz;
        group.bench_function(format!("car 20 s on rapier, {hz} Hz physics"), |b| {
            b.iter(|| sim::run(black_box(&rate)).expect("runs"))
        });
    }
    // The same run with an external controller in Python
    // (examples/controllers/pd_steer.py over the JSON-lines protocol).
    let mut exec = scenario.clone();
    exec.run.controller_exec = Some(format!(
        "python3 {}/examples/controllers/pd_steer.py",
        env!("CARGO_MANIFEST_DIR")
    ));
    group.bench_function("car 20 s on rapier, exec: python3 pd_steer.py", |b| {
        b.iter(|| sim::run(black_box(&exec)).expect("runs"))
    });
    // Baseline in the same run: the same loop on the design-model plant (RK4).
    let mut model = scenario.clone();
    model.run.plant = PlantChoice::Model;
    group.bench_function("car 20 s on the model plant (baseline)", |b| {
        b.iter(|| sim::run(black_box(&model)).expect("runs"))
    });
    group.finish();
}

/// One control step's round trip to an external controller (JSON lines over pipes)
/// with a minimal child that answers the feed-forward.
fn exec_protocol(c: &mut Criterion) {
    use agvlab::control::exec::{ExecController, Hello, Named, PROTOCOL};
    use agvlab::control::{ControlContext, Controller};
    // Two minimal children: Python answering the feed-forward (a user's starting
    // point; it leaves at the run's closing message), and a C line filter answering
    // every line with one fixed object that is both a ready and a command (the
    // transport's own cost; compiled here with `cc`).
    let python = "python3 -u -c 'import sys, json\n\
                  sys.stdin.readline(); print(json.dumps({\"type\": \"ready\"}), flush=True)\n\
                  for line in sys.stdin:\n    m = json.loads(line)\n    \
                  if \"u_d\" not in m: break\n    \
                  print(json.dumps({\"u\": m[\"u_d\"]}), flush=True)'";
    let dir = std::env::temp_dir().join(format!("agvlab-bench-exec-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let source = dir.join("child.c");
    let binary = dir.join("child");
    let _ = std::fs::write(
        &source,
        "#include <stdio.h>\nint main(void) { static char l[1 << 16];\n\
         while (fgets(l, sizeof l, stdin)) {\n\
         fputs(\"{\\\"type\\\":\\\"ready\\\",\\\"u\\\":[100.0,0.0]}\\n\", stdout);\n\
         fflush(stdout); }\nreturn 0; }\n",
    );
    let compiled = std::process::Command::new("cc")
        .args(["-O2", "-o"])
        .arg(&binary)
        .arg(&source)
        .status()
        .is_ok_and(|s| s.success());
    let c_child = binary.display().to_string();
    let mut children = vec![("python3", python)];
    if compiled {
        children.push(("C", c_child.as_str()));
    } else {
        eprintln!("exec bench: no C compiler (cc), the C child is skipped");
    }
    let names = |v: &[&str]| v.iter().map(|n| Named::of(n)).collect::<Vec<_>>();
    let hello = Hello {
        kind: "hello",
        protocol: PROTOCOL,
        role: "controller",
        vehicle_kind: "car".into(),
        vehicle: serde_json::Value::Null,
        world: "bench".into(),
        states: names(&["x_m", "y_m", "vx_mps", "vy_mps", "psi_rad", "r_radps"]),
        angle_states: vec![4],
        inputs: names(&["torque_nm", "steer_rad"]),
        sensors: Vec::new(),
        control_hz: 100.0,
        physics_hz: 1000.0,
        input_limits: [vec![-3000.0, -0.5], vec![3000.0, 0.5]],
        seed: 1,
    };
    let u0 = DVector::from_column_slice(&[100.0, 0.0]);
    let x = DVector::from_column_slice(&[1.0, 0.1, 10.0, 0.0, 0.01, 0.0]);
    let reference = agvlab::reference::Reference {
        x: vec![x.clone()],
        u: vec![u0.clone()],
        dt_s: 0.01,
    };
    for (label, child) in children {
        let mut ctl = ExecController::start(child, &hello, &u0, std::time::Duration::from_secs(30));
        c.bench_function(
            &format!("exec/round trip per control step ({label} child)"),
            |b| {
                let mut k = 0usize;
                b.iter(|| {
                    k += 1;
                    let ctx = ControlContext {
                        #[allow(clippy::cast_precision_loss)]
                        t_s: k as f64 * 0.01,
                        k,
                        dt_s: 0.01,
                        x_hat: &x,
                        covariance: None,
                        x_d: &x,
                        u_d: &u0,
                        reference: &reference,
                        disturbance: None,
                    };
                    let cmd = ctl.step(black_box(&ctx));
                    assert!(cmd.failure.is_none(), "{:?}", cmd.failure);
                    cmd
                });
            },
        );
        ctl.finish("completed");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A sweep on one worker and on two (the parallel speed-up; the ratio of the medians):
/// the first 16 cases of the smoke sweep cut to 2 s, into a fresh directory each time.
fn sweep_parallel(c: &mut Criterion) {
    use agvlab::sweep::{self, SeriesPolicy, Sweep, SweepOptions};
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut s = Sweep::load(&root.join("worlds/sweeps/smoke.toml")).expect("sweep");
    s.spec.sweep.duration_s = Some(2.0);
    s.cases.truncate(16);
    let mut group = c.benchmark_group("sweep");
    group.sample_size(10);
    for jobs in [1usize, 2] {
        let out =
            std::env::temp_dir().join(format!("agvlab-bench-sweep-{jobs}-{}", std::process::id()));
        group.bench_function(format!("16 cases of 2 s, --jobs {jobs}"), |b| {
            b.iter_batched(
                || {
                    let _ = std::fs::remove_dir_all(&out);
                },
                |()| {
                    let options = SweepOptions {
                        jobs,
                        shard: None,
                        out: out.clone(),
                        series: SeriesPolicy::None,
                        progress: false,
                        rerun_save: None,
                    };
                    sweep::run(black_box(&s), &options).expect("runs")
                },
                criterion::BatchSize::PerIteration,
            );
        });
        let _ = std::fs::remove_dir_all(&out);
    }
    group.finish();
}

/// Rapier's own cost for the plant's topologies, without agvlab: a free chassis with
/// `corners` one-DoF prismatic links (the suspension struts), optionally a second free
/// unit on a one-DoF hitch with its own `trailer_corners`, no colliders, no user forces;
/// one pipeline step of 1 ms with the plant's one solver iteration. The floor under
/// the truth plant's physics step: what the multibody and the pipeline cost alone.
fn rapier_floor(c: &mut Criterion) {
    use rapier3d::prelude::*;
    let build = |corners: usize, trailer_corners: Option<usize>| {
        let mut bodies = RigidBodySet::new();
        let mut joints = MultibodyJointSet::new();
        let unit = |bodies: &mut RigidBodySet, x: f64| {
            bodies.insert(
                RigidBodyBuilder::dynamic()
                    .translation(Vector::new(x, 0.0, 0.5))
                    .additional_mass_properties(MassProperties::new(
                        Vector::ZERO,
                        1400.0,
                        Vector::new(500.0, 2000.0, 2200.0),
                    ))
                    .angvel(Vector::new(0.05, 0.02, 0.3))
                    .linvel(Vector::new(10.0, 0.0, 0.0))
                    .can_sleep(false),
            )
        };
        let struts = |bodies: &mut RigidBodySet,
                      joints: &mut MultibodyJointSet,
                      chassis: RigidBodyHandle,
                      x0: f64,
                      n: usize| {
            for i in 0..n {
                let (x, y) = (
                    if i < 2 { 1.2 } else { -1.4 },
                    if i % 2 == 0 { 0.8 } else { -0.8 },
                );
                let body = bodies.insert(
                    RigidBodyBuilder::dynamic()
                        .translation(Vector::new(x0 + x, y, 0.3))
                        .additional_mass_properties(MassProperties::new(
                            Vector::ZERO,
                            40.0,
                            Vector::new(0.6, 0.1, 0.6),
                        ))
                        .can_sleep(false),
                );
                let strut = GenericJointBuilder::new(
                    JointAxesMask::LIN_X
                        | JointAxesMask::LIN_Y
                        | JointAxesMask::ANG_X
                        | JointAxesMask::ANG_Y
                        | JointAxesMask::ANG_Z,
                )
                .local_anchor1(Vector::new(x, y, -0.2));
                joints.insert(chassis, body, strut, true);
            }
        };
        let chassis = unit(&mut bodies, 0.0);
        struts(&mut bodies, &mut joints, chassis, 0.0, corners);
        if let Some(n) = trailer_corners {
            let trailer = unit(&mut bodies, -5.0);
            let hitch = GenericJointBuilder::new(
                JointAxesMask::LIN_X
                    | JointAxesMask::LIN_Y
                    | JointAxesMask::LIN_Z
                    | JointAxesMask::ANG_X
                    | JointAxesMask::ANG_Y,
            )
            .local_anchor1(Vector::new(-2.0, 0.0, 0.0))
            .local_anchor2(Vector::new(3.0, 0.0, 0.0));
            joints.insert(chassis, trailer, hitch, true);
            struts(&mut bodies, &mut joints, trailer, -5.0, n);
        }
        (bodies, joints)
    };
    for (name, corners, trailer) in [
        ("chassis alone (6 DoF, 1 link)", 0, None),
        ("chassis + 2 struts (8 DoF, 3 links)", 2, None),
        ("chassis + 4 struts: car, 4WS (10 DoF, 5 links)", 4, None),
        (
            "truck + 4 struts, trailer + 2 struts (13 DoF, 8 links)",
            4,
            Some(2),
        ),
    ] {
        let (mut bodies, mut multibody_joints) = build(corners, trailer);
        let params = IntegrationParameters {
            dt: 0.001,
            num_solver_iterations: 1,
            ..IntegrationParameters::default()
        };
        let mut pipeline = PhysicsPipeline::new();
        let (mut islands, mut broad_phase, mut narrow_phase) = (
            IslandManager::new(),
            BroadPhaseBvh::new(),
            NarrowPhase::new(),
        );
        let (mut colliders, mut impulse_joints, mut soft_bodies, mut ccd) = (
            ColliderSet::new(),
            ImpulseJointSet::new(),
            SoftBodySet::new(),
            CCDSolver::new(),
        );
        c.bench_function(&format!("rapier_floor/{name}"), |b| {
            b.iter(|| {
                pipeline.step(
                    Vector::ZERO,
                    &params,
                    &mut islands,
                    &mut broad_phase,
                    &mut narrow_phase,
                    &mut bodies,
                    &mut colliders,
                    &mut impulse_joints,
                    &mut multibody_joints,
                    &mut soft_bodies,
                    &mut ccd,
                    &(),
                    &(),
                );
            });
        });
    }
}

/// The FMU's unit (`agvlab::fmu::Instance`, what `fmi2DoStep` calls): the 20 s lane
/// change stepped through it in 10 ms communication steps with a run's applied inputs,
/// against the same physics steps on the plant directly; `closed_loop` has the run
/// itself (with its controller and filter).
fn fmu_unit(c: &mut Criterion) {
    use agvlab::fmu::{Definition, Instance};
    use std::sync::Arc;
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let scenario = Scenario::load(
        &root.join("worlds/car_path_3.toml"),
        None,
        ControllerChoice::Hinf,
        EstimatorChoice::HinfKf,
        PlantChoice::Rapier,
        None,
    )
    .expect("scenario");
    let def = Arc::new(Definition::new(&scenario.vehicle, Some(&scenario), "bench").expect("def"));
    let vr = |n: &str| def.value_reference(n).expect("variable");
    let (steer, torque) = (vr("u_steer_rad"), vr("u_torque_nm"));
    let start = || {
        let mut i = Instance::new(Arc::clone(&def));
        i.enter_initialization();
        i.exit_initialization();
        i.set_real(steer, 0.02);
        i.set_real(torque, 100.0);
        i
    };
    // The lane change's 20 s through the unit, its inputs those of a run, and the same
    // physics steps on the plant directly (one run's state sequence for both: a single
    // step's cost moves with the state, e.g. the speed).
    let run = sim::run(&scenario).expect("runs");
    let cols = run.columns();
    let (us, ut) = (
        cols.column("u_steer_rad").expect("u"),
        cols.column("u_torque_nm").expect("u"),
    );
    let mut group = c.benchmark_group("fmu");
    group.sample_size(10);
    group.bench_function(
        "car 20 s through the unit (2000 doSteps of 10 ms, a run's inputs)",
        |b| {
            b.iter(|| {
                let mut i = start();
                for k in 0..cols.rows - 1 {
                    i.set_real(steer, us[k]);
                    i.set_real(torque, ut[k]);
                    #[allow(clippy::cast_precision_loss)]
                    i.do_step(k as f64 * 0.01, 0.01);
                }
                i
            });
        },
    );
    let fresh = start();
    group.bench_function(
        "car 20 s on the plant directly (20000 physics steps, the same inputs)",
        |b| {
            b.iter(|| {
                let mut plant = fresh.plant().expect("built").clone();
                for k in 0..cols.rows - 1 {
                    let u = DVector::from_column_slice(&[ut[k], us[k]]);
                    for _ in 0..10 {
                        plant.step(black_box(&u), 0.001).expect("finite");
                    }
                }
                plant
            });
        },
    );
    group.finish();
}

criterion_group!(
    benches,
    riccati,
    controller_and_filter,
    truth_plant,
    rapier_floor,
    exec_protocol,
    fmu_unit,
    sweep_parallel
);
criterion_main!(benches);

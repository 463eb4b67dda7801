//! The ROS 2 graph as the loop's blocks: [`Ros2Controller`] takes the controller's
//! place (it publishes the step's clock, transforms, odometry and reference sample,
//! then waits for the command that answers them), [`Ros2Tap`] wraps the estimator and
//! publishes each sensor reading it is handed as its standard message.

use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use nalgebra::{DMatrix, DVector};

use super::graph::{Graph, Received, SensorPublisher, SensorTopic};
use super::msg::{
    Clock, Header, Imu, JointState, NavSatFix, NavSatStatus, Odometry, Path, Point, Pose,
    PoseStamped, PoseWithCovariance, PoseWithCovarianceStamped, Quaternion, TfMessage, Time,
    Transform, TransformStamped, Twist, TwistWithCovariance, Vector3,
};
use crate::control::geometric::SpeedLoop;
use crate::control::{Command, ControlContext, Controller, InputLimits};
use crate::estimate::{DisturbanceEstimate, Estimator, Measurement, Source};
use crate::model::GRAVITY_MPS2;
use crate::sensors::SensorKind;
use crate::spec::vehicle::{VehicleKind, VehicleSpec};

/// How simulated time advances.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pacing {
    /// One control period when the command for it has arrived (deterministic).
    Lockstep,
    /// Paced to the wall clock, `FACTOR` simulated seconds per second; the latest
    /// command is held.
    Realtime(f64),
}

/// The bridge's settings.
#[derive(Debug, Clone, PartialEq)]
pub struct BridgeConfig {
    /// Lockstep or real time.
    pub pacing: Pacing,
    /// How long a step waits for its command before the run ends as
    /// `controller_failed`.
    pub timeout: Duration,
    /// The same for the first step (the controller's node discovering agvlab's).
    pub startup_timeout: Duration,
    /// How often a waiting step publishes its messages again (for a subscriber that
    /// matched since).
    pub republish: Duration,
    /// The local origin of `map` for `NavSatFix`: latitude, longitude (degrees),
    /// altitude (m).
    pub origin: [f64; 3],
}

impl Default for BridgeConfig {
    fn default() -> Self {
        Self {
            pacing: Pacing::Lockstep,
            timeout: Duration::from_secs(5),
            startup_timeout: Duration::from_secs(30),
            republish: Duration::from_millis(100),
            origin: [0.0, 0.0, 0.0],
        }
    }
}

/// The vehicle's frames (REP 105): `base_link` is the car's and 4WS vehicle's CoG, the
/// truck's tractor rear-axle centre; the truck's `trailer` frame sits on its axle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frames {
    kind: VehicleKind,
    hitch_to_axle_m: f64,
    wheelbase_m: f64,
}

impl Frames {
    /// The frames of `vehicle`.
    #[must_use]
    pub fn of(vehicle: &VehicleSpec) -> Self {
        let kind = vehicle.vehicle.kind;
        let (hitch_to_axle_m, wheelbase_m) = match kind {
            VehicleKind::TruckTrailer => {
                let p = vehicle.truck_params();
                (p.hitch_to_axle_m, p.truck_wheelbase_m)
            }
            VehicleKind::Car | VehicleKind::Ws4 => {
                (0.0, vehicle.chassis.lf_m + vehicle.chassis.lr_m)
            }
        };
        Self {
            kind,
            hitch_to_axle_m,
            wheelbase_m,
        }
    }

    /// `(x, y, yaw)` of `base_link` at design state `x`.
    #[must_use]
    pub fn base_link(&self, x: &DVector<f64>) -> (f64, f64, f64) {
        match self.kind {
            VehicleKind::TruckTrailer => (
                x[0] + self.hitch_to_axle_m * x[3].cos(),
                x[1] + self.hitch_to_axle_m * x[3].sin(),
                x[2],
            ),
            VehicleKind::Car | VehicleKind::Ws4 => (x[0], x[1], x[4]),
        }
    }

    /// The indices of `(x, y, yaw)` and of `(v_x, v_y, r)` in the design state (the
    /// truck's has no velocities).
    fn indices(&self) -> ([usize; 3], Option<[usize; 3]>) {
        let velocities = match self.kind {
            VehicleKind::TruckTrailer => None,
            VehicleKind::Car | VehicleKind::Ws4 => Some([2, 3, 5]),
        };
        (self.kind.pose_states(), velocities)
    }
}

fn lock(g: &Arc<Mutex<Graph>>) -> MutexGuard<'_, Graph> {
    g.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// A 6×6 covariance with `(x, y, yaw)` (or `(v_x, v_y, r)`) of `p` at `idx` and the rest
/// unknown (`1e6`).
fn covariance6(p: Option<&DMatrix<f64>>, idx: Option<[usize; 3]>) -> [f64; 36] {
    let mut c = [0.0; 36];
    let slots = [0, 1, 5];
    for i in [2, 3, 4] {
        c[i * 6 + i] = 1e6;
    }
    if let (Some(p), Some(idx)) = (p, idx) {
        for (a, &ia) in slots.iter().zip(&idx) {
            for (b, &ib) in slots.iter().zip(&idx) {
                c[a * 6 + b] = p[(ia, ib)];
            }
        }
    }
    c
}

/// The odometry message of design state `x` at `t` (twist: the state's velocities, or
/// the truck's applied `(v, ω)`).
fn odometry(
    frames: &Frames,
    t: f64,
    x: &DVector<f64>,
    p: Option<&DMatrix<f64>>,
    applied: &DVector<f64>,
) -> Odometry {
    let (bx, by, yaw) = frames.base_link(x);
    let (pose_idx, twist_idx) = frames.indices();
    let twist = match twist_idx {
        Some([vx, vy, r]) => Twist {
            linear: Vector3 {
                x: x[vx],
                y: x[vy],
                z: 0.0,
            },
            angular: Vector3 {
                x: 0.0,
                y: 0.0,
                z: x[r],
            },
        },
        None => Twist {
            linear: Vector3 {
                x: applied.get(0).copied().unwrap_or(0.0),
                y: 0.0,
                z: 0.0,
            },
            angular: Vector3 {
                x: 0.0,
                y: 0.0,
                z: applied.get(1).copied().unwrap_or(0.0),
            },
        },
    };
    Odometry {
        header: Header::at(t, "odom"),
        child_frame_id: "base_link".to_owned(),
        pose: PoseWithCovariance {
            pose: Pose {
                position: Point {
                    x: bx,
                    y: by,
                    z: 0.0,
                },
                orientation: Quaternion::yaw(yaw),
            },
            covariance: covariance6(p, Some(pose_idx)),
        },
        twist: TwistWithCovariance {
            twist,
            covariance: covariance6(p, twist_idx),
        },
    }
}

fn stamped(t: f64, parent: &str, child: &str, x: f64, y: f64, yaw: f64) -> TransformStamped {
    TransformStamped {
        header: Header::at(t, parent),
        child_frame_id: child.to_owned(),
        transform: Transform {
            translation: Vector3 { x, y, z: 0.0 },
            rotation: Quaternion::yaw(yaw),
        },
    }
}

/// The ROS 2 graph in the controller's place.
pub struct Ros2Controller {
    graph: Arc<Mutex<Graph>>,
    config: BridgeConfig,
    frames: Frames,
    limits: InputLimits,
    input_names: Vec<String>,
    max_steer_rad: f64,
    mass_kg: f64,
    wheel_radius_m: f64,
    speed_loop: SpeedLoop,
    applied: DVector<f64>,
    path_sent: bool,
    wall_start: Option<Instant>,
    held: Option<Received>,
}

impl Ros2Controller {
    /// The bridge for `vehicle` (`input_names`: the design model's inputs) on `graph`.
    #[must_use]
    pub fn new(
        graph: Arc<Mutex<Graph>>,
        vehicle: &VehicleSpec,
        input_names: &[&str],
        config: BridgeConfig,
    ) -> Self {
        let limits = vehicle.base_input_limits();
        Self {
            graph,
            config,
            frames: Frames::of(vehicle),
            applied: DVector::zeros(limits.lower.len()),
            limits,
            input_names: input_names.iter().map(|s| (*s).to_owned()).collect(),
            max_steer_rad: vehicle.steering.max_steer_deg.to_radians(),
            mass_kg: vehicle.chassis.mass_kg,
            wheel_radius_m: vehicle.wheels.radius_m,
            speed_loop: SpeedLoop::default(),
            path_sent: false,
            wall_start: None,
            held: None,
        }
    }

    fn publish_path(&self, c: &ControlContext<'_>) {
        let g = lock(&self.graph);
        let poses = c
            .reference
            .x
            .iter()
            .enumerate()
            .map(|(k, x)| {
                #[allow(clippy::cast_precision_loss)]
                let t = k as f64 * c.reference.dt_s;
                let (px, py, yaw) = self.frames.base_link(x);
                PoseStamped {
                    header: Header::at(t, "map"),
                    pose: Pose {
                        position: Point {
                            x: px,
                            y: py,
                            z: 0.0,
                        },
                        orientation: Quaternion::yaw(yaw),
                    },
                }
            })
            .collect();
        let _ = g.path.publish(Path {
            header: Header::at(c.t_s, "map"),
            poses,
        });
    }

    /// The step's messages: clock, transforms, odometry, the reference sample.
    fn publish_step(&self, g: &Graph, c: &ControlContext<'_>) {
        let t = c.t_s;
        let _ = g.clock.publish(Clock {
            clock: Time::from_secs(t),
        });
        let (bx, by, yaw) = self.frames.base_link(c.x_hat);
        let mut transforms = vec![
            stamped(t, "map", "odom", 0.0, 0.0, 0.0),
            stamped(t, "odom", "base_link", bx, by, yaw),
        ];
        if self.frames.kind == VehicleKind::TruckTrailer {
            // The trailer axle behind the hitch (the tractor's rear axle), turned by the
            // hitch angle ψ − θ.
            let gamma = c.x_hat[3] - c.x_hat[2];
            let l = self.frames.hitch_to_axle_m;
            transforms.push(stamped(
                t,
                "base_link",
                "trailer",
                -l * gamma.cos(),
                -l * gamma.sin(),
                gamma,
            ));
        }
        let _ = g.tf.publish(TfMessage { transforms });
        let _ = g.odom.publish(odometry(
            &self.frames,
            t,
            c.x_hat,
            c.covariance,
            &self.applied,
        ));
        let mut reference = odometry(&self.frames, t, c.x_d, None, c.u_d);
        reference.header.frame_id = "map".to_owned();
        let _ = g.reference.publish(reference);
    }

    /// The design input of a command, or why it cannot be one.
    fn input_of(&mut self, r: &Received, c: &ControlContext<'_>) -> Result<DVector<f64>, String> {
        let nu = self.limits.lower.len();
        match r {
            Received::Actuator(js) => {
                let mut u = DVector::zeros(nu);
                for (i, name) in self.input_names.iter().enumerate() {
                    let j = js.name.iter().position(|n| n == name).ok_or_else(|| {
                        let names = if js.name.is_empty() {
                            "it has no names".to_owned()
                        } else {
                            format!("its names are {}", js.name.join(", "))
                        };
                        format!(
                            "/actuator_cmd: the JointState names no {name:?} ({names}; the inputs are {})",
                            self.input_names.join(", ")
                        )
                    })?;
                    let v = *js.position.get(j).ok_or_else(|| {
                        format!(
                            "/actuator_cmd: {name:?} has no position (position has {} values)",
                            js.position.len()
                        )
                    })?;
                    let (lo, hi) = (self.limits.lower[i], self.limits.upper[i]);
                    if !v.is_finite()
                        || v < lo - 1e-9 * lo.abs().max(1.0)
                        || v > hi + 1e-9 * hi.abs().max(1.0)
                    {
                        return Err(format!(
                            "/actuator_cmd: {name} = {v} is outside [{lo}, {hi}]"
                        ));
                    }
                    u[i] = v;
                }
                Ok(u)
            }
            Received::Ackermann(a) => {
                let d = a.drive;
                let (delta, speed, accel) = (
                    f64::from(d.steering_angle),
                    f64::from(d.speed),
                    f64::from(d.acceleration),
                );
                for (field, v) in [
                    ("steering_angle", delta),
                    ("speed", speed),
                    ("acceleration", accel),
                ] {
                    if !v.is_finite() {
                        return Err(format!("/ackermann_cmd: drive.{field} = {v}: not a number"));
                    }
                }
                let max = self.max_steer_rad;
                if delta.abs() > max * (1.0 + 1e-6) {
                    return Err(format!(
                        "/ackermann_cmd: drive.steering_angle = {delta} rad is outside ±{max} rad (the vehicle's max_steer_deg)"
                    ));
                }
                if speed.abs() > 60.0 {
                    return Err(format!(
                        "/ackermann_cmd: drive.speed = {speed} m/s is outside ±60 m/s"
                    ));
                }
                let delta = delta.clamp(-max, max);
                // The drive-by-wire speed loop (the geometric baselines').
                let (v, ff) = (c.x_hat[2], c.u_d[0]);
                Ok(match self.frames.kind {
                    VehicleKind::Car => {
                        let scale = self.mass_kg * self.wheel_radius_m;
                        let torque = self.speed_loop.input(speed, v, ff, scale, c.dt_s);
                        DVector::from_column_slice(&[torque, delta])
                    }
                    VehicleKind::Ws4 => {
                        let force = self.speed_loop.input(speed, v, ff, self.mass_kg, c.dt_s);
                        DVector::from_column_slice(&[force, delta, 0.0])
                    }
                    VehicleKind::TruckTrailer => DVector::from_column_slice(&[
                        speed,
                        speed * delta.tan() / self.frames.wheelbase_m,
                    ]),
                })
            }
        }
    }
}

impl Controller for Ros2Controller {
    fn name(&self) -> &str {
        "ros2"
    }

    fn set_applied_input(&mut self, u: &DVector<f64>) {
        self.applied = u.clone();
    }

    fn step(&mut self, c: &ControlContext<'_>) -> Command {
        if !self.path_sent {
            self.publish_path(c);
            self.path_sent = true;
        }
        let stamp = Time::from_secs(c.t_s);
        let first = c.k == 0;
        let timeout = if first {
            self.config.startup_timeout
        } else {
            self.config.timeout
        };
        let got = {
            let g = lock(&self.graph);
            self.publish_step(&g, c);
            match self.config.pacing {
                Pacing::Lockstep => g.wait(
                    timeout,
                    self.config.republish,
                    |r| r.stamp() == stamp,
                    |g| {
                        self.publish_step(g, c);
                        // A late subscriber of the latched path has it already.
                    },
                ),
                Pacing::Realtime(factor) => {
                    let start = *self.wall_start.get_or_insert_with(Instant::now);
                    let due = start + Duration::from_secs_f64((c.t_s + c.dt_s) / factor);
                    let give_up = Instant::now() + timeout;
                    let mut latest = Ok(None);
                    loop {
                        match g.poll() {
                            Ok(Some(r)) => latest = Ok(Some(r)),
                            Ok(None) => {}
                            Err(e) => {
                                latest = Err(e);
                                break;
                            }
                        }
                        let now = Instant::now();
                        let have = self.held.is_some() || matches!(latest, Ok(Some(_)));
                        if (now >= due && have) || (!have && now >= give_up) {
                            break;
                        }
                        std::thread::sleep(Duration::from_micros(200));
                    }
                    latest
                }
            }
        };
        let r = match got {
            Err(e) => return failed(e.to_string()),
            Ok(Some(r)) => {
                self.held = Some(r.clone());
                r
            }
            Ok(None) => match (&self.config.pacing, &self.held) {
                (Pacing::Realtime(_), Some(h)) => h.clone(),
                _ => {
                    return failed(format!(
                        "no command on /ackermann_cmd or /actuator_cmd stamped t = {} s within {} s{}",
                        c.t_s,
                        timeout.as_secs_f64(),
                        if first {
                            " (the first step: is the controller's node on the same ROS_DOMAIN_ID and network?)"
                        } else {
                            ""
                        }
                    ));
                }
            },
        };
        match self.input_of(&r, c) {
            Ok(u) => Command::new(u),
            Err(message) => failed(message),
        }
    }
}

fn failed(message: String) -> Command {
    let mut cmd = Command::new(DVector::zeros(0));
    cmd.failure = Some(message);
    cmd
}

/// The topic each of the world's sensors publishes on, by kind: the first IMU
/// `/imu/data`, GNSS `/gnss` (`/gnss/fix`, `/gnss/pose`), wheel encoders
/// `/wheel_speeds`, the chapter's sensors `/sensors/<kind>`; a second sensor of a kind
/// gets its index (`/imu1/data`).
#[must_use]
pub fn sensor_topics(kinds: &[SensorKind]) -> Vec<(String, SensorTopic)> {
    let mut seen: Vec<SensorKind> = Vec::new();
    kinds
        .iter()
        .enumerate()
        .map(|(i, &k)| {
            let n = if seen.contains(&k) {
                i.to_string()
            } else {
                String::new()
            };
            seen.push(k);
            match k {
                SensorKind::Imu => (format!("/imu{n}/data"), SensorTopic::Imu),
                SensorKind::Gnss => (format!("/gnss{n}"), SensorTopic::Gnss),
                SensorKind::WheelSpeed => (format!("/wheel_speeds{n}"), SensorTopic::Joints),
                other => (
                    format!("/sensors/{}{n}", other.as_str()),
                    SensorTopic::Joints,
                ),
            }
        })
        .collect()
}

/// The estimator, with each reading it is handed published on the graph.
pub struct Ros2Tap {
    inner: Box<dyn Estimator>,
    graph: Arc<Mutex<Graph>>,
    origin: [f64; 3],
}

impl Ros2Tap {
    /// `inner` tapped onto `graph`; `origin` is `map`'s (latitude, longitude, altitude).
    #[must_use]
    pub fn new(inner: Box<dyn Estimator>, graph: Arc<Mutex<Graph>>, origin: [f64; 3]) -> Self {
        Self {
            inner,
            graph,
            origin,
        }
    }

    fn publish(&self, m: &Measurement<'_>) {
        let Some(i) = m
            .name
            .strip_prefix("sensors[")
            .and_then(|r| r.split(']').next())
            .and_then(|n| n.parse::<usize>().ok())
        else {
            return;
        };
        let g = lock(&self.graph);
        let Some((_, publisher)) = g.sensors.get(i) else {
            return;
        };
        let y = m.y;
        let r = |a: usize, b: usize| m.covariance.get((a, b)).copied().unwrap_or(0.0);
        let t = m.t_valid_s;
        match publisher {
            SensorPublisher::Imu(p) if y.len() >= 3 => {
                let mut orientation_covariance = [0.0; 9];
                orientation_covariance[0] = -1.0;
                let _ = p.publish(Imu {
                    header: Header::at(t, "imu_link"),
                    orientation: Quaternion::default(),
                    orientation_covariance,
                    angular_velocity: Vector3 {
                        x: 0.0,
                        y: 0.0,
                        z: y[0],
                    },
                    angular_velocity_covariance: [1e6, 0.0, 0.0, 0.0, 1e6, 0.0, 0.0, 0.0, r(0, 0)],
                    linear_acceleration: Vector3 {
                        x: y[1],
                        y: y[2],
                        z: GRAVITY_MPS2,
                    },
                    linear_acceleration_covariance: [
                        r(1, 1),
                        r(1, 2),
                        0.0,
                        r(2, 1),
                        r(2, 2),
                        0.0,
                        0.0,
                        0.0,
                        1e6,
                    ],
                });
            }
            SensorPublisher::Gnss(pair) if y.len() >= 2 => {
                let (fix, pose) = (&pair.0, &pair.1);
                let [lat0, lon0, alt0] = self.origin;
                let phi = lat0.to_radians();
                // Metres per degree on WGS 84 at the origin's latitude (local, flat).
                let m_lat = 111_132.954 - 559.822 * (2.0 * phi).cos() + 1.175 * (4.0 * phi).cos();
                let m_lon = 111_412.84 * phi.cos() - 93.5 * (3.0 * phi).cos();
                let cov = [r(0, 0), r(0, 1), 0.0, r(1, 0), r(1, 1), 0.0, 0.0, 0.0, 1e6];
                let _ = fix.publish(NavSatFix {
                    header: Header::at(t, "gnss_link"),
                    status: NavSatStatus {
                        status: 2,
                        service: 1,
                    },
                    latitude: lat0 + y[1] / m_lat,
                    longitude: lon0 + y[0] / m_lon.max(1e-9),
                    altitude: alt0,
                    position_covariance: cov,
                    position_covariance_type: 2,
                });
                let mut c6 = [0.0; 36];
                c6[0] = r(0, 0);
                c6[1] = r(0, 1);
                c6[6] = r(1, 0);
                c6[7] = r(1, 1);
                for k in [2, 3, 4, 5] {
                    c6[k * 6 + k] = 1e6;
                }
                let _ = pose.publish(PoseWithCovarianceStamped {
                    header: Header::at(t, "map"),
                    pose: PoseWithCovariance {
                        pose: Pose {
                            position: Point {
                                x: y[0],
                                y: y[1],
                                z: 0.0,
                            },
                            orientation: Quaternion::default(),
                        },
                        covariance: c6,
                    },
                });
            }
            SensorPublisher::Joints(p) => {
                let names = m.model.output_names();
                let wheels = matches!(m.source, Source::Sensor(SensorKind::WheelSpeed));
                let values: Vec<f64> = y.iter().copied().collect();
                let (position, velocity) = if wheels {
                    (Vec::new(), values)
                } else {
                    (values, Vec::new())
                };
                let _ = p.publish(JointState {
                    header: Header::at(t, "base_link"),
                    name: names
                        .iter()
                        .map(|n| {
                            if wheels {
                                format!("{}_wheel", n.trim_end_matches("_radps"))
                            } else {
                                n.clone()
                            }
                        })
                        .collect(),
                    position,
                    velocity,
                    effort: Vec::new(),
                });
            }
            _ => {}
        }
    }
}

impl Estimator for Ros2Tap {
    fn name(&self) -> &str {
        self.inner.name()
    }
    fn start(&mut self, x0: &DVector<f64>) {
        self.inner.start(x0);
    }
    fn correct(&mut self, measurements: &[Measurement<'_>]) {
        for m in measurements {
            if matches!(m.source, Source::Sensor(_)) {
                self.publish(m);
            }
        }
        self.inner.correct(measurements);
    }
    fn predict(&mut self, u: &DVector<f64>, dt_s: f64) {
        self.inner.predict(u, dt_s);
    }
    fn estimate(&self) -> &DVector<f64> {
        self.inner.estimate()
    }
    fn covariance(&self) -> Option<&DMatrix<f64>> {
        self.inner.covariance()
    }
    fn disturbance(&self) -> Option<DisturbanceEstimate<'_>> {
        self.inner.disturbance()
    }
    fn diagnostic_names(&self) -> Vec<String> {
        self.inner.diagnostic_names()
    }
    fn diagnostics(&self) -> Vec<f64> {
        self.inner.diagnostics()
    }
    fn counters(&self) -> Vec<(&'static str, u64)> {
        self.inner.counters()
    }
    fn fusion(&self) -> Vec<crate::estimate::fusion::SensorFusion> {
        self.inner.fusion()
    }
    fn verdicts(&self) -> &[crate::estimate::fusion::Verdict] {
        self.inner.verdicts()
    }
    fn failure(&self) -> Option<String> {
        self.inner.failure()
    }
    fn finish(&mut self, outcome: &str) {
        self.inner.finish(outcome);
    }
    fn wants_full_state(&self) -> bool {
        self.inner.wants_full_state()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sensors_get_their_standard_topics() {
        let t = sensor_topics(&[
            SensorKind::Gnss,
            SensorKind::Imu,
            SensorKind::WheelSpeed,
            SensorKind::Imu,
            SensorKind::Heading,
        ]);
        let names: Vec<&str> = t.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(
            names,
            [
                "/gnss",
                "/imu/data",
                "/wheel_speeds",
                "/imu3/data",
                "/sensors/heading"
            ]
        );
        assert_eq!(t[0].1, SensorTopic::Gnss);
        assert_eq!(t[2].1, SensorTopic::Joints);
    }

    #[test]
    fn base_link_is_the_cog_or_the_tractor_rear_axle() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let truck = VehicleSpec::load(&root.join("vehicles/truck_trailer.toml")).expect("truck");
        let f = Frames::of(&truck);
        let l = truck.truck_params().hitch_to_axle_m;
        // Trailer axle at the origin heading +Y, tractor heading +X.
        let x = DVector::from_column_slice(&[0.0, 0.0, 0.0, std::f64::consts::FRAC_PI_2]);
        let (bx, by, yaw) = f.base_link(&x);
        assert!(bx.abs() < 1e-12 && (by - l).abs() < 1e-12 && yaw == 0.0);
        let car = VehicleSpec::load(&root.join("vehicles/car.toml")).expect("car");
        let x = DVector::from_column_slice(&[1.0, 2.0, 15.0, 0.1, 0.3, 0.02]);
        assert_eq!(Frames::of(&car).base_link(&x), (1.0, 2.0, 0.3));
    }

    #[test]
    fn the_odometry_covariance_takes_the_estimate_s() {
        let p = DMatrix::from_fn(6, 6, |i, j| if i == j { (i + 1) as f64 } else { 0.0 });
        let c = covariance6(Some(&p), Some([0, 1, 4]));
        assert_eq!((c[0], c[7], c[35]), (1.0, 2.0, 5.0));
        assert_eq!((c[14], c[21], c[28]), (1e6, 1e6, 1e6));
        let unknown = covariance6(None, None);
        assert_eq!(unknown[0], 0.0);
    }
}

//! [`Ros2Controller`]: the ROS 2 graph in the controller's place. At each control step
//! it publishes the clock, the transforms, the odometry and the reference sample, then
//! waits for the command that answers them (lockstep on its stamp, or the latest in real
//! time) and turns an `/ackermann_cmd` into the vehicle's inputs through the
//! drive-by-wire speed loop, or takes an `/actuator_cmd` as they are.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use nalgebra::DVector;

use super::frames::{Frames, odometry, stamped};
use crate::control::geometric::SpeedLoop;
use crate::control::{Command, ControlContext, Controller, InputLimits};
use crate::files::vehicle::{VehicleKind, VehicleSpec};
use crate::ros2::graph::{Graph, Received, lock};
use crate::ros2::msg::{
    Clock, Header, Path, Point, Pose, PoseStamped, Quaternion, TfMessage, Time,
};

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

pub(super) fn failed(message: String) -> Command {
    let mut cmd = Command::new(DVector::zeros(0));
    cmd.failure = Some(message);
    cmd
}

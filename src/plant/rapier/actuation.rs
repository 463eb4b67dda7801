//! Plant-side actuation, all of it unknown to the controllers: transport delay and
//! first-order lag on every channel, the steering servo's rate limit, and the truck's
//! low-level loops that turn a `(v, ω)` command into drive torque and steer angle.

use std::collections::VecDeque;

use crate::files::vehicle::{VehicleKind, VehicleSpec};
use crate::files::world::ActuatorSpec;
use crate::model::GRAVITY_MPS2;

/// Default total drive-torque limit of the truck adapter: this fraction of `m g R`.
const TRUCK_TORQUE_FRACTION: f64 = 0.3;

/// The plant's actuators, between the controller's command and the wheels: delay and
/// lag on every channel, each axle's steering rate limit and servo, and the truck's
/// `(v, ω)` adapter.
#[derive(Debug, Clone)]
pub struct Actuators {
    /// Delay and lag, per command channel.
    pub dynamics: ActuatorDynamics,
    /// The front steering angle's rate and angle limits.
    pub steer_front: RateLimited,
    /// The rear steering angle's (4WS).
    pub steer_rear: RateLimited,
    /// The front axle's steering servo.
    pub servo_front: SteeringServo,
    /// The rear axle's (4WS).
    pub servo_rear: SteeringServo,
    /// The truck's low-level loops (`None` for car and 4WS).
    pub adapter: Option<TruckAdapter>,
}

impl Actuators {
    /// The actuators of the vehicle file with the world's delay and lag, at rest, for
    /// physics step `dt_secs`.
    #[must_use]
    pub fn of(spec: &VehicleSpec, world: &ActuatorSpec, dt_secs: f64) -> Self {
        let kind = spec.vehicle.kind;
        let n_inputs = match kind {
            VehicleKind::Ws4 => 3,
            VehicleKind::Car | VehicleKind::TruckTrailer => 2,
        };
        let rate = spec.steering.max_rate_degps.to_radians();
        let max_front = spec.steering.max_steer_deg.to_radians();
        let max_rear = spec.steering.max_rear_steer_deg.unwrap_or(0.0).to_radians();
        let adapter = (kind == VehicleKind::TruckTrailer).then(|| {
            let mass = spec.chassis.mass_kg + spec.trailer.as_ref().map_or(0.0, |t| t.mass_kg);
            let radius = spec.wheels.radius_m;
            TruckAdapter::new(
                spec.chassis.lf_m + spec.chassis.lr_m,
                mass,
                radius,
                spec.drive
                    .max_torque_nm
                    .unwrap_or(TRUCK_TORQUE_FRACTION * mass * GRAVITY_MPS2 * radius),
            )
        });
        // Each axle's servo turns its two wheels: twice one wheel's k, c and J.
        let servo = SteeringServo::new(
            2.0 * super::assembly::STEER_STIFFNESS,
            2.0 * super::assembly::STEER_DAMPING,
            2.0 * super::assembly::kingpin_inertia(spec.wheels.inertia_kgm2),
        );
        Self {
            dynamics: ActuatorDynamics::new(world, dt_secs, &vec![0.0; n_inputs]),
            steer_front: RateLimited::new(0.0, rate, max_front),
            steer_rear: RateLimited::new(0.0, rate, max_rear),
            servo_front: servo,
            servo_rear: servo,
            adapter,
        }
    }
}

/// Delay then first-order lag, per channel.
#[derive(Debug, Clone, PartialEq)]
pub struct ActuatorDynamics {
    lag_s: f64,
    delay: Vec<VecDeque<f64>>,
    delay_steps: usize,
    output: Vec<f64>,
}

impl ActuatorDynamics {
    /// Dynamics of `spec` at physics step `dt_secs`, at rest at `initial`.
    #[must_use]
    pub fn new(spec: &ActuatorSpec, dt_secs: f64, initial: &[f64]) -> Self {
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let delay_steps = (spec.delay_s / dt_secs).round() as usize;
        Self {
            lag_s: spec.lag_s,
            delay: initial
                .iter()
                .map(|&v| std::iter::repeat_n(v, delay_steps).collect())
                .collect(),
            delay_steps,
            output: initial.to_vec(),
        }
    }

    /// Feeds the commands of one physics step; returns what the actuators deliver.
    pub fn apply(&mut self, cmd: &[f64], dt_secs: f64) -> &[f64] {
        // Exact discretization of the lag for a held input.
        let alpha = if self.lag_s > 0.0 {
            1.0 - (-dt_secs / self.lag_s).exp()
        } else {
            1.0
        };
        for ((out, queue), &c) in self.output.iter_mut().zip(&mut self.delay).zip(cmd) {
            let delayed = if self.delay_steps == 0 {
                c
            } else {
                queue.push_back(c);
                queue.pop_front().unwrap_or(c)
            };
            *out += alpha * (delayed - *out);
        }
        &self.output
    }
}

/// The steering servo's angle target, moving toward the command at a bounded rate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RateLimited {
    value: f64,
    max_rate: f64,
    max_abs: f64,
}

impl RateLimited {
    /// A target starting at `value`, rate limit `max_rate` (per s), box `±max_abs`.
    #[must_use]
    pub fn new(value: f64, max_rate: f64, max_abs: f64) -> Self {
        Self {
            value,
            max_rate,
            max_abs,
        }
    }

    /// Moves toward `cmd` over `dt_secs`; returns the new target.
    pub fn track(&mut self, cmd: f64, dt_secs: f64) -> f64 {
        let goal = cmd.clamp(-self.max_abs, self.max_abs);
        let step = self.max_rate * dt_secs;
        self.value += (goal - self.value).clamp(-step, step);
        self.value
    }

    /// The current target.
    #[must_use]
    pub fn value(&self) -> f64 {
        self.value
    }
}

/// The steering servo of one axle: the steered wheels turn about their kingpins under a
/// spring–damper to the rate-limited target,
/// `J δ̈ = k (δ_target − δ) − c δ̇ + τ`, with `J` the knuckle and wheel about the kingpin
/// and `τ` the external moment about it (the spinning wheels' gyroscopic moment; the tire
/// forces act below the kingpin and have none). Integrated by backward Euler, as Rapier
/// integrates a joint spring: unconditionally stable for the servo's fast pole
/// (`≈ −c/J`, about −900 rad/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SteeringServo {
    angle: f64,
    rate: f64,
    stiffness: f64,
    damping: f64,
    inertia: f64,
}

impl SteeringServo {
    /// A servo at rest at angle 0: stiffness N·m/rad, damping N·m·s/rad, inertia
    /// kg·m² (of all the wheels it turns).
    #[must_use]
    pub fn new(stiffness: f64, damping: f64, inertia: f64) -> Self {
        Self {
            angle: 0.0,
            rate: 0.0,
            stiffness,
            damping,
            inertia,
        }
    }

    /// The steer angle, rad.
    #[must_use]
    pub fn angle(&self) -> f64 {
        self.angle
    }

    /// The steer rate, rad/s.
    #[must_use]
    pub fn rate(&self) -> f64 {
        self.rate
    }

    /// Advances by `dt` toward `target` under the external moment `torque_nm`.
    pub fn step(&mut self, target: f64, torque_nm: f64, dt: f64) {
        let (j, k, c) = (self.inertia, self.stiffness, self.damping);
        self.rate = (j * self.rate + dt * (k * (target - self.angle) + torque_nm))
            / (j + dt * c + dt * dt * k);
        self.angle += dt * self.rate;
    }
}

/// The truck's low-level loops (on the plant side, unmodelled by the controllers):
/// a PI speed loop on the rear-axle speed giving the drive torque, and the kinematic
/// steer angle `δ = atan(L_t ω / v)` for the commanded yaw rate.
#[derive(Debug, Clone, PartialEq)]
pub struct TruckAdapter {
    wheelbase_m: f64,
    /// Total moving mass (truck and trailer), kg, and wheel radius, m.
    mass_kg: f64,
    radius_m: f64,
    max_torque_nm: f64,
    integral: f64,
}

/// Speed-loop bandwidth (proportional gain on the speed error), 1/s.
const SPEED_KP: f64 = 2.0;
/// Speed-loop integral gain, 1/s².
const SPEED_KI: f64 = 1.0;
/// Smallest speed in `δ = atan(L_t ω / v)`, m/s.
const STEER_MIN_SPEED: f64 = 0.3;

impl TruckAdapter {
    /// The adapter of a truck of wheelbase `wheelbase_m` pulling `mass_kg` in total.
    #[must_use]
    pub fn new(wheelbase_m: f64, mass_kg: f64, radius_m: f64, max_torque_nm: f64) -> Self {
        Self {
            wheelbase_m,
            mass_kg,
            radius_m,
            max_torque_nm,
            integral: 0.0,
        }
    }

    /// Total drive torque (N·m) and steer angle (rad) for the command `(v, ω)` at the
    /// measured rear-axle speed `v_meas`.
    pub fn command(&mut self, v_cmd: f64, omega_cmd: f64, v_meas: f64, dt_secs: f64) -> (f64, f64) {
        let e = v_cmd - v_meas;
        let force = self.mass_kg * (SPEED_KP * e + SPEED_KI * self.integral);
        let torque = force * self.radius_m;
        let saturated = torque.abs() >= self.max_torque_nm;
        // Conditional integration: no wind-up while the torque is at its limit.
        if !saturated || e.signum() != torque.signum() {
            self.integral += e * dt_secs;
        }
        let v = if v_cmd.abs() < STEER_MIN_SPEED {
            STEER_MIN_SPEED.copysign(v_cmd)
        } else {
            v_cmd
        };
        let steer = (self.wheelbase_m * omega_cmd / v).atan();
        (torque.clamp(-self.max_torque_nm, self.max_torque_nm), steer)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delay_shifts_by_whole_steps_and_lag_reaches_63_percent_at_tau() {
        let spec = ActuatorSpec {
            lag_s: 0.0,
            delay_s: 0.003,
        };
        let mut a = ActuatorDynamics::new(&spec, 0.001, &[0.0]);
        let out: Vec<f64> = (0..5).map(|_| a.apply(&[1.0], 0.001)[0]).collect();
        assert_eq!(out, vec![0.0, 0.0, 0.0, 1.0, 1.0]);

        let spec = ActuatorSpec {
            lag_s: 0.05,
            delay_s: 0.0,
        };
        let mut a = ActuatorDynamics::new(&spec, 0.001, &[0.0]);
        let mut y = 0.0;
        for _ in 0..50 {
            y = a.apply(&[1.0], 0.001)[0];
        }
        assert!((y - (1.0 - (-1.0f64).exp())).abs() < 1e-12, "{y}");
    }

    #[test]
    fn rate_limit_and_box() {
        let mut s = RateLimited::new(0.0, 1.0, 0.5);
        assert!((s.track(1.0, 0.1) - 0.1).abs() < 1e-15);
        for _ in 0..10 {
            s.track(1.0, 0.1);
        }
        assert!((s.value() - 0.5).abs() < 1e-15);
    }

    #[test]
    fn servo_settles_at_the_target_with_its_dominant_time_constant() {
        // J δ̈ + c δ̇ + k δ = k δ_t: poles (−c ± √(c² − 4Jk)) / 2J; the slow one rules.
        let (k, c, j): (f64, f64, f64) = (20_000.0, 600.0, 0.65);
        let slow = (-c + (c * c - 4.0 * j * k).sqrt()) / (2.0 * j);
        let mut s = SteeringServo::new(k, c, j);
        let dt = 1e-4;
        let mut t = 0.0;
        // Time to 63 % of a step, from the second-order response.
        while s.angle() < 0.632 * 0.1 {
            s.step(0.1, 0.0, dt);
            t += dt;
        }
        let fast = (-c - (c * c - 4.0 * j * k).sqrt()) / (2.0 * j);
        // Exact 63 % time of the overdamped response, by bisection on y(t).
        let y = |t: f64| 1.0 - (fast * (slow * t).exp() - slow * (fast * t).exp()) / (fast - slow);
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if y(mid) < 0.632 { lo = mid } else { hi = mid }
        }
        assert!((t - lo).abs() < 5e-4, "{t} vs {lo}");
        for _ in 0..100_000 {
            s.step(0.1, 0.0, 1e-3);
        }
        assert!((s.angle() - 0.1).abs() < 1e-12 && s.rate().abs() < 1e-9);
        // An external moment τ shifts the equilibrium by τ / k.
        for _ in 0..10_000 {
            s.step(0.1, 40.0, 1e-3);
        }
        assert!((s.angle() - (0.1 + 40.0 / k)).abs() < 1e-9);
    }

    #[test]
    fn truck_steer_is_kinematic() {
        let mut a = TruckAdapter::new(3.5, 5000.0, 0.38, 3000.0);
        let (_, delta) = a.command(2.0, 0.2, 2.0, 0.001);
        assert!((delta - (3.5f64 * 0.2 / 2.0).atan()).abs() < 1e-15);
    }
}

//! What each sensor measures, as a model on the design state: `y = h(x)` with its
//! Jacobian `C = ∂h/∂x`, for every design model the sensor applies to. The IMU's
//! specific force comes through the design model's own accelerations `f(x, u)` and the
//! wheel encoders through its velocities and steer angles, at the input applied when
//! the reading was valid (a reading carries its model with that input).

use nalgebra::{DMatrix, DVector};

use crate::estimate::MeasurementModel;
use crate::model::DynamicModel;
use crate::model::any::AnyModel;
use crate::sensors::kind::SensorKind;

/// Which coordinates the vehicle's truth and design states use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Coordinates {
    /// Car and 4WS: truth and design both `[X, Y, V_x, V_y, ψ, r]`.
    Planar,
    /// Truck: truth `[x_t, y_t, θ, x_i, y_i, ψ]`, design `[x_i, y_i, θ, ψ]`.
    Truck {
        /// Hitch to trailer axle, m.
        hitch_to_axle_m: f64,
    },
}

/// Where the wheels sit (car, 4WS), for the encoders.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geometry {
    /// CoG to front axle, m.
    pub lf_m: f64,
    /// CoG to rear axle, m.
    pub lr_m: f64,
    /// Track width, m.
    pub track_m: f64,
    /// Rolling radius, m.
    pub wheel_radius_m: f64,
}

impl Geometry {
    /// Each wheel's position from the CoG, forward and left, m, in corner order (front
    /// left, front right, rear left, rear right).
    #[must_use]
    pub fn wheels(&self) -> [(f64, f64); 4] {
        let h = 0.5 * self.track_m;
        [
            (self.lf_m, h),
            (self.lf_m, -h),
            (-self.lr_m, h),
            (-self.lr_m, -h),
        ]
    }
}

/// How far the chassis tilts on its suspension under acceleration, in steady state:
/// roll per unit lateral and pitch per unit longitudinal acceleration, rad per m/s²
/// (`m_s h / (K − m_s g h)` with the sprung mass `m_s`, the CoG height `h` and the
/// suspension's roll or pitch stiffness `K`). An IMU on the tilted body reads gravity's
/// share beside the acceleration: `f ≈ a (1 + g G)`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Tilt {
    /// Roll per lateral acceleration, rad/(m/s²).
    pub roll_per_ay: f64,
    /// Pitch per longitudinal acceleration, rad/(m/s²).
    pub pitch_per_ax: f64,
}

impl Tilt {
    /// The IMU's gain on each acceleration, `1 + g G`: (longitudinal, lateral).
    #[must_use]
    pub fn gains(&self) -> (f64, f64) {
        use crate::model::GRAVITY_MPS2 as G;
        (1.0 + G * self.pitch_per_ax, 1.0 + G * self.roll_per_ay)
    }

    /// The steady-state tilt of the vehicle file's suspension
    /// ([`Self::of_suspension`] of its corners' frequency, track, axle distances and CoG
    /// height).
    #[must_use]
    pub fn of_vehicle(v: &crate::files::vehicle::VehicleSpec) -> Self {
        Self::of_suspension(
            v.suspension.natural_frequency_hz,
            v.chassis.track_m,
            v.chassis.lf_m,
            v.chassis.lr_m,
            v.chassis.cog_height_m,
        )
    }

    /// The steady-state tilt of a chassis on four corners of natural frequency
    /// `natural_frequency_hz` (each corner's sprung mass on its spring), track `track_m`,
    /// CoG `lf_m` behind the front and `lr_m` ahead of the rear axle, at `cog_height_m`.
    #[must_use]
    pub fn of_suspension(
        natural_frequency_hz: f64,
        track_m: f64,
        lf_m: f64,
        lr_m: f64,
        cog_height_m: f64,
    ) -> Self {
        use crate::model::GRAVITY_MPS2 as G;
        let w2 = (std::f64::consts::TAU * natural_frequency_hz).powi(2);
        let h = cog_height_m;
        // K / m_s: roll Σ k (t/2)² / m_s = ω² (t/2)²; pitch ω² l_f l_r.
        let per = |k_over_m: f64| {
            let d = k_over_m - G * h;
            if d > 0.0 { h / d } else { 0.0 }
        };
        Self {
            roll_per_ay: per(w2 * 0.25 * track_m * track_m),
            pitch_per_ax: per(w2 * lf_m * lr_m),
        }
    }
}

/// The measurement model of one sensor on the design state.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorModel {
    kind: SensorKind,
    coords: Coordinates,
    angles: Vec<usize>,
    /// Where it sits on the chassis, m (forward, left, up).
    lever: [f64; 3],
    /// The wheels (wheel speed).
    geometry: Option<Geometry>,
    /// The chassis' tilt on its suspension (IMU).
    tilt: Tilt,
    /// The design model (IMU, wheel speed: the reading depends on the input).
    design: Option<AnyModel>,
    /// The input applied when the reading was valid.
    input: DVector<f64>,
    /// A road world's map (IMU on a body: gravity through the road's grade and bank),
    /// and the route's arc length the last reading was located at.
    road: Option<std::sync::Arc<crate::road::RoadTrack>>,
    road_hint: RouteHint,
}

/// Where along a route the last reading was located, shared by a model's clones (each
/// reading carries one), so the search starts near the vehicle.
#[derive(Debug, Clone, Default)]
struct RouteHint(std::sync::Arc<std::sync::atomic::AtomicU64>);

impl RouteHint {
    fn new(arc_m: f64) -> Self {
        Self(std::sync::Arc::new(std::sync::atomic::AtomicU64::new(
            arc_m.to_bits(),
        )))
    }
    fn get(&self) -> f64 {
        f64::from_bits(self.0.load(std::sync::atomic::Ordering::Relaxed))
    }
    fn set(&self, arc_m: f64) {
        self.0
            .store(arc_m.to_bits(), std::sync::atomic::Ordering::Relaxed);
    }
}

impl PartialEq for RouteHint {
    /// A search's starting point, not part of the model.
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// The design state's indices on the planar models (car, 4WS and their servo forms).
const VX: usize = 2;
const VY: usize = 3;
const PSI: usize = 4;
const R: usize = 5;

impl SensorModel {
    /// The model of a `kind` sensor at the reference point, in `coords` (the kinds that
    /// read the input need [`Self::mounted`]).
    #[must_use]
    pub fn new(kind: SensorKind, coords: Coordinates) -> Self {
        let angles = if matches!(kind, SensorKind::Heading | SensorKind::Hitch) {
            vec![0]
        } else {
            Vec::new()
        };
        Self {
            kind,
            coords,
            angles,
            lever: [0.0; 3],
            geometry: None,
            tilt: Tilt::default(),
            design: None,
            input: DVector::zeros(0),
            road: None,
            road_hint: RouteHint::default(),
        }
    }

    /// The model of a sensor at `lever` on the chassis, on `design` (the IMU's and the
    /// encoders' readings go through it) with the vehicle's wheel `geometry`.
    #[must_use]
    pub fn mounted(
        kind: SensorKind,
        coords: Coordinates,
        lever: [f64; 3],
        geometry: Option<Geometry>,
        design: AnyModel,
    ) -> Self {
        let nu = design.nu();
        Self {
            lever,
            geometry,
            design: Some(design),
            input: DVector::zeros(nu),
            ..Self::new(kind, coords)
        }
    }

    /// This model with the chassis' `tilt` (the IMU reads gravity through it).
    #[must_use]
    pub fn with_tilt(mut self, tilt: Tilt) -> Self {
        self.tilt = tilt;
        self
    }

    /// This model on a road world's map (`start_m`: where the route starts): a GNSS
    /// antenna above the chassis moves with the road's bank and grade where the state
    /// is (the arm tilted with them) — the map aids the filter as a digital map aids a
    /// vehicle's.
    #[must_use]
    pub fn with_road(
        mut self,
        road: Option<std::sync::Arc<crate::road::RoadTrack>>,
        start_m: f64,
    ) -> Self {
        self.road = road;
        self.road_hint = RouteHint::new(start_m);
        self
    }

    /// Gravity's share along the road at `(x, y)`: `g sin(grade)` forward and
    /// `g sin(bank)` to the left, m/s² (0 off road worlds): what the tires do not carry
    /// and the suspension does not feel.
    fn road_gravity(&self, x: f64, y: f64) -> (f64, f64) {
        use crate::model::GRAVITY_MPS2 as G;
        let Some(track) = &self.road else {
            return (0.0, 0.0);
        };
        if !(x.is_finite() && y.is_finite()) {
            return (0.0, 0.0);
        }
        let at = track.route.locate(x, y, self.road_hint.get());
        self.road_hint.set(at.arc_m);
        let (_, bank, grade) = track.surface_at(at.arc_m);
        (G * grade.sin(), G * bank.sin())
    }

    /// The antenna's horizontal arm in the body's heading frame, and the derivatives of
    /// its lateral part in `V_x` and `r`. Off road worlds the planar arm `(l_x, l_y)`.
    /// On a road (the map known) the arm's height `l_z` turns with the chassis'
    /// steady tilt: roll `ρ` = the road's bank plus the suspension's roll under the
    /// tires' lateral acceleration `V_x r + g sin(bank)`, pitch `θ` = the grade plus the
    /// suspension's pitch under `g sin(grade)`; `(l_x cos θ − l_z sin θ, l_y cos ρ −
    /// l_z sin ρ)`.
    fn tilted_lever(&self, x: &DVector<f64>) -> ((f64, f64), [f64; 2]) {
        use crate::model::GRAVITY_MPS2 as G;
        let [lx, ly, lz] = self.lever;
        if self.road.is_none() || lz == 0.0 {
            return ((lx, ly), [0.0; 2]);
        }
        let (gx, gy) = self.road_gravity(x[0], x[1]);
        let (bank, grade) = ((gy / G).asin(), (gx / G).asin());
        let (vx, r) = (x[VX], x[R]);
        let rho = bank + self.tilt.roll_per_ay * (vx * r + gy);
        let theta = grade + self.tilt.pitch_per_ax * gx;
        let d = -lz * rho.cos() - ly * rho.sin();
        (
            (
                lx * theta.cos() - lz * theta.sin(),
                ly * rho.cos() - lz * rho.sin(),
            ),
            [
                d * self.tilt.roll_per_ay * r,
                d * self.tilt.roll_per_ay * vx,
            ],
        )
    }

    /// The IMU's gain on each acceleration: `1 + g G` (longitudinal, lateral).
    fn tilt_gains(&self) -> (f64, f64) {
        self.tilt.gains()
    }

    /// This model at the input `u` applied when a reading was valid.
    #[must_use]
    pub fn at_input(&self, u: &DVector<f64>) -> Self {
        let mut m = self.clone();
        if self.reads_input() && m.input.len() == u.len() {
            m.input.copy_from(u);
        }
        m
    }

    /// Whether the model depends on the input (IMU, wheel speed).
    #[must_use]
    pub fn reads_input(&self) -> bool {
        matches!(self.kind, SensorKind::Imu | SensorKind::WheelSpeed)
    }

    /// What it measures.
    #[must_use]
    pub fn kind(&self) -> SensorKind {
        self.kind
    }

    /// Where it sits on the chassis, m.
    #[must_use]
    pub fn lever(&self) -> [f64; 3] {
        self.lever
    }

    /// The wheels it counts (wheel speed).
    #[must_use]
    pub fn geometry(&self) -> Option<Geometry> {
        self.geometry
    }

    fn has_lever(&self) -> bool {
        self.lever[0] != 0.0 || self.lever[1] != 0.0
    }

    /// The front and rear steer angles at the design state `x` and the model's input
    /// (rad; the servo form reads its servo states).
    #[must_use]
    pub fn steer_angles(&self, x: &DVector<f64>) -> (f64, f64) {
        let u = &self.input;
        match self.design {
            Some(AnyModel::Car(_)) => (u.get(1).copied().unwrap_or(0.0), 0.0),
            Some(AnyModel::Ws4(_)) => (
                u.get(1).copied().unwrap_or(0.0),
                u.get(2).copied().unwrap_or(0.0),
            ),
            // The servo form's angles are design states (a plant-coordinate truth
            // does not have them: no steer).
            Some(AnyModel::Actuated(m)) if x.len() == m.nx() && u.len() == m.nu() => {
                let (_, ub) = m.base_point(x, u);
                (
                    ub.get(1).copied().unwrap_or(0.0),
                    if m.channels().len() > 1 {
                        ub.get(2).copied().unwrap_or(0.0)
                    } else {
                        0.0
                    },
                )
            }
            _ => (0.0, 0.0),
        }
    }

    /// The design state index of the servo angle that steers axle `rear` (the servo
    /// form only).
    fn steer_state(&self, rear: bool) -> Option<usize> {
        let Some(AnyModel::Actuated(m)) = self.design else {
            return None;
        };
        let j = usize::from(rear);
        (j < m.channels().len()).then(|| m.command_state(j) + 1)
    }

    /// IMU: `[r, a_x, a_y]` at the lever arm, from the design model's accelerations.
    fn imu(&self, x: &DVector<f64>) -> DVector<f64> {
        let Some(design) = &self.design else {
            return DVector::from_element(3, f64::NAN);
        };
        let f = design.f(x, &self.input);
        let (vx, vy, r) = (x[VX], x[VY], x[R]);
        let (dvx, dvy, dr) = (f[VX], f[VY], f[R]);
        let [lx, ly, _] = self.lever;
        let (gx, gy) = self.tilt_gains();
        // The design model's accelerations are its tires' forces per mass: what an
        // accelerometer senses, on a banked or graded road too (gravity's share moves
        // the vehicle, not the proof mass); the tilt is the suspension's under them.
        DVector::from_column_slice(&[
            r,
            gx * (dvx - r * vy - r * r * lx - dr * ly),
            gy * (dvy + r * vx - r * r * ly + dr * lx),
        ])
    }

    /// Wheel speed: each wheel's rolling rate, rad/s, without slip.
    fn wheel_rates(&self, x: &DVector<f64>) -> DVector<f64> {
        let Some(g) = self.geometry else {
            return DVector::from_element(4, f64::NAN);
        };
        let (front, rear) = self.steer_angles(x);
        let (vx, vy, r) = (x[VX], x[VY], x[R]);
        DVector::from_iterator(
            4,
            g.wheels().iter().map(|&(xw, yw)| {
                let delta = if xw > 0.0 { front } else { rear };
                let (s, c) = delta.sin_cos();
                ((vx - r * yw) * c + (vy + r * xw) * s) / g.wheel_radius_m
            }),
        )
    }

    /// The noise-free reading of the truth state (plant coordinates) for the kinds
    /// that read it directly (the others read the body: [`super::truth`]).
    #[must_use]
    pub fn of_truth(&self, x: &DVector<f64>) -> DVector<f64> {
        match (self.coords, self.kind) {
            (Coordinates::Planar, _) => self.h(x),
            (Coordinates::Truck { .. }, SensorKind::Gnss) => {
                DVector::from_column_slice(&[x[0], x[1]])
            }
            (Coordinates::Truck { .. }, SensorKind::Heading) => DVector::from_column_slice(&[x[2]]),
            (Coordinates::Truck { .. }, _) => DVector::from_column_slice(&[x[2] - x[5]]),
        }
    }
}

impl MeasurementModel for SensorModel {
    fn ny(&self) -> usize {
        match self.kind {
            SensorKind::Velocity | SensorKind::Gnss => 2,
            SensorKind::Heading | SensorKind::YawRate | SensorKind::Hitch => 1,
            SensorKind::Imu => 3,
            SensorKind::WheelSpeed => 4,
        }
    }

    fn output_names(&self) -> Vec<String> {
        let names: &[&str] = match (self.coords, self.kind) {
            (_, SensorKind::Velocity) => &["vx_mps", "vy_mps"],
            (Coordinates::Planar, SensorKind::Heading) => &["psi_rad"],
            (_, SensorKind::YawRate) => &["r_radps"],
            (Coordinates::Planar, SensorKind::Gnss) => &["x_m", "y_m"],
            (Coordinates::Truck { .. }, SensorKind::Gnss) => &["xt_m", "yt_m"],
            (Coordinates::Truck { .. }, SensorKind::Heading) => &["theta_rad"],
            (_, SensorKind::Hitch) => &["hitch_rad"],
            (_, SensorKind::Imu) => &["r_radps", "ax_mps2", "ay_mps2"],
            (_, SensorKind::WheelSpeed) => &["fl_radps", "fr_radps", "rl_radps", "rr_radps"],
        };
        names.iter().map(|s| (*s).to_owned()).collect()
    }

    fn angle_outputs(&self) -> &[usize] {
        &self.angles
    }

    fn h(&self, x: &DVector<f64>) -> DVector<f64> {
        match (self.coords, self.kind) {
            (Coordinates::Planar, SensorKind::Velocity) => {
                DVector::from_column_slice(&[x[VX], x[VY]])
            }
            (Coordinates::Planar, SensorKind::Heading) => DVector::from_column_slice(&[x[PSI]]),
            (Coordinates::Planar, SensorKind::YawRate) => DVector::from_column_slice(&[x[R]]),
            (Coordinates::Planar, SensorKind::Gnss) if self.has_lever() => {
                let (lx, ly) = self.tilted_lever(x).0;
                let (s, c) = x[PSI].sin_cos();
                DVector::from_column_slice(&[x[0] + lx * c - ly * s, x[1] + lx * s + ly * c])
            }
            (Coordinates::Planar, SensorKind::Gnss) => DVector::from_column_slice(&[x[0], x[1]]),
            (Coordinates::Planar, SensorKind::Imu) => self.imu(x),
            (Coordinates::Planar, SensorKind::WheelSpeed) => self.wheel_rates(x),
            (Coordinates::Planar, SensorKind::Hitch)
            | (
                Coordinates::Truck { .. },
                SensorKind::Velocity
                | SensorKind::YawRate
                | SensorKind::Imu
                | SensorKind::WheelSpeed,
            ) => DVector::zeros(self.ny()),
            (
                Coordinates::Truck {
                    hitch_to_axle_m: li,
                },
                SensorKind::Gnss,
            ) => {
                // The tractor's rear axle from the trailer axle, then the antenna's
                // arm on the tractor (heading θ).
                let (xt, yt) = (x[0] + li * x[3].cos(), x[1] + li * x[3].sin());
                if self.has_lever() {
                    let [lx, ly, _] = self.lever;
                    let (s, c) = x[2].sin_cos();
                    DVector::from_column_slice(&[xt + lx * c - ly * s, yt + lx * s + ly * c])
                } else {
                    DVector::from_column_slice(&[xt, yt])
                }
            }
            (Coordinates::Truck { .. }, SensorKind::Heading) => DVector::from_column_slice(&[x[2]]),
            (Coordinates::Truck { .. }, SensorKind::Hitch) => {
                DVector::from_column_slice(&[x[2] - x[3]])
            }
        }
    }

    fn jacobian(&self, x: &DVector<f64>) -> DMatrix<f64> {
        let n = x.len();
        let mut c = DMatrix::zeros(self.ny(), n);
        match (self.coords, self.kind) {
            (Coordinates::Planar, SensorKind::Velocity) => {
                c[(0, VX)] = 1.0;
                c[(1, VY)] = 1.0;
            }
            (Coordinates::Planar, SensorKind::Heading) => c[(0, PSI)] = 1.0,
            (Coordinates::Planar, SensorKind::YawRate) => c[(0, R)] = 1.0,
            (Coordinates::Planar, SensorKind::Gnss) => {
                c[(0, 0)] = 1.0;
                c[(1, 1)] = 1.0;
                if self.has_lever() {
                    let ((lx, ly), dly) = self.tilted_lever(x);
                    let (s, co) = x[PSI].sin_cos();
                    c[(0, PSI)] = -lx * s - ly * co;
                    c[(1, PSI)] = lx * co - ly * s;
                    // The arm's lateral shift with the roll the turn gives (road worlds).
                    for (j, d) in [(VX, dly[0]), (R, dly[1])] {
                        c[(0, j)] += -s * d;
                        c[(1, j)] += co * d;
                    }
                }
            }
            (Coordinates::Planar, SensorKind::Imu) => {
                if let Some(design) = &self.design {
                    let a = design.jacobians(x, &self.input).a;
                    let (vx, vy, r) = (x[VX], x[VY], x[R]);
                    let [lx, ly, _] = self.lever;
                    c[(0, R)] = 1.0;
                    for j in 0..n {
                        c[(1, j)] = a[(VX, j)] - ly * a[(R, j)];
                        c[(2, j)] = a[(VY, j)] + lx * a[(R, j)];
                    }
                    // The frame's rotation and the arm's centripetal terms.
                    c[(1, VY)] -= r;
                    c[(1, R)] -= vy + 2.0 * r * lx;
                    c[(2, VX)] += r;
                    c[(2, R)] += vx - 2.0 * r * ly;
                    let (gx, gy) = self.tilt_gains();
                    for j in 0..n {
                        c[(1, j)] *= gx;
                        c[(2, j)] *= gy;
                    }
                }
            }
            (Coordinates::Planar, SensorKind::WheelSpeed) => {
                if let Some(g) = self.geometry {
                    let (front, rear) = self.steer_angles(x);
                    let (vx, vy, r) = (x[VX], x[VY], x[R]);
                    for (i, &(xw, yw)) in g.wheels().iter().enumerate() {
                        let is_front = xw > 0.0;
                        let delta = if is_front { front } else { rear };
                        let (s, co) = delta.sin_cos();
                        let rad = g.wheel_radius_m;
                        c[(i, VX)] = co / rad;
                        c[(i, VY)] = s / rad;
                        c[(i, R)] = (-yw * co + xw * s) / rad;
                        if let Some(j) = self.steer_state(!is_front) {
                            c[(i, j)] = (-(vx - r * yw) * s + (vy + r * xw) * co) / rad;
                        }
                    }
                }
            }
            (Coordinates::Planar, SensorKind::Hitch)
            | (
                Coordinates::Truck { .. },
                SensorKind::Velocity
                | SensorKind::YawRate
                | SensorKind::Imu
                | SensorKind::WheelSpeed,
            ) => {}
            (
                Coordinates::Truck {
                    hitch_to_axle_m: li,
                },
                SensorKind::Gnss,
            ) => {
                c[(0, 0)] = 1.0;
                c[(0, 3)] = -li * x[3].sin();
                c[(1, 1)] = 1.0;
                c[(1, 3)] = li * x[3].cos();
                if self.has_lever() {
                    let [lx, ly, _] = self.lever;
                    let (s, co) = x[2].sin_cos();
                    c[(0, 2)] = -lx * s - ly * co;
                    c[(1, 2)] = lx * co - ly * s;
                }
            }
            (Coordinates::Truck { .. }, SensorKind::Heading) => c[(0, 2)] = 1.0,
            (Coordinates::Truck { .. }, SensorKind::Hitch) => {
                c[(0, 2)] = 1.0;
                c[(0, 3)] = -1.0;
            }
        }
        c
    }

    fn boxed(&self) -> Box<dyn MeasurementModel + Send> {
        Box::new(self.clone())
    }
}

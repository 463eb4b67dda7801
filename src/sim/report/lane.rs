//! The lane recorder of a road world (`Lanes`): where the vehicle is in its lane at
//! each control step, the departures, and the largest lateral acceleration.
//!
//! The tracked point is the design model's (car and 4WS: the CoG; truck: the tractor's
//! rear axle), located on the route's lane centre line. The vehicle's edges are its
//! front wheels' outer sides, `track/2 + 0.1 m` either side of the front axle (which
//! sits `a` ahead of the tracked point, so a yaw `Δψ` against the lane moves it by
//! `a sin Δψ`): a departure (as ISO 17361's lane departure warning counts one) begins
//! when one of them crosses the lane's edge and ends when it is back inside. The
//! lateral acceleration is the truth's, `V_x r + V̇_y` (car, 4WS) or `v θ̇` (truck).

use std::sync::Arc;

use serde::Serialize;

use crate::road::RoadTrack;

/// Half a tire's width beyond the wheel centre, m.
const TIRE_HALF_WIDTH_M: f64 = 0.1;

/// The column names a road world adds to `series.csv` (and rerun's plots).
pub const COLUMNS: [&str; 5] = [
    "lane_offset_m",
    "lane_left_m",
    "lane_right_m",
    "lateral_accel_mps2",
    "route_arc_m",
];

/// Departures on one side.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct SideDepartures {
    /// How many began.
    pub count: u64,
    /// Time outside, s.
    pub time_s: f64,
}

/// `summary.json` `lane` of a road world.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct LaneSummary {
    /// RMS of the offset from the lane centre, m.
    pub lane_offset_rms_m: f64,
    /// Left of the lane's left edge.
    pub left: SideDepartures,
    /// Right of the right edge.
    pub right: SideDepartures,
    /// The smallest distance of the vehicle's edge to a lane edge, m (negative: it
    /// was outside).
    pub min_edge_distance_m: f64,
    /// The largest lateral acceleration, m/s².
    pub max_lateral_accel_mps2: f64,
    /// Distance driven along the route, m.
    pub route_driven_m: f64,
}

/// The recorder.
pub(crate) struct Lanes {
    track: Arc<RoadTrack>,
    /// Tracked point to front axle, m.
    front_m: f64,
    half_width_m: f64,
    truck: bool,
    dt: f64,
    hint: f64,
    start_arc: f64,
    prev: Option<[f64; 3]>,
    outside: [bool; 2],
    pub(crate) summary: LaneSummary,
    sum_sq: f64,
    n: u64,
    max_offset: f64,
}

impl Lanes {
    /// The recorder of a road world (`front_m`: tracked point to the front axle;
    /// `track_m`: the front track).
    pub(crate) fn new(
        track: Arc<RoadTrack>,
        start_arc: f64,
        front_m: f64,
        track_m: f64,
        truck: bool,
        dt: f64,
    ) -> Self {
        Self {
            track,
            front_m,
            half_width_m: 0.5 * track_m + TIRE_HALF_WIDTH_M,
            truck,
            dt,
            hint: start_arc,
            start_arc,
            prev: None,
            outside: [false; 2],
            summary: LaneSummary {
                min_edge_distance_m: f64::INFINITY,
                ..LaneSummary::default()
            },
            sum_sq: 0.0,
            n: 0,
            max_offset: 0.0,
        }
    }

    /// The step's values in [`COLUMNS`] order, from the truth in plant coordinates
    /// (car, 4WS: `[X, Y, V_x, V_y, ψ, r]`; truck: `[x_t, y_t, θ, …]`).
    pub(crate) fn record(&mut self, truth: &[f64]) -> [f64; 5] {
        let (x, y) = (truth[0], truth[1]);
        let heading = if self.truck { truth[2] } else { truth[4] };
        let lane = self.track.lane_position(x, y, self.hint);
        self.hint = lane.located.arc_m;
        let path = self.track.route.pose(lane.located.arc_m);
        let yaw = crate::math::angle::wrap_pi(heading - path.heading);
        let front = lane.located.lateral_m + self.front_m * yaw.sin();
        let reach = self.half_width_m * yaw.cos();
        // The front wheels' outer sides to the lane's edges.
        let left = lane.to_left_edge_m - (front - lane.located.lateral_m) - reach;
        let right = lane.to_right_edge_m + (front - lane.located.lateral_m) - reach;
        let accel = match self.prev {
            Some(p) if self.truck => {
                let v = (x - p[0]).hypot(y - p[1]) / self.dt;
                v * crate::math::angle::wrap_pi(heading - p[2]) / self.dt
            }
            Some(p) => truth[2] * truth[5] + (truth[3] - p[2]) / self.dt,
            None => {
                if self.truck {
                    0.0
                } else {
                    truth[2] * truth[5]
                }
            }
        };
        self.prev = Some(if self.truck {
            [x, y, heading]
        } else {
            [x, y, truth[3]]
        });
        for (side, distance) in [(0, left), (1, right)] {
            let out = distance < 0.0;
            let s = if side == 0 {
                &mut self.summary.left
            } else {
                &mut self.summary.right
            };
            if out && !self.outside[side] {
                s.count += 1;
            }
            if out {
                s.time_s += self.dt;
            }
            self.outside[side] = out;
        }
        let offset = lane.located.lateral_m;
        self.sum_sq += offset * offset;
        self.n += 1;
        self.max_offset = self.max_offset.max(offset.abs());
        let m = &mut self.summary;
        m.min_edge_distance_m = m.min_edge_distance_m.min(left.min(right));
        m.max_lateral_accel_mps2 = m.max_lateral_accel_mps2.max(accel.abs());
        m.route_driven_m = lane.located.arc_m - self.start_arc;
        [offset, left, right, accel, lane.located.arc_m]
    }

    /// The summary, and the largest offset from the lane centre.
    pub(crate) fn finish(&self) -> (LaneSummary, f64) {
        let mut s = self.summary;
        #[allow(clippy::cast_precision_loss)]
        if self.n > 0 {
            s.lane_offset_rms_m = (self.sum_sq / self.n as f64).sqrt();
        }
        (s, self.max_offset)
    }
}

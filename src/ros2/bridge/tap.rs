//! The world's sensors on the graph: the topic of each ([`sensor_topics`]), and
//! [`Ros2Tap`], the estimator with each reading it is handed published as its standard
//! message.

use std::sync::{Arc, Mutex};

use nalgebra::{DMatrix, DVector};

use crate::estimate::{DisturbanceEstimate, Estimator, Measurement, Source};
use crate::model::GRAVITY_MPS2;
use crate::ros2::graph::{Graph, SensorPublisher, SensorTopic, lock};
use crate::ros2::msg::{
    Header, Imu, JointState, NavSatFix, NavSatStatus, Point, Pose, PoseWithCovariance,
    PoseWithCovarianceStamped, Quaternion, Vector3,
};
use crate::sensors::kind::SensorKind;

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
}

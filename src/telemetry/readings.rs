//! The sensors' readings in the viewer: each output at its instant of validity and at
//! its arrival (when they differ), the readings the estimator's gate rejected marked,
//! and the GNSS fixes as points in the world.
//!
//! ```text
//! plots/sensors/<sensor>/<output>/valid      at the instant it is valid for
//! plots/sensors/<sensor>/<output>/arrived    when it reached the estimator (delayed sensors)
//! plots/sensors/<sensor>/<output>/rejected   rejected by the gate, at its arrival (red crosses)
//! plots/sensors/<sensor>/<output>/dropped    older than the estimator's history, at its arrival
//! world/sensors/<sensor>/fixes               GNSS fixes the estimator used (static)
//! world/sensors/<sensor>/rejected            GNSS fixes it rejected or dropped (static)
//! ```
//!
//! `<sensor>` is the world's sensor list entry as `gnss_0` (`sensors[0]:gnss`).

use rerun::TimeColumn;

use super::convert::f32s;
use super::sink::{Out, TelemetryError, rr};
use crate::estimate::MeasurementModel as _;
use crate::estimate::fusion::Verdict;
use crate::sensors::kind::SensorKind;
use crate::sim::Arrived;

/// One sensor's readings over the run.
#[derive(Debug, Default)]
pub(super) struct SensorTrace {
    /// Entity name (`gnss_0`).
    name: String,
    kind: Option<SensorKind>,
    outputs: Vec<String>,
    t_valid: Vec<f64>,
    t_arrival: Vec<f64>,
    /// Per reading, its outputs.
    y: Vec<Vec<f64>>,
    verdict: Vec<Option<Verdict>>,
}

/// Every sensor's readings over the run, by the sensor's index.
#[derive(Debug, Default)]
pub(super) struct ReadingTraces(Vec<SensorTrace>);

/// `sensors[3]:wheel_speed` → `wheel_speed_3`.
fn entity_name(name: &str) -> String {
    let index: String = name.chars().filter(char::is_ascii_digit).collect();
    let kind = name.rsplit(':').next().unwrap_or(name);
    format!("{kind}_{index}")
}

impl ReadingTraces {
    /// Keeps the readings of one control instant.
    pub(super) fn record(&mut self, arrived: &Arrived<'_>) {
        for (i, r) in arrived.readings.iter().enumerate() {
            if self.0.len() <= r.sensor {
                self.0.resize_with(r.sensor + 1, SensorTrace::default);
            }
            let trace = &mut self.0[r.sensor];
            if trace.name.is_empty() {
                trace.name = entity_name(arrived.names.get(r.sensor).map_or("", String::as_str));
                trace.kind = Some(r.model.kind());
                trace.outputs = r.model.output_names();
            }
            trace.t_valid.push(r.t_valid_s);
            trace.t_arrival.push(r.t_arrival_s);
            trace.y.push(r.y.iter().copied().collect());
            trace.verdict.push(arrived.verdicts.get(i).copied());
        }
    }

    /// The sensors and their outputs, for the layout (`gnss_0`, `[x_m, y_m]`).
    pub(super) fn sensors(&self) -> Vec<(String, Vec<String>)> {
        self.0
            .iter()
            .filter(|t| !t.name.is_empty())
            .map(|t| (t.name.clone(), t.outputs.clone()))
            .collect()
    }

    /// Sends every sensor's series, the point styles, and the GNSS fixes in the world.
    pub(super) fn send(&self, rec: &Out) -> Result<(), TelemetryError> {
        for trace in self.0.iter().filter(|t| !t.name.is_empty()) {
            trace.send(rec)?;
        }
        Ok(())
    }
}

impl SensorTrace {
    fn send(&self, rec: &Out) -> Result<(), TelemetryError> {
        let delayed = self
            .t_valid
            .iter()
            .zip(&self.t_arrival)
            .any(|(v, a)| a - v > 1e-9);
        let all: Vec<usize> = (0..self.y.len()).collect();
        let with = |v: Verdict| -> Vec<usize> {
            all.iter()
                .copied()
                .filter(|&j| self.verdict[j] == Some(v))
                .collect()
        };
        let (rejected, dropped) = (with(Verdict::Rejected), with(Verdict::Dropped));
        for (o, output) in self.outputs.iter().enumerate() {
            let base = format!("plots/sensors/{}/{output}", self.name);
            let mut series = vec![("valid", &self.t_valid, all.clone(), VALID)];
            if delayed {
                series.push(("arrived", &self.t_arrival, all.clone(), ARRIVED));
            }
            series.push(("rejected", &self.t_arrival, rejected.clone(), REJECTED));
            series.push(("dropped", &self.t_arrival, dropped.clone(), DROPPED));
            for (leaf, times, which, style) in series {
                if which.is_empty() {
                    continue;
                }
                let path = format!("{base}/{leaf}");
                rec.log_static(
                    &path,
                    &rerun::SeriesPoints::new()
                        .with_names([format!("{output} {leaf}")])
                        .with_colors([style.color()])
                        .with_markers([style.marker])
                        .with_marker_sizes([style.size]),
                )
                .map_err(rr)?;
                rec.send_columns(
                    &path,
                    [TimeColumn::new_duration_secs(
                        "sim_time",
                        which.iter().map(|&j| times[j]),
                    )],
                    rerun::Scalars::new(which.iter().map(|&j| self.y[j][o]))
                        .columns_of_unit_batches()
                        .map_err(rr)?,
                )
                .map_err(rr)?;
            }
        }
        if self.kind == Some(SensorKind::Gnss) && self.outputs.len() == 2 {
            let at = |which: &[usize]| -> Vec<[f32; 3]> {
                which
                    .iter()
                    .map(|&j| f32s([self.y[j][0], self.y[j][1], 0.1]))
                    .collect()
            };
            // Fixes without a verdict count as used (the estimator does not say).
            let (used, refused): (Vec<usize>, Vec<usize>) = all
                .iter()
                .partition(|&&j| self.verdict[j].is_none_or(|v| v == Verdict::Applied));
            for (leaf, which, style, radius) in [
                ("fixes", &used, VALID, 0.05),
                ("rejected", &refused, REJECTED, 0.25),
            ] {
                if which.is_empty() {
                    continue;
                }
                rec.log_static(
                    format!("world/sensors/{}/{leaf}", self.name),
                    &rerun::Points3D::new(at(which))
                        .with_colors([style.color()])
                        .with_radii([radius]),
                )
                .map_err(rr)?;
            }
        }
        Ok(())
    }
}

/// How a series of readings is drawn.
#[derive(Debug, Clone, Copy)]
struct Style {
    rgb: [u8; 3],
    marker: rerun::components::MarkerShape,
    size: f32,
}

impl Style {
    fn color(self) -> rerun::Color {
        let [r, g, b] = self.rgb;
        rerun::Color::from_rgb(r, g, b)
    }
}

const VALID: Style = Style {
    rgb: [60, 180, 90],
    marker: rerun::components::MarkerShape::Circle,
    size: 2.0,
};
const ARRIVED: Style = Style {
    rgb: [150, 150, 150],
    marker: rerun::components::MarkerShape::Diamond,
    size: 2.0,
};
const REJECTED: Style = Style {
    rgb: [230, 40, 40],
    marker: rerun::components::MarkerShape::Cross,
    size: 6.0,
};
const DROPPED: Style = Style {
    rgb: [240, 150, 20],
    marker: rerun::components::MarkerShape::Asterisk,
    size: 6.0,
};

#[cfg(test)]
mod tests {
    use super::entity_name;

    #[test]
    fn sensor_names_become_entity_names() {
        assert_eq!(entity_name("sensors[0]:gnss"), "gnss_0");
        assert_eq!(entity_name("sensors[12]:wheel_speed"), "wheel_speed_12");
    }
}

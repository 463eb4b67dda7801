//! Measurement models `y = h(x)` with Jacobians.

use nalgebra::{DMatrix, DVector};

use crate::model::truck_trailer::TruckTrailerParams;

/// A sensor set: `y = h(x)`, `C = ∂h/∂x`.
pub trait MeasurementModel: Send {
    /// Number of outputs.
    fn ny(&self) -> usize;
    /// Output names with units.
    fn output_names(&self) -> Vec<String>;
    /// Indices of outputs that are angles (innovations are wrapped).
    fn angle_outputs(&self) -> &[usize];
    /// `y = h(x)`.
    fn h(&self, x: &DVector<f64>) -> DVector<f64>;
    /// `C = ∂h/∂x` at `x`.
    fn jacobian(&self, x: &DVector<f64>) -> DMatrix<f64>;
    /// A copy of the model, owned (an estimator that keeps readings to re-apply them
    /// later holds them so).
    fn boxed(&self) -> Box<dyn MeasurementModel + Send>;
}

/// A linear sensor set `y = C x` (state selections, differences such as the hitch
/// angle `θ − ψ`).
#[derive(Debug, Clone, PartialEq)]
pub struct LinearMeasurement {
    c: DMatrix<f64>,
    angles: Vec<usize>,
    names: Vec<String>,
}

impl LinearMeasurement {
    /// `y = C x` with the given angle outputs and names.
    #[must_use]
    pub fn new(c: DMatrix<f64>, angle_outputs: Vec<usize>, names: Vec<String>) -> Self {
        Self {
            c,
            angles: angle_outputs,
            names,
        }
    }

    /// Measures the states `indices` of an `nx`-state model directly; `state_names`
    /// and `angle_states` are the model's.
    #[must_use]
    pub fn select(
        nx: usize,
        indices: &[usize],
        state_names: &[&str],
        angle_states: &[usize],
    ) -> Self {
        let mut c = DMatrix::<f64>::zeros(indices.len(), nx);
        for (row, &i) in indices.iter().enumerate() {
            c[(row, i)] = 1.0;
        }
        let angles = indices
            .iter()
            .enumerate()
            .filter(|(_, i)| angle_states.contains(i))
            .map(|(row, _)| row)
            .collect();
        let names = indices
            .iter()
            .map(|&i| {
                state_names
                    .get(i)
                    .map_or_else(|| format!("x{i}"), |s| (*s).to_owned())
            })
            .collect();
        Self { c, angles, names }
    }

    /// The chapter's sensor set for the car and the 4WS vehicle: `V_x, V_y, ψ`
    /// (states 2, 3, 4 of the 6-state models).
    #[must_use]
    pub fn velocities_and_heading(state_names: &[&str]) -> Self {
        Self::select(6, &[2, 3, 4], state_names, &[4])
    }

    /// A GNSS-like position sensor on states 0, 1 (`X, Y`) of a 6-state model.
    #[must_use]
    pub fn gnss_position(state_names: &[&str]) -> Self {
        Self::select(6, &[0, 1], state_names, &[])
    }

    /// The matrix `C`.
    #[must_use]
    pub fn matrix(&self) -> &DMatrix<f64> {
        &self.c
    }
}

impl MeasurementModel for LinearMeasurement {
    fn ny(&self) -> usize {
        self.c.nrows()
    }
    fn output_names(&self) -> Vec<String> {
        self.names.clone()
    }
    fn angle_outputs(&self) -> &[usize] {
        &self.angles
    }
    fn h(&self, x: &DVector<f64>) -> DVector<f64> {
        &self.c * x
    }
    fn jacobian(&self, _x: &DVector<f64>) -> DMatrix<f64> {
        self.c.clone()
    }
    fn boxed(&self) -> Box<dyn MeasurementModel + Send> {
        Box::new(self.clone())
    }
}

/// The chapter's truck sensors on the trailer-axle model `[x_i, y_i, θ, ψ]`: truck
/// rear-axle position `(x_i + L_i cos ψ, y_i + L_i sin ψ)` and, optionally, the hitch
/// angle `θ − ψ` (needed: the trailer is unobservable from truck position alone).
#[derive(Debug, Clone, PartialEq)]
pub struct TrailerAxleSensors {
    hitch_to_axle_m: f64,
    with_hitch_angle: bool,
    angles: Vec<usize>,
}

impl TrailerAxleSensors {
    /// Truck position, plus the hitch angle when `with_hitch_angle`.
    #[must_use]
    pub fn new(params: &TruckTrailerParams, with_hitch_angle: bool) -> Self {
        Self {
            hitch_to_axle_m: params.hitch_to_axle_m,
            with_hitch_angle,
            angles: if with_hitch_angle {
                vec![2]
            } else {
                Vec::new()
            },
        }
    }
}

impl MeasurementModel for TrailerAxleSensors {
    fn ny(&self) -> usize {
        2 + usize::from(self.with_hitch_angle)
    }
    fn output_names(&self) -> Vec<String> {
        let mut v = vec!["xt_m".to_owned(), "yt_m".to_owned()];
        if self.with_hitch_angle {
            v.push("hitch_rad".to_owned());
        }
        v
    }
    fn angle_outputs(&self) -> &[usize] {
        &self.angles
    }
    fn h(&self, x: &DVector<f64>) -> DVector<f64> {
        let li = self.hitch_to_axle_m;
        let (s, c) = x[3].sin_cos();
        let mut y = vec![x[0] + li * c, x[1] + li * s];
        if self.with_hitch_angle {
            y.push(x[2] - x[3]);
        }
        DVector::from_vec(y)
    }
    fn jacobian(&self, x: &DVector<f64>) -> DMatrix<f64> {
        let li = self.hitch_to_axle_m;
        let (s, c) = x[3].sin_cos();
        let mut m = DMatrix::<f64>::zeros(self.ny(), 4);
        m[(0, 0)] = 1.0;
        m[(0, 3)] = -li * s;
        m[(1, 1)] = 1.0;
        m[(1, 3)] = li * c;
        if self.with_hitch_angle {
            m[(2, 2)] = 1.0;
            m[(2, 3)] = -1.0;
        }
        m
    }
    fn boxed(&self) -> Box<dyn MeasurementModel + Send> {
        Box::new(self.clone())
    }
}

//! `agvlab linearize`: one linearization, its Riccati solution and gain as JSON.

use super::*;

/// The arguments of `agvlab linearize`.
#[derive(Debug, clap::Args)]
pub struct LinearizeArgs {
    /// Vehicle: a file, or a name in vehicles/ (car, truck_trailer, ws4).
    pub vehicle: PathBuf,
    /// Comma-separated state (design-model order, see the vehicle's model).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub state: Vec<f64>,
    /// Comma-separated input.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub input: Vec<f64>,
    /// Attenuation level (default: the vehicle file's; `inf` for LQR).
    #[arg(long)]
    pub rho: Option<f64>,
    /// Scalar input weight r (default: the vehicle file's; per-input weights stay).
    #[arg(long)]
    pub r: Option<f64>,
    /// Model form (default: the vehicle file's).
    #[arg(long, value_enum)]
    pub model: Option<FormChoice>,
}
/// Design-model form for `linearize`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FormChoice {
    /// Trigonometric.
    Full,
    /// The chapter's affine form.
    Affine,
}

pub(super) fn json_matrix(m: &DMatrix<f64>) -> serde_json::Value {
    serde_json::Value::Array(
        (0..m.nrows())
            .map(|i| {
                serde_json::Value::Array(
                    (0..m.ncols())
                        .map(|j| serde_json::json!(m[(i, j)]))
                        .collect(),
                )
            })
            .collect(),
    )
}

/// The vehicle file's design model with its own parameters (no world mismatch): car
/// and 4WS in the file's form, the truck's minimal trailer-axle model.
pub(super) fn design_model(spec: &VehicleSpec) -> crate::model::any::AnyModel {
    base_design_model(spec).with_servo(spec.steering_servo_s())
}

/// The vehicle's design model with the steering as an input.
fn base_design_model(spec: &VehicleSpec) -> crate::model::any::AnyModel {
    match spec.vehicle.kind {
        crate::files::vehicle::VehicleKind::Car => {
            crate::model::any::AnyModel::Car(CarModel::new(spec.car_params(), spec.form()))
        }
        crate::files::vehicle::VehicleKind::Ws4 => {
            crate::model::any::AnyModel::Ws4(Ws4Model::new(spec.ws4_params(), spec.form()))
        }
        crate::files::vehicle::VehicleKind::TruckTrailer => {
            crate::model::any::AnyModel::TrailerAxle(TrailerAxleModel {
                params: spec.truck_params(),
            })
        }
    }
}

pub(super) fn linearize(
    vehicle: &Path,
    state: &[f64],
    input: &[f64],
    rho: Option<f64>,
    r: Option<f64>,
    form: Option<FormChoice>,
) -> Result<String, CliError> {
    let vehicle =
        &files::resolve(files::params::FileKind::Vehicle, vehicle).map_err(ScenarioError::from)?;
    let spec = VehicleSpec::load(vehicle).map_err(ScenarioError::from)?;
    let mut spec = spec;
    if let Some(f) = form {
        spec.model.form = match f {
            FormChoice::Full => crate::files::vehicle::FormName::Full,
            FormChoice::Affine => crate::files::vehicle::FormName::Affine,
        };
    }
    let model = design_model(&spec);
    let (n, m) = (model.nx(), model.nu());
    // The numbers as given, and what the model has: `1,2 is 2 numbers for the 6 design
    // states x_m, …`.
    let given = |values: &[f64], what: &str, names: &[&str]| {
        let shown: Vec<String> = values.iter().map(f64::to_string).collect();
        format!(
            "{} is {} number{} for the {} {what} {}",
            shown.join(","),
            values.len(),
            if values.len() == 1 { "" } else { "s" },
            names.len(),
            names.join(", ")
        )
    };
    if state.len() != n || state.iter().any(|v| !v.is_finite()) {
        return Err(CliError::Input {
            what: "--state",
            value: given(state, "design states", model.state_names()),
            why: "needs one finite number per design state, in this order",
        });
    }
    if input.len() != m || input.iter().any(|v| !v.is_finite()) {
        return Err(CliError::Input {
            what: "--input",
            value: given(input, "inputs", model.input_names()),
            why: "needs one finite number per input, in this order",
        });
    }
    let mut tuning = spec.tuning();
    if let Some(rho) = rho {
        if !(rho > 0.0) {
            return Err(CliError::Input {
                what: "--rho",
                value: rho.to_string(),
                why: "must be > 0 (inf for LQR)",
            });
        }
        tuning.rho = rho;
    }
    if let Some(r) = r {
        if !(r.is_finite() && r > 0.0) {
            return Err(CliError::Input {
                what: "--r",
                value: r.to_string(),
                why: "must be a finite number > 0",
            });
        }
        tuning.r = r;
    }
    let x = DVector::from_column_slice(state);
    let u = DVector::from_column_slice(input);
    let j = model.jacobians(&x, &u);
    let problem = tuning.care_problem(j.a.clone(), j.b.clone());
    let rdiag: Vec<f64> = problem.r.diagonal().iter().copied().collect();
    let rho_json = if tuning.rho.is_finite() {
        serde_json::json!(tuning.rho)
    } else {
        serde_json::json!("inf")
    };
    match crate::math::riccati::solve_care(&problem, &CareOptions::default(), None) {
        Ok(sol) => {
            let mut k = j.b.transpose() * &sol.p;
            for (i, mut row) in k.row_iter_mut().enumerate() {
                row /= rdiag[i];
            }
            let eig = linalg::eigenvalues(&(&j.a - &j.b * &k)).unwrap_or_default();
            let v = serde_json::json!({
                "states": model.state_names(),
                "inputs": model.input_names(),
                "A": json_matrix(&j.a),
                "B": json_matrix(&j.b),
                "Q": json_matrix(&problem.q),
                "L": json_matrix(&problem.l),
                "r": tuning.r,
                "r_weights": tuning.r_weights,
                "rho": rho_json,
                "P": json_matrix(&sol.p),
                "K": json_matrix(&k),
                "residual": sol.residual,
                "closed_loop_eigenvalues": eig.iter().map(|z| serde_json::json!([z.re, z.im])).collect::<Vec<_>>(),
            });
            Ok(format!(
                "{}\n",
                serde_json::to_string_pretty(&v).unwrap_or_default()
            ))
        }
        Err(e) => Err(CliError::NoSolution {
            json: serde_json::json!({ "error": e.to_string(), "rho": rho_json }).to_string(),
        }),
    }
}

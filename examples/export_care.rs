//! Writes the benchmark's Riccati problems (car 6×2, 4WS 6×3, truck 4×2 at the points
//! of `benches/core.rs`) and agvlab's solutions as JSON on stdout, for the same-machine
//! comparison with SciPy in `benches/scipy_baseline.py`:
//!
//! ```sh
//! cargo run --release --example export_care > /tmp/care.json
//! python3 benches/scipy_baseline.py /tmp/care.json
//! ```

use std::fmt::Write as _;
use std::time::Instant;

use agvlab::control::hinf::HinfTuning;
use agvlab::math::riccati::{CareOptions, CareProblem, solve_care};
use agvlab::model::car::{CarModel, CarParams};
use agvlab::model::truck_trailer::{TrailerAxleModel, TruckTrailerParams};
use agvlab::model::ws4::{Ws4Model, Ws4Params};
use agvlab::model::{DynamicModel, ModelForm};
use agvlab::presets;
use nalgebra::{DMatrix, DVector};

fn problem<M: DynamicModel>(model: &M, x: &[f64], u: &[f64], t: &HinfTuning) -> CareProblem {
    let j = model.jacobians(
        &DVector::from_column_slice(x),
        &DVector::from_column_slice(u),
    );
    t.care_problem(j.a, j.b)
}

fn json_matrix(m: &DMatrix<f64>) -> String {
    let rows: Vec<String> = (0..m.nrows())
        .map(|i| {
            format!(
                "[{}]",
                (0..m.ncols())
                    .map(|j| format!("{:e}", m[(i, j)]))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })
        .collect();
    format!("[{}]", rows.join(", "))
}

fn main() {
    let car = CarModel::new(CarParams::mid_size_car(), ModelForm::Affine);
    let ws4 = Ws4Model::new(Ws4Params::utility_vehicle(), ModelForm::Affine);
    let truck = TrailerAxleModel {
        params: TruckTrailerParams::light_truck(),
    };
    let x6 = [0.1, 0.0, 10.01, 0.1, 0.001, 0.1];
    let cases = [
        (
            "car_6x2",
            problem(&car, &x6, &[50.0, 0.02], &presets::car_tuning(10.0)),
        ),
        (
            "ws4_6x3",
            problem(&ws4, &x6, &[60.0, 0.02, -0.01], &presets::ws4_tuning(10.0)),
        ),
        (
            "truck_4x2",
            problem(
                &truck,
                &[0.05, 0.0, 0.101, 0.051],
                &[5.0, 0.05],
                &presets::truck_tuning(10.0),
            ),
        ),
    ];
    let opts = CareOptions::default();
    let mut out = String::from("[\n");
    for (k, (name, pr)) in cases.iter().enumerate() {
        let Ok(sol) = solve_care(pr, &opts, None) else {
            eprintln!("{name}: no solution");
            std::process::exit(1);
        };
        // Median of 2001 cold solves, for the same-run ratio.
        let mut times: Vec<f64> = (0..2001)
            .map(|_| {
                let t0 = Instant::now();
                let _ = std::hint::black_box(solve_care(std::hint::black_box(pr), &opts, None));
                t0.elapsed().as_secs_f64()
            })
            .collect();
        times.sort_by(f64::total_cmp);
        let _ = writeln!(
            out,
            "  {{\"name\": \"{name}\", \"rho\": {}, \"a\": {}, \"b\": {}, \"q\": {}, \"r\": {}, \"l\": {}, \"p\": {}, \"agvlab_cold_median_s\": {:e}}}{}",
            pr.rho,
            json_matrix(&pr.a),
            json_matrix(&pr.b),
            json_matrix(&pr.q),
            json_matrix(&pr.r),
            json_matrix(&pr.l),
            json_matrix(&sol.p),
            times[1000],
            if k + 1 < cases.len() { "," } else { "" }
        );
    }
    out.push(']');
    println!("{out}");
}

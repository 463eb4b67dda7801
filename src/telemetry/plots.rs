//! Static SVG figures of a run, the chapter's figure kinds (Figs. 8.4–8.13, 8.22–8.33):
//! the XY path (reference, actual, estimate), every state against its reference and
//! estimate, the control inputs, and the estimation errors.
//!
//! [`plot_run`] reads a run directory's `series.csv` (and `summary.json` for the title),
//! so it works on any run after the fact: `agvlab plot RUN_DIR`.

use std::collections::HashMap;
use std::path::Path;

use plotters::prelude::*;

use super::TelemetryError;
use crate::math::angle::wrap_pi;
use crate::sim::report::output::write_atomic;

/// The figures of a velocity run (flatness control, §8.5): states, inputs, the
/// disturbance estimates against their truth (Figs. 8.36–8.43 kind), estimation errors.
pub const VELOCITY_FIGURES: [&str; 4] = [
    "fig_states.svg",
    "fig_inputs.svg",
    "fig_estimation_error.svg",
    "fig_disturbance.svg",
];

/// The figures [`plot_run`] writes for a path run.
pub const FIGURES: [&str; 4] = [
    "fig_xy.svg",
    "fig_states.svg",
    "fig_inputs.svg",
    "fig_estimation_error.svg",
];

/// A run's `series.csv` by column.
#[derive(Debug, Clone, Default)]
pub struct Series {
    /// Column names in file order.
    pub names: Vec<String>,
    columns: HashMap<String, Vec<f64>>,
}

impl Series {
    /// Parses `series.csv` text.
    ///
    /// # Errors
    /// A message naming the line when a row does not fit the header.
    pub fn parse(text: &str) -> Result<Self, String> {
        let mut lines = text.lines();
        let header = lines.next().ok_or("empty file")?;
        let names: Vec<String> = header.split(',').map(str::to_owned).collect();
        let mut cols: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
        for (i, line) in lines.enumerate() {
            let fields: Vec<&str> = line.split(',').collect();
            if fields.len() != names.len() {
                return Err(format!(
                    "line {}: {} fields, header has {}",
                    i + 2,
                    fields.len(),
                    names.len()
                ));
            }
            for (c, f) in cols.iter_mut().zip(fields) {
                c.push(f.trim().parse::<f64>().unwrap_or(f64::NAN));
            }
        }
        Ok(Self {
            columns: names.iter().cloned().zip(cols).collect(),
            names,
        })
    }

    /// A column.
    #[must_use]
    pub fn get(&self, name: &str) -> Option<&[f64]> {
        self.columns.get(name).map(Vec::as_slice)
    }

    /// The names after `prefix` (e.g. the states from `truth_`).
    #[must_use]
    pub fn with_prefix(&self, prefix: &str) -> Vec<String> {
        self.names
            .iter()
            .filter_map(|n| n.strip_prefix(prefix).map(str::to_owned))
            .collect()
    }
}

/// The vehicle of a run directory as its title names it: the vehicle file's stem
/// (`car_mf`) from `scenario.resolved.toml`, else the vehicle's name in the summary.
fn vehicle_label(dir: &Path, summary: &serde_json::Value) -> String {
    std::fs::read_to_string(dir.join("scenario.resolved.toml"))
        .ok()
        .and_then(|t| toml::from_str::<toml::Table>(&t).ok())
        .and_then(|t| {
            let file = t.get("vehicle_file")?.as_str()?;
            Path::new(file)
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
        })
        .unwrap_or_else(|| summary["vehicle"].as_str().unwrap_or("?").to_owned())
}

/// One curve: label, colour, points.
type Curve = (String, RGBColor, Vec<(f64, f64)>);

const TRUTH: RGBColor = RGBColor(200, 40, 40);
const REFERENCE: RGBColor = RGBColor(30, 30, 30);
const ESTIMATE: RGBColor = RGBColor(40, 110, 220);

/// Unit of a design-state or input name from its suffix.
/// Whether a series column holds an angle (its unit is rad: `psi_rad`, `theta_rad`).
fn is_angle(name: &str) -> bool {
    unit(name) == "rad"
}

fn unit(name: &str) -> &'static str {
    for (suffix, unit) in [
        ("_mps", "m/s"),
        ("_radps", "rad/s"),
        ("_rad", "rad"),
        ("_m", "m"),
        ("_nm", "N·m"),
        ("_n", "N"),
    ] {
        if name.ends_with(suffix) {
            return unit;
        }
    }
    ""
}

fn range(curves: &[Curve], axis: usize, square: bool) -> (f64, f64) {
    let vals = curves
        .iter()
        .flat_map(|c| c.2.iter().map(move |p| if axis == 0 { p.0 } else { p.1 }))
        .filter(|v| v.is_finite());
    let (lo, hi) = vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let span = (hi - lo).max(if square { 1.0 } else { 1e-6 });
    let pad = 0.05 * span;
    (lo - pad, hi + pad)
}

/// Draws `curves` in `area` with axis labels.
fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    x_label: &str,
    y_label: &str,
    curves: &[Curve],
    equal_axes: bool,
) -> Result<(), String> {
    let (mut x0, mut x1) = range(curves, 0, equal_axes);
    let (mut y0, mut y1) = range(curves, 1, equal_axes);
    if equal_axes {
        // Same metres per pixel on both axes (roughly: the panels are near-square).
        let half = 0.5 * (x1 - x0).max(y1 - y0);
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        (x0, x1, y0, y1) = (cx - half, cx + half, cy - half, cy + half);
    }
    // The legend hides no data: it goes in a corner free of points, else above them in
    // headroom added to the y axis.
    let legend = (curves.len() > 1).then(|| {
        let size = legend_size(area, curves);
        legend_corner(curves, (x0, x1), (y0, y1), size).unwrap_or_else(|()| {
            // The band of height h at the top of the new span starts above y1.
            y1 = (y1 - size.1 * y0) / (1.0 - size.1);
            SeriesLabelPosition::UpperRight
        })
    });
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 16))
        .margin(10)
        .x_label_area_size(36)
        .y_label_area_size(64)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|e| e.to_string())?;
    for (label, color, points) in curves {
        let color = *color;
        chart
            .draw_series(LineSeries::new(
                points
                    .iter()
                    .copied()
                    .filter(|p| p.0.is_finite() && p.1.is_finite()),
                color.stroke_width(2),
            ))
            .map_err(|e| e.to_string())?
            .label(label.as_str())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
            });
    }
    if let Some(corner) = legend {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .position(corner)
            .draw()
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// The legend box's size as fractions of the plot area of `area` (the panel less its
/// caption, label areas and margins, as [`panel`] lays them out), with a margin: a
/// row of 12 px text per curve, the sample line and the longest label.
fn legend_size<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    curves: &[Curve],
) -> (f64, f64) {
    let (w, h) = area.dim_in_pixel();
    let plot_w = f64::from(w.saturating_sub(64 + 2 * 10)).max(1.0);
    let plot_h = f64::from(h.saturating_sub(36 + 2 * 10 + 26)).max(1.0);
    let chars = curves
        .iter()
        .map(|c| c.0.chars().count())
        .max()
        .unwrap_or(0);
    #[allow(clippy::cast_precision_loss)]
    let (box_w, box_h) = (50.0 + 7.0 * chars as f64, 16.0 + 18.0 * curves.len() as f64);
    ((box_w / plot_w).min(0.95), (box_h / plot_h).min(0.6))
}

/// Where a panel's legend goes: the corner of the plot area with the fewest points
/// under the legend box (`w`, `h`: its size as fractions of the plot area), the upper
/// right first among equals. `Err(())` when every corner covers data.
fn legend_corner(
    curves: &[Curve],
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
    (w, h): (f64, f64),
) -> Result<SeriesLabelPosition, ()> {
    let (dx, dy) = (x1 - x0, y1 - y0);
    let corners = [
        (
            SeriesLabelPosition::UpperRight,
            (x1 - w * dx, x1),
            (y1 - h * dy, y1),
        ),
        (
            SeriesLabelPosition::UpperLeft,
            (x0, x0 + w * dx),
            (y1 - h * dy, y1),
        ),
        (
            SeriesLabelPosition::LowerRight,
            (x1 - w * dx, x1),
            (y0, y0 + h * dy),
        ),
        (
            SeriesLabelPosition::LowerLeft,
            (x0, x0 + w * dx),
            (y0, y0 + h * dy),
        ),
    ];
    let points = || curves.iter().flat_map(|c| c.2.iter());
    corners
        .into_iter()
        .find(|(_, (a, b), (c, d))| {
            !points().any(|p| p.0 >= *a && p.0 <= *b && p.1 >= *c && p.1 <= *d)
        })
        .map(|(corner, _, _)| corner)
        .ok_or(())
}

/// A figure of `panels` (title, y label, curves), laid out in a grid of `cols` columns.
fn grid_figure(
    title: &str,
    panels: &[(String, String, Vec<Curve>)],
    cols: usize,
    x_label: &str,
) -> Result<String, String> {
    let rows = panels.len().div_ceil(cols).max(1);
    // One column figures are wider (their titles are long).
    let (w, h) = ((480 * cols).max(900), 300 * rows + 40);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(
            &mut svg,
            (
                u32::try_from(w).unwrap_or(1920),
                u32::try_from(h).unwrap_or(1200),
            ),
        )
        .into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let root = root
            .titled(title, ("sans-serif", 20))
            .map_err(|e| e.to_string())?;
        let areas = root.split_evenly((rows, cols));
        for (area, (name, ylab, curves)) in areas.iter().zip(panels) {
            panel(area, name, x_label, ylab, curves, false)?;
        }
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

/// A curve of an [`XyPanel`]: label, RGB colour, points.
pub type XyCurve = (String, (u8, u8, u8), Vec<(f64, f64)>);

/// One panel of [`xy_figure`]: title, axis labels, and curves (label, RGB colour,
/// points).
#[derive(Debug, Clone, PartialEq)]
pub struct XyPanel {
    /// Panel title.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// The curves: label, colour, points.
    pub curves: Vec<XyCurve>,
}

/// An SVG figure of `panels` in a grid of `cols` columns, each with its own axes.
///
/// # Errors
/// The plotting library's message.
pub fn xy_figure(title: &str, panels: &[XyPanel], cols: usize) -> Result<String, String> {
    let cols = cols.max(1);
    let rows = panels.len().div_ceil(cols).max(1);
    let (w, h) = ((520 * cols).max(900), 340 * rows + 40);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(
            &mut svg,
            (
                u32::try_from(w).unwrap_or(1920),
                u32::try_from(h).unwrap_or(1200),
            ),
        )
        .into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let root = root
            .titled(title, ("sans-serif", 20))
            .map_err(|e| e.to_string())?;
        let areas = root.split_evenly((rows, cols));
        for (area, p) in areas.iter().zip(panels) {
            let curves: Vec<Curve> = p
                .curves
                .iter()
                .map(|(l, (r, g, b), pts)| (l.clone(), RGBColor(*r, *g, *b), pts.clone()))
                .collect();
            panel(area, &p.title, &p.x_label, &p.y_label, &curves, false)?;
        }
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

/// A road run's lane and road edges under its path, from `lanes.csv` (none without
/// one, or when it cannot be read: the figure is still drawn).
fn lane_curves(dir: &Path) -> Vec<Curve> {
    let Ok(text) = std::fs::read_to_string(dir.join("lanes.csv")) else {
        return Vec::new();
    };
    let mut lines: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    for row in text.lines().skip(1) {
        let mut f = row.split(',');
        let (Some(name), Some(x), Some(y)) = (f.next(), f.next(), f.next()) else {
            continue;
        };
        let (Ok(x), Ok(y)) = (x.parse::<f64>(), y.parse::<f64>()) else {
            continue;
        };
        match lines.last_mut() {
            Some((n, pts)) if n == name => pts.push((x, y)),
            _ => lines.push((name.to_owned(), vec![(x, y)])),
        }
    }
    lines
        .into_iter()
        .map(|(name, pts)| {
            let (label, colour) = match name.as_str() {
                "lane_left" | "lane_right" => {
                    (name.replace('_', " ") + " edge", RGBColor(150, 150, 150))
                }
                _ => (name.replace('_', " ") + " edge", RGBColor(90, 90, 90)),
            };
            (label, colour, pts)
        })
        .collect()
}

/// Writes the figures of the run in `dir` into `dir`; returns their file names.
///
/// # Errors
/// [`TelemetryError::Plot`] naming the file when `series.csv` is missing or malformed
/// or a figure cannot be written.
#[allow(clippy::too_many_lines)]
pub fn plot_run(dir: &Path) -> Result<Vec<String>, TelemetryError> {
    let csv_path = dir.join("series.csv");
    let fail = |file: &Path, message: String| TelemetryError::Plot {
        file: file.display().to_string(),
        message,
    };
    let text = std::fs::read_to_string(&csv_path).map_err(|e| fail(&csv_path, e.to_string()))?;
    let s = Series::parse(&text).map_err(|m| fail(&csv_path, m))?;
    let title = std::fs::read_to_string(dir.join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .map_or_else(
            || dir.display().to_string(),
            |v| {
                format!(
                    "{} / {} / {} / {} / plant {}",
                    v["world"].as_str().unwrap_or("?"),
                    vehicle_label(dir, &v),
                    v["controller"].as_str().unwrap_or("?"),
                    v["estimator"].as_str().unwrap_or("?"),
                    v["plant"].as_str().unwrap_or("?")
                )
            },
        );
    let t = s
        .get("t_s")
        .ok_or_else(|| fail(&csv_path, "no t_s column".to_owned()))?;
    let states = s.with_prefix("truth_");
    let inputs = s.with_prefix("u_");
    let xy = |prefix: &str| -> Vec<(f64, f64)> {
        match (
            s.get(&format!(
                "{prefix}_{}",
                states.first().map_or("", String::as_str)
            )),
            s.get(&format!(
                "{prefix}_{}",
                states.get(1).map_or("", String::as_str)
            )),
        ) {
            (Some(x), Some(y)) => x.iter().copied().zip(y.iter().copied()).collect(),
            _ => Vec::new(),
        }
    };
    let vs_t = |col: &str| -> Vec<(f64, f64)> {
        s.get(col)
            .map(|v| t.iter().copied().zip(v.iter().copied()).collect())
            .unwrap_or_default()
    };
    let mut written = Vec::new();
    let mut write = |name: &str, svg: Result<String, String>| -> Result<(), TelemetryError> {
        let path = dir.join(name);
        let svg = svg.map_err(|m| fail(&path, m))?;
        write_atomic(dir, name, svg.as_bytes()).map_err(|e| fail(&path, e.to_string()))?;
        written.push(name.to_owned());
        Ok(())
    };

    // A velocity run (flatness control) has no path; it has disturbances instead.
    let has_path = states.first().is_some_and(|n| n.ends_with("_m"));
    // XY path.
    let mut xy_curves: Vec<Curve> = lane_curves(dir);
    xy_curves.extend([
        ("estimate".to_owned(), ESTIMATE, xy("est")),
        ("actual".to_owned(), TRUTH, xy("truth")),
        ("reference".to_owned(), REFERENCE, xy("ref")),
    ]);
    // Equal scales unless the path is long and thin (a lane change on 300 m).
    let (xr, yr) = (range(&xy_curves, 0, false), range(&xy_curves, 1, false));
    let aspect = (xr.1 - xr.0) / (yr.1 - yr.0).max(1e-9);
    let equal = (0.25..=4.0).contains(&aspect);
    let svg = (|| {
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, (720, 720)).into_drawing_area();
            root.fill(&WHITE).map_err(|e| e.to_string())?;
            let (xn, yn) = (
                states.first().cloned().unwrap_or_default(),
                states.get(1).cloned().unwrap_or_default(),
            );
            panel(
                &root,
                &format!("XY path — {title}"),
                &format!("{xn} ({})", unit(&xn)),
                &format!("{yn} ({})", unit(&yn)),
                &xy_curves,
                equal,
            )?;
            root.present().map_err(|e| e.to_string())?;
        }
        Ok(svg)
    })();
    if has_path {
        write(FIGURES[0], svg)?;
    }

    // States against reference and estimate.
    let panels: Vec<(String, String, Vec<Curve>)> = states
        .iter()
        .map(|n| {
            (
                n.clone(),
                format!("{n} ({})", unit(n)),
                vec![
                    ("estimate".to_owned(), ESTIMATE, vs_t(&format!("est_{n}"))),
                    ("actual".to_owned(), TRUTH, vs_t(&format!("truth_{n}"))),
                    ("reference".to_owned(), REFERENCE, vs_t(&format!("ref_{n}"))),
                ],
            )
        })
        .collect();
    write(
        FIGURES[1],
        grid_figure(&format!("States — {title}"), &panels, 2, "t (s)"),
    )?;

    // Inputs.
    let panels: Vec<(String, String, Vec<Curve>)> = inputs
        .iter()
        .map(|n| {
            (
                n.clone(),
                format!("{n} ({})", unit(n)),
                vec![("applied".to_owned(), TRUTH, vs_t(&format!("u_{n}")))],
            )
        })
        .collect();
    write(
        FIGURES[2],
        grid_figure(&format!("Control inputs — {title}"), &panels, 1, "t (s)"),
    )?;

    // Estimation errors.
    let panels: Vec<(String, String, Vec<Curve>)> = states
        .iter()
        .map(|n| {
            let err = match (s.get(&format!("est_{n}")), s.get(&format!("truth_{n}"))) {
                (Some(e), Some(x)) => t
                    .iter()
                    .zip(e.iter().zip(x))
                    .map(|(t, (e, x))| {
                        // Angle columns (unit rad) are continuous; errors are wrapped.
                        let d = e - x;
                        (*t, if is_angle(n) { wrap_pi(d) } else { d })
                    })
                    .collect(),
                _ => Vec::new(),
            };
            (
                n.clone(),
                format!("estimate − truth ({})", unit(n)),
                vec![("error".to_owned(), ESTIMATE, err)],
            )
        })
        .collect();
    write(
        FIGURES[3],
        grid_figure(&format!("Estimation error — {title}"), &panels, 2, "t (s)"),
    )?;
    if s.get("f_a_true").is_some() {
        let panels: Vec<(String, String, Vec<Curve>)> =
            [("f_a", "f_a (m/s²)"), ("f_b", "f_b (kg·m²/s³)")]
                .iter()
                .map(|(n, ylab)| {
                    (
                        (*n).to_owned(),
                        (*ylab).to_owned(),
                        vec![
                            ("estimate".to_owned(), ESTIMATE, vs_t(&format!("{n}_est"))),
                            (
                                "truth (from the plant)".to_owned(),
                                TRUTH,
                                vs_t(&format!("{n}_true")),
                            ),
                        ],
                    )
                })
                .collect();
        write(
            VELOCITY_FIGURES[3],
            grid_figure(
                &format!("Disturbance estimate vs truth — {title}"),
                &panels,
                1,
                "t (s)",
            ),
        )?;
    }
    Ok(written)
}

/// Colours of the runs of a comparison, in order.
pub const RUN_COLOURS: [(u8, u8, u8); 6] = [
    (220, 50, 50),
    (40, 110, 220),
    (30, 150, 70),
    (150, 60, 180),
    (230, 130, 20),
    (60, 60, 60),
];

/// Writes the overlay of the runs in `dirs` (each with its `series.csv`) into `out`:
/// `compare.svg` — the XY paths against the reference, the distance from the timed
/// reference, and every input, one curve per run labelled by its directory's name.
/// Returns the file name.
///
/// # Errors
/// [`TelemetryError::Plot`] naming the file when a series is missing or malformed or
/// the figure cannot be written.
pub fn plot_compare(dirs: &[std::path::PathBuf], out: &Path) -> Result<String, TelemetryError> {
    let fail = |file: &Path, message: String| TelemetryError::Plot {
        file: file.display().to_string(),
        message,
    };
    let mut runs = Vec::new();
    for d in dirs {
        let file = d.join("series.csv");
        let text = std::fs::read_to_string(&file).map_err(|e| fail(&file, e.to_string()))?;
        let series = Series::parse(&text).map_err(|m| fail(&file, m))?;
        let label = d.file_name().map_or_else(
            || d.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        runs.push((label, series, file));
    }
    let mut xy = Vec::new();
    let mut err = Vec::new();
    let mut inputs: Vec<(String, Vec<XyCurve>)> = Vec::new();
    for (i, (label, s, file)) in runs.iter().enumerate() {
        let col = |n: &str| {
            s.get(n)
                .map(<[f64]>::to_vec)
                .ok_or_else(|| fail(file, format!("no column {n}")))
        };
        let t = col("t_s")?;
        let states = s.with_prefix("truth_");
        let (xn, yn) = match (states.first(), states.get(1)) {
            (Some(x), Some(y)) => (x.clone(), y.clone()),
            _ => return Err(fail(file, "fewer than two states".to_owned())),
        };
        let (x, y) = (col(&format!("truth_{xn}"))?, col(&format!("truth_{yn}"))?);
        let (rx, ry) = (col(&format!("ref_{xn}"))?, col(&format!("ref_{yn}"))?);
        let c = RUN_COLOURS[i % RUN_COLOURS.len()];
        if i == 0 {
            xy.push((
                "reference".to_owned(),
                (30, 30, 30),
                rx.iter().zip(&ry).map(|(a, b)| (*a, *b)).collect(),
            ));
        }
        xy.push((
            label.clone(),
            c,
            x.iter().zip(&y).map(|(a, b)| (*a, *b)).collect(),
        ));
        err.push((
            label.clone(),
            c,
            t.iter()
                .enumerate()
                .map(|(k, tk)| (*tk, (x[k] - rx[k]).hypot(y[k] - ry[k])))
                .collect(),
        ));
        for u in s.with_prefix("u_") {
            let v = col(&format!("u_{u}"))?;
            let curve = (label.clone(), c, t.iter().copied().zip(v).collect());
            match inputs.iter_mut().find(|(n, _)| *n == u) {
                Some((_, curves)) => curves.push(curve),
                None => inputs.push((u, vec![curve])),
            }
        }
    }
    let mut panels = vec![
        XyPanel {
            title: "XY path".to_owned(),
            x_label: "x (m)".to_owned(),
            y_label: "y (m)".to_owned(),
            curves: xy,
        },
        XyPanel {
            title: "distance from the timed reference".to_owned(),
            x_label: "t (s)".to_owned(),
            y_label: "m".to_owned(),
            curves: err,
        },
    ];
    for (u, curves) in inputs {
        panels.push(XyPanel {
            title: format!("input {u}"),
            x_label: "t (s)".to_owned(),
            y_label: unit(&u).to_owned(),
            curves,
        });
    }
    let names: Vec<&str> = runs.iter().map(|r| r.0.as_str()).collect();
    let svg = xy_figure(&format!("Comparison: {}", names.join(", ")), &panels, 2)
        .map_err(|m| fail(&out.join("compare.svg"), m))?;
    std::fs::create_dir_all(out).map_err(|e| fail(out, e.to_string()))?;
    crate::sim::report::output::write_atomic(out, "compare.svg", svg.as_bytes())
        .map_err(|e| fail(&out.join("compare.svg"), e.to_string()))?;
    Ok("compare.svg".to_owned())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curve(points: &[(f64, f64)]) -> Curve {
        ("c".to_owned(), TRUTH, points.to_vec())
    }

    #[test]
    fn the_legend_goes_to_a_corner_without_data_upper_right_first() {
        let (x, y) = ((0.0, 10.0), (0.0, 10.0));
        let size = (0.3, 0.2);
        // A rising line crosses the upper-right and lower-left corners.
        let rising = [curve(&[(0.0, 0.0), (5.0, 5.0), (10.0, 10.0)])];
        let c = legend_corner(&rising, x, y, size).expect("a free corner");
        assert!(matches!(c, SeriesLabelPosition::UpperLeft), "{c:?}");
        // Nothing near the top: the upper right.
        let low = [curve(&[(0.0, 1.0), (10.0, 1.0)])];
        let c = legend_corner(&low, x, y, size).expect("a free corner");
        assert!(matches!(c, SeriesLabelPosition::UpperRight), "{c:?}");
        // Data in every corner: none (the panel adds headroom instead).
        let corners = [curve(&[(0.5, 0.5), (9.5, 0.5), (0.5, 9.5), (9.5, 9.5)])];
        assert!(legend_corner(&corners, x, y, size).is_err());
    }

    #[test]
    fn a_run_figure_names_its_vehicle_file() {
        let dir = std::env::temp_dir().join(format!("agvlab-plot-title-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        std::fs::write(
            dir.join("scenario.resolved.toml"),
            "vehicle_file = \"vehicles/car_mf.toml\"\nworld_file = \"worlds/car_path_3.toml\"\n",
        )
        .expect("write");
        let summary = serde_json::json!({"vehicle": "mid-size FWD saloon"});
        assert_eq!(vehicle_label(&dir, &summary), "car_mf");
        std::fs::remove_file(dir.join("scenario.resolved.toml")).expect("remove");
        assert_eq!(vehicle_label(&dir, &summary), "mid-size FWD saloon");
        let _ = std::fs::remove_dir_all(&dir);
    }
}

//! The Pareto plots: per map and elevation, GPU ms (x) against median UV error (y, log), one
//! line per method across its step settings, the Pareto front in white; the reference is left
//! out (it is what the errors are measured against).
//!
//! The plots carry no text: plotters needs a registered font to draw any, and the project bundles
//! none, so `report.md` gives the colour legend and the decades the grey lines mark instead.

use std::path::Path;

use plotters::prelude::*;
use relief_material::ShadingMethod;

use super::{Case, Results};

/// Errors below this are drawn at it: the log axis has no zero (the reference's own row).
pub const FLOOR: f64 = 1e-3;

/// One colour per method, in the order of [`ShadingMethod::ALL`].
const PALETTE: [(u8, u8, u8, &str); 9] = [
    (128, 128, 128, "grey"),
    (31, 119, 180, "blue"),
    (255, 127, 14, "orange"),
    (44, 160, 44, "green"),
    (214, 39, 40, "red"),
    (148, 103, 189, "purple"),
    (140, 86, 75, "brown"),
    (227, 119, 194, "pink"),
    (188, 189, 34, "olive"),
];

fn colour(method: &str) -> RGBColor {
    let index = ShadingMethod::ALL
        .iter()
        .position(|m| m.id() == method)
        .unwrap_or(0)
        % PALETTE.len();
    let (r, g, b, _) = PALETTE[index];
    RGBColor(r, g, b)
}

/// The legend as report text: "`flat` grey, `normal_mapped` blue, …".
pub fn legend() -> String {
    ShadingMethod::ALL
        .iter()
        .zip(PALETTE.iter().cycle())
        .map(|(m, (_, _, _, name))| format!("`{}` {name}", m.id()))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The cases on the Pareto front of `points` (x: ms, y: error): none other is both faster and
/// more accurate. Sorted by x.
pub fn pareto(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut sorted = points.to_vec();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let mut front: Vec<(f64, f64)> = Vec::new();
    for p in sorted {
        if front.last().is_none_or(|last| p.1 < last.1) {
            front.push(p);
        }
    }
    front
}

fn draw(cases: &[&Case], path: &Path) -> anyhow::Result<()> {
    let point = |c: &Case| Some((c.gpu_ms_median?, c.uv_err_median?.max(FLOOR)));
    let all: Vec<(f64, f64)> = cases.iter().filter_map(|c| point(c)).collect();
    anyhow::ensure!(!all.is_empty(), "nothing to plot");
    let x_max = all.iter().map(|p| p.0).fold(0.0, f64::max) * 1.1 + 1e-6;
    let y_max = all.iter().map(|p| p.1).fold(FLOOR, f64::max) * 2.0;
    let plotting = |e: DrawingAreaErrorKind<_>| anyhow::anyhow!("drawing {}: {e}", path.display());
    // Drawn into memory and encoded with the project's `image` crate: plotters' own file output
    // would pull in a second version of it.
    let (width, height) = (800u32, 600u32);
    let mut buffer = vec![0u8; (width * height * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buffer, (width, height)).into_drawing_area();
        root.fill(&RGBColor(20, 20, 24)).map_err(plotting)?;
        let mut chart = ChartBuilder::on(&root)
            .margin(24)
            .build_cartesian_2d(0.0..x_max, (FLOOR * 0.5..y_max).log_scale())
            .map_err(plotting)?;
        // Decade lines stand in for the y labels the missing font cannot draw.
        let mut decade = FLOOR;
        while decade < y_max {
            chart
                .draw_series(LineSeries::new(
                    [(0.0, decade), (x_max, decade)],
                    RGBColor(70, 70, 70),
                ))
                .map_err(plotting)?;
            decade *= 10.0;
        }
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(0.0, FLOOR * 0.5), (x_max, y_max)],
                RGBColor(120, 120, 120),
            )))
            .map_err(plotting)?;
        let mut methods: Vec<&str> = Vec::new();
        for c in cases {
            if !methods.contains(&c.method.as_str()) {
                methods.push(&c.method);
            }
        }
        for method in methods {
            let mut points: Vec<(Option<u32>, (f64, f64))> = cases
                .iter()
                .filter(|c| c.method == method)
                .filter_map(|c| Some((c.steps, point(c)?)))
                .collect();
            points.sort_by_key(|(steps, _)| *steps);
            let style = colour(method);
            chart
                .draw_series(LineSeries::new(
                    points.iter().map(|(_, p)| *p),
                    style.stroke_width(2),
                ))
                .map_err(plotting)?;
            chart
                .draw_series(
                    points
                        .iter()
                        .map(|(_, p)| Circle::new(*p, 5, style.filled())),
                )
                .map_err(plotting)?;
        }
        let front = pareto(&all);
        chart
            .draw_series(LineSeries::new(
                front.iter().copied(),
                WHITE.stroke_width(1),
            ))
            .map_err(plotting)?;
        chart
            .draw_series(
                front
                    .iter()
                    .map(|p| Circle::new(*p, 8, WHITE.stroke_width(2))),
            )
            .map_err(plotting)?;
        root.present().map_err(plotting)?;
    }
    let image = image::RgbImage::from_raw(width, height, buffer)
        .ok_or_else(|| anyhow::anyhow!("the plot buffer does not match its size"))?;
    crate::cli::output::save_image(&image.into(), path, image::ImageFormat::Png)
}

/// Draws one plot per map and elevation into `dir`; returns the file names written.
pub fn write_all(results: &Results, dir: &Path) -> anyhow::Result<Vec<String>> {
    let mut views: Vec<(String, f32)> = Vec::new();
    for c in &results.cases {
        if !views
            .iter()
            .any(|(h, e)| *h == c.height_map && *e == c.elevation)
        {
            views.push((c.height_map.clone(), c.elevation));
        }
    }
    let mut names = Vec::new();
    for (map, elevation) in views {
        let cases: Vec<&Case> = results
            .cases
            .iter()
            // The reference is the truth (zero error) and costs orders of magnitude more: on the
            // plot it would only squeeze the methods into one corner.
            .filter(|c| c.height_map == map && c.elevation == elevation && c.method != "reference")
            .collect();
        if cases
            .iter()
            .all(|c| c.gpu_ms_median.is_none() || c.uv_err_median.is_none())
        {
            // Without timestamps there is no x axis to plot against.
            continue;
        }
        let stem = Path::new(&map)
            .file_stem()
            .map_or_else(|| "map".to_owned(), |s| s.to_string_lossy().into_owned())
            .replace(
                |c: char| !c.is_ascii_alphanumeric() && c != '-' && c != '_',
                "_",
            );
        let name = format!("pareto-{stem}-{elevation}.png");
        draw(&cases, &dir.join(&name))?;
        names.push(name);
    }
    Ok(names)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pareto_front_keeps_only_points_nothing_beats() {
        let front = pareto(&[(1.0, 5.0), (2.0, 1.0), (3.0, 2.0), (0.5, 9.0), (4.0, 0.5)]);
        assert_eq!(front, vec![(0.5, 9.0), (1.0, 5.0), (2.0, 1.0), (4.0, 0.5)]);
    }
}

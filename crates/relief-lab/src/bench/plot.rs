//! The Pareto plots: per map and elevation, GPU ms (x) against median UV error (y, log), one
//! line per method across its step settings, the Pareto front in white; the reference is left
//! out (it is what the errors are measured against).
//!
//! Each plot names its view and machine in a title, labels its axes and ticks, names every
//! method in a legend beside the chart and writes the step count beside its points. The text is
//! drawn with Ubuntu Light, the sans-serif font egui bundles (`epaint_default_fonts`, under the
//! Ubuntu Font Licence 1.0), registered with plotters' `ab_glyph` backend once per process: no
//! system font is read, so the plots look the same on every machine.

use std::path::Path;
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;
use relief_material::ShadingMethod;

use super::{Case, Machine, Results};

/// Errors below this are drawn at it: the log axis has no zero (the reference's own row).
pub const FLOOR: f64 = 1e-3;

/// The font family the plots' text is registered and drawn under.
const FAMILY: &str = "sans-serif";

/// The plot's size in pixels.
const SIZE: (u32, u32) = (960, 640);
/// The height of the title band above the chart.
const HEADER: u32 = 84;
/// The width of the legend column right of the chart.
const LEGEND: u32 = 200;

const BACKGROUND: RGBColor = RGBColor(20, 20, 24);
const TEXT: RGBColor = RGBColor(225, 225, 225);
const DIM_TEXT: RGBColor = RGBColor(160, 160, 165);

/// One colour per method, in the order of [`ShadingMethod::ALL`] (matplotlib's "tab10").
const PALETTE: [(u8, u8, u8); 9] = [
    (128, 128, 128),
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (188, 189, 34),
];

fn colour(method: &str) -> RGBColor {
    let index = ShadingMethod::ALL
        .iter()
        .position(|m| m.id() == method)
        .unwrap_or(0)
        % PALETTE.len();
    let (r, g, b) = PALETTE[index];
    RGBColor(r, g, b)
}

/// `colour` a third of the way to white: the darker palette colours (brown, red) stay legible as
/// text on the dark background.
fn light(colour: RGBColor) -> RGBColor {
    let mix = |c: u8| c + (255 - c) / 3;
    RGBColor(mix(colour.0), mix(colour.1), mix(colour.2))
}

/// Registers the plots' font with plotters, once per process; later calls return the first
/// call's outcome.
fn register_font() -> Result<(), String> {
    static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            plotters::style::register_font(
                FAMILY,
                FontStyle::Normal,
                epaint_default_fonts::UBUNTU_LIGHT,
            )
            .map_err(|_| "the bundled font Ubuntu Light does not parse".to_owned())
        })
        .clone()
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

/// A tick label: up to three decimals, trailing zeros dropped ("0.001", "2.5", "10").
fn tick(value: f64) -> String {
    let text = format!("{value:.3}");
    let text = text.trim_end_matches('0').trim_end_matches('.');
    if text.is_empty() || text == "-" {
        "0".to_owned()
    } else {
        text.to_owned()
    }
}

/// One method's points on a plot, by step setting: its id and `(steps, (ms, error))`.
type Line<'a> = (&'a str, Vec<(Option<u32>, (f64, f64))>);

/// Where a chart point `(ms, error)` lands in pixels.
type PixelOf<'a> = dyn Fn(&(f64, f64)) -> (i32, i32) + 'a;

/// A pixel rectangle `(x0, y0, x1, y1)`, for keeping step labels off each other and the points.
type Rect = (i32, i32, i32, i32);

fn overlaps(a: Rect, b: Rect) -> bool {
    a.0 < b.2 && b.0 < a.2 && a.1 < b.3 && b.1 < a.3
}

/// Where a label of `size` goes beside the point at `at`: the first spot around it, right,
/// left, above, below, then the diagonals, that stays inside `bounds` and clear of `taken`.
/// `None` when every spot is blocked.
fn place(at: (i32, i32), size: (i32, i32), bounds: Rect, taken: &[Rect]) -> Option<Rect> {
    let (x, y) = at;
    let (w, h) = size;
    let gap = 8;
    [
        (x + gap, y - h / 2),
        (x - gap - w, y - h / 2),
        (x - w / 2, y - gap - h),
        (x - w / 2, y + gap),
        (x + gap, y - gap - h),
        (x + gap, y + gap),
        (x - gap - w, y - gap - h),
        (x - gap - w, y + gap),
    ]
    .into_iter()
    .map(|(x0, y0)| (x0, y0, x0 + w, y0 + h))
    .find(|r| {
        r.0 >= bounds.0
            && r.1 >= bounds.1
            && r.2 <= bounds.2
            && r.3 <= bounds.3
            && !taken.iter().any(|t| overlaps(*r, *t))
    })
}

/// A drawing error as the plot's error message.
fn plotting<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> String {
    format!("drawing the plot: {e}")
}

/// The plots' text style at `size` in `colour`.
fn font(size: f64, colour: RGBColor) -> TextStyle<'static> {
    (FAMILY, size).into_font().color(&colour)
}

/// The methods with a point to plot: the table's in its order, then ids this build does not know.
fn methods_of<'a>(cases: &[&'a Case]) -> Vec<&'a str> {
    let plotted = |c: &Case| c.gpu_ms_median.is_some() && c.uv_err_median.is_some();
    let mut methods: Vec<&str> = Vec::new();
    for m in ShadingMethod::ALL {
        if cases.iter().any(|c| c.method == m.id() && plotted(c)) {
            methods.push(m.id());
        }
    }
    // Cases of methods this build does not know (a results file from another version) still
    // get a line, after the known ones.
    for c in cases {
        if !methods.contains(&c.method.as_str()) && plotted(c) {
            methods.push(&c.method);
        }
    }
    methods
}

/// The title band: the view, the adapter, and how it was measured.
fn draw_header<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    cases: &[&Case],
    machine: &Machine,
) -> Result<(), String> {
    let map = cases.first().map_or("", |c| c.height_map.as_str());
    let elevation = cases.first().map_or(0.0, |c| c.elevation);
    root.draw_text(
        &format!("{map} at {elevation}°: GPU time against error"),
        &font(24.0, TEXT),
        (20, 10),
    )
    .map_err(plotting)?;
    // The adapter's name is long (it carries the driver): a line of its own.
    for (line, y) in [
        (machine.adapter.clone(), 40),
        (
            format!(
                "{} path, {}×{} probe, median of {} frames after {} warm-up, {}",
                machine.path_label(),
                machine.width,
                machine.height,
                machine.frames,
                machine.warmup,
                machine.date
            ),
            60,
        ),
    ] {
        root.draw_text(&line, &font(16.0, DIM_TEXT), (20, y))
            .map_err(plotting)?;
    }
    Ok(())
}

/// The step counts beside each line's points, placed clear of `taken` (the points and the
/// front's rings) within `bounds`: the line ends' labels first (they must show), the middle
/// ones only where they fit. `coord` maps a point to its pixel.
fn draw_step_labels<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    lines: &[Line],
    bounds: Rect,
    mut taken: Vec<Rect>,
    coord: &PixelOf,
) -> Result<(), String> {
    let label_font = font(15.0, TEXT);
    for ends in [true, false] {
        for (method, points) in lines {
            let last = points.len().saturating_sub(1);
            for (i, (steps, p)) in points.iter().enumerate() {
                let Some(steps) = steps else { continue };
                if (i == 0 || i == last) != ends {
                    continue;
                }
                let text = steps.to_string();
                let (w, h) = root
                    .estimate_text_size(&text, &label_font)
                    .map_err(plotting)?;
                let at = coord(p);
                let size = (w as i32 + 2, h as i32 + 2);
                let spot = place(at, size, bounds, &taken).or_else(|| {
                    ends.then_some((
                        at.0 + 8,
                        at.1 - size.1 / 2,
                        at.0 + 8 + size.0,
                        at.1 + size.1 / 2,
                    ))
                });
                let Some(spot) = spot else { continue };
                taken.push(spot);
                // On a patch of background, so that no line runs through the digits.
                root.draw(&Rectangle::new(
                    [(spot.0, spot.1), (spot.2, spot.3)],
                    BACKGROUND.filled(),
                ))
                .map_err(plotting)?;
                root.draw_text(
                    &text,
                    &font(15.0, light(colour(method))),
                    (spot.0 + 1, spot.1 + 1),
                )
                .map_err(plotting)?;
            }
        }
    }
    Ok(())
}

/// The legend: one swatch per method, the front's ring, and what the numbers are.
fn draw_legend<DB: DrawingBackend>(
    legend_area: &DrawingArea<DB, Shift>,
    methods: &[&str],
) -> Result<(), String> {
    let mut y = 24;
    legend_area
        .draw_text("method", &font(18.0, TEXT), (12, y))
        .map_err(plotting)?;
    y += 30;
    for &method in methods {
        let style = colour(method);
        legend_area
            .draw(&PathElement::new(
                vec![(12, y + 9), (40, y + 9)],
                style.stroke_width(2),
            ))
            .map_err(plotting)?;
        legend_area
            .draw(&Circle::new((26, y + 9), 5, style.filled()))
            .map_err(plotting)?;
        legend_area
            .draw_text(method, &font(17.0, TEXT), (50, y))
            .map_err(plotting)?;
        y += 26;
    }
    legend_area
        .draw(&Circle::new((26, y + 9), 9, WHITE.stroke_width(2)))
        .map_err(plotting)?;
    legend_area
        .draw_text("Pareto front", &font(17.0, TEXT), (50, y))
        .map_err(plotting)?;
    y += 40;
    for line in [
        "numbers beside points:",
        "step counts (layers",
        "or cone steps)",
    ] {
        legend_area
            .draw_text(line, &font(15.0, DIM_TEXT), (12, y))
            .map_err(plotting)?;
        y += 20;
    }
    Ok(())
}

/// The plot of one view's `cases`: title, axes, one line per method, the step counts beside its
/// points, the Pareto front and a legend.
fn draw(cases: &[&Case], machine: &Machine) -> Result<image::RgbImage, String> {
    register_font()?;
    let point = |c: &Case| Some((c.gpu_ms_median?, c.uv_err_median?.max(FLOOR)));
    let all: Vec<(f64, f64)> = cases.iter().filter_map(|c| point(c)).collect();
    if all.is_empty() {
        return Err("nothing to plot".to_owned());
    }
    let x_max = all.iter().map(|p| p.0).fold(0.0, f64::max) * 1.1 + 1e-6;
    let y_max = all.iter().map(|p| p.1).fold(FLOOR, f64::max) * 2.0;
    let y_min = FLOOR * 0.5;
    let methods = methods_of(cases);

    // Drawn into memory and encoded with the project's `image` crate: plotters' own file output
    // would pull in a second version of it.
    let (width, height) = SIZE;
    let mut buffer = vec![0u8; (width * height * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buffer, (width, height)).into_drawing_area();
        root.fill(&BACKGROUND).map_err(plotting)?;
        draw_header(&root, cases, machine)?;

        let (_, body) = root.split_vertically(HEADER);
        let (chart_area, legend_area) = body.split_horizontally(width - LEGEND);
        let mut chart = ChartBuilder::on(&chart_area)
            .margin(16)
            .x_label_area_size(52)
            .y_label_area_size(84)
            .build_cartesian_2d(0.0..x_max, (y_min..y_max).log_scale())
            .map_err(plotting)?;
        let decades = ((y_max / y_min).log10().floor() as usize).max(1);
        let x_ticks = |x: &f64| tick(*x);
        // The floor's tick says that smaller errors are drawn there too.
        let y_ticks = |y: &f64| {
            if (*y - FLOOR).abs() < FLOOR * 1e-6 {
                format!("≤{}", tick(*y))
            } else {
                tick(*y)
            }
        };
        chart
            .configure_mesh()
            .x_desc("GPU ms")
            .y_desc("median UV error (texels, log)")
            .x_labels(8)
            .y_labels(decades)
            .x_label_formatter(&x_ticks)
            .y_label_formatter(&y_ticks)
            .label_style(font(17.0, TEXT))
            .axis_desc_style(font(19.0, TEXT))
            .axis_style(RGBColor(120, 120, 120))
            .bold_line_style(RGBColor(55, 55, 60))
            .light_line_style(TRANSPARENT)
            .draw()
            .map_err(plotting)?;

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
                    .map(|p| Circle::new(*p, 9, WHITE.stroke_width(2))),
            )
            .map_err(plotting)?;

        // Each method's points, by steps.
        let mut lines: Vec<Line> = Vec::new();
        for &method in &methods {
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
            lines.push((method, points));
        }

        let (xs, ys) = chart.plotting_area().get_pixel_range();
        let bounds = (xs.start, ys.start, xs.end, ys.end);
        // Labels keep off every point and the front's rings.
        let mut taken: Vec<Rect> = Vec::new();
        for (p, r) in lines
            .iter()
            .flat_map(|(_, points)| points.iter().map(|(_, p)| (*p, 6)))
            .chain(front.iter().map(|p| (*p, 10)))
        {
            let (x, y) = chart.backend_coord(&p);
            taken.push((x - r, y - r, x + r, y + r));
        }
        draw_step_labels(&root, &lines, bounds, taken, &|p| chart.backend_coord(p))?;
        draw_legend(&legend_area, &methods)?;
        root.present().map_err(plotting)?;
    }
    image::RgbImage::from_raw(width, height, buffer)
        .ok_or_else(|| "the plot buffer does not match its size".to_owned())
}

/// A plot that could not be drawn: its file name and why.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
#[error("{file}: {message}")]
pub struct PlotError {
    /// The plot's file name.
    pub file: String,
    /// What went wrong.
    pub message: String,
}

/// Draws one plot per map and elevation; returns each plot's file name and image.
pub fn draw_all(results: &Results) -> Result<Vec<(String, image::RgbImage)>, PlotError> {
    let mut views: Vec<(String, f32)> = Vec::new();
    for c in &results.cases {
        if !views
            .iter()
            .any(|(h, e)| *h == c.height_map && *e == c.elevation)
        {
            views.push((c.height_map.clone(), c.elevation));
        }
    }
    let mut plots = Vec::new();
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
        let image = draw(&cases, &results.machine).map_err(|message| PlotError {
            file: name.clone(),
            message,
        })?;
        plots.push((name, image));
    }
    Ok(plots)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn machine() -> Machine {
        Machine {
            adapter: "llvmpipe (LLVM 15.0.6, 256 bits)".to_owned(),
            driver: "Mesa".to_owned(),
            backend: "Vulkan".to_owned(),
            width: 192,
            height: 192,
            date: "2026-12-16".to_owned(),
            path: "forward".to_owned(),
            attributes: None,
            compute_scope: None,
            frames: 5,
            warmup: 1,
            scale: 0.04,
        }
    }

    /// A view's cases: methods without steps as single points, marching ones at 8/16/32 steps,
    /// getting slower and more accurate with steps.
    fn cases(map: &str) -> Vec<Case> {
        let mut cases = Vec::new();
        let mut case = |method: &str, steps: Option<u32>, ms: f64, error: f64| {
            cases.push(Case {
                method: method.to_owned(),
                steps,
                elevation: 45.0,
                azimuth: 20.0,
                height_map: map.to_owned(),
                gpu_ms_median: Some(ms),
                gpu_ms_p5: Some(ms * 0.9),
                gpu_ms_p95: Some(ms * 1.1),
                gpu_pass_ms_median: vec![("surface".to_owned(), ms)],
                uv_err_median: Some(error),
                uv_err_p95: Some(error * 3.0),
                uv_err_max: Some(error * 10.0),
                uv_err_pixels: 1000,
                flip_mean: 0.1,
                flip_p95: 0.3,
                psnr: 30.0,
                steps_mean: steps.map(f64::from),
                steps_p95: steps,
                raster_floor_ratio: None,
            });
        };
        case("flat", None, 0.26, 10.0);
        case("normal_mapped", None, 0.23, 10.0);
        case("parallax_offset", None, 1.0, 2.5);
        for (i, method) in ["steep", "occlusion", "relief", "cone"].iter().enumerate() {
            for (j, steps) in [8, 16, 32].into_iter().enumerate() {
                let ms = 5.0 * (1.0 + i as f64 * 0.3) * (1.0 + j as f64 * 0.8);
                let error = if i == 0 { 2.5 } else { 0.2 } / (1.0 + j as f64 * 0.3);
                case(method, Some(steps), ms, error);
            }
        }
        cases
    }

    fn plot(map: &str) -> image::RgbImage {
        let cases = cases(map);
        let cases: Vec<&Case> = cases.iter().collect();
        draw(&cases, &machine()).expect("the plot draws")
    }

    #[test]
    fn the_plot_carries_a_title_that_names_its_view() {
        let (rock, sine) = (plot("rock_height.png"), plot("sine_height.png"));
        let background = image::Rgb([BACKGROUND.0, BACKGROUND.1, BACKGROUND.2]);
        let band = |image: &image::RgbImage| -> Vec<image::Rgb<u8>> {
            (0..HEADER)
                .flat_map(|y| (0..SIZE.0).map(move |x| (x, y)))
                .map(|(x, y)| *image.get_pixel(x, y))
                .collect()
        };
        let title = band(&rock);
        let inked = title.iter().filter(|p| **p != background).count();
        // Glyphs, not a bar: many pixels, and the grey levels of anti-aliased edges.
        assert!(inked > 2000, "{inked} pixels of text in the title band");
        let mut greys: Vec<[u8; 3]> = title.iter().map(|p| p.0).collect();
        greys.sort_unstable();
        greys.dedup();
        assert!(
            greys.len() > 20,
            "{} colours in the title band",
            greys.len()
        );
        // The title says which map: another map's plot differs there.
        assert_ne!(title, band(&sine), "the title does not name the map");
    }

    #[test]
    fn the_legend_shows_every_methods_colour_beside_the_chart() {
        let image = plot("rock_height.png");
        for method in [
            "flat",
            "normal_mapped",
            "parallax_offset",
            "steep",
            "occlusion",
            "relief",
            "cone",
        ] {
            let (r, g, b) = PALETTE[ShadingMethod::ALL
                .iter()
                .position(|m| m.id() == method)
                .expect("a known method")];
            let swatches = (SIZE.0 - LEGEND..SIZE.0)
                .flat_map(|x| (HEADER..SIZE.1).map(move |y| (x, y)))
                .filter(|&(x, y)| image.get_pixel(x, y).0 == [r, g, b])
                .count();
            assert!(
                swatches > 20,
                "{method}'s colour is missing from the legend ({swatches} pixels)"
            );
        }
    }

    #[test]
    fn ticks_drop_trailing_zeros_and_labels_avoid_what_is_taken() {
        assert_eq!(
            [0.001, 0.1, 1.0, 2.5, 10.0, 100.0].map(tick),
            ["0.001", "0.1", "1", "2.5", "10", "100"]
        );
        let bounds = (0, 0, 200, 200);
        // Free: right of the point.
        assert_eq!(
            place((100, 100), (20, 10), bounds, &[]),
            Some((108, 95, 128, 105))
        );
        // Right taken: left of it.
        let right = (105, 90, 140, 110);
        assert_eq!(
            place((100, 100), (20, 10), bounds, &[right]),
            Some((72, 95, 92, 105))
        );
        // At the right edge the right spot is out of bounds.
        assert_eq!(
            place((195, 100), (20, 10), bounds, &[]),
            Some((167, 95, 187, 105))
        );
        assert_eq!(place((100, 100), (20, 10), bounds, &[bounds]), None);
    }

    #[test]
    fn the_pareto_front_keeps_only_points_nothing_beats() {
        let front = pareto(&[(1.0, 5.0), (2.0, 1.0), (3.0, 2.0), (0.5, 9.0), (4.0, 0.5)]);
        assert_eq!(front, vec![(0.5, 9.0), (1.0, 5.0), (2.0, 1.0), (4.0, 0.5)]);
    }
}

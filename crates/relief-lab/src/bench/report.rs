//! The sweep's texts: `results.csv`, `results.json` and `report.md`.

use std::fmt::Write as _;

use super::{Case, Results, THRESHOLDS};

/// `value` with `digits` decimals, or `—` when absent.
pub fn fmt(value: Option<f64>, digits: usize) -> String {
    value.map_or_else(|| "—".to_owned(), |v| format!("{v:.digits$}"))
}

/// Today's date (UTC) as `YYYY-MM-DD`, from the system clock.
pub fn today() -> String {
    let seconds = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let (y, m, d) = civil_from_days((seconds / 86_400) as i64);
    format!("{y:04}-{m:02}-{d:02}")
}

/// The proleptic Gregorian date of `days` since 1970-01-01 (Howard Hinnant's `civil_from_days`).
pub fn civil_from_days(days: i64) -> (i64, u32, u32) {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let month = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let year = yoe + era * 400 + i64::from(month <= 2);
    (year, month, day)
}

/// The CSV columns, in order.
pub const CSV_HEADER: &str = "method,steps,elevation,azimuth,height_map,gpu_ms_median,gpu_ms_p5,gpu_ms_p95,\
uv_err_median,uv_err_p95,uv_err_max,uv_err_pixels,flip_mean,flip_p95,psnr,steps_mean,steps_p95,gpu_passes,raster_floor_ratio";

/// Each pass's median as `pass=ms` joined by `;` (`visibility=1.2;shade=0.4;copy=0.05`).
pub fn pass_list(passes: &[(String, f64)]) -> String {
    passes
        .iter()
        .map(|(pass, ms)| format!("{pass}={ms:.3}"))
        .collect::<Vec<_>>()
        .join(";")
}

/// The CSV text: a header and one row per case; absent values are empty fields.
pub fn csv(results: &Results) -> String {
    let o = |v: Option<f64>| v.map_or_else(String::new, |v| v.to_string());
    let mut text = format!("{CSV_HEADER}\n");
    for c in &results.cases {
        // Method ids and file names are quoted: a file name may hold a comma.
        let _ = writeln!(
            text,
            "{},{},{},{},\"{}\",{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            c.method,
            c.steps.map_or_else(String::new, |n| n.to_string()),
            c.elevation,
            c.azimuth,
            c.height_map.replace('"', "\"\""),
            o(c.gpu_ms_median),
            o(c.gpu_ms_p5),
            o(c.gpu_ms_p95),
            o(c.uv_err_median),
            o(c.uv_err_p95),
            o(c.uv_err_max),
            c.uv_err_pixels,
            c.flip_mean,
            c.flip_p95,
            c.psnr,
            o(c.steps_mean),
            c.steps_p95.map_or_else(String::new, |n| n.to_string()),
            pass_list(&c.gpu_pass_ms_median),
            o(c.raster_floor_ratio),
        );
    }
    text
}

/// A case's setting as the report names it: "`relief` at 8 steps" or "`normal_mapped`".
pub fn setting(case: &Case) -> String {
    match case.steps {
        Some(n) => format!("`{}` at {n} steps", case.method),
        None => format!("`{}`", case.method),
    }
}

/// The cheapest case (lowest median GPU ms) of `cases` with median UV error under `threshold`,
/// the reference excluded (it is the truth, not a choice).
pub fn cheapest<'a>(cases: &[&'a Case], threshold: f64) -> Option<&'a Case> {
    cases
        .iter()
        .copied()
        .filter(|c| c.method != "reference")
        .filter(|c| c.uv_err_median.is_some_and(|e| e < threshold))
        .filter(|c| c.gpu_ms_median.is_some())
        .min_by(|a, b| {
            a.gpu_ms_median
                .partial_cmp(&b.gpu_ms_median)
                .unwrap_or(std::cmp::Ordering::Equal)
        })
}

/// The report's sentence for one view and threshold.
pub fn threshold_sentence(cases: &[&Case], threshold: f64) -> String {
    let baseline = cases
        .iter()
        .find(|c| c.method == "normal_mapped")
        .and_then(|c| c.gpu_ms_median);
    match cheapest(cases, threshold) {
        Some(case) => {
            let ms = case.gpu_ms_median.unwrap_or(f64::NAN);
            let relative = match baseline {
                Some(base) if base > 0.0 => format!(
                    "{:.2}× the cost of normal mapping ({base:.3} ms)",
                    ms / base
                ),
                _ => "normal mapping has no timing to compare with".to_owned(),
            };
            format!(
                "Under {threshold} texel: the cheapest setting is {} at {ms:.3} ms (median error {:.3} texels), {relative}.",
                setting(case),
                case.uv_err_median.unwrap_or(f64::NAN),
            )
        }
        None => format!("Under {threshold} texel: none reaches it."),
    }
}

/// The Markdown report.
pub fn markdown(results: &Results, plots: &[String]) -> String {
    let m = &results.machine;
    let mut text = String::from("# relief bench\n\n");
    let _ = writeln!(
        text,
        "Measured on {}, {}×{} pixels, {} timed frames after {} warm-up, \
         {} shading path, s = {} (b = −s), on {}. GPU time is all passes of the frame; errors \
         are against the true-displacement reference at the same view (azimuth {}°), UV errors \
         in texels over interior pixels ({} pixels in from the silhouette).\n",
        // The adapter description already names the backend and driver.
        m.adapter,
        m.width,
        m.height,
        m.frames,
        m.warmup,
        m.path_label(),
        m.scale,
        m.date,
        super::AZIMUTH,
        super::MARGIN,
    );
    let mut views: Vec<(String, f32)> = Vec::new();
    for c in &results.cases {
        if !views
            .iter()
            .any(|(h, e)| *h == c.height_map && *e == c.elevation)
        {
            views.push((c.height_map.clone(), c.elevation));
        }
    }
    text.push_str("## The cheapest setting per error threshold\n\n");
    for (map, elevation) in &views {
        let cases: Vec<&Case> = results
            .cases
            .iter()
            .filter(|c| c.height_map == *map && c.elevation == *elevation)
            .collect();
        let _ = writeln!(text, "### {map} at {elevation}°\n");
        for threshold in THRESHOLDS {
            let _ = writeln!(text, "- {}", threshold_sentence(&cases, threshold));
        }
        text.push('\n');
    }
    text.push_str("## The reference's convergence\n\n");
    for c in &results.reference_convergence {
        let _ = writeln!(
            text,
            "- {} at {}°: {} grid steps against {} differ by a median {} and p95 {} texels.",
            c.height_map,
            c.elevation,
            c.grid_steps,
            c.fine_grid_steps,
            fmt(c.uv_err.map(|s| s.median), 3),
            fmt(c.uv_err.map(|s| s.p95), 3),
        );
    }
    text.push_str("\n## Plots\n\n");
    if plots.is_empty() {
        text.push_str("No plot was drawn.\n");
    } else {
        text.push_str(
            "GPU ms (x, linear) against median UV error (y, log; values below 0.001 texel are drawn \
             at 0.001), one line per method across its steps; methods without steps are single \
             dots; the Pareto front is the white line; the reference (the truth) is left out. \
             Grey lines mark each decade of error from 0.001 texel up. Each plot's legend names \
             its methods; the numbers beside the points are their step counts.\n\n",
        );
        for plot in plots {
            let _ = writeln!(text, "![{plot}]({plot})");
        }
    }
    text.push_str("\n## Every case\n\n");
    text.push_str(
        "| map | elevation | method | steps | GPU ms median (p5–p95) | UV err median / p95 / max | FLIP mean / p95 | PSNR dB | loop steps mean / p95 |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    for c in &results.cases {
        let _ = writeln!(
            text,
            "| {} | {}° | `{}` | {} | {} ({}–{}) | {} / {} / {} | {:.4} / {:.4} | {:.1} | {} / {} |",
            c.height_map,
            c.elevation,
            c.method,
            c.steps.map_or_else(|| "—".to_owned(), |n| n.to_string()),
            fmt(c.gpu_ms_median, 3),
            fmt(c.gpu_ms_p5, 3),
            fmt(c.gpu_ms_p95, 3),
            fmt(c.uv_err_median, 3),
            fmt(c.uv_err_p95, 3),
            fmt(c.uv_err_max, 3),
            c.flip_mean,
            c.flip_p95,
            c.psnr,
            fmt(c.steps_mean, 1),
            c.steps_p95
                .map_or_else(|| "—".to_owned(), |n| n.to_string()),
        );
    }
    text
}

/// The names and texts of `results.csv`, `results.json` and `report.md` (naming `plots`, file
/// names beside them), in that order.
pub fn files(
    results: &Results,
    plots: &[String],
) -> Result<[(&'static str, String); 3], serde_json::Error> {
    Ok([
        ("results.csv", csv(results)),
        ("results.json", serde_json::to_string_pretty(results)?),
        ("report.md", markdown(results, plots)),
    ])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn civil_from_days_matches_known_dates() {
        assert_eq!(civil_from_days(0), (1970, 1, 1));
        assert_eq!(civil_from_days(11_016), (2000, 2, 29));
        assert_eq!(civil_from_days(20_803), (2026, 12, 16));
        assert_eq!(civil_from_days(-1), (1969, 12, 31));
    }
}

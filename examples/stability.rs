//! Runs the stability harness (`relief::lab::stability`) on this machine's adapter and prints
//! the Markdown tables of `docs/stability.md`: the adapter's measured filter, per method the
//! records run, compared and why the others were not; per named hard case, over every height
//! map, method and effect, the records run, non-finite outputs, the most loop iterations, the
//! records compared with the f64 reference and the largest difference, and the UV offset against
//! its bound; then the seeded random records. Exits 1 when any check fails.
//!
//! `cargo run --release --example stability -- [--random 10240] [--seed 7] [--json FILE]
//! [--filter measured|eight-bits]`

use clap::{Parser, ValueEnum};
use relief::lab::stability::cases::{maps, named_cases, random_records};
use relief::lab::stability::check::{
    COLOR_TOLERANCE, LAYER_MARGIN, NotCompared, Stats, UV_TOLERANCE_TEXELS,
};
use relief::lab::stability::filter::{FilterModel, measure};
use relief::lab::stability::reference::F32_NOISE_ULPS;
use relief::lab::stability::run::{Findings, run_all};

#[derive(Clone, Copy, ValueEnum)]
enum Filter {
    /// The adapter's filter as measured at the start of the run.
    Measured,
    /// 8 weight bits rounded to nearest and an exact sum, whatever the adapter does.
    EightBits,
}

#[derive(Parser)]
struct Args {
    /// Random records run on every map with every method.
    #[arg(long, default_value_t = 10_240)]
    random: usize,
    /// Their seed.
    #[arg(long, default_value_t = 7)]
    seed: u64,
    /// The filter model the reference uses.
    #[arg(long, value_enum, default_value_t = Filter::Measured)]
    filter: Filter,
    /// Also write the per-method figures as JSON here.
    #[arg(long)]
    json: Option<std::path::PathBuf>,
}

fn row(label: &str, stats: &Stats) -> String {
    format!(
        "| {label} | {} | {} | {} | {} | {:.4} | {:.3} |",
        stats.records,
        stats.non_finite,
        stats.max_steps,
        stats.compared,
        stats.max_error_texels,
        stats.max_offset_ratio
    )
}

fn print_methods(findings: &Findings) {
    let reasons = NotCompared::ALL
        .iter()
        .map(|r| r.id())
        .collect::<Vec<_>>()
        .join(" | ");
    println!(
        "| method | random records | compared | share | {reasons} | all records | compared | max error (texels) |"
    );
    println!(
        "|---|---|---|---|{}---|---|---|",
        "---|".repeat(NotCompared::ALL.len())
    );
    for m in &findings.methods {
        let skipped = NotCompared::ALL
            .iter()
            .map(|&r| m.random.not_compared(r).to_string())
            .collect::<Vec<_>>()
            .join(" | ");
        println!(
            "| {} | {} | {} | {:.1} % | {skipped} | {} | {} | {:.4} |",
            m.method.id(),
            m.random.records,
            m.random.compared,
            100.0 * m.random.compared_share(),
            m.all.records,
            m.all.compared,
            m.all.max_error_texels,
        );
    }
}

/// Per map, the share of the random records each marching method compared, and why not.
fn print_maps(findings: &Findings) {
    let marching: Vec<_> = findings
        .methods
        .iter()
        .map(|m| m.method)
        .filter(|&m| relief::render::method::spec(m).marches())
        .collect();
    let names: Vec<&str> = marching.iter().map(|m| m.id()).collect();
    println!("| map | {} |", names.join(" | "));
    println!("|---|{}", "---|".repeat(names.len()));
    for (map, rows) in &findings.random_per_map {
        let cells: Vec<String> = rows
            .iter()
            .filter(|row| marching.contains(&row.method))
            .map(|row| {
                let reasons: Vec<String> = NotCompared::ALL
                    .iter()
                    .filter(|&&r| row.all.not_compared(r) > 0)
                    .map(|&r| format!("{} {}", r.id(), row.all.not_compared(r)))
                    .collect();
                format!(
                    "{:.1} %{}",
                    100.0 * row.all.compared_share(),
                    if reasons.is_empty() {
                        String::new()
                    } else {
                        format!(" ({})", reasons.join(", "))
                    }
                )
            })
            .collect();
        println!("| {map} | {} |", cells.join(" | "));
    }
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let gpu = relief::render::GpuContext::headless()?;
    let measured = measure(&gpu)?;
    let filter = match args.filter {
        Filter::Measured => measured,
        Filter::EightBits => FilterModel::EIGHT_BITS_ROUNDED,
    };
    let maps = maps();
    let cases = named_cases();
    let random = random_records(args.seed, args.random);
    let started = std::time::Instant::now();
    let findings = run_all(&gpu, &maps, &cases, &random, filter)?;
    let adapter = gpu.adapter_description();
    println!("adapter: {adapter}\n");
    println!(
        "filter measured on this adapter: weight error {:.6} ({:.1} bits), result error {:.3e}; the reference uses weight error {:.6}, result error {:.3e}\n",
        measured.weight_error,
        -(2.0 * measured.weight_error).log2(),
        measured.result_error,
        filter.weight_error,
        filter.result_error,
    );
    println!(
        "{} named cases and {} random records (seed {}), each on {} height maps ({}) with all {} methods and every effect their rows support, in {:.1} s. Tolerances: hit {UV_TOLERANCE_TEXELS} texel plus the filter's and the halvings' derived bounds, colour {COLOR_TOLERANCE}; not compared: a bracket decision within its noise (filter + {F32_NOISE_ULPS} f32 ulps), a layer count within {LAYER_MARGIN} of a rounding tie, a cone step at a texel edge.\n",
        cases.len(),
        random.len(),
        args.seed,
        maps.len(),
        maps.iter().map(|m| m.name).collect::<Vec<_>>().join(", "),
        relief::material::ShadingMethod::ALL.len(),
        started.elapsed().as_secs_f64()
    );
    print_methods(&findings);
    println!();
    print_maps(&findings);
    println!();
    println!(
        "| case | records | non-finite | max loop iterations | compared | max error (texels) | max offset / bound |"
    );
    println!("|---|---|---|---|---|---|---|");
    let mut group = "";
    for case in &findings.cases {
        if case.group != group {
            group = case.group;
            println!("| **{group}** | | | | | | |");
        }
        let label = if case.conditioned {
            case.name.clone()
        } else {
            format!("{} (fallback; not compared)", case.name)
        };
        println!("{}", row(&label, &case.stats));
    }
    println!("{}", row("**random records**", &findings.random));
    println!("{}", row("**all**", &findings.total));
    println!("\nfailures: {}", findings.failures.len());
    for failure in findings.failures.iter().take(20) {
        println!("- {failure}");
    }
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&findings.to_json(&adapter))?;
        std::fs::write(path, text + "\n")
            .map_err(|e| anyhow::anyhow!("{}: cannot write: {e}", path.display()))?;
    }
    if !findings.failures.is_empty() {
        anyhow::bail!("{} stability checks failed", findings.failures.len());
    }
    Ok(())
}

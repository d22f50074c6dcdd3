//! Runs the stability harness (`relief::lab::stability`) on this machine's adapter and prints
//! the Markdown tables of `docs/stability.md`: per named hard case, over every height map, method
//! and effect, the records run, non-finite outputs, the most loop iterations, the records
//! compared with the f64 reference and the largest difference, and the UV offset against its
//! bound; then the seeded random records.
//!
//! `cargo run --release --example stability -- [--random 10240] [--seed 7]`

use clap::Parser;
use relief::lab::stability::cases::{maps, named_cases, random_records};
use relief::lab::stability::check::{COLOR_TOLERANCE, MARGIN, Stats, UV_TOLERANCE_TEXELS};
use relief::lab::stability::run::run_all;

#[derive(Parser)]
struct Args {
    /// Random records run on every map with every method.
    #[arg(long, default_value_t = 10_240)]
    random: usize,
    /// Their seed.
    #[arg(long, default_value_t = 7)]
    seed: u64,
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

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let gpu = relief::render::GpuContext::headless()?;
    let maps = maps();
    let cases = named_cases();
    let random = random_records(args.seed, args.random);
    let started = std::time::Instant::now();
    let findings = run_all(&gpu, &maps, &cases, &random)?;
    println!("adapter: {}\n", gpu.adapter_description());
    println!(
        "{} named cases and {} random records (seed {}), each on {} height maps ({}) with all {} methods and every effect their rows support, in {:.1} s. Tolerances: hit {UV_TOLERANCE_TEXELS} texel, colour {COLOR_TOLERANCE}, decisions closer than {MARGIN} skipped.\n",
        cases.len(),
        random.len(),
        args.seed,
        maps.len(),
        maps.iter().map(|m| m.name).collect::<Vec<_>>().join(", "),
        relief::material::ShadingMethod::ALL.len(),
        started.elapsed().as_secs_f64()
    );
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
    Ok(())
}

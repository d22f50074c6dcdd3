//! Measures every method against the true-displacement reference with `relief probe`'s machinery:
//! median and p95 UV error (texels) at several elevations on one or more height maps, beside the
//! GPU time of the shading pass. Prints the Markdown tables of `docs/methods.md`.
//!
//! `cargo run --release --example accuracy -- [--size 512] [--elevations 30,45,60,80]
//!  [--heights FILE[:depth],...] [--scale 0.04] [--steps 32]`

use std::path::{Path, PathBuf};

use clap::Parser;
use relief::lab::probe::{
    ProbeMaterial, ProbeView, Prober, StepStats, coverage_mismatch, shadow_agreement, uv_error,
};
use relief::material::{HeightConvention, ShadingMethod};
use relief::render::GpuContext;

#[derive(Parser)]
struct Args {
    /// Probe image side in pixels.
    #[arg(long, default_value_t = 512)]
    size: u32,
    /// Elevations in degrees.
    #[arg(long, value_delimiter = ',', default_value = "30,45,60,80")]
    elevations: Vec<f32>,
    /// Height maps; append `:depth` for depth maps (white = deep). Default: the bundled rock.
    #[arg(long, value_delimiter = ',')]
    heights: Vec<String>,
    /// Relief depth s (b = −s).
    #[arg(long, default_value_t = 0.04)]
    scale: f32,
    /// Maximum layers of the marching methods.
    #[arg(long, default_value_t = 32)]
    steps: u32,
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let heights = if args.heights.is_empty() {
        let assets = relief::app::scenes::DemoAssets::locate()?;
        vec![assets.dir.join("rock_height.png").display().to_string()]
    } else {
        args.heights.clone()
    };
    let gpu = GpuContext::headless()?;
    println!("adapter: {}\n", gpu.adapter_description());
    let mut gpu = Some(gpu);
    for spec in &heights {
        let (path, convention) = match spec.strip_suffix(":depth") {
            Some(path) => (PathBuf::from(path), HeightConvention::Depth),
            None => (PathBuf::from(spec), HeightConvention::Height),
        };
        let material = ProbeMaterial::load(&path, None, args.scale, convention)?;
        let texels = material.heights.width.max(material.heights.height);
        let context = match gpu.take() {
            Some(gpu) => gpu,
            None => GpuContext::headless()?,
        };
        let mut prober = Prober::new(context, material)?;
        println!(
            "### {} ({texels}² texels), s = {}, b = −s, {} layers max, {}² probe\n",
            Path::new(&path)
                .file_name()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned()),
            args.scale,
            args.steps,
            args.size
        );
        let mut header = String::from("| method |");
        let mut rule = String::from("|---|");
        for e in &args.elevations {
            header.push_str(&format!(" {e}° median / p95 |"));
            rule.push_str("---|");
        }
        header.push_str(" steps at 45° mean / p95 | GPU ms at 45° |");
        rule.push_str("---|---|");
        println!("{header}\n{rule}");
        let view = |method, elevation| {
            let mut v = ProbeView::new(method, args.scale, elevation);
            v.params = v.params.with_steps(args.steps);
            v.size = (args.size, args.size);
            v.azimuth = 20.0;
            v
        };
        let references: Vec<_> = args
            .elevations
            .iter()
            .map(|&e| prober.probe(&view(ShadingMethod::Reference, e)))
            .collect::<Result<_, _>>()?;
        for &method in ShadingMethod::ALL {
            let mut row = format!("| `{}` |", method.id());
            for (e, reference) in args.elevations.iter().zip(&references) {
                let probe = prober.probe(&view(method, *e))?;
                match uv_error(&probe, reference, texels, 2) {
                    Some(stats) => {
                        row.push_str(&format!(" {:.2} / {:.2} |", stats.median, stats.p95))
                    }
                    None => row.push_str(" — |"),
                }
            }
            let steps = StepStats::of(&prober.steps(&view(method, 45.0))?);
            row.push_str(&steps.map_or(" — |".to_owned(), |s| {
                format!(" {:.1} / {} |", s.mean, s.p95)
            }));
            row.push_str(&median_ms(&mut prober, &view(method, 45.0)));
            println!("{row}");
        }
        println!("\nEffects at 45° (light at 45° elevation, 110° azimuth for shadows):\n");
        println!("| method + effect | against the reference | GPU ms | without the effect |");
        println!("|---|---|---|---|");
        let lit = |method| {
            let mut v = view(method, 45.0);
            v.light = Some((45.0, 110.0));
            v
        };
        let shadowed = |method| {
            let mut v = lit(method);
            v.effects.self_shadow = true;
            v
        };
        let truth = prober.probe(&shadowed(ShadingMethod::Reference))?;
        println!(
            "| `reference` + self_shadow (shadow map) | — | {} | {} |",
            median_ms(&mut prober, &shadowed(ShadingMethod::Reference)).trim_matches(['|', ' ']),
            median_ms(&mut prober, &lit(ShadingMethod::Reference)).trim_matches(['|', ' ']),
        );
        for method in [
            ShadingMethod::Occlusion,
            ShadingMethod::Relief,
            ShadingMethod::Cone,
            ShadingMethod::ConeRelief,
        ] {
            let probe = prober.probe(&shadowed(method))?;
            let agreement = shadow_agreement(&probe, &truth).map_or("—".to_owned(), |a| {
                format!(
                    "shadow masks agree on {:.1} % (no shadow at all: {:.1} %); IoU of the shadowed pixels {:.3}",
                    a.agreement * 100.0,
                    a.baseline * 100.0,
                    a.iou
                )
            });
            println!(
                "| `{}` + self_shadow | {agreement} | {} | {} |",
                method.id(),
                median_ms(&mut prober, &shadowed(method)).trim_matches(['|', ' ']),
                median_ms(&mut prober, &lit(method)).trim_matches(['|', ' ']),
            );
        }
        let reference = prober.probe(&view(ShadingMethod::Reference, 45.0))?;
        for method in [ShadingMethod::Relief, ShadingMethod::ConeRelief] {
            let plain = view(method, 45.0);
            let mut cut = plain;
            cut.effects.silhouette = true;
            let before = coverage_mismatch(&prober.probe(&plain)?, &reference);
            let after = coverage_mismatch(&prober.probe(&cut)?, &reference);
            println!(
                "| `{}` + silhouette | coverage differs on {:.2} % of pixels ({:.2} % without) | {} | {} |",
                method.id(),
                after * 100.0,
                before * 100.0,
                median_ms(&mut prober, &cut).trim_matches(['|', ' ']),
                median_ms(&mut prober, &plain).trim_matches(['|', ' ']),
            );
        }
        let mut fine = view(ShadingMethod::Reference, 45.0);
        fine.params.grid_density = 2.0;
        let fine = prober.probe(&fine)?;
        let coarse = prober.probe(&view(ShadingMethod::Reference, 45.0))?;
        if let Some(stats) = uv_error(&coarse, &fine, texels, 2) {
            println!(
                "\nReference convergence at 45° ({} vs {} grid steps): median {:.3}, p95 {:.3} texels.\n",
                coarse.setup.grid_steps, fine.setup.grid_steps, stats.median, stats.p95
            );
        }
    }
    Ok(())
}

/// The median shading-pass time of five probes of `view`, as a table cell.
fn median_ms(prober: &mut Prober, view: &ProbeView) -> String {
    let mut times: Vec<f64> = (0..5)
        .filter_map(|_| prober.probe(view).ok()?.setup.gpu_ms)
        .collect();
    times.sort_by(f64::total_cmp);
    times
        .get(times.len() / 2)
        .map_or(" — |".to_owned(), |ms| format!(" {ms:.1} |"))
}

//! The truth checked independently: the true-displacement reference (a displaced grid drawn by
//! the GPU) and the exact tracer against the f64 CPU ray cast of the bilinear surface
//! (`relief::lab::probe::raycast`), per height map, elevation and (for the reference) grid
//! density. Prints the Markdown tables of `docs/methods.md` ("The reference against the ray
//! cast", "The exact tracer against the ray cast").
//!
//! The two describe different surfaces on purpose: the ray cast intersects `z = s·h(u, v) + b`
//! with `h` bilinear between texel centres, the surface every parallax method samples; the
//! reference draws that surface as triangles between grid vertices. Where heights bend inside a
//! texel (a bilinear patch is a saddle, not two planes), the triangles cut the corner, and the
//! disagreement is that, in texels of UV.
//!
//! `cargo run --release --example truth -- [--methods reference,exact] [--size 192]
//! [--elevations 30,45,60,80] [--densities 1,2] [--heights FILE[:depth],...]`

use std::path::PathBuf;

use clap::Parser;
use relief::lab::probe::{
    ProbeMaterial, ProbeView, Prober, StepStats, raycast_error, raycast_outliers,
};
use relief::material::{HeightConvention, HeightField, ShadingMethod, procedural};
use relief::render::GpuContext;

#[derive(Parser)]
struct Args {
    /// Methods to check, by id; grid densities apply to the reference only.
    #[arg(long, value_delimiter = ',', default_value = "reference,exact")]
    methods: Vec<String>,
    /// Probe image side in pixels.
    #[arg(long, default_value_t = 192)]
    size: u32,
    /// Elevations in degrees.
    #[arg(long, value_delimiter = ',', default_value = "30,45,60,80")]
    elevations: Vec<f32>,
    /// Grid densities of the reference (vertices per height texel along each side).
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    densities: Vec<f32>,
    /// Further height maps; append `:depth` for depth maps (white = deep).
    #[arg(long, value_delimiter = ',')]
    heights: Vec<String>,
    /// Relief depth s (b = −s).
    #[arg(long, default_value_t = 0.04)]
    scale: f32,
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let mut maps: Vec<(String, HeightField)> = vec![
        (
            "rock 512² (procedural)".into(),
            procedural::rock_height(512, 1),
        ),
        ("pillars 256²".into(), procedural::pillars(256, 16, 3)),
        ("sine 256²".into(), procedural::sine_field(256, 4)),
    ];
    for spec in &args.heights {
        let (path, convention) = match spec.strip_suffix(":depth") {
            Some(path) => (PathBuf::from(path), HeightConvention::Depth),
            None => (PathBuf::from(spec), HeightConvention::Height),
        };
        let material = ProbeMaterial::load(&path, None, args.scale, convention)?;
        let name = path
            .file_name()
            .map_or_else(|| spec.clone(), |n| n.to_string_lossy().into_owned());
        maps.push((name, material.heights));
    }
    let gpu = GpuContext::headless()?;
    println!("adapter: {}\n", gpu.adapter_description());
    let methods = args
        .methods
        .iter()
        .map(|id| {
            ShadingMethod::from_id(id).ok_or_else(|| anyhow::anyhow!("--methods: no method {id:?}"))
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    println!(
        "| method | height map | elevation | grid density | pixels | median (texels) | p95 | max | > 1 texel (shaded off the face) | mean steps |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    let mut gpu = Some(gpu);
    for (name, field) in maps {
        // One adapter per map: the prober owns its context.
        let material = ProbeMaterial::from_field(field, args.scale)?;
        let heights = material.heights.clone();
        let context = match gpu.take() {
            Some(gpu) => gpu,
            None => GpuContext::headless()?,
        };
        let mut prober = Prober::new(context, material)?;
        for &method in &methods {
            let densities = if method == ShadingMethod::Reference {
                args.densities.clone()
            } else {
                vec![1.0]
            };
            for &elevation in &args.elevations {
                for &density in &densities {
                    let mut view = ProbeView::new(method, args.scale, elevation);
                    view.size = (args.size, args.size);
                    view.azimuth = 20.0;
                    view.params.grid_density = density;
                    let image = prober.probe(&view)?;
                    let error = raycast_error(&image, &heights, 2).ok_or_else(|| {
                        anyhow::anyhow!("{method} on {name} at {elevation}°: no pixel hit")
                    })?;
                    let steps = if method == ShadingMethod::Reference {
                        "—".to_owned()
                    } else {
                        let steps = prober.steps(&view)?;
                        StepStats::of(&steps).map_or("—".to_owned(), |s| format!("{:.1}", s.mean))
                    };
                    let density = if method == ShadingMethod::Reference {
                        density.to_string()
                    } else {
                        "—".to_owned()
                    };
                    let (far, outside) = raycast_outliers(&image, &heights, 2, 1.0);
                    println!(
                        "| {method} | {name} | {elevation}° | {density} | {} | {:.4} | {:.4} | {:.3} | {far} ({outside}) | {steps} |",
                        error.count, error.median, error.p95, error.max
                    );
                }
            }
        }
    }
    Ok(())
}

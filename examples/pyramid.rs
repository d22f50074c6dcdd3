//! The exact tracer's height pyramid: its GPU build timed with timestamp queries (median of 21
//! builds after 3 warm-ups) for procedural rock maps of several sizes, and checked against the
//! CPU build at the smallest. Prints one Markdown row per size.
//!
//! `cargo run --release --example pyramid -- [--sizes 256,1024,2048]`

use clap::Parser;
use relief::material::{TextureImage, procedural, pyramid};
use relief::render::pyramid::{PyramidBuilder, read_level};
use relief::render::{GpuContext, PassTimer, TimingReadback, upload_texture};

#[derive(Parser)]
struct Args {
    /// Height map sides in texels.
    #[arg(long, value_delimiter = ',', default_value = "256,1024,2048")]
    sizes: Vec<u32>,
}

const WARMUP: usize = 3;
const RUNS: usize = 21;

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let gpu = GpuContext::headless()?;
    println!("adapter: {}\n", gpu.adapter_description());
    anyhow::ensure!(gpu.timestamps, "this adapter has no timestamp queries");
    let builder = PyramidBuilder::new(&gpu.device);
    println!("| height map | levels | median build (ms) | fastest (ms) |\n|---|---|---|---|");
    for (index, &size) in args.sizes.iter().enumerate() {
        let field = procedural::rock_height(size, 1);
        let image = TextureImage::from_height_field(&field);
        let heights = upload_texture(&image, &gpu.device, &gpu.queue, "heights");
        let mut timer = PassTimer::new(&gpu.device, &gpu.queue, true, 1);
        let mut times = Vec::new();
        let mut levels = 0;
        for run in 0..WARMUP + RUNS {
            timer.begin_frame();
            let mut encoder = gpu
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor::default());
            let writes = timer.compute_pass_writes("pyramid");
            let built = builder.record(&gpu.device, &mut encoder, &heights.texture, ("p", writes));
            timer.resolve(&mut encoder);
            gpu.queue.submit([encoder.finish()]);
            let timings = timer.finish_frame(&gpu.device, TimingReadback::Blocking);
            levels = built.mip_level_count();
            if run >= WARMUP {
                times.extend(timings.iter().map(|t| t.milliseconds));
            }
            if index == 0 && run == 0 {
                // The timed build is the one the renderer binds: check it against the CPU's.
                let expected = pyramid::build_levels(&image.height_field(0).expect("R16Float"));
                for (level, cells) in expected.iter().enumerate() {
                    let read = read_level(&gpu.device, &gpu.queue, &built, level as u32)?;
                    anyhow::ensure!(&read == cells, "level {level} differs from the CPU build");
                }
            }
        }
        times.sort_by(f64::total_cmp);
        anyhow::ensure!(!times.is_empty(), "no timestamps came back");
        println!(
            "| rock {size}² | {levels} | {:.4} | {:.4} |",
            times[times.len() / 2],
            times[0]
        );
    }
    Ok(())
}

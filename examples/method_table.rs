//! Measures the method table `method = "auto"` uses on this adapter (the sweep of
//! `relief::app::device_table::SETTINGS` over three procedural height maps) and writes its
//! `results.json` to FILE: on lavapipe, `assets/method_table.json` is regenerated so.
//!
//! `cargo run --release --example method_table -- FILE`

fn main() -> anyhow::Result<()> {
    let file = std::env::args_os()
        .nth(1)
        .map(std::path::PathBuf::from)
        .ok_or_else(|| anyhow::anyhow!("usage: method_table FILE"))?;
    let gpu = relief::render::GpuContext::headless()?;
    println!("adapter: {}", gpu.adapter_description());
    let started = std::time::Instant::now();
    relief::app::device_table::measure_table(gpu, &file)?;
    println!(
        "{} in {:.1} s",
        file.display(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

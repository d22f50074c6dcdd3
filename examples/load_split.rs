//! How long opening a large OBJ takes, split into the CPU half (`PreparedScene::load`, which the
//! window runs on a worker thread) and the main thread's commit (`App::commit`: upload, entities,
//! pipelines), plus the first frame after it (textures are uploaded on first use). The figures
//! in `docs/benchmarks.md` come from here:
//!
//! ```text
//! cargo run --release --example load_split -- [QUADS] [TEXTURE_SIZE]
//! ```
//!
//! It writes a QUADS² grid OBJ (2·QUADS² triangles; default 708, about 1 M) with an MTL whose
//! `map_Kd` and greyscale `map_Bump` are TEXTURE_SIZE² PNGs (default 2048) into a temporary
//! folder, loads it three times and prints the median of each part and the time per CPU stage.

use std::fmt::Write as _;
use std::time::{Duration, Instant};

use anyhow::Context as _;
use relief::app::load::{LoadProgress, PreparedScene, ProgressSink, Stage};
use relief::app::{App, FileKind, load_keymap};
use relief::render::{GpuContext, OFFSCREEN_FORMAT, OffscreenTarget};

fn write_inputs(dir: &std::path::Path, quads: usize, texels: u32) -> anyhow::Result<()> {
    let row = quads + 1;
    let mut text = String::with_capacity(quads * quads * 80);
    text.push_str("mtllib grid.mtl\nusemtl ground\n");
    for j in 0..row {
        for i in 0..row {
            let (x, z) = (i as f32 / quads as f32, j as f32 / quads as f32);
            let y = 0.05 * (x * 9.0).sin() * (z * 7.0).cos();
            writeln!(text, "v {:.5} {y:.5} {:.5}", x - 0.5, z - 0.5)?;
        }
    }
    for j in 0..row {
        for i in 0..row {
            writeln!(
                text,
                "vt {:.5} {:.5}",
                i as f32 / quads as f32,
                j as f32 / quads as f32
            )?;
        }
    }
    for j in 0..quads {
        for i in 0..quads {
            let a = j * row + i + 1;
            let (b, c, d) = (a + row, a + row + 1, a + 1);
            writeln!(text, "f {a}/{a} {b}/{b} {c}/{c}\nf {a}/{a} {c}/{c} {d}/{d}")?;
        }
    }
    std::fs::write(dir.join("grid.obj"), text)?;
    std::fs::write(
        dir.join("grid.mtl"),
        "newmtl ground\nmap_Kd albedo.png\nmap_Bump bump.png\n",
    )?;
    let albedo = image::RgbImage::from_fn(texels, texels, |x, y| {
        image::Rgb([(x % 256) as u8, (y % 256) as u8, ((x ^ y) % 256) as u8])
    });
    albedo.save(dir.join("albedo.png"))?;
    let bump = image::GrayImage::from_fn(texels, texels, |x, y| {
        let v = ((x as f32 * 0.05).sin() * (y as f32 * 0.03).cos() * 0.5 + 0.5) * 255.0;
        image::Luma([v as u8])
    });
    bump.save(dir.join("bump.png"))?;
    Ok(())
}

fn median(mut values: Vec<Duration>) -> Duration {
    values.sort();
    values[values.len() / 2]
}

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let quads: usize = args.next().map_or(Ok(708), |a| a.parse())?;
    let texels: u32 = args.next().map_or(Ok(2048), |a| a.parse())?;
    let dir = tempfile::tempdir()?;
    write_inputs(dir.path(), quads, texels)?;
    let obj = dir.path().join("grid.obj");
    let bytes = std::fs::metadata(&obj)?.len();
    let gpu = GpuContext::headless()?;
    println!(
        "{} ({:?}); OBJ {:.1} MiB, {} triangles; textures {texels}² (map_Kd, greyscale map_Bump)",
        gpu.adapter_description(),
        gpu.adapter.get_info().backend,
        bytes as f64 / (1 << 20) as f64,
        2 * quads * quads
    );
    let mut app = App::new(gpu, OFFSCREEN_FORMAT, load_keymap(None)?)?;
    let target = OffscreenTarget::new(&app.gpu, 640, 480)?;
    let (mut cpu, mut commit, mut frame) = (Vec::new(), Vec::new(), Vec::new());
    let mut stages: Vec<(String, Vec<Duration>)> = Vec::new();
    for _ in 0..3 {
        // The time from each stage's first report to the next stage's.
        let mut marks: Vec<(String, Instant)> = Vec::new();
        let mut report = |p: &LoadProgress| {
            let name = match p.stage {
                Stage::Decoding => "decoding textures".to_owned(),
                stage => stage.label().to_owned(),
            };
            if marks.last().is_none_or(|(last, _)| *last != name) {
                marks.push((name, Instant::now()));
            }
        };
        let start = Instant::now();
        let prepared = PreparedScene::load(
            &obj,
            FileKind::Obj,
            app.settings.parallax,
            &mut ProgressSink::new(&mut report),
        )
        .context("preparing")?;
        let prepared_at = Instant::now();
        cpu.push(prepared_at - start);
        for (index, (name, at)) in marks.iter().enumerate() {
            let end = marks.get(index + 1).map_or(prepared_at, |m| m.1);
            match stages.iter_mut().find(|(n, _)| n == name) {
                Some((_, times)) => times.push(end - *at),
                None => stages.push((name.clone(), vec![end - *at])),
            }
        }
        let start = Instant::now();
        app.commit(prepared).context("committing")?;
        commit.push(start.elapsed());
        app.update(0.0);
        let start = Instant::now();
        relief::app::headless::render_to_pixels(&mut app, &target)?;
        frame.push(start.elapsed());
    }
    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    println!(
        "CPU half (worker thread): {:.0} ms",
        ms(median(cpu.clone()))
    );
    for (name, times) in stages {
        println!("  {name}: {:.0} ms", ms(median(times)));
    }
    println!(
        "commit (main thread: upload meshes, entities, precompile): {:.0} ms",
        ms(median(commit))
    );
    println!(
        "first frame after it (640x480, uploads the textures it samples): {:.0} ms",
        ms(median(frame))
    );
    Ok(())
}

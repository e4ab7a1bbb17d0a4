//! The paper's sweep (Table I, Figure 4) as `cargo bench`: every dataset × method ×
//! bisection count, skipping off and on, GPU time from timestamps, results written to
//! `benches/results/` named by device.
//!
//! Run by `cargo test` (without `--bench`), it does a seconds-long smoke sweep instead,
//! so the benchmark code is exercised by the test suite without costing minutes.

use std::path::PathBuf;

use anyhow::Result;
use isocast::bench::{self, plot, report, write_atomically, SweepConfig};
use isocast::{Context, ContextOptions, Method};

fn slug(name: &str) -> String {
    let mut out = String::new();
    for c in name.chars() {
        if c.is_ascii_alphanumeric() {
            out.push(c.to_ascii_lowercase());
        } else if !out.ends_with('-') {
            out.push('-');
        }
    }
    out.trim_matches('-').to_string()
}

fn main() -> Result<()> {
    let benchmarking = std::env::args().any(|a| a == "--bench");
    let ctx = Context::new(&ContextOptions::from_env())?;
    let config = if benchmarking {
        SweepConfig::full()
    } else {
        SweepConfig {
            datasets: vec!["bucky".into()],
            methods: vec![Method::Midpoint, Method::Neubauer, Method::Parker],
            bisections: vec![1, 4],
            width: 64,
            height: 64,
            cameras: 2,
            repeats: 1,
            warmup: 0,
            ..SweepConfig::full()
        }
    };
    eprintln!(
        "{} configurations on {}",
        config.total_configs(),
        ctx.info().describe()
    );
    let records = bench::run(&ctx, &config, |done, total, label| {
        eprintln!("[{done}/{total}] {label}")
    })?;
    print!("{}", report::table(&records, false));
    print!("{}", report::parker_vs_neubauer(&records));
    if !benchmarking {
        assert_eq!(records.len(), config.total_configs());
        assert!(records
            .iter()
            .all(|r| r.gpu_ms_median > 0.0 && r.frames == 2));
        println!("bench smoke sweep: {} passed, 0 failed", records.len());
        return Ok(());
    }
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("benches/results");
    std::fs::create_dir_all(&dir)?;
    let stem = slug(&ctx.info().name);
    // Each file is written whole through a temporary file, so an interrupted bench
    // leaves the previous results intact.
    let text = |name: String, content: String| {
        write_atomically(&dir.join(name), |p| {
            std::fs::write(p, &content).map_err(anyhow::Error::from)
        })
    };
    text(
        format!("{stem}.json"),
        serde_json::to_string_pretty(&records)?,
    )?;
    text(format!("{stem}.csv"), report::csv(&records))?;
    text(
        format!("{stem}.md"),
        format!(
            "{}\n```\n{}```\n",
            report::table(&records, true),
            report::parker_vs_neubauer(&records)
        ),
    )?;
    let name = &ctx.info().name;
    write_atomically(&dir.join(format!("{stem}-figure4.png")), |p| {
        plot::figure4(
            &records,
            p,
            &format!("Frames per second vs bisections, 500x500, {name}"),
        )
    })?;
    write_atomically(&dir.join(format!("{stem}-error-vs-time.png")), |p| {
        plot::error_vs_time(&records, p, &format!("Depth error vs GPU time, {name}"))
    })?;
    eprintln!("results in {}", dir.display());
    Ok(())
}

//! The paper's sweep (Table I, Figure 4) as `cargo bench`: every dataset × method ×
//! bisection count, skipping off and on, GPU time from timestamps, results written to
//! `benches/results/` named by device.
//!
//! Run by `cargo test` (without `--bench`), it does a seconds-long smoke sweep instead,
//! so the benchmark code is exercised by the test suite without costing minutes (see
//! `smoke`).

use std::path::PathBuf;

use anyhow::Result;
use isocast::bench::{self, plot, report, write_atomically, SweepConfig};
use isocast::{Context, ContextOptions, Method, VoxelData};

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

/// Runs `config` with progress on stderr and prints the table.
fn sweep(ctx: &Context, config: &SweepConfig) -> Result<Vec<bench::Record>> {
    eprintln!(
        "{} configurations on {}",
        config.total_configs(),
        ctx.info().describe()
    );
    let records = bench::run(ctx, config, |done, total, label| {
        eprintln!("[{done}/{total}] {label}")
    })?;
    print!("{}", report::table(&records, false));
    Ok(records)
}

fn main() -> Result<()> {
    if !std::env::args().any(|a| a == "--bench") {
        return smoke();
    }
    let ctx = Context::new(&ContextOptions::from_env())?;
    let config = SweepConfig::full();
    let records = sweep(&ctx, &config)?;
    print!("{}", report::parker_vs_neubauer(&records));
    print!("{}", report::surfaces_table(&records));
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

/// The smoke sweep `cargo test` runs: the paper's Bucky read from a raw file written here
/// (so it needs no shared datasets), with the validation layer on. It fails on any
/// validation message, on a dataset replaced by a built-in, and on a record without the
/// commit it was measured on.
fn smoke() -> Result<()> {
    let ctx = Context::new(&ContextOptions {
        validation: true,
        ..ContextOptions::from_env()
    })?;
    let validation = ctx.validation().expect("validation was asked for");
    let data_dir = std::env::temp_dir().join(format!("isocast-bench-smoke-{}", std::process::id()));
    std::fs::create_dir_all(&data_dir)?;
    let bucky = isocast::Builtin::Bucky.volume();
    let VoxelData::U8(samples) = &bucky.data else {
        anyhow::bail!("the built-in Bucky is 8-bit");
    };
    let file = data_dir.join("bucky_32x32x32_uint8.raw");
    std::fs::write(&file, samples)?;
    // A dataset whose file is absent is measured as its built-in substitute and says so:
    // the flag the checks below rely on.
    let absent = bench::datasets::load(&bench::datasets::find("teapot")?, &data_dir)?;
    assert_eq!(absent.substitute_for.as_deref(), Some("teapot"));
    let config = SweepConfig {
        datasets: vec!["bucky".into()],
        methods: vec![Method::Midpoint, Method::Neubauer, Method::Parker],
        bisections: vec![1, 4],
        width: 64,
        height: 64,
        cameras: 2,
        repeats: 1,
        warmup: 0,
        data_dir: data_dir.clone(),
        ..SweepConfig::full()
    };
    let records = sweep(&ctx, &config)?;
    let checkout = bench::provenance::current();
    assert_eq!(records.len(), config.total_configs());
    for r in &records {
        let what = format!("{} {:?} N={}", r.dataset, r.method, r.bisections);
        assert!(r.gpu_ms_median > 0.0 && r.frames == 2, "{what}: timings");
        assert_eq!(
            r.substitute_for, None,
            "{what}: measured {} instead",
            r.source
        );
        assert_eq!(r.dataset, "bucky", "{what}");
        assert_eq!(r.source, file.display().to_string(), "{what}");
        assert!(r.wrong_crossing.is_some(), "{what}: no accuracy measured");
        assert_eq!(r.commit, checkout.commit, "{what}: commit");
        assert_eq!(r.dirty, checkout.dirty, "{what}: dirty");
        assert!(
            r.commit == "unknown"
                || (r.commit.len() == 40 && r.commit.chars().all(|c| c.is_ascii_hexdigit())),
            "{what}: commit '{}'",
            r.commit
        );
    }
    let json: serde_json::Value = serde_json::to_value(&records)?;
    for record in json.as_array().expect("an array of records") {
        assert!(record.get("commit").is_some_and(|c| c.is_string()));
        assert!(record.get("dirty").is_some());
    }
    drop(ctx);
    // Leaked objects are reported when the device is destroyed: nothing may keep it alive.
    assert_eq!(
        std::sync::Arc::strong_count(&validation),
        1,
        "the device outlived its context"
    );
    let messages = validation.messages();
    assert!(
        messages.is_empty(),
        "validation reported {} message(s):\n{}",
        messages.len(),
        messages.join("\n")
    );
    std::fs::remove_dir_all(&data_dir).ok();
    println!("bench smoke sweep: {} passed, 0 failed", records.len());
    Ok(())
}

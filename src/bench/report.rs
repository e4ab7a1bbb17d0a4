//! Benchmark output: the paper's Table I shape as text and Markdown, CSV, and the
//! Parker-versus-Neubauer comparison behind the paper's CPU/GPU claim.

use super::datasets;
use super::{ClipMode, Record};
use crate::render::Method;

fn datasets_in(records: &[Record]) -> Vec<String> {
    let mut names: Vec<String> = Vec::new();
    for r in records {
        if !names.contains(&r.dataset) {
            names.push(r.dataset.clone());
        }
    }
    names
}

fn rows_in(records: &[Record]) -> Vec<(Method, u32)> {
    let mut rows: Vec<(Method, u32)> = Vec::new();
    for r in records {
        if !rows.contains(&(r.method, r.bisections)) {
            rows.push((r.method, r.bisections));
        }
    }
    rows
}

fn paper_value(dataset: &str, method: Method, bisections: u32) -> Option<f64> {
    let d = datasets::PAPER_DATASETS
        .iter()
        .find(|d| d.name == dataset)?;
    (method == Method::Neubauer && bisections == 6)
        .then_some(d.paper_neubauer6_ms)
        .flatten()
}

/// Table I: rows method/bisections, columns datasets, GPU ms per frame (median), one
/// table per skipping setting. `markdown` picks the format.
pub fn table(records: &[Record], markdown: bool) -> String {
    // The paper's table: one opaque surface (other surface configurations have their own).
    let records: Vec<Record> = records
        .iter()
        .filter(|r| is_single_surface(r))
        .cloned()
        .collect();
    let records = &records[..];
    let names = datasets_in(records);
    let Some(first) = records.first() else {
        return "no records\n".into();
    };
    let mut out = String::new();
    for skipping in [false, true] {
        let subset: Vec<&Record> = records.iter().filter(|r| r.skipping == skipping).collect();
        if subset.is_empty() {
            continue;
        }
        let title = format!(
            "GPU ms per {}x{} frame (median over {} cameras x repeats), empty-space skipping {}, on {} ({})",
            first.width,
            first.height,
            first.cameras,
            if skipping { "on" } else { "off (the paper's algorithm)" },
            first.device,
            first.driver
        );
        let rows = rows_in(records);
        if markdown {
            out.push_str(&format!("**{title}**\n\n| method | N |"));
            for n in &names {
                out.push_str(&format!(" {n} |"));
            }
            out.push_str("\n|---|---:|");
            out.push_str(&"---:|".repeat(names.len()));
            out.push('\n');
        } else {
            out.push_str(&format!("{title}\n{:<14} {:>4}", "method", "N"));
            for n in &names {
                out.push_str(&format!(" {n:>22}"));
            }
            out.push('\n');
        }
        for (method, bisections) in rows {
            let n_text = if method.uses_bisections() {
                bisections.to_string()
            } else {
                "-".into()
            };
            if markdown {
                out.push_str(&format!("| {} | {n_text} |", method.name()));
            } else {
                out.push_str(&format!("{:<14} {n_text:>4}", method.name()));
            }
            for name in &names {
                let cell = subset
                    .iter()
                    .find(|r| {
                        &r.dataset == name && r.method == method && r.bisections == bisections
                    })
                    .map(|r| {
                        let paper_name = r.substitute_for.as_deref().unwrap_or(&r.dataset);
                        match paper_value(paper_name, method, bisections)
                            .filter(|_| r.substitute_for.is_none())
                        {
                            Some(p) => format!("{:.1} (paper {p:.0})", r.gpu_ms_median),
                            None => format!("{:.1}", r.gpu_ms_median),
                        }
                    })
                    .unwrap_or_else(|| "".into());
                if markdown {
                    out.push_str(&format!(" {cell} |"));
                } else {
                    out.push_str(&format!(" {cell:>22}"));
                }
            }
            out.push('\n');
        }
        out.push('\n');
    }
    for r in records
        .iter()
        .filter(|r| r.substitute_for.is_some())
        .take(1)
    {
        out.push_str(&format!(
            "note: {} was absent; {} was measured instead\n",
            r.substitute_for.as_deref().unwrap_or(""),
            r.source
        ));
    }
    out
}

/// Whether a record is of one opaque surface (the paper's configuration).
fn is_single_surface(r: &Record) -> bool {
    r.surfaces.len() <= 1 && r.surfaces.iter().all(|s| s.opacity >= 1.0) && r.clip == ClipMode::None
}

/// Cuts against none: for each cut record, GPU ms and the ratio to the uncut record of
/// the same dataset, method, bisections, skipping and surfaces. Empty without cuts.
pub fn clip_table(records: &[Record]) -> String {
    if records.iter().all(|r| r.clip == ClipMode::None) {
        return String::new();
    }
    let mut out = String::from("Clipping: GPU ms and the ratio to the uncut frame\n");
    out.push_str(&format!(
        "{:<10} {:<14} {:>4} {:>8} {:>16} {:>10} {:>8}\n",
        "dataset", "method", "N", "skipping", "clip", "GPU ms", "ratio"
    ));
    for r in records.iter().filter(|r| r.clip != ClipMode::None) {
        let uncut = records.iter().find(|o| {
            o.clip == ClipMode::None
                && o.dataset == r.dataset
                && o.method == r.method
                && o.bisections == r.bisections
                && o.skipping == r.skipping
                && o.normals == r.normals
                && o.surfaces.len() == r.surfaces.len()
                && o.surfaces
                    .iter()
                    .zip(&r.surfaces)
                    .all(|(a, b)| a.opacity == b.opacity)
        });
        let ratio = uncut.map_or(f64::NAN, |o| r.gpu_ms_median / o.gpu_ms_median);
        out.push_str(&format!(
            "{:<10} {:<14} {:>4} {:>8} {:>16} {:>10.1} {:>8.2}\n",
            r.dataset,
            r.method.name(),
            r.bisections,
            if r.skipping { "on" } else { "off" },
            r.clip.name(),
            r.gpu_ms_median,
            ratio
        ));
    }
    out
}

/// Several surfaces against one: for each record, its surfaces, GPU ms, and the ratio to
/// the one-surface record of the same dataset, method, bisections and skipping (with the
/// ratio of candidate cells tested when the sweep counted them). Empty when the sweep had
/// only one surface.
pub fn surfaces_table(records: &[Record]) -> String {
    if records
        .iter()
        .filter(|r| r.clip == ClipMode::None)
        .all(is_single_surface)
    {
        return String::new();
    }
    let mut out = String::from(
        "Several surfaces: GPU ms and the ratio to one surface (cells: candidate cells tested, ratio)
",
    );
    out.push_str(&format!(
        "{:<10} {:<14} {:>4} {:>8} {:>8} {:>10} {:>8} {:>8}
",
        "dataset", "method", "N", "surfaces", "opacity", "GPU ms", "ratio", "cells"
    ));
    for r in records.iter().filter(|r| r.clip == ClipMode::None) {
        let single = records.iter().find(|o| {
            is_single_surface(o)
                && o.dataset == r.dataset
                && o.method == r.method
                && o.bisections == r.bisections
                && o.skipping == r.skipping
                && o.normals == r.normals
        });
        let ratio = single.map_or(f64::NAN, |o| r.gpu_ms_median / o.gpu_ms_median);
        let cells = match (single.and_then(|o| o.counters), r.counters) {
            (Some(o), Some(c)) if o.cells_tested > 0 => {
                format!("{:.2}", c.cells_tested as f64 / o.cells_tested as f64)
            }
            _ => "-".into(),
        };
        let opacity = r.surfaces.iter().map(|s| s.opacity).fold(1.0, f32::min);
        out.push_str(&format!(
            "{:<10} {:<14} {:>4} {:>8} {:>8} {:>10.1} {:>8.2} {:>8}\n",
            r.dataset,
            r.method.name(),
            r.bisections,
            r.surfaces.len().max(1),
            opacity,
            r.gpu_ms_median,
            ratio,
            cells
        ));
    }
    out
}

/// For each dataset and bisection count: Neubauer's and Parker's GPU ms and their ratio.
pub fn parker_vs_neubauer(records: &[Record]) -> String {
    let mut out = String::from("Parker / Neubauer GPU time (below 1: Parker is faster)\n");
    out.push_str(&format!(
        "{:<16} {:>8} {:>4} {:>12} {:>12} {:>8}\n",
        "dataset", "skipping", "N", "neubauer ms", "parker ms", "ratio"
    ));
    for r in records
        .iter()
        .filter(|r| r.method == Method::Neubauer && is_single_surface(r))
    {
        if let Some(p) = records.iter().find(|p| {
            is_single_surface(p)
                && p.method == Method::Parker
                && p.dataset == r.dataset
                && p.bisections == r.bisections
                && p.skipping == r.skipping
                && p.normals == r.normals
        }) {
            out.push_str(&format!(
                "{:<16} {:>8} {:>4} {:>12.1} {:>12.1} {:>8.2}\n",
                r.dataset,
                if r.skipping { "on" } else { "off" },
                r.bisections,
                r.gpu_ms_median,
                p.gpu_ms_median,
                p.gpu_ms_median / r.gpu_ms_median
            ));
        }
    }
    out
}

/// The records as CSV: a header line, then one line per record.
pub fn csv(records: &[Record]) -> String {
    let mut out = String::from(
        "dataset,substitute_for,method,bisections,normals,skipping,width,height,cameras,frames,gpu_ms_median,gpu_ms_min,wall_ms_median,mean_depth_error,device,driver,surfaces,min_opacity,clip\n",
    );
    let opt = |v: Option<f64>| v.map(|x| format!("{x:.6e}")).unwrap_or_default();
    for r in records {
        out.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{:.4},{:.4},{:.4},{},\"{}\",\"{}\",{},{},{}\n",
            r.dataset,
            r.substitute_for.as_deref().unwrap_or(""),
            r.method.name(),
            r.bisections,
            r.normals.name(),
            r.skipping,
            r.width,
            r.height,
            r.cameras,
            r.frames,
            r.gpu_ms_median,
            r.gpu_ms_min,
            r.wall_ms_median,
            opt(r.mean_depth_error),
            r.device,
            r.driver,
            r.surfaces.len().max(1),
            r.surfaces.iter().map(|s| s.opacity).fold(1.0, f32::min),
            r.clip.name()
        ));
    }
    out
}

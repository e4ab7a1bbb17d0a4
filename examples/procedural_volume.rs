//! Writes a procedural 8-bit raw volume of any size, for the bricked-volume benchmark
//! (benches/big_volume.sh): a lattice of soft balls whose radius varies across the
//! volume, so every brick holds surface at iso 128 and no two bricks look alike.
//!
//! `cargo run --release --example procedural_volume -- OUT.raw 2048x2048x1024`
//!
//! The value is a function of per-axis terms only (a sum of three squared distances), so
//! each row is a table lookup per sample: 4 GiB is written at the disk's speed. An
//! existing file is never overwritten.

use std::fs::OpenOptions;
use std::io::{BufWriter, Write};

use anyhow::{bail, Context, Result};

/// Lattice period in samples along each axis.
const PERIOD: i64 = 96;

fn parse_dims(text: &str) -> Result<[u32; 3]> {
    let parts: Vec<u32> = text
        .split('x')
        .map(|p| p.parse::<u32>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("dims '{text}' (expected e.g. 2048x2048x1024)"))?;
    match parts[..] {
        [x, y, z] if x >= 2 && y >= 2 && z >= 2 => Ok([x, y, z]),
        _ => bail!("dims '{text}': three sizes of at least 2, e.g. 2048x2048x1024"),
    }
}

/// Squared distance (in samples) from `i` to the nearest lattice centre along one axis.
fn axis_term(i: u32) -> i64 {
    let d = (i64::from(i) % PERIOD) - PERIOD / 2;
    d * d
}

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [out, dims] = &args[..] else {
        bail!("usage: procedural_volume OUT.raw XxYxZ");
    };
    let dims = parse_dims(dims)?;
    let file = OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(out)
        .with_context(|| format!("creating {out} (an existing file is kept)"))?;
    let mut writer = BufWriter::with_capacity(16 << 20, file);
    let [nx, ny, nz] = dims;
    let tx: Vec<i64> = (0..nx).map(axis_term).collect();
    let ty: Vec<i64> = (0..ny).map(axis_term).collect();
    let mut row = vec![0u8; nx as usize];
    for z in 0..nz {
        let tz = axis_term(z);
        for (y, &ty) in ty.iter().enumerate() {
            // The balls' radius grows with y and z: 0.25 to 0.45 of the period.
            let grow = (y as f64 / f64::from(ny) + f64::from(z) / f64::from(nz)) * 0.5;
            let radius = PERIOD as f64 * (0.25 + 0.2 * grow);
            // 255 at a centre, 127 at the radius: 128 per radius² of squared distance.
            let scale = 128.0 / (radius * radius);
            let base = ty + tz;
            for (v, &t) in row.iter_mut().zip(&tx) {
                *v = (255.0 - (base + t) as f64 * scale).clamp(0.0, 255.0) as u8;
            }
            writer.write_all(&row)?;
        }
    }
    writer.flush()?;
    eprintln!("wrote {out}: {nx}x{ny}x{nz} u8");
    Ok(())
}

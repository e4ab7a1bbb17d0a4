//! What `isocast info` reports about a volume: value range, a coarse histogram and a
//! suggested iso value (Otsu's threshold, which separates background from object in CT).

use super::Volume;

/// What `summarize` finds about a volume.
#[derive(Clone, Debug)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct VolumeSummary {
    /// Smallest sample, in data units.
    pub min: f64,
    /// Largest sample, in data units.
    pub max: f64,
    /// Counts of samples in equal-width bins over [min, max].
    pub histogram: Vec<u64>,
    /// Otsu's threshold over a 256-bin histogram, in data units.
    pub suggested_iso: f64,
}

/// A volume's value range, a histogram of `bins` bins and Otsu's threshold.
pub fn summarize(volume: &Volume, bins: usize) -> VolumeSummary {
    let (min, max) = volume.value_range();
    let fine = 256;
    let width = (max - min).max(f64::MIN_POSITIVE);
    let mut counts = vec![0u64; fine];
    volume.data.for_each(|v| {
        let b = (((v - min) / width) * fine as f64) as usize;
        counts[b.min(fine - 1)] += 1;
    });
    let total: u64 = counts.iter().sum();
    let weighted: f64 = counts
        .iter()
        .enumerate()
        .map(|(i, &c)| i as f64 * c as f64)
        .sum();
    // Otsu: the split maximising the between-class variance.
    let (mut best, mut best_score) = (fine / 2, -1.0);
    let (mut w0, mut sum0) = (0.0, 0.0);
    for (i, &c) in counts.iter().enumerate().take(fine - 1) {
        w0 += c as f64;
        sum0 += i as f64 * c as f64;
        let w1 = total as f64 - w0;
        if w0 == 0.0 || w1 == 0.0 {
            continue;
        }
        let (m0, m1) = (sum0 / w0, (weighted - sum0) / w1);
        let score = w0 * w1 * (m0 - m1) * (m0 - m1);
        if score > best_score {
            best_score = score;
            best = i;
        }
    }
    let suggested_iso = min + (best as f64 + 1.0) / fine as f64 * width;
    let histogram = (0..bins)
        .map(|b| counts[b * fine / bins..(b + 1) * fine / bins].iter().sum())
        .collect();
    VolumeSummary {
        min,
        max,
        histogram,
        suggested_iso,
    }
}

//! Candidate roots of a cubic on [0, 1] in closed form (Cardano for one real root, the
//! trigonometric form for three), each polished by Newton's method in f64.
//!
//! Deliberately unlike the kernel, which splits the segment at the cubic's extrema and
//! bisects: here nothing is bracketed. A tangent touch is a double root, which rounding
//! turns into two close real roots or a complex pair with a tiny imaginary part; the
//! pair's real part is returned too, so the caller, which checks every candidate on the
//! trilinear function itself, can accept a touch and reject a near miss.

use std::f64::consts::PI;

/// p(u) = `c[0] + c[1] u + c[2] u² + c[3] u³`.
pub fn eval(c: &[f64; 4], u: f64) -> f64 {
    ((c[3] * u + c[2]) * u + c[1]) * u + c[0]
}

fn derivative(c: &[f64; 4], u: f64) -> f64 {
    (3.0 * c[3] * u + 2.0 * c[2]) * u + c[1]
}

/// Sorted candidate roots of `c` in [0, 1]: every real root there, and the real part of a
/// complex pair (or the vertex of a quadratic) whose neighbourhood may touch zero.
pub fn candidates(c: &[f64; 4]) -> Vec<f64> {
    let scale = c.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if scale == 0.0 {
        // p ≡ 0: every point is a root; the caller sees p(0) = 0 first.
        return vec![0.0];
    }
    // Coefficients negligible against the others contribute below rounding on [0, 1].
    let small = |v: f64| v.abs() <= 1e-13 * scale;
    let mut raw = Vec::with_capacity(3);
    if !small(c[3]) {
        cubic_roots(c, &mut raw);
    } else if !small(c[2]) {
        quadratic_roots(c[2], c[1], c[0], &mut raw);
    } else if !small(c[1]) {
        raw.push(-c[0] / c[1]);
    }
    let mut out: Vec<f64> = raw
        .into_iter()
        .filter(|u| u.is_finite() && *u > -1e-6 && *u < 1.0 + 1e-6)
        .map(|u| polish(c, u.clamp(0.0, 1.0)))
        .collect();
    out.sort_by(f64::total_cmp);
    out.dedup();
    out
}

/// Newton on p from `u`, kept in [0, 1]; returns the iterate of smallest |p|.
fn polish(c: &[f64; 4], mut u: f64) -> f64 {
    let (mut best, mut best_value) = (u, eval(c, u).abs());
    for _ in 0..16 {
        let d = derivative(c, u);
        if d == 0.0 {
            break;
        }
        let next = (u - eval(c, u) / d).clamp(0.0, 1.0);
        let value = eval(c, next).abs();
        if value < best_value {
            (best, best_value) = (next, value);
        }
        if next == u || value == 0.0 {
            break;
        }
        u = next;
    }
    best
}

/// a u² + b u + c: real roots, or the vertex when they are complex.
fn quadratic_roots(a: f64, b: f64, c: f64, out: &mut Vec<f64>) {
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        out.push(-b / (2.0 * a));
        return;
    }
    // The root without cancellation first, the other from the product of the roots.
    let q = -0.5 * (b + b.signum() * disc.sqrt());
    if q == 0.0 {
        out.push(0.0);
        return;
    }
    out.push(q / a);
    out.push(c / q);
}

fn cubic_roots(c: &[f64; 4], out: &mut Vec<f64>) {
    let (b, cc, d) = (c[2] / c[3], c[1] / c[3], c[0] / c[3]);
    // u = y − b/3 turns u³ + b u² + cc u + d into y³ + p y + q.
    let shift = b / 3.0;
    let p = cc - b * shift;
    let q = 2.0 * shift * shift * shift - cc * shift + d;
    let half_q = q / 2.0;
    let disc = half_q * half_q + (p / 3.0).powi(3);
    if disc > 0.0 {
        // One real root (Cardano, summed without cancellation) and a complex pair.
        let a = -half_q.signum() * (half_q.abs() + disc.sqrt()).cbrt();
        let bb = if a != 0.0 { -p / (3.0 * a) } else { 0.0 };
        out.push(a + bb - shift);
        out.push(-(a + bb) / 2.0 - shift);
    } else if p == 0.0 {
        out.push(-shift);
    } else {
        // Three real roots: y = 2 √(−p/3) cos(θ/3 − 2πk/3).
        let r = (-p / 3.0).sqrt();
        let cos_theta = (half_q / (p / 3.0) / r).clamp(-1.0, 1.0);
        let theta = cos_theta.acos();
        for k in 0..3 {
            out.push(2.0 * r * (theta / 3.0 - 2.0 * PI * f64::from(k) / 3.0).cos() - shift);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn from_roots(r: [f64; 3], lead: f64) -> [f64; 4] {
        let [a, b, c] = r;
        [
            -a * b * c * lead,
            (a * b + b * c + a * c) * lead,
            -(a + b + c) * lead,
            lead,
        ]
    }

    #[test]
    fn finds_three_real_roots() {
        let c = from_roots([0.1, 0.5, 0.9], 2.0);
        let r = candidates(&c);
        assert_eq!(r.len(), 3, "{r:?}");
        for (got, want) in r.iter().zip([0.1, 0.5, 0.9]) {
            assert!((got - want).abs() < 1e-12, "{r:?}");
        }
    }

    #[test]
    fn returns_a_double_root_as_a_candidate() {
        // (u − 0.3)² (u − 2): touches zero at 0.3.
        let c = from_roots([0.3, 0.3, 2.0], -1.0);
        let r = candidates(&c);
        assert!(r.iter().any(|u| (u - 0.3).abs() < 1e-7), "{r:?}");
        // Lifted by 1e-9 the pair is complex; its real part is still a candidate.
        let mut lifted = c;
        lifted[0] -= 1e-9;
        let r = candidates(&lifted);
        assert!(r.iter().any(|u| (u - 0.3).abs() < 1e-3), "{r:?}");
    }

    #[test]
    fn handles_lower_degrees() {
        assert_eq!(candidates(&[-0.5, 1.0, 0.0, 0.0]), vec![0.5]);
        let r = candidates(&[0.25, -1.0, 1.0, 0.0]);
        assert!(r.iter().all(|u| (u - 0.5).abs() < 1e-7), "{r:?}");
        assert!(candidates(&[-1.0, 0.0, 0.0, 0.0]).is_empty());
    }
}

//! Procedural volumes, deterministic, each with the smooth function it samples (for
//! tests against analytic surfaces and gradients).

use glam::DVec3;

use super::{Volume, VoxelData};
use crate::error::{Error, Result};

/// A procedural volume built into isocast.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Builtin {
    /// Signed distance to a sphere of radius 24 in a 64³ grid (positive inside).
    Sphere,
    /// Marschner & Lobb's test signal (f_M = 6, α = 0.25) on [−1, 1]³, 41³ samples.
    MarschnerLobb,
    /// C60: Gaussians at the 60 truncated-icosahedron vertices, 32³, 8-bit.
    Bucky,
    /// Signed distance to a torus (R = 20, r = 8) in a 64×64×32 grid (positive inside).
    Torus,
}

const SPHERE_N: u32 = 64;
const SPHERE_RADIUS: f64 = 24.0;
const ML_ALPHA: f64 = 0.25;
const ML_FM: f64 = 6.0;
const BUCKY_SIGMA: f64 = 1.5;
const BUCKY_RADIUS: f64 = 11.0;

impl Builtin {
    /// Every built-in volume.
    pub const ALL: [Builtin; 4] = [
        Builtin::Sphere,
        Builtin::MarschnerLobb,
        Builtin::Bucky,
        Builtin::Torus,
    ];

    /// Parses a built-in's name: sphere, marschner-lobb (or ml), bucky (or c60) or torus.
    pub fn parse(name: &str) -> Result<Self> {
        match name.to_ascii_lowercase().as_str() {
            "sphere" => Ok(Self::Sphere),
            "marschner-lobb" | "ml" | "marschner_lobb" => Ok(Self::MarschnerLobb),
            "bucky" | "c60" => Ok(Self::Bucky),
            "torus" => Ok(Self::Torus),
            other => Err(Error::BadVolume(format!("unknown built-in volume '{other}' (expected sphere, marschner-lobb, bucky or torus)"))),
        }
    }

    /// The name the generated volume carries, e.g. `marschner-lobb`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Sphere => "sphere",
            Self::MarschnerLobb => "marschner-lobb",
            Self::Bucky => "bucky-builtin",
            Self::Torus => "torus",
        }
    }

    /// An iso value that shows the object (data units).
    pub fn default_iso(self) -> f32 {
        match self {
            Self::Sphere | Self::Torus => 0.0,
            Self::MarschnerLobb => 0.5,
            Self::Bucky => 140.0,
        }
    }

    /// Samples along x, y and z.
    pub fn dims(self) -> [u32; 3] {
        match self {
            Self::Sphere => [SPHERE_N; 3],
            Self::MarschnerLobb => [41; 3],
            Self::Bucky => [32; 3],
            Self::Torus => [64, 64, 32],
        }
    }

    /// The smooth function at a world position (spacing 1), in data units.
    pub fn field(self, p: DVec3) -> f64 {
        let dims = self.dims();
        let center = DVec3::new(
            f64::from(dims[0] - 1),
            f64::from(dims[1] - 1),
            f64::from(dims[2] - 1),
        ) * 0.5;
        match self {
            Self::Sphere => SPHERE_RADIUS - (p - center).length(),
            Self::MarschnerLobb => {
                let q = (p / f64::from(dims[0] - 1)) * 2.0 - DVec3::ONE;
                marschner_lobb(q)
            }
            Self::Bucky => {
                let sum: f64 = c60_atoms()
                    .iter()
                    .map(|a| {
                        let d2 = (p - (center + *a * BUCKY_RADIUS)).length_squared();
                        (-d2 / (2.0 * BUCKY_SIGMA * BUCKY_SIGMA)).exp()
                    })
                    .sum();
                (sum * 255.0).min(255.0)
            }
            Self::Torus => {
                let q = p - center;
                let ring = (q.x * q.x + q.y * q.y).sqrt() - 20.0;
                8.0 - (ring * ring + q.z * q.z).sqrt()
            }
        }
    }

    /// The gradient of [`field`](Self::field) (central difference with a tiny step, in f64).
    pub fn field_gradient(self, p: DVec3) -> DVec3 {
        let h = 1e-5;
        let d = |e: DVec3| (self.field(p + e * h) - self.field(p - e * h)) / (2.0 * h);
        DVec3::new(d(DVec3::X), d(DVec3::Y), d(DVec3::Z))
    }

    /// Samples the function on the grid with spacing 1: 8-bit for Bucky, f32 otherwise.
    pub fn volume(self) -> Volume {
        let dims = self.dims();
        let count = dims.iter().map(|&d| d as usize).product::<usize>();
        let position = |index: usize| {
            let i = index % dims[0] as usize;
            let j = (index / dims[0] as usize) % dims[1] as usize;
            let k = index / (dims[0] as usize * dims[1] as usize);
            DVec3::new(i as f64, j as f64, k as f64)
        };
        let data = match self {
            Self::Bucky => VoxelData::U8(
                (0..count)
                    .map(|n| self.field(position(n)).round().clamp(0.0, 255.0) as u8)
                    .collect(),
            ),
            _ => VoxelData::F32((0..count).map(|n| self.field(position(n)) as f32).collect()),
        };
        Volume::new(self.name(), dims, [1.0; 3], data).expect("built-in volumes are well formed")
    }
}

/// ρ(x, y, z) of Marschner & Lobb 1994 on [−1, 1]³, values in [0, 1].
pub fn marschner_lobb(q: DVec3) -> f64 {
    use std::f64::consts::PI;
    let r = (q.x * q.x + q.y * q.y).sqrt();
    let rho_r = (2.0 * PI * ML_FM * (PI * r / 2.0).cos()).cos();
    (1.0 - (PI * q.z / 2.0).sin() + ML_ALPHA * (1.0 + rho_r)) / (2.0 * (1.0 + ML_ALPHA))
}

/// The 60 vertices of a truncated icosahedron, scaled to unit circumradius: the cyclic
/// permutations of (0, ±1, ±3φ), (±1, ±(2+φ), ±2φ) and (±φ, ±2, ±(2φ+1)).
pub fn c60_atoms() -> Vec<DVec3> {
    let phi = (1.0 + 5f64.sqrt()) / 2.0;
    let bases = [
        [0.0, 1.0, 3.0 * phi],
        [1.0, 2.0 + phi, 2.0 * phi],
        [phi, 2.0, 2.0 * phi + 1.0],
    ];
    let mut atoms = Vec::with_capacity(60);
    for base in bases {
        for signs in 0..8u32 {
            let v: [f64; 3] = [0, 1, 2].map(|a| {
                if signs >> a & 1 == 1 {
                    -base[a]
                } else {
                    base[a]
                }
            });
            // Skip sign flips of a zero coordinate (they would duplicate a vertex).
            if (0..3).any(|a| base[a] == 0.0 && signs >> a & 1 == 1) {
                continue;
            }
            for shift in 0..3 {
                atoms.push(DVec3::new(
                    v[shift % 3],
                    v[(shift + 1) % 3],
                    v[(shift + 2) % 3],
                ));
            }
        }
    }
    let radius = atoms[0].length();
    atoms.iter().map(|a| *a / radius).collect()
}

//! What to render: iso value, intersection method, normals, shading and image size.

use crate::error::{invalid, Result};
use crate::render::clip::Clip;
use crate::render::surfaces::{Surface, Surfaces};

/// Ray–isosurface intersection inside a cell.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Method {
    /// The midpoint of the cell segment whose ends bracket the iso value.
    Midpoint,
    /// Neubauer et al.: N steps of repeated linear interpolation on hardware trilinear samples.
    Neubauer,
    /// The same on software trilinear (8 fetches + lerps in float).
    NeubauerSoft,
    /// Parker et al.: the cubic along the ray, roots isolated by its extrema, then N bisections.
    Parker,
}

impl Method {
    /// All four methods, in declaration order.
    pub const ALL: [Method; 4] = [
        Method::Midpoint,
        Method::Neubauer,
        Method::NeubauerSoft,
        Method::Parker,
    ];

    /// Parses a method's [`name`](Self::name): midpoint, neubauer, neubauer-soft or parker.
    pub fn parse(name: &str) -> Result<Self> {
        Self::ALL
            .into_iter()
            .find(|m| m.name() == name)
            .ok_or_else(|| {
                invalid(
                    "method",
                    format!("'{name}' (expected midpoint, neubauer, neubauer-soft or parker)"),
                )
            })
    }

    /// The method's name on the command line and in records (serde), e.g. `neubauer-soft`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Midpoint => "midpoint",
            Self::Neubauer => "neubauer",
            Self::NeubauerSoft => "neubauer-soft",
            Self::Parker => "parker",
        }
    }

    /// Whether the bisection count changes what this method does.
    pub fn uses_bisections(self) -> bool {
        self != Self::Midpoint
    }
}

/// How the normal at a hit is computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Normals {
    /// O(h²) central difference, 6 hardware samples.
    Central2,
    /// O(h⁴) five-point central difference, 12 hardware samples.
    Central4,
    /// The analytic gradient of the cell's trilinear interpolant.
    Gradient,
}

impl Normals {
    /// All three normal schemes, in declaration order.
    pub const ALL: [Normals; 3] = [Normals::Central2, Normals::Central4, Normals::Gradient];

    /// Parses a normal scheme's [`name`](Self::name): central2, central4 or gradient.
    pub fn parse(name: &str) -> Result<Self> {
        Self::ALL
            .into_iter()
            .find(|n| n.name() == name)
            .ok_or_else(|| {
                invalid(
                    "normals",
                    format!("'{name}' (expected central2, central4 or gradient)"),
                )
            })
    }

    /// The scheme's name on the command line and in records (serde), e.g. `central2`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Central2 => "central2",
            Self::Central4 => "central4",
            Self::Gradient => "gradient",
        }
    }
}

/// The per-cell test that decides whether a cell may hold the surface.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum RangeTest {
    /// Min and max of the 8 corners: exact, the interpolant never leaves that range.
    Corners,
    /// The paper's test on the values where the ray enters and leaves the cell; misses a
    /// ray that enters and leaves on the same side of the iso value.
    EntryExit,
}

/// How the volume is sampled between its samples (midpoint, Neubauer, the central
/// differences and the entry/exit range test read filtered samples).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Filter {
    /// The 3D image's sampler (linear filtering: the GPU's own weights and rounding).
    #[default]
    Hardware,
    /// The trilinear interpolant of the cell's 8 fetched corners, in f32 (midpoint and
    /// Neubauer then sample their candidate cell's own interpolant, as neubauer-soft
    /// does, with its corners loaded once). A bricked volume is always filtered this way,
    /// and gives the same bytes as one image with it.
    Software,
}

impl Filter {
    /// The filter's name on the command line and in records: hardware or software.
    pub fn name(self) -> &'static str {
        match self {
            Self::Hardware => "hardware",
            Self::Software => "software",
        }
    }
}

/// Where the light comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Light {
    /// From the eye, along each ray.
    Headlight,
    /// Towards the light, in world space (normalized when used).
    Direction([f32; 3]),
}

/// The most bisections a render accepts: beyond it no method changes its result in f32.
pub const MAX_BISECTIONS: u32 = 1000;

/// What to render: iso value, intersection method, normals, shading and image size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderSettings {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Iso value in data units (0–255 for 8-bit data).
    pub iso: f32,
    /// Ray–isosurface intersection method.
    pub method: Method,
    /// Refinement steps of Neubauer's and Parker's methods.
    pub bisections: u32,
    /// How the normal at a hit is computed.
    pub normals: Normals,
    /// The per-cell test that decides whether a cell may hold the surface.
    pub range_test: RangeTest,
    /// Leap over macrocells whose min/max excludes the iso value.
    pub skipping: bool,
    /// Stop refining once |f − iso| is at most this (data units); 0 runs all N steps.
    pub tolerance: f32,
    /// Finish Parker's bisection with one secant step instead of the midpoint.
    pub secant_finish: bool,
    /// Normal step for the central differences, in voxels.
    pub normal_step: f32,
    /// How samples between texels are filtered (bricked volumes: always in software).
    pub filter: Filter,
    /// Where the light comes from.
    pub light: Light,
    /// Diffuse colour r, g, b in 0..=1.
    pub diffuse: [f32; 3],
    /// Fraction of the diffuse colour shown regardless of the light, in 0..=1.
    pub ambient: f32,
    /// Specular colour r, g, b in 0..=1.
    pub specular: [f32; 3],
    /// Phong shininess exponent.
    pub shininess: f32,
    /// Colour r, g, b, a of pixels whose ray misses, in 0..=1.
    pub background: [f32; 4],
    /// Count cells, samples and hits per frame (slower; for the performance note).
    pub counters: bool,
    /// Workgroup shape of the ray-cast kernel.
    pub workgroup: [u32; 2],
    /// Also write and read back the unit gradient direction at each hit.
    pub output_normals: bool,
    /// Several surfaces, each with its colour and opacity, composited in ray order;
    /// empty: the one opaque surface of `iso` and `diffuse`.
    pub surfaces: Surfaces,
    /// Also write and read back each surface's first crossing per pixel.
    pub output_surface_depths: bool,
    /// Clip planes, crop box and caps (world coordinates); the default cuts nothing.
    pub clip: Clip,
    /// Also write and read back each pixel's colour before the background is blended in,
    /// premultiplied by its opacity, in f32 (`Frame::premultiplied`): what compositing
    /// the parts of a split volume in view order needs (parts.rs), and compositing over a
    /// host's geometry (`HostTarget::premultiplied`). Independent of the other outputs.
    pub output_premultiplied: bool,
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self {
            width: 500,
            height: 500,
            iso: 0.5,
            method: Method::Neubauer,
            bisections: 6,
            normals: Normals::Central2,
            range_test: RangeTest::Corners,
            skipping: true,
            tolerance: 0.0,
            secant_finish: false,
            normal_step: 1.0,
            filter: Filter::Hardware,
            light: Light::Headlight,
            diffuse: [0.85, 0.72, 0.45],
            ambient: 0.15,
            specular: [0.35, 0.35, 0.35],
            shininess: 32.0,
            background: [0.08, 0.09, 0.11, 1.0],
            counters: false,
            workgroup: [8, 8],
            output_normals: false,
            surfaces: Surfaces::default(),
            output_surface_depths: false,
            clip: Clip::none(),
            output_premultiplied: false,
        }
    }
}

impl RenderSettings {
    /// The frame's surfaces: `surfaces`, or the one opaque surface of `iso` and `diffuse`.
    pub fn surface_list(&self) -> Vec<Surface> {
        if self.surfaces.is_empty() {
            vec![Surface::opaque(self.iso, self.diffuse)]
        } else {
            self.surfaces.as_vec()
        }
    }

    /// Whether rays may start inside an object at a cut face without a cap there: the
    /// frame then takes the composite kernel, which carries which objects the ray is in.
    pub fn has_uncapped_cuts(&self) -> bool {
        self.clip.is_active() && !self.clip.caps
    }

    /// Checks that every setting is usable, e.g. a finite iso value and at most
    /// `MAX_BISECTIONS` bisections.
    pub fn validate(&self) -> Result<()> {
        self.surfaces.validate()?;
        self.clip.validate()?;
        if !self.iso.is_finite() {
            return Err(invalid(
                "iso value",
                format!("{} is not a finite number", self.iso),
            ));
        }
        if self.width == 0 || self.height == 0 {
            return Err(invalid(
                "image size",
                format!("{}x{} has a zero side", self.width, self.height),
            ));
        }
        if self.bisections > MAX_BISECTIONS {
            return Err(invalid(
                "bisections",
                format!(
                    "{} is over the maximum of {MAX_BISECTIONS}",
                    self.bisections
                ),
            ));
        }
        if !(self.tolerance >= 0.0 && self.tolerance.is_finite()) {
            return Err(invalid(
                "tolerance",
                format!("{} must be a finite number ≥ 0", self.tolerance),
            ));
        }
        if !(self.normal_step > 0.0 && self.normal_step.is_finite()) {
            return Err(invalid(
                "normal step",
                format!("{} must be positive", self.normal_step),
            ));
        }
        let [wx, wy] = self.workgroup;
        if wx == 0 || wy == 0 || wx * wy > 1024 {
            return Err(invalid(
                "workgroup",
                format!("{wx}x{wy} must be non-empty and at most 1024 invocations"),
            ));
        }
        if let Light::Direction(d) = self.light {
            if !d.iter().all(|v| v.is_finite()) || d.iter().all(|&v| v == 0.0) {
                return Err(invalid(
                    "light direction",
                    format!("{d:?} must be finite and non-zero"),
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse_back() {
        for m in Method::ALL {
            assert_eq!(Method::parse(m.name()).unwrap(), m);
        }
        for n in Normals::ALL {
            assert_eq!(Normals::parse(n.name()).unwrap(), n);
        }
        assert!(Method::parse("secant").is_err());
    }

    /// The command line (clap) and the records (serde) spell every choice as `name()` does.
    #[cfg(all(feature = "cli", feature = "serde"))]
    #[test]
    fn cli_and_serde_names_agree() {
        fn names<T: clap::ValueEnum + serde::Serialize>(values: &[T]) -> Vec<(String, String)> {
            values
                .iter()
                .map(|v| {
                    let cli = v.to_possible_value().unwrap().get_name().to_string();
                    (
                        cli,
                        serde_json::to_value(v)
                            .unwrap()
                            .as_str()
                            .unwrap()
                            .to_string(),
                    )
                })
                .collect()
        }
        for (i, (cli, serde)) in names(&Method::ALL).into_iter().enumerate() {
            assert_eq!(
                (cli.as_str(), serde.as_str()),
                (Method::ALL[i].name(), Method::ALL[i].name())
            );
        }
        for (i, (cli, serde)) in names(&Normals::ALL).into_iter().enumerate() {
            assert_eq!(
                (cli.as_str(), serde.as_str()),
                (Normals::ALL[i].name(), Normals::ALL[i].name())
            );
        }
        for (cli, serde) in names(<RangeTest as clap::ValueEnum>::value_variants()) {
            assert_eq!(cli, serde);
        }
    }
}

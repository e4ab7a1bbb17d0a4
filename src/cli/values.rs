//! The values of flags: `ISO[:R,G,B[:OPACITY]]` surfaces, switches, pixels, clip planes,
//! crop boxes and lists of numbers, each parsed once (`FromStr`) and written back in the
//! form it parses (`Display`).

use std::fmt;
use std::str::FromStr;

use crate::render::{ClipPlane, CropBox, Light};

/// One `--surface ISO[:R,G,B[:OPACITY]]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceArg {
    pub iso: f32,
    pub color: Option<[f32; 3]>,
    pub opacity: f32,
}

impl FromStr for SurfaceArg {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, String> {
        let mut parts = text.split(':');
        let iso_text = parts.next().unwrap_or("");
        let iso: f32 = iso_text
            .trim()
            .parse()
            .ok()
            .filter(|v: &f32| v.is_finite())
            .ok_or_else(|| format!("{iso_text:?} is not an iso value (ISO[:R,G,B[:OPACITY]])"))?;
        let color = parts
            .next()
            .map(parse_unit_colour)
            .transpose()?
            .map(|c| c.0);
        let opacity = match parts.next() {
            Some(o) => o
                .trim()
                .parse::<f32>()
                .ok()
                .filter(|v| *v > 0.0 && *v <= 1.0)
                .ok_or_else(|| format!("opacity {o:?} must be a number in (0, 1]"))?,
            None => 1.0,
        };
        if parts.next().is_some() {
            return Err(format!(
                "{text:?} has too many parts (ISO[:R,G,B[:OPACITY]])"
            ));
        }
        Ok(Self {
            iso,
            color,
            opacity,
        })
    }
}

impl fmt::Display for SurfaceArg {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.iso)?;
        if let Some(c) = self.color {
            write!(f, ":")?;
            write_numbers(f, &c)?;
        }
        write!(f, ":{}", self.opacity)
    }
}

/// An on/off switch (`true`/`1` and `false`/`0` are accepted too).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Switch {
    /// Enabled.
    #[value(alias = "true", alias = "1")]
    On,
    /// Disabled.
    #[value(alias = "false", alias = "0")]
    Off,
}

impl From<bool> for Switch {
    fn from(on: bool) -> Self {
        if on {
            Self::On
        } else {
            Self::Off
        }
    }
}

impl From<Switch> for bool {
    fn from(switch: Switch) -> Self {
        switch == Switch::On
    }
}

/// Finite numbers separated by commas, exactly `N` of them.
fn parse_numbers<const N: usize>(text: &str, what: &str) -> Result<[f32; N], String> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != N {
        return Err(format!("'{text}' is not {what}"));
    }
    let mut out = [0f32; N];
    for (o, p) in out.iter_mut().zip(parts) {
        *o = p
            .parse()
            .map_err(|_| format!("'{p}' in '{text}' is not a number"))?;
        if !o.is_finite() {
            return Err(format!("'{p}' in '{text}' is not finite"));
        }
    }
    Ok(out)
}

/// Writes numbers as `a,b,c`, the form `parse_numbers` reads back.
fn write_numbers(f: &mut fmt::Formatter<'_>, values: &[f32]) -> fmt::Result {
    for (i, v) in values.iter().enumerate() {
        if i > 0 {
            f.write_str(",")?;
        }
        write!(f, "{v}")?;
    }
    Ok(())
}

/// A pixel `x,y`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PixelArg(pub [u32; 2]);

impl FromStr for PixelArg {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, String> {
        let parse = |p: &str| p.trim().parse::<u32>().ok();
        text.split_once(',')
            .and_then(|(x, y)| Some(Self([parse(x)?, parse(y)?])))
            .ok_or_else(|| format!("'{text}' is not a pixel X,Y (two whole numbers)"))
    }
}

/// A clip plane `nx,ny,nz,d`: keeps n·x <= d.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlaneArg(pub ClipPlane);

impl FromStr for PlaneArg {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, String> {
        let [x, y, z, d] = parse_numbers(text, "a plane NX,NY,NZ,D (four numbers)")?;
        if [x, y, z] == [0.0; 3] {
            return Err(format!("plane '{text}' has a zero normal"));
        }
        Ok(Self(ClipPlane::new([x, y, z], d)))
    }
}

/// A crop box `x0,y0,z0,x1,y1,z1` with x0 < x1, y0 < y1, z0 < z1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CropArg(pub CropBox);

impl FromStr for CropArg {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, String> {
        let v: [f32; 6] = parse_numbers(text, "a box X0,Y0,Z0,X1,Y1,Z1 (six numbers)")?;
        let (lo, hi) = ([v[0], v[1], v[2]], [v[3], v[4], v[5]]);
        if (0..3).any(|a| lo[a] >= hi[a]) {
            return Err(format!(
                "crop box '{text}' must have X0 < X1, Y0 < Y1 and Z0 < Z1"
            ));
        }
        Ok(Self(CropBox { lo, hi }))
    }
}

/// Three finite numbers `x,y,z`: a position, direction, spacing or colour.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Triple(pub [f32; 3]);

impl FromStr for Triple {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, String> {
        parse_numbers(text, "three comma-separated numbers").map(Self)
    }
}

impl fmt::Display for Triple {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write_numbers(f, &self.0)
    }
}

pub(super) fn parse_unit_colour(text: &str) -> Result<Triple, String> {
    let c = text.parse::<Triple>()?;
    if c.0.iter().any(|v| !(0.0..=1.0).contains(v)) {
        return Err(format!("colour {:?} must have components in [0, 1]", c.0));
    }
    Ok(c)
}

/// A colour `r,g,b,a` with components in 0..=1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rgba(pub [f32; 4]);

impl FromStr for Rgba {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, String> {
        let rgba = parse_numbers(text, "four numbers r,g,b,a")?;
        if rgba.iter().any(|v| !(0.0..=1.0).contains(v)) {
            return Err(format!("{rgba:?} must have components in [0, 1]"));
        }
        Ok(Self(rgba))
    }
}

impl fmt::Display for Rgba {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write_numbers(f, &self.0)
    }
}

/// Two whole numbers `WxH`: an image size or a workgroup shape.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Pair(pub [u32; 2]);

impl FromStr for Pair {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, String> {
        let parse = |p: &str| p.trim().parse::<u32>().ok();
        text.split_once('x')
            .and_then(|(a, b)| Some(Self([parse(a)?, parse(b)?])))
            .ok_or_else(|| format!("'{text}': expected WxH"))
    }
}

impl fmt::Display for Pair {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}x{}", self.0[0], self.0[1])
    }
}

/// `headlight`, or a direction `x,y,z` towards the light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightArg(pub Light);

impl FromStr for LightArg {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, String> {
        if text == "headlight" {
            return Ok(Self(Light::Headlight));
        }
        Ok(Self(Light::Direction(text.parse::<Triple>()?.0)))
    }
}

impl fmt::Display for LightArg {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0 {
            Light::Headlight => f.write_str("headlight"),
            Light::Direction(d) => Triple(d).fmt(f),
        }
    }
}

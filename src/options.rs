//! How the options a user types are read: `FromStr` for every option type, so that a program
//! (the CLI through clap, or any other) reads `"z"`, `"geometry"` or `"640x360"` the same way.
//! Errors are one line saying what was expected and what was found.
#![forbid(unsafe_code)]

use std::fmt;
use std::str::FromStr;

use crate::anim::UpAxis;

/// An up axis as the CLI spells it: `x`, `y` or `z`, optionally signed (`-z`), any case.
impl FromStr for UpAxis {
    type Err = String;
    fn from_str(s: &str) -> Result<UpAxis, String> {
        let (negative, rest) = match s.as_bytes().first() {
            Some(b'-') => (true, &s[1..]),
            Some(b'+') => (false, &s[1..]),
            _ => (false, s),
        };
        let axis = match rest.to_ascii_lowercase().as_str() {
            "x" => 0,
            "y" => 1,
            "z" => 2,
            _ => {
                return Err(format!(
                    "expected x, y or z, optionally signed (-z), found \"{s}\""
                ))
            }
        };
        Ok(UpAxis { axis, negative })
    }
}

/// A picture size, `WxH` such as `1280x720`, each side 16 to 8192 pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Size {
    /// Pixels across.
    pub width: u32,
    /// Pixels down.
    pub height: u32,
}

impl Size {
    /// The smallest and largest side.
    pub const SIDES: std::ops::RangeInclusive<u32> = 16..=8192;

    /// A size, unchecked (parsing `WxH` checks [`Size::SIDES`]).
    pub fn new(width: u32, height: u32) -> Size {
        Size { width, height }
    }

    /// Width over height.
    pub fn aspect(self) -> f32 {
        self.width as f32 / self.height as f32
    }
}

impl FromStr for Size {
    type Err = String;
    fn from_str(s: &str) -> Result<Size, String> {
        let (w, h) = s
            .split_once(['x', 'X'])
            .ok_or_else(|| format!("expected WxH such as 1280x720, found \"{s}\""))?;
        let (w, h): (u32, u32) = (
            w.parse().map_err(|_| format!("\"{w}\" is not a width"))?,
            h.parse().map_err(|_| format!("\"{h}\" is not a height"))?,
        );
        if !Size::SIDES.contains(&w) || !Size::SIDES.contains(&h) {
            return Err(format!("{w}x{h}: width and height must be 16 to 8192"));
        }
        Ok(Size::new(w, h))
    }
}

impl fmt::Display for Size {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}x{}", self.width, self.height)
    }
}

/// Samples per pixel: 1 (no multisampling) or 4, the count every Vulkan device supports.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Msaa(pub u32);

impl Default for Msaa {
    fn default() -> Self {
        Msaa(4)
    }
}

impl FromStr for Msaa {
    type Err = String;
    fn from_str(s: &str) -> Result<Msaa, String> {
        match s {
            "1" => Ok(Msaa(1)),
            "4" => Ok(Msaa(4)),
            _ => Err(format!("expected 1 or 4, found \"{s}\"")),
        }
    }
}

impl fmt::Display for Msaa {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.0)
    }
}

/// `--shadows on|off`: shadows from the key light, or none.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shadows(pub bool);

impl Default for Shadows {
    /// On: the commands draw shadows where the device can.
    fn default() -> Self {
        Shadows(true)
    }
}

impl FromStr for Shadows {
    type Err = String;
    fn from_str(s: &str) -> Result<Shadows, String> {
        match s.to_ascii_lowercase().as_str() {
            "on" => Ok(Shadows(true)),
            "off" => Ok(Shadows(false)),
            _ => Err(format!("expected on or off, found \"{s}\"")),
        }
    }
}

impl fmt::Display for Shadows {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(if self.0 { "on" } else { "off" })
    }
}

#[cfg(feature = "gpu")]
mod gpu_options {
    use std::str::FromStr;

    use crate::gpu::{ColorMode, NormalMode, Skinning};

    /// `geometry` or `derivatives`.
    impl FromStr for NormalMode {
        type Err = String;
        fn from_str(s: &str) -> Result<NormalMode, String> {
            match s {
                "geometry" => Ok(NormalMode::Geometry),
                "derivatives" => Ok(NormalMode::Derivatives),
                _ => Err(format!("expected geometry or derivatives, found \"{s}\"")),
            }
        }
    }

    /// `clay` or `joints`.
    impl FromStr for ColorMode {
        type Err = String;
        fn from_str(s: &str) -> Result<ColorMode, String> {
            match s {
                "clay" => Ok(ColorMode::Clay),
                "joints" => Ok(ColorMode::Joints),
                _ => Err(format!("expected clay or joints, found \"{s}\"")),
            }
        }
    }

    /// `gpu`, `compute` or `cpu` (the benchmark's static path is not an option a user picks).
    impl FromStr for Skinning {
        type Err = String;
        fn from_str(s: &str) -> Result<Skinning, String> {
            match s {
                "gpu" => Ok(Skinning::Gpu),
                "cpu" => Ok(Skinning::Cpu),
                "compute" => Ok(Skinning::Compute),
                _ => Err(format!("expected gpu, compute or cpu, found \"{s}\"")),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn up_axes_read_signed_and_in_any_case() {
        let z: UpAxis = "Z".parse().expect("z");
        assert_eq!((z.axis, z.negative), (2, false));
        let y: UpAxis = "-y".parse().expect("-y");
        assert_eq!((y.axis, y.negative), (1, true));
        assert!("up".parse::<UpAxis>().is_err());
    }

    #[test]
    fn sizes_are_16_to_8192_a_side() {
        assert_eq!("640x360".parse(), Ok(Size::new(640, 360)));
        assert_eq!("16X8192".parse(), Ok(Size::new(16, 8192)));
        assert!("15x100".parse::<Size>().is_err());
        assert!("100x8193".parse::<Size>().is_err());
        assert!("640".parse::<Size>().is_err());
        assert_eq!(Size::new(64, 48).to_string(), "64x48");
    }

    #[test]
    fn msaa_is_1_or_4() {
        assert_eq!("1".parse(), Ok(Msaa(1)));
        assert_eq!("4".parse(), Ok(Msaa(4)));
        assert!("2".parse::<Msaa>().is_err());
    }
}

/// `--blend rigid|linear|dualquat|auto`: a [`crate::mesh::blend::BlendMode`], or `auto`
/// ([`crate::rig::Rig::default_blend`]: linear when weights were asked for, else rigid).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum BlendChoice {
    /// The rig's own choice ([`crate::rig::Rig::default_blend`]).
    #[default]
    Auto,
    /// This mode.
    Mode(crate::mesh::blend::BlendMode),
}

impl BlendChoice {
    /// The mode for `rig`: the one asked for, or the rig's default.
    pub fn resolve(self, rig: &crate::rig::Rig) -> crate::mesh::blend::BlendMode {
        match self {
            BlendChoice::Auto => rig.default_blend(),
            BlendChoice::Mode(m) => m,
        }
    }
}

impl FromStr for BlendChoice {
    type Err = String;
    fn from_str(s: &str) -> Result<BlendChoice, String> {
        if s == "auto" {
            return Ok(BlendChoice::Auto);
        }
        s.parse()
            .map(BlendChoice::Mode)
            .map_err(|_| format!("expected rigid, linear, dualquat or auto, found \"{s}\""))
    }
}

//! Motion vectors as data and as a picture: [`MotionField`] (what `gpu::motion` reads back:
//! one velocity in pixels per pixel) and [`MotionField::to_image`], the visualisation that
//! `vkskin render --motion-vectors -o DIR/` writes as `DIR/motion_0001.png` beside
//! `DIR/frame_0001.png`. Plain image code: the CPU half, no Vulkan.
//!
//! **The convention.** A velocity is where a surface point is in this picture minus where it
//! was in the picture before, in pixels of the picture, x to the right and y **down** (the
//! image's rows, as Vulkan's framebuffer has them): a figure walking to the right of the
//! picture has x > 0, one rising in the picture has y < 0. Where nothing was drawn (the
//! background) it is 0.
//!
//! **The picture.** Direction is hue, magnitude is brightness: the hue is the angle of
//! (x, −y), so that it reads as on a maths plot with y up — red is moving right, chartreuse
//! (90°) up, cyan (180°) left, violet (270°) down; the brightness is the square root of the
//! speed over [`FULL_BRIGHTNESS_PIXELS`] (8 pixels per picture), full from there on: 2 pixels
//! is half brightness, ½ pixel a quarter. The root lifts the slow motion a figure mostly has
//! (a walk at 640×360 moves a pixel or two per picture) out of the dark. Zero motion is
//! black. Fully saturated, opaque.

use image::{Rgba, RgbaImage};

/// The speed, in pixels per picture, that the visualisation shows at full brightness.
pub const FULL_BRIGHTNESS_PIXELS: f32 = 8.0;

/// The name of motion picture `n` (from 1) of a PNG sequence, beside `frame_name(n)`:
/// `motion_0001.png`.
pub fn motion_name(n: usize) -> String {
    format!("motion_{n:04}.png")
}

/// One velocity per pixel, in pixels (see the module's convention), rows top to bottom.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MotionField {
    /// Pixels per row.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// `width × height` velocities, row by row from the top: `[x, y]`.
    pub velocity: Vec<[f32; 2]>,
}

impl MotionField {
    /// The velocity at pixel (x, y) (x from the left, y from the top), if it is inside.
    pub fn at(&self, x: u32, y: u32) -> Option<[f32; 2]> {
        if x >= self.width || y >= self.height {
            return None;
        }
        self.velocity
            .get(y as usize * self.width as usize + x as usize)
            .copied()
    }

    /// The largest speed (length of a velocity) in the field, 0 for an empty one; NaN and
    /// infinite velocities are skipped.
    pub fn max_speed(&self) -> f32 {
        self.velocity
            .iter()
            .map(|v| v[0].hypot(v[1]))
            .filter(|s| s.is_finite())
            .fold(0.0, f32::max)
    }

    /// The visualisation (module docs): hue the direction, brightness the speed up to
    /// `full` pixels per picture ([`FULL_BRIGHTNESS_PIXELS`] for vkskin's PNGs), black for none
    /// and for a velocity that is not finite.
    pub fn to_image(&self, full: f32) -> RgbaImage {
        let mut image = RgbaImage::new(self.width, self.height);
        for (pixel, v) in image.pixels_mut().zip(&self.velocity) {
            *pixel = velocity_color(*v, full);
        }
        image
    }
}

/// One velocity's colour (see [`MotionField::to_image`]).
pub fn velocity_color([x, y]: [f32; 2], full: f32) -> Rgba<u8> {
    let speed = x.hypot(y);
    if !speed.is_finite() || speed == 0.0 || full.is_nan() || full <= 0.0 {
        return Rgba([0, 0, 0, 255]);
    }
    let value = (speed / full).min(1.0).sqrt();
    // Hue in sixths of a turn, 0..6, of the angle of (x, -y): y down in the picture, up here.
    let turn = (-y).atan2(x).rem_euclid(std::f32::consts::TAU) / std::f32::consts::TAU;
    let h = turn * 6.0;
    // HSV with full saturation: the strongest channel is `value`, the weakest 0, the middle
    // one rises or falls across each sixth.
    let f = h - h.floor();
    let (r, g, b) = match h.floor() as i32 {
        0 => (1.0, f, 0.0),
        1 => (1.0 - f, 1.0, 0.0),
        2 => (0.0, 1.0, f),
        3 => (0.0, 1.0 - f, 1.0),
        4 => (f, 0.0, 1.0),
        _ => (1.0, 0.0, 1.0 - f),
    };
    let byte = |c: f32| (c * value * 255.0).round().clamp(0.0, 255.0) as u8;
    Rgba([byte(r), byte(g), byte(b), 255])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_motion_is_black_and_directions_have_their_hues() {
        assert_eq!(velocity_color([0.0, 0.0], 16.0), Rgba([0, 0, 0, 255]));
        assert_eq!(velocity_color([f32::NAN, 1.0], 16.0), Rgba([0, 0, 0, 255]));
        // Right: red; up in the picture (y < 0): hue 90°, chartreuse; left: cyan; down: violet.
        assert_eq!(velocity_color([16.0, 0.0], 16.0), Rgba([255, 0, 0, 255]));
        assert_eq!(velocity_color([0.0, -16.0], 16.0), Rgba([128, 255, 0, 255]));
        assert_eq!(velocity_color([-16.0, 0.0], 16.0), Rgba([0, 255, 255, 255]));
        assert_eq!(velocity_color([0.0, 16.0], 16.0), Rgba([128, 0, 255, 255]));
        // A quarter of the full speed: half the brightness (the square root); beyond: full.
        assert_eq!(velocity_color([2.0, 0.0], 8.0), Rgba([128, 0, 0, 255]));
        assert_eq!(velocity_color([100.0, 0.0], 8.0), Rgba([255, 0, 0, 255]));
    }

    #[test]
    fn the_field_is_read_row_by_row_from_the_top() {
        let field = MotionField {
            width: 2,
            height: 2,
            velocity: vec![[0.0, 0.0], [1.0, 0.0], [0.0, 3.0], [-4.0, 0.0]],
        };
        assert_eq!(field.at(1, 0), Some([1.0, 0.0]));
        assert_eq!(field.at(0, 1), Some([0.0, 3.0]));
        assert_eq!(field.at(2, 0), None);
        assert_eq!(field.max_speed(), 4.0);
        let image = field.to_image(4.0);
        assert_eq!(image.get_pixel(1, 0), &Rgba([128, 0, 0, 255]));
        assert_eq!(image.get_pixel(0, 0), &Rgba([0, 0, 0, 255]));
        assert_eq!(image.get_pixel(1, 1), &Rgba([0, 255, 255, 255]));
        assert_eq!(motion_name(7), "motion_0007.png");
    }
}

//! What a renderer benchmark measures ([`Options`]: device, picture, frames, rounds, sizes,
//! blend modes; [`VertexCount`], a size as the command line writes it) and what it can fail
//! with ([`Error`]).
//!
//! Read next: `scene.rs`, the figure that is measured.

use super::FULL_SIZES;
use crate::gpu;
use crate::mesh::blend::BlendMode;
use crate::rig::RigError;

/// What to measure.
#[derive(Clone, Debug)]
pub struct Options {
    /// `--device INDEX|NAME`.
    pub device: Option<String>,
    /// The picture's width in pixels.
    pub width: u32,
    /// The picture's height in pixels.
    pub height: u32,
    /// 1 or 4.
    pub msaa: u32,
    /// Measured frames per path and size (split over `rounds`).
    pub frames: usize,
    /// Frames dropped at the start of every round (at least 3: the first interval measured is
    /// then one where both frames were already in flight).
    pub warmup: usize,
    /// Rounds the paths take turns in.
    pub rounds: usize,
    /// Target vertex counts; the mannequin is asked for twice as many triangles.
    pub sizes: Vec<usize>,
    /// The blend modes the GPU path is measured in (`gpu` is rigid; linear and dualquat add
    /// `gpu, linear` and `gpu, dualquat`).
    pub blends: Vec<BlendMode>,
    /// Passes over the skinned figure per frame (`--passes N`, at least 1): 1 the shaded
    /// picture, 2 the key light's shadow map (`shadows` is then on), 3 to N further depth-only
    /// draws into the same map (`Renderer::set_passes`): what a depth pre-pass or more shadow
    /// cascades cost in vertex work and rasterization. The vertex path skins again in each;
    /// the compute path reads its skin cache.
    pub passes: u32,
    /// Draw every frame with the key light's shadow map (`--shadows on`; off by default, so
    /// the tables compare with the ones before shadows).
    pub shadows: bool,
    /// The shadow map's side in texels (`--shadow-map N`, 64 to 4096); `None`: the renderer's
    /// choice for the picture's size (`gpu::shadow::shadow_map_size`). `Some(2048)` is the
    /// map every picture had before the map was fitted to the picture.
    pub shadow_map: Option<u32>,
    /// Every path measured twice, without shadows and with them (the shadow map's pass and
    /// the picture's lookups), the twins taking turns in the same rounds (`--shadow-cost`):
    /// the report adds a table of what shadows cost each path, as ratios of the same run. A
    /// shared machine's speed drifts by more than the shadow's cost between runs; in one run
    /// the drift falls on both twins. The other tables are the runs without shadows; `shadows`
    /// and `passes` (beyond 1) are then not used.
    pub shadow_cost: bool,
    /// Renderers made with the validation layer (`VKSKIN_VALIDATION=1` for `vkskin bench`):
    /// off by default, since it measures the layer, not the renderer. The report says whether
    /// the layer was actually loaded.
    pub validation: bool,
}

impl Default for Options {
    /// 1280×720, 4× MSAA (the renderer's default), 30 frames in 5 rounds after 3 warm-up
    /// frames, [`FULL_SIZES`].
    fn default() -> Self {
        Options {
            device: None,
            width: 1280,
            height: 720,
            msaa: 4,
            frames: 30,
            warmup: 3,
            rounds: 5,
            sizes: FULL_SIZES.to_vec(),
            blends: BlendMode::ALL.to_vec(),
            passes: 1,
            shadows: false,
            shadow_map: None,
            shadow_cost: false,
            validation: false,
        }
    }
}

impl Options {
    /// Whether any measured frame draws a shadow map: `--shadows on`, two passes or more, or
    /// `--shadow-cost`'s shadowed twins.
    pub(crate) fn draws_shadows(&self) -> bool {
        self.shadows || self.passes >= 2 || self.shadow_cost
    }
}

/// What a benchmark can fail with.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The clip could not be put on the mannequin.
    #[error(transparent)]
    Rig(#[from] RigError),
    /// The renderer failed (no device, a Vulkan call, ...).
    #[error(transparent)]
    Gpu(#[from] gpu::Error),
    /// Fewer measured frames than two per round.
    #[error("{frames} frames (Options::frames): need at least {needed}, two per round")]
    TooFewFrames {
        /// The frames asked for.
        frames: usize,
        /// The fewest that give two per round.
        needed: usize,
    },
    /// The mannequin came out without a triangle (a skeleton too small to skin).
    #[error("{name}: the mannequin has no triangles")]
    NoTriangles {
        /// The clip's name.
        name: String,
    },
    /// An invariant of the measurement broke: every frame of a path writes the same bytes.
    #[error("{path:?}: frame {frame} wrote {bytes} bytes, an earlier one {earlier}")]
    BytesChanged {
        /// The path's name.
        path: &'static str,
        /// The frame that wrote a different count.
        frame: u64,
        /// What it wrote.
        bytes: u64,
        /// What the earlier frames wrote.
        earlier: u64,
    },
    /// The crowd could not be made (a count out of range, a clip that does not bind).
    #[error("crowd: {0}")]
    Crowd(String),
    /// [`Options::shadow_cost`] on a device that draws no shadows: there is no cost to measure.
    #[error("--shadow-cost: this device draws no shadows ({why})")]
    NoShadows {
        /// The renderer's reason (`Renderer::shadows_off_reason`).
        why: String,
    },
    /// A sample came out empty.
    #[error("no {what} was measured; measure more frames (Options::frames)")]
    NothingMeasured {
        /// What came out empty (frame times, GPU times, ...).
        what: &'static str,
    },
}

/// `Result` with [`Error`] as the default error type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// A mannequin size in vertices, 100 to 2m: `10k`, `100k`, `1m`, `2500` (an optional k for
/// thousand or m for million).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct VertexCount(pub usize);

impl std::str::FromStr for VertexCount {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<VertexCount, String> {
        let t = s.trim().to_ascii_lowercase();
        let (digits, scale) = match t.strip_suffix('k') {
            Some(d) => (d, 1_000.0),
            None => match t.strip_suffix('m') {
                Some(d) => (d, 1_000_000.0),
                None => (t.as_str(), 1.0),
            },
        };
        match digits.parse::<f64>() {
            Ok(v) if v.is_finite() && v * scale >= 100.0 && v * scale <= 2_000_000.0 => {
                Ok(VertexCount((v * scale).round() as usize))
            }
            _ => Err(format!(
                "expected a vertex count from 100 to 2m such as 10k, 100k or 1m, found \"{s}\""
            )),
        }
    }
}

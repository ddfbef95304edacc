//! `vkskin view`'s flags, and the test hook `--press-at FRAMES:KEY`.
//!
//! Read next: `shown.rs`.

use std::path::PathBuf;

use crate::cli::bind::RigArgs;
use vkskin::options::Size;

use crate::cli::render::{CrowdArgs, GpuArgs};

#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    #[command(flatten)]
    pub rig: RigArgs,
    /// More BVH files for the crowd to play (--crowd; on FILE's skeleton).
    #[arg(value_name = "MORE", requires = "crowd")]
    pub more: Vec<PathBuf>,
    #[command(flatten)]
    pub crowd: CrowdArgs,
    /// Initial window size, each side 16 to 8192.
    #[arg(long, value_name = "WxH", default_value = "1280x720")]
    pub size: Size,
    #[command(flatten)]
    pub gpu: GpuArgs,
    /// Who skins: gpu (the vertex shader), compute (a compute pass, then a plain vertex shader:
    /// no geometry stage) or cpu (not with --crowd, whose vertex shader skins every member).
    #[arg(long, default_value = "gpu", conflicts_with = "crowd")]
    pub skinning: vkskin::gpu::Skinning,
    /// Start with the bones overlay on (B toggles; not with --crowd).
    #[arg(long, conflicts_with = "crowd")]
    pub bones: bool,
    #[arg(long, default_value = "auto", value_name = "MODE", help = format!("{} M cycles the modes while viewing.", crate::cli::BLEND_HELP))]
    pub blend: vkskin::options::BlendChoice,
    /// Start with the camera following the figure (F toggles; not with --crowd).
    #[arg(long, conflicts_with = "crowd")]
    pub follow: bool,
    /// Playback speed, 0.01 to 100 (+/− change it).
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// No ground plane.
    #[arg(long)]
    pub no_ground: bool,
    /// For tests and scripts: present this many frames (1 to 1,000,000), then quit.
    #[arg(long, value_name = "N")]
    pub exit_after_frames: Option<u64>,
    /// With --exit-after-frames: save the last presented picture to this PNG.
    #[arg(long, value_name = "PNG", requires = "exit_after_frames")]
    pub screenshot: Option<PathBuf>,
    /// Test hook: ask the window manager for this size halfway through --exit-after-frames,
    /// which makes the swapchain be recreated.
    #[arg(long, value_name = "WxH", hide = true)]
    pub resize_to: Option<Size>,
    /// Test hook: take a screenshot as the S key does (into the current folder) when this many
    /// frames have been presented.
    #[arg(long, value_name = "FRAMES", hide = true)]
    pub screenshot_at: Option<u64>,
    /// Test hook: when FRAMES frames have been presented, act as if KEY had been pressed (Esc,
    /// Space, Left, Right, or a key's character, e.g. `c`); may be given more than once.
    #[arg(long, value_name = "FRAMES:KEY", hide = true)]
    pub press_at: Vec<PressAt>,
}

/// `--press-at FRAMES:KEY`.
#[derive(Clone, Debug)]
pub struct PressAt {
    pub frames: u64,
    pub key: String,
}

impl std::str::FromStr for PressAt {
    type Err = String;
    fn from_str(s: &str) -> Result<PressAt, String> {
        let (n, key) = s
            .split_once(':')
            .ok_or_else(|| format!("expected FRAMES:KEY, found \"{s}\""))?;
        let frames = n
            .trim()
            .parse()
            .map_err(|e| format!("\"{n}\" is not a frame count: {e}"))?;
        let key = match key.trim() {
            k @ ("Esc" | "Space" | "Left" | "Right") => k.to_string(),
            k if k.chars().count() == 1 => k.to_lowercase(),
            k => {
                return Err(format!(
                    "\"{k}\" is not a key: Esc, Space, Left, Right or one character"
                ))
            }
        };
        Ok(PressAt { frames, key })
    }
}

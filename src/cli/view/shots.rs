//! Screenshots: where each goes (`--screenshot`, or the next free `vkskin-screenshot-N.png`
//! for S), saved when its frame's picture has been read back.
//!
//! The last file of the module.

use std::path::{Path, PathBuf};

use vkskin::gpu::FinishedFrame;

/// A screenshot to take: the frame whose picture it is and where it goes.
pub(super) struct Shot {
    pub(super) frame: u64,
    pub(super) path: PathBuf,
    /// `--screenshot`, the output the command was asked for: failing to write it is an error.
    /// Otherwise (the S key) a failure is one warning and the viewer goes on.
    pub(super) asked: bool,
}

/// Saves a finished frame's picture where a screenshot asked for it.
pub(super) fn deliver(
    screenshots: &mut Vec<Shot>,
    frame: FinishedFrame,
) -> Result<(), crate::cli::Error> {
    let Some(image) = frame.image else {
        return Ok(());
    };
    let mut i = 0;
    while i < screenshots.len() {
        if screenshots[i].frame == frame.stats.frame {
            let Shot { path, asked, .. } = screenshots.remove(i);
            if let Err(e) = vkskin::output::save_png(&path, &image) {
                if asked {
                    return Err(e.into());
                }
                eprintln!("warning: {e}; no screenshot taken, the viewer goes on");
                continue;
            }
            let shown = std::fs::canonicalize(&path).unwrap_or(path);
            outln!(
                "screenshot: {} ({}x{})",
                vkskin::input::shown_path(&shown),
                image.width(),
                image.height()
            )?;
        } else {
            i += 1;
        }
    }
    Ok(())
}

/// `vkskin-screenshot-0001.png`, or the first number not yet taken, in `dir`.
pub(super) fn next_screenshot_path(dir: &Path) -> PathBuf {
    (1..)
        .map(|n| dir.join(format!("vkskin-screenshot-{n:04}.png")))
        .find(|p| !p.exists())
        .expect("some number is free")
}

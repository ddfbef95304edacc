//! Pictures out: one PNG, an animated GIF, or a numbered PNG sequence (`DIR/frame_0001.png`).
//!
//! GIF frame delays are whole hundredths of a second, so 30 fps cannot be one constant delay
//! (3.33 cs). Each frame gets the delay that keeps the running total closest to the true time
//! (3, 3, 4, 3, 3, 4, ...), so a clip plays at its real speed.

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use image::codecs::gif::{GifEncoder, Repeat};
use image::{Delay, Frame, RgbaImage};

/// Writing pictures failed; the message names the file.
#[derive(Debug, thiserror::Error)]
#[error("{file}: {message}")]
pub struct OutputError {
    pub file: String,
    pub message: String,
}

fn error(file: &Path, message: impl ToString) -> OutputError {
    OutputError {
        file: file.display().to_string(),
        message: message.to_string(),
    }
}

/// What `-o` names.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Target {
    Png(PathBuf),
    Gif(PathBuf),
    /// A folder for `frame_0001.png`, `frame_0002.png`, ...
    Folder(PathBuf),
}

impl Target {
    /// `x.png` → one PNG, `x.gif` → GIF, a path ending in `/`, an existing folder or a name
    /// without extension → a PNG sequence in that folder.
    pub fn from_path(path: &Path) -> Result<Target, OutputError> {
        let text = path.to_string_lossy();
        if text.ends_with('/') || path.is_dir() {
            return Ok(Target::Folder(path.to_path_buf()));
        }
        match path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
        {
            Some(e) if e == "png" => Ok(Target::Png(path.to_path_buf())),
            Some(e) if e == "gif" => Ok(Target::Gif(path.to_path_buf())),
            None => Ok(Target::Folder(path.to_path_buf())),
            Some(e) => Err(error(
                path,
                format!("cannot write .{e}: name a .png, a .gif, or a folder (ending in /)"),
            )),
        }
    }
}

/// Delay of GIF frame `i` (0-based) in hundredths of a second at `fps`, so that frame `i` ends
/// at the hundredth nearest to its true end time.
pub fn gif_delay_cs(i: usize, fps: f64) -> u32 {
    let end = |k: usize| (k as f64 * 100.0 / fps).round() as i64;
    (end(i + 1) - end(i)).max(1) as u32
}

/// A sequence of pictures being written.
pub enum ClipWriter {
    Gif {
        encoder: Box<GifEncoder<BufWriter<File>>>,
        path: PathBuf,
        fps: f64,
        written: usize,
    },
    Folder {
        dir: PathBuf,
        written: usize,
    },
}

impl ClipWriter {
    /// Starts a GIF (looping forever when `looping`, else played once) or a PNG sequence.
    pub fn create(target: &Target, fps: f64, looping: bool) -> Result<ClipWriter, OutputError> {
        match target {
            Target::Gif(path) => {
                let file =
                    File::create(path).map_err(|e| error(path, format!("cannot create: {e}")))?;
                // Speed 10 of 1..30: NeuQuant colour quantisation good enough for flat-shaded
                // figures, several times faster than the best setting.
                let mut encoder = GifEncoder::new_with_speed(BufWriter::new(file), 10);
                encoder
                    .set_repeat(if looping {
                        Repeat::Infinite
                    } else {
                        Repeat::Finite(0)
                    })
                    .map_err(|e| error(path, e))?;
                Ok(ClipWriter::Gif {
                    encoder: Box::new(encoder),
                    path: path.clone(),
                    fps,
                    written: 0,
                })
            }
            Target::Folder(dir) => {
                std::fs::create_dir_all(dir)
                    .map_err(|e| error(dir, format!("cannot create the folder: {e}")))?;
                Ok(ClipWriter::Folder {
                    dir: dir.clone(),
                    written: 0,
                })
            }
            Target::Png(path) => Err(error(
                path,
                "a clip needs -o out.gif or a folder (ending in /), not one .png",
            )),
        }
    }

    /// Appends the next picture.
    pub fn push(&mut self, image: RgbaImage) -> Result<(), OutputError> {
        match self {
            ClipWriter::Gif {
                encoder,
                path,
                fps,
                written,
            } => {
                let delay = Delay::from_numer_denom_ms(gif_delay_cs(*written, *fps) * 10, 1);
                encoder
                    .encode_frame(Frame::from_parts(image, 0, 0, delay))
                    .map_err(|e| error(path, e))?;
                *written += 1;
            }
            ClipWriter::Folder { dir, written } => {
                *written += 1;
                let path = dir.join(format!("frame_{:04}.png", *written));
                image.save(&path).map_err(|e| error(&path, e))?;
            }
        }
        Ok(())
    }

    /// Finishes the file; returns how many pictures were written.
    pub fn finish(self) -> Result<usize, OutputError> {
        match self {
            ClipWriter::Gif {
                encoder, written, ..
            } => {
                drop(encoder); // writes the trailer and flushes
                Ok(written)
            }
            ClipWriter::Folder { written, .. } => Ok(written),
        }
    }
}

/// Saves one PNG.
pub fn save_png(path: &Path, image: &RgbaImage) -> Result<(), OutputError> {
    image.save(path).map_err(|e| error(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gif_delays_keep_real_time() {
        for fps in [24.0, 30.0, 25.0, 60.0, 7.0] {
            let total: u32 = (0..300).map(|i| gif_delay_cs(i, fps)).sum();
            let exact = 300.0 * 100.0 / fps;
            assert!(
                (total as f64 - exact).abs() <= 0.5,
                "{fps}: {total} vs {exact}"
            );
        }
        assert_eq!(
            (0..3).map(|i| gif_delay_cs(i, 30.0)).collect::<Vec<_>>(),
            [3, 4, 3]
        );
    }

    #[test]
    fn targets() {
        assert_eq!(
            Target::from_path(Path::new("a.png")).unwrap(),
            Target::Png("a.png".into())
        );
        assert_eq!(
            Target::from_path(Path::new("a.GIF")).unwrap(),
            Target::Gif("a.GIF".into())
        );
        assert_eq!(
            Target::from_path(Path::new("frames/")).unwrap(),
            Target::Folder("frames/".into())
        );
        assert_eq!(
            Target::from_path(Path::new("frames")).unwrap(),
            Target::Folder("frames".into())
        );
        assert!(Target::from_path(Path::new("a.jpg")).is_err());
    }
}

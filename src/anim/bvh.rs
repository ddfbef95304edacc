//! BVH text → hierarchy + channels + frames (work in progress).
use super::skeleton::Skeleton;

/// The motion block: `frame_count` rows of `channels` values each, frame-major.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Motion {
    pub frame_time: f64,
    pub frame_count: usize,
    pub channels: usize,
    pub values: Vec<f32>,
}

impl Motion {
    /// The channel values of one frame.
    pub fn row(&self, frame: usize) -> &[f32] {
        &self.values[frame * self.channels..(frame + 1) * self.channels]
    }
}

/// A parsed file.
#[derive(Clone, Debug, Default)]
pub struct Bvh {
    pub skeleton: Skeleton,
    pub motion: Motion,
    pub warnings: Vec<String>,
}

#[derive(Debug, thiserror::Error)]
#[error("{file}:{line}:{col}: {message}")]
pub struct BvhError {
    pub file: String,
    pub line: usize,
    pub col: usize,
    pub message: String,
}

pub fn parse(_text: &[u8], file: &str) -> Result<Bvh, BvhError> {
    Err(BvhError { file: file.into(), line: 1, col: 1, message: "parser not written yet".into() })
}

pub fn load(path: &std::path::Path) -> Result<Bvh, BvhError> {
    let name = path.display().to_string();
    let text = std::fs::read(path).map_err(|e| BvhError { file: name.clone(), line: 0, col: 0, message: e.to_string() })?;
    parse(&text, &name)
}

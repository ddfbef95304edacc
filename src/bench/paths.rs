//! The ways of drawing the figure that a run compares ([`Path`]): each is a renderer's
//! skinning and a blend mode; see the module documentation for what each isolates.
//!
//! Read next: `sizes.rs`.

use crate::gpu::Skinning;
use crate::mesh::blend::BlendMode;

/// A way of drawing the figure; see the module documentation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Path {
    Gpu,
    Cpu,
    Static,
    /// GPU skinning posed at the static mesh's pose every frame.
    GpuStaticPose,
    /// GPU linear blend skinning of the mannequin's smooth weights.
    Linear,
    /// GPU dual quaternion skinning of the same weights.
    DualQuat,
}

impl Path {
    /// The paths, in the order they are created and reported.
    pub(crate) const ALL: [Path; 6] = [
        Path::Gpu,
        Path::Cpu,
        Path::Static,
        Path::GpuStaticPose,
        Path::Linear,
        Path::DualQuat,
    ];

    pub(crate) fn skinning(self) -> Skinning {
        match self {
            Path::Gpu | Path::GpuStaticPose | Path::Linear | Path::DualQuat => Skinning::Gpu,
            Path::Cpu => Skinning::Cpu,
            Path::Static => Skinning::Static,
        }
    }

    /// How the GPU path blends joints.
    pub(crate) fn blend(self) -> BlendMode {
        match self {
            Path::Linear => BlendMode::Linear,
            Path::DualQuat => BlendMode::DualQuat,
            _ => BlendMode::Rigid,
        }
    }

    /// The report's name.
    pub(crate) fn name(self) -> &'static str {
        match self {
            Path::Gpu => "gpu",
            Path::Cpu => "cpu",
            Path::Static => "static",
            Path::GpuStaticPose => "gpu, static's pose",
            Path::Linear => "gpu, linear",
            Path::DualQuat => "gpu, dualquat",
        }
    }
}

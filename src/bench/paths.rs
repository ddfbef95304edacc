//! The ways of drawing the figure that a run compares ([`Path`]): each is a renderer's
//! skinning and a blend mode; see the module documentation for what each isolates.
//!
//! Read next: `sizes.rs`.

use crate::gpu::{NormalMode, Skinning};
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
    /// GPU skinning with the derivative normals (no geometry stage).
    Derivatives,
    /// Compute skinning: one dispatch skins, one makes the facet normals, a plain vertex
    /// shader draws (`Skinning::Compute`), rigid.
    Compute,
    /// Compute skinning, linear blend.
    ComputeLinear,
    /// Compute skinning, dual quaternions.
    ComputeDualQuat,
    /// Compute skinning, rigid, with the shadow map rasterized in a compute shader from the
    /// skin cache (`ShadowRaster::Compute`): measured only when the run draws shadows, since
    /// without them it is [`Path::Compute`] exactly.
    ComputeRaster,
}

impl Path {
    /// The paths, in the order they are created and reported.
    pub(crate) const ALL: [Path; 11] = [
        Path::Gpu,
        Path::Cpu,
        Path::Static,
        Path::GpuStaticPose,
        Path::Linear,
        Path::DualQuat,
        Path::Derivatives,
        Path::Compute,
        Path::ComputeLinear,
        Path::ComputeDualQuat,
        Path::ComputeRaster,
    ];

    pub(crate) fn skinning(self) -> Skinning {
        match self {
            Path::Gpu | Path::GpuStaticPose | Path::Linear | Path::DualQuat | Path::Derivatives => {
                Skinning::Gpu
            }
            Path::Compute | Path::ComputeLinear | Path::ComputeDualQuat | Path::ComputeRaster => {
                Skinning::Compute
            }
            Path::Cpu => Skinning::Cpu,
            Path::Static => Skinning::Static,
        }
    }

    /// How the GPU path blends joints.
    pub(crate) fn blend(self) -> BlendMode {
        match self {
            Path::Linear | Path::ComputeLinear => BlendMode::Linear,
            Path::DualQuat | Path::ComputeDualQuat => BlendMode::DualQuat,
            _ => BlendMode::Rigid,
        }
    }

    /// The normal path asked for: derivatives for [`Path::Derivatives`], the device's choice
    /// (the geometry shader where there is one) for the others.
    pub(crate) fn normals(self) -> Option<NormalMode> {
        (self == Path::Derivatives).then_some(NormalMode::Derivatives)
    }

    /// Who draws its shadow map.
    pub(crate) fn shadow_raster(self) -> crate::gpu::shadow::ShadowRaster {
        match self {
            Path::ComputeRaster => crate::gpu::shadow::ShadowRaster::Compute,
            _ => crate::gpu::shadow::ShadowRaster::Hardware,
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
            Path::Derivatives => "gpu, derivatives",
            Path::Compute => "compute",
            Path::ComputeLinear => "compute, linear",
            Path::ComputeDualQuat => "compute, dualquat",
            Path::ComputeRaster => "compute, shadow raster",
        }
    }
}

//! The mesh when none is given: the mannequin built around the skeleton, in the mesh's frame,
//! and the checks it needs first (a detail it can make, a joint count and a size it is built
//! for, a pose that is finite). The surface itself is [`crate::mesh::mannequin`]'s.
//!
//! Read next: [`super::character`].

use glam::{Mat4, Vec3};

use super::error::RigError;
use super::names::shorten;
use super::options::RigOptions;
use crate::anim::Skeleton;
use crate::mesh::bind::VertexWeights;
use crate::mesh::{mannequin, obj, Mesh};

/// The fewest triangles the mannequin is made with.
pub(crate) const MIN_DETAIL: usize = 64;

/// The sizes (the largest extent of the skeleton in the mesh's frame, after `--scale`) the
/// mannequin is built for: 1e-12 to 1e12 mesh units. The mannequin itself is made at the same
/// relative detail at any size (`mesh::mannequin` works in units of the skeleton's own size),
/// but below and above this the mesh's own numbers leave `f32`'s comfortable range: a triangle's
/// squared edge (1e-24 to 1e24 here) must stay a normal number for the normals and the binding.
pub(crate) const MANNEQUIN_SIZES: std::ops::RangeInclusive<f32> = 1e-12..=1e12;

/// The mannequin for `skeleton`, with `options.detail` triangles, turned and scaled as
/// `options` say, and the `mesh_from_bvh` it was built with. It is made around the skeleton
/// itself, so there is nothing to centre on: `options.offset` moves it only when fixed.
///
/// `bvh_world` is the pose it is built around (every joint's world matrix in the BVH's frame:
/// `skeleton.rest_world()`, or the bind pose [`Clip::bind_pose`](crate::anim::Clip::bind_pose) chose); the up axis is
/// guessed in that pose.
///
/// `file` names the skeleton's file in the errors: a skeleton too small or too large for the
/// mannequin (1e-12 to 1e12 mesh units across) or a pose that is not finite.
pub fn mannequin_for(
    skeleton: &Skeleton,
    bvh_world: &[Mat4],
    options: &RigOptions,
    file: &str,
) -> Result<(Mesh, Mat4), RigError> {
    let m = mannequin_frame(skeleton, bvh_world, options, file)?;
    Ok((
        mannequin::build_in_pose(skeleton, bvh_world, m, options.detail),
        m,
    ))
}

/// The checks the mannequin needs, and the `mesh_from_bvh` it is built in.
pub(super) fn mannequin_frame(
    skeleton: &Skeleton,
    bvh_world: &[Mat4],
    options: &RigOptions,
    file: &str,
) -> Result<Mat4, RigError> {
    check_detail(options.detail)?;
    if skeleton.is_empty() {
        return Err(RigError::NoJoints {
            file: file.to_string(),
        });
    }
    check_mannequin_joints(skeleton, file)?;
    let m = options
        .alignment()
        .mesh_from_bvh_in(skeleton, bvh_world, None);
    check_mannequin_size(skeleton, bvh_world, m, options.scale, file)?;
    Ok(m)
}

/// Refuses a skeleton whose joints (and End Sites), in the pose `bvh_world` brought into the
/// mesh's frame by `mesh_from_bvh`, are not all finite, or whose size is outside
/// [`MANNEQUIN_SIZES`]: the mannequin's grid is sized relative to that size, and a size that
/// is not a comfortable `f32` gives no figure. `scale` is only named in the message.
pub(crate) fn check_mannequin_size(
    skeleton: &Skeleton,
    bvh_world: &[Mat4],
    mesh_from_bvh: Mat4,
    scale: f32,
    file: &str,
) -> Result<(), RigError> {
    let world: Vec<Mat4> = bvh_world.iter().map(|w| mesh_from_bvh * *w).collect();
    // The whole matrix: a rotation that overflowed leaves the joint's own position finite but
    // not its bones (nor `min`/`max`, which pass over a NaN).
    if let Some(j) = world.iter().position(|m| !m.is_finite()) {
        return Err(RigError::Size {
            file: file.to_string(),
            message: format!(
                "joint \"{}\" is not a finite point at a scale of {scale} (its OFFSETs or channel \
                 values are too large for 32-bit floats)",
                shorten(&skeleton.joints[j].name)
            ),
        });
    }
    let mut points: Vec<Vec3> = world.iter().map(|w| w.w_axis.truncate()).collect();
    points.extend(skeleton.end_site_positions(&world));
    let (lo, hi) = obj::bounds(&points);
    let size = (hi - lo).max_element();
    if size == 0.0 {
        // No scale helps here: every OFFSET is zero.
        return Err(RigError::Size {
            file: file.to_string(),
            message: "every joint and End Site lies at one point (all OFFSETs are zero): there \
                      is no figure to build a mannequin around (give a mesh of its own)"
                .to_string(),
        });
    }
    // An End Site that overflowed (the only points not checked above) makes the size infinite.
    if !(MANNEQUIN_SIZES.contains(&size) && points.iter().all(|p| p.is_finite())) {
        return Err(RigError::Size {
            file: file.to_string(),
            message: format!(
                "the skeleton is {size:e} mesh units across at a scale of {scale}; the mannequin is \
                 built for {:e} to {:e} (change the scale, or give a mesh of its own)",
                MANNEQUIN_SIZES.start(),
                MANNEQUIN_SIZES.end()
            ),
        });
    }
    Ok(())
}

/// [`mannequin_for`] with the mannequin's own smooth weights (see
/// [`mannequin::build_weighted_in_pose`]), for the blended modes.
pub(super) fn weighted_mannequin_for(
    skeleton: &Skeleton,
    bvh_world: &[Mat4],
    options: &RigOptions,
    file: &str,
) -> Result<(Mesh, Mat4, Vec<VertexWeights>), RigError> {
    let m = mannequin_frame(skeleton, bvh_world, options, file)?;
    let (mesh, weights) = if options.prisms {
        mannequin::build_prisms_in_pose(skeleton, bvh_world, m, options.detail)
    } else {
        mannequin::build_weighted_in_pose(skeleton, bvh_world, m, options.detail)
    };
    Ok((mesh, m, weights))
}

/// Refuses a mannequin detail outside what [`mannequin`] makes.
pub fn check_detail(detail: usize) -> Result<(), RigError> {
    if (MIN_DETAIL..=mannequin::MAX_TRIANGLES).contains(&detail) {
        Ok(())
    } else {
        Err(RigError::Detail(detail))
    }
}

/// Refuses a skeleton with more joints than the mannequin is built for
/// ([`mannequin::MAX_JOINTS`]); `file` names it in the error.
pub fn check_mannequin_joints(skeleton: &Skeleton, file: &str) -> Result<(), RigError> {
    if skeleton.len() <= mannequin::MAX_JOINTS {
        return Ok(());
    }
    Err(RigError::TooManyJoints {
        file: file.to_string(),
        joints: skeleton.len(),
    })
}

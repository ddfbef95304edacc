//! Making a [`super::Rig`] from a clip and a mesh (an OBJ, or the mannequin), in the order
//! [`super::Rig::from_clip`] takes the steps: the bind pose, the mesh (`--hide` groups
//! dropped), the alignment `mesh_from_bvh`, the binding, the preparation; then the warnings
//! about a mesh that does not fit its skeleton.
//!
//! Read next: [`super::mannequin_skin`], the mesh when none is given; then [`super::character`],
//! the other way a rig is made.

use std::path::Path;

use glam::{Mat4, Vec3};

use super::character::load_character;
use super::error::{RigError, RigWarning};
use super::mannequin_skin::{check_mannequin_joints, mannequin_frame, weighted_mannequin_for};
use super::names::{name_list, short_list, shorten};
use super::options::RigOptions;
use super::palette::premultiply;
use super::parts::Rig;
use crate::anim::{bvh, BindPose, Clip, PoseAt, Skeleton, UpAxis};
use crate::mesh::bind::{self, BindSource, Binding, VertexWeights};
use crate::mesh::blend;
use crate::mesh::{cpu_skin, obj, Mesh};

/// The mesh's height over its skeleton's (rest pose, joints and End Sites, in the mesh's frame)
/// that [`Rig`] accepts without a [`RigWarning::SizeMismatch`]. A body that fits its skeleton
/// is about as tall as it (MakeHuman's bodies and their own skeletons: 1.00 to 1.06; the soles
/// below the ankles and the scalp above the head's End Site add a little); MakeHuman's proxy
/// on a CMU clip is 0.66 of it, and 17 of 31 joints get no vertex.
pub(crate) const FIT_HEIGHT: std::ops::RangeInclusive<f32> = 0.8..=1.5;

impl Rig {
    /// Reads the BVH at `path` and everything `options` names, and binds them. The BVH
    /// parser's warnings are among [`Rig::warnings`].
    pub fn load(path: &Path, options: &RigOptions) -> Result<Rig, RigError> {
        options.check()?;
        let bvh = bvh::load(path)?;
        let parser_warnings = bvh.warnings.clone();
        let clip = Clip::new(bvh, options.translation);
        let mut rig = Rig::from_clip(clip, &crate::input::shown_path(path), options)?;
        let mut warnings: Vec<RigWarning> =
            parser_warnings.into_iter().map(RigWarning::Bvh).collect();
        warnings.append(&mut rig.warnings);
        rig.warnings = warnings;
        Ok(rig)
    }

    /// [`Rig::load`] for a clip already in memory; `name` names it in messages.
    /// (`options.translation` is not used: the clip was made with its own.)
    pub fn from_clip(clip: Clip, name: &str, options: &RigOptions) -> Result<Rig, RigError> {
        options.check()?;
        if options.is_character() {
            let character = load_character(options)?;
            return Rig::from_character(clip, name, character, options);
        }
        let skeleton = &clip.skeleton;
        if skeleton.is_empty() {
            return Err(RigError::NoJoints {
                file: name.to_string(),
            });
        }
        let align = options.alignment();
        // The bind pose: an OBJ was modelled in the skeleton's rest pose, so it keeps that
        // unless a frame is asked for; the mannequin is built around whatever pose `auto`
        // finds to be a standing figure (a flat-star rest pose is not one).
        let choice = match (&options.mesh, options.bind_pose) {
            (Some(_), BindPose::Auto) => BindPose::Rest,
            (_, choice) => choice,
        };
        let pose = clip
            .bind_pose(choice)
            .map_err(|message| RigError::BindPose {
                file: name.to_string(),
                message,
            })?;
        // The bind pose is every vertex's reference: one that overflowed would put NaN in
        // every binding (`--bind-pose frame:N` on a frame of 3e38 degrees).
        let at = pose.frame.map_or(PoseAt::Other, PoseAt::Frame);
        clip.check_finite(at, &pose.world)
            .map_err(|source| RigError::Pose {
                file: name.to_string(),
                source,
            })?;
        let mut warnings = Vec::new();
        // One warning for a doubtful figure: that it is none, else that its up axis is unsure.
        if let Some(why) = &pose.doubt {
            warnings.push(RigWarning::NotAFigure {
                file: name.to_string(),
                pose: pose.name(),
                why: why.clone(),
                frame: clip.suggested_bind_frame(),
            });
        } else if options.up.is_none() {
            let guess = UpAxis::guess_in(skeleton, &pose.world);
            if !guess.confident {
                warnings.push(RigWarning::UpUnsure {
                    file: name.to_string(),
                    up: guess.up.name(),
                    doubt: guess.doubt,
                    frame: clip.suggested_bind_frame(),
                });
            }
        }
        // The mannequin's own smooth weights (an OBJ has none of its own).
        let mut own_weights: Option<Vec<VertexWeights>> = None;
        let (mesh, mesh_name, mesh_from_bvh) = match &options.mesh {
            Some(path) => {
                let file = crate::input::shown_path(path);
                let mut mesh = obj::load(path)?;
                hide_groups(&mut mesh, &options.hide, &file, &mut warnings)?;
                let m = align.mesh_from_bvh_in(skeleton, &pose.world, Some(&mesh));
                (mesh, file, m)
            }
            None if options.skeleton_only => {
                let m = mannequin_frame(skeleton, &pose.world, options, name)?;
                own_weights = Some(Vec::new());
                (Mesh::default(), "no mesh".to_string(), m)
            }
            None => {
                // The mannequin's groups are the joints' names, so `--hide` works on it too
                // (`--hide 'LeftUpLeg*'`: a figure without its left leg).
                check_mannequin_joints(skeleton, name)?;
                let (mut mesh, m, weights) =
                    weighted_mannequin_for(skeleton, &pose.world, options, name)?;
                hide_groups(&mut mesh, &options.hide, "mannequin", &mut warnings)?;
                own_weights = Some(weights);
                (mesh, "mannequin".to_string(), m)
            }
        };
        // The bind pose's palette (the rest pose's unless the clip's rest pose was no figure).
        let mut rest_world = pose.world.clone();
        premultiply(mesh_from_bvh, &mut rest_world);
        // Scaled, it must still be finite (and so must its inverse, which `SCALES` keeps).
        if let Some(j) = rest_world.iter().position(|m| !m.is_finite()) {
            return Err(RigError::Size {
                file: name.to_string(),
                message: format!(
                    "joint \"{}\" is not finite in the mesh's frame at a scale of {} (its \
                     {} too large for 32-bit floats at this scale)",
                    shorten(&skeleton.joints[j].name),
                    options.scale,
                    match pose.frame {
                        Some(f) => format!("OFFSETs or frame {f}'s channel values are"),
                        None => "OFFSETs are".to_string(),
                    }
                ),
            });
        }
        let binding =
            bind::bind(&mesh, skeleton, &rest_world, &options.bind).map_err(|source| {
                RigError::Bind {
                    mesh: options.mesh.as_ref().map(|_| mesh_name.clone()),
                    source,
                }
            })?;
        if let BindSource::Weights(file) = &options.bind {
            let file = crate::input::shown_path(file);
            if binding.unweighted > 0 {
                warnings.push(RigWarning::Unweighted {
                    file: file.clone(),
                    count: binding.unweighted,
                    vertices: mesh.positions.len(),
                });
            }
            if !binding.unknown_bones.is_empty() {
                warnings.push(RigWarning::UnknownBones {
                    file,
                    count: binding.unknown_bones.len(),
                });
            }
        }
        if options.mesh.is_some() {
            warnings.extend(size_mismatch(
                &mesh,
                &mesh_name,
                skeleton,
                &pose.world,
                mesh_from_bvh,
                &binding,
                options.scale,
            ));
        }
        // POI 3: preparation — joint-space vertices, computed once and uploaded once.
        let vertices = cpu_skin::prepare(&mesh, &binding.vertex_joint, &rest_world);
        // The blended modes' weights: what the user asked for, else the mannequin's own, else
        // the rigid binding as one joint of weight 1 (then every mode poses the same).
        let weights = match (&binding.weights, own_weights) {
            (Some(w), _) if options.bind.is_weighted() => w.clone(),
            // The mannequin's own weights go with its groups (their strongest joint is the
            // vertex's group); `--bind nearest` keeps one joint per vertex, as asked.
            (_, Some(w))
                if matches!(options.bind, BindSource::Auto | BindSource::Groups)
                    && w.len() == mesh.positions.len() =>
            {
                w
            }
            _ => binding
                .vertex_joint
                .iter()
                .map(|&j| VertexWeights::rigid(j))
                .collect(),
        };
        // The eight go with the file's weights only (the mannequin's and heat's have four).
        let eight = if options.bind.is_weighted() {
            binding.eight.clone()
        } else {
            None
        };
        let joint_from_bind = blend::joint_from_bind(&rest_world);
        let indices = mesh.triangles.iter().flatten().copied().collect();
        let (support, skin_bounds) = super::parts::bounds_of(
            &vertices,
            &mesh,
            &weights,
            eight.as_deref(),
            &joint_from_bind,
        );
        Ok(Rig {
            name: name.to_string(),
            clip,
            mesh,
            mesh_name,
            mesh_from_bvh,
            rest_world,
            binding,
            weights,
            eight,
            weighted: options.bind.is_weighted(),
            joint_from_bind,
            vertices,
            indices,
            support,
            skin_bounds,
            warnings,
            bind_frame: pose.frame,
            bind_reason: pose.reason,
            notes: Vec::new(),
        })
    }
}

/// Drops the triangles whose group matches one of `patterns` (`name` or `prefix*`). Vertices
/// stay, so the vertex order (and every index into it) is unchanged. A pattern that matches no
/// group (a typo, most often) is a [`RigWarning::HideMatchedNothing`] naming the groups there are.
pub(super) fn hide_groups(
    mesh: &mut Mesh,
    patterns: &[String],
    file: &str,
    warnings: &mut Vec<RigWarning>,
) -> Result<(), RigError> {
    if patterns.is_empty() {
        return Ok(());
    }
    // Sorted names and binary searches, not patterns × groups ([`obj::hidden_groups`]).
    let unmatched = obj::hide(mesh, patterns);
    if !unmatched.is_empty() {
        // One warning for all of them: 20,000 patterns that match nothing are one line.
        let names: Vec<String> = unmatched
            .iter()
            .map(|&i| format!("\"{}\"", shorten(&patterns[i])))
            .collect();
        warnings.push(RigWarning::HideMatchedNothing {
            file: file.to_string(),
            patterns: short_list(&names, 5),
            count: unmatched.len(),
            groups: name_list(&mesh.groups),
        });
    }
    if mesh.triangles.is_empty() {
        return Err(RigError::HideLeftNothing {
            file: file.to_string(),
        });
    }
    Ok(())
}

/// A [`RigWarning::SizeMismatch`] when the mesh (its triangles' vertices) and the skeleton in
/// its bind pose `bvh_world` (joints and End Sites, in the mesh's frame) differ in height more than
/// [`FIT_HEIGHT`] allows, or share less than half the taller one's height. `scale` is the `--scale` the rig was made with.
fn size_mismatch(
    mesh: &Mesh,
    mesh_name: &str,
    skeleton: &Skeleton,
    bvh_world: &[Mat4],
    mesh_from_bvh: Mat4,
    binding: &Binding,
    scale: f32,
) -> Option<RigWarning> {
    let mut used = vec![false; mesh.positions.len()];
    for &i in mesh.triangles.iter().flatten() {
        if let Some(u) = used.get_mut(i as usize) {
            *u = true;
        }
    }
    let drawn: Vec<Vec3> = mesh
        .positions
        .iter()
        .zip(&used)
        .filter(|(_, &u)| u)
        .map(|(p, _)| *p)
        .collect();
    let (lo, hi) = obj::bounds(&drawn);
    // In the pose the mesh is bound in: a star rest pose (Rokoko) bound in a frame is as tall
    // as that frame's figure, not as its flat star.
    let (a, b) = obj::bounds(&bind::pose_points(skeleton, bvh_world, mesh_from_bvh));
    // The mesh's frame is Y-up.
    let (mesh_height, skeleton_height) = (hi.y - lo.y, b.y - a.y);
    if !(mesh_height > 0.0 && skeleton_height > 0.0 && mesh_height.is_finite()) {
        return None; // a flat mesh or skeleton: no height to compare
    }
    let ratio = mesh_height / skeleton_height;
    // How much of the taller one's height the two share.
    let shared_height = (hi.y.min(b.y) - lo.y.max(a.y)).max(0.0);
    let shared = shared_height / (hi.y - lo.y).max(b.y - a.y).max(f32::MIN_POSITIVE);
    if FIT_HEIGHT.contains(&ratio) && shared >= 0.5 {
        return None;
    }
    let mut bound = vec![false; skeleton.len()];
    for &j in &binding.vertex_joint {
        if let Some(b) = bound.get_mut(j as usize) {
            *b = true;
        }
    }
    Some(RigWarning::SizeMismatch {
        mesh: mesh_name.to_string(),
        ratio,
        shared,
        scale: scale * ratio,
        empty_joints: bound.iter().filter(|b| !**b).count(),
        joints: skeleton.len(),
    })
}

/// A height ratio for a message: two decimals, or the compact form when it is huge or tiny
/// (a mesh 1e37 times the skeleton's height printed 38 digits).
pub(super) fn ratio_text(ratio: f32) -> String {
    if (1e-2..1e6).contains(&ratio) {
        format!("{ratio:.2}")
    } else {
        crate::input::compact_f32(ratio)
    }
}

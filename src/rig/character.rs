//! A clip on a character of its own skeleton (a `.glb`/`.gltf`, a MakeHuman `.mhskel`, or an
//! OBJ with a BVH `--skeleton`): the character loaded, the clip retargeted onto it (or played
//! as it is when it is the character's own), and the rig made from the character's own
//! weights in its own frame, with no alignment.
//!
//! Read next: [`super::palette`], what every frame does with the rig either way is made.

use std::path::Path;

use glam::{Mat4, Vec3};

use super::error::{RigError, RigWarning};
use super::load::hide_groups;
use super::options::RigOptions;
use super::parts::Rig;
use crate::anim::Clip;
use crate::mesh::bind::{self, Binding, VertexWeights};
use crate::mesh::blend;
use crate::mesh::{cpu_skin, obj};

/// The character's warnings (as the rig's), its notes (what the file held that vkskin ignores:
/// `render -v` and `view -v` print them), and `--hide` applied to its mesh: what both ways of
/// putting a clip on a character start with.
fn take_character_messages(
    character: &mut crate::character::Character,
    options: &RigOptions,
) -> Result<(Vec<RigWarning>, Vec<String>), RigError> {
    let mut warnings: Vec<RigWarning> = character
        .warnings
        .drain(..)
        .map(RigWarning::Character)
        .collect();
    let notes = std::mem::take(&mut character.notes);
    hide_groups(
        &mut character.mesh,
        &options.hide,
        &character.name,
        &mut warnings,
    )?;
    Ok((warnings, notes))
}

impl Rig {
    /// `clip` on `character`: retargeted onto its skeleton (unless the clip is made for it,
    /// joint for joint), and the character's own weights bound in its bind pose. The rig's clip
    /// is then the retargeted one, on the character's skeleton, in the character's frame.
    pub fn from_character(
        clip: Clip,
        name: &str,
        mut character: crate::character::Character,
        options: &RigOptions,
    ) -> Result<Rig, RigError> {
        if clip.skeleton.is_empty() {
            return Err(RigError::NoJoints {
                file: name.to_string(),
            });
        }
        clip.check_every_frame().map_err(|source| RigError::Pose {
            file: name.to_string(),
            source,
        })?;
        let (warnings, notes) = take_character_messages(&mut character, options)?;
        let retarget = crate::retarget::RetargetOptions {
            mode: options.retarget,
            map: options
                .map
                .as_deref()
                .map(crate::retarget::UserMap::load)
                .transpose()?,
        };
        let (clip, _) =
            crate::retarget::onto(&clip, name, &character.skeleton, &character.name, &retarget)?;
        // A pose that overflows now comes from the pair (a character of 1e38 metres), not from
        // the clip alone, which was checked above: name both.
        clip.check_every_frame().map_err(|source| RigError::Pose {
            file: format!("{name} on {}", character.name),
            source,
        })?;
        Ok(Rig::on_character(clip, name, character, warnings, notes))
    }

    /// `clip` on `character` when the clip *is* on the character's own skeleton (a glTF's own
    /// animation, [`crate::character::gltf::animation`]): played exactly as it is, with no
    /// retargeting, no fitted rotation and no lift, so the pose drawn is the clip's. The clip's
    /// joints must be the character's (names, parents, OFFSETs), in the same order; they may
    /// have more channels (position channels on a translated joint). Of `options`, only `hide`
    /// applies.
    pub fn from_character_clip(
        clip: Clip,
        name: &str,
        mut character: crate::character::Character,
        options: &RigOptions,
    ) -> Result<Rig, RigError> {
        let (a, b) = (&clip.skeleton.joints, &character.skeleton.joints);
        let differs = a.len() != b.len()
            || a.iter()
                .zip(b)
                .any(|(x, y)| x.name != y.name || x.parent != y.parent || x.offset != y.offset);
        if clip.skeleton.is_empty() || differs {
            return Err(RigError::Retarget(crate::retarget::RetargetError(format!(
                "{name}: the clip is not on the skeleton of {} (joints, parents or OFFSETs \
                 differ): it must be retargeted",
                character.name
            ))));
        }
        clip.check_every_frame().map_err(|source| RigError::Pose {
            file: name.to_string(),
            source,
        })?;
        let (warnings, notes) = take_character_messages(&mut character, options)?;
        Ok(Rig::on_character(clip, name, character, warnings, notes))
    }

    /// The rig of a clip already on `character`'s skeleton: the character's own weights, bound
    /// in its bind pose (the skeleton's rest pose), in its own frame.
    fn on_character(
        clip: Clip,
        name: &str,
        character: crate::character::Character,
        warnings: Vec<RigWarning>,
        notes: Vec<String>,
    ) -> Rig {
        let crate::character::Character {
            name: mesh_name,
            skeleton,
            mesh,
            weights,
            eight,
            ..
        } = character;
        let rest_world = skeleton.rest_world();
        let vertex_joint: Vec<u32> = weights.iter().map(VertexWeights::strongest).collect();
        let vertices = cpu_skin::prepare(&mesh, &vertex_joint, &rest_world);
        let joint_from_bind = blend::joint_from_bind(&rest_world);
        let indices = mesh.triangles.iter().flatten().copied().collect();
        let (support, skin_bounds) = super::parts::bounds_of(
            &vertices,
            &mesh,
            &weights,
            eight.as_deref(),
            &joint_from_bind,
        );
        Rig {
            name: name.to_string(),
            clip,
            mesh,
            mesh_name,
            mesh_from_bvh: Mat4::IDENTITY,
            rest_world,
            binding: Binding {
                vertex_joint,
                source: crate::mesh::Source::Weights,
                weights: Some(weights.clone()),
                eight: eight.clone(),
                unweighted: 0,
                unknown_bones: Vec::new(),
            },
            // Linear by default when some vertex has several joints (a rigid binding of an OBJ
            // on a BVH skeleton stays rigid, with no warning that weights change nothing).
            weighted: weights.iter().any(|w| w.weights[1] > 0.0),
            weights,
            eight,
            joint_from_bind,
            vertices,
            indices,
            support,
            skin_bounds,
            warnings,
            bind_frame: None,
            bind_reason: "the character's own bind pose".to_string(),
            notes,
        }
    }
}

/// The character `options` name: a `.glb`/`.gltf`/`.mhskel` mesh, or an OBJ mesh with its
/// `--skeleton` (a `.mhskel`, or a BVH whose rest pose the mesh was modelled in).
pub(crate) fn load_character(
    options: &RigOptions,
) -> Result<crate::character::Character, RigError> {
    use crate::character::{self, CharacterError, CharacterOptions};
    let mesh = options.mesh.as_deref();
    match (options.skeleton.as_deref(), mesh) {
        (None, Some(m)) => Ok(character::load(
            m,
            &CharacterOptions {
                node: options.node.clone(),
                mesh: None,
            },
        )?),
        (Some(s), m) => match character::extension(s).as_deref() {
            Some("mhskel") => Ok(character::mhskel::load(s, m)?),
            Some("bvh") => {
                let Some(m) = m else {
                    return Err(RigError::Character(CharacterError::invalid(
                        &crate::input::shown_path(s),
                        "a BVH skeleton needs the OBJ mesh it rigs (RigOptions::mesh)",
                    )));
                };
                obj_on_bvh_skeleton(m, s, options)
            }
            _ => Err(RigError::Character(CharacterError::invalid(
                &crate::input::shown_path(s),
                "a skeleton is a MakeHuman .mhskel or a .bvh",
            ))),
        },
        (None, None) => Err(RigError::Character(CharacterError::invalid(
            "RigOptions",
            "no character given: neither a mesh nor a skeleton",
        ))),
    }
}

/// An OBJ and the BVH skeleton it was modelled around: the skeleton's rest pose brought into
/// the mesh's frame as `options` align it (`--up`, `--scale`, `--offset`), and every vertex bound
/// as `--bind` says. The BVH's motion is not used: only its rest pose.
fn obj_on_bvh_skeleton(
    mesh_path: &Path,
    skeleton_path: &Path,
    options: &RigOptions,
) -> Result<crate::character::Character, RigError> {
    let bvh = crate::anim::bvh::load(skeleton_path)?;
    let skeleton = crate::retarget::bvh_form(&bvh.skeleton);
    if skeleton.is_empty() {
        return Err(RigError::NoJoints {
            file: crate::input::shown_path(skeleton_path),
        });
    }
    let mesh = obj::load(mesh_path)?;
    let rest = skeleton.rest_world();
    let m = options
        .alignment()
        .mesh_from_bvh_in(&skeleton, &rest, Some(&mesh));
    let joints: Vec<crate::character::BindJoint> = skeleton
        .joints
        .iter()
        .zip(&rest)
        .map(|(j, w)| crate::character::BindJoint {
            name: j.name.clone(),
            parent: j.parent,
            position: m.transform_point3(w.w_axis.truncate()),
        })
        .collect();
    let tips: Vec<(usize, Vec3)> = skeleton
        .end_sites
        .iter()
        .map(|e| {
            (
                e.parent,
                m.transform_point3(rest[e.parent].transform_point3(e.offset)),
            )
        })
        .collect();
    let skeleton = crate::character::bvh_skeleton(&joints, &tips);
    let rest = skeleton.rest_world();
    let binding =
        bind::bind(&mesh, &skeleton, &rest, &options.bind).map_err(|source| RigError::Bind {
            mesh: Some(crate::input::shown_path(mesh_path)),
            source,
        })?;
    let weights = match binding.weights {
        Some(w) => w,
        None => binding
            .vertex_joint
            .iter()
            .map(|&j| VertexWeights::rigid(j))
            .collect(),
    };
    Ok(crate::character::Character {
        name: crate::input::shown_path(mesh_path),
        skeleton,
        mesh,
        weights,
        eight: binding.eight,
        warnings: Vec::new(),
        notes: Vec::new(),
    })
}

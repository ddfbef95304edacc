//! The crowd through vkskin's own harness ([`super::super::Renderer`]): a [`CrowdRig`] scene made
//! into a crowd pass, and its per-frame CPU work. The last file of the crowd.

use glam::Mat4;

use super::super::{Error, Result};
use super::setup::{CrowdSetup, Lod, LodVertices};
use super::{CrowdPass, CrowdPath};
use crate::crowd::{CrowdRig, Instance};
use crate::mesh::blend::{BlendMode, BlendVertex};

/// Makes `renderer`'s crowd pass for `scene`: every level of detail's vertices for the baked
/// mode (`scene.baked.mode`), on `path`, for as many members as the crowd has. (A scene made for
/// the palettes path has no baked keys, and is refused on the baked path.)
pub fn upload_crowd(
    renderer: &mut super::super::Renderer,
    scene: &CrowdRig,
    path: CrowdPath,
) -> Result<()> {
    let mode = scene.baked.mode;
    let blended: Vec<Vec<BlendVertex>> = if mode == BlendMode::Rigid {
        Vec::new()
    } else {
        scene
            .levels
            .iter()
            .map(|r| r.blend_vertices(mode))
            .collect::<std::result::Result<_, _>>()
            .map_err(|e| Error::Usage(e.to_string()))?
    };
    let lods: Vec<Lod> = scene
        .levels
        .iter()
        .enumerate()
        .map(|(l, r)| Lod {
            vertices: if mode == BlendMode::Rigid {
                LodVertices::Rigid(r.vertices())
            } else {
                LodVertices::Blend(&blended[l])
            },
            indices: r.indices(),
        })
        .collect();
    renderer.set_crowd(&CrowdSetup {
        path,
        baked: &scene.baked,
        lods: &lods,
        joint_from_bind: scene.rig().joint_from_bind(),
        max_members: scene.crowd.len(),
    })
}

/// Scratch for [`write_crowd`], kept from frame to frame.
#[derive(Default)]
pub struct CrowdScratch {
    instances: Vec<Instance>,
    palettes: Vec<Mat4>,
    one: Vec<Mat4>,
}

/// The per-frame CPU work of a crowd at `seconds`, into slot `slot`: every member's
/// [`Instance`] (32 bytes each) and, on the palettes path, every member's palette (the CPU walks
/// every member's hierarchy). Returns the bytes written.
pub fn write_crowd(
    pass: &mut CrowdPass,
    slot: usize,
    scene: &CrowdRig,
    seconds: f64,
    scratch: &mut CrowdScratch,
) -> Result<u64> {
    scene.crowd.instances_at(seconds, &mut scratch.instances);
    let mut bytes = pass.write_instances(slot, &scratch.instances)?;
    if pass.path() == CrowdPath::Palettes {
        scene.palettes_at(seconds, &mut scratch.palettes, &mut scratch.one);
        bytes += pass.write_palettes(slot, &scratch.palettes)?;
    }
    Ok(bytes)
}

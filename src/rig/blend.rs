//! The blended modes (linear and dual quaternion skinning of up to four joints per vertex):
//! the rig's weights, the bind-space vertices they skin, and their palettes, each the rigid
//! palette times `joint_from_bind`.
//!
//! Read next: [`super::bounds`], where the posed figure is.

use glam::{Mat4, Vec3};

use super::error::RigError;
use super::parts::Rig;
use crate::mesh::bind::VertexWeights;
use crate::mesh::blend::{self, BlendMode, BlendVertex};
use crate::mesh::blend8::{Influences8, SecondInfluences};
use crate::mesh::dualquat::{self, DualQuat};

impl Rig {
    /// Up to four weighted joints per vertex, in the mesh's `v` order (see [`Rig::blend_vertices`]).
    pub fn weights(&self) -> &[VertexWeights] {
        &self.weights
    }

    /// What `--blend auto` means for this rig: [`BlendMode::Linear`] when weights were asked for
    /// (`--bind weights=FILE` or `--bind smooth`), else [`BlendMode::Rigid`], the original
    /// article's one joint per vertex (the mannequin too: it carries smooth weights for an
    /// explicit `--blend linear|dualquat`).
    pub fn default_blend(&self) -> BlendMode {
        if self.weighted {
            BlendMode::Linear
        } else {
            BlendMode::Rigid
        }
    }

    /// Whether some vertex has more than one joint: without, linear and dual quaternion
    /// skinning pose the mesh exactly as rigid skinning does.
    pub fn has_blend_weights(&self) -> bool {
        self.weights.iter().any(|w| w.weights[1] > 0.0)
    }

    /// The blended modes' vertices, to upload once: bind-space positions (the mesh as read,
    /// not moved into any joint's space), four joints and four weights each.
    pub fn blend_vertices(&self, mode: BlendMode) -> Result<Vec<BlendVertex>, RigError> {
        blend::prepare_blend(&self.mesh.positions, &self.weights).map_err(|e| RigError::Blend {
            mesh: self.mesh_name.clone(),
            mode: mode.name(),
            message: e.to_string(),
        })
    }

    /// Whether the weights give some vertex more than four influences, which the compute path
    /// reads ([`Rig::blend8_vertices`]); the vertex and CPU paths keep the four strongest.
    pub fn has_eight_influences(&self) -> bool {
        self.eight.is_some()
    }

    /// Every vertex's eight strongest influences, renormalised over eight, when some vertex has
    /// more than four (else `None`): what the file gave, before the four were kept.
    pub fn influences8(&self) -> Option<&[Influences8]> {
        self.eight.as_deref()
    }

    /// The compute path's vertices with **eight** influences, when the weights give some vertex
    /// more than four (else `None`: [`Rig::blend_vertices`] says it all): bind-space positions
    /// with the first four in each [`BlendVertex`] and the next four in its
    /// [`SecondInfluences`], the eight `unorm16` codes summing to 1 ([`Influences8::pack`]).
    /// What `Renderer::upload_blend8` takes, with [`Rig::joint_from_bind`]. The four in such a
    /// `BlendVertex` alone do not sum to 1: they are for the eight-influence path only.
    #[allow(clippy::type_complexity)]
    pub fn blend8_vertices(
        &self,
        mode: BlendMode,
    ) -> Result<Option<(Vec<BlendVertex>, Vec<SecondInfluences>)>, RigError> {
        let Some(eight) = &self.eight else {
            return Ok(None);
        };
        let mut first = Vec::with_capacity(eight.len());
        let mut second = Vec::with_capacity(eight.len());
        for (e, &p) in eight.iter().zip(&self.mesh.positions) {
            let (a, b) = e.pack(p).map_err(|message| RigError::Blend {
                mesh: self.mesh_name.clone(),
                mode: mode.name(),
                message,
            })?;
            first.push(a);
            second.push(b);
        }
        Ok(Some((first, second)))
    }

    /// `joint_from_bind`: the inverse of every joint's bind-pose matrix (in the mesh's frame),
    /// which the blended palettes fold in.
    pub fn joint_from_bind(&self) -> &[Mat4] {
        &self.joint_from_bind
    }

    /// The linear blend palette for the pose `palette` (a [`Rig::palette_at_time`]):
    /// `palette[j] × joint_from_bind[j]` ([`blend::linear_palette`]).
    pub fn linear_palette(&self, palette: &[Mat4], out: &mut Vec<Mat4>) {
        blend::linear_palette_into(palette, &self.joint_from_bind, out);
    }

    /// The dual quaternion palette for the pose `palette` ([`dualquat::dualquat_palette`]).
    pub fn dualquat_palette(&self, palette: &[Mat4], out: &mut Vec<DualQuat>) {
        let mut linear = Vec::with_capacity(palette.len());
        self.linear_palette(palette, &mut linear);
        dualquat::dualquat_palette_into(&linear, out);
    }

    /// The mesh posed by `palette` on the CPU in `mode`: the reference each GPU mode is tested
    /// against. Fails only where [`Rig::blend_vertices`] does.
    pub fn skin_on_cpu_as(&self, mode: BlendMode, palette: &[Mat4]) -> Result<Vec<Vec3>, RigError> {
        Ok(match mode {
            BlendMode::Rigid => self.skin_on_cpu(palette),
            BlendMode::Linear => {
                let mut linear = Vec::new();
                self.linear_palette(palette, &mut linear);
                blend::skin_linear(&self.blend_vertices(mode)?, &linear)
            }
            BlendMode::DualQuat => {
                let mut dq = Vec::new();
                self.dualquat_palette(palette, &mut dq);
                dualquat::skin_dualquat(&self.blend_vertices(mode)?, &dq)
            }
        })
    }
}

//! The bake: every clip's skin transforms at every frame, computed once on the CPU and
//! uploaded once ([`Baked`]), as the baked path's vertex shader reads them ([`Key`],
//! [`ClipInfo`]); and the CPU twin of the shader's blend between two baked frames
//! ([`Baked::sample`]). See the parent module for why and how well.

use glam::{Mat4, Quat, Vec3};

use super::{CrowdError, MAX_BAKED_BYTES};
use crate::anim::{Clip, Wrap};
use crate::mesh::blend::BlendMode;
use crate::mesh::dualquat::DualQuat;
use crate::rig::Rig;

/// One baked joint transform (`shaders/crowd.vert`'s `Key`, 32 bytes).
///
/// Rigid and linear: `a` is the rotation quaternion (x, y, z, w) and `b` the translation
/// (x, y, z) and the uniform scale (w): the transform p ↦ a·(b.w p)·a⁻¹ + b.xyz. Dual
/// quaternion: `a` the real part, `b` the dual part.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Key {
    /// Rigid and linear: the rotation quaternion (x, y, z, w); dual quaternion: the real part.
    pub a: [f32; 4],
    /// Rigid and linear: the translation (xyz) and the uniform scale (w); dual quaternion: the dual part.
    pub b: [f32; 4],
}
const _: () = assert!(std::mem::size_of::<Key>() == 32);

/// Where one clip lies in [`Baked::keys`] and [`Baked::spheres`] (`shaders/crowd.vert`'s and
/// `cull.comp`'s `ClipInfo`, 32 bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ClipInfo {
    /// The clip's first key in [`Baked::keys`].
    pub first_key: u32,
    /// Baked frames.
    pub frames: u32,
    /// The clip's first bounding sphere in [`Baked::spheres`].
    pub first_sphere: u32,
    /// Baked frames per second: the clip's own rate, or a multiple of it of at least
    /// [`MIN_BAKE_RATE`].
    pub rate: f32,
    /// Keys per frame: the skeleton's joints.
    pub joints: u32,
    /// To 32 bytes, std430's alignment of the struct.
    pub _pad: [u32; 3],
}
const _: () = assert!(std::mem::size_of::<ClipInfo>() == 32);

/// The lowest rate clips are baked at, frames per second. Blending two baked frames moves a
/// joint along the chord of its arc rather than the arc, an error that falls with the square
/// of the rate: a 30 fps clip baked as it is puts a swinging foot 1e-3 of the figure's height
/// off the CPU pose half-way between frames; baked at 120 fps, 1e-4. A 120 fps capture (CMU)
/// is baked at its own frames.
pub const MIN_BAKE_RATE: f64 = 120.0;

/// Every clip's skin transforms at every frame, computed once: what the baked path uploads.
#[derive(Clone, Debug, PartialEq)]
pub struct Baked {
    /// The blend mode the keys are for.
    pub mode: BlendMode,
    /// Keys per frame: the skeleton's joints.
    pub joints: usize,
    /// Where each clip lies in the keys and spheres.
    pub clips: Vec<ClipInfo>,
    /// Clip by clip, frame by frame, joint by joint.
    pub keys: Vec<Key>,
    /// Per clip and frame, a sphere (centre xyz, radius w) in the clip's mesh space holding the
    /// skinned figure at that frame *and up to the next*, every level of detail, as `mode`
    /// skins it: the culling pass's bounds.
    pub spheres: Vec<[f32; 4]>,
}

impl Baked {
    /// Bakes `clips` for `rig`'s mesh in `mode`: per frame the rig's palette
    /// (`world_from_joint`, rigid) or the palette times `joint_from_bind` (linear, dual
    /// quaternion), as [`Key`]s. Refuses a skin transform that is not a rotation and a
    /// translation (a sheared `--scale`? it is uniform; a dual quaternion cannot scale at all).
    /// `names` name the clips in errors. Without `keys` only the spheres and the clip table are
    /// made (all the palettes path needs: the culling's bounds). The spheres hold `rig`'s mesh;
    /// for coarser levels of detail drawn beside it, see [`Baked::with_levels`].
    pub fn new(
        rig: &Rig,
        clips: &[&Clip],
        names: &[String],
        mode: BlendMode,
        keys: bool,
    ) -> Result<Baked, CrowdError> {
        Baked::with_levels(rig, &[], clips, names, mode, keys)
    }

    /// [`Baked::new`] for a crowd drawn at several levels of detail: `rig` the finest, and
    /// `coarser` on the same skeleton and bind pose (the keys are `rig`'s and serve them all).
    /// Each frame's sphere holds every level's mesh, whichever the culling picks.
    pub fn with_levels(
        rig: &Rig,
        coarser: &[&Rig],
        clips: &[&Clip],
        names: &[String],
        mode: BlendMode,
        keys: bool,
    ) -> Result<Baked, CrowdError> {
        let levels: Vec<&Rig> = std::iter::once(rig)
            .chain(coarser.iter().copied())
            .collect();
        let joints = rig.joint_count();
        let mut out = Baked {
            mode,
            joints,
            clips: Vec::with_capacity(clips.len()),
            keys: Vec::new(),
            spheres: Vec::new(),
        };
        let mut palette = Vec::new();
        let mut linear = Vec::new();
        // Sub-steps per capture frame: enough for MIN_BAKE_RATE (a huge frame time is caught by
        // the size check below, before anything is allocated).
        let steps_of = |clip: &Clip| {
            let frame_time = clip.frame_time();
            if frame_time > 0.0 && clip.frame_count() > 1 {
                (MIN_BAKE_RATE * frame_time).ceil().clamp(1.0, 1e9) as usize
            } else {
                1
            }
        };
        // The whole size first: a clip too long to bake is refused before any allocation. The
        // spheres (16 bytes a baked frame) count too: they are made on either path.
        let mut total = 0u64;
        for (i, clip) in clips.iter().enumerate() {
            let frames = ((clip.frame_count().max(1) - 1) as u64)
                .saturating_mul(steps_of(clip) as u64)
                .saturating_add(1);
            let per_frame = if keys { joints as u64 * 32 + 16 } else { 16 };
            total = total.saturating_add(frames.saturating_mul(per_frame));
            if total > MAX_BAKED_BYTES {
                return Err(CrowdError::TooLongToBake {
                    file: names.get(i).cloned().unwrap_or_else(|| format!("clip {i}")),
                    frames,
                    joints,
                    bytes: total,
                });
            }
        }
        for clip in clips {
            let frame_time = clip.frame_time();
            let steps = steps_of(clip);
            let frames = (clip.frame_count().max(1) - 1) * steps + 1;
            let rate = if frame_time > 0.0 {
                steps as f64 / frame_time
            } else {
                0.0
            };
            out.clips.push(ClipInfo {
                first_key: out.keys.len() as u32,
                frames: frames as u32,
                first_sphere: out.spheres.len() as u32,
                rate: rate as f32,
                joints: joints as u32,
                _pad: [0; 3],
            });
            if keys {
                out.keys.reserve(frames * joints);
            }
            let mut spheres = Vec::with_capacity(frames);
            // POI 27: the bake, once per clip: every joint's skin transform at every baked frame,
            // as a rotation and a translation (or a dual quaternion), from the CPU's own pose.
            for f in 0..frames {
                if steps == 1 {
                    rig.clip_palette_at_frame(clip, f, &mut palette);
                } else {
                    let seconds = f as f64 / rate;
                    rig.clip_palette_at_time(clip, seconds, Wrap::Clamp, &mut palette);
                }
                // The culling's bounds: the box that holds every vertex as the crowd draws it
                // (the mode baked, four influences; every level), from the palette alone, and
                // the sphere round it. A box estimated from inside could leave out a hand that
                // shows, and the member would vanish with its hand in the picture.
                let (a, b) = sphere_box(&levels, &palette, mode);
                let centre = (a + b) * 0.5;
                spheres.push((centre, (b - a).length() * 0.5));
                if !keys {
                    continue;
                }
                let skin: &[Mat4] = match mode {
                    BlendMode::Rigid => &palette,
                    _ => {
                        rig.linear_palette(&palette, &mut linear);
                        &linear
                    }
                };
                for m in skin {
                    out.keys
                        .push(key_of(m, mode).map_err(|message| CrowdError::NotRigid {
                            mesh: rig.mesh_name().to_string(),
                            mode: mode.name(),
                            message,
                        })?);
                }
            }
            // Frame f's sphere must hold every time up to frame f + 1: the union of the two.
            for f in 0..frames {
                let (c0, r0) = spheres[f];
                let (c1, r1) = spheres[(f + 1).min(frames - 1)];
                let r = r0.max(r1) + (c1 - c0).length();
                out.spheres.push([c0.x, c0.y, c0.z, r]);
            }
        }
        Ok(out)
    }

    /// Bytes uploaded once: the keys, the spheres and the clip table.
    pub fn bytes(&self) -> u64 {
        (self.keys.len() * 32 + self.spheres.len() * 16 + self.clips.len() * 32) as u64
    }

    /// The baked frame position of `seconds` into `clip`, clamped to the clip, as the shader
    /// computes it: the frame below and the fraction towards the next.
    fn frames_around(&self, clip: usize, seconds: f32) -> (u32, u32, f32) {
        let info = self.clips[clip];
        let last = info.frames - 1;
        let f = (seconds * info.rate).clamp(0.0, last as f32);
        let f0 = (f.floor() as u32).min(last);
        (f0, (f0 + 1).min(last), f - f0 as f32)
    }

    /// Clip `clip`'s sphere at `seconds` (that of the baked frame below it).
    pub fn sphere(&self, clip: usize, seconds: f32) -> [f32; 4] {
        let (f0, _, _) = self.frames_around(clip, seconds);
        self.spheres[(self.clips[clip].first_sphere + f0) as usize]
    }

    /// The key of `joint` at `seconds` into `clip`, blended between the two baked frames around
    /// it as `shaders/crowd.vert` does (the CPU twin of the shader's `sample_key`). For dual
    /// quaternions the blend is not yet normalised (the shader normalises once, after the
    /// influences are blended too).
    pub fn sample(&self, clip: usize, seconds: f32, joint: usize) -> Key {
        let info = self.clips[clip];
        let (f0, f1, t) = self.frames_around(clip, seconds);
        let at = |f: u32| self.keys[(info.first_key + f * self.joints as u32) as usize + joint];
        let (k0, k1) = (at(f0), at(f1));
        let dot: f32 = (0..4).map(|i| k0.a[i] * k1.a[i]).sum();
        let s = if dot < 0.0 { -1.0 } else { 1.0 };
        let mut a = [0.0; 4];
        let mut b = [0.0; 4];
        for i in 0..4 {
            a[i] = k0.a[i] + (s * k1.a[i] - k0.a[i]) * t;
            b[i] = match self.mode {
                // The dual part follows the real part's sign.
                BlendMode::DualQuat => k0.b[i] + (s * k1.b[i] - k0.b[i]) * t,
                _ => k0.b[i] + (k1.b[i] - k0.b[i]) * t,
            };
        }
        if self.mode != BlendMode::DualQuat {
            let len = (a.iter().map(|x| x * x).sum::<f32>()).sqrt().max(1e-20);
            a.iter_mut().for_each(|x| *x /= len);
        }
        Key { a, b }
    }
}

/// The box that holds every level's mesh skinned in `mode` at the pose `palette` (a point at
/// the root for meshes without vertices: a sphere of radius 0 there).
fn sphere_box(levels: &[&Rig], palette: &[Mat4], mode: BlendMode) -> (Vec3, Vec3) {
    let boxes: Vec<(Vec3, Vec3)> = levels
        .iter()
        .filter_map(|r| r.skinned_box(palette, mode))
        .collect();
    if boxes.is_empty() {
        let root = palette.first().map_or(Vec3::ZERO, |m| m.w_axis.truncate());
        return (root, root);
    }
    boxes
        .iter()
        .fold(boxes[0], |(lo, hi), (a, b)| (lo.min(*a), hi.max(*b)))
}

/// A skin transform as a baked key: rotation, translation and (rigid, linear) uniform scale.
fn key_of(m: &Mat4, mode: BlendMode) -> Result<Key, String> {
    let (scale, rotation, translation) = m.to_scale_rotation_translation();
    let s = scale.x;
    // Uniform and not mirrored: anything else is not a rotation, a translation and a scale.
    if !(s.is_finite() && s > 0.0)
        || (scale.y - s).abs() > 1e-3 * s
        || (scale.z - s).abs() > 1e-3 * s
    {
        return Err(format!("a skin transform scales by {scale}"));
    }
    Ok(match mode {
        BlendMode::DualQuat => {
            if (s - 1.0).abs() > 1e-3 {
                return Err(format!("a skin transform scales by {s}"));
            }
            let d = DualQuat::from_rotation_translation(rotation, translation);
            Key {
                a: d.real,
                b: d.dual,
            }
        }
        _ => Key {
            a: rotation.to_array(),
            b: [translation.x, translation.y, translation.z, s],
        },
    })
}

impl Key {
    /// The rigid/linear key as a matrix.
    pub fn matrix(&self) -> Mat4 {
        let q = Quat::from_array(self.a);
        Mat4::from_scale_rotation_translation(
            Vec3::splat(self.b[3]),
            q,
            Vec3::new(self.b[0], self.b[1], self.b[2]),
        )
    }

    /// The dual quaternion key as a [`DualQuat`].
    pub fn dualquat(&self) -> DualQuat {
        DualQuat {
            real: self.a,
            dual: self.b,
        }
    }
}

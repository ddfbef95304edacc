//! Helpers for GPU tests (here and in engines that take this crate): a `log` logger that counts
//! warnings, and a small two-joint "arm" mesh whose answers are easy to compute by hand.
//!
//! Owns no Vulkan objects. Why a logger: gpu-allocator reports leaked allocations only through
//! `log::warn!` when the allocator is dropped, so a test without a logger would never see them.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use glam::{Mat4, Vec3};

use crate::mesh::SkinVertex;

/// Counts every `log` record at WARN or ERROR (and prints it to stderr).
pub struct CountingLogger {
    warnings: AtomicUsize,
    /// The text of every WARN and ERROR record, for tests that expect a particular one.
    texts: Mutex<Vec<String>>,
}

static LOGGER: CountingLogger = CountingLogger {
    warnings: AtomicUsize::new(0),
    texts: Mutex::new(Vec::new()),
};

impl CountingLogger {
    /// Installs the counter as the global logger (once per process; later calls reuse it) and
    /// returns it. INFO and below are printed only with `VKSKIN_LOG=info`.
    pub fn install() -> &'static CountingLogger {
        if log::set_logger(&LOGGER).is_ok() {
            let verbose = std::env::var("VKSKIN_LOG").is_ok_and(|v| v == "info");
            log::set_max_level(if verbose {
                log::LevelFilter::Info
            } else {
                log::LevelFilter::Warn
            });
        }
        &LOGGER
    }

    /// WARN + ERROR records so far, from any thread.
    pub fn warnings(&self) -> usize {
        self.warnings.load(Ordering::SeqCst)
    }

    /// How many WARN and ERROR records so far contain `needle`.
    pub fn count_containing(&self, needle: &str) -> usize {
        let texts = self.texts.lock().unwrap_or_else(|e| e.into_inner());
        texts.iter().filter(|t| t.contains(needle)).count()
    }
}

impl log::Log for CountingLogger {
    fn enabled(&self, metadata: &log::Metadata) -> bool {
        metadata.level() <= log::max_level()
    }

    fn log(&self, record: &log::Record) {
        if record.level() <= log::Level::Warn {
            self.warnings.fetch_add(1, Ordering::SeqCst);
            let mut texts = self.texts.lock().unwrap_or_else(|e| e.into_inner());
            texts.push(record.args().to_string());
        }
        if self.enabled(record.metadata()) {
            eprintln!("[{} {}] {}", record.level(), record.target(), record.args());
        }
    }

    fn flush(&self) {}
}

/// A box `min..max` as 8 vertices bound to `joint` (positions are taken as joint-space) and
/// 12 counter-clockwise-from-outside triangles, indices offset by `base`.
pub fn box_mesh(min: Vec3, max: Vec3, joint: u32, base: u32) -> (Vec<SkinVertex>, Vec<u32>) {
    let corner = |i: u32| {
        Vec3::new(
            if i & 1 == 0 { min.x } else { max.x },
            if i & 2 == 0 { min.y } else { max.y },
            if i & 4 == 0 { min.z } else { max.z },
        )
    };
    let vertices = (0..8)
        .map(|i| SkinVertex {
            position: corner(i).to_array(),
            joint,
        })
        .collect();
    // Each face as four corners going round; flipped where needed so the winding is
    // counter-clockwise seen from outside (the normal points away from the centre).
    let faces = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    let centre = (min + max) * 0.5;
    let mut indices = Vec::with_capacity(36);
    for mut f in faces {
        let (a, b, c) = (corner(f[0]), corner(f[1]), corner(f[2]));
        if (b - a).cross(c - a).dot(a - centre) < 0.0 {
            f.reverse();
        }
        indices.extend([f[0], f[1], f[2], f[0], f[2], f[3]].map(|i| i + base));
    }
    (vertices, indices)
}

/// A two-joint arm: an upper box (joint 0, from its joint's origin along +x, length 1) and a
/// forearm box (joint 1, likewise). Returns joint-space vertices and indices.
pub fn arm_mesh() -> (Vec<SkinVertex>, Vec<u32>) {
    let (lo, hi) = (Vec3::new(0.0, -0.15, -0.15), Vec3::new(1.0, 0.15, 0.15));
    let (mut v, mut i) = box_mesh(lo, hi, 0, 0);
    let (v1, i1) = box_mesh(
        lo * Vec3::new(1.0, 0.8, 0.8),
        hi * Vec3::new(0.9, 0.8, 0.8),
        1,
        8,
    );
    v.extend(v1);
    i.extend(i1);
    // One zero-area triangle (a corner used twice): its normal must be the zero vector on
    // the GPU as on the CPU, never NaN.
    i.extend([0, 1, 1]);
    (v, i)
}

/// The arm's world_from_joint matrices for an elbow bend of `elbow_degrees`: the shoulder sits
/// at (0, 1, 0) tilted 20° about z, the forearm starts at the end of the upper arm.
pub fn arm_pose(elbow_degrees: f32) -> Vec<Mat4> {
    let shoulder = Mat4::from_translation(Vec3::new(-0.5, 1.0, 0.0))
        * Mat4::from_rotation_z(20f32.to_radians())
        * Mat4::from_rotation_y(15f32.to_radians());
    let elbow = shoulder
        * Mat4::from_translation(Vec3::X)
        * Mat4::from_rotation_z(elbow_degrees.to_radians());
    vec![shoulder, elbow]
}

/// The CPU answer for a capture, from the CPU reference itself ([`crate::mesh::cpu_skin`]):
/// every corner's world position (`world_from_joint[joint] * position`) and every triangle's
/// flat normal (zero for a zero-area triangle).
pub fn cpu_reference(
    vertices: &[SkinVertex],
    indices: &[u32],
    joints: &[Mat4],
) -> (Vec<Vec3>, Vec<Vec3>) {
    let world = crate::mesh::cpu_skin::skin(vertices, joints);
    let corners: Vec<Vec3> = indices.iter().map(|&i| world[i as usize]).collect();
    let normals = corners
        .chunks_exact(3)
        .map(|t| crate::mesh::cpu_skin::face_normal(t[0], t[1], t[2]))
        .collect();
    (corners, normals)
}

/// For tests and examples: validation on in debug builds and whenever `VKSKIN_VALIDATION=1`
/// (`=0` turns it off). The library itself reads no environment variable
/// (`RendererOptions::validation` says); vkskin's program reads the same variable.
pub fn validation_from_env() -> bool {
    match std::env::var("VKSKIN_VALIDATION").as_deref() {
        Ok("1") => true,
        Ok("0") => false,
        _ => cfg!(debug_assertions),
    }
}

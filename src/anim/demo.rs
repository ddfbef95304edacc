//! A humanoid skeleton and a walk cycle written by code, so that vkskin can show something with
//! no file at all (`vkskin demo`, `vkskin demo-bvh`, and tests that must run without the shared
//! data).
//!
//! The rig is CMU-like: Y up, facing +Z, centimetres (about 175 tall), a T-pose rest pose, a
//! 6-channel root and 3-channel joints in `Zrotation Xrotation Yrotation` order. The motion is a
//! walk in place that loops cleanly: the last frame equals the first, so with [`Wrap::Loop`]
//! it plays forever without a jump.
//!
//! [`Wrap::Loop`]: super::Wrap::Loop

use std::f32::consts::TAU;
use std::fmt::Write;

/// (name, parent, offset) of every joint, parents first; `None` names an End Site.
const JOINTS: &[(Option<&str>, usize, [f32; 3])] = &[
    (Some("Hips"), usize::MAX, [0.0, 95.0, 0.0]),
    (Some("Spine"), 0, [0.0, 10.0, 0.0]),
    (Some("Chest"), 1, [0.0, 18.0, 0.0]),
    (Some("Neck"), 2, [0.0, 22.0, 0.0]),
    (Some("Head"), 3, [0.0, 9.0, 1.0]),
    (None, 4, [0.0, 20.0, 0.0]),
    (Some("LeftShoulder"), 2, [4.0, 18.0, 0.0]),
    (Some("LeftArm"), 6, [14.0, 0.0, 0.0]),
    (Some("LeftForeArm"), 7, [28.0, 0.0, 0.0]),
    (Some("LeftHand"), 8, [25.0, 0.0, 0.0]),
    (None, 9, [17.0, 0.0, 0.0]),
    (Some("RightShoulder"), 2, [-4.0, 18.0, 0.0]),
    (Some("RightArm"), 11, [-14.0, 0.0, 0.0]),
    (Some("RightForeArm"), 12, [-28.0, 0.0, 0.0]),
    (Some("RightHand"), 13, [-25.0, 0.0, 0.0]),
    (None, 14, [-17.0, 0.0, 0.0]),
    (Some("LeftUpLeg"), 0, [9.0, -4.0, 0.0]),
    (Some("LeftLeg"), 16, [0.0, -43.0, 0.0]),
    (Some("LeftFoot"), 17, [0.0, -42.0, 0.0]),
    (Some("LeftToe"), 18, [0.0, -6.0, 12.0]),
    (None, 19, [0.0, 0.0, 6.0]),
    (Some("RightUpLeg"), 0, [-9.0, -4.0, 0.0]),
    (Some("RightLeg"), 21, [0.0, -43.0, 0.0]),
    (Some("RightFoot"), 22, [0.0, -42.0, 0.0]),
    (Some("RightToe"), 23, [0.0, -6.0, 12.0]),
    (None, 24, [0.0, 0.0, 6.0]),
];

/// Frames per second of the demo clip.
pub const FPS: f32 = 30.0;
/// Seconds per walk cycle (two steps).
pub(crate) const CYCLE: f32 = 1.2;

/// The demo clip as BVH text: `cycles` walk cycles (0 is taken as 1), the last frame equal to
/// the first. About 19 kB per cycle: the caller limits `cycles` (`demo-bvh` allows 1000).
pub fn walk_bvh(cycles: u32) -> String {
    let mut s = String::from("HIERARCHY\n");
    write_joint(&mut s, 0, 0);
    let frames_per_cycle = (CYCLE * FPS).round() as u64;
    // In u64: 36 × u32::MAX does not fit a u32 (it wrapped to a 33-frame clip).
    let frames = frames_per_cycle * u64::from(cycles.max(1)) + 1;
    let _ = write!(
        s,
        "MOTION\nFrames: {frames}\nFrame Time: {:.7}\n",
        1.0 / FPS
    );
    for f in 0..frames {
        let phase = (f % frames_per_cycle) as f32 / frames_per_cycle as f32;
        let row = pose(phase);
        let line: Vec<String> = row.iter().map(|v| format!("{v:.4}")).collect();
        s += &line.join(" ");
        s += "\n";
    }
    s
}

fn write_joint(s: &mut String, index: usize, depth: usize) {
    let indent = "\t".repeat(depth);
    let (name, _, offset) = JOINTS[index];
    let [x, y, z] = offset;
    match name {
        Some(name) => {
            let keyword = if index == 0 { "ROOT" } else { "JOINT" };
            let channels = if index == 0 {
                "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"
            } else {
                "CHANNELS 3 Zrotation Xrotation Yrotation"
            };
            let _ = writeln!(
                s,
                "{indent}{keyword} {name}\n{indent}{{\n{indent}\tOFFSET {x:.4} {y:.4} {z:.4}\n{indent}\t{channels}"
            );
            for (child, &(_, parent, _)) in JOINTS.iter().enumerate() {
                if parent == index {
                    write_joint(s, child, depth + 1);
                }
            }
            let _ = writeln!(s, "{indent}}}");
        }
        None => {
            let _ = writeln!(
                s,
                "{indent}End Site\n{indent}{{\n{indent}\tOFFSET {x:.4} {y:.4} {z:.4}\n{indent}}}"
            );
        }
    }
}

/// One frame's channel values at `phase` (0..1) of the walk cycle, in hierarchy order.
fn pose(phase: f32) -> Vec<f32> {
    let a = phase * TAU; // left leg forward at a = π/2
    let swing = a.sin();
    let other = (a + std::f32::consts::PI).sin();
    // Knees bend while the leg swings forward (the second half of each leg's cycle).
    let knee = |p: f32| 8.0 + 45.0 * ((p + 0.25 * TAU).sin().max(0.0)).powi(2);
    let mut root = [0.0f32; 6];
    root[1] = -2.0 + 2.0 * (2.0 * a).cos(); // bob twice per cycle (Yposition, added to OFFSET)
    root[3] = 2.5 * swing; // sway (Zrotation)
    root[5] = 6.0 * swing; // hip twist (Yrotation)
    let mut out = root.to_vec();
    // (Zrotation, Xrotation, Yrotation) of every other joint, in the order the file lists them.
    for index in file_order().into_iter().skip(1) {
        let r = match JOINTS[index].0.unwrap_or_default() {
            "Spine" => [0.0, 3.0, -3.0 * swing],
            "Chest" => [-1.5 * swing, 2.0, -4.0 * swing],
            "Neck" => [0.0, -2.0, 2.0 * swing],
            "Head" => [1.0 * swing, -3.0, 3.0 * swing],
            // Arms hang from the T-pose (about Z) and swing against the legs (about Y).
            "LeftArm" => [-72.0, 0.0, -22.0 * other],
            "RightArm" => [72.0, 0.0, -22.0 * swing],
            "LeftForeArm" => [0.0, 0.0, -(18.0 + 12.0 * other.max(0.0))],
            "RightForeArm" => [0.0, 0.0, 18.0 + 12.0 * swing.max(0.0)],
            // Thighs swing about X (a negative X rotation lifts a +Z-facing leg forward).
            "LeftUpLeg" => [0.0, -28.0 * swing, 0.0],
            "RightUpLeg" => [0.0, -28.0 * other, 0.0],
            "LeftLeg" => [0.0, knee(a), 0.0],
            "RightLeg" => [0.0, knee(a + std::f32::consts::PI), 0.0],
            "LeftFoot" => [0.0, -10.0 * (a + 0.5).sin(), 0.0],
            "RightFoot" => [0.0, -10.0 * (a + 0.5 + std::f32::consts::PI).sin(), 0.0],
            _ => [0.0, 0.0, 0.0],
        };
        out.extend_from_slice(&r);
    }
    out
}

/// Indices of the named joints of [`JOINTS`] in the order [`write_joint`] writes them
/// (depth first, children in table order): the order of the motion channels.
fn file_order() -> Vec<usize> {
    fn visit(index: usize, out: &mut Vec<usize>) {
        out.push(index);
        for (child, &(name, parent, _)) in JOINTS.iter().enumerate() {
            if parent == index && name.is_some() {
                visit(child, out);
            }
        }
    }
    let mut order = Vec::new();
    visit(0, &mut order);
    order
}

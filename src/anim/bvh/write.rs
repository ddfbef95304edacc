//! Writing a skeleton and its motion as BVH text: what `vkskin retarget` leaves, for any tool.

use std::fmt::Write;

use super::Motion;
use crate::anim::Skeleton;

/// The BVH text of `skeleton` and `motion`.
///
/// Numbers are written in Rust's shortest form that reads back to the same `f32`, so the file
/// holds exactly the values in memory. A root's position channels are written as absolute
/// places with the root's OFFSET as zero, the way the CMU files are: then a reader that adds
/// the channels to the OFFSET and one that lets them replace it place the figure alike. A joint
/// with no child and no End Site gets an End Site at its own place (some readers want every
/// chain to end in one).
pub fn write(skeleton: &Skeleton, motion: &Motion) -> String {
    let mut s = String::from("HIERARCHY\n");
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); skeleton.len()];
    for (i, j) in skeleton.joints.iter().enumerate() {
        if let Some(p) = j.parent {
            children[p].push(i);
        }
    }
    let mut ends: Vec<Vec<glam::Vec3>> = vec![Vec::new(); skeleton.len()];
    for e in &skeleton.end_sites {
        ends[e.parent].push(e.offset);
    }
    // The joints in file order must be the motion's channel order: a depth-first walk over
    // parents-first joints visits them in index order when each joint's children follow it
    // directly; otherwise the rows are written in the visiting order.
    let mut order = Vec::with_capacity(skeleton.len());
    for root in skeleton.roots() {
        write_joint(&mut s, skeleton, &children, &ends, root, 0, &mut order);
    }
    let _ = write!(
        s,
        "MOTION\nFrames: {}\nFrame Time: {}\n",
        motion.frame_count, motion.frame_time
    );
    let mut line = String::new();
    for f in 0..motion.frame_count {
        let row = motion.row(f);
        line.clear();
        for &j in &order {
            let joint = &skeleton.joints[j];
            for k in 0..joint.channels.len() {
                let v = row[joint.channel_start + k];
                if !line.is_empty() {
                    line.push(' ');
                }
                let _ = write!(line, "{v}");
            }
        }
        s += &line;
        s.push('\n');
    }
    s
}

fn write_joint(
    s: &mut String,
    skeleton: &Skeleton,
    children: &[Vec<usize>],
    ends: &[Vec<glam::Vec3>],
    j: usize,
    depth: usize,
    order: &mut Vec<usize>,
) {
    order.push(j);
    let joint = &skeleton.joints[j];
    let indent = "\t".repeat(depth);
    let keyword = if joint.parent.is_none() {
        "ROOT"
    } else {
        "JOINT"
    };
    let offset = if joint.parent.is_none() {
        glam::Vec3::ZERO
    } else {
        joint.offset
    };
    let channels: Vec<&str> = joint.channels.iter().map(|c| c.name()).collect();
    let _ = writeln!(
        s,
        "{indent}{keyword} {}\n{indent}{{\n{indent}\tOFFSET {} {} {}\n{indent}\tCHANNELS {} {}",
        written_name(&joint.name),
        offset.x,
        offset.y,
        offset.z,
        channels.len(),
        channels.join(" ")
    );
    for &c in &children[j] {
        write_joint(s, skeleton, children, ends, c, depth + 1, order);
    }
    let tips: &[glam::Vec3] = if children[j].is_empty() && ends[j].is_empty() {
        &[glam::Vec3::ZERO]
    } else {
        &ends[j]
    };
    for tip in tips {
        let _ = writeln!(
            s,
            "{indent}\tEnd Site\n{indent}\t{{\n{indent}\t\tOFFSET {} {} {}\n{indent}\t}}",
            tip.x, tip.y, tip.z
        );
    }
    let _ = writeln!(s, "{indent}}}");
}

/// A joint name as a BVH line can hold it: the reader takes the rest of the line, so inner
/// spaces stay ("Bip01 L Thigh"), but a line break, a tab, a brace or another control
/// character would end or break the structure; each becomes `_`. An empty name becomes
/// `joint`.
pub(crate) fn written_name(name: &str) -> String {
    let name: String = name
        .trim()
        .chars()
        .map(|c| {
            if c.is_control() || c == '{' || c == '}' {
                '_'
            } else {
                c
            }
        })
        .collect();
    if name.is_empty() {
        "joint".to_string()
    } else {
        name
    }
}

//! CPU skinning + flat normals, in nanoseconds per vertex per frame: the seed's CPU path, which
//! the GPU path is measured against. Mannequins of 10k, 100k and 1M vertices around a stick
//! figure, bound by groups, posed by a fresh set of joint matrices each frame.
//!
//! Then the three skinning modes' CPU references side by side at ~100k vertices (positions
//! only, the palette built per frame included): rigid (joint-space vertices, one matrix), linear
//! blend and dual quaternions (bind-space vertices, four influences each, from the four nearest
//! bones' inverse distances: every vertex pays for all four slots, as the shader does).
//!
//! `cargo bench --bench cpu_skin`

use std::time::{Duration, Instant};

use glam::{Mat4, Quat, Vec3};
use vkskin::anim::{EndSite, Joint, Skeleton};
use vkskin::mesh::bind::{bind, segments, BindSource};
use vkskin::mesh::blend::{
    joint_from_bind, linear_palette_into, prepare_blend, skin_linear_into, BlendMode,
};
use vkskin::mesh::cpu_skin::{flat_normals_into, prepare, skin_into};
use vkskin::mesh::dualquat::{dualquat_palette_into, skin_dualquat_into};
use vkskin::mesh::{mannequin, VertexWeights};

fn joint(name: &str, parent: Option<usize>, x: f32, y: f32) -> Joint {
    Joint {
        name: name.into(),
        parent,
        offset: Vec3::new(x, y, 0.0),
        channels: Vec::new(),
        channel_start: 0,
        line: 0,
    }
}

fn figure() -> Skeleton {
    let joints = vec![
        joint("hips", None, 0.0, 9.0),
        joint("l_thigh", Some(0), 1.0, 0.0),
        joint("l_shin", Some(1), 0.0, -4.0),
        joint("r_thigh", Some(0), -1.0, 0.0),
        joint("r_shin", Some(3), 0.0, -4.0),
        joint("spine", Some(0), 0.0, 3.0),
        joint("neck", Some(5), 0.0, 3.0),
        joint("l_arm", Some(5), 2.0, 2.5),
        joint("l_fore", Some(7), 2.5, 0.0),
        joint("r_arm", Some(5), -2.0, 2.5),
        joint("r_fore", Some(9), -2.5, 0.0),
    ];
    let end = |parent, x, y| EndSite {
        parent,
        offset: Vec3::new(x, y, 0.0),
    };
    Skeleton {
        joints,
        end_sites: vec![
            end(2, 0.0, -4.5),
            end(4, 0.0, -4.5),
            end(6, 0.0, 2.0),
            end(8, 2.5, 0.0),
            end(10, -2.5, 0.0),
        ],
    }
}

/// A new pose each frame (as the renderer would write it).
fn pose(rest: &[Mat4], frame: u64) -> Vec<Mat4> {
    let angle = frame as f32 * 0.01;
    rest.iter()
        .map(|m| *m * Mat4::from_quat(Quat::from_rotation_z(angle)))
        .collect()
}

/// Up to four influences per vertex: the joints of the four nearest bones, by inverse distance.
fn smooth_weights(positions: &[Vec3], sk: &Skeleton, rest: &[Mat4]) -> Vec<VertexWeights> {
    let segs = segments(sk, rest);
    positions
        .iter()
        .map(|&p| {
            let mut d: Vec<(u32, f32)> = segs
                .iter()
                .map(|s| (s.joint, 1.0 / (s.distance_squared(p).sqrt() + 1e-3)))
                .collect();
            d.sort_by(|a, b| b.1.total_cmp(&a.1));
            VertexWeights::from_influences(&d[..4]).expect("positive weights")
        })
        .collect()
}

fn blend_modes(sk: &Skeleton, rest: &[Mat4]) {
    let mesh = mannequin::build(sk, 200_000);
    let binding = bind(&mesh, sk, rest, &BindSource::Groups).expect("mannequin groups");
    let rigid = prepare(&mesh, &binding.vertex_joint, rest);
    let weights = smooth_weights(&mesh.positions, sk, rest);
    let blended = prepare_blend(&mesh.positions, &weights).expect("few joints");
    let bind_inv = joint_from_bind(rest);
    println!(
        "cpu_skin: the three modes, {} vertices, positions only, palette included, one thread",
        rigid.len()
    );
    let mut per_mode = Vec::new();
    for mode in BlendMode::ALL {
        let (mut positions, mut palette, mut dq) = (Vec::new(), Vec::new(), Vec::new());
        let (mut frames, mut spent) = (0u64, Duration::ZERO);
        while spent < Duration::from_millis(700) || frames < 3 {
            let world = pose(rest, frames);
            let start = Instant::now();
            match mode {
                BlendMode::Rigid => skin_into(&rigid, &world, &mut positions),
                BlendMode::Linear => {
                    linear_palette_into(&world, &bind_inv, &mut palette);
                    skin_linear_into(&blended, &palette, &mut positions);
                }
                BlendMode::DualQuat => {
                    linear_palette_into(&world, &bind_inv, &mut palette);
                    dualquat_palette_into(&palette, &mut dq);
                    skin_dualquat_into(&blended, &dq, &mut positions);
                }
            }
            spent += start.elapsed();
            std::hint::black_box(&positions);
            frames += 1;
        }
        let ms = spent.as_secs_f64() * 1e3 / frames as f64;
        per_mode.push(ms);
        println!(
            "{:>9}: {:6.2} ns per vertex per frame ({ms:.3} ms per frame, {frames} frames)",
            mode.name(),
            ms * 1e6 / rigid.len() as f64
        );
    }
    println!(
        "linear / rigid {:.2}x, dualquat / linear {:.2}x",
        per_mode[1] / per_mode[0],
        per_mode[2] / per_mode[1]
    );
}

fn main() {
    let sk = figure();
    let rest = sk.rest_world();
    println!("cpu_skin: skin + flat normals, one thread");
    for target_vertices in [10_000usize, 100_000, 1_000_000] {
        // Surface nets gives about two triangles per vertex.
        let mesh = mannequin::build(&sk, target_vertices * 2);
        let binding = bind(&mesh, &sk, &rest, &BindSource::Groups).expect("mannequin groups");
        let verts = prepare(&mesh, &binding.vertex_joint, &rest);
        let (mut positions, mut normals) = (Vec::new(), Vec::new());
        let mut frames = 0u64;
        let mut spent = Duration::ZERO;
        while spent < Duration::from_millis(700) || frames < 3 {
            // A new pose each frame (as the renderer would write it), outside the timing.
            let angle = frames as f32 * 0.01;
            let world: Vec<Mat4> = rest
                .iter()
                .map(|m| *m * Mat4::from_quat(Quat::from_rotation_z(angle)))
                .collect();
            let start = Instant::now();
            skin_into(&verts, &world, &mut positions);
            flat_normals_into(&positions, &mesh.triangles, &mut normals);
            spent += start.elapsed();
            std::hint::black_box((&positions, &normals));
            frames += 1;
        }
        let ns = spent.as_nanos() as f64 / (frames as f64 * verts.len() as f64);
        println!(
            "{:>9} vertices {:>9} triangles: {ns:6.2} ns per vertex per frame ({:.3} ms per frame, {frames} frames)",
            verts.len(),
            mesh.triangles.len(),
            spent.as_secs_f64() * 1e3 / frames as f64
        );
    }
    blend_modes(&sk, &rest);
}

//! The mannequin: one closed surface, about the asked-for triangle count, groups that `groups`
//! binding reads back; on every shared BVH; and, posed by the CMU walk through the CPU
//! reference, consistent with joint positions from an independent implementation (three.js).

mod common;

use std::collections::HashMap;

use glam::{Mat4, Vec3};
use vkskin::anim::{Clip, EndSite, Joint, Skeleton, TranslationMode};
use vkskin::mesh::bind::{bind, segments, Alignment, BindSource, Source};
use vkskin::mesh::cpu_skin::{prepare, skin};
use vkskin::mesh::{mannequin, Mesh};

/// Every directed edge is matched by its reverse exactly as often: closed and consistently
/// wound. Returns the number of connected components.
fn check_closed(mesh: &Mesh) -> usize {
    let mut edges: HashMap<(u32, u32), i32> = HashMap::new();
    for t in &mesh.triangles {
        for k in 0..3 {
            *edges.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
        }
    }
    for (&(a, b), &n) in &edges {
        assert_eq!(
            edges.get(&(b, a)).copied().unwrap_or(0),
            n,
            "open edge {a}-{b}"
        );
    }
    let mut parent: Vec<u32> = (0..mesh.positions.len() as u32).collect();
    fn find(p: &mut [u32], mut x: u32) -> u32 {
        while p[x as usize] != x {
            p[x as usize] = p[p[x as usize] as usize];
            x = p[x as usize];
        }
        x
    }
    for t in &mesh.triangles {
        let a = find(&mut parent, t[0]);
        for &v in &t[1..] {
            let b = find(&mut parent, v);
            parent[b as usize] = a;
        }
    }
    let mut roots: Vec<u32> = (0..mesh.positions.len() as u32)
        .map(|v| find(&mut parent, v))
        .collect();
    roots.sort();
    roots.dedup();
    roots.len()
}

fn joint(name: &str, parent: Option<usize>, offset: Vec3) -> Joint {
    Joint {
        name: name.into(),
        parent,
        offset,
        channels: Vec::new(),
        channel_start: 0,
        line: 0,
    }
}

/// A stick figure: hips, two legs, a spine, a head, two arms, with a zero-length joint.
fn stick_figure() -> Skeleton {
    let j = |n: &str, p: usize, x: f32, y: f32| joint(n, Some(p), Vec3::new(x, y, 0.0));
    let joints = vec![
        joint("hips", None, Vec3::new(0.0, 9.0, 0.0)),
        j("l_thigh", 0, 1.0, 0.0),
        j("l_shin", 1, 0.0, -4.0),
        j("r_thigh", 0, -1.0, 0.0),
        j("r_shin", 3, 0.0, -4.0),
        j("spine", 0, 0.0, 3.0),
        j("neck", 5, 0.0, 3.0),
        j("neck_twist", 6, 0.0, 0.0),
        j("l_arm", 5, 2.0, 2.5),
        j("r_arm", 5, -2.0, 2.5),
    ];
    let end = |parent: usize, x: f32, y: f32| EndSite {
        parent,
        offset: Vec3::new(x, y, 0.0),
    };
    Skeleton {
        joints,
        end_sites: vec![
            end(2, 0.0, -4.5),
            end(4, 0.0, -4.5),
            end(7, 0.0, 2.0),
            end(8, 5.0, 0.0),
            end(9, -5.0, 0.0),
        ],
    }
}

#[test]
fn a_stick_figure_gets_one_closed_grouped_surface() {
    let sk = stick_figure();
    let mesh = mannequin::build(&sk, mannequin::DEFAULT_TRIANGLES);
    assert_eq!(check_closed(&mesh), 1);
    let n = mesh.triangles.len() as f32;
    let want = mannequin::DEFAULT_TRIANGLES as f32;
    assert!((n / want - 1.0).abs() < 0.3, "{n} triangles for {want}");
    assert!(mesh.groups.iter().all(|g| sk.find(g).is_some()));
    // The mannequin reads back through `groups`, and encloses every bone.
    let rw = sk.rest_world();
    let b = bind(&mesh, &sk, &rw, &BindSource::Auto).unwrap();
    assert_eq!(b.source, Source::Groups);
    let (lo, hi) = mesh.bounds();
    // Feet at y = 0.5, fingertips at x = ±7: End Sites are where the surface ends.
    assert!(
        (lo.y - 0.5).abs() < 0.1 && hi.y > 16.5 && (hi.x - 7.0).abs() < 0.1,
        "{lo} {hi}"
    );
    // Left-right symmetric skeleton, symmetric grid: symmetric bounds.
    assert!((lo.x + hi.x).abs() < 1e-3, "{lo} {hi}");
    // Thicker at the torso than at the wrist: count vertices near each bone's middle.
    let near = |p: Vec3| {
        mesh.positions
            .iter()
            .map(|q| (*q - p).length())
            .fold(f32::INFINITY, f32::min)
    };
    let torso = near(Vec3::new(0.0, 10.5, 0.0));
    let wrist = near(Vec3::new(6.5, 14.5, 0.0));
    assert!(torso > 2.0 * wrist, "torso {torso}, wrist {wrist}");
}

#[test]
fn detail_raises_the_triangle_count() {
    let sk = stick_figure();
    let mesh = mannequin::build(&sk, 200_000);
    let n = mesh.triangles.len() as f32;
    assert!((n / 200_000.0 - 1.0).abs() < 0.3, "{n}");
    assert_eq!(check_closed(&mesh), 1);
}

#[test]
fn every_shared_bvh_gets_a_mannequin() {
    let Some(assets) = common::assets("mannequins of every BVH") else {
        return;
    };
    for path in common::asset_bvhs(&assets) {
        let bvh = vkskin::anim::bvh::load(&path).unwrap();
        let sk = &bvh.skeleton;
        let m = Alignment::default().mesh_from_bvh(sk, None);
        let start = std::time::Instant::now();
        let mesh = mannequin::build_in(sk, m, mannequin::DEFAULT_TRIANGLES);
        let took = start.elapsed();
        let name = path.file_name().unwrap().to_string_lossy();
        let components = check_closed(&mesh);
        let n = mesh.triangles.len();
        eprintln!("{name}: {n} triangles, {components} components, {took:?}");
        assert!(components <= 3, "{name}: {components} pieces");
        assert!((14_000..=26_000).contains(&n), "{name}: {n} triangles");
        // Y-up: taller than deep, and the skin stays near the skeleton (no blob far off).
        let (lo, hi) = mesh.bounds();
        let mut pts: Vec<Vec3> = sk
            .rest_world()
            .iter()
            .map(|w| (m * *w).w_axis.truncate())
            .collect();
        pts.extend(
            sk.end_site_positions(&sk.rest_world().iter().map(|w| m * *w).collect::<Vec<_>>()),
        );
        let (slo, shi) = vkskin::mesh::obj::bounds(&pts);
        let grow = (shi - slo).max_element() * 0.1;
        assert!(
            lo.cmpge(slo - grow).all() && hi.cmple(shi + grow).all(),
            "{name}: mesh {lo}..{hi}, skeleton {slo}..{shi}"
        );
        let rw: Vec<Mat4> = sk.rest_world().iter().map(|w| m * *w).collect();
        let b = bind(&mesh, sk, &rw, &BindSource::Auto).unwrap();
        assert_eq!(b.source, Source::Groups, "{name}");
    }
}

/// The CMU walk: our joint matrices reproduce three.js's joint positions, and the skinned
/// mannequin moves rigidly with them: each vertex keeps its rest distance to its joint's bones
/// when those bones are drawn between the reference positions.
#[test]
fn walk_mannequin_agrees_with_the_reference_joints() {
    let Some(assets) = common::assets("walk against reference") else {
        return;
    };
    let bvh = vkskin::anim::bvh::load(&assets.join("bvh/pybvh__cmu_12_01_walk.bvh")).unwrap();
    let clip = Clip::new(bvh, TranslationMode::Auto);
    let reference: serde_json::Value = serde_json::from_slice(
        &std::fs::read(assets.join("reference/pybvh__cmu_12_01_walk.json")).unwrap(),
    )
    .unwrap();
    let sk = &clip.skeleton;
    // The reference is in the file's own axes (Y-up already): no alignment.
    let m = Mat4::IDENTITY;
    let mesh = mannequin::build_in(sk, m, mannequin::DEFAULT_TRIANGLES);
    let rw = sk.rest_world();
    let b = bind(&mesh, sk, &rw, &BindSource::Auto).unwrap();
    let verts = prepare(&mesh, &b.vertex_joint, &rw);
    let size = mesh.size();

    // Child bones only (End Sites are not in the reference).
    let children: Vec<Vec<usize>> = (0..sk.len()).map(|j| sk.children(j).collect()).collect();
    let dist = |p: Vec3, a: Vec3, c: Vec3| {
        vkskin::mesh::bind::Segment {
            joint: 0,
            head: a,
            tail: c,
        }
        .distance_squared(p)
        .sqrt()
    };
    let rest_pos: Vec<Vec3> = rw.iter().map(|w| w.w_axis.truncate()).collect();
    let _ = segments(sk, &rw);

    let frames = reference["frames"].as_object().unwrap();
    assert!(frames.len() >= 4);
    let mut world = Vec::new();
    for (key, rows) in frames {
        let f: usize = key.parse().unwrap();
        let refpos: Vec<Vec3> = rows
            .as_array()
            .unwrap()
            .iter()
            .map(|r| {
                let v: Vec<f32> = r
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap() as f32)
                    .collect();
                Vec3::new(v[0], v[1], v[2])
            })
            .collect();
        clip.world_at_frame(f, &mut world);
        for (j, w) in world.iter().enumerate() {
            let d = (w.w_axis.truncate() - refpos[j]).length();
            assert!(
                d < 1e-4 * size,
                "frame {f} joint {}: off by {d}",
                sk.joints[j].name
            );
        }
        let posed = skin(&verts, &world);
        let mut checked = 0;
        for (v, (&p, &j)) in posed.iter().zip(&b.vertex_joint).enumerate() {
            let j = j as usize;
            for &c in &children[j] {
                let before = dist(mesh.positions[v], rest_pos[j], rest_pos[c]);
                let after = dist(p, refpos[j], refpos[c]);
                assert!(
                    (before - after).abs() < 1e-4 * size,
                    "frame {f} vertex {v}: {before} from its bone at rest, {after} posed"
                );
                checked += 1;
            }
        }
        assert!(checked > mesh.positions.len() / 2, "{checked}");
    }
}

#[test]
#[ignore]
fn zz_debug_dump() {
    let f = std::env::var("F").unwrap();
    let bvh = vkskin::anim::bvh::load(std::path::Path::new(&f)).unwrap();
    let sk = &bvh.skeleton;
    let m = Alignment::default().mesh_from_bvh(sk, None);
    let (lo, hi) = vkskin::mesh::obj::bounds(&vkskin::mesh::bind::rest_points(sk, m));
    let size = (hi - lo).max_element();
    eprintln!("size {size}");
    for c in mannequin::cones(sk, m) {
        let s = |v: Vec3| format!("({:.3} {:.3} {:.3})", v.x / size, v.y / size, v.z / size);
        eprintln!(
            "{:>16} {} -> {} len {:.3} r {:.4} {:.4}",
            sk.joints[c.joint as usize].name,
            s(c.a),
            s(c.b),
            (c.b - c.a).length() / size,
            c.r0 / size,
            c.r1 / size
        );
    }
}

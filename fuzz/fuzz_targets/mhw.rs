//! The `.mhw` weight-file reader, and binding its weights to a small skeleton and mesh: any
//! bytes must give a binding or an error, never a panic.
#![no_main]

use glam::Vec3;
use libfuzzer_sys::fuzz_target;
use vkskin::anim::{Joint, Skeleton};
use vkskin::mesh::{bind, obj};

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

fuzz_target!(|data: &[u8]| {
    let Ok(weights) = bind::parse_mhw(data, "fuzz.mhw") else {
        return;
    };
    let skeleton = Skeleton {
        joints: vec![
            joint("root", None, Vec3::ZERO),
            joint("spine", Some(0), Vec3::new(0.0, 1.0, 0.0)),
            joint("head", Some(1), Vec3::new(0.0, 1.0, 0.0)),
        ],
        ..Default::default()
    };
    let mesh = obj::parse(
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 2 0\nf 1 2 3\nf 2 3 4\n",
        "fuzz.obj",
    )
    .expect("a fixed, valid mesh");
    let rest = skeleton.rest_world();
    let _ = bind::by_weights(&mesh, &skeleton, &rest, &weights, "fuzz.mhw");
});

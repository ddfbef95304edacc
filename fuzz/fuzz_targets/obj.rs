//! The OBJ reader: any bytes (read as the loader reads a file, lossily as UTF-8) must give a
//! mesh whose every index is in range and whose every flat normal is finite, or an error —
//! never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use vkskin::mesh::{cpu_skin, obj};

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Ok(mesh) = obj::parse(&text, "fuzz.obj") {
        let n = mesh.positions.len() as u32;
        assert!(mesh.triangles.iter().flatten().all(|&i| i < n));
        assert_eq!(mesh.triangles.len(), mesh.triangle_group.len());
        for t in 0..mesh.triangles.len() {
            let _ = mesh.group_of(t);
        }
        // What is written reads back the same.
        let back = obj::parse(&obj::to_obj_text(&mesh, &mesh.positions, None), "back.obj")
            .expect("vkskin's own OBJ output parses");
        assert_eq!(back.triangles, mesh.triangles);
        // Every coordinate is finite (the reader refuses others), so every flat normal is:
        // a unit vector or the zero normal of a degenerate triangle, at any size (issue 19: a
        // triangle with legs of 1e20 got `vn 0 0 NaN`).
        for n in cpu_skin::flat_normals(&mesh.positions, &mesh.triangles) {
            assert!(n.is_finite(), "a normal {n} from finite corners");
            let l = n.length();
            assert!(l == 0.0 || (l - 1.0).abs() < 1e-3, "a normal of length {l}");
        }
    }
});

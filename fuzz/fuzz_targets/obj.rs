//! The OBJ reader: any bytes (read as the loader reads a file, lossily as UTF-8) must give a
//! mesh whose every index is in range, or an error — never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use vkskin::mesh::obj;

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
    }
});

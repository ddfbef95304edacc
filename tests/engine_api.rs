//! The README's "The API an engine uses" is a list a test can hold to: every item it names is
//! public at that path (this file imports each one, so a rename or a `pub(crate)` fails the
//! build), the list here and the README's are the same, and it stays within the goal of
//! at most 60 items. (`scripts/api_count.sh` counts the whole public surface and its
//! undocumented items; CI builds the docs with warnings as errors.)

/// Imports every item (a compile-time check that it is public there) and lists their paths.
macro_rules! engine_api {
    ($($first:ident $(:: $rest:ident)*),* $(,)?) => {
        #[allow(unused_imports)]
        mod imports {
            $(use vkskin::$first $(:: $rest)* as _;)*
        }
        const ITEMS: &[&str] = &[$(concat!(stringify!($first) $(, "::", stringify!($rest))*)),*];
    };
}

engine_api! {
    anim::bvh::load, anim::bvh::parse, anim::Bvh, anim::BvhError, anim::Clip, anim::Wrap,
    anim::TranslationMode,
    rig::Rig, rig::RigOptions, rig::RigError, rig::RigWarning,
    character::load, character::Character, character::CharacterOptions, character::CharacterError,
    mesh::SkinVertex, mesh::BlendVertex, mesh::blend::BlendMode, mesh::dualquat::DualQuat,
    mesh::Mesh, mesh::obj::load, mesh::BindSource, mesh::MeshError, mesh::heat::HeatError,
    skin::Pose, skin::SkinPalette, skin::SkinInputs, skin::Attribute, skin::AttributeFormat,
    skin::SKINNING_GLSL,
    retarget::onto, retarget::RetargetOptions, retarget::RetargetError,
    export::export_glb, export::ExportOptions, export::Keys, export::ExportError,
    crowd::CrowdRig, crowd::CrowdOptions, crowd::CrowdPath, crowd::CrowdError,
    output::AtomicFile, output::remove_temporaries_on_signal, input::set_max_input_bytes,
    gpu::SkinPass, gpu::PassDevice, gpu::PassOptions, gpu::DeviceFeatures, gpu::DepthConvention,
    gpu::Shading, gpu::View, gpu::Lighting, gpu::NormalMode, gpu::Error,
    gpu::Renderer, gpu::RendererOptions, gpu::Camera, gpu::crowd::CrowdPass,
    ash, gpu_allocator,
}

/// The backticked paths of the README's "### The API an engine uses" list.
fn readme_items() -> Vec<String> {
    let readme = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md"))
        .expect("README.md");
    let start = readme
        .find("### The API an engine uses")
        .expect("README has the engine API list");
    let section = &readme[start..];
    let end = section[4..].find("\n#").map_or(section.len(), |e| e + 4);
    let mut items = Vec::new();
    for line in section[..end].lines() {
        let line = line.trim_start();
        if !(line.starts_with("- ") || !items.is_empty() && !line.is_empty()) {
            continue;
        }
        for span in line.split('`').skip(1).step_by(2) {
            let path = span.strip_prefix("vkskin::").unwrap_or(span);
            let is_path = path.contains("::") || path == "ash" || path == "gpu_allocator";
            if is_path
                && path
                    .chars()
                    .all(|c| c.is_alphanumeric() || c == '_' || c == ':')
            {
                items.push(path.to_string());
            }
        }
    }
    items
}

#[test]
fn the_readme_lists_exactly_the_items_imported_here() {
    let mut readme = readme_items();
    let mut here: Vec<String> = ITEMS.iter().map(|s| s.to_string()).collect();
    readme.sort();
    here.sort();
    assert_eq!(
        readme, here,
        "README's engine API list against this file's imports"
    );
}

#[test]
fn the_engine_api_is_at_most_sixty_items() {
    assert!(ITEMS.len() <= 60, "{} items", ITEMS.len());
}

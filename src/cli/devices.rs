//! `vkskin devices`: every Vulkan device the loader sees, and what vkskin can do with it.
//!
//! One line per device: the index `--device` takes, the name, the type, the Vulkan version, and
//! whether it has `geometryShader` (flat normals from `shaders/flat.geom`; else the derivative
//! path) and `transformFeedback` (the GPU capture behind `vkskin skin --gpu`). The device the
//! automatic choice would take (discrete, then integrated, then CPU) is marked `*`.

#[derive(clap::Args)]
pub struct Args {}

pub fn run(_args: Args) -> Result<(), super::Error> {
    let devices = vkskin::gpu::list_devices()?;
    if devices.is_empty() {
        return Err(vkskin::gpu::Error::NoDevice(String::new()).into());
    }
    let chosen = vkskin::gpu::context::automatic_choice(&devices);
    let yes_no = |b: bool| if b { "yes" } else { "no" };
    for d in &devices {
        let (major, minor, patch) = d.api_version;
        outln!(
            "{}{} {}  type: {}  Vulkan {major}.{minor}.{patch}  geometryShader: {}  \
             transformFeedback: {}{}",
            if Some(d.index) == chosen { "*" } else { " " },
            d.index,
            d.name,
            d.type_name(),
            yes_no(d.geometry_shader),
            yes_no(d.transform_feedback),
            d.problem
                .as_ref()
                .map(|p| format!("  (unusable: {p})"))
                .unwrap_or_default(),
        )?;
    }
    outln!("(* = the device vkskin picks when --device is not given: discrete, then integrated, then CPU)")?;
    Ok(())
}

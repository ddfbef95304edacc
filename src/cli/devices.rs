//! `vkskin devices`: every Vulkan device the loader sees, and what vkskin can do with it.
//!
//! One line per device: the index `--device` takes, the name, the type, the Vulkan version, and
//! whether it has `geometryShader` (flat normals from `shaders/flat.geom`; else the derivative
//! path) and `transformFeedback` (the GPU capture behind `vkskin skin --gpu`). The device the
//! automatic choice would take (discrete, then integrated, then CPU) is marked `*`.
//!
//! Under each usable device, its limits for a skeleton: the most joints ([`DeviceInfo::max_joints`]:
//! what one palette binding holds, and the blended modes' 16-bit joint indices), and the
//! influences per vertex each path keeps: four on the vertex and CPU paths (a `BlendVertex`'s
//! four), eight on the compute path (`shaders/skin.comp`'s `EIGHT` variants, with
//! `mesh::blend8::SecondInfluences` beside the four), when the weights have them.
//!
//! [`DeviceInfo::max_joints`]: vkskin::gpu::DeviceInfo::max_joints

use vkskin::mesh::blend::BlendMode;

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
        if d.problem.is_none() {
            outln!(
                "    limits: joints {} (rigid), {} (linear, dualquat: 16-bit indices); \
                 maxStorageBufferRange {} bytes; influences per vertex: the 4 strongest, renormalised, on the vertex and CPU paths, \
                 the 8 strongest on the compute path",
                group(d.max_joints(BlendMode::Rigid)),
                group(
                    d.max_joints(BlendMode::Linear)
                        .min(d.max_joints(BlendMode::DualQuat))
                ),
                group(d.max_storage_buffer_range),
            )?;
        }
    }
    outln!("(* = the device vkskin picks when --device is not given: discrete, then integrated, then CPU)")?;
    Ok(())
}

/// 134217728 → "134,217,728": limits are read by people.
fn group(n: u64) -> String {
    let digits = n.to_string();
    let mut out = String::new();
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i) % 3 == 0 {
            out.push(',');
        }
        out.push(c);
    }
    out
}

#[cfg(test)]
mod tests {
    #[test]
    fn groups_of_three() {
        assert_eq!(super::group(0), "0");
        assert_eq!(super::group(999), "999");
        assert_eq!(super::group(1000), "1,000");
        assert_eq!(super::group(134217728), "134,217,728");
    }
}

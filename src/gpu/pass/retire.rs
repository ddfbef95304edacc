//! Retiring instead of waiting (kajiya's way): a buffer a one-time change replaces is kept until
//! every frame slot came round again, and freed when the host, having waited that slot's fence,
//! writes it. Read next: `palette.rs` (the per-frame write that does the freeing).

use gpu_allocator::vulkan::Allocator;

use super::super::buffer::Buffer;
use super::super::{Error, Result};
use super::upload::{Mesh, Uploaded};
use super::SkinPass;

/// A buffer a one-time change replaced while frames in flight may still read it: kept until
/// every frame slot has been written again ([`SkinPass::write_palette`]), which the host does
/// only after waiting that slot's fence, so by then no submitted frame can use it (kajiya's
/// way of retiring a resource after its frame, instead of idling the device).
pub(super) struct Retired {
    pub(super) buffer: Buffer,
    /// Bit `s` set: slot `s` has not been written since the buffer was retired.
    pub(super) slots_left: u64,
}
impl SkinPass {
    /// Keeps `buffer`, which frames in flight may still read, until every slot was written
    /// again (see [`Retired`]): a one-time change never waits for the device.
    pub(super) fn retire(&mut self, buffer: Buffer) {
        let slots = self.frames;
        let slots_left = if slots >= 64 {
            u64::MAX
        } else {
            (1u64 << slots) - 1
        };
        self.garbage.push(Retired { buffer, slots_left });
    }

    pub(super) fn retire_uploaded(&mut self, uploaded: Uploaded) {
        self.retire(uploaded.indices);
        self.retire(uploaded.vertices);
    }

    pub(super) fn retire_mesh(&mut self, mesh: Mesh) {
        if let Some(b) = mesh.blend {
            if let Some(s) = b.second {
                self.retire(s);
            }
            self.retire(b.vertices);
        }
        self.retire_uploaded(mesh.gpu);
    }

    /// The host waited slot `slot`'s fence and is about to write it (for mesh `i`): what was
    /// retired before every slot came round again is freed now, and the mesh's palette of the
    /// slot (and CPU-skinned vertex buffer) is remade if its mesh needs another size. (Any
    /// mesh's write of slot `slot` frees retired buffers: the host waited the slot's fence
    /// before writing any of them.) Nothing the GPU may
    /// still read is touched: the slot's own last frame is done, and retired buffers go only
    /// once every slot's last frame since they were retired is.
    pub(super) fn begin_slot(
        &mut self,
        allocator: &mut Allocator,
        i: usize,
        slot: usize,
    ) -> Result<()> {
        let slots = self.frames;
        if slot >= slots {
            return Err(Error::Usage(format!(
                "frame slot {slot}, but the pass has {slots} slots"
            )));
        }
        let bit = 1u64 << slot;
        let mut kept = Vec::with_capacity(self.garbage.len());
        for mut r in std::mem::take(&mut self.garbage) {
            r.slots_left &= !bit;
            if r.slots_left == 0 {
                r.buffer.destroy(&self.device, allocator);
            } else {
                kept.push(r);
            }
        }
        self.garbage = kept;
        self.resize_palette(allocator, i, slot)
    }
}

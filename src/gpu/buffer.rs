//! A `VkBuffer` with its gpu-allocator memory, host-mapped.
//!
//! Every buffer here is small or read back (uniforms, mesh, readback), so all are
//! host-visible. The small ones are sub-allocated from gpu-allocator's blocks of
//! [`HOST_BLOCK`] bytes, as the validation layer's best practices ask (no
//! `vkAllocateMemory` per small buffer); from [`DEDICATED_FROM`] bytes up a buffer
//! or a host-linear image has memory of its own (lavapipe renders a frame into a
//! sub-allocated linear image about 20% slower: 6.4 against 5.3 ms CPU for the
//! flat floor at 1024²). A flush or an invalidate of non-coherent memory covers
//! a sub-allocation's own bytes, widened to the device's `nonCoherentAtomSize`,
//! and the whole of memory of its own.
//!
//! A buffer must be given back with [`Buffer::destroy`], which consumes it and is
//! `unsafe`: only the caller knows that no submitted frame still reads it. One that
//! is dropped instead is a leak of device memory, caught by a debug assertion (and
//! by the allocator's leak report at teardown in release builds).

use super::error::{GpuError, VkResultExt};
use super::Context;
use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};
use gpu_allocator::MemoryLocation;

/// The size of gpu-allocator's host-visible memory blocks: a multiple of 4 MiB, as
/// it requires, and of every `nonCoherentAtomSize` (a power of two up to 256 bytes).
pub(crate) const HOST_BLOCK: u64 = 16 << 20;

/// From this size up an allocation is dedicated: the best practices call a
/// dedicated allocation under 1 MiB small.
pub(crate) const DEDICATED_FROM: u64 = 1 << 20;

pub(crate) struct Buffer {
    pub(crate) handle: vk::Buffer,
    /// `None` once destroyed.
    allocation: Option<Allocation>,
    name: String,
}

impl Buffer {
    /// `location` is `CpuToGpu` for data we write, `GpuToCpu` for readback.
    pub(crate) fn new(
        ctx: &mut Context,
        name: &str,
        size: u64,
        usage: vk::BufferUsageFlags,
        location: MemoryLocation,
    ) -> Result<Buffer, GpuError> {
        let info =
            vk::BufferCreateInfo::default().size(size.max(4)).usage(usage).sharing_mode(vk::SharingMode::EXCLUSIVE);
        // SAFETY: `ctx.device` is alive; `info` has a non-zero size, a usage and
        // exclusive sharing, and lives across the call.
        let handle = unsafe { ctx.device.create_buffer(&info, None) }.vk("vkCreateBuffer")?;
        ctx.set_name(handle, name);
        // SAFETY: `handle` was just created on `ctx.device`.
        let requirements = unsafe { ctx.device.get_buffer_memory_requirements(handle) };
        let allocation = ctx.allocate(&AllocationCreateDesc {
            name,
            requirements,
            location,
            linear: true,
            allocation_scheme: if requirements.size >= DEDICATED_FROM {
                AllocationScheme::DedicatedBuffer(handle)
            } else {
                AllocationScheme::GpuAllocatorManaged
            },
        });
        let allocation = match allocation {
            Ok(a) => a,
            Err(source) => {
                // SAFETY: `handle` was just created, has no memory bound and no
                // command ever referenced it.
                unsafe { ctx.device.destroy_buffer(handle, None) };
                return Err(GpuError::allocation(name, source));
            }
        };
        // SAFETY: `handle` has no memory bound yet; the allocation is from this
        // device's allocator, made for `requirements` (size, alignment and memory
        // type), and is bound at its offset in its block.
        let bound = unsafe { ctx.device.bind_buffer_memory(handle, allocation.memory(), allocation.offset()) };
        let buffer = Buffer { handle, allocation: Some(allocation), name: name.to_string() };
        if let Err(result) = bound {
            // SAFETY: no command has referenced the buffer.
            unsafe { buffer.destroy(ctx) };
            return Err(GpuError::from_vk("vkBindBufferMemory", result, || name.to_string()));
        }
        Ok(buffer)
    }

    /// A buffer holding `bytes`.
    pub(crate) fn with_data(
        ctx: &mut Context,
        name: &str,
        bytes: &[u8],
        usage: vk::BufferUsageFlags,
    ) -> Result<Buffer, GpuError> {
        let mut buffer = Buffer::new(ctx, name, bytes.len() as u64, usage, MemoryLocation::CpuToGpu)?;
        // SAFETY: the buffer was just made; no command has referenced it.
        if let Err(e) = unsafe { buffer.write(ctx, bytes) } {
            // SAFETY: no command has referenced the buffer.
            unsafe { buffer.destroy(ctx) };
            return Err(e);
        }
        Ok(buffer)
    }

    fn allocation(&self) -> &Allocation {
        self.allocation.as_ref().expect("a live buffer has its allocation")
    }

    /// Copies `bytes` to the start of the buffer and makes them visible to the device.
    ///
    /// # Safety
    /// No pending command reads the buffer (its frames' fences were waited for).
    pub(crate) unsafe fn write(&mut self, ctx: &Context, bytes: &[u8]) -> Result<(), GpuError> {
        let allocation = self.allocation.as_mut().expect("a live buffer has its allocation");
        let mapped = allocation.mapped_slice_mut().expect("host-visible buffers are mapped");
        mapped[..bytes.len()].copy_from_slice(bytes);
        if !self.coherent() {
            let range = self.range(ctx);
            // SAFETY: the range lies in mapped memory of this device (gpu-allocator
            // maps host-visible blocks whole) and is aligned as `range` says.
            unsafe { ctx.device.flush_mapped_memory_ranges(&[range]) }.vk("vkFlushMappedMemoryRanges")?;
        }
        Ok(())
    }

    /// The first `len` bytes.
    ///
    /// # Safety
    /// The device's writes to the buffer were made available to the host (by a
    /// `HOST_READ` barrier) and have finished (the frame's fence was waited for).
    pub(crate) unsafe fn read(&self, ctx: &Context, len: usize) -> Result<&[u8], GpuError> {
        if !self.coherent() {
            let range = self.range(ctx);
            // SAFETY: as in `write`. The caller waited for the frame's fence, so no
            // device write is pending; host writes to the block's other buffers are
            // flushed as they are made (`write`), so widening to the atom loses none.
            unsafe { ctx.device.invalidate_mapped_memory_ranges(&[range]) }.vk("vkInvalidateMappedMemoryRanges")?;
        }
        Ok(&self.allocation().mapped_slice().expect("host-visible buffers are mapped")[..len])
    }

    fn coherent(&self) -> bool {
        self.allocation().memory_properties().contains(vk::MemoryPropertyFlags::HOST_COHERENT)
    }

    /// The buffer's bytes as a flush or an invalidate takes them: the offset
    /// rounded down and the end up to `nonCoherentAtomSize` (within the block, whose
    /// size is a multiple of it), or the whole memory when the buffer has a block of
    /// its own (its size need not be a multiple of the atom).
    fn range(&self, ctx: &Context) -> vk::MappedMemoryRange<'static> {
        let a = self.allocation();
        let (offset, size) = mapped_range(a, ctx.non_coherent_atom_size);
        // SAFETY: the memory handle is only put into a range for a flush or an
        // invalidate while the allocation (borrowed through `self`) is alive; it is not
        // freed or bound through it.
        vk::MappedMemoryRange::default().memory(unsafe { a.memory() }).offset(offset).size(size)
    }

    /// Destroys the buffer and frees its memory.
    ///
    /// # Safety
    /// `ctx` is the context that created the buffer, and no command buffer that
    /// references it may be pending: every frame that used it has had its fence
    /// waited for (or the device is idle).
    pub(crate) unsafe fn destroy(mut self, ctx: &mut Context) {
        // SAFETY: the buffer belongs to `ctx.device` and no pending command uses it
        // (this function's contract).
        unsafe { ctx.device.destroy_buffer(self.handle, None) };
        self.handle = vk::Buffer::null();
        if let Some(allocation) = self.allocation.take() {
            if let Err(e) = ctx.allocator().free(allocation) {
                log::error!("freeing buffer memory: {e}");
            }
        }
    }
}

/// `(offset, size)` of the flush or invalidate range of `allocation`: its bytes
/// widened to `atom`, or the whole memory when it has memory of its own.
pub(crate) fn mapped_range(allocation: &Allocation, atom: u64) -> (u64, u64) {
    // gpu-allocator gives an allocation larger than a block a block of its own.
    let own = allocation.is_dedicated() || allocation.size() > HOST_BLOCK;
    aligned_range(allocation.offset(), allocation.size(), own, atom)
}

/// `size` bytes at `offset` in a block, aligned to `atom`; `(0, WHOLE_SIZE)` for
/// memory of its own (which starts at offset 0 and need not be a multiple of it).
fn aligned_range(offset: u64, size: u64, own: bool, atom: u64) -> (u64, u64) {
    if own {
        return (0, vk::WHOLE_SIZE);
    }
    let start = offset / atom * atom;
    let end = (offset + size).div_ceil(atom) * atom;
    (start, end - start)
}

impl Drop for Buffer {
    fn drop(&mut self) {
        if self.handle != vk::Buffer::null() {
            let name = &self.name;
            log::error!("GPU buffer \"{name}\" dropped without Buffer::destroy: its memory leaks");
            if !std::thread::panicking() {
                debug_assert!(false, "GPU buffer \"{name}\" dropped without Buffer::destroy");
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::ContextOptions;

    fn context() -> Context {
        Context::headless(&ContextOptions::default()).expect("lavapipe")
    }

    #[test]
    #[cfg(debug_assertions)]
    #[should_panic(expected = "GPU buffer \"forgotten\" dropped without Buffer::destroy")]
    fn a_buffer_dropped_without_destroy_is_caught() {
        let mut ctx = context();
        let buffer =
            Buffer::new(&mut ctx, "forgotten", 64, vk::BufferUsageFlags::UNIFORM_BUFFER, MemoryLocation::CpuToGpu);
        drop(buffer.unwrap());
    }

    #[test]
    fn a_flush_range_covers_the_buffer_widened_to_the_atom_and_a_block_of_its_own_whole() {
        assert_eq!(aligned_range(0, 64, false, 64), (0, 64));
        assert_eq!(aligned_range(320, 100, false, 64), (320, 128), "420 rounds up to 448");
        assert_eq!(aligned_range(1000, 24, false, 256), (768, 256), "768..1024 holds 1000..1024");
        assert_eq!(aligned_range(100, 1, false, 1), (100, 1), "an atom of 1: the bytes themselves");
        assert_eq!(aligned_range(0, 3 << 20, true, 256), (0, vk::WHOLE_SIZE));
        // The end never passes the block's: its size is a multiple of every atom.
        assert_eq!(aligned_range(HOST_BLOCK - 10, 10, false, 256), (HOST_BLOCK - 256, 256));
    }

    #[test]
    fn small_buffers_share_a_block_and_a_large_one_has_its_own() {
        let mut ctx = context();
        let usage = vk::BufferUsageFlags::TRANSFER_DST;
        let a = Buffer::new(&mut ctx, "a", 64, usage, MemoryLocation::GpuToCpu).unwrap();
        let b = Buffer::new(&mut ctx, "b", DEDICATED_FROM - 4096, usage, MemoryLocation::GpuToCpu).unwrap();
        let c = Buffer::new(&mut ctx, "c", DEDICATED_FROM, usage, MemoryLocation::GpuToCpu).unwrap();
        // SAFETY: the allocations are alive; their memory handles are only compared.
        let same = unsafe { a.allocation().memory() == b.allocation().memory() };
        assert!(same && a.allocation().offset() != b.allocation().offset());
        assert!(!a.allocation().is_dedicated() && !b.allocation().is_dedicated() && c.allocation().is_dedicated());
        assert_eq!(mapped_range(c.allocation(), 64), (0, vk::WHOLE_SIZE));
        // SAFETY: made on `ctx`, never used by a command.
        unsafe {
            a.destroy(&mut ctx);
            b.destroy(&mut ctx);
            c.destroy(&mut ctx);
        }
    }

    #[test]
    fn memory_still_allocated_at_teardown_is_counted_as_a_failure() {
        let mut ctx = context();
        let monitor = ctx.validation_monitor();
        let kept = Buffer::new(&mut ctx, "kept", 64, vk::BufferUsageFlags::UNIFORM_BUFFER, MemoryLocation::CpuToGpu);
        // SAFETY: made on `ctx`, never used by a command.
        unsafe { kept.unwrap().destroy(&mut ctx) };
        let leaked =
            Buffer::new(&mut ctx, "leaked", 64, vk::BufferUsageFlags::UNIFORM_BUFFER, MemoryLocation::CpuToGpu);
        assert_eq!(ctx.live_allocations(), ["leaked (64 bytes)"]);
        // Skip both destroy and the drop guard, as a bug elsewhere might.
        std::mem::forget(leaked.unwrap());
        drop(ctx);
        assert_eq!(monitor.failures(), 1);
        assert_eq!(monitor.messages(), ["GPU memory leaked: leaked (64 bytes)"]);
    }

    #[test]
    fn an_injected_allocation_failure_fails_that_allocation_alone_and_leaks_nothing() {
        crate::gpu::fault::inject(crate::gpu::fault::Fault::AllocationFails { allocation: 1 });
        let mut ctx = context();
        let monitor = ctx.validation_monitor();
        let usage = vk::BufferUsageFlags::UNIFORM_BUFFER;
        let first = Buffer::new(&mut ctx, "first", 64, usage, MemoryLocation::CpuToGpu).expect("allocation 0");
        let e = Buffer::new(&mut ctx, "second", 64, usage, MemoryLocation::CpuToGpu).err().expect("allocation 1 fails");
        assert_eq!(e.to_string(), "out of device memory in gpu-allocator allocate (second)");
        let third = Buffer::new(&mut ctx, "third", 64, usage, MemoryLocation::CpuToGpu).expect("allocation 2");
        assert_eq!(ctx.live_allocations(), ["first (64 bytes)", "third (64 bytes)"]);
        // SAFETY: made on `ctx`, never used by a command.
        unsafe {
            first.destroy(&mut ctx);
            third.destroy(&mut ctx);
        }
        drop(ctx);
        assert_eq!(monitor.failures(), 0, "{:?}", monitor.messages());
    }
}

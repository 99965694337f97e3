//! A `VkBuffer` with its gpu-allocator memory, host-mapped.
//!
//! Every buffer here is small or read back (uniforms, mesh, readback), so all are
//! host-visible and dedicated: a dedicated allocation starts at offset 0, which
//! makes flushing and invalidating non-coherent memory a whole-range call.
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
            allocation_scheme: AllocationScheme::DedicatedBuffer(handle),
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
        // SAFETY: `handle` has no memory bound yet; the allocation is a dedicated one
        // from this device's allocator, made for `requirements` (size, alignment and
        // memory type), at its offset.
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
            let range = self.whole_range();
            // SAFETY: the range is the whole of a dedicated allocation of this
            // device, which is mapped (gpu-allocator maps host-visible memory).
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
            let range = self.whole_range();
            // SAFETY: as in `write`: the whole of a mapped, dedicated allocation.
            // The caller waited for the frame's fence, so no device write is pending.
            unsafe { ctx.device.invalidate_mapped_memory_ranges(&[range]) }.vk("vkInvalidateMappedMemoryRanges")?;
        }
        Ok(&self.allocation().mapped_slice().expect("host-visible buffers are mapped")[..len])
    }

    fn coherent(&self) -> bool {
        self.allocation().memory_properties().contains(vk::MemoryPropertyFlags::HOST_COHERENT)
    }

    fn whole_range(&self) -> vk::MappedMemoryRange<'static> {
        // SAFETY: the memory handle is only put into a range for a flush or an
        // invalidate while the allocation (borrowed through `self`) is alive; it is not
        // freed or bound through it.
        vk::MappedMemoryRange::default().memory(unsafe { self.allocation().memory() }).offset(0).size(vk::WHOLE_SIZE)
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
